//! Progress of a long command, on stderr: a bar on a terminal, and without
//! one (a batch job's log, a pipe) a whole line every few seconds —
//! `coilc sweep: 12/200 scenarios (6.0 %), 0.85 scenarios/s, ETA 3m41s,
//! 0 failed` — ending in a line break, never a carriage return, so that a
//! log file reads line by line.

use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{bail, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Where progress goes.
enum Sink {
    Bar(ProgressBar),
    Lines { every_s: f64, last: Mutex<Instant> },
    Nothing,
}

/// The progress of one command.
pub struct Progress {
    sink: Sink,
    what: &'static str,
    unit: &'static str,
    started: Instant,
}

/// A duration as `1h02m03s`, `3m41s` or `12s`.
pub fn duration_text(s: f64) -> String {
    if !s.is_finite() {
        return "?".into();
    }
    let t = s.round().max(0.0) as u64;
    let (h, m, sec) = (t / 3600, t % 3600 / 60, t % 60);
    if h > 0 {
        format!("{h}h{m:02}m{sec:02}s")
    } else if m > 0 {
        format!("{m}m{sec:02}s")
    } else {
        format!("{sec}s")
    }
}

/// One progress line (without the line break).
pub fn line(
    what: &str,
    unit: &str,
    done: usize,
    total: usize,
    elapsed_s: f64,
    failures: Option<usize>,
) -> String {
    let rate = if elapsed_s > 0.0 {
        done as f64 / elapsed_s
    } else {
        0.0
    };
    let eta = if rate > 0.0 {
        duration_text(total.saturating_sub(done) as f64 / rate)
    } else {
        "?".into()
    };
    let pct = if total > 0 {
        100.0 * done as f64 / total as f64
    } else {
        100.0
    };
    let mut s = format!(
        "{what}: {done}/{total} {unit} ({pct:.1} %), {rate:.3} {unit}/s, elapsed {}, ETA {eta}",
        duration_text(elapsed_s)
    );
    if let Some(f) = failures {
        s.push_str(&format!(", {f} failed"));
    }
    s
}

impl Progress {
    /// Progress of `what` (`coilc sweep`) counted in `unit` (`scenarios`):
    /// nothing when `quiet`, a bar when stderr is a terminal, else a line
    /// every `every_s` seconds.
    pub fn new(what: &'static str, unit: &'static str, quiet: bool, every_s: f64) -> Result<Self> {
        if !(every_s.is_finite() && every_s >= 0.0) {
            bail!("--progress-every must be a number of seconds ≥ 0, got {every_s}");
        }
        let sink = if quiet {
            Sink::Nothing
        } else if std::io::stderr().is_terminal() {
            let bar = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::stderr());
            bar.set_style(
                ProgressStyle::with_template(&format!(
                    "{{spinner}} [{{elapsed_precise}}] {{bar:40}} {{pos}}/{{len}} {unit} {{per_sec}} ETA {{eta}} {{msg}}"
                ))
                .expect("valid template"),
            );
            Sink::Bar(bar)
        } else {
            Sink::Lines {
                every_s,
                last: Mutex::new(Instant::now()),
            }
        };
        Ok(Self {
            sink,
            what,
            unit,
            started: Instant::now(),
        })
    }

    /// Reports `done` of `total` (`failures` when counted); called from
    /// worker threads.
    pub fn update(&self, done: usize, total: usize, failures: Option<usize>) {
        match &self.sink {
            Sink::Nothing => {}
            Sink::Bar(bar) => {
                bar.set_length(total as u64);
                bar.set_position(done as u64);
                if let Some(f) = failures.filter(|f| *f > 0) {
                    bar.set_message(format!("{f} failed"));
                }
            }
            Sink::Lines { every_s, last } => {
                let Ok(mut last) = last.lock() else { return };
                if last.elapsed().as_secs_f64() >= *every_s || done == total {
                    *last = Instant::now();
                    eprintln!(
                        "{}",
                        line(
                            self.what,
                            self.unit,
                            done,
                            total,
                            self.started.elapsed().as_secs_f64(),
                            failures
                        )
                    );
                }
            }
        }
    }

    /// Removes the bar (lines stay).
    pub fn finish(&self) {
        if let Sink::Bar(bar) = &self.sink {
            bar.finish_and_clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_has_counts_rate_eta_and_failures() {
        let l = line("coilc sweep", "scenarios", 30, 120, 60.0, Some(2));
        assert_eq!(
            l,
            "coilc sweep: 30/120 scenarios (25.0 %), 0.500 scenarios/s, elapsed 1m00s, ETA 3m00s, 2 failed"
        );
        assert!(!l.contains('\r') && !l.contains('\n'));
        // Nothing done yet: no rate, no ETA.
        assert!(line("coilc run", "trials", 0, 5, 0.0, None).ends_with("ETA ?"));
    }

    #[test]
    fn durations_read_as_hours_minutes_seconds() {
        assert_eq!(duration_text(12.4), "12s");
        assert_eq!(duration_text(221.0), "3m41s");
        assert_eq!(duration_text(3723.0), "1h02m03s");
    }
}
