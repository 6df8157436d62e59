//! Rigid-body dynamics of serial arms: the recursive algorithms.
//!
//! All algorithms have Pinocchio's shape, `algo(&Model, &mut Data, …)`,
//! write into the [`Data`] workspace, return a reference to the result and
//! allocate nothing. They check argument lengths and finiteness first and
//! return an [`Error`](crate::Error) that names the argument.
//!
//! Conventions: spatial motion vectors are `(ω, v)` with `v` the velocity of
//! the body-fixed point at the frame origin; spatial forces are `(n, f)`
//! with the moment about the origin. Every quantity of link `i` is expressed
//! in its joint frame (`z` = joint axis). Reference: R. Featherstone,
//! *Rigid Body Dynamics Algorithms*, Springer 2008 (RNEA §5.3, CRBA §6.2,
//! ABA §7.3).

mod aba;
mod crba;
mod kinematics;
mod revolute;
mod rnea;
mod trig;
mod unchecked;

pub use aba::aba;
pub use crba::crba;
pub use kinematics::forward_kinematics;
pub(crate) use revolute::{Sym3, M3};
pub(crate) use rnea::mass_times;
pub use rnea::{coriolis, gravity, nonlinear_effects, rnea};
pub(crate) use unchecked::{aba_unchecked, rnea_unchecked};

use nalgebra::{Matrix3, Vector3};

use crate::data::{Data, LinkWork};
use crate::model::{Body, CoulombLaw, JointType, Model};

/// Rotation and translation of joint frame `i` in its parent frame at
/// joint position `q` (rad or m): the fixed placement, then `Rz(q)` or
/// `Tz(q)`. Only the first two columns change for a revolute joint, which is
/// why this costs one `sin_cos` and twelve multiplications.
#[inline(always)]
pub(crate) fn joint_transform(b: &Body, q: f64) -> (Matrix3<f64>, Vector3<f64>) {
    match b.joint {
        JointType::Revolute => {
            let (s, c) = trig::sin_cos(q);
            let r = &b.rot;
            let c0 = r.column(0) * c + r.column(1) * s;
            let c1 = r.column(1) * c - r.column(0) * s;
            let rot = Matrix3::from_columns(&[c0, c1, r.column(2).into_owned()]);
            (rot, b.trans)
        }
        JointType::Prismatic => (b.rot, b.trans + b.rot.column(2) * q),
    }
}

/// Fills `rot`/`trans` of every link for joint positions `q`.
#[inline(always)]
pub(crate) fn placements(model: &Model, links: &mut [LinkWork], q: &[f64]) {
    for ((b, w), &qi) in model.bodies.iter().zip(links.iter_mut()).zip(q) {
        let (r, t) = joint_transform(b, qi);
        w.rot = r;
        w.trans = t;
    }
}

/// Link-side joint friction at velocity `qd`: `G²·B·q̇ + |G|·Tc±` (N·m),
/// with the model's Coulomb law.
#[inline(always)]
pub(crate) fn friction(b: &Body, law: CoulombLaw, qd: f64) -> f64 {
    let coulomb = match law {
        CoulombLaw::Discontinuous => {
            if qd > 0.0 {
                b.coulomb[0]
            } else if qd < 0.0 {
                b.coulomb[1]
            } else {
                0.0
            }
        }
        CoulombLaw::Tanh { v_s } => {
            let s = (qd / v_s).tanh();
            s.max(0.0) * b.coulomb[0] + (-s).max(0.0) * b.coulomb[1]
        }
        CoulombLaw::TanhSymmetric { v_s } => {
            let s = (qd / v_s).tanh();
            0.5 * (b.coulomb[0] - b.coulomb[1]) * s + 0.5 * (b.coulomb[0] + b.coulomb[1]) * s * s
        }
    };
    b.viscous * qd + coulomb
}

/// Friction torque of every joint at velocity `qd` (N·m) into `out`;
/// allocation-free. Lengths: `qd`, `out` len `model.dof()`.
pub fn joint_friction(model: &Model, qd: &[f64], out: &mut [f64]) {
    for ((b, &v), o) in model.bodies.iter().zip(qd).zip(out.iter_mut()) {
        *o = friction(b, model.coulomb_law, v);
    }
}

/// Rigid spatial inertia times a motion vector: `I·(ω, v) = (Īω + h×v, m v − h×ω)`.
#[inline(always)]
pub(crate) fn inertia_times(
    b: &Body,
    w: &Vector3<f64>,
    v: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    (b.ibar * w + b.h.cross(v), v * b.mass - b.h.cross(w))
}

/// Bias force `v ×* (I v)` of a rigid body moving with `(ω, v)`.
#[inline(always)]
pub(crate) fn bias_force(
    b: &Body,
    w: &Vector3<f64>,
    v: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let (n0, f0) = inertia_times(b, w, v);
    (w.cross(&n0) + v.cross(&f0), w.cross(&f0))
}

pub(crate) fn check_q(model: &Model, data: &Data, q: &[f64]) -> crate::Result<()> {
    if data.dof() != model.dof() {
        return Err(crate::Error::DimensionMismatch {
            argument: "data",
            expected: model.dof(),
            found: data.dof(),
        });
    }
    crate::error::check_vec("q", q, model.dof())
}
