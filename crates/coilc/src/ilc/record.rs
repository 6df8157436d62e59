//! What one trial recorded, and why it ended.

use std::fmt;

use crate::error::{Error, Result};
use crate::signal::{Signal, TimeGrid};

/// Why a trial ended. `Completed` is the full-length trial; every other
/// variant is a stop rule that fired. A stop is a normal outcome, never an
/// [`Error`]. Joint fields are 0-based; `Display` prints SPEC §7's
/// `stop_reason` strings with 1-based joint numbers (`position_max:2`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StopReason {
    /// The trial ran the whole `[0, T]`.
    Completed,
    /// BEA: `‖y − y_d‖` reached `ε`.
    ErrorBound,
    /// COILC: joint `j`'s position reached its lower bound.
    PositionMin(usize),
    /// COILC: joint `j`'s position reached its upper bound.
    PositionMax(usize),
    /// COILC: joint `j`'s velocity reached its lower bound.
    VelocityMin(usize),
    /// COILC: joint `j`'s velocity reached its upper bound.
    VelocityMax(usize),
    /// Hardware-safe COILC: joint `j` came within braking distance of a
    /// position bound (SPEC §6).
    Braking(usize),
}

impl StopReason {
    /// `true` for [`StopReason::Completed`].
    pub fn is_completed(&self) -> bool {
        matches!(self, StopReason::Completed)
    }

    /// The joint the stop belongs to, 0-based, if any.
    pub fn joint(&self) -> Option<usize> {
        match *self {
            StopReason::PositionMin(j)
            | StopReason::PositionMax(j)
            | StopReason::VelocityMin(j)
            | StopReason::VelocityMax(j)
            | StopReason::Braking(j) => Some(j),
            StopReason::Completed | StopReason::ErrorBound => None,
        }
    }
}

impl fmt::Display for StopReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            StopReason::Completed => f.write_str("completed"),
            StopReason::ErrorBound => f.write_str("error_bound"),
            StopReason::PositionMin(j) => write!(f, "position_min:{}", j + 1),
            StopReason::PositionMax(j) => write!(f, "position_max:{}", j + 1),
            StopReason::VelocityMin(j) => write!(f, "velocity_min:{}", j + 1),
            StopReason::VelocityMax(j) => write!(f, "velocity_max:{}", j + 1),
            StopReason::Braking(j) => write!(f, "braking:{}", j + 1),
        }
    }
}

/// The samples of one trial, preallocated for the whole grid.
///
/// Rows `0 … K` are the grid samples `t_k = k·h` with `t_K ≤ S_l`. A trial
/// that stopped strictly between two samples has one more row, the state at
/// the stop time `S_l` (SPEC §3); `grid_rows()` tells how many rows are on
/// the grid. Per row:
/// - `t` (s), `q` (rad), `qd` (rad/s): the measured state at that time;
/// - `qdd` (rad/s²): the acceleration just after the row's torque is
///   applied (`t⁺`), from the plant's forward dynamics in simulation;
/// - `tau` (N·m): the torque applied on `[t_k, t_{k+1})` after saturation;
/// - `u` (N·m): the learned feedforward in force on that interval;
/// - `e` (rad): `y_d − y` at that time.
///
/// [`TrialRecord::push`] never allocates, so a robot driver can fill a
/// record inside its 1 kHz loop.
#[derive(Debug, Clone)]
pub struct TrialRecord {
    grid: TimeGrid,
    len: usize,
    grid_rows: usize,
    /// Time of each row, s (len `capacity`; rows `len..` are stale).
    pub t: Vec<f64>,
    /// Joint positions, rad.
    pub q: Signal,
    /// Joint velocities, rad/s.
    pub qd: Signal,
    /// Joint accelerations at `t⁺`, rad/s².
    pub qdd: Signal,
    /// Applied (saturated) torque, N·m.
    pub tau: Signal,
    /// Feedforward in force, N·m.
    pub u: Signal,
    /// Tracking error `y_d − y`, rad.
    pub e: Signal,
    /// `S_l`: when the trial ended, s (`T` for a completed trial).
    pub stop_time: f64,
    /// Why the trial ended.
    pub reason: StopReason,
    /// Number of rows whose torque was clipped at a limit on some joint.
    pub saturated_samples: usize,
}

impl TrialRecord {
    /// A record with room for every sample of `grid` plus the stop row.
    pub fn new(grid: TimeGrid, dof: usize) -> Self {
        let cap = grid.samples() + 1;
        Self {
            grid,
            len: 0,
            grid_rows: 0,
            t: vec![0.0; cap],
            q: Signal::zeros(cap, dof),
            qd: Signal::zeros(cap, dof),
            qdd: Signal::zeros(cap, dof),
            tau: Signal::zeros(cap, dof),
            u: Signal::zeros(cap, dof),
            e: Signal::zeros(cap, dof),
            stop_time: 0.0,
            reason: StopReason::Completed,
            saturated_samples: 0,
        }
    }

    /// The grid this record was sized for.
    pub fn grid(&self) -> TimeGrid {
        self.grid
    }

    /// Number of outputs (joints).
    pub fn dof(&self) -> usize {
        self.q.dof()
    }

    /// Rows recorded so far.
    pub fn len(&self) -> usize {
        self.len
    }

    /// `true` before the first row.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Rows that lie on the grid (`K + 1`); `len() − grid_rows()` is 1 when
    /// the trial stopped between samples, else 0.
    pub fn grid_rows(&self) -> usize {
        self.grid_rows
    }

