//! Writing what a run produced: the terminal tables, `summary.json`, CSV
//! files, SVG figures and `report.html`. Every file is written to a
//! temporary name and renamed, so an interrupted run never leaves a
//! half-written file behind under the final name.

use std::fmt::Write as _;
use std::io::Write;
use std::path::Path;

use anyhow::{Context, Result};
use coilc::ilc::diagnostics::Diagnostic;
use coilc::ilc::metrics::TrialMetrics;
use coilc::ilc::{LearningLaw, LearningSignal, Method, TrialRecord, Weighting};
use coilc::Signal;
use serde_json::{json, Value};

use crate::run_cmd::{MethodRun, Part, RunContext, EPS_STUDY_DELTAS};
use coilc_cli::report::html::{Figure, HtmlReport, Section};
use coilc_cli::report::svg::{render_panels, Band, Chart, HLine, Series};
use coilc_cli::report::table::Table;

/// Writes `contents` to `path` atomically (temporary file, then rename).
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<()> {
    let tmp = path.with_extension("part");
    std::fs::write(&tmp, contents).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("renaming {} into place", tmp.display()))
}

/// One row a sample: `t_s`, `q*_rad`, `qd*_rad_s`, `tau*_Nm`, `u*_Nm`,
/// `e*_rad` (SPEC §7).
pub fn write_trial_csv(path: &Path, r: &TrialRecord) -> Result<()> {
    let n = r.dof();
    let mut s = String::with_capacity(r.len() * n * 5 * 12);
    s.push_str("t_s");
    for (prefix, unit) in [
        ("q", "rad"),
        ("qd", "rad_s"),
        ("tau", "Nm"),
        ("u", "Nm"),
        ("e", "rad"),
    ] {
        for j in 1..=n {
            let _ = write!(s, ",{prefix}{j}_{unit}");
        }
    }
    s.push('\n');
    for k in 0..r.len() {
        let _ = write!(s, "{}", r.t()[k]);
        for sig in [&r.q(), &r.qd(), &r.tau(), &r.u(), &r.e()] {
            for v in sig.sample(k) {
                let _ = write!(s, ",{v}");
            }
        }
        s.push('\n');
    }
    write_atomic(path, s.as_bytes())
}

/// One row a trial.
pub fn write_trials_csv(path: &Path, trials: &[TrialMetrics]) -> Result<()> {
    let n = trials.first().map_or(0, |m| m.max_error.len());
    let mut s = String::from(
        "trial,stop_time_s,stop_reason,max_error_rad,samples_outside,velocity_violations,saturated_samples,min_bound_distance_rad",
    );
    for j in 1..=n {
        let _ = write!(s, ",max_e{j}_rad");
    }
    for j in 1..=n {
        let _ = write!(s, ",rms_e{j}_rad");
    }
    s.push('\n');
    for (l, m) in trials.iter().enumerate() {
        let _ = write!(
            s,
            "{l},{},{},{},{},{},{},{}",
            m.stop_time,
            m.reason,
            m.max_error_norm,
            m.samples_outside,
            m.velocity_violations,
            m.saturated_samples,
            m.min_bound_distance
        );
        for v in m.max_error.iter().chain(&m.rms_error) {
            let _ = write!(s, ",{v}");
        }
        s.push('\n');
    }
    write_atomic(path, s.as_bytes())
}

/// The learned feedforward, one row an input interval: `t_s`, `u*_Nm`.
pub fn write_input_csv(path: &Path, u: &Signal, h: f64) -> Result<()> {
    let mut s = String::from("t_s");
    for j in 1..=u.dof() {
        let _ = write!(s, ",u{j}_Nm");
    }
    s.push('\n');
    for k in 0..u.samples() {
        let _ = write!(s, "{}", k as f64 * h);
        for v in u.sample(k) {
            let _ = write!(s, ",{v}");
        }
        s.push('\n');
    }
    write_atomic(path, s.as_bytes())
}

fn runs_of(runs: &[MethodRun], part: Part) -> impl Iterator<Item = &MethodRun> {
    runs.iter().filter(move |r| r.part == part)
}

