//! The braking-safe stop rule keeps the arm in the box: from any state at
//! which the rule fires (some joint exactly at braking distance plus the
//! margin from a bound, the others inside their braking distance, every
//! speed within the velocity bounds), the arm braked by the simulator's
//! braking controller comes to rest without leaving the box — over random
//! small DH arms and the PUMA 560 with the paper's Table 1 limits and
//! payload. The controller's model is the simulated arm here (the
//! guarantee of `deceleration_bound` is for the model it is given), so the
//! braking torque must also never saturate.

mod common;

use coilc::ilc::{deceleration_bound, ConstraintBox, StopRule};
use coilc::paper::PaperExperiment;
use coilc::sim::{ComputedTorque, SimConfig, Simulator};
use coilc::{DhConvention, DhRow, JointLimits, LinkSpec, Model, ModelBuilder};
use common::Rng;

const H: f64 = 1e-3;
const MARGIN: f64 = 1e-3;

/// A random arm of 2–4 revolute links with DH rows, masses and inertias
/// drawn at random, torque limits of 60–200 N·m and velocity limits of
/// 1–3 rad/s.
fn random_arm(rng: &mut Rng) -> Model {
    let n = 2 + (rng.next_u64() % 3) as usize;
    let mut b = ModelBuilder::new("random-brake", DhConvention::Standard);
    for i in 0..n {
        let dh = DhRow {
            a: rng.uniform(0.05, 0.5),
            alpha: rng.uniform(-1.6, 1.6),
            d: rng.uniform(-0.2, 0.2),
            ..DhRow::default()
        };
        let m = rng.uniform(0.3, 4.0);
        let com = [
            rng.uniform(-0.2, 0.0),
            rng.uniform(-0.05, 0.05),
            rng.uniform(-0.05, 0.05),
        ];
        let inertia = rng.inertia(m);
        b = b.link(
            LinkSpec::revolute(format!("l{i}"), dh)
                .with_inertial(m, com, inertia)
                .with_limits(JointLimits {
                    position: None,
                    velocity: Some(rng.uniform(1.0, 3.0)),
                    torque: Some(rng.uniform(60.0, 200.0)),
                }),
        );
    }
    b.build().unwrap()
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
fn firing_state(rng: &mut Rng, bounds: &ConstraintBox, a: &[f64]) -> (Vec<f64>, Vec<f64>) {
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
            let mut d = v * v / (2.0 * a[j]) + MARGIN;
            if d > 0.9 * room {
                d = 0.9 * room;
                v = (2.0 * a[j] * (d - MARGIN)).sqrt();
            }
            q[j] = if up { hi - d } else { lo + d };
            qd[j] = if up { v } else { -v };
        } else {
            q[j] = lo + room * rng.uniform(0.1, 0.9);
            let d = if up { hi - q[j] } else { q[j] - lo };
            let v = ((2.0 * a[j] * (d - MARGIN)).max(0.0)).sqrt().min(vmax[j]) * rng.unit();
            qd[j] = if up { v } else { -v };
        }
    }
    (q, qd)
}

fn check_brakes_inside(model: &Model, bounds: &ConstraintBox, rng: &mut Rng, states: usize) {
    let a = deceleration_bound(model, bounds).unwrap();
    let rule = StopRule::braking_for(model, bounds, MARGIN, None).unwrap();
    let n = model.dof();
    let ctl = ComputedTorque {
        kp: vec![0.0; n],
        kd: vec![0.0; n],
    };
    let mut sim = Simulator::new(model.clone(), model.clone(), ctl, SimConfig::default()).unwrap();
    for _ in 0..states {
        let (q, qd) = firing_state(rng, bounds, &a);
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
            model.name(),
            sim.state().1
        );
        assert!(
            out.min_bound_distance >= 0.0,
            "{}: left the box by {} rad on joint {} (q {q:?}, qd {qd:?}, a {a:?})",
            model.name(),
            -out.min_bound_distance,
            out.min_bound_joint + 1
        );
        assert_eq!(
            out.saturated_steps,
            0,
            "{}: the braking torque saturated",
            model.name()
        );
        let (qf, vf) = sim.state();
        for j in 0..n {
            assert!(qf[j] >= bounds.q_min()[j] && qf[j] <= bounds.q_max()[j]);
            assert!(vf[j].abs() < coilc::sim::REST_SPEED);
        }
    }
}

#[test]
fn braked_random_arms_come_to_rest_inside_the_box() {
    let mut rng = Rng::new(88);
    let mut tested = 0;
    while tested < 12 {
        let model = random_arm(&mut rng);
        let bounds = random_box(&mut rng, &model);
        // Arms whose torque barely holds them brake for minutes; the
        // property is the same, the simulation just takes too long.
        match deceleration_bound(&model, &bounds) {
            Ok(a) if a.iter().all(|a| *a >= 0.5) => {}
            _ => continue,
        }
        check_brakes_inside(&model, &bounds, &mut rng, 25);
        tested += 1;
    }
}

#[test]
fn braked_puma560_comes_to_rest_inside_the_box() {
    let exp = PaperExperiment::default();
    let model = exp.truth().unwrap();
    let bounds = exp.table.full_box().unwrap();
    let mut rng = Rng::new(560);
    check_brakes_inside(&model, &bounds, &mut rng, 200);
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
    let e = deceleration_bound(&model, &exp.table.full_box().unwrap()).unwrap_err();
    assert!(e.to_string().contains("joint 1"), "{e}");
    // An override is taken as given (validated).
    let b = exp.table.full_box().unwrap();
    let r = StopRule::braking_for(&model, &b, 0.01, Some(vec![5.0; 6])).unwrap();
    assert!(matches!(r, StopRule::Braking { ref a_max, .. } if a_max == &vec![5.0; 6]));
    assert!(StopRule::braking_for(&model, &b, 0.01, Some(vec![0.0; 6])).is_err());
    assert!(StopRule::braking_for(&model, &b, -1.0, Some(vec![5.0; 6])).is_err());
}
