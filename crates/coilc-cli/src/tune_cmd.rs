//! `coilc tune FILE`: parse the arguments, hand the search to the library
//! (`coilc::experiment::tune`), print its table and write the tuned file
//! and the candidates' CSV. Nothing here computes a result.

use std::fmt::Write as _;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use coilc::experiment::tune::{self, Grade, Trial, Tried, TuneOptions, TuneOutcome};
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

/// A plant's short name in the printed table: `simulated` or `draw I`
/// (the legend above the table gives the full names).
fn plant_short(i: usize) -> String {
    if i == 0 {
        "simulated".into()
    } else {
        format!("draw {i}")
    }
}

/// One candidate's columns: trials to μ, accuracy held, robot time,
/// violations, early stops, saturated samples, final max|e|, outcome — all
/// on its worst plant.
fn columns(t: &Tried) -> [String; 8] {
    match &t.trial {
        Trial::Ran(runs) => {
            let r = runs.row();
            [
                r.first_accurate_trial
                    .map_or("never".into(), |x| x.to_string()),
                match (r.first_accurate_trial, r.accuracy_lost_at_trial) {
                    (None, _) => "-".into(),
                    (Some(_), None) => "yes".into(),
                    (Some(_), Some(l)) => format!("lost at {l}"),
                },
                r.robot_time_s.map_or("-".into(), |x| format!("{x:.3}")),
                r.violations.to_string(),
                r.early_stops.to_string(),
                r.saturated_samples.to_string(),
                r.final_max_error_rad
                    .map_or("-".into(), |x| format!("{x:.4}")),
                match Grade::of(r) {
                    Grade::Holds => "reaches μ".into(),
                    Grade::Lost => format!(
                        "reaches μ, not accurate at trial {}",
                        r.accuracy_lost_at_trial.unwrap_or_default()
                    ),
                    _ => tune::limitation_of(r),
                },
            ]
        }
        Trial::Pruned(why) | Trial::Refused(why) => [
            "-".into(),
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

/// The worst plant's full name (CSV) and short name (table).
fn worst_plant(t: &Tried) -> (String, String) {
    match &t.trial {
        Trial::Ran(runs) => (runs.worst_plant().to_string(), plant_short(runs.worst())),
        _ => ("-".into(), "-".into()),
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
        "rank,law,verdict,worst_plant,first_accurate_trial,accuracy_lost_at_trial,robot_time_s,violations,early_stops,saturated_samples,final_max_error_rad,outcome\n",
    );
    for (rank, &i) in o.ranking().iter().enumerate() {
        let t = &o.tried[i];
        let c = columns(t);
        let lost = t
            .row()
            .and_then(|r| r.accuracy_lost_at_trial)
            .map_or(String::new(), |l| l.to_string());
        let fields = [
            c[0].clone(),
            lost,
            c[2].clone(),
            c[3].clone(),
            c[4].clone(),
            c[5].clone(),
            c[6].clone(),
            c[7].clone(),
        ];
        let _ = writeln!(
            s,
            "{},{},{},{},{}",
            rank + 1,
            csv_field(&t.candidate.label),
            csv_field(&t.verdict),
            csv_field(&worst_plant(t).0),
            fields
                .iter()
                .map(|x| csv_field(x))
                .collect::<Vec<_>>()
                .join(",")
        );
    }
    s
}

/// The plants' names when there is more than the simulated arm (the
/// legend of the table's short names).
fn plants_legend(o: &TuneOutcome) -> Option<String> {
    let runs = o.tried.iter().find_map(|t| match &t.trial {
        Trial::Ran(r) if r.plants().len() > 1 => Some(r),
        _ => None,
    })?;
    let names: Vec<String> = runs
        .plants()
        .iter()
        .enumerate()
        .map(|(i, p)| format!("{} = {}", plant_short(i), p.plant))
        .collect();
    Some(format!(
        "plants (each candidate scores as its worst): {}",
        names.join("; ")
    ))
}

fn print_table(out: &mut dyn Write, o: &TuneOutcome) -> Result<()> {
    if let Some(l) = plants_legend(o) {
        writeln!(out, "{l}")?;
    }
    writeln!(
        out,
        "{:>4}  {:<50} {:<24} {:<11} {:>7} {:>11} {:>9} {:>6} {:>5} {:>6} {:>9}  outcome",
        "rank",
        "law",
        "verdict",
        "worst plant",
        "trials",
        "accurate",
        "robot (s)",
        "viol.",
        "stops",
        "sat.",
        "max|e|"
    )?;
    let order = o.ranking();
    for (rank, &i) in order.iter().take(PRINTED_ROWS).enumerate() {
        let t = &o.tried[i];
        let c = columns(t);
        writeln!(
            out,
            "{:>4}  {:<50} {:<24} {:<11} {:>7} {:>11} {:>9} {:>6} {:>5} {:>6} {:>9}  {}",
            rank + 1,
            t.candidate.label,
            t.verdict,
            worst_plant(t).1,
            c[0],
            c[1],
            c[2],
            c[3],
            c[4],
            c[5],
            c[6],
            c[7]
        )?;
    }
    if order.len() > PRINTED_ROWS {
        writeln!(out, "… {} more candidates", order.len() - PRINTED_ROWS)?;
    }
    Ok(())
}

/// The tuned experiment as a file: comments saying what was tried and why
/// this law, then the complete experiment.
fn tuned_file(args: &TuneArgs, o: &TuneOutcome, method: &str, trials: usize) -> String {
    let mut s = String::new();
    let vary = if args.vary.is_some() {
        " (--vary feedback)"
    } else {
        ""
    };
    let plants = o
        .tried
        .iter()
        .find_map(|t| match &t.trial {
            Trial::Ran(r) => Some(r.plants().len()),
            _ => None,
        })
        .unwrap_or(1);
    let _ = writeln!(
        s,
        "# Tuned by `coilc tune` from {}{vary} for {method}: {} candidate laws tried",
        args.file.display(),
        o.tried.len()
    );
    let _ = writeln!(
        s,
        "# (D and PD signals, gains relative to the feedback, Q-filter cutoffs, tails),"
    );
    if plants > 1 {
        let _ = writeln!(
            s,
            "# each run for all {trials} trials on the simulated arm and the {} extreme",
            plants - 1
        );
        let _ = writeln!(s, "# [uncertainty] draws; a law scores as its worst plant.");
    } else {
        let _ = writeln!(
            s,
            "# each run for all {trials} trials on the simulated arm."
        );
    }
    match (o.best, o.closest) {
        (Some(i), _) => {
            let t = &o.tried[i];
            let c = columns(t);
            let _ = writeln!(
                s,
                "# Chosen: {} — accurate at trial {} (from 0) after {} s of robot time,",
                t.candidate.label, c[0], c[2]
            );
            match t.row().and_then(|r| r.accuracy_lost_at_trial) {
                None => {
                    let _ = writeln!(
                        s,
                        "# no sample outside the box, within mu in every later trial;"
                    );
                }
                Some(l) => {
                    let _ = writeln!(
                        s,
                        "# no sample outside the box, but not accurate at trial {l}: no candidate"
                    );
                    let _ = writeln!(s, "# stayed within mu after reaching it;");
                }
            }
            let _ = writeln!(
                s,
                "# the fewest trials to mu of those (ties by robot time). Verdict: {}.",
                t.verdict
            );
            if plants > 1 {
                let _ = writeln!(s, "# Worst plant: {}.", worst_plant(t).0);
            }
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
        tuned_file(&args, &outcome, method.as_str(), exp.run.trials).as_bytes(),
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
            let t = &outcome.tried[i];
            let held = match t.row().and_then(|r| r.accuracy_lost_at_trial) {
                None => ", stays within μ".to_string(),
                Some(l) => format!(", not accurate at trial {l}: no candidate stayed within μ"),
            };
            let plant = match &t.trial {
                Trial::Ran(r) if r.plants().len() > 1 => {
                    format!(", worst plant: {}", plant_short(r.worst()))
                }
                _ => String::new(),
            };
            writeln!(
                out,
                "chosen: {} ({} reaches μ at trial {}{held}{plant}); wrote {} and {}",
                t.candidate.label,
                method.as_str(),
                columns(t)[0],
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
