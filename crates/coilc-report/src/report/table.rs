//! Tables of text cells, rendered into HTML or aligned plain text.
//!
//! Cells are plain strings (format numbers before adding them). A column
//! whose non-empty cells all look numeric (see [`is_numeric`]) is
//! right-aligned.

use std::fmt::Write as _;

use super::escape;

/// A table: a header row, data rows and an optional caption.
///
/// Rows may be shorter or longer than the header; missing cells render
/// empty.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Table {
    /// Column headings.
    pub header: Vec<String>,
    /// Data rows, each a list of cell texts.
    pub rows: Vec<Vec<String>>,
    /// Caption shown with the table; empty for none.
    pub caption: String,
}

impl Table {
    /// A table with the given column headings and no rows.
    pub fn new<S: Into<String>>(header: impl IntoIterator<Item = S>) -> Self {
        Table {
            header: header.into_iter().map(Into::into).collect(),
            rows: Vec::new(),
            caption: String::new(),
        }
    }

    /// Appends a row.
    pub fn row<S: Into<String>>(mut self, cells: impl IntoIterator<Item = S>) -> Self {
        self.rows.push(cells.into_iter().map(Into::into).collect());
        self
    }

    /// Appends a row in place.
    pub fn push_row<S: Into<String>>(&mut self, cells: impl IntoIterator<Item = S>) {
        self.rows.push(cells.into_iter().map(Into::into).collect());
    }

    /// Sets the caption.
    pub fn caption(mut self, caption: impl Into<String>) -> Self {
        self.caption = caption.into();
        self
    }

    /// A two-column "Setting / Value" table from key/value pairs, e.g. the
    /// parameters of an experiment.
    pub fn key_value<K: Into<String>, V: Into<String>>(
        caption: impl Into<String>,
        pairs: impl IntoIterator<Item = (K, V)>,
    ) -> Self {
        let mut t = Table::new(["Setting", "Value"]).caption(caption);
        for (k, v) in pairs {
            t.rows.push(vec![k.into(), v.into()]);
        }
        t
    }

    /// Number of columns: the longest of the header and all rows.
    pub fn columns(&self) -> usize {
        self.rows
            .iter()
            .map(Vec::len)
            .chain(std::iter::once(self.header.len()))
            .max()
            .unwrap_or(0)
    }

    /// For each column, whether it is numeric: it has at least one
    /// non-placeholder cell and all such cells satisfy [`is_numeric`].
    /// Placeholders are empty cells and `-`, `—`, `n/a`.
    pub fn numeric_columns(&self) -> Vec<bool> {
        (0..self.columns())
            .map(|c| {
                let mut any = false;
                for row in &self.rows {
                    let cell = row.get(c).map_or("", |s| s.trim());
                    if matches!(cell, "" | "-" | "\u{2014}" | "n/a") {
                        continue;
                    }
                    if !is_numeric(cell) {
                        return false;
                    }
                    any = true;
                }
                any
            })
            .collect()
    }

    /// Appends the table as an HTML `<table>` (with `<caption>` when the
    /// caption is non-empty, prefixed by `label`, e.g. `"Table 2"`).
    /// Numeric columns get `class="num"`.
    pub fn write_html(&self, out: &mut String, label: &str) {
        let cols = self.columns();
        let numeric = self.numeric_columns();
        out.push_str("<table>\n");
        if !self.caption.is_empty() || !label.is_empty() {
            out.push_str("<caption>");
            if !label.is_empty() {
                let _ = write!(out, "<span class=\"label\">{}.</span> ", escape(label));
            }
            out.push_str(&escape(&self.caption));
            out.push_str("</caption>\n");
        }
        let cls = |c: usize| if numeric[c] { " class=\"num\"" } else { "" };
        if !self.header.is_empty() {
            out.push_str("<thead><tr>");
            for c in 0..cols {
                let h = self.header.get(c).map_or("", String::as_str);
                let _ = write!(out, "<th scope=\"col\"{}>{}</th>", cls(c), escape(h));
            }
            out.push_str("</tr></thead>\n");
        }
        out.push_str("<tbody>\n");
        for row in &self.rows {
            out.push_str("<tr>");
            for c in 0..cols {
                let v = row.get(c).map_or("", String::as_str);
                let _ = write!(out, "<td{}>{}</td>", cls(c), escape(v));
            }
            out.push_str("</tr>\n");
        }
        out.push_str("</tbody>\n</table>\n");
    }

