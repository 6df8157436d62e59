//! Per-trial numbers every run reports. A NaN in a record is never
//! dropped by a maximum: it makes the statistic NaN, and a NaN trial is
//! never accurate.

use crate::error::{Error, Result};
use crate::ilc::record::{nan_max, StopReason, TrialRecord};
use crate::ilc::stop::ConstraintBox;

/// The numbers every run reports for one trial. Error statistics run over every recorded
/// row, the stop row included; the RMS weighs every row equally.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialMetrics {
    /// `S_l`, s.
    pub stop_time: f64,
    /// Why the trial ended.
    pub reason: StopReason,
    /// `sup_t ‖e(t)‖₂`, rad.
    pub max_error_norm: f64,
    /// Per output `sup_t |e_j(t)|`, rad (len `dof`).
    pub max_error: Vec<f64>,
    /// Per output `sqrt(mean_rows e_j²)`, rad (len `dof`).
    pub rms_error: Vec<f64>,
    /// Smallest signed distance of any output to its position bound,
    /// `min_{rows,j} min(q_j − Y_j^min, Y_j^max − q_j)`, rad (negative
    /// outside the box).
    pub min_bound_distance: f64,
    /// The output (0-based) attaining `min_bound_distance`.
    pub min_bound_output: usize,
    /// Rows with some position strictly outside the box (0 for BEA/COILC).
    pub samples_outside: usize,
    /// Rows with some velocity strictly outside the box's velocity bounds
    /// (0 when the box has none).
    pub velocity_violations: usize,
    /// Rows in torque saturation (`record.saturated_samples`).
    pub saturated_samples: usize,
    /// Smallest workspace clearance of any constrained point over the rows,
    /// m (negative: some point left its region); `None` without workspace
    /// constraints ([`workspace_metrics`]).
    pub min_workspace_clearance_m: Option<f64>,
    /// Rows with some constrained point strictly outside its region.
    pub workspace_samples_outside: usize,
    /// Per workspace constraint (in [`crate::ilc::Workspace::constraints`]
    /// order), the rows with its point strictly outside (empty without
    /// workspace constraints).
    pub workspace_outside: Vec<usize>,
}

impl TrialMetrics {
    /// The termination test of BEA/COILC (step iv / d): the trial ran the
    /// whole `[0, T]` and `sup_t ‖e‖₂ ≤ mu` (rad).
    pub fn is_accurate(&self, mu: f64) -> bool {
        self.reason.is_completed() && self.max_error_norm <= mu
    }
}

/// Computes [`TrialMetrics`] of `record` against `bounds` (same `dof`; the
/// record must hold at least one row).
pub fn trial_metrics(record: &TrialRecord, bounds: &ConstraintBox) -> Result<TrialMetrics> {
    bounds.validate()?;
    let dof = record.dof();
    if bounds.dof() != dof {
        return Err(Error::DimensionMismatch {
            argument: "constraint box",
            expected: dof,
            found: bounds.dof(),
        });
    }
    let rows = record.len();
    if rows == 0 {
        return Err(Error::InvalidParameter {
            name: "record".into(),
            reason: "the trial recorded no rows".into(),
        });
    }
    let mut m = TrialMetrics {
        stop_time: record.stop_time(),
        reason: record.reason(),
        max_error_norm: record.max_error_norm(),
        max_error: vec![0.0; dof],
        rms_error: vec![0.0; dof],
        min_bound_distance: f64::INFINITY,
        min_bound_output: 0,
        samples_outside: 0,
        velocity_violations: 0,
        saturated_samples: record.saturated_samples(),
        min_workspace_clearance_m: None,
        workspace_samples_outside: 0,
        workspace_outside: Vec::new(),
    };
    for k in 0..rows {
        let (e, q, v) = (
            record.e().sample(k),
            record.q().sample(k),
            record.qd().sample(k),
        );
        let mut outside = false;
        let mut too_fast = false;
        for j in 0..dof {
            m.max_error[j] = nan_max(m.max_error[j], e[j].abs());
            m.rms_error[j] += e[j] * e[j];
            let (d, _) = bounds.position_distance(j, q[j]);
            // A NaN distance is taken too, so it cannot hide.
            if d < m.min_bound_distance || d.is_nan() {
                m.min_bound_distance = d;
                m.min_bound_output = j;
            }
            outside |= d < 0.0;
            if let (Some(lo), Some(hi)) = (&bounds.qd_min(), &bounds.qd_max()) {
                too_fast |= v[j] < lo[j] || v[j] > hi[j];
            }
        }
        m.samples_outside += outside as usize;
        m.velocity_violations += too_fast as usize;
    }
    for r in &mut m.rms_error {
        *r = (*r / rows as f64).sqrt();
    }
    Ok(m)
}

