//! The deceleration bound of the braking-safe stop rule
//! ([`StopRule::Braking`]), derived from the torque limits and the model.
//!
//! The braking controller ([`crate::sim::Simulator::brake`]) commands, per
//! joint, a deceleration `q̈_des,j = −clamp(q̇_j/h, −a_j, a_j)` through the
//! model, `τ = M(q) q̈_des + c(q, q̇) + g(q) + τ_f(q̇)`. Its torque on joint
//! `j` is at most
//!
//! ```text
//! |τ_j| ≤ Σ_k M̄_jk a_k + C̄_j + Ḡ_j + F̄_j
//! ```
//!
//! with `M̄_jk ≥ |M_jk(q)|`, `C̄_j ≥ |c_j(q, q̇)|`, `Ḡ_j ≥ |g_j(q)|`,
//! `F̄_j ≥ |τ_f,j(q̇)|` over the box (positions inside the position bounds,
//! `|q̇_k| ≤ V_k`; braking only slows the joints, so `|q̇|` never grows).
//! [`deceleration_bound`] picks `a` so that this is at most `τ_max,j` for
//! every joint: with `T_j = τ_max,j − (C̄_j + Ḡ_j + F̄_j)` and
//! `x_k = T_k / M̄_kk`, `a = α x` with
//! `α = min(1, min_j T_j / Σ_k M̄_jk x_k)`. Then the controller never
//! saturates, so (with an exact model) every joint decelerates at `a_j`
//! until it stops, within `v_j²/(2 a_j)` plus at most `a_j h²/8` for the
//! last partial step; the rule stops the trial while that distance plus
//! the margin still fits before the bound, so the arm comes to rest inside
//! the box. The maxima are taken over the box's corners and 2048
//! pseudo-random configurations (each with 8 velocity sign patterns at
//! `|q̇_k| = V_k`), and every burden term is inflated by
//! [`BURDEN_FACTOR`] to cover the values between samples: a conservative
//! estimate rather than a certified interval bound. Model error, the
//! reaction delay of a real controller (up to one sample at speed `v`,
//! `v·h`) and disturbances are what the margin is for (the controller's
//! disturbance observer takes a slowly varying model error out one step
//! after it shows, but not the step before).

use crate::error::{check_vec, Error, Result};
use crate::experiment::sweep::SplitMix64;
use crate::ilc::stop::{ConstraintBox, StopRule};
use crate::{coriolis, crba, gravity, joint_friction, Data, Model};

/// Factor applied to every sampled maximum (`M̄`, `C̄`, `Ḡ`, `F̄`) to cover
/// the configurations between the samples.
pub const BURDEN_FACTOR: f64 = 1.25;

/// Random configurations sampled (besides the box's corners and centre).
const SAMPLES: usize = 2048;
/// Velocity sign patterns per configuration for the Coriolis maximum.
const SIGN_PATTERNS: usize = 8;
/// Corners are enumerated up to this many joints (2^12 = 4096).
const MAX_CORNER_DOF: usize = 12;

impl StopRule {
    /// The braking-safe rule for `model` (the arm as the controller knows
    /// it, torque limits required) in `bounds` (same `dof`), keeping
    /// `margin` (rad, ≥ 0) from every bound: `a_max` is
    /// [`deceleration_bound`]`(model, bounds)`, or `a_max_override` (rad/s²,
    /// len `dof`, > 0) when given. Errors name the joint whose limit is
    /// missing or too small.
    pub fn braking_for(
        model: &Model,
        bounds: &ConstraintBox,
        margin: f64,
        a_max_override: Option<Vec<f64>>,
    ) -> Result<StopRule> {
        if bounds.dof() != model.dof() {
            return Err(Error::DimensionMismatch {
                argument: "constraint box",
                expected: model.dof(),
                found: bounds.dof(),
            });
        }
        let a_max = match a_max_override {
            Some(a) => a,
            None => deceleration_bound(model, bounds)?,
        };
        let rule = StopRule::Braking {
            bounds: bounds.clone(),
            a_max,
            margin,
        };
        rule.validate(model.dof())?;
        Ok(rule)
    }
}

