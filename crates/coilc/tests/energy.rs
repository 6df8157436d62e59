//! Energy conservation of a free, frictionless PUMA 560 (consensus set,
//! armature on, friction off, τ = 0, gravity on) integrated with a
//! hand-written classical RK4 on `aba`. The total energy is `½ q̇ᵀ M q̇`
//! (CRBA) plus the potential `Σ mᵢ G·z_com,i`, computed independently from
//! the forward-kinematics link poses and each link's published centre of
//! mass. The drift `max_t |E(t) − E(0)|` is measured relative to the energy
//! the motion exchanges, `E_scale = KE(0) + (max V − min V)`, and bounded;
//! and because RK4 is fourth order, halving the step must cut the drift by
//! ~16× (asserted within 12…20×). A dynamics error that is not a mere
//! rounding — an ABA that is not `M⁻¹(τ − h)` of a conservative system, a
//! non-symmetric or wrong `M`, a gravity term that is not `∇V` — shows up
//! as a drift that does not converge at fourth order.

use coilc::{models, Data, Model};
use nalgebra::{DVector, Vector3};

/// State (q, q̇) of a 6-dof arm.
type State = ([f64; 6], [f64; 6]);

fn qdd(model: &Model, d: &mut Data, s: &State, tau: &[f64; 6]) -> [f64; 6] {
    let a = coilc::aba(model, d, &s.0, &s.1, tau).unwrap();
    a.try_into().unwrap()
}

fn axpy(s: &State, h: f64, k: &State) -> State {
    let mut out = *s;
    for i in 0..6 {
        out.0[i] += h * k.0[i];
        out.1[i] += h * k.1[i];
    }
    out
}

/// One classical RK4 step of `ẋ = (q̇, ABA(q, q̇, τ))`, τ constant.
fn rk4(model: &Model, d: &mut Data, s: &State, tau: &[f64; 6], h: f64) -> State {
    let f = |d: &mut Data, x: &State| -> State { (x.1, qdd(model, d, x, tau)) };
    let k1 = f(d, s);
    let k2 = f(d, &axpy(s, h / 2.0, &k1));
    let k3 = f(d, &axpy(s, h / 2.0, &k2));
    let k4 = f(d, &axpy(s, h, &k3));
    let mut out = *s;
    for i in 0..6 {
        out.0[i] += h / 6.0 * (k1.0[i] + 2.0 * k2.0[i] + 2.0 * k3.0[i] + k4.0[i]);
        out.1[i] += h / 6.0 * (k1.1[i] + 2.0 * k2.1[i] + 2.0 * k3.1[i] + k4.1[i]);
    }
    out
}

fn kinetic(model: &Model, d: &mut Data, s: &State) -> f64 {
    let m = coilc::crba(model, d, &s.0).unwrap();
    let v = DVector::from_column_slice(&s.1);
    0.5 * v.dot(&(m * &v))
}

/// `V = −Σ mᵢ g·p_com,i` from the link poses (g the model's gravity
/// vector, here [0, 0, −9.81], so V = Σ mᵢ 9.81 zᵢ).
fn potential(model: &Model, d: &mut Data, q: &[f64]) -> f64 {
    coilc::forward_kinematics(model, d, q).unwrap();
    let g = Vector3::from(model.gravity_vector());
    model
        .links()
        .iter()
        .zip(d.link_poses())
        .map(|(l, t)| {
            let p = t.fixed_view::<3, 1>(0, 3) + t.fixed_view::<3, 3>(0, 0) * Vector3::from(l.com);
            -l.mass * g.dot(&p)
        })
        .sum()
}

struct Run {
    /// `max_t |E(t) − E(0) − W(t)|`, J, with `W = τᵀ(q(t) − q(0))` the
    /// work of the constant torque (zero for a free arm).
    drift: f64,
    /// `KE(0) + (max V − min V)`, J.
    scale: f64,
    /// Largest single-step energy increase `max_k (E_{k+1} − E_k)`, J.
    max_rise: f64,
    /// `E(0) − E(T)`, J.
    loss: f64,
}

/// Integrates for `duration` s with step `h` s from `s0` under the
/// constant torque `tau`.
fn run(model: &Model, s0: State, tau: [f64; 6], h: f64, duration: f64) -> Run {
    let mut d = Data::new(model);
    let steps = (duration / h).round() as usize;
    let mut s = s0;
    let ke0 = kinetic(model, &mut d, &s);
    let v0 = potential(model, &mut d, &s.0);
    let e0 = ke0 + v0;
    let (mut vmin, mut vmax, mut drift, mut prev) = (v0, v0, 0.0f64, e0);
    let mut max_rise = f64::NEG_INFINITY;
    for _ in 0..steps {
        s = rk4(model, &mut d, &s, &tau, h);
        let v = potential(model, &mut d, &s.0);
        let e = kinetic(model, &mut d, &s) + v;
        let work: f64 = (0..6).map(|i| tau[i] * (s.0[i] - s0.0[i])).sum();
        vmin = vmin.min(v);
        vmax = vmax.max(v);
        drift = drift.max((e - e0 - work).abs());
        max_rise = max_rise.max(e - prev);
        prev = e;
    }
    Run {
        drift,
        scale: ke0 + (vmax - vmin),
        max_rise,
        loss: e0 - prev,
    }
}

