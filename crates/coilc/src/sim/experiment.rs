//! The learning loop: trial, record, metrics, update — repeated.

use crate::error::{Error, Result};
use crate::ilc::metrics::{trial_metrics, workspace_metrics, RunStatus, RunSummary, TrialMetrics};
use crate::ilc::{
    admissibility, ConstraintBox, LawWorkspace, LearningLaw, LearningState, Method, StopRule,
    TrialRecord, Weighting, Workspace,
};
use crate::signal::{Reference, Signal};

use super::Simulator;

/// One ILC run: the stop rule (which *is* the method), the shared update
/// law, the constraint box every trial is measured against, the accuracy
/// `μ` and the iteration budget.
///
/// Built by [`IlcSettings::new`], which refuses settings that contradict
/// themselves: a COILC rule whose box is not the run's box (its position
/// bounds must be the box's, and its velocity bounds, if any, the box's
/// velocity bounds), a box or law of the wrong size, a `μ` that is not
/// positive, an empty budget. The fields are private so that a checked
/// value stays checked.
#[derive(Debug, Clone, PartialEq)]
pub struct IlcSettings {
    rule: StopRule,
    law: LearningLaw,
    bounds: ConstraintBox,
    mu: f64,
    trials: usize,
    stop_when_accurate: bool,
    workspace: Workspace,
}

/// Largest iteration budget [`IlcSettings::new`] accepts (a run keeps one
/// small metrics record per trial).
pub const MAX_TRIALS: usize = 100_000;

impl IlcSettings {
    /// Checked settings for `trials` trials (1 … [`MAX_TRIALS`]) under
    /// `rule` with `law`, measured against `bounds`, accurate at
    /// `sup_t ‖e‖ ≤ mu` (rad, > 0). The run spends the whole budget; see
    /// [`IlcSettings::with_stop_when_accurate`].
    pub fn new(
        rule: StopRule,
        law: LearningLaw,
        bounds: ConstraintBox,
        mu: f64,
        trials: usize,
    ) -> Result<Self> {
        bounds.validate()?;
        let dof = bounds.dof();
        rule.validate(dof)?;
        law.validate(dof)?;
        if let Some(b) = rule.bounds() {
            let velocity_ok = match (b.qd_min(), b.qd_max()) {
                (None, None) => true,
                (Some(lo), Some(hi)) => bounds.qd_min() == Some(lo) && bounds.qd_max() == Some(hi),
                _ => false,
            };
            if b.q_min() != bounds.q_min() || b.q_max() != bounds.q_max() || !velocity_ok {
                return Err(Error::InvalidParameter {
                    name: "rule".into(),
                    reason: format!(
                        "the {} rule stops on a box that is not the run's constraint box",
                        rule.method()
                    ),
                });
            }
        }
        if !(mu.is_finite() && mu > 0.0) {
            return Err(Error::InvalidParameter {
                name: "mu".into(),
                reason: format!("the accuracy must be positive and finite, got {mu}"),
            });
        }
        if !(1..=MAX_TRIALS).contains(&trials) {
            return Err(Error::InvalidParameter {
                name: "trials".into(),
                reason: format!("the budget must be 1 … {MAX_TRIALS} trials, got {trials}"),
            });
        }
        Ok(Self {
            rule,
            law,
            bounds,
            mu,
            trials,
            stop_when_accurate: false,
            workspace: Workspace::none(),
        })
    }

    /// Measure every trial also against `workspace` (resolved on the
    /// simulated arm, `dof` joints): [`TrialMetrics::min_workspace_clearance_m`]
    /// and the samples outside, for every method — the rule stops on its
    /// own copy only for COILC.
    pub fn with_workspace(mut self, workspace: Workspace) -> Result<Self> {
        if !workspace.is_empty() && workspace.dof() != self.bounds.dof() {
            return Err(Error::DimensionMismatch {
                argument: "workspace joints",
                expected: self.bounds.dof(),
                found: workspace.dof(),
            });
        }
        self.workspace = workspace;
        Ok(self)
    }

