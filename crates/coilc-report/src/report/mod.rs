//! Reporting layer of the `coilc` CLI: a self-contained HTML report page and
//! its tables. The figures it embeds are drawn by the binary with `plotters`
//! (`src/plot.rs`).
//!
//! Everything here is pure `std`: no system libraries. The module does not
//! depend on the `coilc` library.
//!
//! * [`html`]: [`html::HtmlReport`], one HTML5 page with inline CSS and SVG.
//! * [`table`]: [`table::Table`], rendered into HTML or aligned plain text.

pub mod html;
pub mod table;

use std::borrow::Cow;

/// Escapes `s` for use in XML/HTML text content and in quoted attribute
/// values: `&`, `<`, `>`, `"` and `'` become entities, and control
/// characters that XML 1.0 forbids (everything below U+0020 except tab,
/// newline and carriage return) are replaced by U+FFFD so the output stays
/// well-formed. Returns the input unchanged (borrowed) when nothing needs
/// escaping.
pub fn escape(s: &str) -> Cow<'_, str> {
    let needs = |c: char| {
        matches!(c, '&' | '<' | '>' | '"' | '\'') || (c < ' ' && !matches!(c, '\t' | '\n' | '\r'))
    };
    if !s.chars().any(needs) {
        return Cow::Borrowed(s);
    }
    let mut out = String::with_capacity(s.len() + 16);
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c if c < ' ' && !matches!(c, '\t' | '\n' | '\r') => out.push('\u{FFFD}'),
            c => out.push(c),
        }
    }
    Cow::Owned(out)
}

/// Test helpers shared by the submodules.
#[cfg(test)]
pub(crate) mod testutil {
    /// A small well-formedness check for the markup this module writes:
    /// tags balance and nest, attribute values are quoted, no raw `<` or
    /// stray `&` appears in text, and there is exactly one root element
    /// (a leading `<!DOCTYPE ...>` is allowed). Returns the number of
    /// elements seen.
    pub fn check_well_formed(s: &str) -> Result<usize, String> {
        let b = s.as_bytes();
        let mut stack: Vec<&str> = Vec::new();
        let mut roots = 0usize;
        let mut elements = 0usize;
        let mut i = 0usize;
        while i < b.len() {
            match b[i] {
                b'<' => {
                    if s[i..].starts_with("<!--") {
                        let end = s[i..].find("-->").ok_or("unterminated comment")?;
                        i += end + 3;
                        continue;
                    }
                    if s[i..].starts_with("<!") || s[i..].starts_with("<?") {
                        if !stack.is_empty() || roots > 0 {
                            return Err(format!("declaration inside content at byte {i}"));
                        }
                        let end = s[i..].find('>').ok_or("unterminated declaration")?;
                        i += end + 1;
                        continue;
                    }
                    // Find the end of the tag, honouring quoted attribute values.
                    let mut j = i + 1;
                    let mut quote: Option<u8> = None;
                    while j < b.len() {
                        match (quote, b[j]) {
                            (None, b'"') | (None, b'\'') => quote = Some(b[j]),
                            (Some(q), c) if c == q => quote = None,
                            (Some(_), b'<') => return Err(format!("raw '<' in attribute at {j}")),
                            (None, b'>') => break,
                            (None, b'<') => return Err(format!("'<' inside tag at {j}")),
                            _ => {}
                        }
                        j += 1;
                    }
                    if j >= b.len() {
                        return Err(format!("unterminated tag at byte {i}"));
                    }
                    let inner = &s[i + 1..j];
                    check_entities(inner, i)?;
                    if let Some(name) = inner.strip_prefix('/') {
                        let name = name.trim();
                        match stack.pop() {
                            Some(open) if open == name => {}
                            other => {
                                return Err(format!(
                                    "closing </{name}> at byte {i} but open element is {other:?}"
                                ))
                            }
                        }
                    } else {
                        let self_closing = inner.ends_with('/');
                        let body = inner.trim_end_matches('/');
                        let name = body.split_whitespace().next().unwrap_or("");
                        if name.is_empty() {
                            return Err(format!("empty tag name at byte {i}"));
                        }
                        check_attributes(&body[name.len()..], i)?;
                        if stack.is_empty() {
                            roots += 1;
                            if roots > 1 {
                                return Err(format!("second root element <{name}> at byte {i}"));
                            }
                        }
                        elements += 1;
                        if !self_closing {
                            stack.push(name);
                        }
                    }
                    i = j + 1;
                }
                _ => {
                    let end = s[i..].find('<').map_or(b.len(), |k| i + k);
                    let text = &s[i..end];
                    if stack.is_empty() && !text.trim().is_empty() {
                        return Err(format!("text outside the root element at byte {i}"));
                    }
                    check_entities(text, i)?;
                    i = end;
                }
            }
        }
        if let Some(open) = stack.pop() {
            return Err(format!("unclosed element <{open}>"));
        }
        if roots != 1 {
            return Err("no root element".into());
        }
        Ok(elements)
    }

    fn check_entities(text: &str, at: usize) -> Result<(), String> {
        for (k, _) in text.match_indices('&') {
            let rest = &text[k + 1..];
            let semi = rest
                .find(';')
                .ok_or(format!("bare '&' at byte {}", at + k))?;
            let ent = &rest[..semi];
            let ok = matches!(ent, "amp" | "lt" | "gt" | "quot" | "apos")
                || (ent.starts_with('#')
                    && ent.len() > 1
                    && ent[1..].chars().all(|c| c.is_ascii_alphanumeric()));
            if !ok {
                return Err(format!("unknown entity &{ent}; at byte {}", at + k));
            }
        }
        Ok(())
    }

    fn check_attributes(attrs: &str, at: usize) -> Result<(), String> {
        // Each attribute must be name="value" or name='value'.
        let mut rest = attrs.trim_start();
        while !rest.is_empty() {
            let eq = rest
                .find('=')
                .ok_or(format!("attribute without value near byte {at}"))?;
            let name = rest[..eq].trim();
            if name.is_empty() || name.contains(char::is_whitespace) {
                return Err(format!("bad attribute name {name:?} near byte {at}"));
            }
            let after = rest[eq + 1..].trim_start();
            let q = after.chars().next().ok_or("missing attribute value")?;
            if q != '"' && q != '\'' {
                return Err(format!("unquoted attribute {name} near byte {at}"));
            }
            let close = after[1..].find(q).ok_or("unterminated attribute value")?;
            rest = after[close + 2..].trim_start();
        }
        Ok(())
    }

    #[test]
    fn checker_rejects_malformed() {
        assert!(check_well_formed("<a><b></b></a>").is_ok());
        assert!(check_well_formed("<a><b></a></b>").is_err());
        assert!(check_well_formed("<a>x & y</a>").is_err());
        assert!(check_well_formed("<a x=1></a>").is_err());
        assert!(check_well_formed("<a></a><b></b>").is_err());
        assert!(check_well_formed("<a>").is_err());
    }
}

#[cfg(test)]
mod tests {
    use super::escape;

    #[test]
    fn escape_specials_and_controls() {
        assert_eq!(escape("a<b&c"), "a&lt;b&amp;c");
        assert_eq!(escape(r#"x>"y'"#), "x&gt;&quot;y&#39;");
        assert_eq!(escape("bell\u{7}"), "bell\u{FFFD}");
        assert!(matches!(escape("plain ±ε"), std::borrow::Cow::Borrowed(_)));
    }
}
