//! What one trial recorded, and why it ended.

use std::fmt;

use crate::error::{Error, Result};
use crate::ilc::workspace::WorkspaceTag;
use crate::signal::{Signal, TimeGrid};

/// Why a trial ended. `Completed` is the full-length trial; every other
/// variant is a stop rule that fired. A stop is a normal outcome, never an
/// [`Error`]. Joint fields are 0-based; `Display` prints the project's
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
    /// position bound (the hardware form of COILC).
    Braking(usize),
    /// Joint `j`'s measured position or velocity was NaN or infinite: the
    /// stop monitor stops every rule on a state it cannot judge.
    NonFinite(usize),
    /// The driver ended the trial before `T` without a stop verdict (an
    /// operator stop, a fault upstream): the trial ends at its last pushed
    /// sample and is never accurate ([`crate::robot::Session::finish`]).
    EndedByDriver,
    /// COILC: a constrained point of the arm reached the boundary of its
    /// workspace region (or, under the braking rule, came within its
    /// mapped braking distance of it); the tag is `NAME@FRAME`.
    Workspace(WorkspaceTag),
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
            | StopReason::Braking(j)
            | StopReason::NonFinite(j) => Some(j),
            StopReason::Completed
            | StopReason::ErrorBound
            | StopReason::EndedByDriver
            | StopReason::Workspace(_) => None,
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
            StopReason::NonFinite(j) => write!(f, "non_finite:{}", j + 1),
            StopReason::EndedByDriver => f.write_str("ended_by_driver"),
            StopReason::Workspace(tag) => write!(f, "workspace:{tag}"),
        }
    }
}

/// The samples of one trial, preallocated for the whole grid.
///
/// Rows `0 … K` are the grid samples `t_k = k·h` with `t_K ≤ S_l`. A trial
/// that stopped strictly between two samples has one more row, the state at
/// the stop time `S_l`; `grid_rows()` tells how many rows are on the grid.
/// Per row:
/// - `t` (s), `q` (rad), `qd` (rad/s): the measured state at that time;
/// - `qdd` (rad/s²): the acceleration just after the row's torque is
///   applied (`t⁺`), from the plant's forward dynamics in simulation;
/// - `tau` (N·m): the torque applied on `[t_k, t_{k+1})` after saturation;
/// - `u` (N·m): the learned feedforward in force on that interval;
/// - `e` (rad): `y_d − y` at that time.
///
/// The fields are private: rows enter only through [`TrialRecord::push`],
/// which checks them, so [`crate::ilc::LearningLaw::update`] can trust the
/// record. [`TrialRecord::push`] never allocates, so a robot driver can
/// fill a record inside its 1 kHz loop.
#[derive(Debug, Clone)]
pub struct TrialRecord {
    grid: TimeGrid,
    len: usize,
    grid_rows: usize,
    t: Vec<f64>,
    q: Signal,
    qd: Signal,
    qdd: Signal,
    tau: Signal,
    u: Signal,
    e: Signal,
    stop_time: f64,
    reason: StopReason,
    saturated_samples: usize,
}

/// Relative tolerance on a grid row's time: `|t − k·h| ≤ 1e-6·h` (a
/// driver that accumulates `t += h` stays far inside it).
const GRID_TIME_TOLERANCE: f64 = 1e-6;

