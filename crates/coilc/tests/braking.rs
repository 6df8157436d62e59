//! The braking-safe stop rule keeps the arm in the box on what the
//! controller knows: the deceleration bound comes from the controller's
//! model (the estimate) and a stated uncertainty about it (payload mass and
//! position ranges, per-link scales), and from any state at which the rule
//! fires (some joint exactly at braking distance plus the margin from a
//! bound, the others inside their braking distance, every speed within the
//! velocity bounds) an arm drawn from that uncertainty, braked by the
//! simulator's braking controller running on the *estimate*, comes to rest
//! without leaving the box — over random small DH arms and the PUMA 560
//! with the paper's Table 1 limits; and on the paper experiment's PUMA 560
//! under random payloads the controller does not know (a held-out check:
//! the payloads are drawn independently of the bound, which only sees the
//! stated range).

mod common;

use coilc::ilc::{deceleration_bound, ConstraintBox, ModelUncertainty, StopRule};
use coilc::paper::{PaperExperiment, BRAKING_MARGIN};
use coilc::sim::{ComputedTorque, SimConfig, Simulator};
use coilc::{JointLimits, Model};
use common::Rng;

const H: f64 = 1e-3;
/// A random arm of 2–4 revolute links ([`common::random_limited_arm`]).
fn random_arm(rng: &mut Rng) -> Model {
    common::random_limited_arm(rng, "random-brake", 4, false)
}

fn random_box(rng: &mut Rng, model: &Model) -> ConstraintBox {
    let n = model.dof();
    let v: Vec<f64> = model.velocity_limits().iter().map(|v| v.unwrap()).collect();
    ConstraintBox::new(
        rng.vec(n, -2.0, -0.5),
        rng.vec(n, 0.5, 2.0),
        Some(v.iter().map(|x| -x).collect()),
        Some(v),
    )
    .unwrap()
}

/// A state at which the braking rule fires: joint `f` at its braking
/// distance (plus the margin) from one bound, moving toward it; every other
/// joint moving toward a random bound at most as fast as its braking
/// distance allows.
fn firing_state(
    rng: &mut Rng,
    bounds: &ConstraintBox,
    a: &[f64],
    margin: f64,
) -> (Vec<f64>, Vec<f64>) {
    let n = bounds.dof();
    let f = (rng.next_u64() % n as u64) as usize;
    let (mut q, mut qd) = (vec![0.0; n], vec![0.0; n]);
    let vmax = bounds.qd_max().unwrap();
    for j in 0..n {
        let (lo, hi) = (bounds.q_min()[j], bounds.q_max()[j]);
        let up = rng.unit() < 0.5;
        let room = hi - lo;
        if j == f {
            // Speed first, then the position at exactly that braking distance.
            let mut v = rng.uniform(0.2, 1.0) * vmax[j];
            let mut d = v * v / (2.0 * a[j]) + margin;
            if d > 0.9 * room {
                d = 0.9 * room;
                v = (2.0 * a[j] * (d - margin)).sqrt();
            }
            q[j] = if up { hi - d } else { lo + d };
            qd[j] = if up { v } else { -v };
        } else {
            q[j] = lo + room * rng.uniform(0.1, 0.9);
            let d = if up { hi - q[j] } else { q[j] - lo };
            let v = ((2.0 * a[j] * (d - margin)).max(0.0)).sqrt().min(vmax[j]) * rng.unit();
            qd[j] = if up { v } else { -v };
        }
    }
    (q, qd)
}

/// The true arm: `estimate` with link `i`'s inertial parameters scaled by
/// `scales[i]` and a point payload of `mass` kg at `position` (last link
/// frame, m); the estimate's torque and velocity limits.
fn true_arm(estimate: &Model, scales: &[f64], mass: f64, position: [f64; 3]) -> Model {
    let mut b = estimate.to_builder();
    for (i, s) in scales.iter().enumerate() {
        let l = b.link_mut(i).unwrap();
        l.mass *= s;
        for row in &mut l.inertia {
            for v in row {
                *v *= s;
            }
        }
    }
    b.build().unwrap().with_payload(mass, position).unwrap()
}

