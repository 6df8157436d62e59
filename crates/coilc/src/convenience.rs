//! Allocating conveniences on [`Model`] for tests, examples and one-off
//! evaluations. Each call builds a fresh [`Data`]; loops should keep one
//! `Data` and call the in-place algorithms instead.

use nalgebra::{DMatrix, Matrix4};

use crate::data::Data;
use crate::error::Result;
use crate::model::Model;

impl Model {
    /// Inverse dynamics `τ = M(q)q̈ + C(q,q̇)q̇ + g(q) + τ_f(q̇)` (N·m); see
    /// [`crate::rnea`]. Arguments len `dof`.
    pub fn inverse_dynamics(&self, q: &[f64], qd: &[f64], qdd: &[f64]) -> Result<Vec<f64>> {
        Ok(crate::rnea(self, &mut Data::new(self), q, qd, qdd)?.to_vec())
    }

    /// Mass matrix `M(q)` (kg·m², `dof × dof`); see [`crate::crba`].
    pub fn mass_matrix(&self, q: &[f64]) -> Result<DMatrix<f64>> {
        Ok(crate::crba(self, &mut Data::new(self), q)?.clone())
    }

    /// Gravity torque `g(q)` (N·m); see [`crate::gravity`].
    pub fn gravity_torque(&self, q: &[f64]) -> Result<Vec<f64>> {
        Ok(crate::gravity(self, &mut Data::new(self), q)?.to_vec())
    }

    /// Coriolis and centrifugal torque `C(q,q̇)q̇` (N·m); see
    /// [`crate::coriolis`].
    pub fn coriolis_torque(&self, q: &[f64], qd: &[f64]) -> Result<Vec<f64>> {
        Ok(crate::coriolis(self, &mut Data::new(self), q, qd)?.to_vec())
    }

    /// Forward dynamics `q̈ = M⁻¹(τ − C q̇ − g − τ_f)` (rad/s²); see
    /// [`crate::aba`].
    pub fn forward_dynamics(&self, q: &[f64], qd: &[f64], tau: &[f64]) -> Result<Vec<f64>> {
        Ok(crate::aba(self, &mut Data::new(self), q, qd, tau)?.to_vec())
    }

    /// Tool pose (world ← tool, 4×4); see [`crate::forward_kinematics`].
    pub fn tool_pose(&self, q: &[f64]) -> Result<Matrix4<f64>> {
        Ok(*crate::forward_kinematics(self, &mut Data::new(self), q)?)
    }
}

#[cfg(test)]
mod tests {
    use crate::models;

    #[test]
    fn conveniences_agree_with_each_other() {
        let m = models::puma560();
        let q = [0.3, -0.2, 0.5, 0.1, -0.4, 0.2];
        let qd = [0.1, 0.2, -0.3, 0.4, 0.5, -0.6];
        let tau = m.inverse_dynamics(&q, &qd, &[0.5; 6]).unwrap();
        let qdd = m.forward_dynamics(&q, &qd, &tau).unwrap();
        assert!(qdd.iter().all(|a| (a - 0.5).abs() < 1e-9), "{qdd:?}");
        let mm = m.mass_matrix(&q).unwrap();
        assert!((mm.clone() - mm.transpose()).abs().max() < 1e-14);
        let g = m.gravity_torque(&q).unwrap();
        let c = m.coriolis_torque(&q, &qd).unwrap();
        assert_eq!((g.len(), c.len()), (6, 6));
        assert!(m.tool_pose(&q).unwrap()[(3, 3)] == 1.0);
        assert!(m.inverse_dynamics(&q[..5], &qd, &qd).is_err());
    }
}