impl TrialRecord {
    /// A record with room for every sample of `grid` plus the stop row,
    /// for `dof ≥ 1` joints; refuses a size beyond
    /// [`crate::signal::MAX_SIGNAL_VALUES`] values per signal.
    pub fn new(grid: TimeGrid, dof: usize) -> Result<Self> {
        let cap = grid.samples() + 1;
        if dof == 0 {
            return Err(Error::DimensionMismatch {
                argument: "trial record joints",
                expected: 1,
                found: 0,
            });
        }
        if cap
            .checked_mul(dof)
            .is_none_or(|v| v > crate::signal::MAX_SIGNAL_VALUES)
        {
            return Err(Error::InvalidParameter {
                name: "trial record".into(),
                reason: format!(
                    "{cap} rows × {dof} joints is more than the {} values allowed per signal",
                    crate::signal::MAX_SIGNAL_VALUES
                ),
            });
        }
        Ok(Self {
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
        })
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

    /// Time of each recorded row, s (len `len()`).
    pub fn t(&self) -> &[f64] {
        &self.t[..self.len]
    }

    /// Joint positions, rad (rows `0 … len() − 1` are recorded; the rest of
    /// the preallocated rows are stale).
    pub fn q(&self) -> &Signal {
        &self.q
    }

    /// Joint velocities, rad/s (rows as [`TrialRecord::q`]).
    pub fn qd(&self) -> &Signal {
        &self.qd
    }

    /// Joint accelerations at `t⁺`, rad/s² (rows as [`TrialRecord::q`]).
    pub fn qdd(&self) -> &Signal {
        &self.qdd
    }

    /// Applied (saturated) torque, N·m (rows as [`TrialRecord::q`]).
    pub fn tau(&self) -> &Signal {
        &self.tau
    }

    /// Feedforward in force, N·m (rows as [`TrialRecord::q`]).
    pub fn u(&self) -> &Signal {
        &self.u
    }

    /// Tracking error `y_d − y`, rad (rows as [`TrialRecord::q`]).
    pub fn e(&self) -> &Signal {
        &self.e
    }

    /// `S_l`: when the trial ended, s (`T` for a completed trial).
    pub fn stop_time(&self) -> f64 {
        self.stop_time
    }

    /// Why the trial ended.
    pub fn reason(&self) -> StopReason {
        self.reason
    }

    /// Number of rows whose torque was clipped at a limit on some joint.
    pub fn saturated_samples(&self) -> usize {
        self.saturated_samples
    }

    /// Counts one more row in torque saturation.
    pub fn count_saturated(&mut self) {
        self.saturated_samples = self.saturated_samples.saturating_add(1);
    }

    /// Forgets all rows (keeps the memory).
    pub fn clear(&mut self) {
        self.len = 0;
        self.grid_rows = 0;
        self.stop_time = 0.0;
        self.reason = StopReason::Completed;
        self.saturated_samples = 0;
    }

    /// Appends one row; `on_grid` says whether `t` is a grid sample. Grid
    /// row `k` must be at `t = k·h` (to `1e-6·h`), `k ≤ N`; at most one
    /// non-grid row (the stop row) may follow, strictly after the last
    /// grid row and at most one step after it. All slices have len `dof`
    /// and finite values. Allocation-free, also on the error path
    /// ([`Error::DimensionMismatch`], [`Error::NonFiniteSample`] naming the
    /// argument, sample and joint, [`Error::InvalidRow`]); a refused row is
    /// not recorded.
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
        let row = self.len;
        let bad = |reason: &'static str| Error::InvalidRow { row, t, reason };
        if !t.is_finite() {
            return Err(bad("the time is not finite"));
        }
        if self.grid_rows != self.len {
            return Err(bad("the stop row was already recorded"));
        }
        let h = self.grid.h;
        if on_grid {
            if self.grid_rows == self.grid.samples() {
                return Err(bad("the grid has no sample left"));
            }
            if (t - self.grid.time(row)).abs() > GRID_TIME_TOLERANCE * h {
                return Err(bad("a grid row must be at t = k·h for its index k"));
            }
        } else {
            let Some(last) = self.grid_rows.checked_sub(1) else {
                return Err(bad("a stop row needs a grid row before it"));
            };
            let dt = t - self.grid.time(last);
            if !(dt > 0.0 && dt <= h * (1.0 + GRID_TIME_TOLERANCE)) {
                return Err(bad(
                    "a stop row lies after the last grid row and within one step of it",
                ));
            }
        }
        let dof = self.dof();
        let src = [q, qd, qdd, tau, u, e];
        if src.iter().any(|x| x.len() != dof) {
            for (argument, x) in ROW_NAMES.into_iter().zip(src) {
                if x.len() != dof {
                    return Err(Error::DimensionMismatch {
                        argument,
                        expected: dof,
                        found: x.len(),
                    });
                }
            }
        }
        // One pass per joint that copies and checks (this runs once per
        // sample of a robot's loop). Row `row` is past `len`, so writing it
        // before the check records nothing until `len` moves; the offender
        // is searched only when there is one.
        let dst = [
            self.q.sample_mut(row),
            self.qd.sample_mut(row),
            self.qdd.sample_mut(row),
            self.tau.sample_mut(row),
            self.u.sample_mut(row),
            self.e.sample_mut(row),
        ];
        if !copy_rows_finite(dst, src) {
            for (argument, x) in ROW_NAMES.into_iter().zip(src) {
                if let Some(joint) = x.iter().position(|v| !v.is_finite()) {
                    return Err(Error::NonFiniteSample {
                        argument,
                        sample: row,
                        joint,
                    });
                }
            }
        }
        self.t[row] = t;
        self.len += 1;
        if on_grid {
            self.grid_rows += 1;
        }
        Ok(())
    }