/// Fills the workspace fields of `m` from `record`'s positions against
/// `workspace` (resolved on the simulated arm; nothing to do when empty). A
/// NaN clearance counts as outside and makes the minimum NaN.
pub fn workspace_metrics(
    m: &mut TrialMetrics,
    record: &TrialRecord,
    workspace: &crate::ilc::Workspace,
) -> Result<()> {
    if workspace.is_empty() {
        return Ok(());
    }
    let mut c = vec![0.0; workspace.len()];
    let mut outside = vec![0usize; workspace.len()];
    let (mut min, mut rows_out) = (f64::INFINITY, 0usize);
    for k in 0..record.len() {
        workspace.clearances(record.q().sample(k), &mut c)?;
        let mut any = false;
        for (o, &x) in outside.iter_mut().zip(&c) {
            let out = x.is_nan() || x < 0.0;
            *o += out as usize;
            any |= out;
            if x < min || x.is_nan() {
                min = x;
            }
        }
        rows_out += any as usize;
    }
    m.min_workspace_clearance_m = Some(min);
    m.workspace_samples_outside = rows_out;
    m.workspace_outside = outside;
    Ok(())
}

/// Run-level numbers (first accurate trial, whether accuracy held, robot
/// time `Σ S_l`) over trials `0, 1, …`. A trial is accurate only when it
/// ran to `T` with `sup ‖e‖₂ ≤ μ` ([`TrialMetrics::is_accurate`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSummary {
    /// First trial (0-based) that met `μ`, if any.
    pub first_accurate_trial: Option<usize>,
    /// Whether every trial that ran after the first accurate one was
    /// accurate too (`false` when no trial was accurate).
    pub stayed_accurate: bool,
    /// The first trial after `first_accurate_trial` that was not accurate
    /// (a stopped trial, an error above `μ`, or a trial whose simulation
    /// became non-finite), if any.
    pub accuracy_lost_at_trial: Option<usize>,
    /// `Σ S_l` over trials `0 … first_accurate_trial` (both included), s;
    /// `None` when never accurate.
    pub robot_time_s: Option<f64>,
    /// `Σ S_l` over all trials, s.
    pub total_time_s: f64,
}

impl RunSummary {
    /// The summary of trials `0, 1, …` from, per trial, whether it was
    /// accurate and its stop time `S_l` (s), summed in trial order;
    /// `broken`: a trial after the last one that began but did not end (its
    /// simulated state became non-finite), which counts as not accurate and
    /// adds no time.
    pub fn from_trials(
        accurate: impl IntoIterator<Item = (bool, f64)>,
        broken: Option<usize>,
    ) -> Self {
        let mut first = None;
        let mut lost = None;
        let mut robot = None;
        let mut total = 0.0;
        for (l, (ok, s)) in accurate.into_iter().enumerate() {
            total += s;
            match (first, ok) {
                (None, true) => {
                    first = Some(l);
                    robot = Some(total);
                }
                (Some(_), false) if lost.is_none() => lost = Some(l),
                _ => {}
            }
        }
        if first.is_some() && lost.is_none() {
            lost = broken;
        }
        RunSummary {
            first_accurate_trial: first,
            stayed_accurate: first.is_some() && lost.is_none(),
            accuracy_lost_at_trial: lost,
            robot_time_s: robot,
            total_time_s: total,
        }
    }
}

/// Summarises a run for accuracy `mu` (rad).
pub fn run_summary(trials: &[TrialMetrics], mu: f64) -> RunSummary {
    RunSummary::from_trials(
        trials.iter().map(|t| (t.is_accurate(mu), t.stop_time)),
        None,
    )
}

/// A run whose last trial's `sup ‖e‖₂` exceeds both `μ` and this many
/// times trial 0's has diverged: learning made the tracking worse by an
/// order of magnitude.
pub const DIVERGENCE_FACTOR: f64 = 10.0;

