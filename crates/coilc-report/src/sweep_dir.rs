//! A sweep's results folder (what `coilc sweep FILE` and `coilc merge DIR…
//! --out DIR` write): a study over many scenarios, on all cores (`rayon`,
//! one scenario per task, its methods one after another) and, through a
//! shard `(I, N)`, on many machines.
//!
//! The folder:
//! - `sweep.json`: which sweep this is (a hash of the resolved base file
//!   and its overrides, the number of scenarios, the shard) — `--resume`
//!   and `merge` refuse a folder of another sweep;
//! - `scenarios.csv`: the journal. Each finished scenario's rows are
//!   appended in one write, flushed and synced, as it finishes; at the end
//!   (and on `--resume`, `merge`) it is rewritten atomically in scenario
//!   order, so that runs with different threads or shards give the same
//!   file;
//! - `provenance.json`: version, command line, date and wall time of the
//!   last run (or merge) — the only file that differs between two runs of
//!   the same sweep, however sharded;
//! - `summary.json`, `resolved.toml`, the figures and `report.html`, all
//!   computed from the journal alone and written atomically at the end;
//! - `scenario_NNNNNN/`: each method's last trial of the scenarios named in
//!   `sweep.keep_scenarios`, as CSV and `.npy` (rows samples, columns
//!   joints, SI units).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Mutex;

use anyhow::{anyhow, bail, Context, Result};
use coilc::experiment::{
    self, run_sweep, MethodRow, ScenarioInfo, ScenarioOutput, StudyOptions, StudyProgress, Sweep,
};
use coilc::ilc::TrialRecord;
use coilc::Signal;
use serde_json::{json, Value};

use crate::outdir::write_atomic;
use crate::provenance::{utc_now, Provenance};
use crate::report::table::Table;
use crate::results::{npy, num};
use crate::sweep_report;

/// The journal.
pub const JOURNAL: &str = "scenarios.csv";
/// Which sweep a folder holds.
pub const META: &str = "sweep.json";

/// The result columns after the swept parameters.
pub const RESULT_COLUMNS: [&str; 9] = [
    "method",
    "first_accurate_trial",
    "robot_time_s",
    "violations",
    "velocity_violations",
    "early_stops",
    "final_max_error_rad",
    "stalled",
    "status",
];

/// The result column after [`RESULT_COLUMNS`] when the base experiment has
/// `[[workspace]]` constraints: samples with a constrained point outside
/// its region, all trials (absent otherwise, so a sweep without them keeps
/// its journal).
pub const WORKSPACE_COLUMN: &str = "workspace_violations";

/// The journal's header: `scenario`, the swept keys, `redraws`, results
/// ([`RESULT_COLUMNS`], then [`WORKSPACE_COLUMN`] when `workspace`).
pub fn header(columns: &[String], workspace: bool) -> String {
    let mut h = String::from("scenario");
    for c in columns {
        h.push(',');
        h.push_str(&csv_field(c));
    }
    h.push_str(",redraws");
    for c in RESULT_COLUMNS {
        h.push(',');
        h.push_str(c);
    }
    if workspace {
        h.push(',');
        h.push_str(WORKSPACE_COLUMN);
    }
    h.push('\n');
    h
}

/// A CSV field, quoted when it holds a comma, a quote or a line break.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\"").replace(['\n', '\r'], " "))
    } else {
        s.to_string()
    }
}

/// Splits one CSV line (RFC 4180 quoting).
pub fn split_csv(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            ('"', true) => quoted = false,
            ('"', false) if cur.is_empty() => quoted = true,
            (',', false) => out.push(std::mem::take(&mut cur)),
            (c, _) => cur.push(c),
        }
    }
    out.push(cur);
    out
}

fn opt<T: ToString>(x: Option<T>) -> String {
    x.map_or_else(String::new, |v| v.to_string())
}

