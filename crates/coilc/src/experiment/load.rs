//! From text to an [`Experiment`]: TOML parsing, `--set` overrides, and
//! problems that point at `file:line:column` and a key path.
//!
//! One code path serves files and command lines (as Cargo's `--config`
//! does): an override `key.path=value` edits the parsed document before it
//! is deserialised, so it meets exactly the validation a file meets.

use std::fmt;

use toml::de::{DeTable, DeValue};
use toml::{Table, Value};

use super::spec::Experiment;

/// One step of a key path: a table key or an array index.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Seg {
    /// `a` in `a.b`.
    Key(String),
    /// `3` in `a[3]`.
    Index(usize),
}

/// A key path such as `feedback.kp[3]` or `part[1].methods`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct KeyPath(pub Vec<Seg>);

impl KeyPath {
    /// Parses `a.b[2].c`; `None` for an empty or malformed path. A
    /// segment of digits after the first is an index too (`a.b.2.c` is
    /// `a.b[2].c`, as in `--set workspace.0.halfspace.0.offset_m=-0.1`):
    /// no experiment key is a number.
    pub fn parse(s: &str) -> Option<Self> {
        let mut segs = Vec::new();
        for part in s.split('.') {
            if !segs.is_empty() && !part.is_empty() && part.bytes().all(|b| b.is_ascii_digit()) {
                segs.push(Seg::Index(part.parse().ok()?));
                continue;
            }
            let (name, mut rest) = match part.find('[') {
                Some(i) => (&part[..i], &part[i..]),
                None => (part, ""),
            };
            if name.is_empty()
                || !name
                    .chars()
                    .all(|c| c.is_alphanumeric() || c == '_' || c == '-')
            {
                return None;
            }
            segs.push(Seg::Key(name.to_string()));
            while !rest.is_empty() {
                let close = rest.find(']')?;
                let idx: usize = rest.get(1..close)?.parse().ok()?;
                segs.push(Seg::Index(idx));
                rest = &rest[close + 1..];
                if !rest.is_empty() && !rest.starts_with('[') {
                    return None;
                }
            }
        }
        (!segs.is_empty()).then_some(Self(segs))
    }

    /// This path with one more key.
    pub fn key(&self, k: &str) -> Self {
        let mut p = self.clone();
        p.0.push(Seg::Key(k.to_string()));
        p
    }

    /// This path with one more index.
    pub fn index(&self, i: usize) -> Self {
        let mut p = self.clone();
        p.0.push(Seg::Index(i));
        p
    }
}

impl fmt::Display for KeyPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, s) in self.0.iter().enumerate() {
            match s {
                Seg::Key(k) if i == 0 => f.write_str(k)?,
                Seg::Key(k) => write!(f, ".{k}")?,
                Seg::Index(n) => write!(f, "[{n}]")?,
            }
        }
        Ok(())
    }
}

/// Builds a key path from dotted segments at compile-time-known places:
/// `kp!("feedback", "kp")`.
macro_rules! kp {
    ($($s:expr),+ $(,)?) => {
        $crate::experiment::load::KeyPath(vec![$($crate::experiment::load::Seg::Key($s.to_string())),+])
    };
}
pub(crate) use kp;

/// One thing wrong with an experiment: where (file, line and column where
/// known, key path) and what was expected.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// The file (or `<command line>`), as the user named it.
    pub origin: String,
    /// 1-based line and column of the key, where the text has it.
    pub location: Option<(usize, usize)>,
    /// The key the problem is about, if any.
    pub key: Option<KeyPath>,
    /// What is wrong and what was expected.
    pub message: String,
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.origin)?;
        if let Some((l, c)) = self.location {
            write!(f, ":{l}:{c}")?;
        }
        match &self.key {
            Some(k) => write!(f, ": `{k}` {}", self.message),
            None => write!(f, ": {}", self.message),
        }
    }
}

