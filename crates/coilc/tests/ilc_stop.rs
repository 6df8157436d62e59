//! Stop rules as a simulator uses them: the margin is continuous along a
//! trajectory, so bisection on it finds the analytic first crossing.

use coilc::ilc::{ConstraintBox, StopReason, StopRule};

/// Bisection for the first zero of `m(t)` in `[0, t1]`, keeping the left end
/// on the allowed side (m > 0), as docs/discrete-time.md requires.
fn crossing(
    rule: &StopRule,
    state: impl Fn(f64) -> ([f64; 2], [f64; 2], [f64; 2]),
    t1: f64,
) -> (f64, StopReason) {
    let m = |t: f64| {
        let (y, yd, v) = state(t);
        rule.margin(&y, &yd, &v)
    };
    assert!(m(0.0).0 > 0.0 && m(t1).0 <= 0.0);
    let (mut a, mut b) = (0.0, t1);
    while b - a > 1e-12 {
        let c = 0.5 * (a + b);
        if m(c).0 > 0.0 {
            a = c;
        } else {
            b = c;
        }
    }
    (a, m(b).1)
}

#[test]
fn bisection_on_the_margin_finds_closed_form_stop_times() {
    let bx = ConstraintBox::new(
        vec![-1.0, -2.0],
        vec![1.0, 2.0],
        Some(vec![-5.0; 2]),
        Some(vec![5.0; 2]),
    )
    .unwrap();

    // COILC: y1 = 1.2 sin t reaches 1 at asin(1/1.2).
    let coilc = StopRule::OutputConstraint {
        bounds: bx.clone(),
        workspace: coilc::ilc::Workspace::none(),
    };
    let (t, why) = crossing(
        &coilc,
        |t| ([1.2 * t.sin(), 0.0], [0.0; 2], [1.2 * t.cos(), 0.0]),
        1.5,
    );
    assert!((t - (1.0f64 / 1.2).asin()).abs() < 1e-10, "{t}");
    assert_eq!(why, StopReason::PositionMax(0));

    // COILC velocity bound (position held at 0): ẏ2 = −4t reaches −5 at t = 1.25.
    let (t, why) = crossing(&coilc, |t| ([0.0, 0.0], [0.0; 2], [0.0, -4.0 * t]), 2.0);
    assert!((t - 1.25).abs() < 1e-10, "{t}");
    assert_eq!(why, StopReason::VelocityMin(1));

    // BEA: e = (0.3t, 0.4t), ‖e‖ = 0.5t = ε = 0.2 at t = 0.4.
    let bea = StopRule::ErrorBound { eps: 0.2 };
    let (t, why) = crossing(&bea, |t| ([0.3 * t, -0.4 * t], [0.0; 2], [0.3, -0.4]), 1.0);
    assert!((t - 0.4).abs() < 1e-10, "{t}");
    assert_eq!(why, StopReason::ErrorBound);

    // Braking: y1 = t²/2, v = t toward q_max = 1, a_max = 2: 1 − t²/2 = t²/4
    // at t = √(4/3); the bare box fires only at √2.
    let brake = StopRule::Braking {
        workspace: coilc::ilc::Workspace::none(),
        bounds: bx.clone(),
        a_max: vec![2.0, 2.0],
        margin: 0.0,
    };
    let state = |t: f64| ([0.5 * t * t, 0.0], [0.0; 2], [t, 0.0]);
    let (tb, why) = crossing(&brake, state, 2.0);
    assert!((tb - (4.0f64 / 3.0).sqrt()).abs() < 1e-10, "{tb}");
    assert_eq!(why, StopReason::Braking(0));
    let (tc, _) = crossing(&coilc, state, 2.0);
    assert!((tc - 2f64.sqrt()).abs() < 1e-10 && tb < tc);
}
