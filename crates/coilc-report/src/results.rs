//! The writers: terminal tables, `summary.json`, CSV files, SVG figures and
//! `report.html`, all drawn from the plan and the outcome of a run (nothing
//! here computes a result). Files go into the run's staging folder through
//! [`write_atomic`].
//!
//! Names are the same everywhere: a sample outside the position box is a
//! *violation* (`violations` in JSON and CSV), a sample over a velocity
//! limit a *velocity violation*; every key and column carries its unit.

use std::fmt::Write as _;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Result;
use coilc::experiment::{
    InputFile, KeptTrials, Outcome, OutputSpec, Plan, PlanPart, RunResult, SampleFormat,
    INPUTS_DIR, MAIN_PART,
};
use coilc::ilc::convergence::ConvergenceVerdict;
use coilc::ilc::diagnostics::Diagnostic;
use coilc::ilc::metrics::TrialMetrics;
use coilc::ilc::{LearningLaw, LearningSignal, Method, TrialRecord, Weighting, Workspace};
use coilc::Signal;
use serde_json::{json, Value};

pub use crate::outdir::write_atomic;
use crate::plot::{
    self, Band, Figure, HLine, Panel, Series, Shape, Style, FIGURE_WIDTH, INK, LIMIT,
    WIDE_FIGURE_WIDTH,
};
use crate::provenance::Provenance;
use crate::report::html::{self, HtmlReport, Section};
use crate::report::table::Table;
use plotters::style::RGBColor;

/// What the writers draw from.
pub struct Ctx<'a> {
    /// The checked plan (settings, reference, box).
    pub plan: &'a Plan,
    /// What the run produced.
    pub outcome: &'a Outcome,
    /// The command line, for the report.
    pub command: String,
    /// When the run ended (UTC), for the report.
    pub date: String,
}

/// A number in its shortest round-trip form, with an exponent for very
/// small or large magnitudes (`7.355e-16`, not `0.0000000000000007355`).
pub fn num(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 || (1e-4..1e15).contains(&a) || !x.is_finite() {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// The part the comparison lives in: `main`, else the first part that is
/// not a study over δ.
fn main_part(plan: &Plan) -> Option<usize> {
    plan.parts
        .iter()
        .position(|p| p.key == MAIN_PART)
        .or_else(|| plan.parts.iter().position(|p| !p.delta_study))
}

/// The folder of one run: `DIR/METHOD` in the main part,
/// `DIR/PART/METHOD` in another, `DIR/PART/delta_D/METHOD` in a δ study.
pub fn run_dir(plan: &Plan, r: &RunResult) -> PathBuf {
    let part = &plan.parts[r.part];
    let m = r.method.as_str();
    if Some(r.part) == main_part(plan) {
        PathBuf::from(m)
    } else if part.delta_study {
        PathBuf::from(&part.key)
            .join(format!("delta_{:.3}", r.delta))
            .join(m)
    } else {
        PathBuf::from(&part.key).join(m)
    }
}

/// The columns of a per-sample file: `t_s`, `q*_rad`, `qd*_rad_s`,
/// `tau*_Nm`, `u*_Nm`, `e*_rad`, `yd*_rad` (the desired position, `q + e`).
pub fn trial_columns(dof: usize) -> Vec<String> {
    let mut c = vec!["t_s".to_string()];
    for (prefix, unit) in [
        ("q", "rad"),
        ("qd", "rad_s"),
        ("tau", "Nm"),
        ("u", "Nm"),
        ("e", "rad"),
        ("yd", "rad"),
    ] {
        c.extend((1..=dof).map(|j| format!("{prefix}{j}_{unit}")));
    }
    c
}

/// Row `k` of a per-sample file, in [`trial_columns`] order.
fn trial_row(r: &TrialRecord, k: usize) -> impl Iterator<Item = f64> + '_ {
    let yd = r
        .q()
        .sample(k)
        .iter()
        .zip(r.e().sample(k))
        .map(|(q, e)| q + e);
    std::iter::once(r.t()[k])
        .chain(
            [r.q(), r.qd(), r.tau(), r.u(), r.e()]
                .into_iter()
                .flat_map(move |s| s.sample(k).iter().copied()),
        )
        .chain(yd)
}

/// One row a sample, the [`trial_columns`], numbers in shortest
/// round-trip form.
pub fn trial_csv(r: &TrialRecord) -> String {
    let n = r.dof();
    let mut s = String::with_capacity(r.len() * n * 6 * 10);
    s.push_str(&trial_columns(n).join(","));
    s.push('\n');
    for k in 0..r.len() {
        for (i, v) in trial_row(r, k).enumerate() {
            if i > 0 {
                s.push(',');
            }
            s.push_str(&num(v));
        }
        s.push('\n');
    }
    s
}

/// The same numbers as [`trial_csv`] as an `.npy` array, one row a sample.
pub fn trial_npy(r: &TrialRecord) -> Vec<u8> {
    let cols = 1 + 6 * r.dof();
    npy(r.len(), cols, (0..r.len()).flat_map(|k| trial_row(r, k)))
}

/// An `.npy` file (format 1.0) of a `rows × cols` little-endian `f64`
/// array, row-major.
pub fn npy(rows: usize, cols: usize, data: impl Iterator<Item = f64>) -> Vec<u8> {
    let mut header =
        format!("{{'descr': '<f8', 'fortran_order': False, 'shape': ({rows}, {cols}), }}");
    // Magic (6) + version (2) + length (2) + header, padded with spaces and
    // ended by a line break to a multiple of 64 bytes.
    let total = (10 + header.len() + 1).div_ceil(64) * 64;
    while 10 + header.len() + 1 < total {
        header.push(' ');
    }
    header.push('\n');
    let mut out = Vec::with_capacity(total + rows * cols * 8);
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for x in data {
        out.extend_from_slice(&x.to_le_bytes());
    }
    out
}

/// One row a trial; the first row is trial `first` (0, or where a
/// resumed run began).
pub fn trials_csv(trials: &[TrialMetrics], first: usize) -> String {
    let n = trials.first().map_or(0, |m| m.max_error.len());
    let mut s = String::from(
        "trial,stop_time_s,stop_reason,max_error_rad,violations,velocity_violations,saturated_samples,min_bound_distance_rad",
    );
    for j in 1..=n {
        let _ = write!(s, ",max_e{j}_rad");
    }
    for j in 1..=n {
        let _ = write!(s, ",rms_e{j}_rad");
    }
    // Only with `[[workspace]]` constraints (a run without keeps its file).
    let workspace = trials
        .first()
        .is_some_and(|m| m.min_workspace_clearance_m.is_some());
    if workspace {
        s.push_str(",workspace_violations,min_workspace_clearance_m");
    }
    s.push('\n');
    for (l, m) in (first..).zip(trials) {
        let _ = write!(
            s,
            "{l},{},{},{},{},{},{},{}",
            num(m.stop_time),
            m.reason,
            num(m.max_error_norm),
            m.samples_outside,
            m.velocity_violations,
            m.saturated_samples,
            num(m.min_bound_distance)
        );
        for v in m.max_error.iter().chain(&m.rms_error) {
            let _ = write!(s, ",{}", num(*v));
        }
        if workspace {
            let c = m.min_workspace_clearance_m.unwrap_or(f64::NAN);
            let _ = write!(s, ",{},{}", m.workspace_samples_outside, num(c));
        }
        s.push('\n');
    }
    s
}

/// The learned feedforward as an `.npy` array, the columns of
/// [`input_csv`] (`t_s`, `u*_Nm`), one row an input interval.
pub fn input_npy(u: &Signal, h: f64) -> Vec<u8> {
    npy(
        u.samples(),
        1 + u.dof(),
        (0..u.samples())
            .flat_map(|k| std::iter::once(k as f64 * h).chain(u.sample(k).iter().copied())),
    )
}

/// The learned feedforward, one row an input interval: `t_s`, `u*_Nm`.
pub fn input_csv(u: &Signal, h: f64) -> String {
    let mut s = String::from("t_s");
    for j in 1..=u.dof() {
        let _ = write!(s, ",u{j}_Nm");
    }
    s.push('\n');
    for k in 0..u.samples() {
        s.push_str(&num(k as f64 * h));
        for v in u.sample(k) {
            let _ = write!(s, ",{}", num(*v));
        }
        s.push('\n');
    }
    s
}

fn violations(r: &RunResult) -> usize {
    r.outcome.trials.iter().map(|m| m.samples_outside).sum()
}

/// Samples with some constrained point outside its `[[workspace]]`
/// region, all trials.
fn workspace_violations(r: &RunResult) -> usize {
    r.outcome
        .trials
        .iter()
        .map(|m| m.workspace_samples_outside)
        .sum()
}

/// Per workspace constraint of `ws` (its order), the samples with its
/// point outside, all trials of `r`, keyed by `NAME@FRAME`.
fn workspace_violations_by_constraint(
    r: &RunResult,
    ws: &Workspace,
) -> serde_json::Map<String, Value> {
    ws.constraints()
        .enumerate()
        .map(|(i, c)| {
            let n: usize = r
                .outcome
                .trials
                .iter()
                .map(|m| m.workspace_outside.get(i).copied().unwrap_or(0))
                .sum();
            (c.tag().to_string(), json!(n))
        })
        .collect()
}

/// The workspace-violations cell of a methods table: the total, with the
/// count per constraint when there are several.
fn workspace_cell(r: &RunResult, ws: &Workspace) -> String {
    let total = workspace_violations(r).to_string();
    if ws.len() < 2 {
        return total;
    }
    let each: Vec<String> = workspace_violations_by_constraint(r, ws)
        .iter()
        .map(|(k, v)| format!("{k} {v}"))
        .collect();
    format!("{total} ({})", each.join(", "))
}

fn velocity_violations(r: &RunResult) -> usize {
    r.outcome.trials.iter().map(|m| m.velocity_violations).sum()
}

fn saturated(r: &RunResult) -> usize {
    r.outcome.trials.iter().map(|m| m.saturated_samples).sum()
}

fn early_stops(r: &RunResult) -> usize {
    r.outcome
        .trials
        .iter()
        .filter(|m| !m.reason.is_completed())
        .count()
}

fn fmt_opt(x: Option<usize>) -> String {
    x.map_or("never".into(), |v| v.to_string())
}

/// Smallest error drawn on a log axis, rad: a trial with exactly zero error
/// is drawn at the floor instead of failing the chart; the tables show the
/// value.
const LOG_FLOOR: f64 = 1e-12;

/// `(trial, f(metrics))` for every trial of a run, for charts.
fn per_trial(r: &RunResult, f: impl Fn(&TrialMetrics) -> f64) -> Vec<(f64, f64)> {
    trial_rows(r).map(|(l, m)| (l as f64, f(m))).collect()
}

/// `(trial index, metrics)` of every trial a run executed (a resumed run
/// starts at its saved trial).
fn trial_rows(r: &RunResult) -> impl Iterator<Item = (usize, &TrialMetrics)> {
    (r.outcome.first_trial..).zip(&r.outcome.trials)
}

fn runs_of<'a>(ctx: &'a Ctx, part: usize) -> Vec<&'a RunResult> {
    ctx.outcome.part(part).collect()
}

