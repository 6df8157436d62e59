//! `coilc tune`: a search over learning laws for one method on the
//! experiment's simulated arm and its `[uncertainty]` draws.
//!
//! The question an engineer bringing their own arm asks first is which law
//! learns on *their* plant. A tune answers it by trying: each candidate is
//! the experiment with only its `[law]` (and, with
//! [`TuneOptions::vary_feedback`], its `[feedback]`) replaced, built through
//! the same checks as a file and run by the sweep's per-scenario runner
//! ([`run_scenario`]) with only the chosen method, for the whole budget
//! `run.trials`. With an `[uncertainty]` section it runs on every plant the
//! convergence verdict is the worst over: the simulated arm and the
//! section's extreme draws ([`super::Plan::uncertainty_draws`], the same
//! models the verdict uses), and a candidate scores as its worst plant. The
//! linearised diagnostic of each candidate's law (the worst over those
//! plants) prunes those it predicts to diverge before any trial is
//! simulated.
//!
//! The search space (see [`candidates`]) covers the choices that decide
//! convergence in practice: the signal (D or PD), the gains relative to the
//! feedback (`Γ_d = r_d K_d`, `Γ_p = r_p K_p`), a zero-phase Q-filter
//! (against high-frequency growth) and the tail rule after an early stop.
//!
//! Objective ([`Grade`], [`score_cmp`]), on the worst plant: first the laws
//! that reach `μ` with no sample outside the box and stay within `μ` in
//! every later trial, then those that reach `μ` and lose it, then the rest;
//! within a class the fewest trials to `μ`, ties by robot time `Σ S_l`.

use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use crate::ilc::Method;

use super::build::{build, MAIN_PART, SIMULATED_ARM};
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

/// How one run of a candidate fared, best first: the objective's classes.
/// A law that reaches `μ` and then loses it ranks below every law that
/// keeps it, however much sooner it got there: on a robot it would be
/// taken at a trial that is not accurate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Grade {
    /// Reached `μ` with no sample outside the box and every later trial of
    /// the budget stayed within `μ`.
    Holds,
    /// Reached `μ` with no sample outside the box, but a later trial was
    /// not accurate ([`MethodRow::accuracy_lost_at_trial`]).
    Lost,
    /// Finished with no sample outside the box without reaching `μ`.
    Never,
    /// Some sample left the box or a workspace constraint's region.
    Violates,
    /// Diverged or failed (`status` is not `ok`).
    Failed,
}

impl Grade {
    /// The grade of one run.
    pub fn of(r: &MethodRow) -> Self {
        if r.status != "ok" {
            Self::Failed
        } else if r.violations > 0 || r.workspace_violations > 0 {
            Self::Violates
        } else if r.first_accurate_trial.is_none() {
            Self::Never
        } else if r.accuracy_lost_at_trial.is_some() {
            Self::Lost
        } else {
            Self::Holds
        }
    }

    /// The run reached `μ` with no sample outside the box and finished
    /// normally ([`Grade::Holds`] or [`Grade::Lost`]).
    pub fn reaches_mu(self) -> bool {
        self <= Self::Lost
    }
}

/// The objective's order of runs (smaller is better): [`Grade`], then
/// trials to `μ`, then robot time `Σ S_l` (s), then the last trial's
/// `sup‖e‖` (rad; the only key left for a run that never reached `μ`).
pub fn score_cmp(a: &MethodRow, b: &MethodRow) -> std::cmp::Ordering {
    let key = |r: &MethodRow| {
        (
            Grade::of(r),
            r.first_accurate_trial.unwrap_or(usize::MAX),
            r.robot_time_s.unwrap_or(f64::INFINITY),
            r.final_max_error_rad
                .filter(|x| x.is_finite())
                .unwrap_or(f64::INFINITY),
        )
    };
    let (ka, kb) = (key(a), key(b));
    ka.0.cmp(&kb.0)
        .then(ka.1.cmp(&kb.1))
        .then(ka.2.total_cmp(&kb.2))
        .then(ka.3.total_cmp(&kb.3))
}

/// One plant's run of a candidate.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantRun {
    /// The plant: [`super::SIMULATED_ARM`] or an `[uncertainty]` draw's
    /// name ([`super::Plan::uncertainty_draws`]).
    pub plant: String,
    /// The method's row on that plant, as a sweep records it.
    pub row: MethodRow,
}

/// A candidate's runs on every plant.
#[derive(Debug, Clone, PartialEq)]
pub struct Runs {
    /// The simulated arm first, then the `[uncertainty]` draws in the
    /// verdict's order.
    plants: Vec<PlantRun>,
    /// The plant whose run scores worst ([`score_cmp`]; the first such on
    /// a tie): the candidate's score.
    worst: usize,
}

impl Runs {
    /// The runs with their worst plant found; `None` without a run.
    pub fn new(plants: Vec<PlantRun>) -> Option<Self> {
        if plants.is_empty() {
            return None;
        }
        let mut worst = 0;
        for (i, p) in plants.iter().enumerate() {
            if score_cmp(&p.row, &plants[worst].row).is_gt() {
                worst = i;
            }
        }
        Some(Self { plants, worst })
    }

    /// Every plant's run: the simulated arm first, then the
    /// `[uncertainty]` draws in the verdict's order.
    pub fn plants(&self) -> &[PlantRun] {
        &self.plants
    }

    /// The index in [`Runs::plants`] of the plant whose run scores worst
    /// ([`score_cmp`]; the first such on a tie): the candidate's score.
    pub fn worst(&self) -> usize {
        self.worst
    }

    /// The worst plant's run.
    pub fn row(&self) -> &MethodRow {
        &self.plants[self.worst].row
    }