    /// The workspace constraints every trial is measured against.
    pub fn workspace(&self) -> &Workspace {
        &self.workspace
    }

    /// End the run at the first accurate trial (paper step iv) instead of
    /// spending the whole budget.
    pub fn with_stop_when_accurate(mut self, on: bool) -> Self {
        self.stop_when_accurate = on;
        self
    }

    /// The method: what the stop rule implements.
    pub fn method(&self) -> Method {
        self.rule.method()
    }

    /// The stop rule that ends a trial.
    pub fn rule(&self) -> &StopRule {
        &self.rule
    }

    /// The update law, shared by all methods.
    pub fn law(&self) -> &LearningLaw {
        &self.law
    }

    /// The constraint box every trial is measured against.
    pub fn bounds(&self) -> &ConstraintBox {
        &self.bounds
    }

    /// Acceptable accuracy `μ`, rad.
    pub fn mu(&self) -> f64 {
        self.mu
    }

    /// Iteration budget, trials.
    pub fn trials(&self) -> usize {
        self.trials
    }

    /// Whether the run ends at its first accurate trial.
    pub fn stop_when_accurate(&self) -> bool {
        self.stop_when_accurate
    }
}

/// What an ILC run produced.
#[derive(Debug, Clone, PartialEq)]
pub struct IlcOutcome {
    /// The method that ran.
    pub method: Method,
    /// Index of the first trial this run executed: 0, or the resumed
    /// state's [`LearningState::trial`]. `trials[i]` is trial
    /// `first_trial + i`.
    pub first_trial: usize,
    /// Per-trial metrics of the trials this run executed, trial
    /// `first_trial` first.
    pub trials: Vec<TrialMetrics>,
    /// First accurate trial and robot time over every trial since trial 0
    /// (a resumed run counts the saved history's trials too, so it reports
    /// what the uninterrupted run reports).
    pub summary: RunSummary,
    /// How the run ended: `ok`, or diverged (a trial's simulated state
    /// became non-finite, which ends the run with the trials before it;
    /// or the error grew past [`crate::ilc::metrics::DIVERGENCE_FACTOR`]
    /// times trial 0's).
    pub status: RunStatus,
    /// The learned feedforward after the last update, `N × dof`, N·m (for
    /// a run ended by a non-finite state, the input of the trial that blew
    /// up).
    pub u: Signal,
}

/// The observer of [`RunHooks::observer`]: `(trial, record, metrics, u)`.
type Observer<'a> = Box<dyn FnMut(usize, &TrialRecord, &TrialMetrics, &Signal) + 'a>;
/// The hook of [`RunHooks::on_update`].
type OnUpdate<'a> = Box<dyn FnMut(&LearningState) -> std::result::Result<(), String> + 'a>;

/// What [`run_ilc_with`] does besides running: an observer of every trial,
/// a hook that receives the learning state after every update (to save it
/// atomically), and a saved state to resume from. Build with
/// [`RunHooks::new`] and the builder methods; every part is optional.
///
/// The hooks are called once per trial, never inside the per-sample loop.
#[derive(Default)]
pub struct RunHooks<'a> {
    observer: Option<Observer<'a>>,
    on_update: Option<OnUpdate<'a>>,
    resume: Option<LearningState>,
}

impl std::fmt::Debug for RunHooks<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunHooks")
            .field("observer", &self.observer.is_some())
            .field("on_update", &self.on_update.is_some())
            .field("resume", &self.resume.as_ref().map(LearningState::trial))
            .finish()
    }
}

impl<'a> RunHooks<'a> {
    /// No observer, no update hook, start at trial 0.
    pub fn new() -> Self {
        Self::default()
    }