/// The journal lines of one scenario (with the [`WORKSPACE_COLUMN`] when
/// `workspace`).
pub fn rows_text(info: &ScenarioInfo, rows: &[MethodRow], workspace: bool) -> String {
    let mut s = String::new();
    for r in rows {
        let _ = write!(s, "{}", info.index);
        for v in &info.values {
            let _ = write!(s, ",{}", csv_field(v));
        }
        let _ = write!(
            s,
            ",{},{},{},{},{},{},{},{},{},{}",
            info.redraws,
            r.method,
            opt(r.first_accurate_trial),
            r.robot_time_s.map_or_else(String::new, num),
            r.violations,
            r.velocity_violations,
            r.early_stops,
            r.final_max_error_rad.map_or_else(String::new, num),
            r.stalled,
            csv_field(&r.status)
        );
        if workspace {
            let _ = write!(s, ",{}", r.workspace_violations);
        }
        s.push('\n');
    }
    s
}

/// What `sweep.json` holds.
fn meta(sweep: &Sweep, id: &str, shard: Option<(usize, usize)>) -> Value {
    json!({
        "format": 1,
        "name": sweep.base.name,
        "id": id,
        "scenarios": sweep.scenarios,
        "columns": sweep.columns(),
        "shard": shard.map(|(i, n)| json!([i, n])),
    })
}

fn pretty(v: &Value) -> String {
    let mut s = serde_json::to_string_pretty(v).unwrap_or_default();
    s.push('\n');
    s
}

/// The journal's complete scenarios (rows grouped by scenario index): a
/// line without its line break (a write cut by a kill) and a scenario with
/// fewer than `methods` rows are dropped.
fn read_journal(path: &Path, head: &str, methods: usize) -> Result<BTreeMap<usize, Vec<String>>> {
    let text = fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut lines = text.split_inclusive('\n');
    match lines.next() {
        Some(h) if h == head => {}
        _ => bail!(
            "{} does not start with this sweep's header; it belongs to another sweep",
            path.display()
        ),
    }
    let mut by: BTreeMap<usize, Vec<String>> = BTreeMap::new();
    for l in lines {
        if !l.ends_with('\n') {
            break;
        }
        let l = l.trim_end_matches(['\n', '\r']);
        let Some(i) = l.split(',').next().and_then(|x| x.parse::<usize>().ok()) else {
            continue;
        };
        by.entry(i).or_default().push(l.to_string());
    }
    by.retain(|_, v| v.len() == methods);
    Ok(by)
}

fn journal_text(head: &str, rows: &BTreeMap<usize, Vec<String>>) -> String {
    let mut s = String::from(head);
    for v in rows.values() {
        for l in v {
            s.push_str(l);
            s.push('\n');
        }
    }
    s
}

fn signal_npy(s: &Signal, rows: usize) -> Vec<u8> {
    npy(
        rows,
        s.dof(),
        (0..rows).flat_map(|k| s.sample(k).iter().copied()),
    )
}

/// Writes one kept scenario's per-sample files.
fn write_kept(dir: &Path, index: usize, kept: &[(String, TrialRecord)]) -> Result<()> {
    if kept.is_empty() {
        return Ok(());
    }
    let d = dir.join(format!("scenario_{index:06}"));
    fs::create_dir_all(&d).with_context(|| format!("creating {}", d.display()))?;
    for (m, r) in kept {
        let n = r.len();
        write_atomic(
            &d.join(format!("{m}_last_trial.csv")),
            crate::results::trial_csv(r).as_bytes(),
        )?;
        write_atomic(
            &d.join(format!("{m}_t_s.npy")),
            &npy(n, 1, r.t()[..n].iter().copied()),
        )?;
        write_atomic(&d.join(format!("{m}_q_rad.npy")), &signal_npy(r.q(), n))?;
        write_atomic(&d.join(format!("{m}_qd_rad_s.npy")), &signal_npy(r.qd(), n))?;
        write_atomic(&d.join(format!("{m}_u_Nm.npy")), &signal_npy(r.u(), n))?;
        write_atomic(&d.join(format!("{m}_e_rad.npy")), &signal_npy(r.e(), n))?;
    }
    Ok(())
}

