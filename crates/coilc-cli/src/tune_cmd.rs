//! `coilc tune FILE`: parse the arguments, hand the search to the library
//! (`coilc::experiment::tune`), print its table and write the tuned file
//! and the candidates' CSV. Nothing here computes a result.

use std::fmt::Write as _;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use coilc::experiment::tune::{self, Trial, Tried, TuneOptions, TuneOutcome};
use coilc::experiment::{self, Problems};

use crate::cli::{TuneArgs, MAX_OVERRIDES};

/// Rows of the candidates table printed (all are in the CSV).
const PRINTED_ROWS: usize = 15;

fn problems(p: Problems) -> anyhow::Error {
    anyhow::anyhow!("{p}")
}

/// Where the tuned file goes: `--out`, else `STEM.tuned.toml` beside FILE.
fn tuned_path(args: &TuneArgs) -> PathBuf {
    args.out.clone().unwrap_or_else(|| {
        let stem = args
            .file
            .file_stem()
            .map_or("experiment".into(), |s| s.to_string_lossy().to_string());
        args.file.with_file_name(format!("{stem}.tuned.toml"))
    })
}

fn csv_path(tuned: &Path) -> PathBuf {
    let stem = tuned
        .file_stem()
        .map_or("tuned".into(), |s| s.to_string_lossy().to_string());
    tuned.with_file_name(format!("{stem}.candidates.csv"))
}

/// Successes first (fewest trials, then robot time), then the rest by
/// their last trial's error.
fn ranking(o: &TuneOutcome) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..o.tried.len()).collect();
    let key = |t: &Tried| -> (u8, usize, f64) {
        match &t.trial {
            Trial::Ran(r) if t.succeeded() => (
                0,
                r.first_accurate_trial.unwrap_or(usize::MAX),
                r.robot_time_s.unwrap_or(f64::INFINITY),
            ),
            Trial::Ran(r) => (
                1,
                0,
                r.final_max_error_rad
                    .filter(|x| x.is_finite())
                    .unwrap_or(f64::INFINITY),
            ),
            Trial::Pruned(_) => (2, 0, 0.0),
            Trial::Refused(_) => (3, 0, 0.0),
        }
    };
    idx.sort_by(|&a, &b| {
        let (ka, kb) = (key(&o.tried[a]), key(&o.tried[b]));
        ka.0.cmp(&kb.0)
            .then(ka.1.cmp(&kb.1))
            .then(ka.2.total_cmp(&kb.2))
            .then(a.cmp(&b))
    });
    idx
}

/// One candidate's columns: trials to μ, robot time, violations, early
/// stops, saturated samples, final max|e|, outcome.
fn columns(t: &Tried) -> [String; 7] {
    match &t.trial {
        Trial::Ran(r) => [
            r.first_accurate_trial
                .map_or("never".into(), |x| x.to_string()),
            r.robot_time_s.map_or("-".into(), |x| format!("{x:.3}")),
            r.violations.to_string(),
            r.early_stops.to_string(),
            r.saturated_samples.to_string(),
            r.final_max_error_rad
                .map_or("-".into(), |x| format!("{x:.4}")),
            if t.succeeded() {
                "reaches μ".into()
            } else {
                tune::limitation_of(r)
            },
        ],
        Trial::Pruned(why) | Trial::Refused(why) => [
            "-".into(),
            "-".into(),
            "-".into(),
            "-".into(),
            "-".into(),
            "-".into(),
            why.replace('\n', " "),
        ],
    }
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn candidates_csv(o: &TuneOutcome) -> String {
    let mut s = String::from(
        "rank,law,verdict,first_accurate_trial,robot_time_s,violations,early_stops,saturated_samples,final_max_error_rad,outcome\n",
    );
    for (rank, &i) in ranking(o).iter().enumerate() {
        let t = &o.tried[i];
        let c = columns(t);
        let _ = writeln!(
            s,
            "{},{},{},{}",
            rank + 1,
            csv_field(&t.candidate.label),
            csv_field(&t.verdict),
            c.iter().map(|x| csv_field(x)).collect::<Vec<_>>().join(",")
        );
    }
    s
}

fn print_table(out: &mut dyn Write, o: &TuneOutcome) -> Result<()> {
    writeln!(
        out,
        "{:>4}  {:<50} {:<24} {:>7} {:>9} {:>6} {:>5} {:>6} {:>9}  outcome",
        "rank", "law", "verdict", "trials", "robot (s)", "viol.", "stops", "sat.", "max|e|"
    )?;
    let order = ranking(o);
    for (rank, &i) in order.iter().take(PRINTED_ROWS).enumerate() {
        let t = &o.tried[i];
        let c = columns(t);
        writeln!(
            out,
            "{:>4}  {:<50} {:<24} {:>7} {:>9} {:>6} {:>5} {:>6} {:>9}  {}",
            rank + 1,
            t.candidate.label,
            t.verdict,
            c[0],
            c[1],
            c[2],
            c[3],
            c[4],
            c[5],
            c[6]
        )?;
    }
    if order.len() > PRINTED_ROWS {
        writeln!(out, "… {} more candidates", order.len() - PRINTED_ROWS)?;
    }
    Ok(())
}

/// The tuned experiment as a file: comments saying what was tried and why
/// this law, then the complete experiment.
fn tuned_file(args: &TuneArgs, o: &TuneOutcome, method: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Tuned by `coilc tune` from {} for {method}: {} candidate laws tried",
        args.file.display(),
        o.tried.len()
    );
    let _ = writeln!(
        s,
        "# (D and PD signals, gains relative to the feedback, Q-filter cutoffs, tails),"
    );
    let _ = writeln!(
        s,
        "# each run on the simulated arm until its first accurate trial."
    );
    match (o.best, o.closest) {
        (Some(i), _) => {
            let t = &o.tried[i];
            let c = columns(t);
            let _ = writeln!(
                s,
                "# Chosen: {} — accurate at trial {} (from 0) after {} s of robot time,",
                t.candidate.label, c[0], c[1]
            );
            let _ = writeln!(
                s,
                "# no sample outside the box; the fewest trials to mu of all candidates"
            );
            let _ = writeln!(s, "# (ties by robot time). Verdict: {}.", t.verdict);
        }
        (None, Some(i)) => {
            let _ = writeln!(
                s,
                "# No candidate reached mu with 0 samples outside the box. Closest: {}",
                o.tried[i].candidate.label
            );
            if let Some(l) = o.limitation() {
                let _ = writeln!(s, "# Limited by: {l}");
            }
        }
        _ => {
            let _ = writeln!(s, "# No candidate ran; the law is unchanged.");
        }
    }
    let _ = writeln!(
        s,
        "# Every candidate: the .candidates.csv beside this file."
    );
    s.push('\n');
    s.push_str(&experiment::to_toml(&o.tuned));
    s
}

