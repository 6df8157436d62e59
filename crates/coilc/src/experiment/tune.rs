//! `coilc tune`: a search over learning laws for one method on the
//! experiment's simulated arm.
//!
//! The question an engineer bringing their own arm asks first is which law
//! learns on *their* plant. A tune answers it by trying: each candidate is
//! the experiment with only its `[law]` (and, with
//! [`TuneOptions::vary_feedback`], its `[feedback]`) replaced, built through
//! the same checks as a file and run by the sweep's per-scenario runner
//! ([`run_scenario`]) with only the chosen method, ending at the first
//! accurate trial. The linearised diagnostic of each candidate's law prunes
//! those it predicts to diverge before any trial is simulated.
//!
//! The search space (see [`candidates`]) covers the choices that decide
//! convergence in practice: the signal (D or PD), the gains relative to the
//! feedback (`Γ_d = r_d K_d`, `Γ_p = r_p K_p`), a zero-phase Q-filter
//! (against high-frequency growth) and the tail rule after an early stop.
//! Objective: the fewest trials to `μ` with no sample outside the box, ties
//! by robot time `Σ S_l`.

use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use crate::ilc::Method;

use super::build::{build, MAIN_PART};
use super::load::{Problems, Source};
use super::spec::{
    Experiment, FeedbackSpec, LawSpec, MethodName, PartSpec, PerJoint, SignalKind, StallSpec,
    TailKind,
};
use super::sweep::{run_scenario, MethodRow};

/// `Γ_d / K_d` values tried with a D signal.
pub const D_GAINS: [f64; 4] = [0.25, 0.5, 1.0, 1.5];
/// `Γ_p / K_p` and `Γ_d / K_d` values tried (as a grid) with a PD signal.
pub const PD_GAINS: [f64; 3] = [0.25, 0.5, 1.0];
/// Q-filter cutoffs tried, Hz (`None`: no filter).
pub const Q_FILTERS_HZ: [Option<f64>; 4] = [None, Some(2.0), Some(5.0), Some(10.0)];
/// Scales of the feedback natural frequency tried with
/// [`TuneOptions::vary_feedback`] (`K_p` scales with its square).
pub const FEEDBACK_SCALES: [f64; 3] = [0.7, 1.0, 1.4];

/// How to tune.
#[derive(Debug, Clone, Copy)]
pub struct TuneOptions<'a> {
    /// The method whose trials to `μ` are minimised.
    pub method: Method,
    /// Worker threads (default: the available parallelism).
    pub threads: Option<usize>,
    /// Also scale the feedback gains ([`FEEDBACK_SCALES`]).
    pub vary_feedback: bool,
    /// Set from another thread (Ctrl-C) to stop after the candidates in
    /// flight; the outcome then holds those that finished.
    pub cancel: Option<&'a AtomicBool>,
}

/// One law (and feedback) to try.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// A short description, e.g. `pd Γp/Kp=0.5 Γd/Kd=0.5 q=2Hz tail=hold_correction`.
    pub label: String,
    /// The law tried.
    pub law: LawSpec,
    /// The feedback tried.
    pub feedback: FeedbackSpec,
}

/// What became of a candidate.
#[derive(Debug, Clone, PartialEq)]
pub enum Trial {
    /// Not simulated: the linearised diagnostic predicts divergence.
    Pruned(String),
    /// The plan's checks refused the candidate (e.g. a gain too large for
    /// the sample step); the message says why.
    Refused(String),
    /// Simulated: the method's row, as a sweep records it.
    Ran(MethodRow),
}

/// One candidate and its result.
#[derive(Debug, Clone, PartialEq)]
pub struct Tried {
    /// The candidate.
    pub candidate: Candidate,
    /// The convergence verdict for the candidate's law on the simulated
    /// arm (`monotone`, `transient growth ×G`, `diverges`, or, without a
    /// coupled verdict, `converges, not monotone` / `no prediction`).
    pub verdict: String,
    /// The result.
    pub trial: Trial,
}