/// How to run a sweep into its folder.
pub struct SweepOptions<'a> {
    /// The results folder (absent or empty, or with `resume` one this
    /// sweep's earlier run left).
    pub dir: &'a Path,
    /// Shard `(I, N)`: scenarios `i` with `i mod N = I`.
    pub shard: Option<(usize, usize)>,
    /// Continue the sweep in `dir` (a fresh folder starts it).
    pub resume: bool,
    /// Worker threads (default: all cores), 1 … 1024.
    pub threads: Option<usize>,
    /// Set from another thread to stop after the scenarios in flight.
    pub cancel: &'a AtomicBool,
    /// Called after each scenario (from worker threads, one call at a
    /// time).
    pub progress: &'a (dyn Fn(StudyProgress) + Sync),
    /// The command line (or the Python call), for `provenance.json`.
    pub command: &'a str,
}

/// What a sweep run did.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepDone {
    /// Scenarios this run ran.
    pub ran: usize,
    /// Scenarios of the shard in the journal now.
    pub finished: usize,
    /// Scenarios of the shard.
    pub mine: usize,
    /// Wall time, s.
    pub wall_s: f64,
    /// Of the scenarios this run ran, those with a failed method.
    pub failures: usize,
    /// Whether `cancel` ended it before every scenario ran.
    pub interrupted: bool,
    /// What `summary.json` holds (every finished scenario of the folder).
    pub summary: Value,
}

/// Runs `sweep` into `opts.dir` (journal, summary, figures, report).
pub fn run(sweep: &Sweep, opts: &SweepOptions) -> Result<SweepDone> {
    let shard = opts.shard;
    let resolved = experiment::to_toml(&sweep.base);
    let id = experiment::sha256_hex(format!("{resolved}\n{:?}", sweep.columns()).as_bytes());
    let base_plan = sweep.base_plan().map_err(|p| anyhow!("{p}"))?;
    let methods: Vec<String> = experiment::study::main_methods(&base_plan);
    let workspace = !base_plan.workspace.measured.is_empty();
    let head = header(&sweep.columns(), workspace);
    let meta_v = meta(sweep, &id, shard);
    let dir = opts.dir.to_path_buf();
    let journal = dir.join(JOURNAL);
    let mut done = BTreeMap::new();
    let empty = !dir.exists()
        || fs::read_dir(&dir)
            .map(|mut d| d.next().is_none())
            .unwrap_or(false);
    // `--resume` on a fresh folder starts the sweep (a requeued cluster
    // task and a first one run the same command).
    if opts.resume && !empty {
        let m: Value = fs::read_to_string(dir.join(META))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .with_context(|| {
                format!(
                    "--resume: {} holds no sweep ({META} missing or unreadable)",
                    dir.display()
                )
            })?;
        if m != meta_v {
            bail!(
                "--resume: {} holds another sweep (or another shard of it): its {META} differs",
                dir.display()
            );
        }
        if journal.exists() {
            done = read_journal(&journal, &head, methods.len())?;
        }
    } else if !opts.resume && !empty {
        bail!(
            "`{}` is not empty; choose another --out folder, or pass --resume to continue the sweep in it",
            dir.display()
        );
    }
    fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    write_atomic(&dir.join(META), pretty(&meta_v).as_bytes())?;
    write_atomic(&dir.join("resolved.toml"), resolved.as_bytes())?;
    // The journal as it was, less any half-written scenario.
    write_atomic(&journal, journal_text(&head, &done).as_bytes())?;

    let file = fs::OpenOptions::new()
        .append(true)
        .open(&journal)
        .with_context(|| format!("opening {}", journal.display()))?;
    let file = Mutex::new(file);
    let study = StudyOptions {
        threads: opts.threads,
        shard,
        skip: done.keys().copied().collect(),
        cancel: Some(opts.cancel),
    };
    let on_scenario = |s: ScenarioOutput| -> Result<()> {
        write_kept(&dir, s.info.index, &s.kept)?;
        let text = rows_text(&s.info, &s.rows, workspace);
        // One write per scenario, then flush and sync: a kill loses at
        // most the scenarios in flight.
        file.lock()
            .map_err(|_| anyhow!("journal lock poisoned"))
            .and_then(|mut f| {
                f.write_all(text.as_bytes())?;
                f.flush()?;
                f.sync_data()?;
                Ok(())
            })
            .with_context(|| format!("appending to {}", journal.display()))
    };
    let study = run_sweep(sweep, &study, on_scenario, opts.progress)?;
    let mine = &study.mine;
    let wall = study.wall_time_s;
    let rows = read_journal(&journal, &head, methods.len())?;
    let finished = mine.iter().filter(|i| rows.contains_key(i)).count();
    let summary = finish(&dir, &sweep.base.name, &head, &rows, sweep.scenarios, &id)?;
    Provenance {
        command: opts.command.to_string(),
        date: utc_now(),
        wall_time_s: wall,
    }
    .write(&dir)?;
    let ran = finished - mine.iter().filter(|i| done.contains_key(i)).count();
    Ok(SweepDone {
        ran,
        finished,
        mine: mine.len(),
        wall_s: wall,
        failures: study.failures,
        interrupted: study.cancelled && finished < mine.len(),
        summary,
    })
}