    /// The worst plant's name.
    pub fn worst_plant(&self) -> &str {
        &self.plants[self.worst].plant
    }
}

/// What became of a candidate.
#[derive(Debug, Clone, PartialEq)]
pub enum Trial {
    /// Not simulated: the linearised diagnostic predicts divergence.
    Pruned(String),
    /// The plan's checks refused the candidate (e.g. a gain too large for
    /// the sample step); the message says why.
    Refused(String),
    /// Simulated on every plant.
    Ran(Runs),
}

/// One candidate and its result.
#[derive(Debug, Clone, PartialEq)]
pub struct Tried {
    /// The candidate.
    pub candidate: Candidate,
    /// The convergence verdict for the candidate's law, the worst over the
    /// plants (`monotone`, `transient growth ×G`, `diverges`, or, without a
    /// coupled verdict, `converges, not monotone` / `no prediction`).
    pub verdict: String,
    /// The result.
    pub trial: Trial,
}

impl Tried {
    /// On every plant the run reached `μ` with no sample outside the box
    /// and finished normally (it may have lost accuracy later: see
    /// [`Grade`]).
    pub fn succeeded(&self) -> bool {
        matches!(&self.trial, Trial::Ran(r) if Grade::of(r.row()).reaches_mu())
    }

    /// The worst plant's run, if the candidate ran.
    pub fn row(&self) -> Option<&MethodRow> {
        match &self.trial {
            Trial::Ran(r) => Some(r.row()),
            _ => None,
        }
    }
}

/// The candidates' order: those that ran by their worst plant's
/// [`score_cmp`], then the pruned, then the refused; ties in
/// [`candidates`] order.
pub fn ranking(tried: &[Tried]) -> Vec<usize> {
    let class = |t: &Tried| match t.trial {
        Trial::Ran(_) => 0,
        Trial::Pruned(_) => 1,
        Trial::Refused(_) => 2,
    };
    let mut idx: Vec<usize> = (0..tried.len()).collect();
    idx.sort_by(|&a, &b| {
        let (ta, tb) = (&tried[a], &tried[b]);
        class(ta)
            .cmp(&class(tb))
            .then_with(|| match (ta.row(), tb.row()) {
                (Some(ra), Some(rb)) => score_cmp(ra, rb),
                _ => std::cmp::Ordering::Equal,
            })
            .then(a.cmp(&b))
    });
    idx
}

/// The result of a tune.
#[derive(Debug, Clone)]
pub struct TuneOutcome {
    /// Every candidate, in [`candidates`] order.
    pub tried: Vec<Tried>,
    /// The best successful candidate (index into `tried`), if any: the
    /// first of [`ranking`].
    pub best: Option<usize>,
    /// Without a success: the candidate that ran and scored best, if any.
    pub closest: Option<usize>,
    /// The experiment with the best (or closest) candidate's law and
    /// feedback; the input experiment when nothing ran.
    pub tuned: Experiment,
    /// `true` when Ctrl-C ended the search early.
    pub cancelled: bool,
}

impl TuneOutcome {
    /// What limits the closest candidate when none succeeded: divergence, a
    /// stall at a constraint, torque saturation, or too few trials (on its
    /// worst plant).
    pub fn limitation(&self) -> Option<String> {
        Some(limitation_of(self.tried[self.closest?].row()?))
    }

    /// The candidates in [`ranking`] order.
    pub fn ranking(&self) -> Vec<usize> {
        ranking(&self.tried)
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
    if r.workspace_violations > 0 {
        return format!(
            "{} samples outside a workspace constraint",
            r.workspace_violations
        );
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
/// and feedback, one part `main` with `method` only, for the whole budget
/// `run.trials` (not ending at the first accurate trial: whether accuracy
/// holds afterwards is part of the objective).
fn candidate_experiment(base: &Experiment, c: &Candidate, method: Method) -> Experiment {
    let mut e = base.clone();
    e.law = c.law.clone();
    e.feedback = c.feedback.clone();
    e.sweep = None;
    e.run.stop_when_accurate = false;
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
    // The simulated arm, then each `[uncertainty]` draw in its place: the
    // same plan (law, feedback, box, controller on the estimate) run on
    // every plant the verdict is the worst over. A draw changes masses
    // only, never the kinematics, so what the plan resolved on the
    // simulated arm's frames (the workspace constraints) holds for it too.
    let mut plan = plan;
    let mut draws = std::mem::take(&mut plan.uncertainty_draws);
    // A draw that is the simulated arm itself (a range that starts at the
    // file's payload) would only repeat its run.
    draws.retain(|(_, m)| *m != plan.truth);
    let mut plants = Vec::with_capacity(1 + draws.len());
    for (name, model) in std::iter::once((SIMULATED_ARM.to_string(), None))
        .chain(draws.into_iter().map(|(n, m)| (n, Some(m))))
    {
        if let Some(m) = model {
            plan.truth = m;
        }
        match run_scenario(&plan, &StallSpec::default(), false)
            .rows
            .into_iter()
            .next()
        {
            Some(row) => plants.push(PlantRun { plant: name, row }),
            None => {
                return Tried {
                    candidate: c.clone(),
                    verdict,
                    trial: Trial::Refused("the plan has no run of the method".to_string()),
                }
            }
        }
    }
    let trial = match Runs::new(plants) {
        Some(r) => Trial::Ran(r),
        None => Trial::Refused("no plant to run on".to_string()),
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
    let first = ranking(&tried)
        .first()
        .copied()
        .filter(|&i| tried[i].row().is_some());
    let (best, closest) = match first {
        Some(i) if tried[i].succeeded() => (Some(i), None),
        other => (None, other),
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