/// The terminal output: per part, a table with one row per trial and a
/// summary; per δ study, one row per δ.
pub fn print_tables(out: &mut dyn Write, ctx: &Ctx) -> Result<()> {
    for (pi, part) in ctx.plan.parts.iter().enumerate() {
        let rs = runs_of(ctx, pi);
        if rs.is_empty() {
            continue;
        }
        if part.delta_study {
            writeln!(out, "\n{}", part.title)?;
            write!(out, "{}", delta_table(ctx, part, &rs).to_text())?;
            continue;
        }
        writeln!(out, "\n{} — {}", part.title, law_name(&part.law))?;
        write!(out, "{}", trial_table(&rs).to_text())?;
        writeln!(out)?;
        write!(out, "{}", summary_table(ctx, part, &rs).to_text())?;
    }
    Ok(())
}

fn trial_table(rs: &[&RunResult]) -> Table {
    let mut header = vec!["trial".to_string()];
    for r in rs {
        let m = r.method.as_str();
        header.push(format!("S_l {m} (s)"));
        header.push(format!("max|e| {m} (rad)"));
        header.push(format!("stop {m}"));
    }
    let mut t = Table::new(header);
    let first = rs.iter().map(|r| r.outcome.first_trial).min().unwrap_or(0);
    let end = rs
        .iter()
        .map(|r| r.outcome.first_trial + r.outcome.trials.len())
        .max()
        .unwrap_or(0);
    for l in first..end {
        let mut row = vec![l.to_string()];
        for r in rs {
            match l
                .checked_sub(r.outcome.first_trial)
                .and_then(|i| r.outcome.trials.get(i))
            {
                Some(m) => {
                    row.push(format!("{:.3}", m.stop_time));
                    row.push(format!("{:.4}", m.max_error_norm));
                    row.push(m.reason.to_string());
                }
                None => row.extend(["-".to_string(), "-".to_string(), "-".to_string()]),
            }
        }
        t.push_row(row);
    }
    t
}

/// A diagnostic in one phrase: kind, value, and what it predicts.
pub fn diag_text(d: &Diagnostic) -> String {
    if let Some(v) = &d.verdict {
        return format!(
            "{} {:.4} (per-joint, exact estimate); verdict: {}",
            d.kind.as_str(),
            d.value,
            v.text()
        );
    }
    format!(
        "{} {:.4}, {}",
        d.kind.as_str(),
        d.value,
        if d.predicts_divergence {
            "diverges"
        } else if d.monotone {
            "monotone"
        } else {
            "not monotone"
        }
    )
}

/// Whether accuracy held after the first accurate trial: `yes`, `no (lost
/// at trial L)`, or `-` when no trial was accurate.
fn held_text(r: &RunResult) -> String {
    let s = &r.outcome.summary;
    match (s.first_accurate_trial, s.accuracy_lost_at_trial) {
        (None, _) => "-".into(),
        (Some(_), None) => "yes".into(),
        (Some(_), Some(l)) => format!("no (lost at trial {l})"),
    }
}