    /// `observer(trial, record, metrics, u)` sees every trial as it ends,
    /// with the input `u` that trial ran (before the update): to stream
    /// CSV, keep selected trials, draw progress.
    pub fn observer(
        mut self,
        observer: impl FnMut(usize, &TrialRecord, &TrialMetrics, &Signal) + 'a,
    ) -> Self {
        self.observer = Some(Box::new(observer));
        self
    }

    /// `on_update(state)` receives the learning state after every update:
    /// after trial `l` was learned from, `state.trial() = l + 1`,
    /// `state.input()` is the input for trial `l + 1` and
    /// `state.history()` holds trials `0 … l`. Saving it (atomically) lets
    /// a later run resume with [`RunHooks::resume`]. It is not called
    /// after a trial that ends the run without an update (the first
    /// accurate trial with [`IlcSettings::with_stop_when_accurate`]). An
    /// `Err(message)` ends the run with [`Error::Hook`].
    pub fn on_update(
        mut self,
        on_update: impl FnMut(&LearningState) -> std::result::Result<(), String> + 'a,
    ) -> Self {
        self.on_update = Some(Box::new(on_update));
        self
    }

    /// Continue a run from a saved `state` (as written by
    /// [`LearningState::to_json`] from [`RunHooks::on_update`]): the run
    /// executes trials `state.trial() … settings.trials() − 1` from the
    /// saved input and gives the same trials, learned input and summary as
    /// the uninterrupted run. The state must belong to the run
    /// ([`LearningState::check_compatible`] with the settings' law, the
    /// reference's grid and joints) and carry one history entry per
    /// learned trial.
    pub fn resume(mut self, state: LearningState) -> Self {
        self.resume = Some(state);
        self
    }
}

/// Runs `settings.trials()` trials of `settings.method()` on `sim` from the
/// initial feedforward `u0` (`N × dof`), updating the input between trials
/// with the shared law, in place; `observer(trial, record, metrics, u)`
/// sees every trial as it ends, with the input that trial ran. The same as
/// [`run_ilc_with`] with only an observer.
pub fn run_ilc<F>(
    sim: &mut Simulator,
    reference: &Reference,
    settings: &IlcSettings,
    u0: &Signal,
    observer: F,
) -> Result<IlcOutcome>
where
    F: FnMut(usize, &TrialRecord, &TrialMetrics, &Signal),
{
    run_ilc_with(
        sim,
        reference,
        settings,
        u0,
        RunHooks::new().observer(observer),
    )
}

