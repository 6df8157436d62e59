//! The deceleration bound of the braking-safe stop rule
//! ([`StopRule::Braking`]), derived from the torque limits and the
//! controller's model of the arm plus a stated uncertainty about it
//! ([`ModelUncertainty`]) — never from the arm the simulator integrates,
//! which a real controller does not have.
//!
//! The braking controller ([`crate::sim::Simulator::brake`]) commands, per
//! joint, a deceleration `q̈_des,j = −clamp(q̇_j/h, −a_j, a_j)` through the
//! controller's model with a one-step disturbance observer, so once the
//! observer has taken the model error out its torque is the *true* arm's
//! `τ = M(q) q̈_des + c(q, q̇) + g(q) + τ_f(q̇)`. On joint `j` that is at most
//!
//! ```text
//! |τ_j| ≤ Σ_{k≠j} M̄_jk a_k + max(M̄_jj a_j, F̄_j) + C̄_j + Ḡ_j
//! ```
//!
//! (joint `j`'s own deceleration term opposes its velocity and its
//! friction has the velocity's sign, so the two partly cancel: friction
//! costs no torque where the deceleration term covers it),
//! with `M̄_jk ≥ |M_jk(q; θ)|`, `C̄_j ≥ |c_j(q, q̇; θ)|`, `Ḡ_j ≥ |g_j(q; θ)|`,
//! `F̄_j ≥ |τ_f,j(q̇)|` over the box (positions inside the position bounds,
//! `|q̇_k| ≤ V_k`; braking only slows the joints, so `|q̇|` never grows)
//! *and* over every arm `θ` the uncertainty admits: the model's links with
//! their inertial parameters scaled by `s_i ∈ [s_i^min, s_i^max]`, plus a
//! point payload of mass `m ∈ [m^min, m^max]` at a position `p` in a box
//! of the last link frame.
//!
//! `M`, `c` and `g` are linear in the inertial parameters, so at one
//! configuration each entry is `x = x_0 + Σ_i s_i x_i + m x_p(p)` with
//! `x_0` (armature, links of fixed scale), `x_i` (link `i` alone) and
//! `x_p` (a 1 kg point mass at `p` alone) computed once; the largest `|x|`
//! over the scale and mass intervals is then exact — `max(|x_0 + Σ max(s
//! x_i) + max(m x_p)|, |x_0 + Σ min(s x_i) + min(m x_p)|)` — instead of
//! sampled. `x_p` is quadratic in `p`, so the payload position is taken at
//! the corners and the centre of its box.
//!
//! [`deceleration_bound`] picks `a` so that the bound is at most
//! `τ_max,j` for every joint: with `T_j = τ_max,j − (C̄_j + Ḡ_j)` and
//! `x_k = T_k / M̄_kk`, `a = α x` with
//! `α = min(1, min_j T_j / Σ_k M̄_jk x_k)`; if then `F̄_j > M̄_jj a_j` on a
//! joint whose row no longer fits, `F̄` joins the burden `T_j` (the plain
//! triangle bound). Then the controller does not
//! saturate, so every joint decelerates at `a_j` until it stops, within
//! `v_j²/(2 a_j)` plus at most `a_j h²/8` for the last partial step; the
//! rule stops the trial while that distance plus the margin still fits
//! before the bound, so the arm comes to rest inside the box. The maxima
//! over configurations are taken at the box's corners, its centre and
//! 2048 pseudo-random configurations (each with 8 velocity sign patterns
//! at `|q̇_k| = V_k`), each refined by a local search from the sample that
//! attained it, and every term is inflated by [`BURDEN_FACTOR`] to cover a
//! maximum the search missed: a conservative estimate over the
//! configurations rather than a certified interval bound (over the
//! uncertainty's scales and masses it is exact). Model error *outside* the stated uncertainty, the
//! observer's one-step lag and a real controller's reaction delay (up to
//! one sample at speed `v`, `v·h`) are what the margin is for.

