//! The dynamics algorithms allocate nothing after `Data::new`: `rnea`,
//! `crba`, `aba`, `gravity`, `coriolis`, `nonlinear_effects`,
//! `forward_kinematics` and `joint_friction`, on the PUMA 560 models (with
//! the discontinuous and the smoothed Coulomb law) and on random arms with
//! prismatic joints in both DH conventions, and on two URDF arms (the UR5,
//! on the revolute fast path; an arm with prismatic and fixed joints, on
//! the general path) — and neither does their error
//! path for non-finite input (a real-time loop may meet a NaN). A counting
//! `#[global_allocator]` wraps `std::alloc::System` in this test binary
//! only. It counts allocations (`alloc`, `alloc_zeroed`, `realloc`) made on
//! a thread whose thread-local flag is set, into a thread-local counter, so
//! the harness's other threads (and the other tests, run in parallel)
//! cannot disturb a measurement. The counter is itself tested: a `Vec` made
//! inside a measured section must be counted.

// The one place in the workspace with unsafe code: a `GlobalAlloc` impl
// must be `unsafe`. Every method forwards to `System` with the caller's
// arguments unchanged, so `System`'s contract is the caller's contract.
#![allow(unsafe_code)]

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::hint::black_box;

use coilc::{models, CoulombLaw, Data, DhConvention, Model};
use common::{hand_arm_model, random_arm, random_nonzero, random_q, ur5, Rng};