/// BEA runs of the ε study with their `(δ, ε)`, the main run's included,
/// in increasing ε.
fn eps_runs<'a>(ctx: &RunContext, runs: &'a [MethodRun]) -> Vec<(f64, f64, &'a MethodRun)> {
    let mu = ctx.exp.mu;
    let mut v: Vec<(f64, f64, &MethodRun)> = runs
        .iter()
        .filter_map(|r| match r.part {
            Part::EpsilonStudy(i) => Some((EPS_STUDY_DELTAS[i], r)),
            Part::Main if r.method == Method::Bea => Some((ctx.exp.delta, r)),
            _ => None,
        })
        .map(|(d, r)| (d, mu + d, r))
        .collect();
    v.sort_by(|a, b| a.1.total_cmp(&b.1));
    v
}

fn eps_table(ctx: &RunContext, runs: &[MethodRun]) -> Table {
    let mut t = Table::new([
        "δ (rad)",
        "ε (rad)",
        "first accurate trial",
        "robot time Σ S_l (s)",
        "samples outside box",
    ]);
    for (d, e, r) in eps_runs(ctx, runs) {
        t.push_row([
            format!("{d:.3}"),
            format!("{e:.3}"),
            fmt_opt(r.outcome.summary.first_accurate_trial),
            r.outcome
                .summary
                .robot_time_s
                .map_or("-".into(), |v| format!("{v:.3}")),
            violations(r).to_string(),
        ]);
    }
    t.caption("BEA for several ε (paper Fig. 3): a wider tube lets the early trials run longer")
}

/// Smallest error drawn on a log axis, rad: a trial with exactly zero error
/// (possible only for a trajectory that starts and stays on `y_d`) is drawn
/// at the floor instead of failing the chart; the tables show the value.
const LOG_FLOOR: f64 = 1e-12;

/// `(trial, f(metrics))` for every trial of a run, for charts.
fn per_trial(r: &MethodRun, f: impl Fn(&TrialMetrics) -> f64) -> Vec<(f64, f64)> {
    r.outcome
        .trials
        .iter()
        .enumerate()
        .map(|(l, m)| (l as f64, f(m)))
        .collect()
}

fn violations(r: &MethodRun) -> usize {
    r.outcome.trials.iter().map(|m| m.samples_outside).sum()
}

fn too_fast(r: &MethodRun) -> usize {
    r.outcome.trials.iter().map(|m| m.velocity_violations).sum()
}

fn saturated(r: &MethodRun) -> usize {
    r.outcome.trials.iter().map(|m| m.saturated_samples).sum()
}

fn fmt_opt(x: Option<usize>) -> String {
    x.map_or("never".into(), |v| v.to_string())
}