use crate::error::{check_vec, Error, Result};
use crate::experiment::sweep::SplitMix64;
use crate::ilc::stop::{ConstraintBox, StopRule};
use crate::model::LinkSpec;
use crate::{coriolis, crba, gravity, joint_friction, Data, Model};

/// Factor applied to every refined maximum (`M̄`, `C̄`, `Ḡ`, `F̄`) to cover
/// a maximum that neither the samples nor the local search from the best
/// of them came near.
pub const BURDEN_FACTOR: f64 = 1.05;

/// Step halvings of the local search ([`refine`]): the last step is
/// 1/256 of a joint's range.
const REFINE_ROUNDS: usize = 6;
/// Coordinate sweeps per step size at most.
const REFINE_SWEEPS: usize = 4;

/// Random configurations sampled (besides the box's corners and centre).
const SAMPLES: usize = 2048;
/// Velocity sign patterns per configuration for the Coriolis maximum.
const SIGN_PATTERNS: usize = 8;
/// Corners are enumerated up to this many joints (2^12 = 4096).
const MAX_CORNER_DOF: usize = 12;
/// Largest payload mass (kg) and link scale an uncertainty may state: far
/// beyond any arm, small enough that no bound overflows.
const MAX_UNCERTAINTY: f64 = 1e6;

/// What the controller does not know about the arm, stated as ranges
/// around its model: a point payload on the last link of mass
/// `m ∈ [m_min, m_max]` (kg) at a position `p` (m, last link frame) in the
/// box `[p_min, p_max]`, and per link a scale `s_i ∈ [s_min, s_max]` of its
/// inertial parameters (mass, first moment and rotational inertia together:
/// a uniformly lighter or heavier link of the same shape; the motor's
/// armature and friction are not scaled). [`ModelUncertainty::none`] (the
/// default) takes the model as exact. Fields are private: every value is a
/// checked one ([`ModelUncertainty::new`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ModelUncertainty {
    payload_mass_kg: [f64; 2],
    payload_position_m: [[f64; 3]; 2],
    link_mass_scale: Vec<[f64; 2]>,
}

impl Default for ModelUncertainty {
    fn default() -> Self {
        Self::none()
    }
}

impl ModelUncertainty {
    /// No uncertainty: the model is the arm (no payload, every scale 1).
    pub fn none() -> Self {
        Self {
            payload_mass_kg: [0.0, 0.0],
            payload_position_m: [[0.0; 3]; 2],
            link_mass_scale: Vec::new(),
        }
    }

    /// A checked uncertainty: `payload_mass_kg = [min, max]` with
    /// `0 ≤ min ≤ max` (kg); `payload_position_m = [min, max]` per axis of
    /// the last link frame with `min ≤ max` (m; equal for a known
    /// position); `link_mass_scale` empty (every scale exactly 1), one
    /// `[min, max]` for every link, or one per link (its length is checked
    /// against the model where it is used), each `0 ≤ min ≤ max`. Every
    /// number finite and at most 1e6 in magnitude. Errors name the field,
    /// the axis or the link.
    pub fn new(
        payload_mass_kg: [f64; 2],
        payload_position_m: [[f64; 3]; 2],
        link_mass_scale: Vec<[f64; 2]>,
    ) -> Result<Self> {
        let bad = |name: String, reason: String| Error::InvalidParameter { name, reason };
        let ok = |x: f64| x.is_finite() && x.abs() <= MAX_UNCERTAINTY;
        let [m0, m1] = payload_mass_kg;
        if !(ok(m0) && ok(m1) && 0.0 <= m0 && m0 <= m1) {
            return Err(bad(
                "payload_mass_kg".into(),
                format!("expected [min, max] with 0 ≤ min ≤ max ≤ {MAX_UNCERTAINTY:e} kg, got [{m0}, {m1}]"),
            ));
        }
        for (axis, name) in ["x", "y", "z"].iter().enumerate() {
            let (lo, hi) = (payload_position_m[0][axis], payload_position_m[1][axis]);
            if !(ok(lo) && ok(hi) && lo <= hi) {
                return Err(bad(
                    "payload_position_m".into(),
                    format!("axis {name}: expected min ≤ max, finite, at most {MAX_UNCERTAINTY:e} m, got min {lo}, max {hi}"),
                ));
            }
        }
        for (i, [lo, hi]) in link_mass_scale.iter().copied().enumerate() {
            if !(ok(lo) && ok(hi) && 0.0 <= lo && lo <= hi) {
                return Err(bad(
                    "link_mass_scale".into(),
                    format!(
                        "{}: expected [min, max] with 0 ≤ min ≤ max ≤ {MAX_UNCERTAINTY:e}, got [{lo}, {hi}]",
                        if link_mass_scale.len() == 1 { "every link".to_string() } else { format!("link {}", i + 1) }
                    ),
                ));
            }
        }
        Ok(Self {
            payload_mass_kg,
            payload_position_m,
            link_mass_scale,
        })
    }