/// Runs `coilc tune`; `Ok(true)` when some candidate reached μ with no
/// sample outside the box (exit 0), `Ok(false)` when none did (exit 3).
pub fn run(args: TuneArgs, out: &mut dyn Write) -> Result<bool> {
    if args.set.len() > MAX_OVERRIDES {
        bail!("{} overrides; at most {MAX_OVERRIDES}", args.set.len());
    }
    let method: coilc::ilc::Method = args.method.parse().map_err(|_| {
        anyhow::anyhow!(
            "unknown method `{}`, expected one of standard, bea, coilc, coilc_braking",
            args.method
        )
    })?;
    let vary_feedback = match args.vary.as_deref() {
        None => false,
        Some("feedback") => true,
        Some(other) => bail!("`--vary {other}`: only `--vary feedback` is known"),
    };
    let (exp, src) = experiment::load_file(&args.file, &args.set).map_err(problems)?;
    let base = args
        .file
        .parent()
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
    let cancel = Arc::new(AtomicBool::new(false));
    {
        let c = Arc::clone(&cancel);
        // A second handler (a test harness's) is not an error worth failing for.
        let _ = ctrlc::set_handler(move || c.store(true, Ordering::Relaxed));
    }
    let opts = TuneOptions {
        method,
        threads: args.threads,
        vary_feedback,
        cancel: Some(&cancel),
    };
    let total = tune::candidates(&exp, vary_feedback).len();
    if !args.quiet {
        eprintln!(
            "coilc tune: {total} candidate laws for {method}",
            method = method.as_str()
        );
    }
    let quiet = args.quiet;
    let step = (total / 10).max(1);
    let outcome = tune::tune(&exp, &src, &base, &opts, |done, total| {
        // Whole lines (no `\r`): readable in a batch log as on a terminal.
        if !quiet && (done % step == 0 || done == total) {
            eprintln!("coilc tune: {done}/{total} candidates");
        }
    })
    .map_err(problems)?;
    print_table(out, &outcome)?;
    let tuned = tuned_path(&args);
    let csv = csv_path(&tuned);
    coilc::persist::write_atomic(
        &tuned,
        tuned_file(&args, &outcome, method.as_str()).as_bytes(),
    )
    .with_context(|| format!("writing {}", tuned.display()))?;
    coilc::persist::write_atomic(&csv, candidates_csv(&outcome).as_bytes())
        .with_context(|| format!("writing {}", csv.display()))?;
    if outcome.cancelled {
        writeln!(
            out,
            "interrupted: {} of {total} candidates ran",
            outcome.tried.len()
        )?;
    }
    match (outcome.best, outcome.closest) {
        (Some(i), _) => {
            writeln!(
                out,
                "chosen: {} ({} reaches μ at trial {}); wrote {} and {}",
                outcome.tried[i].candidate.label,
                method.as_str(),
                columns(&outcome.tried[i])[0],
                tuned.display(),
                csv.display()
            )?;
            Ok(true)
        }
        (None, closest) => {
            writeln!(
                out,
                "no candidate made {} reach μ with 0 samples outside the box within {} trials",
                method.as_str(),
                exp.run.trials
            )?;
            if let Some(i) = closest {
                writeln!(out, "closest: {}", outcome.tried[i].candidate.label)?;
            }
            if let Some(l) = outcome.limitation() {
                writeln!(out, "limited by: {l}")?;
            }
            writeln!(out, "wrote {} and {}", tuned.display(), csv.display())?;
            Ok(false)
        }
    }
}
