//! A self-contained HTML report page.
//!
//! [`HtmlReport::render`] produces one HTML5 document with inline CSS and
//! inline SVG figures: no scripts, no external stylesheets, fonts or
//! images, so the file can be opened straight from disk, mailed or
//! archived. All text is escaped; figure SVG is embedded verbatim.

use std::fmt::Write as _;
use std::io;
use std::path::Path;

use super::escape;
use super::table::Table;

/// A complete report: a title and numbered sections.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HtmlReport {
    /// Page title (`<title>` and the top heading).
    pub title: String,
    /// Optional line under the title, e.g. the command line or date.
    pub subtitle: String,
    /// Sections in order; each gets an entry in the table of contents.
    pub sections: Vec<Section>,
}

/// One section of a report. Its parts are rendered in this order:
/// paragraphs, settings list, tables, figures.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Section {
    /// Section heading (numbered automatically).
    pub heading: String,
    /// Plain-text paragraphs (escaped; no markup).
    pub paragraphs: Vec<String>,
    /// Key/value settings shown as a definition list, e.g.
    /// `("learning gain Γ", "0.8")`.
    pub settings: Vec<(String, String)>,
    /// Tables, numbered "Table 1", "Table 2", … across the report.
    pub tables: Vec<Table>,
    /// Figures, numbered "Figure 1", … across the report.
    pub figures: Vec<Figure>,
}

/// A figure: an SVG document (the CLI draws them with `plotters`) and its
/// caption.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Figure {
    /// Caption text (escaped).
    pub caption: String,
    /// SVG markup, embedded verbatim (a leading `<?xml …?>` declaration or
    /// `<!DOCTYPE …>` is dropped). Must be trusted markup.
    pub svg: String,
}

impl Figure {
    /// A figure from SVG markup and a caption.
    pub fn new(caption: impl Into<String>, svg: impl Into<String>) -> Self {
        Figure {
            caption: caption.into(),
            svg: svg.into(),
        }
    }
}

impl Section {
    /// An empty section with the given heading.
    pub fn new(heading: impl Into<String>) -> Self {
        Section {
            heading: heading.into(),
            ..Section::default()
        }
    }

    /// Adds a paragraph.
    pub fn paragraph(mut self, text: impl Into<String>) -> Self {
        self.paragraphs.push(text.into());
        self
    }

    /// Adds one key/value setting.
    pub fn setting(mut self, key: impl Into<String>, value: impl Into<String>) -> Self {
        self.settings.push((key.into(), value.into()));
        self
    }

    /// Adds several key/value settings.
    pub fn settings<K: Into<String>, V: Into<String>>(
        mut self,
        pairs: impl IntoIterator<Item = (K, V)>,
    ) -> Self {
        self.settings
            .extend(pairs.into_iter().map(|(k, v)| (k.into(), v.into())));
        self
    }

    /// Adds a table.
    pub fn table(mut self, table: Table) -> Self {
        self.tables.push(table);
        self
    }

    /// Adds a figure.
    pub fn figure(mut self, figure: Figure) -> Self {
        self.figures.push(figure);
        self
    }
}

/// Renders key/value pairs as an HTML definition list
/// (`<dl class="settings">`), laid out as a two-column grid by the report
/// stylesheet (keys in the first column, values in the second). Keys and
/// values are escaped.
pub fn settings_list<K: AsRef<str>, V: AsRef<str>>(pairs: &[(K, V)]) -> String {
    let mut out = String::from("<dl class=\"settings\">\n");
    for (k, v) in pairs {
        let _ = writeln!(
            out,
            "<dt>{}</dt><dd>{}</dd>",
            escape(k.as_ref()),
            escape(v.as_ref())
        );
    }
    out.push_str("</dl>\n");
    out
}