/// How a run ended: the `status` of `coilc run`'s `summary.json` and of a
/// sweep's journal (`"ok"`, or `"diverged at trial …: …"`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RunStatus {
    /// Every trial ended (at `T` or by its stop rule) and the error did not
    /// grow past [`DIVERGENCE_FACTOR`] times trial 0's.
    Ok,
    /// Trial `trial`'s simulated state became non-finite at `time_s` (s);
    /// the run ended there and the trials before it are its result.
    NonFinite {
        /// The 0-based trial that blew up.
        trial: usize,
        /// Simulation time of the first non-finite state, s.
        time_s: f64,
    },
    /// The last trial's `sup ‖e‖₂` exceeds `μ` and [`DIVERGENCE_FACTOR`]
    /// times trial 0's (or is not a number).
    Grew {
        /// The last trial (0-based).
        trial: usize,
        /// Its `sup ‖e‖₂`, rad.
        error_rad: f64,
        /// Trial 0's `sup ‖e‖₂`, rad.
        start_rad: f64,
    },
}

impl RunStatus {
    /// The status of a run whose trials `0 … L` had errors `errors`
    /// (`sup ‖e‖₂` per trial, rad) at accuracy `mu` (rad); `non_finite`:
    /// the trial and time (s) at which the next trial's state became
    /// non-finite, if it did.
    pub fn assess(errors: &[f64], mu: f64, non_finite: Option<(usize, f64)>) -> Self {
        if let Some((trial, time_s)) = non_finite {
            return RunStatus::NonFinite { trial, time_s };
        }
        match (errors.first(), errors.last()) {
            // `!(a <= b)` so that a NaN error is never `ok`.
            (Some(&start), Some(&last)) if !(last <= mu || last <= DIVERGENCE_FACTOR * start) => {
                RunStatus::Grew {
                    trial: errors.len() - 1,
                    error_rad: last,
                    start_rad: start,
                }
            }
            _ => RunStatus::Ok,
        }
    }

    /// Whether the run is `ok` (neither non-finite nor grown).
    pub fn is_ok(&self) -> bool {
        matches!(self, RunStatus::Ok)
    }

    /// Whether the run diverged (non-finite or grown).
    pub fn diverged(&self) -> bool {
        !self.is_ok()
    }
}

