//! The learning loop: trial, record, metrics, update — repeated.

use crate::error::Result;
use crate::ilc::metrics::{run_summary, trial_metrics, RunSummary, TrialMetrics};
use crate::ilc::{
    admissibility, ConstraintBox, LawWorkspace, LearningLaw, Method, StopRule, TrialRecord,
    Weighting,
};
use crate::signal::{Reference, Signal};

use super::Simulator;

/// One ILC run: which method (its stop rule), the shared update law, the
/// constraint box (for metrics and, in COILC, the stop rule), accuracy and
/// budget.
#[derive(Debug, Clone, PartialEq)]
pub struct IlcSettings {
    /// Standard ILC, BEA or COILC; names the run.
    pub method: Method,
    /// The stop rule that ends a trial (the only thing the methods differ in).
    pub rule: StopRule,
    /// The update law, shared by all methods.
    pub law: LearningLaw,
    /// The constraint box every trial is measured against.
    pub bounds: ConstraintBox,
    /// Acceptable accuracy `μ` (rad): a full-length trial with
    /// `sup_t ‖e‖ ≤ μ` is accurate.
    pub mu: f64,
    /// Iteration budget (trials).
    pub trials: usize,
    /// End the run at the first accurate trial (paper step iv) instead of
    /// spending the whole budget.
    pub stop_when_accurate: bool,
}

/// What an ILC run produced.
#[derive(Debug, Clone, PartialEq)]
pub struct IlcOutcome {
    /// The method that ran.
    pub method: Method,
    /// Per-trial metrics (SPEC §4), trial 0 first.
    pub trials: Vec<TrialMetrics>,
    /// First accurate trial and robot time.
    pub summary: RunSummary,
    /// The learned feedforward after the last update, `N × dof`, N·m.
    pub u: Signal,
}

/// Runs `settings.trials` trials of `settings.method` on `sim` from the
/// initial feedforward `u0` (`N × dof`), updating the input between trials
/// with the shared law, in place. Refuses, before the first trial, a desired
/// trajectory that breaks the stop rule's admissibility condition (paper
/// eq. 11 for an error bound, eq. 13 for an output constraint). `observer(trial, record, metrics, u)` sees
/// every trial as it ends, with the input that trial ran (to stream CSV,
/// keep selected trials, draw progress). Allocates per run, not per sample.
pub fn run_ilc<F>(
    sim: &mut Simulator,
    reference: &Reference,
    settings: &IlcSettings,
    u0: &Signal,
    mut observer: F,
) -> Result<IlcOutcome>
where
    F: FnMut(usize, &TrialRecord, &TrialMetrics, &Signal),
{
    settings.law.validate(reference.dof())?;
    settings.rule.validate(reference.dof())?;
    // Refuse a desired trajectory the method cannot guarantee before any
    // trial runs (SPEC §2): eq. 11 for BEA, eq. 13 for COILC.
    match &settings.rule {
        StopRule::Never => {}
        StopRule::ErrorBound { eps } => {
            admissibility::check_bea(reference, &settings.bounds, *eps)?;
        }
        StopRule::OutputConstraint { bounds } | StopRule::Braking { bounds, .. } => {
            admissibility::check_coilc(reference, bounds, settings.mu)?;
        }
    }
    let mut ws = match settings.law.weighting {
        Weighting::Constant => LawWorkspace::new(&settings.law, reference)?,
        Weighting::ModelBased => {
            LawWorkspace::with_estimate(&settings.law, reference, sim.estimate())?
        }
    };
    let mut record = TrialRecord::new(reference.grid, reference.dof());
    let mut u = u0.clone();
    // Metrics are small; a budget far beyond what runs is not preallocated.
    let mut trials = Vec::with_capacity(settings.trials.min(1024));
    for l in 0..settings.trials {
        sim.run_trial(l, reference, &u, &settings.rule, &mut record)?;
        let m = trial_metrics(&record, &settings.bounds)?;
        observer(l, &record, &m, &u);
        let accurate = m.is_accurate(settings.mu);
        trials.push(m);
        if accurate && settings.stop_when_accurate {
            break;
        }
        settings
            .law
            .update(&record, reference, u0, &mut u, &mut ws)?;
    }
    let summary = run_summary(&trials, settings.mu);
    Ok(IlcOutcome {
        method: settings.method,
        trials,
        summary,
        u,
    })
}