/// The last trial's `sup ‖e‖₂`, with its stop time and the fraction of `T`
/// it covers when it stopped early (its error covers `[0, S_l]` only).
fn final_text(r: &RunResult, duration: f64) -> String {
    match r.outcome.trials.last() {
        None => "-".into(),
        Some(m) if m.reason.is_completed() => format!("{:.4}", m.max_error_norm),
        Some(m) => format!(
            "{:.4} over [0, {:.3} s] ({:.1} % of T)",
            m.max_error_norm,
            m.stop_time,
            100.0 * m.stop_time / duration
        ),
    }
}

fn summary_table(ctx: &Ctx, part: &PlanPart, rs: &[&RunResult]) -> Table {
    let ws = &ctx.plan.workspace.measured;
    let mut head = vec![
        "method",
        "status",
        "first accurate trial",
        "stayed accurate",
        "robot time Σ S_l (s)",
        "violations (samples outside box)",
    ];
    // Only with `[[workspace]]` constraints: a table without keeps its shape.
    if !ws.is_empty() {
        head.push("workspace violations (samples outside)");
    }
    head.extend([
        "velocity violations",
        "samples saturated",
        "final max|e| (rad)",
        "diagnostic",
    ]);
    let mut t = Table::new(head);
    let duration = ctx.plan.reference.grid().duration();
    for r in rs {
        let s = &r.outcome.summary;
        let mut row = vec![
            r.method.as_str().to_string(),
            r.outcome.status.to_string(),
            fmt_opt(s.first_accurate_trial),
            held_text(r),
            s.robot_time_s.map_or("-".into(), |v| format!("{v:.3}")),
            violations(r).to_string(),
        ];
        if !ws.is_empty() {
            row.push(workspace_cell(r, ws));
        }
        row.extend([
            velocity_violations(r).to_string(),
            saturated(r).to_string(),
            final_text(r, duration),
            diag_text(&part.diagnostic),
        ]);
        t.push_row(row);
    }
    t.caption(format!(
        "μ = {} rad, ε = {} rad; trials counted from 0 (the paper counts iterations from 1); \
         a trial is accurate only if it ran to T = {} s",
        ctx.plan.mu,
        ctx.plan.eps(),
        duration
    ))
}

fn delta_table(ctx: &Ctx, part: &PlanPart, rs: &[&RunResult]) -> Table {
    let ws = &ctx.plan.workspace.measured;
    let mut head = vec![
        "method",
        "δ (rad)",
        "ε (rad)",
        "status",
        "first accurate trial",
        "stayed accurate",
        "robot time Σ S_l (s)",
        "violations (samples outside box)",
    ];
    if !ws.is_empty() {
        head.push("workspace violations (samples outside)");
    }
    let mut t = Table::new(head);
    let mut sorted: Vec<&&RunResult> = rs.iter().collect();
    sorted.sort_by(|a, b| a.eps.total_cmp(&b.eps));
    for r in sorted {
        let mut row = vec![
            r.method.as_str().to_string(),
            format!("{:.3}", r.delta),
            format!("{:.3}", r.eps),
            r.outcome.status.to_string(),
            fmt_opt(r.outcome.summary.first_accurate_trial),
            held_text(r),
            r.outcome
                .summary
                .robot_time_s
                .map_or("-".into(), |v| format!("{v:.3}")),
            violations(r).to_string(),
        ];
        if !ws.is_empty() {
            row.push(workspace_cell(r, ws));
        }
        t.push_row(row);
    }
    t.caption(format!(
        "{} — {}; μ = {} rad",
        part.title,
        law_name(&part.law),
        ctx.plan.mu
    ))
}

/// A readable name of a learning law.
pub fn law_name(law: &LearningLaw) -> String {
    let sig = match &law.signal {
        LearningSignal::D { gd } => format!("D-type, Γd = {}", fmt_vec(gd)),
        LearningSignal::Pd { gp, gd } => {
            format!("PD-type, Γp = {}, Γd = {}", fmt_vec(gp), fmt_vec(gd))
        }
        LearningSignal::Acceleration { ga } => format!("acceleration error, Γa = {}", fmt_vec(ga)),
    };
    let w = match law.weighting {
        Weighting::Constant => "constant weighting",
        Weighting::ModelBased => "L = M̂(q)·Γ",
    };
    format!("{sig}, {w}, lead {}, γ = {}", law.lead, law.gamma)
}

/// One number when every joint has the same value, else the list.
fn fmt_vec(v: &[f64]) -> String {
    match v.first() {
        Some(&x) if v.iter().all(|y| *y == x) => format!("{x}"),
        _ => format!("{v:?}"),
    }
}

fn diagnostic_json(d: &Diagnostic) -> Value {
    json!({
        "kind": d.kind.as_str(),
        "value": d.value,
        "predicts_divergence": d.predicts_divergence,
        "monotone": d.monotone,
        "warning": d.warning(),
        "verdict": d.verdict.as_ref().map(verdict_json),
        "joints": d.joints.iter().map(|j| json!({
            "joint": j.joint + 1,
            "asymptotic_factor": j.asymptotic,
            "monotone_factor": j.monotone_factor,
            "monotone_omega_rad_s": j.monotone_omega,
            "continuous_factor": j.continuous_factor,
            "continuous_omega_rad_s": j.continuous_omega,
        })).collect::<Vec<_>>(),
    })
}

fn verdict_json(v: &ConvergenceVerdict) -> Value {
    let f = &v.frequency;
    json!({
        "kind": v.kind.as_str(),
        "text": v.text(),
        "plant": v.plant,
        "trials": v.trials,
        "growth": finite_or_null(v.growth),
        "peak_trial": v.peak_trial,
        "diverged_at_trial": v.diverged_at,
        "predicted_max_error_rad": v.predicted_errors.iter().map(|e| finite_or_null(*e)).collect::<Vec<_>>(),
        "frequency": {
            "factor": finite_or_null(f.factor),
            "omega_rad_s": f.omega_rad_s,
            "time_s": f.time_s,
            "joint": f.joint + 1,
            "band_rad_s": f.band_rad_s.map(|(lo, hi)| [lo, hi]),
        },
    })
}

/// A JSON number, or null for a non-finite value (JSON has no infinity).
fn finite_or_null(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::Null
    }
}

fn law_json(law: &LearningLaw) -> Value {
    let (kind, gains) = match &law.signal {
        LearningSignal::D { gd } => ("d", json!({ "gd": gd })),
        LearningSignal::Pd { gp, gd } => ("pd", json!({ "gp": gp, "gd": gd })),
        LearningSignal::Acceleration { ga } => ("acceleration", json!({ "ga": ga })),
    };
    json!({
        "description": law_name(law),
        "signal": kind,
        "gains": gains,
        "weighting": match law.weighting { Weighting::Constant => "constant", Weighting::ModelBased => "model_based" },
        "gamma": law.gamma,
        "lead": law.lead,
        "q_filter_cutoff_hz": law.q_filter.as_ref().map(|q| q.cutoff_hz),
        "torque_limit_Nm": law.torque_limit,
        "after_stop": format!("{:?}", law.after_stop).to_lowercase(),
    })
}