    /// Only a payload: mass in `payload_mass_kg` (kg) at a position in
    /// `payload_position_m` (m), every link scale exactly 1.
    pub fn payload(payload_mass_kg: [f64; 2], payload_position_m: [[f64; 3]; 2]) -> Result<Self> {
        Self::new(payload_mass_kg, payload_position_m, Vec::new())
    }

    /// The payload mass range `[min, max]`, kg.
    pub fn payload_mass_kg(&self) -> [f64; 2] {
        self.payload_mass_kg
    }

    /// The payload position box `[min, max]` (last link frame), m.
    pub fn payload_position_m(&self) -> [[f64; 3]; 2] {
        self.payload_position_m
    }

    /// The link scale ranges as stated: empty (all 1), one for every
    /// link, or one per link.
    pub fn link_mass_scale(&self) -> &[[f64; 2]] {
        &self.link_mass_scale
    }

    /// Link `i`'s scale range (0-based), for a model of `dof` links
    /// (checked by [`ModelUncertainty::check_dof`]).
    fn scale(&self, i: usize) -> [f64; 2] {
        match self.link_mass_scale.len() {
            0 => [1.0, 1.0],
            1 => self.link_mass_scale[0],
            _ => self.link_mass_scale[i],
        }
    }

    /// Refuses per-link scales whose count is not the model's `dof`.
    pub fn check_dof(&self, dof: usize) -> Result<()> {
        let k = self.link_mass_scale.len();
        if k > 1 && k != dof {
            return Err(Error::DimensionMismatch {
                argument: "link_mass_scale",
                expected: dof,
                found: k,
            });
        }
        Ok(())
    }

    /// Whether `(mass, position, scales)` lies inside the stated ranges
    /// (`scales` len `dof`, empty for all 1): what a test draws a true arm
    /// from.
    pub fn contains(&self, mass: f64, position: [f64; 3], scales: &[f64]) -> bool {
        let [m0, m1] = self.payload_mass_kg;
        let [p0, p1] = self.payload_position_m;
        (m0..=m1).contains(&mass)
            && (mass == 0.0 || (0..3).all(|a| (p0[a]..=p1[a]).contains(&position[a])))
            && scales.iter().enumerate().all(|(i, s)| {
                let [lo, hi] = self.scale(i);
                (lo..=hi).contains(s)
            })
    }
}

impl StopRule {
    /// The braking-safe rule for `model` (the arm as the controller knows
    /// it, torque limits required) with `uncertainty` about it, in
    /// `bounds` (same `dof`), keeping `margin` (rad, ≥ 0) from every bound:
    /// `a_max` is [`deceleration_bound`]`(model, uncertainty, bounds)`, or
    /// `a_max_override` (rad/s², len `dof`, > 0) when given. Errors name
    /// the joint whose limit is missing or too small.
    pub fn braking_for(
        model: &Model,
        uncertainty: &ModelUncertainty,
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
            None => deceleration_bound(model, uncertainty, bounds)?,
        };
        let rule = StopRule::Braking {
            bounds: bounds.clone(),
            workspace: crate::ilc::Workspace::none(),
            a_max,
            margin,
        };
        rule.validate(model.dof())?;
        Ok(rule)
    }
}