/// Rewrites the journal in scenario order and writes the summary, figures
/// and report, all from the journal's rows.
fn finish(
    dir: &Path,
    name: &str,
    head: &str,
    rows: &BTreeMap<usize, Vec<String>>,
    scenarios: usize,
    id: &str,
) -> Result<Value> {
    write_atomic(&dir.join(JOURNAL), journal_text(head, rows).as_bytes())?;
    let table = sweep_report::Journal::from_text(&journal_text(head, rows))?;
    let summary = sweep_report::summary(&table, name, scenarios, id);
    write_atomic(&dir.join("summary.json"), pretty(&summary).as_bytes())?;
    let resolved_path = dir.join("resolved.toml");
    let resolved = fs::read_to_string(&resolved_path)
        .with_context(|| format!("reading {}", resolved_path.display()))?;
    let (budget, settings) = sweep_report::settings(&resolved)
        .with_context(|| format!("reading {}", resolved_path.display()))?;
    let figs = crate::results::write_figures(dir, &sweep_report::figures(&table, budget))?;
    let head = sweep_report::Header {
        command: crate::provenance::cli_command(),
        date: utc_now(),
        settings,
    };
    let html = sweep_report::report_html(&table, &summary, &figs, &head);
    write_atomic(&dir.join("report.html"), html.as_bytes())?;
    Ok(summary)
}