/// Draws an arm from `u` around `estimate` (uniform in every range).
fn draw_arm(rng: &mut Rng, estimate: &Model, u: &ModelUncertainty) -> Model {
    let n = estimate.dof();
    let scales: Vec<f64> = (0..n)
        .map(|i| {
            let [lo, hi] = match u.link_mass_scale().len() {
                0 => [1.0, 1.0],
                1 => u.link_mass_scale()[0],
                _ => u.link_mass_scale()[i],
            };
            rng.uniform(lo, hi)
        })
        .collect();
    let [m0, m1] = u.payload_mass_kg();
    let mass = rng.uniform(m0, m1);
    let [p0, p1] = u.payload_position_m();
    let position = [0, 1, 2].map(|a| rng.uniform(p0[a], p1[a]));
    assert!(u.contains(mass, position, &scales));
    true_arm(estimate, &scales, mass, position)
}

/// Brakes arms drawn from `u` (each braked by a controller on `estimate`)
/// from `states` firing states of the rule bounded on `(estimate, u)`;
/// returns the closest approach to a bound (rad) over all of them.
fn check_brakes_inside(
    estimate: &Model,
    u: &ModelUncertainty,
    bounds: &ConstraintBox,
    margin: f64,
    rng: &mut Rng,
    states: usize,
) -> f64 {
    let a = deceleration_bound(estimate, u, bounds).unwrap();
    let rule = StopRule::braking_for(estimate, u, bounds, margin, None).unwrap();
    let n = estimate.dof();
    let ctl = ComputedTorque {
        kp: vec![0.0; n],
        kd: vec![0.0; n],
    };
    let mut closest = f64::INFINITY;
    for _ in 0..states {
        let truth = draw_arm(rng, estimate, u);
        let mut sim =
            Simulator::new(truth, estimate.clone(), ctl.clone(), SimConfig::default()).unwrap();
        let (q, qd) = firing_state(rng, bounds, &a, margin);
        let (m, _) = rule.margin(&q, &q, &qd);
        assert!(
            m <= 1e-9 && m > -1e-6,
            "the rule fires at this state: margin {m}"
        );
        // Each joint stops within |v|/a plus a step.
        let t_stop = (0..n).map(|j| qd[j].abs() / a[j]).fold(0.0, f64::max);
        let out = sim.brake(&q, &qd, &a, bounds, H, t_stop + 1.0).unwrap();
        assert!(
            out.at_rest,
            "{}: not at rest: {out:?} v {:?} a {a:?}",
            estimate.name(),
            sim.state().1
        );
        assert!(
            out.min_bound_distance >= 0.0,
            "{}: left the box by {} rad on joint {} (q {q:?}, qd {qd:?}, a {a:?}): {out:?}",
            estimate.name(),
            -out.min_bound_distance,
            out.min_bound_joint + 1
        );
        let (qf, vf) = sim.state();
        for j in 0..n {
            assert!(qf[j] >= bounds.q_min()[j] && qf[j] <= bounds.q_max()[j]);
            assert!(vf[j].abs() < coilc::sim::REST_SPEED);
        }
        closest = closest.min(out.min_bound_distance);
    }
    eprintln!(
        "{}: a_max {a:.3?} rad/s², closest approach {closest:.5} rad",
        estimate.name()
    );
    closest
}

/// A random uncertainty for an arm of `n` links: a payload of up to
/// 0.3–1.5 kg in a small box at the last link, and (every other arm) link
/// scales of ±5–15 %.
fn random_uncertainty(rng: &mut Rng, n: usize) -> ModelUncertainty {
    let m1 = rng.uniform(0.3, 1.5);
    let c = [
        rng.uniform(-0.05, 0.05),
        rng.uniform(-0.05, 0.05),
        rng.uniform(0.0, 0.1),
    ];
    let w = rng.uniform(0.0, 0.05);
    let scales = if rng.unit() < 0.5 {
        Vec::new()
    } else {
        (0..n)
            .map(|_| {
                let r = rng.uniform(0.05, 0.15);
                [1.0 - r, 1.0 + r]
            })
            .collect()
    };
    ModelUncertainty::new([0.0, m1], [c.map(|x| x - w), c.map(|x| x + w)], scales).unwrap()
}