/// The per-joint deceleration (rad/s², or m/s² for a prismatic joint) the
/// braking controller can always produce inside `bounds` (see the module
/// docs for the bound and why it holds). Velocities `V_j` are the box's
/// velocity bounds (`max(|qd_min,j|, |qd_max,j|)`) or else the model's
/// velocity limits. Refuses a model without a torque or velocity limit on
/// some joint, or whose torque limit cannot even hold the gravity,
/// Coriolis and friction burden over the box (naming the joint).
pub fn deceleration_bound(model: &Model, bounds: &ConstraintBox) -> Result<Vec<f64>> {
    let n = model.dof();
    if bounds.dof() != n {
        return Err(Error::DimensionMismatch {
            argument: "constraint box",
            expected: n,
            found: bounds.dof(),
        });
    }
    let missing = |what: &str, j: usize| Error::InvalidParameter {
        name: format!("{what} limit"),
        reason: format!(
            "joint {} has no {what} limit; the braking bound needs one (or pass a_max)",
            j + 1
        ),
    };
    let tau_max: Vec<f64> = model
        .torque_limits()
        .iter()
        .enumerate()
        .map(|(j, l)| l.ok_or_else(|| missing("torque", j)))
        .collect::<Result<_>>()?;
    let v_max: Vec<f64> = match (bounds.qd_min(), bounds.qd_max()) {
        (Some(lo), Some(hi)) => lo
            .iter()
            .zip(hi)
            .map(|(a, b)| a.abs().max(b.abs()))
            .collect(),
        _ => model
            .velocity_limits()
            .iter()
            .enumerate()
            .map(|(j, l)| l.ok_or_else(|| missing("velocity", j)))
            .collect::<Result<_>>()?,
    };
    check_vec("torque limit", &tau_max, n)?;
    check_vec("velocity limit", &v_max, n)?;

    let mut data = Data::new(model);
    let mut m_bar = vec![0.0f64; n * n];
    let (mut g_bar, mut c_bar) = (vec![0.0f64; n], vec![0.0f64; n]);
    let mut rng = SplitMix64::new(0x5EED_B2A4);
    let mut q = vec![0.0; n];
    let mut qd = vec![0.0; n];
    let corners = if n <= MAX_CORNER_DOF { 1usize << n } else { 0 };
    let (lo, hi) = (bounds.q_min(), bounds.q_max());
    for s in 0..corners + 1 + SAMPLES {
        for j in 0..n {
            q[j] = if s < corners {
                if s >> j & 1 == 1 {
                    hi[j]
                } else {
                    lo[j]
                }
            } else if s == corners {
                0.5 * (lo[j] + hi[j])
            } else {
                lo[j] + (hi[j] - lo[j]) * rng.next_f64()
            };
        }
        let m = crba(model, &mut data, &q)?;
        for r in 0..n {
            for c in 0..n {
                m_bar[r * n + c] = m_bar[r * n + c].max(m[(r, c)].abs());
            }
        }
        let g = gravity(model, &mut data, &q)?;
        for j in 0..n {
            g_bar[j] = g_bar[j].max(g[j].abs());
        }
        for p in 0..SIGN_PATTERNS {
            for j in 0..n {
                // Pattern 0: all positive; the others random signs.
                let sign = if p == 0 || rng.next_u64() & 1 == 0 {
                    1.0
                } else {
                    -1.0
                };
                qd[j] = sign * v_max[j];
            }
            let c = coriolis(model, &mut data, &q, &qd)?;
            for j in 0..n {
                c_bar[j] = c_bar[j].max(c[j].abs());
            }
        }
    }
    // Friction depends on the joint's own velocity only; it is largest in
    // magnitude at ±V (viscous + Coulomb are monotone in q̇).
    let mut f_pos = vec![0.0; n];
    let mut f_neg = vec![0.0; n];
    let neg: Vec<f64> = v_max.iter().map(|v| -v).collect();
    joint_friction(model, &v_max, &mut f_pos);
    joint_friction(model, &neg, &mut f_neg);

    let k = BURDEN_FACTOR;
    let mut budget = vec![0.0; n];
    for j in 0..n {
        let burden = k * (g_bar[j] + c_bar[j] + f_pos[j].abs().max(f_neg[j].abs()));
        budget[j] = tau_max[j] - burden;
        if budget[j].is_nan() || budget[j] <= 0.0 {
            return Err(Error::InvalidParameter {
                name: "torque limit".into(),
                reason: format!(
                    "joint {}: the torque limit {} N·m does not cover the gravity, Coriolis and \
                     friction burden {burden:.4} N·m over the box; no deceleration is left \
                     (pass a_max, or narrow the box or the velocity bounds)",
                    j + 1,
                    tau_max[j]
                ),
            });
        }
    }
    let x: Vec<f64> = (0..n).map(|j| budget[j] / (k * m_bar[j * n + j])).collect();
    let mut alpha = 1.0f64;
    for j in 0..n {
        let need: f64 = (0..n).map(|c| k * m_bar[j * n + c] * x[c]).sum();
        alpha = alpha.min(budget[j] / need);
    }
    let a: Vec<f64> = x.iter().map(|v| alpha * v).collect();
    if let Some(j) = a.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
        return Err(Error::InvalidParameter {
            name: "a_max".into(),
            reason: format!(
                "joint {}: the derived deceleration {} is not usable",
                j + 1,
                a[j]
            ),
        });
    }
    Ok(a)
}
