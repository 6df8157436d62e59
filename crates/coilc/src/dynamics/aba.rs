//! Articulated-body algorithm for forward dynamics.

use nalgebra::{Matrix3, Vector3};

use super::{bias_force, check_q, friction, placements};
use crate::data::Data;
use crate::error::{check_vec, Result};
use crate::model::{JointType, Model};

/// Forward dynamics by the articulated-body algorithm (ABA):
///
/// `q̈ = M(q)⁻¹ · (τ − C(q, q̇)·q̇ − g(q) − τ_f(q̇))`
///
/// in O(n), without forming or factorising `M`; armature enters each
/// joint's articulated inertia `D = Sᵀ Iᴬ S + G²·Jm`. `q` (rad or m), `q̇`
/// (rad/s), `τ` (N·m): len `model.dof()`. Returns `q̈` (rad/s²), stored in
/// `data`. Featherstone 2008, §7.3.
pub fn aba<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
) -> Result<&'a [f64]> {
    check_q(model, data, q)?;
    check_vec("qd", qd, model.dof())?;
    check_vec("tau", tau, model.dof())?;
    aba_core(model, data, q, qd, tau);
    Ok(&data.qdd)
}

/// The three ABA passes into `data.qdd`, no checks.
/// Dispatches to the fast all-revolute path (`revolute.rs`) when every
/// joint has the `Rx(α)·Rz(q+φ)` form, else the general path below.
#[inline(always)]
pub(crate) fn aba_core(model: &Model, data: &mut Data, q: &[f64], qd: &[f64], tau: &[f64]) {
    if super::revolute::all_rx(model) {
        super::revolute::aba_core(model, data, q, qd, tau);
    } else {
        aba_core_general(model, data, q, qd, tau);
    }
}

#[inline(always)]
pub(super) fn aba_core_general(model: &Model, data: &mut Data, q: &[f64], qd: &[f64], tau: &[f64]) {
    let links = &mut data.links[..];
    placements(model, links, q);
    let n = model.bodies.len();

    // Pass 1, base to tip: velocities, velocity-product accelerations c,
    // bias forces pᴬ and rigid inertias as the initial Iᴬ.
    let mut pw = Vector3::zeros();
    let mut pv = Vector3::zeros();
    for i in 0..n {
        let b = &model.bodies[i];
        let l = &mut links[i];
        let (e, r) = (l.rot, l.trans);
        let mut w = e.tr_mul(&pw);
        let mut v = e.tr_mul(&(pv + pw.cross(&r)));
        let qdi = qd[i];
        match b.joint {
            JointType::Revolute => {
                // c = v × (q̇ e_z) with x × e_z = (x_y, −x_x, 0).
                l.cw = Vector3::new(w.y, -w.x, 0.0) * qdi;
                l.cv = Vector3::new(v.y, -v.x, 0.0) * qdi;
                w.z += qdi;
            }
            JointType::Prismatic => {
                l.cw = Vector3::zeros();
                l.cv = Vector3::new(w.y, -w.x, 0.0) * qdi;
                v.z += qdi;
            }
        }
        let (pn, pf) = bias_force(b, &w, &v);
        l.w = w;
        l.v = v;
        l.n = pn;
        l.f = pf;
        l.ia = b.ibar;
        l.ib = b.h.cross_matrix();
        l.ic = Matrix3::from_diagonal_element(b.mass);
        pw = w;
        pv = v;
    }

    // Pass 2, tip to base: articulated inertias and bias forces.
    for i in (0..n).rev() {
        let b = &model.bodies[i];
        let l = &mut links[i];
        // U = Iᴬ S, D = Sᵀ U + armature, u = τ − τ_f − Sᵀ pᴬ.
        let (un, uf, d, spa) = match b.joint {
            JointType::Revolute => (
                l.ia.column(2).into_owned(),
                l.ib.row(2).transpose(),
                l.ia[(2, 2)],
                l.n.z,
            ),
            JointType::Prismatic => (
                l.ib.column(2).into_owned(),
                l.ic.column(2).into_owned(),
                l.ic[(2, 2)],
                l.f.z,
            ),
        };
        let d = d + b.armature;
        let u = tau[i] - friction(b, model.coulomb_law, qd[i]) - spa;
        l.un = un;
        l.uf = uf;
        l.d = d;
        l.u = u;
        if i == 0 {
            break;
        }
        let dinv = 1.0 / d;
        // Iᵃ = Iᴬ − U Uᵀ / D.
        let a_ = l.ia - un * un.transpose() * dinv;
        let b_ = l.ib - un * uf.transpose() * dinv;
        let c_ = l.ic - uf * uf.transpose() * dinv;
        // pᵃ = pᴬ + Iᵃ c + U u / D.
        let (cw, cv) = (l.cw, l.cv);
        let pn = l.n + a_ * cw + b_ * cv + un * (u * dinv);
        let pf = l.f + b_.tr_mul(&cw) + c_ * cv + uf * (u * dinv);
        // Move Iᵃ and pᵃ into the parent frame (x_parent = E x + r):
        // rotate, A' = E A Eᵀ, …, then shift the reference point by r.
        let (e, r) = (l.rot, l.trans);
        let et = e.transpose();
        let a1 = e * a_ * et;
        let b1 = e * b_ * et;
        let c1 = e * c_ * et;
        let rx = r.cross_matrix();
        let rc = rx * c1;
        let b1rx = b1 * rx;
        let a2 = a1 - b1rx - b1rx.transpose() - rc * rx;
        let b2 = b1 + rc;
        let fp = e * pf;
        let np = e * pn + r.cross(&fp);
        let p = &mut links[i - 1];
        p.ia += a2;
        p.ib += b2;
        p.ic += c1;
        p.n += np;
        p.f += fp;
    }

    // Pass 3, base to tip: accelerations. The base accelerates at −g.
    let mut pwd = Vector3::zeros();
    let mut pa = -model.gravity;
    for i in 0..n {
        let b = &model.bodies[i];
        let l = &mut links[i];
        let (e, r) = (l.rot, l.trans);
        let mut wd = e.tr_mul(&pwd) + l.cw;
        let mut a = e.tr_mul(&(pa + pwd.cross(&r))) + l.cv;
        let qddi = (l.u - l.un.dot(&wd) - l.uf.dot(&a)) / l.d;
        match b.joint {
            JointType::Revolute => wd.z += qddi,
            JointType::Prismatic => a.z += qddi,
        }
        data.qdd[i] = qddi;
        pwd = wd;
        pa = a;
    }
}
