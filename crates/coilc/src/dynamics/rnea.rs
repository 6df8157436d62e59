//! Recursive Newton–Euler inverse dynamics and its special cases.

use nalgebra::Vector3;

use super::{bias_force, check_q, friction, inertia_times, placements};
use crate::data::Data;
use crate::error::{check_vec, Result};
use crate::model::{JointType, Model};

/// Inverse dynamics by the recursive Newton–Euler algorithm (RNEA):
///
/// `τ = M(q)·q̈ + C(q, q̇)·q̇ + g(q) + τ_f(q̇)`
///
/// with armature `G²·Jm` in `M` and friction `τ_f` as the model has them
/// enabled. `q` (rad or m), `q̇` (rad/s), `q̈` (rad/s²): len `model.dof()`.
/// Returns `τ` (N·m), stored in `data`. Featherstone 2008, §5.3.
pub fn rnea<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
) -> Result<&'a [f64]> {
    check_q(model, data, q)?;
    check_vec("qd", qd, model.dof())?;
    check_vec("qdd", qdd, model.dof())?;
    Ok(super::rnea_unchecked(model, data, q, qd, qdd))
}

/// Gravity torque `g(q) = RNEA(q, 0, 0)`: the torque that holds the arm
/// still at `q` (N·m). `q` len `model.dof()`. Friction is zero at rest.
pub fn gravity<'a>(model: &Model, data: &'a mut Data, q: &[f64]) -> Result<&'a [f64]> {
    check_q(model, data, q)?;
    rnea_core(model, data, q, None, None, true);
    Ok(&data.tau)
}

/// The mass matrix times a vector, `M(q)·v = RNEA(q, 0, v)` without
/// gravity or friction, armature `G²·Jm` included when enabled as in
/// [`crate::crba`] (N·m for `v` in rad/s²). One O(n) recursion, where
/// building `M(q)` by CRBA and multiplying costs O(n²): the model-based
/// learning update weighs every sample this way. `q`, `v` len
/// `model.dof()`; `v` is not checked for finiteness (a non-finite `v`
/// gives a non-finite product, as `M(q)·v` would).
pub(crate) fn mass_times<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    v: &[f64],
) -> Result<&'a [f64]> {
    check_q(model, data, q)?;
    if v.len() != model.dof() {
        return Err(crate::Error::DimensionMismatch {
            argument: "v",
            expected: model.dof(),
            found: v.len(),
        });
    }
    rnea_core(model, data, q, None, Some(v), false);
    for ((t, b), x) in data.tau.iter_mut().zip(&model.bodies).zip(v) {
        *t += b.armature * x;
    }
    Ok(&data.tau)
}

/// Coriolis and centrifugal torque `C(q, q̇)·q̇ = RNEA(q, q̇, 0) − g(q)`
/// without friction (N·m). `q`, `q̇` len `model.dof()`.
pub fn coriolis<'a>(model: &Model, data: &'a mut Data, q: &[f64], qd: &[f64]) -> Result<&'a [f64]> {
    check_q(model, data, q)?;
    check_vec("qd", qd, model.dof())?;
    rnea_core(model, data, q, Some(qd), None, false);
    Ok(&data.tau)
}

/// Non-linear effects `h(q, q̇) = C(q, q̇)·q̇ + g(q) + τ_f(q̇)` (N·m): what
/// the actuators must supply at zero acceleration. `q`, `q̇` len
/// `model.dof()`.
pub fn nonlinear_effects<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    qd: &[f64],
) -> Result<&'a [f64]> {
    check_q(model, data, q)?;
    check_vec("qd", qd, model.dof())?;
    rnea_core(model, data, q, Some(qd), None, true);
    for (i, b) in model.bodies.iter().enumerate() {
        data.tau[i] += friction(b, model.coulomb_law, qd[i]);
    }
    Ok(&data.tau)
}

/// The rigid-body recursion into `data.tau`; `None` velocities or
/// accelerations are zero (their terms are skipped, not multiplied by 0).
/// No armature, no friction: callers add those joint-local terms.
/// Dispatches to the fast all-revolute path (`revolute.rs`) when every
/// joint has the `Rx(α)·Rz(q+φ)` form, else the general path below.
#[inline(always)]
pub(crate) fn rnea_core(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    qd: Option<&[f64]>,
    qdd: Option<&[f64]>,
    with_gravity: bool,
) {
    if super::revolute::all_rx(model) {
        super::revolute::rnea_core(model, data, q, qd, qdd, with_gravity);
    } else {
        rnea_core_general(model, data, q, qd, qdd, with_gravity);
    }
}