/// A model's source as the file names it.
fn source_name(model: &Option<String>, urdf: &Option<PathBuf>, table: bool) -> String {
    match (model, urdf) {
        (Some(m), _) => m.clone(),
        (None, Some(u)) => format!("URDF {}", u.display()),
        _ if table => "DH table in the file".into(),
        _ => "the simulated arm without its payload".into(),
    }
}

fn settings_json(ctx: &Ctx, part: &PlanPart) -> Value {
    let p = ctx.plan;
    let e = &p.resolved;
    let l = &e.limits;
    let velocity = p.bounds.qd_max();
    json!({
        "arm": {
            "model": source_name(&e.arm.model, &e.arm.urdf, e.arm.table.is_some()),
            "simulated_model": p.truth.name(),
            "friction": e.arm.friction,
            "armature": e.arm.armature,
            "coulomb": { "law": format!("{:?}", e.arm.coulomb.law).to_lowercase(), "v_s_rad_s": e.arm.coulomb.v_s_rad_s },
            "payload": e.arm.payload.as_ref().map(|p| json!({ "mass_kg": p.mass_kg, "position_m": p.position_m, "inertia_kg_m2": p.inertia_kg_m2 })),
        },
        "estimate": {
            "model": source_name(&e.estimate.model, &e.estimate.urdf, e.estimate.table.is_some()),
            "name": p.estimate.name(),
        },
        "controller": {
            "law": "computed torque on the estimate: τ = M̂(q)(q̈_d + Kd ė + Kp e) + ĉ + ĝ + u",
            "kp": p.controller.kp,
            "kd": p.controller.kd,
        },
        "learning_law": law_json(&part.law),
        "diagnostic": diagnostic_json(&part.diagnostic),
        "h_s": p.reference.grid().h(),
        "duration_s": p.reference.grid().duration(),
        "substeps": p.sim.substeps,
        "event_tolerance_s": p.sim.event_tolerance,
        "mu_rad": p.mu,
        "delta_rad": p.delta,
        "eps_rad": p.eps(),
        "trials": e.run.trials,
        "limits": {
            "coordinates": "as written in the experiment file: q_file = q_model + joint_offset_rad",
            "joint_offset_rad": p.offset,
            "position_min_rad": l.position_min_rad,
            "position_max_rad": l.position_max_rad,
            "velocity_rad_s": l.velocity_rad_s,
            "torque_nm": l.torque_nm,
            "desired_min_rad": l.desired_min_rad,
            "desired_max_rad": l.desired_max_rad,
            "coilc_stops_on_velocity": l.coilc_stops_on_velocity,
        },
        "box_q_min_rad": p.bounds.q_min(),
        "box_q_max_rad": p.bounds.q_max(),
        "box_qd_max_rad_s": velocity,
        "trajectory": serde_json::to_value(&e.trajectory).unwrap_or(Value::Null),
    })
}

/// One method's numbers in `summary.json`; with workspace constraints
/// (`ws` not empty) also `workspace_violations`, the count per constraint
/// and, per trial, the samples outside and `min_workspace_clearance_m`.
fn method_json(r: &RunResult, duration: f64, ws: &Workspace) -> Value {
    let s = &r.outcome.summary;
    let last = r.outcome.trials.last();
    let mut v = json!({
        "status": r.outcome.status.to_string(),
        "diverged": r.outcome.status.diverged(),
        "first_accurate_trial": s.first_accurate_trial,
        "stayed_accurate": s.stayed_accurate,
        "accuracy_lost_at_trial": s.accuracy_lost_at_trial,
        "robot_time_s": s.robot_time_s,
        "violations": violations(r),
        "velocity_violations": velocity_violations(r),
        "saturated_samples": saturated(r),
        "early_stops": early_stops(r),
        "total_time_s": s.total_time_s,
        // A stopped trial's error covers [0, S_l] only: never alone.
        "final_max_error_rad": last.map(|m| m.max_error_norm),
        "final_stop_time_s": last.map(|m| m.stop_time),
        "final_fraction_of_T": last.map(|m| m.stop_time / duration),
        "final_stop_reason": last.map(|m| m.reason.to_string()),
        "first_trial": r.outcome.first_trial,
        "trials": trial_rows(r).map(|(l, m)| json!({
            "trial": l,
            "stop_time_s": m.stop_time,
            "stop_reason": m.reason.to_string(),
            "max_error_rad": m.max_error_norm,
            "violations": m.samples_outside,
            "velocity_violations": m.velocity_violations,
            "saturated_samples": m.saturated_samples,
            "min_bound_distance_rad": m.min_bound_distance,
        })).collect::<Vec<_>>(),
    });
    // Only with `[[workspace]]` constraints: a run without keeps its keys.
    if !ws.is_empty() {
        v["workspace_violations"] = json!(workspace_violations(r));
        v["workspace_violations_by_constraint"] =
            Value::Object(workspace_violations_by_constraint(r, ws));
        if let Some(trials) = v["trials"].as_array_mut() {
            for (t, m) in trials.iter_mut().zip(&r.outcome.trials) {
                t["workspace_violations"] = json!(m.workspace_samples_outside);
                // A NaN clearance (a non-finite state) is null, as every
                // non-finite number in the file.
                t["min_workspace_clearance_m"] = json!(m.min_workspace_clearance_m);
            }
        }
    }
    v
}

/// `summary.json`: the main part's `settings` and `methods` at the top;
/// every other part under its key (`{title, settings, methods}`, or for a
/// δ study an array of runs with `method`, `delta_rad`, `eps_rad`).
pub fn summary(ctx: &Ctx) -> Value {
    let p = ctx.plan;
    let mut s = json!({
        "experiment": p.resolved.name,
        "description": p.resolved.description,
        "inputs": p.inputs.iter().map(|f| json!({
            "key": f.key,
            "path": f.path,
            "sha256": f.sha256,
        })).collect::<Vec<_>>(),
    });
    let main = main_part(p);
    let duration = p.reference.grid().duration();
    let ws = &p.workspace.measured;
    for (pi, part) in p.parts.iter().enumerate() {
        let rs = runs_of(ctx, pi);
        let methods: serde_json::Map<String, Value> = rs
            .iter()
            .map(|r| (r.method.as_str().to_string(), method_json(r, duration, ws)))
            .collect();
        if Some(pi) == main {
            s["settings"] = settings_json(ctx, part);
            s["methods"] = Value::Object(methods);
        } else if part.delta_study {
            let mut v: Vec<&RunResult> = rs;
            v.sort_by(|a, b| a.eps.total_cmp(&b.eps));
            s[part.key.as_str()] = Value::Array(
                v.iter()
                    .map(|r| {
                        let mut m = method_json(r, duration, ws);
                        m["method"] = json!(r.method.as_str());
                        m["delta_rad"] = json!(r.delta);
                        m["eps_rad"] = json!(r.eps);
                        m
                    })
                    .collect(),
            );
        } else {
            s[part.key.as_str()] = json!({
                "title": part.title,
                "settings": settings_json(ctx, part),
                "methods": methods,
            });
        }
    }
    s
}

/// The manifest that marks a results folder as coilc's (deterministic:
/// the version and date are in [`crate::provenance`]).
pub fn manifest(ctx: &Ctx) -> String {
    serde_json::to_string_pretty(&json!({
        "written_by": "coilc",
        "experiment": ctx.plan.resolved.name,
    }))
    .unwrap_or_default()
}

