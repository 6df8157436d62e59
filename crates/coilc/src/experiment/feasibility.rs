//! Whether the desired trajectory can be followed at all: the torque the
//! arm needs along `y_d` (inverse dynamics, payload and friction included)
//! against the torque limits. A trajectory that needs more torque than the
//! motors give cannot be learned by any law (the simulator saturates, and
//! every method ends `never`). (`y_d`'s speed against the velocity limits
//! is [`crate::ilc::admissibility::velocity_margin`].)

use crate::error::Result;
use crate::model::Model;
use crate::signal::Reference;

/// Above this fraction of a limit a need is worth a warning: the feedback
/// and the learned correction need headroom on top of the feedforward.
pub const WARN_FRACTION: f64 = 0.9;

/// The largest need of one joint relative to its limit along `y_d`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Need {
    /// 0-based joint.
    pub joint: usize,
    /// Time of the largest ratio, s.
    pub time_s: f64,
    /// `|τ_j|` there, N·m.
    pub needed: f64,
    /// The joint's limit, N·m.
    pub allowed: f64,
}

impl Need {
    /// `needed / allowed`.
    pub fn ratio(&self) -> f64 {
        self.needed / self.allowed
    }

    /// Whether the need is over its limit (a NaN need is).
    pub fn exceeds(&self) -> bool {
        matches!(
            self.ratio().partial_cmp(&1.0),
            Some(std::cmp::Ordering::Greater) | None
        )
    }
}

/// Per joint with a limit, the sample of `reference` where `|f_j| / limit_j`
/// is largest, for `f(k)` (len `dof`) sample by sample.
fn worst(
    reference: &Reference,
    limits: &[Option<f64>],
    mut f: impl FnMut(usize) -> Result<Vec<f64>>,
) -> Result<Vec<Need>> {
    let grid = reference.grid();
    let mut out: Vec<Option<Need>> = vec![None; limits.len()];
    for k in 0..grid.samples() {
        let v = f(k)?;
        for (j, (x, lim)) in v.iter().zip(limits).enumerate() {
            let Some(lim) = *lim else { continue };
            let n = Need {
                joint: j,
                time_s: grid.time(k),
                needed: x.abs(),
                allowed: lim,
            };
            // A NaN need replaces any other, so it cannot hide.
            let replace = match out[j] {
                None => true,
                Some(o) => n.ratio() > o.ratio() || n.needed.is_nan(),
            };
            if replace {
                out[j] = Some(n);
            }
        }
    }
    Ok(out.into_iter().flatten().collect())
}

/// Per joint with a torque limit (N·m, `None`: unlimited), the largest
/// `|τ_j(t)| / limit_j` of `τ = M(y_d) ÿ_d + c(y_d, ẏ_d) + g(y_d) + τ_f(ẏ_d)`
/// on `model` (the simulated arm with its payload, or the controller's
/// estimate) along `reference` (model coordinates).
pub fn torque_needs(
    model: &Model,
    reference: &Reference,
    limits: &[Option<f64>],
) -> Result<Vec<Need>> {
    worst(reference, limits, |k| {
        model.inverse_dynamics(
            reference.q().sample(k),
            reference.qd().sample(k),
            reference.qdd().sample(k),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models;
    use crate::signal::{Signal, TimeGrid};

    /// A held pose needs exactly gravity (and no friction at rest): the
    /// need is `|g_j(q)|` at every sample, checked against the model's own
    /// gravity torque.
    #[test]
    fn a_held_pose_needs_its_gravity_torque() {
        let m = models::by_name("puma560").unwrap();
        let q = [0.0, 0.5, -0.3, 0.0, 0.2, 0.0];
        let grid = TimeGrid::new(0.01, 4).unwrap();
        let rows = |x: &[f64]| Signal::from_fn(5, 6, |_, row| row.copy_from_slice(x));
        let r = Reference::new(grid, rows(&q), rows(&[0.0; 6]), rows(&[0.0; 6])).unwrap();
        let g = m.gravity_torque(&q).unwrap();
        let lim: Vec<Option<f64>> = vec![
            Some(10.0),
            Some(20.0),
            None,
            Some(1.0),
            Some(1.0),
            Some(1.0),
        ];
        let needs = torque_needs(&m, &r, &lim).unwrap();
        assert_eq!(needs.len(), 5, "joint 3 has no limit");
        let j2 = needs.iter().find(|n| n.joint == 1).unwrap();
        assert!((j2.needed - g[1].abs()).abs() < 1e-9 * g[1].abs().max(1.0));
        assert!((j2.ratio() - g[1].abs() / 20.0).abs() < 1e-9);
        assert!(g[1].abs() > 1.0, "the shoulder carries the arm");
        // 20 N·m against the shoulder's need: over exactly when below it.
        assert_eq!(j2.exceeds(), g[1].abs() > 20.0);
        let over = Need {
            joint: 0,
            time_s: 0.0,
            needed: 2.0,
            allowed: 1.0,
        };
        assert!(over.exceeds());
        assert!(
            Need {
                needed: f64::NAN,
                ..over
            }
            .exceeds(),
            "NaN never passes"
        );
        assert!(
            !Need {
                needed: 1.0,
                ..over
            }
            .exceeds(),
            "at the limit is allowed"
        );
    }
}