/// Merges the folders `dirs` of every shard of one sweep into `out` (absent
/// or empty): the folder one unsharded run writes. Returns `(shards,
/// scenarios, summary.json's content)`; `command` goes into
/// `provenance.json`.
pub fn merge(dirs: &[PathBuf], out: &Path, command: &str) -> Result<(usize, usize, Value)> {
    let started = std::time::Instant::now();
    if dirs.is_empty() {
        bail!("merge needs the shard folders");
    }
    let mut metas = Vec::new();
    for d in dirs {
        let m: Value = fs::read_to_string(d.join(META))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .with_context(|| {
                format!(
                    "{}: no sweep here ({META} missing or unreadable)",
                    d.display()
                )
            })?;
        metas.push(m);
    }
    let first = &metas[0];
    let mut base = first.clone();
    base["shard"] = Value::Null;
    let n = first["shard"][1]
        .as_u64()
        .with_context(|| format!("{}: not a shard (run with --shard I/N)", dirs[0].display()))?
        as usize;
    let mut seen: BTreeMap<usize, &PathBuf> = BTreeMap::new();
    for (d, m) in dirs.iter().zip(&metas) {
        let mut b = m.clone();
        b["shard"] = Value::Null;
        if b != base {
            bail!(
                "{} holds another sweep than {} (their {META} differ)",
                d.display(),
                dirs[0].display()
            );
        }
        let (i, nn) = (m["shard"][0].as_u64(), m["shard"][1].as_u64());
        let (Some(i), Some(nn)) = (i, nn) else {
            bail!("{}: not a shard", d.display());
        };
        if nn as usize != n {
            bail!(
                "{} is shard {i} of {nn}, {} of {n}",
                d.display(),
                dirs[0].display()
            );
        }
        if let Some(other) = seen.insert(i as usize, d) {
            bail!(
                "shard {i}/{n} given twice: {} and {}",
                other.display(),
                d.display()
            );
        }
    }
    let missing: Vec<String> = (0..n)
        .filter(|i| !seen.contains_key(i))
        .map(|i| format!("{i}/{n}"))
        .collect();
    if !missing.is_empty() {
        bail!("missing shard(s): {}", missing.join(", "));
    }
    let columns: Vec<String> = base["columns"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|c| c.as_str().map(String::from))
                .collect()
        })
        .unwrap_or_default();
    // The shards' journals say whether the sweep has workspace constraints
    // (its column); each is checked against that header below.
    let first_head = fs::read_to_string(dirs[0].join(JOURNAL))
        .ok()
        .and_then(|t| t.split_inclusive('\n').next().map(str::to_string));
    let workspace = first_head.as_deref() == Some(header(&columns, true).as_str());
    let head = header(&columns, workspace);
    let scenarios = base["scenarios"].as_u64().unwrap_or(0) as usize;
    let mut rows = BTreeMap::new();
    for (&i, d) in &seen {
        let text = fs::read_to_string(d.join(JOURNAL))
            .with_context(|| format!("reading {}", d.join(JOURNAL).display()))?;
        let t = sweep_report::Journal::from_text(&text)?;
        let methods = t.methods().len().max(1);
        let part = read_journal(&d.join(JOURNAL), &head, methods)?;
        let expected = (0..scenarios).filter(|s| s % n == i).count();
        if part.len() != expected {
            bail!(
                "shard {i}/{n} in {} is unfinished: {} of {expected} scenarios (run it again with --resume)",
                d.display(),
                part.len()
            );
        }
        rows.extend(part);
    }
    let dir = out;
    if dir.exists()
        && fs::read_dir(dir)
            .map(|mut e| e.next().is_some())
            .unwrap_or(true)
    {
        bail!(
            "`{}` is not empty; merge writes a fresh folder",
            dir.display()
        );
    }
    fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    write_atomic(&dir.join(META), pretty(&base).as_bytes())?;
    let resolved = fs::read(dirs[0].join("resolved.toml"))
        .with_context(|| format!("reading {}", dirs[0].join("resolved.toml").display()))?;
    write_atomic(&dir.join("resolved.toml"), &resolved)?;
    for d in seen.values() {
        for e in fs::read_dir(d)?.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            if name.starts_with("scenario_") && e.path().is_dir() {
                let to = dir.join(&name);
                fs::create_dir_all(&to)?;
                for f in fs::read_dir(e.path())?.flatten() {
                    write_atomic(&to.join(f.file_name()), &fs::read(f.path())?)?;
                }
            }
        }
    }
    let name = base["name"].as_str().unwrap_or("sweep").to_string();
    let id = base["id"].as_str().unwrap_or("").to_string();
    let summary = finish(dir, &name, &head, &rows, scenarios, &id)?;
    Provenance {
        command: command.to_string(),
        date: utc_now(),
        wall_time_s: started.elapsed().as_secs_f64(),
    }
    .write(dir)?;
    Ok((n, rows.len(), summary))
}