const CSS: &str = "\
:root{color-scheme:light}
body{margin:0;background:#f6f7f9;color:#1d232b;font:15px/1.5 system-ui,-apple-system,\"Segoe UI\",Roboto,\"Helvetica Neue\",Arial,sans-serif}
main{max-width:1000px;margin:0 auto;padding:24px 28px 48px;background:#fff;min-height:100vh;box-sizing:border-box}
h1{font-size:1.7em;margin:0.2em 0 0.1em}
.subtitle{color:#5a6470;margin:0 0 1.2em}
h2{font-size:1.25em;margin:1.8em 0 0.5em;padding-bottom:0.2em;border-bottom:1px solid #dde1e6}
nav.toc{background:#f3f5f8;border:1px solid #dde1e6;border-radius:4px;padding:0.6em 1.2em;margin:1em 0 1.5em;display:inline-block;min-width:40%}
nav.toc h2{font-size:1em;margin:0.2em 0;border:0;padding:0}
nav.toc ol{margin:0.3em 0;padding-left:1.4em}
a{color:#0b5cad;text-decoration:none}
a:hover{text-decoration:underline}
p{margin:0.6em 0;max-width:75ch}
table{border-collapse:collapse;margin:1em 0 1.4em;font-size:0.92em}
caption{caption-side:top;text-align:left;padding:0 0 0.4em;color:#39424d}
th,td{padding:0.3em 0.8em;border-bottom:1px solid #e3e6ea;text-align:left;vertical-align:top}
thead th{border-bottom:2px solid #9aa3ad;background:#f3f5f8;font-weight:600}
tbody tr:nth-child(even){background:#fafbfc}
.num{text-align:right;font-variant-numeric:tabular-nums}
.label{font-weight:600}
dl.settings{display:grid;grid-template-columns:max-content auto;gap:0.15em 1.4em;margin:0.8em 0 1.2em;font-size:0.92em}
dl.settings dt{color:#5a6470}
dl.settings dd{margin:0;font-variant-numeric:tabular-nums}
figure{margin:1.2em 0 1.6em}
figure svg{max-width:100%;height:auto;display:block;border:1px solid #eceef1}
figcaption{margin-top:0.4em;color:#39424d;font-size:0.92em}
@media print{body{background:#fff}main{padding:0}nav.toc{display:none}figure,table{break-inside:avoid}}
";

impl HtmlReport {
    /// An empty report with the given title.
    pub fn new(title: impl Into<String>) -> Self {
        HtmlReport {
            title: title.into(),
            ..HtmlReport::default()
        }
    }

    /// Sets the subtitle line.
    pub fn subtitle(mut self, subtitle: impl Into<String>) -> Self {
        self.subtitle = subtitle.into();
        self
    }

    /// Adds a section.
    pub fn section(mut self, section: Section) -> Self {
        self.sections.push(section);
        self
    }

    /// Renders the whole page as one self-contained HTML5 document.
    ///
    /// Sections get ids `sec-1`, `sec-2`, … (linked from the table of
    /// contents), tables and figures are numbered across the report.
    pub fn render(&self) -> String {
        let svg_len: usize = self
            .sections
            .iter()
            .flat_map(|s| &s.figures)
            .map(|f| f.svg.len())
            .sum();
        let mut out = String::with_capacity(8192 + svg_len);
        let title = escape(&self.title);
        let _ = write!(
            out,
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\" />\n\
             <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\" />\n\
             <title>{title}</title>\n<style>\n{CSS}</style>\n</head>\n<body>\n<main>\n<h1>{title}</h1>\n"
        );
        if !self.subtitle.is_empty() {
            let _ = writeln!(out, "<p class=\"subtitle\">{}</p>", escape(&self.subtitle));
        }
        if !self.sections.is_empty() {
            out.push_str("<nav class=\"toc\">\n<h2>Contents</h2>\n<ol>\n");
            for (i, s) in self.sections.iter().enumerate() {
                let _ = writeln!(
                    out,
                    "<li><a href=\"#sec-{}\">{}</a></li>",
                    i + 1,
                    escape(&s.heading)
                );
            }
            out.push_str("</ol>\n</nav>\n");
        }
        let (mut n_table, mut n_fig) = (0usize, 0usize);
        for (i, s) in self.sections.iter().enumerate() {
            let _ = writeln!(
                out,
                "<section id=\"sec-{0}\">\n<h2>{0}. {1}</h2>",
                i + 1,
                escape(&s.heading)
            );
            for p in &s.paragraphs {
                let _ = writeln!(out, "<p>{}</p>", escape(p));
            }
            if !s.settings.is_empty() {
                out.push_str(&settings_list(&s.settings));
            }
            for t in &s.tables {
                n_table += 1;
                t.write_html(&mut out, &format!("Table {n_table}"));
            }
            for f in &s.figures {
                n_fig += 1;
                let _ = writeln!(out, "<figure id=\"fig-{n_fig}\">");
                out.push_str(strip_prolog(&f.svg).trim_end());
                let _ = writeln!(
                    out,
                    "\n<figcaption><span class=\"label\">Figure {n_fig}.</span> {}</figcaption>\n</figure>",
                    escape(&f.caption)
                );
            }
            out.push_str("</section>\n");
        }
        out.push_str("</main>\n</body>\n</html>\n");
        out
    }

    /// Renders the page and writes it to `path`.
    pub fn write_to(&self, path: impl AsRef<Path>) -> io::Result<()> {
        std::fs::write(path, self.render())
    }
}

/// Drops a leading XML declaration, doctype and comments, which are not
/// allowed (or not useful) inside an HTML document.
fn strip_prolog(svg: &str) -> &str {
    let mut s = svg.trim_start();
    loop {
        let end = if s.starts_with("<?") {
            s.find("?>").map(|i| i + 2)
        } else if s.starts_with("<!--") {
            s.find("-->").map(|i| i + 3)
        } else if s.starts_with("<!") {
            s.find('>').map(|i| i + 1)
        } else {
            None
        };
        match end {
            Some(i) => s = s[i..].trim_start(),
            None => return s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::testutil::check_well_formed;

    /// A small SVG document whose text names `name`.
    fn chart(name: &str) -> String {
        format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"200\" height=\"100\">\n\
             <polyline points=\"0,10 100,50 200,80\" fill=\"none\" stroke=\"#000\"/>\n\
             <text x=\"10\" y=\"90\">chart {name}</text>\n</svg>\n"
        )
    }

    fn report() -> HtmlReport {
        HtmlReport::new("ILC report: P <vs> PD & friends")
            .subtitle("coilc run --law pd")
            .section(
                Section::new("Setup")
                    .paragraph("Two-link arm, 40 trials, T = 2 s.")
                    .setting("learning gain Γ", "0.8")
                    .setting("filter <Q>", "butterworth & zero-phase"),
            )
            .section(
                Section::new("Results")
                    .table(
                        Table::new(["law", "final rms [rad]", "trials"])
                            .row(["P-type", "1.25e-3", "40"])
                            .row(["PD-type", "4.0e-5", "40"])
                            .caption("Final errors"),
                    )
                    .figure(Figure::new("P-type convergence", chart("alpha")))
                    .figure(Figure::new(
                        "PD-type convergence",
                        format!("<?xml version=\"1.0\"?>\n{}", chart("beta")),
                    )),
            )
    }

    #[test]
    fn page_is_self_contained() {
        let html = report().render();
        assert!(html.starts_with("<!DOCTYPE html>"));
        assert!(html.contains("<style>"));
        for bad in [
            "src=\"http",
            "href=\"http",
            "src='http",
            "<script",
            "<link",
            "<img",
            "@import",
            "url(http",
        ] {
            assert!(!html.contains(bad), "found {bad}");
        }
        // Well-formed as XML too (void elements are self-closed).
        check_well_formed(&html).unwrap_or_else(|e| panic!("{e}"));
    }

    #[test]
    fn tables_and_settings_are_rendered() {
        let html = report().render();
        for cell in [
            "<td>P-type</td>",
            "<td class=\"num\">1.25e-3</td>",
            "<td class=\"num\">40</td>",
        ] {
            assert!(html.contains(cell), "missing {cell}");
        }
        assert!(html.contains("<th scope=\"col\" class=\"num\">final rms [rad]</th>"));
        assert!(html.contains("<span class=\"label\">Table 1.</span> Final errors"));
        assert!(html.contains("<dt>learning gain Γ</dt><dd>0.8</dd>"));
    }

    #[test]
    fn text_is_escaped() {
        let html = report().render();
        assert!(html.contains("<title>ILC report: P &lt;vs&gt; PD &amp; friends</title>"));
        assert!(html.contains("<dt>filter &lt;Q&gt;</dt><dd>butterworth &amp; zero-phase</dd>"));
        assert!(!html.contains("<vs>") && !html.contains("<Q>"));
    }

    #[test]
    fn figures_are_embedded_and_numbered() {
        let html = report().render();
        let a = chart("alpha");
        let b = chart("beta");
        assert!(
            html.contains(a.trim_end()),
            "first SVG not embedded verbatim"
        );
        assert!(
            html.contains(b.trim_end()),
            "second SVG not embedded verbatim"
        );
        assert!(!html.contains("<?xml"), "XML declaration must be stripped");
        assert_eq!(html.matches("<svg ").count(), 2);
        assert!(html.contains("Figure 2.</span> PD-type convergence</figcaption>"));
    }

    #[test]
    fn toc_links_resolve_to_sections() {
        let html = report().render();
        for (i, heading) in ["Setup", "Results"].iter().enumerate() {
            let k = i + 1;
            assert!(html.contains(&format!("<li><a href=\"#sec-{k}\">{heading}</a></li>")));
            assert!(html.contains(&format!(
                "<section id=\"sec-{k}\">\n<h2>{k}. {heading}</h2>"
            )));
        }
        // No sections: no empty contents box.
        assert!(!HtmlReport::new("empty").render().contains("Contents"));
    }

    #[test]
    fn settings_list_helper() {
        let dl = settings_list(&[("a<b", "1"), ("c", "x&y")]);
        assert_eq!(
            dl,
            "<dl class=\"settings\">\n<dt>a&lt;b</dt><dd>1</dd>\n<dt>c</dt><dd>x&amp;y</dd>\n</dl>\n"
        );
    }
}
