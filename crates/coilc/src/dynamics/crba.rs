//! Composite rigid-body algorithm for the joint-space mass matrix.

use nalgebra::{DMatrix, Matrix3, Vector3};

use super::{check_q, placements};
use crate::data::Data;
use crate::error::Result;
use crate::model::{JointType, Model};

/// Joint-space mass matrix `M(q)` by the composite rigid-body algorithm
/// (CRBA), armature `G²·Jm` included on the diagonal when enabled:
/// `½ q̇ᵀ M(q) q̇` is the kinetic energy. `q` (rad or m) len `model.dof()`;
/// result `dof × dof`, kg·m², symmetric positive definite for a physical
/// arm. Featherstone 2008, §6.2.
pub fn crba<'a>(model: &Model, data: &'a mut Data, q: &[f64]) -> Result<&'a DMatrix<f64>> {
    check_q(model, data, q)?;
    crba_core(model, data, q);
    Ok(&data.mass)
}

/// Dispatches to the fast all-revolute path (`revolute.rs`) when every
/// joint has the `Rx(α)·Rz(q+φ)` form, else the general path below.
#[inline(always)]
pub(crate) fn crba_core(model: &Model, data: &mut Data, q: &[f64]) {
    if super::revolute::all_rx(model) {
        super::revolute::crba_core(model, data, q);
    } else {
        crba_core_general(model, data, q);
    }
}

#[inline(always)]
pub(super) fn crba_core_general(model: &Model, data: &mut Data, q: &[f64]) {
    let links = &mut data.links[..];
    placements(model, links, q);
    let n = model.bodies.len();
    for (l, b) in links.iter_mut().zip(&model.bodies) {
        l.cm = b.mass;
        l.ch = b.h;
        l.ia = b.ibar;
    }
    let m = &mut data.mass;
    for i in (0..n).rev() {
        let (cm, ch, ci) = (links[i].cm, links[i].ch, links[i].ia);
        // F = I_c S_i, a spatial force in frame i.
        let (mut fn_, mut ff) = match model.bodies[i].joint {
            JointType::Revolute => (ci.column(2).into_owned(), Vector3::new(-ch.y, ch.x, 0.0)),
            JointType::Prismatic => (Vector3::new(ch.y, -ch.x, 0.0), Vector3::new(0.0, 0.0, cm)),
        };
        let s_dot = |j: JointType, n: &Vector3<f64>, f: &Vector3<f64>| match j {
            JointType::Revolute => n.z,
            JointType::Prismatic => f.z,
        };
        m[(i, i)] = s_dot(model.bodies[i].joint, &fn_, &ff) + model.bodies[i].armature;
        // Walk F down to the base, one joint frame at a time.
        for j in (0..i).rev() {
            let (e, r) = (links[j + 1].rot, links[j + 1].trans);
            ff = e * ff;
            fn_ = e * fn_ + r.cross(&ff);
            let mij = s_dot(model.bodies[j].joint, &fn_, &ff);
            m[(i, j)] = mij;
            m[(j, i)] = mij;
        }
        if i > 0 {
            // Composite inertia of the subtree, moved into the parent frame:
            // Ī' = E Ī Eᵀ − [h'][r] − [r][h'] − m[r][r], h' = E h (+ m r).
            let (e, r) = (links[i].rot, links[i].trans);
            let hr = e * ch;
            let rx = r.cross_matrix();
            let hx = hr.cross_matrix();
            let rot = e * ci * e.transpose();
            let shift: Matrix3<f64> = hx * rx + rx * hx + rx * rx * cm;
            let p = &mut links[i - 1];
            p.ia += rot - shift;
            p.ch += hr + r * cm;
            p.cm += cm;
        }
    }
}
