//! The learning loop: trial, record, metrics, update — repeated.

use crate::error::{Error, Result};
use crate::ilc::metrics::{run_summary, trial_metrics, RunSummary, TrialMetrics};
use crate::ilc::{
    admissibility, ConstraintBox, LawWorkspace, LearningLaw, Method, StopRule, TrialRecord,
    Weighting,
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
            let velocity_ok = match (&b.qd_min, &b.qd_max) {
                (None, None) => true,
                (Some(lo), Some(hi)) => {
                    bounds.qd_min.as_ref() == Some(lo) && bounds.qd_max.as_ref() == Some(hi)
                }
                _ => false,
            };
            if b.q_min != bounds.q_min || b.q_max != bounds.q_max || !velocity_ok {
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
        })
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
    /// Per-trial metrics (SPEC §4), trial 0 first.
    pub trials: Vec<TrialMetrics>,
    /// First accurate trial and robot time.
    pub summary: RunSummary,
    /// The learned feedforward after the last update, `N × dof`, N·m.
    pub u: Signal,
}

/// Runs `settings.trials()` trials of `settings.method()` on `sim` from the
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
    if settings.bounds().dof() != reference.dof() {
        return Err(Error::DimensionMismatch {
            argument: "reference",
            expected: settings.bounds().dof(),
            found: reference.dof(),
        });
    }
    // Refuse a desired trajectory the method cannot guarantee before any
    // trial runs (SPEC §2): eq. 11 for BEA, eq. 13 for COILC.
    match settings.rule() {
        StopRule::Never => {}
        StopRule::ErrorBound { eps } => {
            admissibility::check_bea(reference, settings.bounds(), *eps)?;
        }
        StopRule::OutputConstraint { bounds } | StopRule::Braking { bounds, .. } => {
            admissibility::check_coilc(reference, bounds, settings.mu())?;
        }
    }
    let mut ws = match settings.law().weighting {
        Weighting::Constant => LawWorkspace::new(settings.law(), reference)?,
        Weighting::ModelBased => {
            LawWorkspace::with_estimate(settings.law(), reference, sim.estimate())?
        }
    };
    let mut record = TrialRecord::new(reference.grid, reference.dof());
    let mut u = u0.clone();
    // Metrics are small; a budget far beyond what runs is not preallocated.
    let mut trials = Vec::with_capacity(settings.trials().min(1024));
    for l in 0..settings.trials() {
        sim.run_trial(l, reference, &u, settings.rule(), &mut record)?;
        let m = trial_metrics(&record, settings.bounds())?;
        observer(l, &record, &m, &u);
        let accurate = m.is_accurate(settings.mu());
        trials.push(m);
        if accurate && settings.stop_when_accurate() {
            break;
        }
        settings
            .law
            .update(&record, reference, u0, &mut u, &mut ws)?;
    }
    let summary = run_summary(&trials, settings.mu());
    Ok(IlcOutcome {
        method: settings.method(),
        trials,
        summary,
        u,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ilc::LearningSignal;

    fn boxes() -> (ConstraintBox, ConstraintBox) {
        let pos = ConstraintBox::positions(vec![-1.0, -1.0], vec![1.0, 1.0]).unwrap();
        let full = ConstraintBox::new(
            pos.q_min.clone(),
            pos.q_max.clone(),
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
            bounds: pos.clone(),
        };
        assert!(IlcSettings::new(coilc_pos, law(), full.clone(), 0.05, 3).is_ok());
        // COILC stopping on another box than the run's: refused.
        let other = ConstraintBox::positions(vec![-2.0, -1.0], vec![1.0, 1.0]).unwrap();
        let e = IlcSettings::new(
            StopRule::OutputConstraint { bounds: other },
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
            StopRule::OutputConstraint { bounds: full },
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