impl Tried {
    /// The run reached `μ` with no sample outside the box and finished
    /// normally.
    pub fn succeeded(&self) -> bool {
        matches!(&self.trial, Trial::Ran(r) if r.first_accurate_trial.is_some()
            && r.violations == 0
            && r.status == "ok")
    }

    /// Ordering key of a successful candidate: trials to `μ`, then robot
    /// time, s.
    fn key(&self) -> Option<(usize, f64)> {
        match &self.trial {
            Trial::Ran(r) if self.succeeded() => Some((
                r.first_accurate_trial.unwrap_or(usize::MAX),
                r.robot_time_s.unwrap_or(f64::INFINITY),
            )),
            _ => None,
        }
    }

    /// The run's final `sup‖e‖`, rad (infinite when it did not run or the
    /// error was not finite).
    fn final_error(&self) -> f64 {
        match &self.trial {
            Trial::Ran(r) => r
                .final_max_error_rad
                .filter(|x| x.is_finite())
                .unwrap_or(f64::INFINITY),
            _ => f64::INFINITY,
        }
    }
}

/// The result of a tune.
#[derive(Debug, Clone)]
pub struct TuneOutcome {
    /// Every candidate, in [`candidates`] order.
    pub tried: Vec<Tried>,
    /// The best successful candidate (index into `tried`), if any.
    pub best: Option<usize>,
    /// Without a success: the candidate whose last trial came closest to
    /// `μ`, if any ran.
    pub closest: Option<usize>,
    /// The experiment with the best (or closest) candidate's law and
    /// feedback; the input experiment when nothing ran.
    pub tuned: Experiment,
    /// `true` when Ctrl-C ended the search early.
    pub cancelled: bool,
}

impl TuneOutcome {
    /// What limits the closest candidate when none succeeded: divergence, a
    /// stall at a constraint, torque saturation, or too few trials.
    pub fn limitation(&self) -> Option<String> {
        let t = &self.tried[self.closest?];
        let Trial::Ran(r) = &t.trial else {
            return None;
        };
        Some(limitation_of(r))
    }
}

/// Why a run that did not succeed fell short, in words.
pub fn limitation_of(r: &MethodRow) -> String {
    if r.status != "ok" {
        return format!("divergence ({})", r.status);
    }
    if r.violations > 0 {
        return format!("{} samples outside the box", r.violations);
    }
    if r.stalled {
        return "a stall: stopped trials end at a constraint and their stop time no longer \
                advances (a velocity or position limit too close to the desired path)"
            .to_string();
    }
    if r.saturated_samples > 0 {
        return format!(
            "torque saturation ({} samples at a torque limit): the path needs more torque \
             than the motors give",
            r.saturated_samples
        );
    }
    match r.final_max_error_rad {
        Some(e) => format!("too few trials: the last trial's max |e| is {e:.4} rad"),
        None => "no trial ran".to_string(),
    }
}

fn gain_text(x: f64) -> String {
    format!("{x}")
}

fn law_with(base: &LawSpec, signal: SignalKind, gp: Option<f64>, gd: f64) -> LawSpec {
    LawSpec {
        signal,
        gd: None,
        gd_over_kd: Some(gd),
        gp: None,
        gp_over_kp: gp,
        ga: None,
        // A lead of one sample is what D and PD signals need (without it the
        // first sample never learns); the acceleration signal's 0 is not.
        lead: if base.signal == SignalKind::Acceleration {
            1
        } else {
            base.lead
        },
        ..base.clone()
    }
}

fn scaled_feedback(base: &FeedbackSpec, s: f64) -> FeedbackSpec {
    let scale = |p: &Option<PerJoint>, f: f64| {
        p.as_ref().map(|p| match p {
            PerJoint::All(x) => PerJoint::All(x * f),
            PerJoint::Each(v) => PerJoint::Each(v.iter().map(|x| x * f).collect()),
        })
    };
    FeedbackSpec {
        omega_n_rad_s: scale(&base.omega_n_rad_s, s),
        zeta: base.zeta.clone(),
        kp: scale(&base.kp, s * s),
        kd: scale(&base.kd, s),
    }
}

