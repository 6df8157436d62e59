//! Desired trajectories: rest-to-rest quintic (minimum-jerk) segments
//! through waypoints.

use crate::error::{Error, Result};
use crate::signal::{Reference, Signal, TimeGrid, MAX_SIGNAL_VALUES};

/// A desired joint trajectory through waypoints `(t_i, q_i)`, each segment a
/// quintic `q(s) = q_a + (q_b − q_a)(10s³ − 15s⁴ + 6s⁵)`, `s = (t − t_a)/(t_b − t_a)`,
/// so velocity and acceleration are zero at every waypoint (a turning point
/// or a dwell: repeat a position for a dwell). Positions in rad (m), times
/// in s.
#[derive(Debug, Clone, PartialEq)]
pub struct Waypoints {
    /// Waypoint times, strictly increasing, the first 0.
    pub times: Vec<f64>,
    /// Waypoint positions, one row per waypoint, len `dof` each.
    pub positions: Vec<Vec<f64>>,
}

impl Waypoints {
    /// Validates and samples the trajectory on `grid` (whose duration must
    /// equal the last waypoint time) into a [`Reference`] with analytic
    /// velocity and acceleration.
    pub fn sample(&self, grid: TimeGrid) -> Result<Reference> {
        let m = self.times.len();
        if m < 2 || self.positions.len() != m {
            return Err(Error::InvalidParameter {
                name: "waypoints".into(),
                reason: format!(
                    "need at least two waypoints with one position row each (got {} times, {} rows)",
                    m,
                    self.positions.len()
                ),
            });
        }
        let dof = self.positions[0].len();
        for (i, p) in self.positions.iter().enumerate() {
            if p.len() != dof || p.iter().any(|v| !v.is_finite()) {
                return Err(Error::InvalidParameter {
                    name: format!("waypoints.positions[{i}]"),
                    reason: format!("needs {dof} finite entries"),
                });
            }
        }
        if self.times[0] != 0.0 || self.times.windows(2).any(|w| w[1] <= w[0] || w[1].is_nan()) {
            return Err(Error::InvalidParameter {
                name: "waypoints.times".into(),
                reason: "must start at 0 and increase strictly".into(),
            });
        }
        let t_end = self.times[m - 1];
        if (t_end - grid.duration()).abs() > 1e-9 {
            return Err(Error::InvalidParameter {
                name: "waypoints.times".into(),
                reason: format!(
                    "the last waypoint is at {t_end} s but the trial lasts {} s",
                    grid.duration()
                ),
            });
        }
        let n = grid.samples();
        if dof == 0 || n.checked_mul(dof).is_none_or(|v| v > MAX_SIGNAL_VALUES) {
            return Err(Error::InvalidParameter {
                name: "waypoints.positions".into(),
                reason: format!(
                    "{dof} joints on {n} samples: need 1 … {MAX_SIGNAL_VALUES} values per signal"
                ),
            });
        }
        let (mut q, mut qd, mut qdd) = (
            Signal::zeros(n, dof),
            Signal::zeros(n, dof),
            Signal::zeros(n, dof),
        );
        let mut seg = 0;
        for k in 0..n {
            let t = grid.time(k).min(t_end);
            while seg + 2 < m && t > self.times[seg + 1] {
                seg += 1;
            }
            let (ta, tb) = (self.times[seg], self.times[seg + 1]);
            let d = tb - ta;
            let s = ((t - ta) / d).clamp(0.0, 1.0);
            let (s2, s3) = (s * s, s * s * s);
            let p = 10.0 * s3 - 15.0 * s3 * s + 6.0 * s3 * s2;
            let dp = (30.0 * s2 - 60.0 * s3 + 30.0 * s2 * s2) / d;
            let ddp = (60.0 * s - 180.0 * s2 + 120.0 * s3) / (d * d);
            for j in 0..dof {
                let (a, b) = (self.positions[seg][j], self.positions[seg + 1][j]);
                q.sample_mut(k)[j] = a + (b - a) * p;
                qd.sample_mut(k)[j] = (b - a) * dp;
                qdd.sample_mut(k)[j] = (b - a) * ddp;
            }
        }
        Reference::new(grid, q, qd, qdd)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quintic_segments_have_consistent_derivatives() {
        let grid = TimeGrid::new(1e-3, 2000).unwrap();
        let w = Waypoints {
            times: vec![0.0, 0.7, 2.0],
            positions: vec![vec![0.0], vec![1.0], vec![-0.5]],
        };
        let r = w.sample(grid).unwrap();
        assert!((r.q().get(700, 0) - 1.0).abs() < 1e-12);
        assert!(r.qd().get(700, 0).abs() < 1e-9);
        // Central differences of q match qd, of qd match qdd (O(h²)).
        for k in (1..1999).step_by(37) {
            let fd = (r.q().get(k + 1, 0) - r.q().get(k - 1, 0)) / 2e-3;
            assert!((fd - r.qd().get(k, 0)).abs() < 1e-4, "qd at {k}");
            let fdd = (r.qd().get(k + 1, 0) - r.qd().get(k - 1, 0)) / 2e-3;
            assert!((fdd - r.qdd().get(k, 0)).abs() < 1e-3, "qdd at {k}");
        }
        // Peak speed of a rest-to-rest quintic is 15/8 of the mean speed.
        let vmax = (0..=700)
            .map(|k| r.qd().get(k, 0).abs())
            .fold(0.0, f64::max);
        assert!((vmax - 1.875 / 0.7).abs() < 1e-3);
    }
}