/// The models whose sum is every arm the uncertainty admits (`M`, `c`, `g`
/// are linear in the inertial parameters): the fixed part, each link of
/// uncertain scale alone, and a 1 kg point payload alone at each position
/// taken.
struct Parts {
    /// Armature and the links of fixed scale (scaled).
    base: Model,
    /// Link `i` alone (no armature) and its scale range.
    links: Vec<(Model, [f64; 2])>,
    /// A 1 kg point payload alone at each corner of the position box and
    /// its centre (one position when it is known).
    payloads: Vec<Model>,
    /// The payload mass range, kg.
    mass: [f64; 2],
}

fn zero_link(l: &mut LinkSpec) {
    l.mass = 0.0;
    l.com = [0.0; 3];
    l.inertia = [[0.0; 3]; 3];
}

impl Parts {
    fn new(model: &Model, u: &ModelUncertainty) -> Result<Self> {
        let n = model.dof();
        u.check_dof(n)?;
        let ranged: Vec<bool> = (0..n).map(|i| u.scale(i)[0] < u.scale(i)[1]).collect();
        let mut b = model.to_builder();
        for i in 0..n {
            if let Some(l) = b.link_mut(i) {
                if ranged[i] {
                    zero_link(l);
                } else {
                    let s = u.scale(i)[0];
                    l.mass *= s;
                    for row in &mut l.inertia {
                        for v in row {
                            *v *= s;
                        }
                    }
                }
            }
        }
        let base = b.build()?;
        // The model with every link massless and no armature: what each
        // part adds its own inertial parameters to.
        let mut empty = model.to_builder().armature(false);
        for i in 0..n {
            if let Some(l) = empty.link_mut(i) {
                zero_link(l);
            }
        }
        let mut links = Vec::new();
        for i in (0..n).filter(|&i| ranged[i]) {
            let mut b = empty.clone();
            if let (Some(l), Some(src)) = (b.link_mut(i), model.links().get(i)) {
                l.mass = src.mass;
                l.com = src.com;
                l.inertia = src.inertia;
            }
            links.push((b.build()?, u.scale(i)));
        }
        let mass = u.payload_mass_kg();
        let mut payloads = Vec::new();
        if mass[1] > 0.0 {
            let empty = empty.build()?;
            let [lo, hi] = u.payload_position_m();
            let axes: Vec<usize> = (0..3).filter(|&a| lo[a] < hi[a]).collect();
            let mut points = Vec::new();
            for c in 0..1usize << axes.len() {
                let mut p = lo;
                for (bit, &a) in axes.iter().enumerate() {
                    if c >> bit & 1 == 1 {
                        p[a] = hi[a];
                    }
                }
                points.push(p);
            }
            if !axes.is_empty() {
                points.push([0, 1, 2].map(|a| 0.5 * (lo[a] + hi[a])));
            }
            for p in points {
                payloads.push(empty.with_payload(1.0, p)?);
            }
        }
        Ok(Self {
            base,
            links,
            payloads,
            mass,
        })
    }

    fn models(&self) -> Vec<&Model> {
        std::iter::once(&self.base)
            .chain(self.links.iter().map(|(m, _)| m))
            .chain(&self.payloads)
            .collect()
    }

    /// The largest `|x|` over the uncertainty for one entry whose value in
    /// part `c` is `value(c)` (parts in [`Parts::models`]'s order): exact
    /// over the scale and mass intervals (the entry is affine in them), the
    /// largest over the payload positions taken.
    fn worst(&self, value: impl Fn(usize) -> f64) -> f64 {
        let (mut hi, mut lo) = (value(0), value(0));
        for (i, (_, [s0, s1])) in self.links.iter().enumerate() {
            let x = value(1 + i);
            hi += (s0 * x).max(s1 * x);
            lo += (s0 * x).min(s1 * x);
        }
        if self.payloads.is_empty() {
            return hi.abs().max(lo.abs());
        }
        let first = 1 + self.links.len();
        let [m0, m1] = self.mass;
        (0..self.payloads.len())
            .map(|p| {
                let x = value(first + p);
                let up = hi + (m0 * x).max(m1 * x);
                let down = lo + (m0 * x).min(m1 * x);
                up.abs().max(down.abs())
            })
            .fold(0.0, f64::max)
    }
}

