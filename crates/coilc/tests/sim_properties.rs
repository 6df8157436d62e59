//! Stop-rule invariants over random trajectories, limits and model errors
//! (docs/discrete-time.md):
//! - BEA (with `y_d` keeping the eq.-11 margin `ε` from every bound) and
//!   COILC never record a sample outside the position box;
//! - on the same input, a COILC trial is never shorter than a BEA trial
//!   when `y_d` is at least `ε` inside every bound and the box has no
//!   velocity bounds (reaching a bound needs `|e_j| ≥ ε`, so `‖e‖ = ε` came
//!   first).
//!
//! The arm is a planar 2R in a vertical plane; the controller's estimate
//! has randomly scaled masses and the feedforward a random constant torque,
//! so the tracking error is large and points anywhere.

use coilc::ilc::{ConstraintBox, StopRule, TrialRecord};
use coilc::models::planar_2r;
use coilc::sim::{ComputedTorque, SimConfig, Simulator};
use coilc::trajectory::Waypoints;
use coilc::{Signal, TimeGrid};
use proptest::prelude::*;

#[derive(Debug, Clone)]
struct Case {
    lo: [f64; 2],
    hi: [f64; 2],
    waypoints: Vec<Vec<f64>>,
    mass_scale: [f64; 2],
    u: [f64; 2],
    eps: f64,
}

fn case() -> impl Strategy<Value = Case> {
    (
        prop::array::uniform2(-2.0..-0.5f64),
        prop::array::uniform2(0.5..2.0f64),
        prop::collection::vec(prop::array::uniform2(0.0..1.0f64), 3),
        prop::array::uniform2(0.5..1.5f64),
        prop::array::uniform2(-8.0..8.0f64),
        0.05..0.3f64,
    )
        .prop_map(|(lo, hi, w, mass_scale, u, eps)| {
            // Waypoints anywhere in the box shrunk by ε (eq. 11's margin).
            let waypoints = w
                .iter()
                .map(|p| {
                    (0..2)
                        .map(|j| lo[j] + eps + p[j] * (hi[j] - lo[j] - 2.0 * eps))
                        .collect()
                })
                .collect();
            Case {
                lo,
                hi,
                waypoints,
                mass_scale,
                u,
                eps,
            }
        })
}

fn simulate(c: &Case, rule: &StopRule) -> TrialRecord {
    let truth = planar_2r(0.6, 0.5, 2.0, 1.0);
    let estimate = planar_2r(0.6, 0.5, 2.0 * c.mass_scale[0], 1.0 * c.mass_scale[1]);
    let grid = TimeGrid::new(1e-3, 600).unwrap();
    let reference = Waypoints {
        times: vec![0.0, 0.3, 0.6],
        positions: c.waypoints.clone(),
    }
    .sample(grid)
    .unwrap();
    let ctl = ComputedTorque::from_bandwidth(&[6.0, 6.0], &[0.7, 0.7]).unwrap();
    let mut sim = Simulator::new(truth, estimate, ctl, SimConfig::default()).unwrap();
    let u = Signal::from_fn(grid.intervals(), 2, |_, r| r.copy_from_slice(&c.u));
    let mut rec = TrialRecord::new(grid, 2).unwrap();
    sim.run_trial(0, &reference, &u, rule, &mut rec).unwrap();
    rec
}

fn inside(rec: &TrialRecord, b: &ConstraintBox) -> bool {
    (0..rec.len())
        .all(|k| (0..2).all(|j| (b.q_min()[j]..=b.q_max()[j]).contains(&rec.q().get(k, j))))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn stopped_trials_stay_inside_and_coilc_runs_at_least_as_long(c in case()) {
        let bounds = ConstraintBox::positions(c.lo.to_vec(), c.hi.to_vec()).unwrap();
        let bea = simulate(&c, &StopRule::ErrorBound { eps: c.eps });
        let coilc = simulate(&c, &StopRule::OutputConstraint { bounds: bounds.clone(), workspace: coilc::ilc::Workspace::none() });
        prop_assert!(inside(&bea, &bounds), "BEA left the box");
        prop_assert!(inside(&coilc, &bounds), "COILC left the box");
        prop_assert!(coilc.stop_time() >= bea.stop_time(),
            "COILC stopped at {} s before BEA at {} s", coilc.stop_time(), bea.stop_time());
        // The unconstrained run really does leave the box in some cases;
        // the check is that the stop rules, not luck, keep the others in.
        let free = simulate(&c, &StopRule::Never);
        if !inside(&free, &bounds) {
            prop_assert!(!coilc.reason().is_completed());
        }
    }
}

#[test]
fn the_random_cases_do_reach_the_limits() {
    // Guard against a generator too gentle to test anything: with this
    // fixed strong case the free arm leaves the box and COILC stops on it.
    let c = Case {
        lo: [-1.0, -1.0],
        hi: [1.0, 1.0],
        waypoints: vec![vec![0.0, 0.0], vec![0.8, 0.8], vec![0.0, 0.0]],
        mass_scale: [0.6, 0.6],
        u: [8.0, 8.0],
        eps: 0.1,
    };
    let bounds = ConstraintBox::positions(c.lo.to_vec(), c.hi.to_vec()).unwrap();
    let free = simulate(&c, &StopRule::Never);
    assert!(!inside(&free, &bounds));
    let coilc = simulate(
        &c,
        &StopRule::OutputConstraint {
            bounds,
            workspace: coilc::ilc::Workspace::none(),
        },
    );
    assert!(
        coilc.reason().joint().is_some(),
        "stopped for {}",
        coilc.reason()
    );
}