/// Writes run `r`'s per-sample files into its folder `d`, as `[output]`
/// says: none, or every kept trial as `trial_LLL.csv` or `trial_LLL.npy`
/// (with the columns named in `trial_columns.txt`).
fn write_trials(d: &Path, r: &RunResult, output: &OutputSpec) -> Result<()> {
    if output.trials == KeptTrials::None {
        return Ok(());
    }
    for k in &r.kept {
        match output.format {
            SampleFormat::Csv => write_atomic(
                &d.join(format!("trial_{:03}.csv", k.trial)),
                trial_csv(&k.record).as_bytes(),
            )?,
            SampleFormat::Npy => write_atomic(
                &d.join(format!("trial_{:03}.npy", k.trial)),
                &trial_npy(&k.record),
            )?,
        }
    }
    if output.format == SampleFormat::Npy && !r.kept.is_empty() {
        let cols = trial_columns(r.kept[0].record.dof()).join("\n") + "\n";
        write_atomic(&d.join("trial_columns.txt"), cols.as_bytes())?;
    }
    Ok(())
}

/// Copies the files the experiment read into `dir/inputs/` (where
/// `resolved.toml` names them) with `inputs/SHA256SUMS` (the format of
/// `sha256sum -c`).
fn write_inputs(dir: &Path, inputs: &[InputFile]) -> Result<()> {
    let mut sums = String::new();
    let mut written: Vec<&Path> = Vec::new();
    for f in inputs {
        if written.contains(&f.path.as_path()) {
            continue;
        }
        written.push(&f.path);
        let path = dir.join(&f.path);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent)?;
        }
        write_atomic(&path, &f.bytes)?;
        let name = f
            .path
            .file_name()
            .map(|n| n.to_string_lossy())
            .unwrap_or_default();
        let _ = writeln!(sums, "{}  {name}", f.sha256);
    }
    if !sums.is_empty() {
        write_atomic(&dir.join(INPUTS_DIR).join("SHA256SUMS"), sums.as_bytes())?;
    }
    Ok(())
}

/// Writes every file of a run into `dir`.
pub fn write_all(dir: &Path, ctx: &Ctx) -> Result<()> {
    let p = ctx.plan;
    for r in &ctx.outcome.runs {
        let d = dir.join(run_dir(p, r));
        std::fs::create_dir_all(&d)?;
        write_atomic(
            &d.join("trials.csv"),
            trials_csv(&r.outcome.trials, r.outcome.first_trial).as_bytes(),
        )?;
        let h = p.reference.grid().h();
        match p.resolved.output.format {
            SampleFormat::Csv => write_atomic(
                &d.join("learned_input.csv"),
                input_csv(&r.outcome.u, h).as_bytes(),
            )?,
            SampleFormat::Npy => {
                write_atomic(&d.join("learned_input.npy"), &input_npy(&r.outcome.u, h))?;
                let cols: String = std::iter::once("t_s".to_string())
                    .chain((1..=r.outcome.u.dof()).map(|j| format!("u{j}_Nm")))
                    .map(|c| c + "\n")
                    .collect();
                write_atomic(&d.join("learned_input_columns.txt"), cols.as_bytes())?;
            }
        }
        write_trials(&d, r, &p.resolved.output)?;
    }
    write_inputs(dir, &p.inputs)?;
    let text = serde_json::to_string_pretty(&summary(ctx))?;
    write_atomic(&dir.join("summary.json"), text.as_bytes())?;
    write_atomic(
        &dir.join("resolved.toml"),
        coilc::experiment::to_toml(&p.resolved).as_bytes(),
    )?;
    let figures = write_figures(dir, &figures(ctx))?;
    let html = report_html(ctx, &figures);
    write_atomic(&dir.join("report.html"), html.as_bytes())?;
    Provenance {
        command: ctx.command.clone(),
        date: ctx.date.clone(),
        wall_time_s: ctx.outcome.wall_time_s,
    }
    .write(dir)
}

fn method_color(m: Method) -> RGBColor {
    plot::color(m.as_str())
}

/// The joint whose limit COILC's trials stopped on most often (0-based), or
/// joint 2 (index 1, the paper's link 2) when none did.
fn stopping_joint(rs: &[&RunResult], dof: usize) -> usize {
    let mut count = vec![0usize; dof];
    for r in rs.iter().filter(|r| r.method == Method::Coilc) {
        for m in &r.outcome.trials {
            if let Some(j) = m.reason.joint().filter(|j| *j < dof) {
                count[j] += 1;
            }
        }
    }
    match count.iter().enumerate().max_by_key(|(_, c)| **c) {
        Some((j, c)) if *c > 0 => j,
        _ => 1.min(dof - 1),
    }
}

/// Whether the run is one of the paper's experiments (`paper`, `paper-pd`
/// by name): only those carry the paper's figure numbers in their figure
/// titles and file names (`fig5_link2_trajectories.svg`); every other run
/// gets descriptive ones (`joint2_trajectories.svg`), so a report about a
/// user's arm does not claim to be the paper's figure.
pub fn is_paper(plan: &Plan) -> bool {
    matches!(plan.resolved.name.as_str(), "paper" | "paper-pd")
}

/// `(paper name, descriptive name)` chosen by [`is_paper`].
fn pick<'a>(paper: bool, numbered: &'a str, plain: &'a str) -> &'a str {
    if paper {
        numbered
    } else {
        plain
    }
}

/// The trials of `rs` that stopped before T, at `(x(l, m), y(m))`: a
/// stopped trial's error covers `[0, S_l]` only, so every figure with
/// per-trial values rings them (a dip below μ is not accuracy).
fn stopped(
    rs: &[&RunResult],
    x: impl Fn(&RunResult, usize) -> f64,
    y: impl Fn(&TrialMetrics) -> f64,
) -> Option<Series> {
    let pts: Vec<(f64, f64)> = rs
        .iter()
        .flat_map(|r| {
            trial_rows(r)
                .filter(|(_, m)| !m.reason.is_completed())
                .map(|(l, m)| (x(r, l), y(m)))
                .collect::<Vec<_>>()
        })
        .collect();
    (!pts.is_empty()).then(|| {
        Series::new("stopped before T", pts, Style::Markers)
            .color(INK)
            .shape(Shape::Ring)
    })
}

/// `x(r, l)` for a per-trial axis: the trial index.
fn trial_x(_: &RunResult, l: usize) -> f64 {
    l as f64
}

/// A panel with `f(metrics)` per trial of every run in `rs`, stopped
/// trials ringed; `name` labels each run's series.
fn per_trial_panel(
    panel: Panel,
    rs: &[&RunResult],
    name: impl Fn(&RunResult) -> String,
    color: impl Fn(&RunResult) -> Option<RGBColor>,
    f: impl Fn(&TrialMetrics) -> f64 + Copy,
) -> Panel {
    let mut panel = panel.integer_x();
    for r in rs {
        let s = Series::new(name(r), per_trial(r, f), Style::LineMarkers);
        panel = panel.series(match color(r) {
            Some(c) => s.color(c),
            None => s,
        });
    }
    match stopped(rs, trial_x, f) {
        Some(s) => panel.series(s),
        None => panel,
    }
}