/// The per-joint deceleration (rad/s², or m/s² for a prismatic joint) the
/// braking controller can always produce inside `bounds` on any arm that
/// `uncertainty` admits around `model` (the controller's model; see the
/// module docs for the bound and why it holds). Velocities `V_j` are the
/// box's velocity bounds (`max(|qd_min,j|, |qd_max,j|)`) or else the
/// model's velocity limits; torque limits are the model's. Refuses a model
/// without a torque or velocity limit on some joint, or whose torque limit
/// cannot even hold the gravity, Coriolis and friction burden over the box
/// (naming the joint), and per-link scales of another length than `dof`.
pub fn deceleration_bound(
    model: &Model,
    uncertainty: &ModelUncertainty,
    bounds: &ConstraintBox,
) -> Result<Vec<f64>> {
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
    let parts = Parts::new(model, uncertainty)?;
    let (m_bar, g_bar, c_bar) = sampled_maxima(&parts, bounds, &v_max)?;
    // Friction depends on the joint's own velocity only; it is largest in
    // magnitude at ±V (viscous + Coulomb are monotone in q̇).
    let mut f_pos = vec![0.0; n];
    let mut f_neg = vec![0.0; n];
    let neg: Vec<f64> = v_max.iter().map(|v| -v).collect();
    joint_friction(model, &v_max, &mut f_pos);
    joint_friction(model, &neg, &mut f_neg);

    let k = BURDEN_FACTOR;
    let friction: Vec<f64> = (0..n).map(|j| f_pos[j].abs().max(f_neg[j].abs())).collect();
    // Joint j's own deceleration term −M_jj a_j sgn(q̇_j) and its friction
    // τ_f,j(q̇_j) (the sign of q̇_j) oppose each other, so together they are
    // at most max(M̄_jj a_j, F̄_j): friction needs no torque of its own
    // where the deceleration term covers it. First without friction in
    // the burden, then — if friction exceeds some joint's deceleration term
    // and that row no longer fits — with it (the triangle bound).
    let rows = |with_friction: bool| -> Result<Vec<f64>> {
        let burden: Vec<f64> = (0..n)
            .map(|j| k * (g_bar[j] + c_bar[j] + if with_friction { friction[j] } else { 0.0 }))
            .collect();
        allocate(&tau_max, &burden, &m_bar, k)
    };
    let a = rows(false)?;
    let fits = (0..n).all(|j| {
        let own = k * m_bar[j * n + j] * a[j];
        let others: f64 = (0..n)
            .filter(|&c| c != j)
            .map(|c| k * m_bar[j * n + c] * a[c])
            .sum();
        let need = others + own.max(k * friction[j]) + k * (g_bar[j] + c_bar[j]);
        need <= tau_max[j] * (1.0 + 1e-12)
    });
    let a = if fits { a } else { rows(true)? };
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

/// `a = α x` with `x_j = T_j / (k M̄_jj)`, `T_j = τ_max,j − burden_j`,
/// `α = min(1, min_j T_j / Σ_c k M̄_jc x_c)`: the largest common fraction
/// of every joint's own budget that fits every row. Refuses a joint whose
/// burden uses its whole torque limit (naming it).
fn allocate(tau_max: &[f64], burden: &[f64], m_bar: &[f64], k: f64) -> Result<Vec<f64>> {
    let n = tau_max.len();
    let mut budget = vec![0.0; n];
    for j in 0..n {
        budget[j] = tau_max[j] - burden[j];
        if budget[j].is_nan() || budget[j] <= 0.0 {
            return Err(Error::InvalidParameter {
                name: "torque limit".into(),
                reason: format!(
                    "joint {}: the torque limit {} N·m does not cover the gravity, Coriolis and \
                     friction burden {:.4} N·m over the box and the stated uncertainty; no \
                     deceleration is left (pass a_max, or narrow the box, the velocity bounds or \
                     the uncertainty)",
                    j + 1,
                    tau_max[j],
                    burden[j]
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
    Ok(x.iter().map(|v| alpha * v).collect())
}

/// One quantity whose maximum the bound needs: an entry of `M`, of `g`
/// or of `c` (at the velocity of a sign pattern).
#[derive(Clone, Copy)]
enum Quantity {
    /// `M_rc` (row-major index `r·n + c`).
    Mass(usize),
    /// `g_j`.
    Gravity(usize),
    /// `c_j` at the velocity pattern `qd`.
    Coriolis(usize),
}

/// The parts' models with one workspace each, and buffers for their `M`,
/// `g` and `c` at one configuration.
struct Evaluator<'p> {
    parts: &'p Parts,
    models: Vec<&'p Model>,
    data: Vec<Data>,
    n: usize,
    mv: Vec<f64>,
    gv: Vec<f64>,
    cv: Vec<f64>,
}

impl<'p> Evaluator<'p> {
    fn new(parts: &'p Parts, n: usize) -> Self {
        let models = parts.models();
        let k = models.len();
        let data = models.iter().map(|m| Data::new(m)).collect();
        Self {
            parts,
            models,
            data,
            n,
            mv: vec![0.0; k * n * n],
            gv: vec![0.0; k * n],
            cv: vec![0.0; k * n],
        }
    }

    /// Every part's `M(q)` and `g(q)`.
    fn mass_and_gravity(&mut self, q: &[f64]) -> Result<()> {
        let n = self.n;
        for (p, (model, d)) in self.models.iter().zip(&mut self.data).enumerate() {
            let m = crba(model, d, q)?;
            for r in 0..n {
                for c in 0..n {
                    self.mv[p * n * n + r * n + c] = m[(r, c)];
                }
            }
            self.gv[p * n..(p + 1) * n].copy_from_slice(gravity(model, d, q)?);
        }
        Ok(())
    }

    /// Every part's `c(q, q̇)`.
    fn coriolis(&mut self, q: &[f64], qd: &[f64]) -> Result<()> {
        let n = self.n;
        for (p, (model, d)) in self.models.iter().zip(&mut self.data).enumerate() {
            self.cv[p * n..(p + 1) * n].copy_from_slice(coriolis(model, d, q, qd)?);
        }
        Ok(())
    }

    /// The worst `|x|` over the uncertainty of quantity `x` as last
    /// evaluated.
    fn worst(&self, x: Quantity) -> f64 {
        let n = self.n;
        match x {
            Quantity::Mass(e) => self.parts.worst(|p| self.mv[p * n * n + e]),
            Quantity::Gravity(j) => self.parts.worst(|p| self.gv[p * n + j]),
            Quantity::Coriolis(j) => self.parts.worst(|p| self.cv[p * n + j]),
        }
    }

    /// The worst `|x|` at configuration `q` (velocity `qd` for `c`).
    fn at(&mut self, x: Quantity, q: &[f64], qd: &[f64]) -> Result<f64> {
        match x {
            Quantity::Mass(_) | Quantity::Gravity(_) => self.mass_and_gravity(q)?,
            Quantity::Coriolis(_) => self.coriolis(q, qd)?,
        }
        Ok(self.worst(x))
    }
}

/// A sampled maximum and where it was found.
struct Best {
    value: f64,
    q: Vec<f64>,
    qd: Vec<f64>,
}

/// `(M̄, Ḡ, C̄)` before inflation: the largest `|M_jk|` (row-major,
/// `n × n`), `|g_j|` and `|c_j|` over the box (velocities at `±v_max`) and,
/// exactly per configuration, over the uncertainty's scales and masses.
/// The box is sampled at its corners, centre and [`SAMPLES`] random
/// configurations; each maximum is then refined by a local search from the
/// configuration that attained it ([`refine`]).
fn sampled_maxima(
    parts: &Parts,
    bounds: &ConstraintBox,
    v_max: &[f64],
) -> Result<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    let n = bounds.dof();
    let mut ev = Evaluator::new(parts, n);
    // Quantities: the upper triangle of M (symmetric), g, c.
    let mut quantities = Vec::new();
    for r in 0..n {
        for c in r..n {
            quantities.push(Quantity::Mass(r * n + c));
        }
    }
    quantities.extend((0..n).map(Quantity::Gravity));
    quantities.extend((0..n).map(Quantity::Coriolis));
    let mut best: Vec<Best> = quantities
        .iter()
        .map(|_| Best {
            value: 0.0,
            q: vec![0.0; n],
            qd: vec![0.0; n],
        })
        .collect();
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
        ev.mass_and_gravity(&q)?;
        for (x, b) in quantities.iter().zip(&mut best) {
            if matches!(x, Quantity::Coriolis(_)) {
                continue;
            }
            let v = ev.worst(*x);
            if v > b.value {
                b.value = v;
                b.q.copy_from_slice(&q);
            }
        }
        for pattern in 0..SIGN_PATTERNS {
            for j in 0..n {
                // Pattern 0: all positive; the others random signs.
                let sign = if pattern == 0 || rng.next_u64() & 1 == 0 {
                    1.0
                } else {
                    -1.0
                };
                qd[j] = sign * v_max[j];
            }
            ev.coriolis(&q, &qd)?;
            for (x, b) in quantities.iter().zip(&mut best) {
                if !matches!(x, Quantity::Coriolis(_)) {
                    continue;
                }
                let v = ev.worst(*x);
                if v > b.value {
                    b.value = v;
                    b.q.copy_from_slice(&q);
                    b.qd.copy_from_slice(&qd);
                }
            }
        }
    }
    let mut m_bar = vec![0.0f64; n * n];
    let (mut g_bar, mut c_bar) = (vec![0.0f64; n], vec![0.0f64; n]);
    for (x, b) in quantities.iter().zip(&mut best) {
        let v = refine(&mut ev, *x, b, bounds)?;
        match *x {
            Quantity::Mass(e) => {
                let (r, c) = (e / n, e % n);
                m_bar[r * n + c] = v;
                m_bar[c * n + r] = v;
            }
            Quantity::Gravity(j) => g_bar[j] = v,
            Quantity::Coriolis(j) => c_bar[j] = v,
        }
    }
    Ok((m_bar, g_bar, c_bar))
}

/// Local search for a larger value of `x` from the sampled maximum `b`:
/// coordinate steps of an eighth of each joint's range, halved
/// [`REFINE_ROUNDS`] times, kept inside the box (velocity fixed). The
/// sampled maxima of smooth trigonometric functions sit near, not at, the
/// true maxima; the search closes most of that gap, so the inflation
/// ([`BURDEN_FACTOR`]) only covers a maximum no sample came near.
fn refine(ev: &mut Evaluator, x: Quantity, b: &mut Best, bounds: &ConstraintBox) -> Result<f64> {
    let n = bounds.dof();
    let (lo, hi) = (bounds.q_min(), bounds.q_max());
    let mut step: Vec<f64> = (0..n).map(|j| (hi[j] - lo[j]) / 8.0).collect();
    let mut trial = b.q.clone();
    for _ in 0..REFINE_ROUNDS {
        for _ in 0..REFINE_SWEEPS {
            let mut improved = false;
            for j in 0..n {
                for dir in [-1.0, 1.0] {
                    trial.copy_from_slice(&b.q);
                    trial[j] = (b.q[j] + dir * step[j]).clamp(lo[j], hi[j]);
                    let v = ev.at(x, &trial, &b.qd)?;
                    if v > b.value {
                        b.value = v;
                        b.q.copy_from_slice(&trial);
                        improved = true;
                    }
                }
            }
            if !improved {
                break;
            }
        }
        for s in &mut step {
            *s *= 0.5;
        }
    }
    Ok(b.value)
}