#[inline(always)]
pub(super) fn rnea_core_general(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    qd: Option<&[f64]>,
    qdd: Option<&[f64]>,
    with_gravity: bool,
) {
    let links = &mut data.links[..];
    placements(model, links, q);
    let n = model.bodies.len();
    // The base "accelerates upwards" at −g: gravity enters every link's
    // inertial force without a separate term (Featherstone §5.3).
    let mut pw = Vector3::zeros();
    let mut pv = Vector3::zeros();
    let mut pwd = Vector3::zeros();
    let mut pa = if with_gravity {
        -model.gravity
    } else {
        Vector3::zeros()
    };
    for i in 0..n {
        let b = &model.bodies[i];
        let l = &mut links[i];
        let e = l.rot;
        let r = l.trans;
        let (mut w, mut v) = (e.tr_mul(&pw), e.tr_mul(&(pv + pw.cross(&r))));
        let mut wd = e.tr_mul(&pwd);
        let mut a = e.tr_mul(&(pa + pwd.cross(&r)));
        let qdi = qd.map_or(0.0, |x| x[i]);
        let qddi = qdd.map_or(0.0, |x| x[i]);
        match b.joint {
            JointType::Revolute => {
                // a += v × (S q̇) with S q̇ = q̇ e_z, and e_z cross terms
                // written out: x × e_z = (x_y, −x_x, 0).
                if qd.is_some() {
                    wd += Vector3::new(w.y, -w.x, 0.0) * qdi;
                    a += Vector3::new(v.y, -v.x, 0.0) * qdi;
                    w.z += qdi;
                }
                wd.z += qddi;
            }
            JointType::Prismatic => {
                if qd.is_some() {
                    a += Vector3::new(w.y, -w.x, 0.0) * qdi;
                    v.z += qdi;
                }
                a.z += qddi;
            }
        }
        let (mut nn, mut ff) = inertia_times(b, &wd, &a);
        if qd.is_some() {
            let (bn, bf) = bias_force(b, &w, &v);
            nn += bn;
            ff += bf;
        }
        l.w = w;
        l.v = v;
        l.wd = wd;
        l.a = a;
        l.n = nn;
        l.f = ff;
        pw = w;
        pv = v;
        pwd = wd;
        pa = a;
    }
    for i in (0..n).rev() {
        let (nn, ff, e, r) = {
            let l = &links[i];
            (l.n, l.f, l.rot, l.trans)
        };
        data.tau[i] = match model.bodies[i].joint {
            JointType::Revolute => nn.z,
            JointType::Prismatic => ff.z,
        };
        if i > 0 {
            let fp = e * ff;
            let np = e * nn + r.cross(&fp);
            let p = &mut links[i - 1];
            p.n += np;
            p.f += fp;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{crba, models};

    #[test]
    fn mass_times_is_crba_times_the_vector() {
        // A second algorithm: the O(n) product against M(q) from CRBA,
        // with armature (the mapped PUMA) and without, at pseudo-random
        // states, on the fast revolute path and the general one (a
        // prismatic joint).
        let mut seed = 0x9E37_79B9_7F4A_7C15u64;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 6.0 - 3.0
        };
        let mut cart = models::puma560();
        cart.bodies[0].joint = crate::model::JointType::Prismatic;
        for m in [models::puma560(), models::puma560_akb_mapped(), cart] {
            let n = m.dof();
            let (mut d1, mut d2) = (Data::new(&m), Data::new(&m));
            for _ in 0..50 {
                let q: Vec<f64> = (0..n).map(|_| rnd()).collect();
                let v: Vec<f64> = (0..n).map(|_| rnd()).collect();
                let mm = crba(&m, &mut d1, &q).unwrap();
                let fast = mass_times(&m, &mut d2, &q, &v).unwrap();
                let scale = mm.iter().fold(0.0f64, |a, x| a.max(x.abs()));
                for r in 0..n {
                    let want: f64 = (0..n).map(|c| mm[(r, c)] * v[c]).sum();
                    assert!(
                        (fast[r] - want).abs()
                            <= 1e-12 * scale * (1.0 + v.iter().map(|x| x.abs()).sum::<f64>()),
                        "{}: row {r}: {} vs {want}",
                        m.name(),
                        fast[r]
                    );
                }
            }
            assert!(matches!(
                mass_times(&m, &mut d2, &vec![0.0; n], &[0.0]),
                Err(crate::Error::DimensionMismatch { argument: "v", .. })
            ));
        }
    }
}