thread_local! {
    // Const-initialised `Cell`s of `Copy` types: no lazy initialisation
    // and no destructor, so reading them inside the allocator cannot
    // allocate or recurse.
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

struct CountingAlloc;

fn note() {
    let on = COUNTING.try_with(|c| c.get()).unwrap_or(false);
    if on {
        let _ = COUNT.try_with(|c| c.set(c.get() + 1));
    }
}

unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: CountingAlloc = CountingAlloc;

/// Number of allocations `f` makes on this thread.
fn allocations(f: impl FnOnce()) -> u64 {
    COUNT.with(|c| c.set(0));
    COUNTING.with(|c| c.set(true));
    f();
    COUNTING.with(|c| c.set(false));
    COUNT.with(|c| c.get())
}

/// Calls per algorithm in a measured section.
const CALLS: usize = 500;

/// Inputs prepared before measuring (making them allocates).
struct Inputs {
    q: Vec<Vec<f64>>,
    qd: Vec<Vec<f64>>,
    x: Vec<Vec<f64>>,
}

fn inputs(model: &Model, seed: u64) -> Inputs {
    let mut rng = Rng::new(seed);
    let n = model.dof();
    Inputs {
        q: (0..CALLS).map(|_| random_q(&mut rng, model)).collect(),
        qd: (0..CALLS)
            .map(|_| random_nonzero(&mut rng, n, 1.5))
            .collect(),
        x: (0..CALLS).map(|_| rng.vec(n, -5.0, 5.0)).collect(),
    }
}

fn models_under_test() -> Vec<Model> {
    let mut rng = Rng::new(61);
    vec![
        models::puma560(),
        models::puma560()
            .with_coulomb_law(CoulombLaw::Tanh { v_s: 0.01 })
            .unwrap(),
        models::puma560_akb_mapped(),
        models::planar_2r(1.0, 0.8, 2.0, 1.0),
        random_arm(&mut rng, DhConvention::Standard),
        random_arm(&mut rng, DhConvention::Modified),
        // URDF arms: general joints on the fast path, and with prismatic
        // joints on the general path.
        ur5(),
        hand_arm_model(7, false).1,
    ]
}

#[test]
fn counter_sees_allocations() {
    // Without this the zero counts below could come from a dead counter.
    let n = allocations(|| {
        let v: Vec<f64> = black_box(vec![1.0; 16]);
        black_box(&v);
    });
    assert!(n >= 1, "a Vec made inside the section was not counted");
    let n = allocations(|| {
        let mut v: Vec<u8> = Vec::with_capacity(1);
        v.extend_from_slice(black_box(&[0u8; 64]));
        black_box(&v);
    });
    assert!(n >= 2, "alloc + realloc counted {n}");
    // Data::new allocates (it is the one place that may).
    let m = models::puma560();
    let n = allocations(|| {
        black_box(Data::new(&m));
    });
    assert!(n >= 1, "Data::new allocated nothing?");
}

/// Runs `f` over all inputs once to warm up, then counts over all inputs.
fn measure(
    what: &str,
    model: &Model,
    inp: &Inputs,
    d: &mut Data,
    mut f: impl FnMut(&mut Data, &[f64], &[f64], &[f64]),
) {
    f(d, &inp.q[0], &inp.qd[0], &inp.x[0]);
    let n = allocations(|| {
        for k in 0..CALLS {
            f(d, &inp.q[k], &inp.qd[k], &inp.x[k]);
        }
    });
    assert_eq!(
        n,
        0,
        "{}: {what} allocated {n} times in {CALLS} calls",
        model.name()
    );
}

#[test]
fn algorithms_do_not_allocate() {
    for model in models_under_test() {
        let inp = inputs(&model, 62);
        let mut d = Data::new(&model);
        let m = &model;
        measure("rnea", m, &inp, &mut d, |d, q, qd, x| {
            black_box(coilc::rnea(m, d, q, qd, x).unwrap());
        });
        measure("crba", m, &inp, &mut d, |d, q, _, _| {
            black_box(coilc::crba(m, d, q).unwrap());
        });
        measure("aba", m, &inp, &mut d, |d, q, qd, x| {
            black_box(coilc::aba(m, d, q, qd, x).unwrap());
        });
        measure("gravity", m, &inp, &mut d, |d, q, _, _| {
            black_box(coilc::gravity(m, d, q).unwrap());
        });
        measure("coriolis", m, &inp, &mut d, |d, q, qd, _| {
            black_box(coilc::coriolis(m, d, q, qd).unwrap());
        });
        measure("nonlinear_effects", m, &inp, &mut d, |d, q, qd, _| {
            black_box(coilc::nonlinear_effects(m, d, q, qd).unwrap());
        });
        measure("forward_kinematics", m, &inp, &mut d, |d, q, _, _| {
            black_box(coilc::forward_kinematics(m, d, q).unwrap());
            black_box(d.link_poses());
        });
        let mut out = vec![0.0; m.dof()];
        measure("joint_friction", m, &inp, &mut d, |_, _, qd, _| {
            coilc::joint_friction(m, qd, &mut out);
            black_box(&out);
        });
        println!(
            "{}: 0 allocations in {CALLS} calls of each algorithm",
            m.name()
        );
    }
}

#[test]
fn error_path_does_not_allocate() {
    let model = models::puma560();
    let mut d = Data::new(&model);
    let mut q = [0.1; 6];
    q[2] = f64::NAN;
    let z = [0.0; 6];
    let n = allocations(|| {
        for _ in 0..CALLS {
            black_box(coilc::rnea(&model, &mut d, &q, &z, &z).unwrap_err());
            black_box(coilc::aba(&model, &mut d, &z, &q, &z).unwrap_err());
            black_box(coilc::crba(&model, &mut d, &q[..5]).unwrap_err());
        }
    });
    assert_eq!(n, 0, "the error path allocated {n} times");
}

/// The per-sample loop of a whole trial (controller, RK4 steps, stop
/// rule, stop-time bisection, recording, a disturbance) and the learning
/// update between trials allocate nothing once the simulator, record,
/// workspace and input exist — for every stop rule (never, error bound,
/// output constraint with velocity bounds, braking) and every law variant
/// (D, PD, acceleration signals; constant and model weighting; Q-filter;
/// clamp), on the paper experiment; so do the braking controller and the
/// trial record's refusals of a bad row.
#[test]
fn trial_loop_and_update_allocate_nothing() {
    use coilc::ilc::{
        LawWorkspace, LearningLaw, LearningSignal, Method, QFilter, StopMonitor, StopRule,
        TrialRecord, Verdict, Weighting,
    };
    use coilc::paper::PaperExperiment;
    use coilc::sim::Disturbance;

    let mut exp = PaperExperiment::default();
    // A shorter trial keeps the test fast; the loop is the same.
    exp.waypoints.times = exp.waypoints.times.iter().map(|t| t * 0.25).collect();
    exp.sim.disturbance = Disturbance::Sinusoid {
        amplitude: vec![0.5; 6],
        frequency_hz: 3.0,
        seed: 5,
    };
    let reference = exp.reference().unwrap();
    let mut sim = exp.simulator().unwrap();
    let mut record = TrialRecord::new(reference.grid(), 6).unwrap();
    let u0 = exp.u0().unwrap();
    let full = exp.table.full_box().unwrap();
    let mut rules: Vec<StopRule> = Method::ALL
        .iter()
        .map(|m| m.stop_rule(&full, exp.eps()).unwrap())
        .collect();
    rules.push(StopRule::Braking {
        workspace: coilc::ilc::Workspace::none(),
        bounds: exp.bounds().unwrap(),
        a_max: vec![20.0; 6],
        margin: 0.01,
    });
    // COILC with workspace constraints (forward kinematics per step and
    // per bisection), far enough not to stop the trial.
    let far = far_workspace(sim.estimate());
    rules.push(
        Method::Coilc
            .stop_rule(&full, exp.eps())
            .unwrap()
            .with_workspace(far.clone())
            .unwrap(),
    );
    rules.push(StopRule::Braking {
        workspace: far.clone(),
        bounds: exp.bounds().unwrap(),
        a_max: vec![20.0; 6],
        margin: 0.01,
    });
    let mut laws = vec![exp.law.clone(), exp.aggressive_law.clone()];
    let mut pd = LearningLaw::new(LearningSignal::Pd {
        gp: vec![50.0; 6],
        gd: vec![10.0; 6],
    });
    pd.q_filter = Some(QFilter { cutoff_hz: 20.0 });
    pd.gamma = 0.1;
    laws.push(pd);
    let mut acc = LearningLaw::new(LearningSignal::Acceleration { ga: vec![0.5; 6] });
    acc.weighting = Weighting::ModelBased;
    acc.torque_limit = Some(vec![50.0; 6]);
    laws.push(acc);
    for rule in &rules {
        for law in &laws {
            let mut ws = LawWorkspace::with_estimate(law, &reference, sim.estimate()).unwrap();
            let mut u = u0.clone();
            // Warm-up trial outside the measurement.
            sim.run_trial(0, &reference, &u, rule, &mut record).unwrap();
            let n = allocations(|| {
                for l in 1..3 {
                    sim.run_trial(l, &reference, &u, rule, &mut record).unwrap();
                    law.update(&record, &reference, &u0, &mut u, &mut ws)
                        .unwrap();
                }
            });
            assert_eq!(
                n,
                0,
                "{} with {:?} allocated {n} times",
                rule.name(),
                law.signal
            );
        }
    }
    // The braking controller from a braking stop's state, and the record's
    // refusals (a NaN sample, a row off the grid) — errors built without
    // allocating.
    let braking = rules[3].clone();
    sim.run_trial(0, &reference, &u0, &braking, &mut record)
        .unwrap();
    let (q, qd) = (sim.state().0.to_vec(), sim.state().1.to_vec());
    let bounds = exp.bounds().unwrap();
    let mut fresh = TrialRecord::new(reference.grid(), 6).unwrap();
    let (nan, z) = ([f64::NAN; 6], [0.0; 6]);
    let n = allocations(|| {
        black_box(sim.brake(&q, &qd, &[20.0; 6], &bounds, exp.h, 0.5).unwrap());
        black_box(fresh.push(0.0, true, &nan, &z, &z, &z, &z, &z).unwrap_err());
        black_box(fresh.push(0.5, true, &z, &z, &z, &z, &z, &z).unwrap_err());
    });
    assert_eq!(n, 0, "braking or a refused row allocated {n} times");
    // The hardware-side monitor, sample by sample, on the position box and
    // the workspace constraints.
    let rule = StopRule::OutputConstraint {
        workspace: far,
        bounds: exp.bounds().unwrap(),
    };
    let monitor = StopMonitor::new(&rule, &reference).unwrap();
    let mut stops = 0;
    let n = allocations(|| {
        for k in 0..reference.grid().samples() {
            if let Verdict::Stop(_) = monitor
                .check(k, reference.q().sample(k), reference.qd().sample(k))
                .unwrap()
            {
                stops += 1;
            }
        }
    });
    assert_eq!(n, 0);
    assert_eq!(stops, 0, "the desired trajectory itself is inside the box");
}

/// `coilc::robot::Session`'s per-sample calls (`check`, `input_at`,
/// `push`) allocate nothing over a whole trial — for every stop rule, with
/// and without the predictive stop, with and without a measured q̈ — and
/// neither do their refusals (unchecked push, out-of-order sample, wrong
/// length, NaN value, push after a latched stop).
#[test]
fn robot_session_per_sample_calls_allocate_nothing() {
    use coilc::ilc::{ConstraintBox, StopRule, Verdict};
    use coilc::paper::PaperExperiment;
    use coilc::robot::Session;

    let mut exp = PaperExperiment::default();
    exp.waypoints.times = exp.waypoints.times.iter().map(|t| t * 0.25).collect();
    let reference = exp.reference().unwrap();
    let bounds = exp.bounds().unwrap();
    let vel = ConstraintBox::new(
        bounds.q_min().to_vec(),
        bounds.q_max().to_vec(),
        Some(vec![-50.0; 6]),
        Some(vec![50.0; 6]),
    )
    .unwrap();
    let rules = [
        StopRule::Never,
        StopRule::ErrorBound { eps: 1.0 },
        StopRule::OutputConstraint {
            bounds: vel,
            workspace: coilc::ilc::Workspace::none(),
        },
        StopRule::Braking {
            workspace: coilc::ilc::Workspace::none(),
            bounds: bounds.clone(),
            // Large: the desired motion itself must not trigger a stop.
            a_max: vec![1e6; 6],
            margin: 0.0,
        },
    ];
    let est = exp.simulator().unwrap().estimate().clone();
    let far = far_workspace(&est);
    let mut rules = rules.to_vec();
    for r in rules.clone().into_iter().skip(2) {
        rules.push(r.with_workspace(far.clone()).unwrap());
    }
    for rule in rules {
        for predictive in [false, true] {
            for measured in [false, true] {
                let mut s = Session::new(reference.clone()).unwrap();
                s.set_rule(rule.clone()).unwrap();
                s.set_law(exp.law.clone(), Some(&est)).unwrap();
                s.set_predictive(predictive).unwrap();
                s.begin_trial().unwrap();
                let (mut u, z, nan) = ([0.0; 6], [0.0; 6], [f64::NAN; 6]);
                let n = allocations(|| {
                    for k in 0..reference.grid().samples() {
                        let (q, qd) = (reference.q().sample(k), reference.qd().sample(k));
                        black_box(s.push(k, q, qd, None, &z).unwrap_err());
                        black_box(s.check(k + 1, q, qd).unwrap_err());
                        black_box(s.check(k, &q[..5], qd).unwrap_err());
                        assert_eq!(s.check(k, q, qd).unwrap(), Verdict::Continue);
                        s.input_at(k, &mut u).unwrap();
                        black_box(s.push(k, q, &nan, None, &u).unwrap_err());
                        let qdd = measured.then_some(reference.qdd().sample(k));
                        s.push(k, q, qd, qdd, &u).unwrap();
                    }
                });
                assert_eq!(n, 0, "{} predictive {predictive}: {n}", rule.name());
                s.abort_trial().unwrap();
                s.begin_trial().unwrap();
                let n = allocations(|| {
                    assert!(matches!(s.check(0, &nan, &z).unwrap(), Verdict::Stop(_)));
                    black_box(s.push(0, &z, &z, None, &z).unwrap_err());
                    black_box(s.check(0, &z, &z).unwrap());
                });
                assert_eq!(n, 0, "{}: {n} after a stop", rule.name());
            }
        }
    }
}

/// A half-space and a keep-out box on the tip and on link 3 that the paper
/// arm never reaches: the workspace check runs every sample and never fires.
fn far_workspace(model: &coilc::Model) -> coilc::ilc::Workspace {
    use coilc::ilc::{Halfspace, Keep, Region, Workspace, WorkspaceConstraint};
    let floor = |name: &str, frame: &str| {
        WorkspaceConstraint::new(
            name,
            frame,
            [0.0, 0.0, 0.05],
            Region::Halfspaces(vec![Halfspace::new([0.0, 0.0, -1.0], 50.0).unwrap()]),
        )
        .unwrap()
    };
    let fixture = WorkspaceConstraint::new(
        "fixture",
        "tip",
        [0.0; 3],
        Region::Box {
            min: [20.0, 20.0, 20.0],
            max: [21.0, 21.0, 21.0],
            keep: Keep::Outside,
        },
    )
    .unwrap();
    Workspace::new(
        model,
        vec![floor("floor", "tip"), floor("elbow", "link3"), fixture],
    )
    .unwrap()
}
