//! Stop times are located inside a sample step to ≤ 1e-9 s (docs/discrete-time.md).
//!
//! A single prismatic joint of mass `m` without gravity or friction, no
//! feedback (`K_p = K_d = 0`, zero desired motion, so the computed torque is
//! zero) and a constant feedforward force `F`: `q(t) = q₀ + F t² / (2m)`.
//! RK4 integrates a quadratic exactly, so the simulated crossing of a bound
//! `Y` happens at `t* = √(2m(Y − q₀)/F)` up to rounding — the closed form
//! the located stop time is compared with. The same for BEA's tube
//! `|q − q_d| = ε`. The crossing is placed between samples on purpose.

mod common;

use coilc::ilc::{ConstraintBox, StopReason, StopRule, TrialRecord};
use coilc::sim::{ComputedTorque, SimConfig, Simulator};
use coilc::{Reference, Signal, TimeGrid};

fn run(rule: &StopRule, force: f64, mass: f64, substeps: usize) -> TrialRecord {
    let model = common::slider(mass, None);
    let grid = TimeGrid::new(1e-3, 1000).unwrap();
    let zeros = || Signal::zeros(grid.samples(), 1);
    let reference = Reference::new(grid, zeros(), zeros(), zeros()).unwrap();
    let config = SimConfig {
        substeps,
        ..SimConfig::default()
    };
    let ctl = ComputedTorque {
        kp: vec![0.0],
        kd: vec![0.0],
    };
    let mut sim = Simulator::new(model.clone(), model, ctl, config).unwrap();
    let u = Signal::from_fn(grid.intervals(), 1, |_, r| r[0] = force);
    let mut rec = TrialRecord::new(grid, 1).unwrap();
    sim.run_trial(0, &reference, &u, rule, &mut rec).unwrap();
    rec
}

#[test]
fn constraint_crossing_matches_closed_form() {
    let (m, f, y): (f64, f64, f64) = (2.0, 3.0, 0.3337);
    let t_star = (2.0 * m * y / f).sqrt();
    // t* = 0.667066… s, between samples 667 and 668.
    assert!((t_star * 1e3).fract() > 0.01);
    for substeps in [1, 3] {
        let bounds = ConstraintBox::positions(vec![-1.0], vec![y]).unwrap();
        let rec = run(
            &StopRule::OutputConstraint {
                bounds,
                workspace: coilc::ilc::Workspace::none(),
            },
            f,
            m,
            substeps,
        );
        assert_eq!(rec.reason(), StopReason::PositionMax(0));
        assert!(
            (rec.stop_time() - t_star).abs() <= 1e-9,
            "S = {} vs t* = {t_star}",
            rec.stop_time()
        );
        // The last row is the stop row, on the allowed side and on the bound.
        let last = rec.len() - 1;
        assert_eq!(rec.t()[last], rec.stop_time());
        let q = rec.q().get(last, 0);
        assert!(q <= y && y - q < 1e-8, "q = {q}");
        // Every earlier row is a grid sample before the stop.
        assert_eq!(rec.grid_rows(), 668);
        assert!(rec.t()[rec.grid_rows() - 1] <= rec.stop_time());
    }
}

#[test]
fn error_tube_crossing_matches_closed_form() {
    let (m, f, eps): (f64, f64, f64) = (0.5, -1.7, 0.1);
    let t_star = (2.0 * m * eps / f.abs()).sqrt();
    let rec = run(&StopRule::ErrorBound { eps }, f, m, 1);
    assert_eq!(rec.reason(), StopReason::ErrorBound);
    assert!((rec.stop_time() - t_star).abs() <= 1e-9);
    let last = rec.len() - 1;
    let e = rec.e().get(last, 0).abs();
    assert!(e <= eps && eps - e < 1e-8, "|e| = {e}");
}

#[test]
fn no_crossing_runs_to_the_end() {
    let bounds = ConstraintBox::positions(vec![-1.0], vec![10.0]).unwrap();
    let rec = run(
        &StopRule::OutputConstraint {
            bounds,
            workspace: coilc::ilc::Workspace::none(),
        },
        3.0,
        2.0,
        1,
    );
    assert_eq!(rec.reason(), StopReason::Completed);
    assert_eq!(rec.len(), 1001);
    assert_eq!(rec.stop_time(), 1.0);
    // q(1) = F/(2m) exactly (RK4 is exact for quadratics).
    assert!((rec.q().get(1000, 0) - 0.75).abs() < 1e-12);
}