    /// The table as aligned plain text for a terminal: columns separated
    /// by two spaces, numeric columns right-aligned, a dashed rule under
    /// the header, the caption (if any) on the first line. Widths count
    /// Unicode scalar values.
    pub fn to_text(&self) -> String {
        let cols = self.columns();
        let numeric = self.numeric_columns();
        let len = |s: &str| s.chars().count();
        let mut widths = vec![0usize; cols];
        for row in std::iter::once(&self.header).chain(&self.rows) {
            for (c, cell) in row.iter().enumerate() {
                widths[c] = widths[c].max(len(cell));
            }
        }
        let mut out = String::new();
        if !self.caption.is_empty() {
            out.push_str(&self.caption);
            out.push('\n');
        }
        let line = |cells: &[String], out: &mut String| {
            let mut l = String::new();
            for c in 0..cols {
                let v = cells.get(c).map_or("", String::as_str);
                let pad = " ".repeat(widths[c] - len(v));
                if c > 0 {
                    l.push_str("  ");
                }
                if numeric[c] {
                    l.push_str(&pad);
                    l.push_str(v);
                } else {
                    l.push_str(v);
                    l.push_str(&pad);
                }
            }
            out.push_str(l.trim_end());
            out.push('\n');
        };
        if !self.header.is_empty() {
            line(&self.header, &mut out);
            let total = widths.iter().sum::<usize>() + 2 * cols.saturating_sub(1);
            out.push_str(&"-".repeat(total));
            out.push('\n');
        }
        for row in &self.rows {
            line(row, &mut out);
        }
        out
    }
}

/// Whether a cell reads as a number, possibly with a short unit or percent
/// sign: `"12"`, `"-3.5e-4"`, `"1,234"`, `"12.5 %"`, `"3.2 ms"`, `"0.1 rad/s"`,
/// `"±0.02"`, `"NaN"`, `"inf"`. Text such as `"P-type"` or `"v1.2"` is not.
pub fn is_numeric(cell: &str) -> bool {
    let s = cell.trim();
    let s = s
        .strip_prefix('\u{b1}')
        .or_else(|| s.strip_prefix('\u{2212}'))
        .unwrap_or(s);
    let split = s
        .char_indices()
        .find(|&(_, c)| !(c.is_ascii_digit() || matches!(c, '.' | ',' | '+' | '-' | 'e' | 'E')))
        .map_or(s.len(), |(i, _)| i);
    let (num, unit) = s.split_at(split);
    let num_ok = {
        let plain = num.replace(',', "");
        !plain.is_empty() && plain.parse::<f64>().is_ok()
    };
    if !num_ok {
        return matches!(
            s.to_ascii_lowercase().as_str(),
            "nan" | "inf" | "+inf" | "-inf" | "\u{221e}"
        );
    }
    let unit = unit.trim();
    unit.is_empty()
        || (unit.chars().count() <= 6
            && unit.chars().all(|c| {
                c.is_alphabetic() || matches!(c, '%' | '/' | '\u{b0}' | '\u{b2}' | '\u{b7}')
            }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numeric_detection() {
        for s in [
            "12",
            "-3.5e-4",
            " 1,234 ",
            "12.5 %",
            "3.2 ms",
            "0.1 rad/s",
            "±0.02",
            "NaN",
            "\u{2212}4",
        ] {
            assert!(is_numeric(s), "{s:?} should be numeric");
        }
        for s in [
            "P-type",
            "v1.2",
            "",
            "yes",
            "1.2.3",
            "3 apples and pears",
            "e",
        ] {
            assert!(!is_numeric(s), "{s:?} should not be numeric");
        }
    }

    #[test]
    fn numeric_columns_ignore_placeholders() {
        let t = Table::new(["law", "rms [rad]", "note"])
            .row(["P", "0.12", "-"])
            .row(["PD", "—", "stable"])
            .row(["D", "3e-3", ""]);
        assert_eq!(t.numeric_columns(), vec![false, true, false]);
    }

    #[test]
    fn text_output_aligns_columns() {
        let t = Table::new(["trial", "rms"])
            .row(["1", "0.5"])
            .row(["10", "0.0125"])
            .caption("Errors");
        let text = t.to_text();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "Errors");
        assert_eq!(lines[1], "trial     rms");
        assert_eq!(lines[2], "-------------");
        assert_eq!(lines[3], "    1     0.5");
        assert_eq!(lines[4], "   10  0.0125");
    }

    #[test]
    fn ragged_rows_are_padded_in_html() {
        let t = Table::new(["a", "b"]).row(["1"]).row(["2", "3", "4"]);
        let mut html = String::new();
        t.write_html(&mut html, "");
        assert_eq!(html.matches("<th ").count(), 3);
        assert_eq!(html.matches("<td").count(), 6);
        crate::report::testutil::check_well_formed(&html).unwrap();
    }

    #[test]
    fn key_value_table() {
        let t = Table::key_value("Settings", [("learning gain", "0.8"), ("trials", "40")]);
        assert_eq!(t.header, ["Setting", "Value"]);
        assert_eq!(t.rows[1], ["trials", "40"]);
        assert_eq!(t.numeric_columns(), vec![false, true]);
    }
}