/// The per-method table of a sweep's `summary.json` (what `coilc sweep`
/// prints at its end): scenarios, failed runs, the share that reached μ,
/// the median first accurate trial and robot time, samples outside the
/// box (and in how many scenarios), stalls; and, when the sweep has
/// `[[workspace]]` constraints, the samples outside them.
pub fn methods_table(summary: &Value) -> Table {
    let workspace = summary["methods"]
        .as_object()
        .is_some_and(|ms| ms.values().any(|v| v.get("workspace_violations").is_some()));
    let mut head = vec![
        "method",
        "scenarios",
        "failed",
        "accurate",
        "median first accurate trial",
        "median robot time (s)",
        "violations (samples outside box)",
        "scenarios with violations",
        "stalled",
    ];
    if workspace {
        head.push("workspace violations (samples outside)");
    }
    let mut t = Table::new(head);
    let cell = |v: &Value| match v {
        Value::Null => "-".to_string(),
        Value::Number(n) => n.as_f64().map_or_else(|| n.to_string(), num),
        other => other.to_string(),
    };
    if let Some(ms) = summary["methods"].as_object() {
        for (m, v) in ms {
            let mut row = vec![
                m.clone(),
                cell(&v["scenarios"]),
                cell(&v["failed"]),
                v["accurate_fraction"]
                    .as_f64()
                    // One decimal, as the report: 199 of 200 is 99.5 %, not
                    // a rounded "100 %".
                    .map_or_else(|| "-".into(), |f| format!("{:.1} %", 100.0 * f)),
                cell(&v["first_accurate_trial"]["median"]),
                v["robot_time_s"]["median"]
                    .as_f64()
                    .map_or_else(|| "-".into(), |x| format!("{x:.2}")),
                cell(&v["violations"]),
                cell(&v["scenarios_with_violations"]),
                cell(&v["stalled"]),
            ];
            if workspace {
                row.push(cell(&v["workspace_violations"]));
            }
            t.push_row(row);
        }
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn npy_header_is_numpy_format_1_0() {
        let b = npy(2, 3, (0..6).map(f64::from));
        assert_eq!(&b[..8], b"\x93NUMPY\x01\x00");
        let hl = u16::from_le_bytes([b[8], b[9]]) as usize;
        assert_eq!((10 + hl) % 64, 0);
        let h = std::str::from_utf8(&b[10..10 + hl]).unwrap();
        assert!(h.contains("'shape': (2, 3)") && h.ends_with('\n'));
        assert_eq!(b.len(), 10 + hl + 48);
        assert_eq!(
            f64::from_le_bytes(b[10 + hl + 40..].try_into().unwrap()),
            5.0
        );
    }

    #[test]
    fn csv_fields_round_trip() {
        let fields = ["a", "b,c", "say \"x\"", ""];
        let line: Vec<String> = fields.iter().map(|f| csv_field(f)).collect();
        assert_eq!(split_csv(&line.join(",")), fields);
    }

    #[test]
    fn the_methods_table_shows_each_methods_numbers() {
        let s = json!({"methods": {"coilc": {
            "scenarios": 4, "failed": 1, "accurate_fraction": 0.75,
            "first_accurate_trial": {"median": 3.0}, "robot_time_s": {"median": 12.345},
            "violations": 0, "scenarios_with_violations": 0, "stalled": 2,
        }}});
        let text = methods_table(&s).to_text();
        let row = text.lines().find(|l| l.starts_with("coilc")).unwrap();
        let cells: Vec<&str> = row.split_whitespace().collect();
        assert_eq!(
            cells,
            ["coilc", "4", "1", "75.0", "%", "3", "12.35", "0", "0", "2"]
        );
        let nearly = json!({"methods": {"coilc": {
            "scenarios": 200, "failed": 0, "accurate_fraction": 0.995,
            "first_accurate_trial": {"median": 11.0}, "robot_time_s": {"median": 29.3},
            "violations": 0, "scenarios_with_violations": 0, "stalled": 7,
        }}});
        let text = methods_table(&nearly).to_text();
        assert!(text.contains("99.5 %") && !text.contains("100"), "{text}");
    }
}