/// The per-trial table and the summary of each part, as plain text.
pub fn print_tables(out: &mut dyn Write, ctx: &RunContext, runs: &[MethodRun]) -> Result<()> {
    for part in [Part::Main, Part::TransientGrowth] {
        let rs: Vec<&MethodRun> = runs_of(runs, part).collect();
        if rs.is_empty() {
            continue;
        }
        let title = match part {
            Part::Main => format!("Main comparison — {}", law_name(&ctx.exp.law)),
            Part::TransientGrowth => {
                format!(
                    "Transient growth (Fig. 1) — {}",
                    law_name(&ctx.exp.aggressive_law)
                )
            }
            Part::EpsilonStudy(_) => unreachable!("the ε study has its own table"),
        };
        writeln!(out, "\n{title}")?;
        let mut header = vec!["trial".to_string()];
        for r in &rs {
            let m = r.method.as_str();
            header.push(format!("S_l {m} (s)"));
            header.push(format!("max|e| {m} (rad)"));
            header.push(format!("stop {m}"));
        }
        let mut t = Table::new(header);
        let rows = rs.iter().map(|r| r.outcome.trials.len()).max().unwrap_or(0);
        for l in 0..rows {
            let mut row = vec![l.to_string()];
            for r in &rs {
                match r.outcome.trials.get(l) {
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
        write!(out, "{}", t.to_text())?;
        writeln!(out)?;
        write!(out, "{}", summary_table(ctx, &rs, part).to_text())?;
    }
    if eps_runs(ctx, runs).len() > 1 {
        writeln!(out, "\nε study (BEA, main law)")?;
        write!(out, "{}", eps_table(ctx, runs).to_text())?;
    }
    Ok(())
}

fn summary_table(ctx: &RunContext, rs: &[&MethodRun], part: Part) -> Table {
    let diag = match part {
        Part::Main | Part::EpsilonStudy(_) => &ctx.diag_main,
        Part::TransientGrowth => &ctx.diag_aggr,
    };
    let mut t = Table::new([
        "method",
        "first accurate trial",
        "robot time Σ S_l (s)",
        "samples outside box",
        "samples over a velocity limit",
        "samples saturated",
        "final max|e| (rad)",
        "diagnostic",
    ]);
    for r in rs {
        let s = &r.outcome.summary;
        t.push_row([
            r.method.as_str().to_string(),
            fmt_opt(s.first_accurate_trial),
            s.robot_time_s.map_or("-".into(), |v| format!("{v:.3}")),
            violations(r).to_string(),
            too_fast(r).to_string(),
            saturated(r).to_string(),
            r.outcome
                .trials
                .last()
                .map_or("-".into(), |m| format!("{:.4}", m.max_error_norm)),
            format!(
                "{} {:.4}, {}",
                diag.kind.as_str(),
                diag.value,
                if diag.predicts_divergence {
                    "diverges"
                } else if diag.monotone {
                    "monotone"
                } else {
                    "not monotone"
                }
            ),
        ]);
    }
    t.caption(format!(
        "μ = {} rad, ε = {} rad; trials counted from 0 (the paper counts iterations from 1)",
        ctx.exp.mu,
        ctx.exp.eps()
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

/// One number when every joint has the same gain, else the list.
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

fn settings_json(ctx: &RunContext, part: Part) -> Value {
    let e = &ctx.exp;
    let (law, diag) = match part {
        Part::Main | Part::EpsilonStudy(_) => (&e.law, &ctx.diag_main),
        Part::TransientGrowth => (&e.aggressive_law, &ctx.diag_aggr),
    };
    let b = e.bounds().expect("validated before the run");
    json!({
        "robot": {
            "truth": "puma560 (Corke & Armstrong-Hélouvry 1994; armature and friction on)",
            "estimate": "puma560-akb-mapped (Armstrong, Khatib & Burdick 1986 in puma560 joint coordinates)",
            "payload_kg": e.payload_kg,
            "payload_offset_m": e.payload_offset,
            "coulomb_smoothing_v_s_rad_s": e.coulomb_vs,
        },
        "controller": {
            "law": "computed torque on the estimate: τ = M̂(q)(q̈_d + Kd ė + Kp e) + ĉ + ĝ + u",
            "omega_n_rad_s": e.omega_n,
            "zeta": e.zeta,
        },
        "learning_law": law_json(law),
        "diagnostic": diagnostic_json(diag),
        "h_s": e.h,
        "duration_s": ctx.reference.grid().duration(),
        "substeps": e.sim.substeps,
        "event_tolerance_s": e.sim.event_tolerance,
        "mu_rad": e.mu,
        "delta_rad": e.delta,
        "eps_rad": e.eps(),
        "trials": e.trials,
        "table1_coordinates": "q_table = q + [0, 0, π, π/2, π/2, 0]",
        "box_q_min_rad": b.q_min(),
        "box_q_max_rad": b.q_max(),
        "waypoints": { "times_s": e.waypoints.times, "positions_rad": e.waypoints.positions },
    })
}

fn method_json(r: &MethodRun) -> Value {
    let s = &r.outcome.summary;
    json!({
        "first_accurate_trial": s.first_accurate_trial,
        "robot_time_s": s.robot_time_s,
        "violations": violations(r),
        "velocity_violations": too_fast(r),
        "saturated_samples": saturated(r),
        "total_time_s": s.total_time_s,
        "trials": r.outcome.trials.iter().enumerate().map(|(l, m)| json!({
            "trial": l,
            "stop_time_s": m.stop_time,
            "max_error": m.max_error_norm,
            "stop_reason": m.reason.to_string(),
            "samples_outside": m.samples_outside,
            "velocity_violations": m.velocity_violations,
            "min_bound_distance": m.min_bound_distance,
        })).collect::<Vec<_>>(),
    })
}

fn methods_json(runs: &[MethodRun], part: Part) -> Value {
    let mut o = serde_json::Map::new();
    for r in runs_of(runs, part) {
        o.insert(r.method.as_str().into(), method_json(r));
    }
    Value::Object(o)
}

/// Writes `summary.json`, the figures and `report.html` into `dir`.
pub fn write_all(dir: &Path, ctx: &RunContext, runs: &[MethodRun], elapsed_s: f64) -> Result<()> {
    let mut summary = json!({
        "experiment": "Yovchev 2020 §4, PUMA 560 (SPEC §5)",
        "coilc_version": env!("CARGO_PKG_VERSION"),
        "wall_time_s": elapsed_s,
        "settings": settings_json(ctx, Part::Main),
        "methods": methods_json(runs, Part::Main),
    });
    if runs_of(runs, Part::TransientGrowth).next().is_some() {
        summary["transient_growth"] = json!({
            "settings": settings_json(ctx, Part::TransientGrowth),
            "methods": methods_json(runs, Part::TransientGrowth),
        });
    }
    let study = eps_runs(ctx, runs);
    if study.len() > 1 {
        summary["epsilon_study"] = Value::Array(
            study
                .iter()
                .map(|(d, e, r)| {
                    let mut m = method_json(r);
                    m["delta_rad"] = json!(d);
                    m["eps_rad"] = json!(e);
                    m
                })
                .collect(),
        );
    }
    let text = serde_json::to_string_pretty(&summary)?;
    write_atomic(&dir.join("summary.json"), text.as_bytes())?;

    let figures = figures(ctx, runs)?;
    for (name, _, svg) in &figures {
        write_atomic(&dir.join(name), svg.as_bytes())?;
    }
    let html = report_html(ctx, runs, &figures);
    write_atomic(&dir.join("report.html"), html.as_bytes())
}

const COLORS: [&str; 4] = ["#7f7f7f", "#0072B2", "#D55E00", "#009E73"];

fn method_color(m: Method) -> &'static str {
    match m {
        Method::Standard => COLORS[0],
        Method::Bea => COLORS[1],
        Method::Coilc => COLORS[2],
        Method::CoilcBraking => COLORS[3],
    }
}

/// The joint whose limit COILC's trials stopped on most often (0-based), or
/// joint 2 (index 1) when none did.
fn stopping_joint(runs: &[MethodRun]) -> usize {
    let mut count = [0usize; 16];
    for r in runs_of(runs, Part::Main).filter(|r| r.method == Method::Coilc) {
        for m in &r.outcome.trials {
            if let Some(j) = m.reason.joint() {
                if j < count.len() {
                    count[j] += 1;
                }
            }
        }
    }
    let (j, c) = count
        .iter()
        .enumerate()
        .max_by_key(|(_, c)| **c)
        .expect("non-empty");
    if *c == 0 {
        1
    } else {
        j
    }
}

/// `(file name, caption, svg)` of every figure.
fn figures(ctx: &RunContext, runs: &[MethodRun]) -> Result<Vec<(String, String, String)>> {
    let mut out = Vec::new();
    let e = &ctx.exp;
    let mu = e.mu;
    // Fig. 1: transient growth.
    let tg: Vec<&MethodRun> = runs_of(runs, Part::TransientGrowth).collect();
    if !tg.is_empty() {
        let mut a = Chart::new("sup ‖e‖ per trial", "trial", "max tracking error (rad)").log_y();
        let mut b = Chart::new(
            "closest approach to a limit",
            "trial",
            "min distance to bound (rad)",
        )
        .hline(HLine::new(0.0, "limit").solid());
        for r in &tg {
            let pts: Vec<(f64, f64)> = per_trial(r, |m| m.max_error_norm.max(LOG_FLOOR));
            a = a
                .series(Series::line_markers(r.method.as_str(), pts).color(method_color(r.method)));
            let pts: Vec<(f64, f64)> = per_trial(r, |m| m.min_bound_distance);
            b = b
                .series(Series::line_markers(r.method.as_str(), pts).color(method_color(r.method)));
        }
        a = a.hline(HLine::new(mu, "μ"));
        let svg = render_panels(
            &format!(
                "Fig. 1 — transient growth with {}",
                law_name(&e.aggressive_law)
            ),
            &[a, b],
            2,
        )?;
        out.push((
            "fig1_transient_growth.svg".into(),
            "Fig. 1 — the aggressive learning gain: standard ILC's error grows before it converges and the arm leaves the box (negative distance); BEA and COILC stop the trials and stay inside.".into(),
            svg,
        ));
    }
    // Fig. 3: BEA for several ε.
    let study = eps_runs(ctx, runs);
    if study.len() > 1 {
        let mut a = Chart::new("max tracking error", "trial", "sup ‖e‖ (rad)")
            .log_y()
            .hline(HLine::new(mu, "μ"));
        let mut b = Chart::new("trial duration", "trial", "S_l (s)");
        for (_, eps, r) in &study {
            let name = format!("ε = {eps:.3}");
            let me: Vec<(f64, f64)> = per_trial(r, |m| m.max_error_norm.max(LOG_FLOOR));
            a = a.series(Series::line_markers(name.clone(), me));
            let st: Vec<(f64, f64)> = per_trial(r, |m| m.stop_time);
            b = b.series(Series::line_markers(name, st));
        }
        out.push((
            "fig3_bea_epsilon.svg".into(),
            "Fig. 3 — BEA with several tube radii ε: (a) max error per trial, (b) trial duration."
                .into(),
            render_panels("Fig. 3 — influence of ε on BEA", &[a, b], 2)?,
        ));
    }
    // Fig. 5: link-2 trajectories of selected trials (and the stopping joint's).
    let mut joints = vec![1usize];
    let js = stopping_joint(runs);
    if js != 1 {
        joints.push(js);
    }
    for j in joints {
        let b = e.bounds()?;
        let (bea_lo, bea_hi) = e.table.bea_limits();
        let yd: Vec<(f64, f64)> = (0..ctx.reference.grid().samples())
            .map(|k| (ctx.reference.grid().time(k), ctx.reference.q().get(k, j)))
            .collect();
        let mut panels = Vec::new();
        for r in runs_of(runs, Part::Main) {
            let mut c = Chart::new(r.method.as_str(), "t (s)", format!("q{} (rad)", j + 1))
                .band(Band::tube("y_d ± ε", &yd, e.eps()))
                .series(Series::line("y_d", yd.clone()).color("#000000").dashed())
                .hline(
                    HLine::new(b.q_min()[j], "link limits")
                        .solid()
                        .color("#CC0000"),
                )
                .hline(HLine::new(b.q_max()[j], "").solid().color("#CC0000"))
                .hline(HLine::new(bea_lo[j], "BEA y_d limits").color("#009E73"))
                .hline(HLine::new(bea_hi[j], "").color("#009E73"));
            // Zoom on the data and the tube, with each limit shown when it
            // is near (a far limit would squash the curves to a line).
            let (mut lo, mut hi) = yd
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                    (a.min(p.1 - e.eps()), b.max(p.1 + e.eps()))
                });
            for tr in r.traces.iter().filter(|t| t.trial <= 5 || t.trial == 10) {
                let pts: Vec<(f64, f64)> =
                    tr.t.iter().copied().zip(tr.q[j].iter().copied()).collect();
                for p in &pts {
                    lo = lo.min(p.1);
                    hi = hi.max(p.1);
                }
                c = c.series(Series::line(format!("trial {}", tr.trial), pts));
            }
            if b.q_max()[j] - hi < 0.5 {
                hi = hi.max(b.q_max()[j]);
            }
            if lo - b.q_min()[j] < 0.5 {
                lo = lo.min(b.q_min()[j]);
            }
            let pad = 0.05 * (hi - lo);
            panels.push(c.y_range(lo - pad, hi + pad));
        }
        let name = if j == 1 {
            "fig5_link2_trajectories.svg".to_string()
        } else {
            format!("fig5_joint{}_trajectories.svg", j + 1)
        };
        let svg = render_panels(
            &format!("Fig. 5 — joint {} in selected trials", j + 1),
            &panels,
            3,
        )?;
        out.push((
            name,
            format!(
                "Fig. 5 — joint {} trajectories of selected trials with the link limits (red), the BEA y_d limits (green) and the BEA tube y_d ± ε.",
                j + 1
            ),
            svg,
        ));
    }
    // Fig. 6: S_l and max error per trial.
    let main: Vec<&MethodRun> = runs_of(runs, Part::Main).collect();
    let mut a = Chart::new("trial duration S_l", "trial", "S_l (s)");
    let mut bb = Chart::new("max tracking error", "trial", "sup ‖e‖ (rad)")
        .log_y()
        .hline(HLine::new(mu, "μ"));
    let mut c7 = Chart::new("tracking process", "robot time Σ S_l (s)", "sup ‖e‖ (rad)")
        .log_y()
        .hline(HLine::new(mu, "μ"));
    for r in &main {
        let col = method_color(r.method);
        let s: Vec<(f64, f64)> = per_trial(r, |m| m.stop_time);
        a = a.series(Series::line_markers(r.method.as_str(), s).color(col));
        let me: Vec<(f64, f64)> = per_trial(r, |m| m.max_error_norm.max(LOG_FLOOR));
        bb = bb.series(Series::line_markers(r.method.as_str(), me).color(col));
        let mut acc = 0.0;
        let tp: Vec<(f64, f64)> = r
            .outcome
            .trials
            .iter()
            .map(|m| {
                acc += m.stop_time;
                (acc, m.max_error_norm.max(LOG_FLOOR))
            })
            .collect();
        c7 = c7.series(Series::line_markers(r.method.as_str(), tp).color(col));
    }
    out.push((
        "fig6_duration_and_error.svg".into(),
        "Fig. 6 — (a) trial duration S_l per trial, (b) max tracking error per trial (log scale)."
            .into(),
        render_panels("Fig. 6 — BEA vs COILC (and standard ILC)", &[a, bb], 2)?,
    ));
    out.push((
        "fig7_tracking_process.svg".into(),
        "Fig. 7 — the tracking process compared: max error of each trial against the robot time spent so far.".into(),
        render_panels("Fig. 7 — tracking process", &[c7], 1)?,
    ));
    Ok(out)
}

fn report_html(
    ctx: &RunContext,
    runs: &[MethodRun],
    figures: &[(String, String, String)],
) -> String {
    let e = &ctx.exp;
    let mut rep = HtmlReport::new("coilc — Constrained Output ILC on the PUMA 560")
        .subtitle("Reproduction of Yovchev 2020 §4 (SPEC §5): standard ILC, BEA and COILC");
    let mut s = Section::new("Settings")
        .setting(
            "robot (simulated)",
            "puma560: Corke & Armstrong-Hélouvry 1994, armature and friction",
        )
        .setting(
            "controller estimate",
            "puma560-akb-mapped: Armstrong, Khatib & Burdick 1986",
        )
        .setting(
            "unknown payload",
            format!(
                "{} kg at {:?} m in the flange frame",
                e.payload_kg, e.payload_offset
            ),
        )
        .setting(
            "Coulomb smoothing",
            format!("tanh(q̇ / {} rad/s)", e.coulomb_vs),
        )
        .setting(
            "feedback",
            format!(
                "computed torque, ω_n = {:?} rad/s, ζ = {:?}",
                e.omega_n, e.zeta
            ),
        )
        .setting("main learning law", law_name(&e.law))
        .setting("aggressive learning law", law_name(&e.aggressive_law))
        .setting(
            "grid",
            format!(
                "h = {} s, T = {} s, RK4 ({} sub-step)",
                e.h,
                ctx.reference.grid().duration(),
                e.sim.substeps
            ),
        )
        .setting(
            "accuracy",
            format!("μ = {} rad, δ = {} rad, ε = {} rad", e.mu, e.delta, e.eps()),
        )
        .setting("trials", e.trials.to_string())
        .setting(
            "Table 1 coordinates",
            "q_table = q + [0, 0, π, π/2, π/2, 0]",
        );
    for (name, d) in [("main", &ctx.diag_main), ("aggressive", &ctx.diag_aggr)] {
        s = s.setting(
            format!("diagnostic ({name})"),
            format!(
                "{} = {:.4}{}",
                d.kind.as_str(),
                d.value,
                d.warning().map(|w| format!(" — {w}")).unwrap_or_default()
            ),
        );
    }
    rep = rep.section(s);
    for part in [Part::Main, Part::TransientGrowth] {
        let rs: Vec<&MethodRun> = runs_of(runs, part).collect();
        if rs.is_empty() {
            continue;
        }
        let heading = match part {
            Part::Main => "Summary — main comparison",
            Part::TransientGrowth => "Summary — transient growth (aggressive gain)",
            Part::EpsilonStudy(_) => unreachable!("not in this loop"),
        };
        let mut sec = Section::new(heading).table(summary_table(ctx, &rs, part));
        let mut t = Table::new([
            "trial",
            "method",
            "S_l (s)",
            "max |e| (rad)",
            "stop reason",
            "samples outside",
        ]);
        for r in &rs {
            for (l, m) in r.outcome.trials.iter().enumerate() {
                t.push_row([
                    l.to_string(),
                    r.method.as_str().to_string(),
                    format!("{:.4}", m.stop_time),
                    format!("{:.5}", m.max_error_norm),
                    m.reason.to_string(),
                    m.samples_outside.to_string(),
                ]);
            }
        }
        sec = sec.table(t.caption("Per trial"));
        rep = rep.section(sec);
    }
    if eps_runs(ctx, runs).len() > 1 {
        rep = rep.section(Section::new("ε study (BEA)").table(eps_table(ctx, runs)));
    }
    let mut f = Section::new("Figures");
    for (_, caption, svg) in figures {
        f = f.figure(Figure::new(caption.clone(), svg.clone()));
    }
    rep.section(f).render()
}
