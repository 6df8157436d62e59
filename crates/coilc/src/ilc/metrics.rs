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

/// Run-level numbers (first accurate trial, robot time `Σ S_l`) over trials `0, 1, …`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSummary {
    /// First trial (0-based) that met `μ`, if any.
    pub first_accurate_trial: Option<usize>,
    /// `Σ S_l` over trials `0 … first_accurate_trial` (both included), s;
    /// `None` when never accurate.
    pub robot_time_s: Option<f64>,
    /// `Σ S_l` over all trials, s.
    pub total_time_s: f64,
}

/// Summarises a run for accuracy `mu` (rad).
pub fn run_summary(trials: &[TrialMetrics], mu: f64) -> RunSummary {
    let first = trials.iter().position(|t| t.is_accurate(mu));
    RunSummary {
        first_accurate_trial: first,
        robot_time_s: first.map(|f| trials[..=f].iter().map(|t| t.stop_time).sum()),
        total_time_s: trials.iter().map(|t| t.stop_time).sum(),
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
}
