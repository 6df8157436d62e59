//! Computed-torque feedback on the estimated model.

use crate::data::Data;
use crate::dynamics::rnea_unchecked;
use crate::error::{Error, Result};
use crate::model::Model;

/// Computed-torque feedback (the controller of the paper's §4 experiment):
///
/// `τ_fb = M̂(q)·(q̈_d + K_d ė + K_p e) + ĉ(q, q̇) + ĝ(q) + τ̂_f(q̇)`,
/// `e = q_d − q`, `ė = q̇_d − q̇`,
///
/// evaluated with one RNEA call of the estimate at `q̈_ref = q̈_d + K_d ė +
/// K_p e`. Stateless; the learned feedforward is added by the caller.
#[derive(Debug, Clone, PartialEq)]
pub struct ComputedTorque {
    /// Proportional gains `K_p`, 1/s² (per joint).
    pub kp: Vec<f64>,
    /// Derivative gains `K_d`, 1/s (per joint).
    pub kd: Vec<f64>,
}

impl ComputedTorque {
    /// Gains from a natural frequency `ω_n` (rad/s) and damping ratio `ζ`
    /// per joint: `K_p = ω_n²`, `K_d = 2ζω_n`.
    pub fn from_bandwidth(omega_n: &[f64], zeta: &[f64]) -> Result<Self> {
        if omega_n.len() != zeta.len() {
            return Err(Error::DimensionMismatch {
                argument: "zeta",
                expected: omega_n.len(),
                found: zeta.len(),
            });
        }
        Ok(Self {
            kp: omega_n.iter().map(|w| w * w).collect(),
            kd: omega_n.iter().zip(zeta).map(|(w, z)| 2.0 * z * w).collect(),
        })
    }

    /// Refuses gains of the wrong length, negative or non-finite.
    pub fn validate(&self, dof: usize) -> Result<()> {
        for (name, g) in [("kp", &self.kp), ("kd", &self.kd)] {
            if g.len() != dof {
                return Err(Error::DimensionMismatch {
                    argument: name,
                    expected: dof,
                    found: g.len(),
                });
            }
            if let Some(j) = g.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
                return Err(Error::InvalidParameter {
                    name: format!("{name}[{}]", j + 1),
                    reason: format!("gain {} must be finite and non-negative", g[j]),
                });
            }
        }
        Ok(())
    }

    /// Feedback torque into `tau` (N·m); `scratch` receives `q̈_ref`. All
    /// slices len `estimate.dof()`. Allocation-free.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn torque(
        &self,
        estimate: &Model,
        data: &mut Data,
        q: &[f64],
        qd: &[f64],
        q_des: &[f64],
        qd_des: &[f64],
        qdd_des: &[f64],
        scratch: &mut [f64],
        tau: &mut [f64],
    ) {
        for j in 0..q.len() {
            scratch[j] =
                qdd_des[j] + self.kd[j] * (qd_des[j] - qd[j]) + self.kp[j] * (q_des[j] - q[j]);
        }
        tau.copy_from_slice(rnea_unchecked(estimate, data, q, qd, scratch));
    }
}