fn err_floor(m: &TrialMetrics) -> f64 {
    m.max_error_norm.max(LOG_FLOOR)
}

fn method_name(r: &RunResult) -> String {
    r.method.as_str().to_string()
}

fn method_col(r: &RunResult) -> Option<RGBColor> {
    Some(method_color(r.method))
}

/// The transient-growth figure (the paper's Fig. 1).
fn transient_figure(ctx: &Ctx, pi: usize, paper: bool) -> Figure {
    let p = ctx.plan;
    let tg = runs_of(ctx, pi);
    let a = per_trial_panel(
        Panel::new("sup ‖e‖ per trial", "trial", "max tracking error (rad)")
            .log_y()
            .hline(HLine::new(p.mu, "μ", INK, true)),
        &tg,
        method_name,
        method_col,
        err_floor,
    );
    let b = per_trial_panel(
        Panel::new(
            "closest approach to a limit",
            "trial",
            "min distance to bound (rad)",
        )
        .hline(HLine::new(0.0, "limit", LIMIT, false)),
        &tg,
        method_name,
        method_col,
        |m| m.min_bound_distance,
    );
    let title = format!(
        "{}ransient growth with {}",
        pick(paper, "Fig. 1 — t", "T"),
        law_name(&p.parts[pi].law)
    );
    Figure::new(
        pick(paper, "fig1_transient_growth", "transient_growth"),
        title,
        format!("{}the aggressive learning gain: standard ILC's error grows and the arm leaves the box (negative distance); BEA and COILC stop the trials and stay inside. Black rings: trials stopped before T (their error covers [0, S_l] only, so they are never accurate).", pick(paper, "Fig. 1 — ", "")),
        vec![a, b],
        2,
        FIGURE_WIDTH,
    )
}

/// A δ study (the paper's Fig. 3): error and duration per trial per ε.
fn delta_figure(ctx: &Ctx, pi: usize, part: &PlanPart, paper: bool) -> Figure {
    let mu = ctx.plan.mu;
    let mut rs = runs_of(ctx, pi);
    rs.sort_by(|a, b| a.eps.total_cmp(&b.eps));
    let name = |r: &RunResult| format!("{} ε = {:.3}", r.method.as_str(), r.eps);
    // A stopped BEA trial ends with its error at ε, so an automatic range
    // would put the largest ε on the frame; leave room above it.
    let top = rs.iter().map(|r| r.eps).fold(mu, f64::max);
    let bottom = rs
        .iter()
        .flat_map(|r| r.outcome.trials.iter().map(err_floor))
        .fold(top, f64::min);
    let a = per_trial_panel(
        Panel::new("max tracking error", "trial", "sup ‖e‖ (rad)")
            .log_y()
            .hline(HLine::new(mu, "μ", INK, true))
            .y_range(bottom * 0.7, top * 1.6),
        &rs,
        name,
        |_| None,
        err_floor,
    );
    let b = per_trial_panel(
        Panel::new("trial duration", "trial", "S_l (s)"),
        &rs,
        name,
        |_| None,
        |m| m.stop_time,
    );
    let stem = match (paper, part.key.as_str()) {
        (true, "epsilon_study") => "fig3_bea_epsilon".to_string(),
        (true, k) => format!("fig3_{k}"),
        (false, k) => k.to_string(),
    };
    let num = pick(paper, "Fig. 3 — ", "");
    Figure::new(
        stem,
        format!("{num}{}", part.title),
        format!("{num}{}: (a) max error per trial, (b) trial duration; black rings: trials stopped before T.", part.title),
        vec![a, b],
        2,
        FIGURE_WIDTH,
    )
}

/// Joint `j`'s trajectories in the kept trials, one panel per method (the
/// paper's Fig. 5), with the limits, the tube y_d ± ε and the stops.
fn joint_figure(ctx: &Ctx, main: &[&RunResult], j: usize, paper: bool) -> Figure {
    let p = ctx.plan;
    let eps = p.eps();
    let b = &p.bounds;
    let grid = p.reference.grid();
    let yd: Vec<(f64, f64)> = (0..grid.samples())
        .map(|k| (grid.time(k), p.reference.q().get(k, j)))
        .collect();
    let mut panels = Vec::new();
    for r in main {
        let mut c = Panel::new(
            r.method.as_str(),
            "t (s)",
            format!("q{} (rad, model coordinates)", j + 1),
        )
        .band(Band::tube("y_d ± ε", &yd, eps))
        .series(
            Series::new("y_d", yd.clone(), Style::Line)
                .color(INK)
                .dashed(),
        )
        .hline(HLine::new(b.q_min()[j], "link limits", LIMIT, false))
        .hline(HLine::new(b.q_max()[j], "", LIMIT, false));
        if let Some((lo, hi)) = &p.desired_limits {
            c = c
                .hline(HLine::new(lo[j], "y_d limits", LIMIT, true))
                .hline(HLine::new(hi[j], "", LIMIT, true));
        }
        let mut stops = Vec::new();
        for k in r
            .kept
            .iter()
            .filter(|t| matches!(t.trial, 0 | 1 | 2 | 5 | 10))
        {
            let rec = &k.record;
            let pts: Vec<(f64, f64)> = (0..rec.len())
                .map(|i| (rec.t()[i], rec.q().get(i, j)))
                .collect();
            let stop = k
                .trial
                .checked_sub(r.outcome.first_trial)
                .and_then(|i| r.outcome.trials.get(i))
                .is_some_and(|m| !m.reason.is_completed());
            if let (true, Some(last)) = (stop, pts.last()) {
                stops.push(*last);
            }
            c = c.series(Series::new(format!("trial {}", k.trial), pts, Style::Line));
        }
        if !stops.is_empty() {
            c = c.series(
                Series::new("stop (trial ended before T)", stops, Style::Markers)
                    .color(INK)
                    .shape(Shape::Cross),
            );
        }
        // Zoom on the data and the tube: a limit farther than the data's
        // span beyond it is drawn as an arrow at the edge with its value,
        // not stretched onto the axis (it would squash the curves).
        // The time axis ends at T (nice ticks would round 3.2 s up to 4).
        panels.push(c.rule_reach(1.0).x_range(0.0, grid.duration()));
    }
    let stem = match (paper, j) {
        (true, 1) => "fig5_link2_trajectories".to_string(),
        (true, _) => format!("fig5_joint{}_trajectories", j + 1),
        (false, _) => format!("joint{}_trajectories", j + 1),
    };
    let num = pick(paper, "Fig. 5 — ", "");
    Figure::new(
        stem,
        format!("{num}Joint {} in selected trials", j + 1),
        format!(
            "{num}Joint {} trajectories of selected trials (model coordinates) with the link limits (vermillion, solid), the desired-trajectory limits (vermillion, dashed, where given) and the BEA tube y_d ± ε; black crosses: where a trial stopped before T; a limit beyond the plotted range is an arrow at the edge with its value.",
            j + 1
        ),
        panels,
        3,
        WIDE_FIGURE_WIDTH,
    )
}

