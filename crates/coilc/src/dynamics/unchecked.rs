//! Unchecked entry points for the simulator's inner loop, which validates
//! lengths once per trial and finiteness once per step instead of on every
//! call.

use super::aba::aba_core;
use super::friction;
use super::rnea::rnea_core;
use crate::data::Data;
use crate::model::Model;

/// [`crate::rnea`] without argument checks (lengths `model.dof()` are the
/// caller's promise; debug builds assert them).
#[inline]
pub(crate) fn rnea_unchecked<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
) -> &'a [f64] {
    debug_assert!(q.len() == model.dof() && qd.len() == model.dof() && qdd.len() == model.dof());
    rnea_core(model, data, q, Some(qd), Some(qdd), true);
    for (i, b) in model.bodies.iter().enumerate() {
        data.tau[i] += b.armature * qdd[i] + friction(b, model.coulomb_law, qd[i]);
    }
    &data.tau
}

/// [`crate::aba`] without argument checks.
#[inline]
pub(crate) fn aba_unchecked<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
) -> &'a [f64] {
    debug_assert!(q.len() == model.dof() && qd.len() == model.dof() && tau.len() == model.dof());
    aba_core(model, data, q, qd, tau);
    &data.qdd
}