/// Runs trials `first … settings.trials() − 1` of `settings.method()` on
/// `sim` (`first` = 0, or the resumed state's trial), updating the input
/// between trials with the shared law, in place, and calling the `hooks`
/// ([`RunHooks`]).
///
/// Refuses, before the first trial: a desired trajectory that breaks the
/// stop rule's admissibility condition (paper eq. 11 for an error bound,
/// eq. 13 for an output constraint); a `u0` of the wrong shape or with a
/// non-finite value (the error names sample and joint); a resume state that
/// does not belong to the run. A trial whose simulated state becomes
/// non-finite ends the run without an error: the outcome holds the trials
/// before it and its [`IlcOutcome::status`] says where it blew up (the
/// other errors of a trial — bad input, a hook's failure — are errors).
/// Allocates per run and per trial (the learning state's copy of the
/// input), not per sample.
pub fn run_ilc_with(
    sim: &mut Simulator,
    reference: &Reference,
    settings: &IlcSettings,
    u0: &Signal,
    mut hooks: RunHooks<'_>,
) -> Result<IlcOutcome> {
    let grid = reference.grid();
    let dof = reference.dof();
    if settings.bounds().dof() != dof {
        return Err(Error::DimensionMismatch {
            argument: "reference",
            expected: settings.bounds().dof(),
            found: dof,
        });
    }
    if u0.dof() != dof || u0.samples() != grid.intervals {
        return Err(Error::DimensionMismatch {
            argument: "u0",
            expected: grid.intervals * dof,
            found: u0.as_slice().len(),
        });
    }
    // Refuse a desired trajectory the method cannot guarantee before any
    // trial runs: eq. 11 for BEA, eq. 13 for COILC.
    match settings.rule() {
        StopRule::Never => {}
        StopRule::ErrorBound { eps } => {
            admissibility::check_bea(reference, settings.bounds(), *eps)?;
        }
        StopRule::OutputConstraint { bounds, .. } | StopRule::Braking { bounds, .. } => {
            admissibility::check_coilc(reference, bounds, settings.mu())?;
        }
    }
    let mut ws = match settings.law().weighting {
        Weighting::Constant => LawWorkspace::new(settings.law(), reference)?,
        Weighting::ModelBased => {
            LawWorkspace::with_estimate(settings.law(), reference, sim.estimate())?
        }
    };
    // Also checks u0 finite, naming sample and joint.
    let fresh = LearningState::new(0, u0, settings.law(), grid).map_err(|e| match e {
        Error::InvalidParameter { reason, .. } => Error::InvalidParameter {
            name: "u0".into(),
            reason,
        },
        e => e,
    })?;
    let mut state = match hooks.resume.take() {
        None => fresh,
        Some(saved) => {
            saved.check_compatible(settings.law(), grid, dof)?;
            if saved.history().len() != saved.trial() {
                return Err(Error::InvalidParameter {
                    name: "learning state".into(),
                    reason: format!(
                        "it is for trial {} but its history holds {} trials; a resumed run \
                         needs the stop record of every earlier trial",
                        saved.trial(),
                        saved.history().len()
                    ),
                });
            }
            if saved.trial() >= settings.trials() {
                return Err(Error::InvalidParameter {
                    name: "learning state".into(),
                    reason: format!(
                        "it is for trial {}, past the budget of {} trials (0 … {})",
                        saved.trial(),
                        settings.trials(),
                        settings.trials() - 1
                    ),
                });
            }
            saved
        }
    };
    let first = state.trial();
    let mut u = state.input()?;
    let mut record = TrialRecord::new(grid, dof)?;
    // Metrics are small; a budget far beyond what runs is not preallocated.
    let mut trials = Vec::with_capacity((settings.trials() - first).min(1024));
    let mut non_finite = None;
    for l in first..settings.trials() {
        match sim.run_trial(l, reference, &u, settings.rule(), &mut record) {
            Ok(()) => {}
            Err(Error::NonFiniteState { trial, time }) => {
                non_finite = Some((trial, time));
                break;
            }
            // The record refuses a non-finite row (an acceleration or a
            // torque that overflowed before the state did): the same blow-up.
            Err(Error::NonFiniteSample { sample, .. }) => {
                non_finite = Some((l, grid.time(sample)));
                break;
            }
            Err(e) => return Err(e),
        }
        let mut m = trial_metrics(&record, settings.bounds())?;
        workspace_metrics(&mut m, &record, settings.workspace())?;
        if let Some(f) = hooks.observer.as_mut() {
            f(l, &record, &m, &u);
        }
        let accurate = m.is_accurate(settings.mu());
        state.record_trial(m.stop_time, m.reason, m.max_error_norm);
        trials.push(m);
        if accurate && settings.stop_when_accurate() {
            break;
        }
        settings
            .law
            .update(&record, reference, u0, &mut u, &mut ws)?;
        state.set_input(l + 1, &u)?;
        if let Some(f) = hooks.on_update.as_mut() {
            f(&state).map_err(|message| Error::Hook {
                hook: "on_update",
                trial: l,
                message,
            })?;
        }
    }
    let summary = summary_with_history(
        &state,
        first,
        &trials,
        settings.mu(),
        non_finite.map(|(l, _)| l),
    );
    let errors: Vec<f64> = state.history()[..first]
        .iter()
        .map(|t| t.max_error_rad())
        .chain(trials.iter().map(|t| t.max_error_norm))
        .collect();
    Ok(IlcOutcome {
        method: settings.method(),
        first_trial: first,
        trials,
        summary,
        status: RunStatus::assess(&errors, settings.mu(), non_finite),
        u,
    })
}