#[test]
fn braked_random_arms_come_to_rest_inside_the_box_on_the_estimate() {
    let mut rng = Rng::new(88);
    let mut tested = 0;
    while tested < 12 {
        let estimate = random_arm(&mut rng);
        let bounds = random_box(&mut rng, &estimate);
        let u = random_uncertainty(&mut rng, estimate.dof());
        // Arms whose torque barely holds them brake for minutes; the
        // property is the same, the simulation just takes too long.
        match deceleration_bound(&estimate, &u, &bounds) {
            Ok(a) if a.iter().all(|a| *a >= 0.5) => {}
            _ => continue,
        }
        check_brakes_inside(&estimate, &u, &bounds, BRAKING_MARGIN, &mut rng, 25);
        tested += 1;
    }
}

#[test]
fn with_an_exact_model_the_arm_stops_within_a_millimetre_margin() {
    // No uncertainty and the estimate is the arm: the bound's own case, no
    // observer lag to cover, so a 1 mrad margin suffices.
    let mut rng = Rng::new(7);
    let mut tested = 0;
    while tested < 6 {
        let model = random_arm(&mut rng);
        let bounds = random_box(&mut rng, &model);
        let u = ModelUncertainty::none();
        match deceleration_bound(&model, &u, &bounds) {
            Ok(a) if a.iter().all(|a| *a >= 0.5) => {}
            _ => continue,
        }
        check_brakes_inside(&model, &u, &bounds, 1e-3, &mut rng, 25);
        tested += 1;
    }
}

/// The controller's model of the paper experiment: the estimate with Table
/// 1's torque and velocity limits.
fn paper_known(exp: &PaperExperiment) -> Model {
    exp.controller_model().unwrap()
}

#[test]
fn braked_puma560_comes_to_rest_inside_the_box_on_the_estimate() {
    let exp = PaperExperiment::default();
    let bounds = exp.table.full_box().unwrap();
    let mut rng = Rng::new(560);
    for u in [exp.uncertainty.clone(), six_kg()] {
        check_brakes_inside(
            &paper_known(&exp),
            &u,
            &bounds,
            BRAKING_MARGIN,
            &mut rng,
            50,
        );
    }
    check_brakes_inside(
        &paper_known(&exp),
        &ModelUncertainty::new(
            [0.0, 2.0],
            coilc::paper::PAPER_PAYLOAD_POSITION_M,
            vec![[0.9, 1.1]],
        )
        .unwrap(),
        &bounds,
        BRAKING_MARGIN,
        &mut rng,
        100,
    );
}

/// The held-out check's stated uncertainty: 0–6 kg in the paper's position
/// box (wider than the paper experiment's own 0–3 kg).
fn six_kg() -> ModelUncertainty {
    ModelUncertainty::payload([0.0, 6.0], coilc::paper::PAPER_PAYLOAD_POSITION_M).unwrap()
}