    /// Marks the end of the trial at `stop_time` (s) for `reason`. Refuses
    /// (recording nothing) a stop time that is not finite, lies before the
    /// last recorded row or after `T` (to `1e-6·h`); allocation-free.
    pub fn finish(&mut self, stop_time: f64, reason: StopReason) -> Result<()> {
        let row = self.len;
        let bad = |reason: &'static str| Error::InvalidRow {
            row,
            t: stop_time,
            reason,
        };
        if !stop_time.is_finite() {
            return Err(bad("the stop time is not finite"));
        }
        if self.t().last().is_some_and(|t| stop_time < *t) {
            return Err(bad("the stop time lies before the last recorded row"));
        }
        if stop_time > self.grid.duration() + GRID_TIME_TOLERANCE * self.grid.h {
            return Err(bad("the stop time lies after the end of the trial"));
        }
        self.stop_time = stop_time;
        self.reason = reason;
        Ok(())
    }

    /// `sup_t ‖e(t)‖₂` over every recorded row (including the stop row),
    /// rad; NaN if any row's norm is NaN (a NaN never hides in a maximum).
    pub fn max_error_norm(&self) -> f64 {
        (0..self.len)
            .map(|k| euclidean_norm(self.e.sample(k)))
            .fold(0.0, nan_max)
    }
}

/// The arguments of [`TrialRecord::push`] a row error names, in order.
const ROW_NAMES: [&str; 6] = ["q", "qd", "qdd", "tau", "u", "e"];

/// `dst[i] ← src[i]` for rows of equal lengths (checked by the caller),
/// and whether every value is finite. Six `copy_from_slice` calls on
/// `dof`-long rows are six calls to `memmove`, and six `position` scans
/// more branches, a large part of a per-sample push.
#[inline]
fn copy_rows_finite<const N: usize>(dst: [&mut [f64]; N], src: [&[f64]; N]) -> bool {
    let mut bits = 0u64;
    for (d, s) in dst.into_iter().zip(src) {
        for (a, b) in d.iter_mut().zip(s) {
            *a = *b;
            bits |= crate::ilc::stop::finite_bits(*b);
        }
    }
    bits == 0
}

/// `‖v‖₂` without overflow: the plain `sqrt(Σ v²)` (bit-identical where it
/// is finite), and, where the squares overflow although every entry is
/// finite (|v| above ~1e154), the same norm computed on `v / max|v|`.
fn euclidean_norm(v: &[f64]) -> f64 {
    let plain = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    if plain.is_finite() || v.iter().any(|x| !x.is_finite()) {
        return plain;
    }
    let m = v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    m * v.iter().map(|x| (x / m) * (x / m)).sum::<f64>().sqrt()
}

#[cfg(test)]
mod norm_tests {
    use super::euclidean_norm;

    #[test]
    fn the_error_norm_does_not_overflow_for_finite_entries() {
        assert_eq!(euclidean_norm(&[3.0, 4.0]), 5.0);
        let big = euclidean_norm(&[3e300, 4e300]);
        assert!((big - 5e300).abs() <= 1e-12 * 5e300, "{big}");
        assert!(euclidean_norm(&[f64::INFINITY, 1.0]).is_infinite());
        assert!(euclidean_norm(&[f64::NAN, 1.0]).is_nan());
    }
}

/// `max(a, b)`, but NaN if either is NaN (`f64::max` drops a NaN).
#[inline]
pub(crate) fn nan_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

impl std::str::FromStr for StopReason {
    type Err = Error;
    /// Parses the [`Display`](fmt::Display) form: `completed`,
    /// `error_bound`, `position_min:J`, `position_max:J`, `velocity_min:J`,
    /// `velocity_max:J`, `braking:J`, `non_finite:J` with `J ≥ 1`,
    /// `ended_by_driver`, `workspace:NAME@FRAME`.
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
            "ended_by_driver" => return Ok(StopReason::EndedByDriver),
            _ => {}
        }
        if let Some(tag) = s.strip_prefix("workspace:") {
            return WorkspaceTag::parse(tag)
                .filter(|t| !t.name().is_empty() && !t.frame().is_empty())
                .map(StopReason::Workspace)
                .ok_or_else(bad);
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
            "non_finite" => Ok(StopReason::NonFinite(j)),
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
            StopReason::NonFinite(2),
            StopReason::EndedByDriver,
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
        let mut r = TrialRecord::new(g, 1).unwrap();
        let z = [0.0];
        r.push(0.0, true, &z, &z, &z, &z, &z, &[0.3]).unwrap();
        r.push(0.05, false, &z, &z, &z, &z, &z, &[0.4]).unwrap();
        assert!(r.push(0.1, true, &z, &z, &z, &z, &z, &z).is_err());
        assert_eq!((r.len(), r.grid_rows()), (2, 1));
        assert!((r.max_error_norm() - 0.4).abs() < 1e-15);
    }
}
