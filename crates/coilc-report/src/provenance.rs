//! `provenance.json`: what made a results folder — the coilc version, the
//! command line, the date (UTC) and the wall time. These are the only
//! things in a folder that differ between two runs of the same experiment
//! (or the same sweep), so they live in this one file (and the report's
//! header line); every other file is a function of the inputs alone, and
//! two folders can be compared byte for byte without it.

use std::path::Path;

use anyhow::Result;
use serde_json::json;

use crate::outdir::write_atomic;

/// The file's name.
pub const PROVENANCE: &str = "provenance.json";

/// What made a folder.
#[derive(Debug, Clone, PartialEq)]
pub struct Provenance {
    /// The command line as typed (or the Python call).
    pub command: String,
    /// When the run ended, UTC, `YYYY-MM-DDTHH:MM:SSZ`.
    pub date: String,
    /// Wall time of the run, s.
    pub wall_time_s: f64,
}

impl Provenance {
    /// The file's text: `coilc_version`, `command`, `date`, `wall_time_s`.
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(&json!({
            "coilc_version": env!("CARGO_PKG_VERSION"),
            "command": self.command,
            "date": self.date,
            "wall_time_s": self.wall_time_s,
        }))
        .unwrap_or_default();
        s.push('\n');
        s
    }

    /// Writes `dir/provenance.json` atomically.
    pub fn write(&self, dir: &Path) -> Result<()> {
        write_atomic(&dir.join(PROVENANCE), self.to_json().as_bytes())
    }
}

/// This process's command line as typed, with the program named `coilc`
/// whatever path started it (no machine path in a results folder).
pub fn cli_command() -> String {
    command_line(std::iter::once("coilc".to_string()).chain(std::env::args().skip(1)))
}

/// A command line from its words, each quoted for a POSIX shell when it
/// needs it (empty, white space, quotes).
pub fn command_line(words: impl IntoIterator<Item = String>) -> String {
    words
        .into_iter()
        .map(|a| {
            if a.is_empty() || a.contains(|c: char| c.is_whitespace() || c == '"' || c == '\'') {
                format!("'{}'", a.replace('\'', "'\\''"))
            } else {
                a
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// The current UTC time as `YYYY-MM-DDTHH:MM:SSZ`.
pub fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs()) as i64;
    utc_of(secs)
}

/// `secs` since 1970-01-01T00:00:00Z as `YYYY-MM-DDTHH:MM:SSZ`
/// (civil-from-days, Howard Hinnant's algorithm; no time-zone database
/// needed).
pub fn utc_of(secs: i64) -> String {
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dates_match_known_instants() {
        assert_eq!(utc_of(0), "1970-01-01T00:00:00Z");
        // 2000-02-29 (a leap day of a century leap year), 12:34:56.
        assert_eq!(utc_of(951_827_696), "2000-02-29T12:34:56Z");
        assert_eq!(utc_of(-1), "1969-12-31T23:59:59Z");
    }

    #[test]
    fn command_words_are_quoted_when_a_shell_would_split_them() {
        let c = command_line(["coilc", "run", "--set", "a b", "it's", ""].map(String::from));
        assert_eq!(c, "coilc run --set 'a b' 'it'\\''s' ''");
    }
}