/// [`RunSummary::from_trials`] over the saved history's trials
/// `0 … first − 1` followed by this run's trials, summing stop times in
/// trial order (as the uninterrupted run does, so the sums agree to the
/// bit); `broken`: the trial whose state became non-finite.
fn summary_with_history(
    state: &LearningState,
    first: usize,
    trials: &[TrialMetrics],
    mu: f64,
    broken: Option<usize>,
) -> RunSummary {
    let earlier = state.history()[..first].iter().map(|t| {
        (
            t.stop_reason().is_completed() && t.max_error_rad() <= mu,
            t.stop_time_s(),
        )
    });
    let now = trials.iter().map(|t| (t.is_accurate(mu), t.stop_time));
    RunSummary::from_trials(earlier.chain(now), broken)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ilc::LearningSignal;

    fn boxes() -> (ConstraintBox, ConstraintBox) {
        let pos = ConstraintBox::positions(vec![-1.0, -1.0], vec![1.0, 1.0]).unwrap();
        let full = ConstraintBox::new(
            pos.q_min().to_vec(),
            pos.q_max().to_vec(),
            Some(vec![-2.0; 2]),
            Some(vec![2.0; 2]),
        )
        .unwrap();
        (pos, full)
    }

    fn law() -> LearningLaw {
        LearningLaw::new(LearningSignal::D { gd: vec![1.0; 2] })
    }

    #[test]
    fn the_method_is_the_rule() {
        let (_, full) = boxes();
        for m in Method::ALL {
            let rule = m.stop_rule(&full, 0.1).unwrap();
            let s = IlcSettings::new(rule, law(), full.clone(), 0.05, 3).unwrap();
            assert_eq!(s.method(), m);
        }
    }

    #[test]
    fn contradictions_are_refused() {
        let (pos, full) = boxes();
        // COILC stopping on positions only, measured against the full box: fine
        // (velocity bounds are then a reported check).
        let coilc_pos = StopRule::OutputConstraint {
            workspace: crate::ilc::Workspace::none(),
            bounds: pos.clone(),
        };
        assert!(IlcSettings::new(coilc_pos, law(), full.clone(), 0.05, 3).is_ok());
        // COILC stopping on another box than the run's: refused.
        let other = ConstraintBox::positions(vec![-2.0, -1.0], vec![1.0, 1.0]).unwrap();
        let e = IlcSettings::new(
            StopRule::OutputConstraint {
                bounds: other,
                workspace: crate::ilc::Workspace::none(),
            },
            law(),
            full.clone(),
            0.05,
            3,
        )
        .unwrap_err();
        assert!(
            e.to_string().contains("not the run's constraint box"),
            "{e}"
        );
        // Velocity bounds the run's box does not have: refused.
        let e = IlcSettings::new(
            StopRule::OutputConstraint {
                bounds: full,
                workspace: crate::ilc::Workspace::none(),
            },
            law(),
            pos.clone(),
            0.05,
            3,
        )
        .unwrap_err();
        assert!(e.to_string().contains("rule"), "{e}");
        // A law of the wrong size, a bad μ, an empty or huge budget.
        let three = LearningLaw::new(LearningSignal::D { gd: vec![1.0; 3] });
        assert!(IlcSettings::new(StopRule::Never, three, pos.clone(), 0.05, 3).is_err());
        for mu in [0.0, -1.0, f64::NAN] {
            let e = IlcSettings::new(StopRule::Never, law(), pos.clone(), mu, 3).unwrap_err();
            assert!(e.to_string().contains("mu"), "{e}");
        }
        for n in [0, MAX_TRIALS + 1] {
            let e = IlcSettings::new(StopRule::Never, law(), pos.clone(), 0.05, n).unwrap_err();
            assert!(e.to_string().contains("trials"), "{e}");
        }
    }
}