/// The kept trials a clearance figure draws: those the trajectory figures
/// draw (0, 1, 2, 5, 10) and the last one kept (what the run learned).
fn drawn_trials(r: &RunResult) -> impl Iterator<Item = &coilc::experiment::KeptTrial> {
    let last = r.kept.last().map(|k| k.trial);
    r.kept
        .iter()
        .filter(move |t| matches!(t.trial, 0 | 1 | 2 | 5 | 10) || Some(t.trial) == last)
}

/// Workspace constraint `i`'s clearance over time in the kept trials, one
/// panel per method, with the bound at 0 (the limit) and the desired
/// path's clearance; all numbers from the outcome
/// ([`coilc::experiment::KeptTrial::workspace_clearance_m`]).
fn workspace_figure(ctx: &Ctx, main: &[&RunResult], i: usize) -> Option<Figure> {
    let p = ctx.plan;
    let c = p.workspace.measured.constraints().nth(i)?;
    let tag = c.tag().to_string();
    let grid = p.reference.grid();
    let desired: Vec<(f64, f64)> = p
        .workspace
        .desired_path_m
        .get(i)
        .map(|d| {
            d.iter()
                .enumerate()
                .map(|(k, &x)| (grid.time(k), x))
                .collect()
        })
        .unwrap_or_default();
    let mut panels = Vec::new();
    for r in main {
        let mut panel = Panel::new(
            r.method.as_str(),
            "t (s)",
            format!("clearance of {tag} (m)"),
        )
        .hline(HLine::new(0.0, "limit (clearance 0)", LIMIT, false));
        let mut stops = Vec::new();
        for k in drawn_trials(r) {
            let Some(cl) = k.workspace_clearance_m.get(i) else {
                continue;
            };
            let t = k.record.t();
            let pts: Vec<(f64, f64)> = t.iter().zip(cl).map(|(&t, &x)| (t, x)).collect();
            let stopped = k
                .trial
                .checked_sub(r.outcome.first_trial)
                .and_then(|l| r.outcome.trials.get(l))
                .is_some_and(|m| !m.reason.is_completed());
            if let (true, Some(last)) = (stopped, pts.last()) {
                stops.push(*last);
            }
            panel = panel.series(Series::new(format!("trial {}", k.trial), pts, Style::Line));
        }
        // Drawn over the trials: a converged trial would hide it.
        if !desired.is_empty() {
            panel = panel.series(
                Series::new("y_d", desired.clone(), Style::Line)
                    .color(INK)
                    .dashed(),
            );
        }
        if !stops.is_empty() {
            panel = panel.series(
                Series::new("stop (trial ended before T)", stops, Style::Markers)
                    .color(INK)
                    .shape(Shape::Cross),
            );
        }
        panels.push(panel.x_range(0.0, grid.duration()));
    }
    Some(Figure::new(
        format!("workspace_{}_clearance", c.name()),
        format!("Workspace constraint {tag}: clearance in selected trials"),
        format!(
            "Clearance of workspace constraint {tag} (the point's signed distance to its region's boundary, m; negative: outside) over time in selected trials (0, 1, 2, 5, 10 and the last kept), one panel per method, with the limit at 0 (vermillion) and the desired path's clearance y_d (dashed); black crosses: where a trial stopped before T."
        ),
        panels,
        3,
        WIDE_FIGURE_WIDTH,
    ))
}

/// Every figure of a run.
fn figures(ctx: &Ctx) -> Vec<Figure> {
    let p = ctx.plan;
    let paper = is_paper(p);
    let mut out = Vec::new();
    if let Some(pi) = p.parts.iter().position(|x| x.key == "transient_growth") {
        out.push(transient_figure(ctx, pi, paper));
    }
    for (pi, part) in p.parts.iter().enumerate().filter(|(_, x)| x.delta_study) {
        out.push(delta_figure(ctx, pi, part, paper));
    }
    let Some(mi) = main_part(p) else {
        return out;
    };
    let main = runs_of(ctx, mi);
    // Joint 2 (the paper's link 2) and the joint the COILC trials stopped on.
    let dof = p.dof();
    let mut joints = vec![1.min(dof - 1)];
    let js = stopping_joint(&main, dof);
    if js != joints[0] {
        joints.push(js);
    }
    for j in joints {
        out.push(joint_figure(ctx, &main, j, paper));
    }
    for i in 0..p.workspace.measured.len() {
        out.extend(workspace_figure(ctx, &main, i));
    }
    let mu = p.mu;
    let a = per_trial_panel(
        Panel::new("trial duration S_l", "trial", "S_l (s)"),
        &main,
        method_name,
        method_col,
        |m| m.stop_time,
    );
    let bb = per_trial_panel(
        Panel::new("max tracking error", "trial", "sup ‖e‖ (rad)")
            .log_y()
            .hline(HLine::new(mu, "μ", INK, true)),
        &main,
        method_name,
        method_col,
        err_floor,
    );
    let cum = |r: &RunResult, l: usize| -> f64 {
        trial_rows(r)
            .take_while(|(k, _)| *k <= l)
            .map(|(_, m)| m.stop_time)
            .sum()
    };
    let mut c7 = Panel::new("", "robot time Σ S_l (s)", "sup ‖e‖ (rad)")
        .log_y()
        .hline(HLine::new(mu, "μ", INK, true));
    for r in &main {
        let tp: Vec<(f64, f64)> = trial_rows(r)
            .map(|(l, m)| (cum(r, l), err_floor(m)))
            .collect();
        c7 = c7.series(
            Series::new(r.method.as_str(), tp, Style::LineMarkers).color(method_color(r.method)),
        );
    }
    if let Some(s) = stopped(&main, cum, err_floor) {
        c7 = c7.series(s);
    }
    let n6 = pick(paper, "Fig. 6 — ", "");
    out.push(Figure::new(
        pick(paper, "fig6_duration_and_error", "duration_and_error_per_trial"),
        format!("{n6}Trial duration and error per trial"),
        format!("{n6}(a) trial duration S_l per trial, (b) max tracking error per trial (log scale); black rings: trials stopped before T."),
        vec![a, bb],
        2,
        FIGURE_WIDTH,
    ));
    let n7 = pick(paper, "Fig. 7 — ", "");
    out.push(Figure::new(
        pick(paper, "fig7_tracking_process", "error_vs_robot_time"),
        format!("{n7}Tracking process"),
        format!("{n7}The tracking process compared: max error of each trial against the robot time spent so far; black rings: trials stopped before T."),
        vec![c7],
        1,
        FIGURE_WIDTH,
    ));
    out
}

/// Writes each figure as `STEM.svg` and `STEM.vl.json` into `dir` and
/// returns `(caption, svg)` for the report.
pub fn write_figures(dir: &Path, figs: &[Figure]) -> Result<Vec<(String, String)>> {
    let mut out = Vec::new();
    for f in figs {
        let svg = f.svg()?;
        write_atomic(&dir.join(format!("{}.svg", f.stem)), svg.as_bytes())?;
        let vl = serde_json::to_string_pretty(&f.vega_lite())?;
        write_atomic(&dir.join(format!("{}.vl.json", f.stem)), vl.as_bytes())?;
        out.push((f.caption.clone(), svg));
    }
    Ok(out)
}