/// Payloads the controller does not know, each braked from the braking
/// rule's first stop of a trial: `payloads` random payloads of 0–6 kg in
/// the paper's stated position box on the paper experiment's PUMA 560
/// (truth: the consensus set), the controller on its estimate (the AKB set,
/// no payload), the bound from the stated uncertainty 0–6 kg. Returns
/// (exits, closest approach to a bound in rad, stops braked).
fn held_out(payloads: usize, seed: u64) -> (usize, f64, usize) {
    let base = PaperExperiment {
        uncertainty: six_kg(),
        ..PaperExperiment::default()
    };
    let mut rng = Rng::new(seed);
    let (mut exits, mut closest, mut braked) = (0, f64::INFINITY, 0);
    let settings = base
        .settings(coilc::ilc::Method::CoilcBraking, false)
        .unwrap();
    let coilc::ilc::StopRule::Braking { a_max, .. } = settings.rule() else {
        panic!("not a braking rule")
    };
    let [p0, p1] = base.uncertainty.payload_position_m();
    let reference = base.reference().unwrap();
    for _ in 0..payloads {
        let exp = PaperExperiment {
            payload_kg: rng.uniform(0.0, 6.0),
            payload_offset: [0, 1, 2].map(|a| rng.uniform(p0[a], p1[a])),
            ..base.clone()
        };
        // The rule depends on what the controller knows only.
        assert_eq!(
            exp.settings(coilc::ilc::Method::CoilcBraking, false)
                .unwrap(),
            settings
        );
        let mut sim = exp.simulator().unwrap();
        let mut rec = coilc::ilc::TrialRecord::new(reference.grid(), 6).unwrap();
        sim.run_trial(0, &reference, &exp.u0().unwrap(), settings.rule(), &mut rec)
            .unwrap();
        if !matches!(rec.reason(), coilc::ilc::StopReason::Braking(_)) {
            continue;
        }
        braked += 1;
        let (q, qd) = (sim.state().0.to_vec(), sim.state().1.to_vec());
        let out = sim
            .brake(&q, &qd, a_max, settings.bounds(), exp.h, 5.0)
            .unwrap();
        assert!(out.at_rest, "{out:?}");
        if out.min_bound_distance < 0.0 {
            eprintln!("exit from a trial's stop: {out:?}");
            exits += 1;
        }
        closest = closest.min(out.min_bound_distance);
        // And from a random state where the rule fires, same arm.
        let (q, qd) = firing_state(&mut rng, settings.bounds(), a_max, BRAKING_MARGIN);
        let out = sim
            .brake(&q, &qd, a_max, settings.bounds(), exp.h, 5.0)
            .unwrap();
        assert!(out.at_rest, "{out:?}");
        if out.min_bound_distance < 0.0 {
            exits += 1;
        }
        closest = closest.min(out.min_bound_distance);
    }
    (exits, closest, braked)
}

#[test]
fn held_out_payloads_never_leave_the_box() {
    // CI runs 24 payloads; COILC_HELD_OUT=300 runs the full check.
    let n = std::env::var("COILC_HELD_OUT")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(24);
    let (exits, closest, braked) = held_out(n, 2026);
    eprintln!("held-out: {n} payloads, {braked} braking stops, {exits} exits, closest approach {closest:.5} rad");
    assert!(braked > 0, "the rule stopped some trial");
    assert_eq!(exits, 0, "closest approach {closest} rad");
}

#[test]
fn the_bound_is_refused_when_the_torque_cannot_hold_the_arm() {
    let exp = PaperExperiment::default();
    let weak: Vec<JointLimits> = exp
        .truth()
        .unwrap()
        .links()
        .iter()
        .map(|l| JointLimits {
            torque: Some(1.0),
            ..l.limits
        })
        .collect();
    let model = exp.truth().unwrap().with_limits(&weak).unwrap();
    let none = ModelUncertainty::none();
    let e = deceleration_bound(&model, &none, &exp.table.full_box().unwrap()).unwrap_err();
    assert!(e.to_string().contains("joint 1"), "{e}");
    // An override is taken as given (validated).
    let b = exp.table.full_box().unwrap();
    let r = StopRule::braking_for(&model, &none, &b, 0.01, Some(vec![5.0; 6])).unwrap();
    assert!(matches!(r, StopRule::Braking { ref a_max, .. } if a_max == &vec![5.0; 6]));
    assert!(StopRule::braking_for(&model, &none, &b, 0.01, Some(vec![0.0; 6])).is_err());
    assert!(StopRule::braking_for(&model, &none, &b, -1.0, Some(vec![5.0; 6])).is_err());
}
