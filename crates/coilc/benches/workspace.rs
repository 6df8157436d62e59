//! The per-sample cost of workspace constraints on the robot side:
//! `coilc::robot::Session::check` (COILC, predictive stop on — the
//! default: the rule's margin now and one step ahead, so forward
//! kinematics of the constrained points twice) with the joint box only,
//! with 1 and with 3 workspace constraints, on two 6-joint arms:
//!
//! - the paper's PUMA 560 (`coilc::models::puma560`, Table 1's box, the
//!   paper trajectory), constraints on `tip`;
//! - the UR5 (`crates/coilc/tests/fixtures/ur5.urdf`, its URDF limits, a
//!   sinusoid about a bent pose), constraints on `tool0`.
//!
//! One constraint is a table (a half-space) under the tool; three add a
//! half-space on the elbow (link 3) and a keep-out box around a fixture.
//! They are placed where the arm never goes, so every check runs the
//! whole evaluation and continues (the cost of a constraint does not
//! depend on its clearance). The check is repeated at one sample (a
//! continuing check may be repeated) over states cycling through the
//! trajectory, so the kinematics see varying joint angles.
//!
//! Run: `cargo bench -p coilc --bench workspace`.

use std::hint::black_box;
use std::time::Duration;

use coilc::ilc::{
    ConstraintBox, Halfspace, Keep, LearningLaw, LearningSignal, Region, StopRule, Verdict,
    Workspace, WorkspaceConstraint,
};
use coilc::paper::PaperExperiment;
use coilc::robot::Session;
use coilc::{Model, Reference, Signal, TimeGrid};
use criterion::{criterion_group, criterion_main, Criterion};

/// `n` constraints (0, 1 or 3) on `tool` (and on `link3`), out of reach.
fn constraints(n: usize, tool: &str) -> Vec<WorkspaceConstraint> {
    let below = |name: &str, frame: &str, point: [f64; 3]| {
        WorkspaceConstraint::new(
            name,
            frame,
            point,
            Region::Halfspaces(vec![Halfspace::new([0.0, 0.0, -1.0], 50.0).unwrap()]),
        )
        .unwrap()
    };
    let all = vec![
        below("table", tool, [0.0, 0.0, 0.05]),
        below("elbow", "link3", [0.0; 3]),
        WorkspaceConstraint::new(
            "fixture",
            tool,
            [0.0; 3],
            Region::Box {
                min: [20.0, 20.0, 20.0],
                max: [21.0, 21.0, 21.0],
                keep: Keep::Outside,
            },
        )
        .unwrap(),
    ];
    all.into_iter().take(n).collect()
}

/// A session on `reference` with COILC on `bounds` plus `n` workspace
/// constraints resolved on `model`, sample 0 pushed, ready to check
/// sample 1.
fn session(
    model: &Model,
    reference: &Reference,
    bounds: &ConstraintBox,
    n: usize,
    tool: &str,
) -> Session {
    let workspace = Workspace::new(model, constraints(n, tool)).unwrap();
    let rule = StopRule::OutputConstraint {
        bounds: bounds.clone(),
        workspace,
    };
    let mut s = Session::new(reference.clone()).unwrap();
    s.set_rule(rule).unwrap();
    s.set_law(
        LearningLaw::new(LearningSignal::D { gd: vec![1.0; 6] }),
        None,
    )
    .unwrap();
    s.begin_trial().unwrap();
    let (q, qd) = (reference.q().sample(0), reference.qd().sample(0));
    assert_eq!(s.check(0, q, qd).unwrap(), Verdict::Continue);
    s.push(0, q, qd, None, &[0.0; 6]).unwrap();
    s
}

fn bench_arm(
    c: &mut Criterion,
    arm: &str,
    tool: &str,
    model: &Model,
    reference: &Reference,
    bounds: &ConstraintBox,
) {
    let mut g = c.benchmark_group(format!("session_check/{arm}"));
    g.warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    let states: Vec<(Vec<f64>, Vec<f64>)> = (0..reference.grid().samples())
        .step_by(7)
        .map(|k| {
            (
                reference.q().sample(k).to_vec(),
                reference.qd().sample(k).to_vec(),
            )
        })
        .collect();
    for n in [0, 1, 3] {
        let mut s = session(model, reference, bounds, n, tool);
        let name = match n {
            0 => "joint_box_only".to_string(),
            1 => format!("box_and_1_workspace@{tool}"),
            _ => format!("box_and_3_workspace@{tool}"),
        };
        let mut i = 0;
        g.bench_function(name, |b| {
            b.iter(|| {
                i = (i + 1) % states.len();
                let (q, qd) = &states[i];
                let v = s.check(1, black_box(q), black_box(qd)).unwrap();
                debug_assert_eq!(v, Verdict::Continue);
                black_box(v)
            })
        });
        // Every state continued: the timings are of full evaluations.
        for (q, qd) in &states {
            assert_eq!(s.check(1, q, qd).unwrap(), Verdict::Continue);
        }
    }
    g.finish();
}

fn workspace_check(c: &mut Criterion) {
    // The paper's arm, box and trajectory.
    let exp = PaperExperiment::default();
    let reference = exp.reference().unwrap();
    let bounds = exp.bounds().unwrap();
    bench_arm(
        c,
        "puma560",
        "tip",
        &coilc::models::puma560(),
        &reference,
        &bounds,
    );

    // The UR5: a sinusoid of ±0.4 rad about a bent pose, 2 s at 1 kHz,
    // inside its URDF position limits.
    let ur5 = coilc::urdf::load_str(
        include_str!("../tests/fixtures/ur5.urdf"),
        "ur5.urdf",
        &coilc::urdf::UrdfOptions::default(),
    )
    .unwrap();
    let (h, n) = (1e-3, 2000);
    let pose = [0.0, -1.2, 1.5, -1.8, -1.57, 0.0];
    let w = |j: usize| 1.0 + 0.3 * j as f64;
    let q = Signal::from_fn(n + 1, 6, |k, r| {
        for j in 0..6 {
            r[j] = pose[j] + 0.4 * (w(j) * k as f64 * h).sin();
        }
    });
    let qd = Signal::from_fn(n + 1, 6, |k, r| {
        for j in 0..6 {
            r[j] = 0.4 * w(j) * (w(j) * k as f64 * h).cos();
        }
    });
    let qdd = Signal::from_fn(n + 1, 6, |k, r| {
        for j in 0..6 {
            r[j] = -0.4 * w(j) * w(j) * (w(j) * k as f64 * h).sin();
        }
    });
    let reference = Reference::new(TimeGrid::new(h, n).unwrap(), q, qd, qdd).unwrap();
    let (lo, hi): (Vec<f64>, Vec<f64>) = ur5
        .links()
        .iter()
        .map(|l| l.limits.position.unwrap())
        .unzip();
    let bounds = ConstraintBox::positions(lo, hi).unwrap();
    bench_arm(c, "ur5", "tool0", &ur5, &reference, &bounds);
}

criterion_group!(benches, workspace_check);
criterion_main!(benches);