    /// Forgets all rows (keeps the memory).
    pub fn clear(&mut self) {
        self.len = 0;
        self.grid_rows = 0;
        self.stop_time = 0.0;
        self.reason = StopReason::Completed;
        self.saturated_samples = 0;
    }

    /// Appends one row; `on_grid` says whether `t` is a grid sample (all grid
    /// rows must come first). All slices have len `dof`. Allocation-free,
    /// also on the error path. Refuses a slice of another length, a row past
    /// the capacity or a grid row after the stop row.
    #[allow(clippy::too_many_arguments)]
    pub fn push(
        &mut self,
        t: f64,
        on_grid: bool,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        tau: &[f64],
        u: &[f64],
        e: &[f64],
    ) -> Result<()> {
        if self.len == self.t.len() || (on_grid && self.grid_rows != self.len) {
            return Err(Error::InvalidParameter {
                name: "trial record".into(),
                reason: format!(
                    "row {} at t = {t} s does not fit: {} rows, {} on the grid",
                    self.len, self.len, self.grid_rows
                ),
            });
        }
        let dof = self.dof();
        for (argument, x) in [
            ("q", q),
            ("qd", qd),
            ("qdd", qdd),
            ("tau", tau),
            ("u", u),
            ("e", e),
        ] {
            if x.len() != dof {
                return Err(Error::DimensionMismatch {
                    argument,
                    expected: dof,
                    found: x.len(),
                });
            }
        }
        let k = self.len;
        self.t[k] = t;
        self.q.sample_mut(k).copy_from_slice(q);
        self.qd.sample_mut(k).copy_from_slice(qd);
        self.qdd.sample_mut(k).copy_from_slice(qdd);
        self.tau.sample_mut(k).copy_from_slice(tau);
        self.u.sample_mut(k).copy_from_slice(u);
        self.e.sample_mut(k).copy_from_slice(e);
        self.len += 1;
        if on_grid {
            self.grid_rows += 1;
        }
        Ok(())
    }

    /// Marks the end of the trial at `stop_time` (s) for `reason`.
    pub fn finish(&mut self, stop_time: f64, reason: StopReason) {
        self.stop_time = stop_time;
        self.reason = reason;
    }

    /// `sup_t ‖e(t)‖₂` over every recorded row (including the stop row), rad.
    pub fn max_error_norm(&self) -> f64 {
        (0..self.len)
            .map(|k| self.e.sample(k).iter().map(|v| v * v).sum::<f64>().sqrt())
            .fold(0.0, f64::max)
    }
}

impl std::str::FromStr for StopReason {
    type Err = Error;
    /// Parses the [`Display`](fmt::Display) form: `completed`,
    /// `error_bound`, `position_min:J`, `position_max:J`, `velocity_min:J`,
    /// `velocity_max:J`, `braking:J` with `J ≥ 1`.
    fn from_str(s: &str) -> Result<Self> {
        let bad = || Error::InvalidParameter {
            name: "stop_reason".into(),
            reason: format!(
                "`{s}` is not a stop reason (completed, error_bound, position_min:J, …)"
            ),
        };
        match s {
            "completed" => return Ok(StopReason::Completed),
            "error_bound" => return Ok(StopReason::ErrorBound),
            _ => {}
        }
        let (kind, joint) = s.split_once(':').ok_or_else(bad)?;
        let j: usize = joint.parse().map_err(|_| bad())?;
        let j = j.checked_sub(1).ok_or_else(bad)?;
        match kind {
            "position_min" => Ok(StopReason::PositionMin(j)),
            "position_max" => Ok(StopReason::PositionMax(j)),
            "velocity_min" => Ok(StopReason::VelocityMin(j)),
            "velocity_max" => Ok(StopReason::VelocityMax(j)),
            "braking" => Ok(StopReason::Braking(j)),
            _ => Err(bad()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stop_reason_strings_follow_spec() {
        assert_eq!(StopReason::Completed.to_string(), "completed");
        assert_eq!(StopReason::ErrorBound.to_string(), "error_bound");
        assert_eq!(StopReason::PositionMax(1).to_string(), "position_max:2");
        assert_eq!(StopReason::VelocityMin(0).to_string(), "velocity_min:1");
        for r in [
            StopReason::Completed,
            StopReason::ErrorBound,
            StopReason::PositionMin(0),
            StopReason::PositionMax(4),
            StopReason::VelocityMin(2),
            StopReason::VelocityMax(1),
            StopReason::Braking(5),
        ] {
            assert_eq!(r.to_string().parse::<StopReason>().unwrap(), r);
        }
        for bad in ["", "braking:0", "position_max:", "position:1", "braking:-1"] {
            assert!(bad.parse::<StopReason>().is_err(), "{bad}");
        }
    }

    #[test]
    fn push_keeps_grid_rows_first() {
        let g = TimeGrid::new(0.1, 2).unwrap();
        let mut r = TrialRecord::new(g, 1);
        let z = [0.0];
        r.push(0.0, true, &z, &z, &z, &z, &z, &[0.3]).unwrap();
        r.push(0.05, false, &z, &z, &z, &z, &z, &[0.4]).unwrap();
        assert!(r.push(0.1, true, &z, &z, &z, &z, &z, &z).is_err());
        assert_eq!((r.len(), r.grid_rows()), (2, 1));
        assert!((r.max_error_norm() - 0.4).abs() < 1e-15);
    }
}