fn list(v: &Option<Vec<f64>>) -> String {
    v.as_ref().map_or("none".into(), |v| fmt_vec(v))
}

/// A workspace constraint in words: point, region, and the desired path's
/// clearance (as `coilc check` reports it).
fn workspace_text(
    c: &coilc::ilc::WorkspaceConstraint,
    desired: Option<&coilc::experiment::DesiredClearance>,
) -> String {
    use coilc::ilc::Region;
    let region = match c.region() {
        Region::Halfspaces(hs) => hs
            .iter()
            .map(|h| {
                format!(
                    "n̂·p ≤ {} m with n̂ = {}",
                    num(h.offset_m()),
                    fmt_vec(&h.normal())
                )
            })
            .collect::<Vec<_>>()
            .join(" and "),
        Region::Box { min, max, keep } => format!(
            "{} the box {} … {} m",
            keep.name(),
            fmt_vec(min),
            fmt_vec(max)
        ),
    };
    let mut t = format!(
        "point {} m in frame {}, allowed where {region} (base frame)",
        fmt_vec(&c.point_m()),
        c.frame()
    );
    if let Some(d) = desired {
        let _ = write!(
            t,
            "; the desired path's clearance is ≥ {:.4} m (t = {:.3} s), ‖R‖ = {:.3} m/rad",
            d.min_clearance_m, d.time_s, d.sensitivity_m_per_rad
        );
    }
    t
}

fn report_html(ctx: &Ctx, figures: &[(String, String)]) -> String {
    let p = ctx.plan;
    let e = &p.resolved;
    let mut rep = HtmlReport::new(format!("coilc — {}", e.name)).subtitle(format!(
        "coilc {} · {} · {}",
        env!("CARGO_PKG_VERSION"),
        ctx.date,
        ctx.command
    ));
    if !e.description.is_empty() {
        rep = rep.section(Section::new("Experiment").paragraph(e.description.clone()));
    }
    rep = rep.section(settings_section(p));
    // Summaries and figures first, the long per-trial tables last.
    for (pi, part) in p.parts.iter().enumerate() {
        let rs = runs_of(ctx, pi);
        if rs.is_empty() {
            continue;
        }
        let t = if part.delta_study {
            delta_table(ctx, part, &rs)
        } else {
            summary_table(ctx, part, &rs)
        };
        rep = rep.section(Section::new(format!("Summary — {}", part.title)).table(t));
    }
    let mut f = Section::new("Figures");
    for (caption, svg) in figures {
        f = f.figure(html::Figure::new(caption.clone(), svg.clone()));
    }
    rep = rep.section(f);
    for (pi, part) in p.parts.iter().enumerate() {
        let rs = runs_of(ctx, pi);
        if rs.is_empty() {
            continue;
        }
        rep = rep.section(
            Section::new(format!("Per trial — {}", part.title))
                .table(per_trial_table(p, &rs).caption("Per trial")),
        );
    }
    rep.render()
}

/// The report's Settings section: the arms, feedback, limits, grid,
/// accuracy, workspace constraints and each part's law and diagnostic.
fn settings_section(p: &Plan) -> Section {
    let e = &p.resolved;
    let l = &e.limits;
    let mut s = Section::new("Settings")
        .setting(
            "simulated arm",
            format!(
                "{} (friction {}, armature {}, Coulomb smoothing {:?} with v_s = {} rad/s)",
                p.truth.name(),
                if e.arm.friction { "on" } else { "off" },
                if e.arm.armature { "on" } else { "off" },
                e.arm.coulomb.law,
                e.arm.coulomb.v_s_rad_s
            ),
        )
        .setting("controller estimate", p.estimate.name().to_string())
        .setting(
            "feedback",
            format!(
                "computed torque on the estimate, Kp = {} 1/s², Kd = {} 1/s",
                fmt_vec(&p.controller.kp),
                fmt_vec(&p.controller.kd)
            ),
        )
        .setting(
            "joint coordinates of the limits",
            format!(
                "q_file = q_model + {} rad (figures and CSV files use model coordinates)",
                fmt_vec(&p.offset)
            ),
        )
        .setting("position limits (min)", list(&l.position_min_rad))
        .setting("position limits (max)", list(&l.position_max_rad))
        .setting(
            "velocity limits (rad/s)",
            format!(
                "{}{}",
                list(&l.velocity_rad_s),
                if l.velocity_rad_s.is_some() {
                    if l.coilc_stops_on_velocity {
                        " — a COILC stop condition, counted for every method"
                    } else {
                        " — counted for every method"
                    }
                } else {
                    ""
                }
            ),
        )
        .setting("torque limits (N·m, saturation)", list(&l.torque_nm))
        .setting(
            "desired-trajectory limits",
            match (&l.desired_min_rad, &l.desired_max_rad) {
                (Some(a), Some(b)) => format!("{} … {}", fmt_vec(a), fmt_vec(b)),
                _ => "none".into(),
            },
        )
        .setting(
            "grid",
            format!(
                "h = {} s, T = {} s, RK4 ({} sub-step(s) per sample)",
                p.reference.grid().h(),
                p.reference.grid().duration(),
                p.sim.substeps
            ),
        )
        .setting(
            "accuracy",
            format!("μ = {} rad, δ = {} rad, ε = {} rad", p.mu, p.delta, p.eps()),
        )
        .setting("trials", e.run.trials.to_string());
    for (i, c) in p.workspace.measured.constraints().enumerate() {
        s = s.setting(
            format!("workspace constraint {}", c.tag()),
            workspace_text(c, p.workspace.desired.get(i)),
        );
    }
    for part in &p.parts {
        let d = &part.diagnostic;
        s = s.setting(
            format!("law and diagnostic ({})", part.key),
            format!(
                "{}; {} = {:.4}{}",
                law_name(&part.law),
                d.kind.as_str(),
                d.value,
                d.warning().map(|w| format!(" — {w}")).unwrap_or_default()
            ),
        );
    }
    s
}

/// One row per kept trial of `rs` (with the workspace columns when the
/// plan has constraints).
fn per_trial_table(p: &Plan, rs: &[&RunResult]) -> Table {
    let ws = !p.workspace.measured.is_empty();
    let mut head = vec![
        "trial",
        "method",
        "δ (rad)",
        "S_l (s)",
        "max |e| (rad)",
        "stop reason",
        "violations",
    ];
    if ws {
        head.extend(["workspace violations", "min workspace clearance (m)"]);
    }
    let mut t = Table::new(head);
    for r in rs {
        for (l, m) in trial_rows(r) {
            let mut row = vec![
                l.to_string(),
                r.method.as_str().to_string(),
                format!("{:.3}", r.delta),
                format!("{:.4}", m.stop_time),
                format!("{:.5}", m.max_error_norm),
                m.reason.to_string(),
                m.samples_outside.to_string(),
            ];
            if ws {
                row.push(m.workspace_samples_outside.to_string());
                row.push(
                    m.min_workspace_clearance_m
                        .map_or("-".into(), |c| format!("{c:.4}")),
                );
            }
            t.push_row(row);
        }
    }
    t
}