/// The candidates tried for `base`: D laws with `Γ_d/K_d ∈` [`D_GAINS`],
/// PD laws on the [`PD_GAINS`] grid, each with every
/// [`Q_FILTERS_HZ`] cutoff and both tails (`keep`, `hold_correction`); with
/// `vary_feedback`, each of those at every [`FEEDBACK_SCALES`] scale of the
/// feedback. The base law's weighting, lead, `γ`, `u₀` and clamp are kept.
pub fn candidates(base: &Experiment, vary_feedback: bool) -> Vec<Candidate> {
    let mut laws: Vec<(String, LawSpec)> = Vec::new();
    for &gd in &D_GAINS {
        laws.push((
            format!("d Γd/Kd={}", gain_text(gd)),
            law_with(&base.law, SignalKind::D, None, gd),
        ));
    }
    for &gp in &PD_GAINS {
        for &gd in &PD_GAINS {
            laws.push((
                format!("pd Γp/Kp={} Γd/Kd={}", gain_text(gp), gain_text(gd)),
                law_with(&base.law, SignalKind::Pd, Some(gp), gd),
            ));
        }
    }
    let scales: &[f64] = if vary_feedback {
        &FEEDBACK_SCALES
    } else {
        &[1.0]
    };
    let mut out = Vec::new();
    for &s in scales {
        for (name, law) in &laws {
            for q in Q_FILTERS_HZ {
                for tail in [TailKind::Keep, TailKind::HoldCorrection] {
                    let mut label = name.clone();
                    if let Some(q) = q {
                        label.push_str(&format!(" q={q}Hz"));
                    }
                    if tail == TailKind::HoldCorrection {
                        label.push_str(" tail=hold_correction");
                    }
                    if vary_feedback {
                        label.push_str(&format!(" ωn×{s}"));
                    }
                    out.push(Candidate {
                        label,
                        law: LawSpec {
                            q_filter_hz: q,
                            tail,
                            ..law.clone()
                        },
                        feedback: scaled_feedback(&base.feedback, s),
                    });
                }
            }
        }
    }
    out
}

/// The experiment one candidate runs: the base with the candidate's law
/// and feedback, one part `main` with `method` only, ending at the first
/// accurate trial (the budget stays `run.trials`).
fn candidate_experiment(base: &Experiment, c: &Candidate, method: Method) -> Experiment {
    let mut e = base.clone();
    e.law = c.law.clone();
    e.feedback = c.feedback.clone();
    e.sweep = None;
    e.run.stop_when_accurate = true;
    e.parts = vec![PartSpec {
        key: MAIN_PART.to_string(),
        title: String::new(),
        methods: vec![MethodName(method)],
        law: None,
        delta_rad: None,
        trials: None,
        stop_when_accurate: None,
        braking: base
            .parts
            .iter()
            .find(|p| p.key == MAIN_PART)
            .and_then(|p| p.braking.clone()),
    }];
    e
}

/// The convergence verdict in a few words: the coupled verdict's kind (and
/// growth factor) where the plan has one, else the diagnostic's flags.
fn verdict_text(d: &crate::ilc::diagnostics::Diagnostic) -> String {
    use crate::ilc::convergence::VerdictKind;
    if let Some(v) = &d.verdict {
        return match v.kind {
            VerdictKind::Monotone => "monotone".to_string(),
            VerdictKind::TransientGrowth => format!("transient growth ×{:.3}", v.growth),
            VerdictKind::Diverges => "diverges".to_string(),
        };
    }
    if d.caveat.is_some() {
        "no prediction".to_string()
    } else if d.predicts_divergence {
        "diverges".to_string()
    } else if d.monotone {
        "monotone".to_string()
    } else if d.predicts_convergence {
        "converges, not monotone".to_string()
    } else {
        "no prediction".to_string()
    }
}