impl std::fmt::Display for RunStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            RunStatus::Ok => f.write_str("ok"),
            RunStatus::NonFinite { trial, time_s } => write!(
                f,
                "diverged at trial {trial}: the simulated state became non-finite at t = {time_s:.3} s"
            ),
            RunStatus::Grew {
                trial,
                error_rad,
                start_rad,
            } => write!(
                f,
                "diverged at trial {trial}: its error {error_rad:.4e} rad is more than \
                 {DIVERGENCE_FACTOR} times trial 0's ({start_rad:.4e} rad)"
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::signal::TimeGrid;

    #[test]
    fn metrics_closed_form() {
        let grid = TimeGrid::new(0.1, 3).unwrap();
        let mut r = TrialRecord::new(grid, 2).unwrap();
        let z = [0.0, 0.0];
        // Box: joint 1 in [-1, 1], joint 2 in [0, 2]; velocity ±1.
        let b = ConstraintBox::new(
            vec![-1.0, 0.0],
            vec![1.0, 2.0],
            Some(vec![-1.0; 2]),
            Some(vec![1.0; 2]),
        )
        .unwrap();
        r.push(0.0, true, &[0.0, 1.0], &z, &z, &z, &z, &[0.3, 0.4])
            .unwrap();
        r.push(
            0.1,
            true,
            &[0.5, 2.1],
            &[0.0, 1.5],
            &z,
            &z,
            &z,
            &[-0.6, 0.0],
        )
        .unwrap();
        r.push(0.15, false, &[0.9, 1.0], &z, &z, &z, &z, &[0.0, 0.8])
            .unwrap();
        r.finish(0.15, StopReason::PositionMax(1)).unwrap();
        r.count_saturated();
        let m = trial_metrics(&r, &b).unwrap();
        assert_eq!(m.stop_time, 0.15);
        assert!((m.max_error_norm - 0.8).abs() < 1e-15);
        assert_eq!(m.max_error, vec![0.6, 0.8]);
        assert!((m.rms_error[0] - ((0.09 + 0.36) / 3.0f64).sqrt()).abs() < 1e-15);
        assert!((m.rms_error[1] - ((0.16 + 0.64) / 3.0f64).sqrt()).abs() < 1e-15);
        assert!((m.min_bound_distance + 0.1).abs() < 1e-12);
        assert_eq!(m.min_bound_output, 1);
        assert_eq!(
            (
                m.samples_outside,
                m.velocity_violations,
                m.saturated_samples
            ),
            (1, 1, 1)
        );
        assert!(!m.is_accurate(10.0), "a stopped trial is never accurate");

        let mut done = m.clone();
        done.reason = StopReason::Completed;
        done.stop_time = 0.3;
        let s = run_summary(&[m.clone(), done.clone(), done], 0.8);
        assert_eq!(s.first_accurate_trial, Some(1));
        assert!((s.robot_time_s.unwrap() - 0.45).abs() < 1e-15);
        assert!((s.total_time_s - 0.75).abs() < 1e-15);
        assert_eq!(run_summary(&[m], 0.8).robot_time_s, None);
    }

    /// A constructed history: accurate at trial 2, stopped (hence not
    /// accurate, though its error is tiny) at trial 4, accurate again.
    #[test]
    fn accuracy_held_and_lost_over_a_constructed_history() {
        let t = |ok: bool| (ok, 1.0);
        let s = RunSummary::from_trials([false, false, true, true, false, true].map(t), None);
        assert_eq!(s.first_accurate_trial, Some(2));
        assert_eq!(s.accuracy_lost_at_trial, Some(4));
        assert!(!s.stayed_accurate);
        assert_eq!(s.robot_time_s, Some(3.0));
        assert_eq!(s.total_time_s, 6.0);
        let held = RunSummary::from_trials([false, true, true].map(t), None);
        assert!(held.stayed_accurate);
        assert_eq!(held.accuracy_lost_at_trial, None);
        // A trial that blew up after accuracy loses it.
        let blown = RunSummary::from_trials([false, true, true].map(t), Some(3));
        assert!(!blown.stayed_accurate);
        assert_eq!(blown.accuracy_lost_at_trial, Some(3));
        let never = RunSummary::from_trials([false, false].map(t), Some(2));
        assert!(!never.stayed_accurate);
        assert_eq!(
            (never.first_accurate_trial, never.accuracy_lost_at_trial),
            (None, None)
        );
    }

    #[test]
    fn a_stopped_trial_is_never_accurate_and_loses_accuracy() {
        let done = |e: f64| TrialMetrics {
            stop_time: 2.0,
            reason: StopReason::Completed,
            max_error_norm: e,
            max_error: vec![e],
            rms_error: vec![e],
            min_bound_distance: 1.0,
            min_bound_output: 0,
            samples_outside: 0,
            velocity_violations: 0,
            saturated_samples: 0,
            min_workspace_clearance_m: None,
            workspace_samples_outside: 0,
            workspace_outside: Vec::new(),
        };
        let mut stopped = done(2e-4);
        stopped.reason = StopReason::VelocityMax(0);
        stopped.stop_time = 0.012;
        let s = run_summary(&[stopped.clone(), done(1e-3), stopped, done(1e-3)], 1e-2);
        assert_eq!(s.first_accurate_trial, Some(1));
        assert_eq!(s.accuracy_lost_at_trial, Some(2));
        assert!(!s.stayed_accurate);
        // Standard ILC accurate at trial 1, then 33.9 rad: lost at 2, and
        // the run's status says it diverged.
        let errors = [0.5, 1e-3, 33.9];
        let s = run_summary(&errors.map(done), 1e-2);
        assert_eq!(
            (s.first_accurate_trial, s.accuracy_lost_at_trial),
            (Some(1), Some(2))
        );
        let st = RunStatus::assess(&errors, 1e-2, None);
        assert!(st.diverged());
        assert!(
            st.to_string()
                .starts_with("diverged at trial 2: its error 3.3900e1 rad"),
            "{st}"
        );
        assert!(RunStatus::assess(&[0.5, 4.9], 1e-2, None).is_ok());
        assert!(RunStatus::assess(&[0.5, f64::NAN], 1e-2, None).diverged());
        assert_eq!(
            RunStatus::assess(&[0.5], 1e-2, Some((19, 7.1794))).to_string(),
            "diverged at trial 19: the simulated state became non-finite at t = 7.179 s"
        );
    }
}
