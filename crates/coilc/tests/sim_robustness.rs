//! The robustness terms of the simulator (paper assumption B): a bounded
//! joint-torque disturbance enters the dynamics exactly as
//! `A·sin(2πft + φ_l)` at every RK4 stage (checked against the closed-form
//! motion of a free slider), is reproducible for a seed and differs between
//! trials; a configured initial-state error is applied every trial.

use coilc::ilc::{StopRule, TrialRecord};
use coilc::sim::{ComputedTorque, Disturbance, SimConfig, Simulator};
use coilc::{DhConvention, DhRow, LinkSpec, ModelBuilder, Reference, Signal, TimeGrid};

fn slider_sim(config: SimConfig) -> (Simulator, Reference) {
    let m = ModelBuilder::new("slider", DhConvention::Standard)
        .gravity([0.0; 3])
        .link(LinkSpec::prismatic("s", DhRow::default()).with_inertial(
            2.0,
            [0.0; 3],
            [[0.0; 3]; 3],
        ))
        .build()
        .unwrap();
    let grid = TimeGrid::new(1e-3, 500).unwrap();
    let z = || Signal::zeros(grid.samples(), 1);
    let r = Reference::new(grid, z(), z(), z()).unwrap();
    let ctl = ComputedTorque {
        kp: vec![0.0],
        kd: vec![0.0],
    };
    (Simulator::new(m.clone(), m, ctl, config).unwrap(), r)
}

fn disturbed(seed: u64) -> SimConfig {
    SimConfig {
        disturbance: Disturbance::Sinusoid {
            amplitude: vec![3.0],
            frequency_hz: 2.0,
            seed,
        },
        ..SimConfig::default()
    }
}

fn run(sim: &mut Simulator, r: &Reference, trial: usize) -> TrialRecord {
    let mut rec = TrialRecord::new(r.grid(), 1).unwrap();
    let u = Signal::zeros(r.grid().intervals(), 1);
    sim.run_trial(trial, r, &u, &StopRule::Never, &mut rec)
        .unwrap();
    rec
}

#[test]
fn disturbance_matches_the_closed_form_motion() {
    let (mut sim, r) = slider_sim(disturbed(7));
    let rec = run(&mut sim, &r, 3);
    // m q̈ = A sin(ωt + φ), q(0) = q̇(0) = 0:
    // q(t) = −A/(mω²)·(sin(ωt + φ) − sin φ − ωt cos φ). Recover φ from q̈(0⁺).
    let (a, m, w) = (3.0, 2.0, 2.0 * std::f64::consts::PI * 2.0);
    let s0 = rec.qdd().get(0, 0) * m / a;
    // Two candidate phases share sin φ; the motion picks the right one.
    let candidates = [s0.asin(), std::f64::consts::PI - s0.asin()];
    let exact =
        |phi: f64, t: f64| -a / (m * w * w) * ((w * t + phi).sin() - phi.sin() - w * t * phi.cos());
    let err = |phi: f64| {
        (0..rec.len())
            .map(|k| (rec.q().get(k, 0) - exact(phi, rec.t()[k])).abs())
            .fold(0.0, f64::max)
    };
    let best = candidates
        .iter()
        .map(|&p| err(p))
        .fold(f64::INFINITY, f64::min);
    assert!(best < 1e-10, "max deviation from the closed form {best:e}");
    // And the disturbance really acted (the slider moved).
    assert!(rec.q().get(500, 0).abs() > 1e-3);
}

#[test]
fn disturbance_is_reproducible_and_varies_between_trials() {
    let (mut a, r) = slider_sim(disturbed(11));
    let (mut b, _) = slider_sim(disturbed(11));
    let ra = run(&mut a, &r, 2);
    let rb = run(&mut b, &r, 2);
    assert_eq!(ra.q().as_slice()[..ra.len()], rb.q().as_slice()[..rb.len()]);
    let rc = run(&mut a, &r, 3);
    assert_ne!(ra.q().get(400, 0), rc.q().get(400, 0));
    // Bounded by A: |q̈| ≤ A/m everywhere.
    assert!((0..ra.len()).all(|k| ra.qdd().get(k, 0).abs() <= 3.0 / 2.0 + 1e-12));
}

#[test]
fn initial_state_error_is_applied_every_trial() {
    let config = SimConfig {
        initial_error: Some((vec![0.01], vec![-0.2])),
        ..SimConfig::default()
    };
    let (mut sim, r) = slider_sim(config);
    for trial in 0..2 {
        let rec = run(&mut sim, &r, trial);
        assert_eq!((rec.q().get(0, 0), rec.qd().get(0, 0)), (0.01, -0.2));
        // Free motion with q̇(0) = −0.2: q(t) = 0.01 − 0.2 t.
        assert!((rec.q().get(500, 0) - (0.01 - 0.2 * 0.5)).abs() < 1e-12);
    }
}