/// Every problem found at once (a user fixes them in one pass).
#[derive(Debug, Clone, PartialEq)]
pub struct Problems(pub Vec<Problem>);

impl fmt::Display for Problems {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, p) in self.0.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{p}")?;
        }
        Ok(())
    }
}

impl std::error::Error for Problems {}

/// The text an experiment came from, to point problems at lines.
#[derive(Debug, Clone)]
pub struct Source {
    /// How the user named the file.
    pub origin: String,
    /// Its text.
    pub text: String,
    /// Keys set on the command line (their problems say so).
    pub overridden: Vec<KeyPath>,
}

impl Source {
    /// A problem about `key`, located in the text when the key is there.
    pub fn problem(&self, key: Option<KeyPath>, message: impl Into<String>) -> Problem {
        let mut message = message.into();
        let location = key.as_ref().and_then(|k| self.locate(k));
        if let Some(k) = &key {
            if self.overridden.iter().any(|o| starts_with(k, o)) {
                message.push_str(" (set on the command line)");
            }
        }
        Problem {
            origin: self.origin.clone(),
            location,
            key,
            message,
        }
    }

    /// Line and column of the deepest part of `key` present in the text.
    pub fn locate(&self, key: &KeyPath) -> Option<(usize, usize)> {
        let doc = DeTable::parse(&self.text).ok()?;
        let mut span: Option<std::ops::Range<usize>> = None;
        let mut table: Option<&DeTable> = Some(doc.get_ref());
        let mut value: Option<&DeValue> = None;
        for seg in &key.0 {
            match seg {
                Seg::Key(k) => {
                    let t = match (table, value) {
                        (Some(t), _) => t,
                        (None, Some(DeValue::Table(t))) => t,
                        _ => break,
                    };
                    let Some((name, v)) = t.get_key_value(k.as_str()) else {
                        break;
                    };
                    span = Some(name.span());
                    value = Some(v.get_ref());
                    table = None;
                }
                Seg::Index(i) => {
                    let Some(DeValue::Array(a)) = value else {
                        break;
                    };
                    let Some(v) = a.get(*i) else { break };
                    span = Some(v.span());
                    value = Some(v.get_ref());
                    table = None;
                }
            }
        }
        span.map(|s| line_col(&self.text, s.start))
    }
}

fn starts_with(k: &KeyPath, prefix: &KeyPath) -> bool {
    k.0.len() >= prefix.0.len() && k.0[..prefix.0.len()] == prefix.0[..]
}