fn try_one(
    base: &Experiment,
    src: &Source,
    base_dir: &Path,
    c: &Candidate,
    method: Method,
) -> Tried {
    let exp = candidate_experiment(base, c, method);
    let plan = match build(&exp, src, base_dir) {
        Ok(p) => p,
        Err(problems) => {
            return Tried {
                candidate: c.clone(),
                verdict: "no prediction".to_string(),
                trial: Trial::Refused(problems.to_string()),
            }
        }
    };
    let d = &plan.parts[0].diagnostic;
    let verdict = verdict_text(d);
    if d.predicts_divergence && d.caveat.is_none() {
        return Tried {
            candidate: c.clone(),
            verdict,
            trial: Trial::Pruned("the linearised diagnostic predicts divergence".to_string()),
        };
    }
    let result = run_scenario(&plan, &StallSpec::default(), false);
    let trial = match result.rows.into_iter().next() {
        Some(row) => Trial::Ran(row),
        None => Trial::Refused("the plan has no run of the method".to_string()),
    };
    Tried {
        candidate: c.clone(),
        verdict,
        trial,
    }
}

/// Runs the search: every candidate of [`candidates`] on `base` (parsed
/// from `src`; relative files are found from `base_dir`), on `threads`
/// workers; `progress(done, total)` after each candidate. The base
/// experiment itself must build (its problems are returned otherwise), so a
/// tune never hides a broken file behind its candidates.
pub fn tune<F>(
    base: &Experiment,
    src: &Source,
    base_dir: &Path,
    opts: &TuneOptions,
    progress: F,
) -> Result<TuneOutcome, Problems>
where
    F: Fn(usize, usize) + Sync,
{
    build(base, src, base_dir)?;
    let cands = candidates(base, opts.vary_feedback);
    let total = cands.len();
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let slots: Vec<std::sync::Mutex<Option<Tried>>> =
        cands.iter().map(|_| std::sync::Mutex::new(None)).collect();
    let workers = opts
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .clamp(1, total.max(1));
    let cancelled = || opts.cancel.is_some_and(|c| c.load(Ordering::Relaxed));
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= total || cancelled() {
                    break;
                }
                let t = try_one(base, src, base_dir, &cands[i], opts.method);
                if let Ok(mut slot) = slots[i].lock() {
                    *slot = Some(t);
                }
                progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
            });
        }
    });
    let tried: Vec<Tried> = slots
        .into_iter()
        .filter_map(|s| s.into_inner().ok().flatten())
        .collect();
    Ok(select(base, tried, total))
}

/// Picks the best candidate (or the closest one) and writes its law into
/// the experiment.
fn select(base: &Experiment, tried: Vec<Tried>, total: usize) -> TuneOutcome {
    let best = (0..tried.len())
        .filter_map(|i| tried[i].key().map(|k| (i, k)))
        .min_by(|a, b| {
            a.1 .0
                .cmp(&b.1 .0)
                .then(a.1 .1.total_cmp(&b.1 .1))
                .then(a.0.cmp(&b.0))
        })
        .map(|(i, _)| i);
    let closest = if best.is_some() {
        None
    } else {
        (0..tried.len())
            .filter(|&i| matches!(tried[i].trial, Trial::Ran(_)))
            .min_by(|&a, &b| tried[a].final_error().total_cmp(&tried[b].final_error()))
    };
    let mut tuned = base.clone();
    if let Some(i) = best.or(closest) {
        tuned.law = tried[i].candidate.law.clone();
        tuned.feedback = tried[i].candidate.feedback.clone();
    }
    TuneOutcome {
        cancelled: tried.len() < total,
        tried,
        best,
        closest,
        tuned,
    }
}