fn arm() -> Model {
    let m = models::puma560().with_friction(false);
    assert!(m.armature_enabled() && !m.friction_enabled());
    m
}

/// A generic start: arm bent, every joint moving.
const S0: State = (
    [0.3, -0.6, 0.9, 0.4, -0.7, 0.2],
    [0.8, -0.6, 1.0, 1.5, -1.2, 2.0],
);

const FREE: [f64; 6] = [0.0; 6];

#[test]
fn free_arm_conserves_energy() {
    // h = 1 ms (the simulator's step), 10 s: measured drift 6.8e-11 J =
    // 1.8e-12 of E_scale (38 J), RK4's truncation plus rounding (floor ≈
    // 1.5e-14). Bound 1e-10: ~50× headroom, yet an
    // O(h) or O(h²) inconsistency between ABA and the energy (a wrong
    // term of size ε_rel) would give drift ~ε_rel.
    let (h, t) = (1e-3, 10.0);
    let r = run(&arm(), S0, FREE, h, t);
    let rel = r.drift / r.scale;
    println!(
        "free PUMA, h = {h} s, {t} s: drift {:.3e} J = {rel:.3e} of E_scale {:.2} J",
        r.drift, r.scale
    );
    assert!(
        r.scale > 10.0,
        "the motion exchanges too little energy ({} J)",
        r.scale
    );
    assert!(rel <= 1e-10, "energy drift {rel:e} of E_scale");
}

#[test]
fn energy_error_is_fourth_order_in_the_step() {
    // Steps 8, 4, 2 ms over 2 s keep the drift (≈ 8e-8 … 3e-10 J) far
    // above the rounding floor (≈ 4e-13 J), so the ratios show the
    // method's order: measured 16.9 and 16.4. A second-order error (an
    // inconsistency RK4 cannot remove) would give ~4.
    let m = arm();
    let drifts: Vec<f64> = [8e-3, 4e-3, 2e-3]
        .iter()
        .map(|&h| run(&m, S0, FREE, h, 2.0).drift)
        .collect();
    for w in drifts.windows(2) {
        let ratio = w[0] / w[1];
        println!(
            "drift {:.3e} J → {:.3e} J on halving the step: ×{ratio:.2}",
            w[0], w[1]
        );
        assert!(
            (12.0..=20.0).contains(&ratio),
            "halving the step cut the drift by {ratio} (fourth order: 16)"
        );
    }
}

#[test]
fn constant_torque_work_balances_energy() {
    // With a constant τ the work done is exactly τᵀ(q(t) − q(0)), so
    // E(t) − E(0) − τᵀΔq must stay at the integrator's error: checks that
    // ABA applies τ with the right sign and scale on every joint.
    // Measured at h = 1 ms over 2 s: 2.7e-9 J = 5e-11 of E_scale (54 J;
    // the driven arm moves faster than the free one). Bound 1e-9; a τ
    // entering with a wrong factor on one joint breaks it at ~1e-2.
    let tau = [4.0, -12.0, 6.0, 0.8, -0.5, 0.3];
    let r = run(&arm(), S0, tau, 1e-3, 2.0);
    let rel = r.drift / r.scale;
    println!(
        "constant τ: balance error {:.3e} J = {rel:.3e} of {:.2} J",
        r.drift, r.scale
    );
    assert!(rel <= 1e-9, "work balance off by {rel:e}");
    // The torque did real work (else the balance would be vacuous).
    let r0 = run(&arm(), S0, FREE, 1e-3, 2.0);
    assert!((r.scale - r0.scale).abs() > 1.0);
}

#[test]
fn friction_dissipates() {
    // Friction on (viscous and Coulomb, smoothed with v_s = 0.01 rad/s so
    // RK4 sees a smooth field): the energy may only fall, step by step,
    // up to the integrator's error, and it falls by a visible amount.
    let m = models::puma560()
        .with_coulomb_law(coilc::CoulombLaw::Tanh { v_s: 0.01 })
        .unwrap();
    let r = run(&m, S0, FREE, 1e-3, 2.0);
    println!(
        "with friction: energy lost {:.3} J in 2 s, largest step rise {:.2e} J",
        r.loss, r.max_rise
    );
    assert!(
        r.max_rise <= 1e-9,
        "energy rose by {} J in one step",
        r.max_rise
    );
    assert!(r.loss > 0.1, "friction dissipated only {} J", r.loss);
}