/// 1-based line and column (in characters) of byte `at`.
fn line_col(text: &str, at: usize) -> (usize, usize) {
    let before = &text[..at.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// Parses an experiment from `text` (named `origin` in messages) with
/// `overrides` (`key.path=value`, TOML values; a bare word is a string).
/// Returns the experiment or every problem found, each pointing at its key.
pub fn parse(
    origin: &str,
    text: &str,
    overrides: &[String],
) -> Result<(Experiment, Source), Problems> {
    let mut source = Source {
        origin: origin.to_string(),
        text: text.to_string(),
        overridden: Vec::new(),
    };
    if text.trim().is_empty() {
        return Err(Problems(vec![source.problem(None, "the file is empty; an experiment needs at least `name`, `arm`, `trajectory`, `accuracy`, `feedback` and `law`")]));
    }
    let mut table: Table = match text.parse() {
        Ok(t) => t,
        Err(e) => {
            let e: toml::de::Error = e;
            let location = e.span().map(|s| line_col(text, s.start));
            return Err(Problems(vec![Problem {
                origin: origin.to_string(),
                location,
                key: None,
                message: format!("not valid TOML: {}", e.message().trim()),
            }]));
        }
    };
    let mut problems = Vec::new();
    for o in overrides {
        match apply_override(&mut table, o) {
            Ok(path) => source.overridden.push(path),
            Err(msg) => problems.push(Problem {
                origin: "--set".into(),
                location: None,
                key: None,
                message: format!("`{o}`: {msg}"),
            }),
        }
    }
    if !problems.is_empty() {
        return Err(Problems(problems));
    }
    from_table(table, &source).map(|e| (e, source))
}

/// Parses `text` with `overrides` (as [`parse`]) and then `values`, each
/// set at its key path on the parsed document exactly as `--set` would set
/// it: what a sweep's scenario is. A problem caused by one of `values`
/// names its key.
pub(crate) fn parse_with_values(
    origin: &str,
    text: &str,
    overrides: &[String],
    values: &[(KeyPath, Value)],
) -> Result<(Experiment, Source), Problems> {
    let (_, source) = parse(origin, text, overrides)?;
    let mut table: Table = text
        .parse()
        .map_err(|_| Problems(vec![source.problem(None, "not valid TOML")]))?;
    for o in overrides {
        // Checked by `parse` above.
        let _ = apply_override(&mut table, o);
    }
    let mut problems = Vec::new();
    for (k, v) in values {
        match set_path(&mut table, &k.0, v.clone()) {
            // Not marked as set on the command line: the sweep set it, and
            // its problem names the key.
            Ok(()) => {}
            Err(msg) => problems.push(source.problem(
                Some(k.clone()),
                format!("cannot be set by the sweep: {msg}"),
            )),
        }
    }
    if !problems.is_empty() {
        return Err(Problems(problems));
    }
    from_table(table, &source).map(|e| (e, source))
}

/// Deserialises a parsed (and overridden) document.
fn from_table(table: Table, source: &Source) -> Result<Experiment, Problems> {
    let de = Value::Table(table);
    serde_path_to_error::deserialize::<_, Experiment>(de).map_err(|e| {
        let key = KeyPath::parse(&e.path().to_string()).filter(|k| !k.0.is_empty());
        let msg = clean_message(&e.inner().to_string());
        Problems(vec![source.problem(key, msg)])
    })
}

/// serde's messages, reworded where they would puzzle a user.
fn clean_message(m: &str) -> String {
    // The TOML value deserialiser appends "in `key`"; the problem names
    // the key already.
    let m: String = m
        .lines()
        .filter(|l| !l.trim_start().starts_with("in `"))
        .collect::<Vec<_>>()
        .join(" ");
    let m = m.trim();
    if let Some(rest) = m.strip_prefix("invalid type: ") {
        return format!("has the wrong type: {rest}");
    }
    if let Some(rest) = m.strip_prefix("unknown field ") {
        return format!("is not a known key here: unknown field {rest}");
    }
    if let Some(rest) = m.strip_prefix("missing field ") {
        return format!("is incomplete: missing key {rest}");
    }
    m.to_string()
}

/// Applies one `key.path=value` to the document; returns the path.
fn apply_override(table: &mut Table, o: &str) -> Result<KeyPath, String> {
    let (path, raw) = o
        .split_once('=')
        .ok_or_else(|| "expected `key.path=value`".to_string())?;
    let path = KeyPath::parse(path.trim()).ok_or_else(|| {
        format!(
            "`{}` is not a key path (keys separated by `.`, indices as `[2]`)",
            path.trim()
        )
    })?;
    let value = parse_value(raw.trim());
    set_path(table, &path.0, value).map(|()| path)
}

/// A TOML value (`1.5`, `[1, 2]`, `true`, `"x"`, `{ a = 1 }`); anything else
/// is taken as a string, so `--set arm.model=puma560` needs no quotes.
fn parse_value(raw: &str) -> Value {
    let doc = format!("v = {raw}");
    match doc.parse::<Table>() {
        Ok(mut t) => t.remove("v").unwrap_or(Value::String(raw.to_string())),
        Err(_) => Value::String(raw.to_string()),
    }
}

fn set_path(table: &mut Table, path: &[Seg], value: Value) -> Result<(), String> {
    let (first, rest) = path.split_first().ok_or("empty key path")?;
    let Seg::Key(k) = first else {
        return Err("a key path starts with a key".into());
    };
    if rest.is_empty() {
        table.insert(k.clone(), value);
        return Ok(());
    }
    let entry = table.entry(k.clone()).or_insert_with(|| match rest[0] {
        Seg::Key(_) => Value::Table(Table::new()),
        Seg::Index(_) => Value::Array(Vec::new()),
    });
    set_in_value(entry, k, rest, value)
}

fn set_in_value(v: &mut Value, name: &str, path: &[Seg], value: Value) -> Result<(), String> {
    match (&path[0], v) {
        (Seg::Key(_), Value::Table(t)) => set_path(t, path, value),
        (Seg::Index(i), Value::Array(a)) => {
            let len = a.len();
            let slot = a
                .get_mut(*i)
                .ok_or_else(|| format!("`{name}` has {len} entries, index {i} is out of range"))?;
            if path.len() == 1 {
                *slot = value;
                Ok(())
            } else {
                set_in_value(slot, name, &path[1..], value)
            }
        }
        (Seg::Key(k), _) => Err(format!("`{name}` is not a table, so it has no key `{k}`")),
        (Seg::Index(_), _) => Err(format!("`{name}` is not an array")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_paths_round_trip() {
        for s in ["a", "a.b", "part[1].methods[0]", "feedback.kp[3]"] {
            assert_eq!(KeyPath::parse(s).unwrap().to_string(), s);
        }
        for s in ["", "a..b", "a[x]", "a[1]b", ".a"] {
            assert!(KeyPath::parse(s).is_none(), "{s}");
        }
        // A digit segment is an index: the two spellings are one path.
        assert_eq!(
            KeyPath::parse("workspace.0.halfspace.1.offset_m"),
            KeyPath::parse("workspace[0].halfspace[1].offset_m")
        );
        assert_eq!(
            KeyPath::parse("a.2").unwrap().0,
            [Seg::Key("a".into()), Seg::Index(2)]
        );
    }

    #[test]
    fn overrides_edit_the_document() {
        let mut t: Table = "a = 1\n[b]\nc = [1, 2, 3]\n[[p]]\nk = 'x'\n"
            .parse()
            .unwrap();
        apply_override(&mut t, "b.c[1]=-5").unwrap();
        apply_override(&mut t, "b.d=hello").unwrap();
        apply_override(&mut t, "p[0].k=y").unwrap();
        apply_override(&mut t, "p.0.j=3").unwrap();
        assert_eq!(t["p"][0]["j"].as_integer(), Some(3));
        apply_override(&mut t, "n.m=2.5").unwrap();
        assert_eq!(t["b"]["c"][1].as_integer(), Some(-5));
        assert_eq!(t["b"]["d"].as_str(), Some("hello"));
        assert_eq!(t["p"][0]["k"].as_str(), Some("y"));
        assert_eq!(t["n"]["m"].as_float(), Some(2.5));
        assert!(apply_override(&mut t, "b.c[7]=1")
            .unwrap_err()
            .contains("out of range"));
        assert!(apply_override(&mut t, "a.x=1")
            .unwrap_err()
            .contains("not a table"));
        assert!(apply_override(&mut t, "novalue").is_err());
    }

    #[test]
    fn locate_finds_nested_keys() {
        let text =
            "name = 'x'\n\n[feedback]\nkp = [1, 2]\n\n[[part]]\nkey = 'a'\n[[part]]\nkey = 'b'\n";
        let s = Source {
            origin: "f.toml".into(),
            text: text.into(),
            overridden: vec![],
        };
        assert_eq!(
            s.locate(&KeyPath::parse("feedback.kp").unwrap()),
            Some((4, 1))
        );
        assert_eq!(
            s.locate(&KeyPath::parse("feedback.kp[1]").unwrap()),
            Some((4, 10))
        );
        assert_eq!(
            s.locate(&KeyPath::parse("part[1].key").unwrap()),
            Some((9, 1))
        );
    }
}
