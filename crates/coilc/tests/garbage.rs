//! Random garbage — NaN, ±∞, huge, tiny, zero, negative values, wrong
//! lengths, huge counts — through every public constructor and the
//! per-sample API: each call returns an error or a valid value, and never
//! panics (checked with `catch_unwind`), hangs or aborts. A valid value is
//! checked against the invariant its constructor promises.

use std::panic::{catch_unwind, AssertUnwindSafe};

use coilc::ilc::{
    ConstraintBox, LawWorkspace, LearningLaw, LearningSignal, LearningState, QFilter, StopMonitor,
    StopReason, StopRule, TrialRecord, Weighting,
};
use coilc::models;
use coilc::signal::MAX_INTERVALS;
use coilc::sim::{ComputedTorque, Disturbance, IlcSettings, SimConfig, Simulator};
use coilc::trajectory::Waypoints;
use coilc::{Reference, Signal, TimeGrid};
use proptest::prelude::*;

/// Awkward floats, plus ordinary ones.
fn float() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0),
        Just(-0.0),
        Just(1e300),
        Just(-1e300),
        Just(f64::MAX),
        Just(f64::MIN_POSITIVE),
        Just(5e-324),
        Just(1e-10),
        Just(1e-300),
        any::<f64>(),
        -3.0..3.0f64,
        -3.0..3.0f64,
        -3.0..3.0f64,
    ]
}

/// Awkward counts: small ones (valid sizes) and ones that must be refused
/// before anything is allocated. No valid-but-huge count, so a passing
/// case allocates little.
fn count() -> impl Strategy<Value = usize> {
    prop_oneof![
        0usize..8,
        0usize..8,
        Just(MAX_INTERVALS + 1),
        Just(usize::MAX),
        Just(usize::MAX / 2),
        Just(1usize << 40),
    ]
}

fn floats(max_len: usize) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(float(), 0..max_len)
}

fn no_panic<T>(what: &str, f: impl FnOnce() -> T) -> T {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(v) => v,
        Err(_) => panic!("{what} panicked"),
    }
}

/// A small valid reference (2 joints, 4 intervals of 0.1 s).
fn reference() -> Reference {
    let grid = TimeGrid::new(0.1, 4).unwrap();
    let q = Signal::from_fn(5, 2, |k, r| {
        r[0] = 0.1 * k as f64;
        r[1] = -0.05 * k as f64;
    });
    Reference::new(grid, q, Signal::zeros(5, 2), Signal::zeros(5, 2)).unwrap()
}

/// `(q_min, q_max, qd_min, qd_max)` as `ConstraintBox::new` takes them.
type BoxParts = (Vec<f64>, Vec<f64>, Option<Vec<f64>>, Option<Vec<f64>>);

fn garbage_box() -> impl Strategy<Value = BoxParts> {
    (
        floats(4),
        floats(4),
        prop::option::of(floats(4)),
        prop::option::of(floats(4)),
    )
}

fn garbage_law() -> impl Strategy<Value = LearningLaw> {
    (
        prop_oneof![
            floats(4).prop_map(|gd| LearningSignal::D { gd }),
            (floats(4), floats(4)).prop_map(|(gp, gd)| LearningSignal::Pd { gp, gd }),
            floats(4).prop_map(|ga| LearningSignal::Acceleration { ga }),
        ],
        any::<bool>(),
        float(),
        prop_oneof![
            0usize..4,
            Just(1000usize),
            Just(1001usize),
            Just(usize::MAX)
        ],
        prop::option::of(float()),
        prop::option::of(floats(4)),
    )
        .prop_map(|(signal, model, gamma, lead, cutoff, clamp)| {
            let mut law = LearningLaw::new(signal);
            law.weighting = if model {
                Weighting::ModelBased
            } else {
                Weighting::Constant
            };
            law.gamma = gamma;
            law.lead = lead;
            law.q_filter = cutoff.map(|cutoff_hz| QFilter { cutoff_hz });
            law.torque_limit = clamp;
            law
        })
}

fn garbage_rule() -> impl Strategy<Value = StopRule> {
    let valid = ConstraintBox::positions(vec![-1.0, -1.0], vec![1.0, 1.0]).unwrap();
    prop_oneof![
        Just(StopRule::Never),
        float().prop_map(|eps| StopRule::ErrorBound { eps }),
        Just(StopRule::OutputConstraint {
            workspace: coilc::ilc::Workspace::none(),
            bounds: valid.clone()
        }),
        (floats(4), float()).prop_map(move |(a_max, margin)| StopRule::Braking {
            workspace: coilc::ilc::Workspace::none(),
            bounds: valid.clone(),
            a_max,
            margin
        }),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn time_grid(h in float(), n in count(), d in float()) {
        for g in [
            no_panic("TimeGrid::new", || TimeGrid::new(h, n)),
            no_panic("TimeGrid::from_duration", || TimeGrid::from_duration(h, d)),
        ]
        .into_iter()
        .flatten()
        {
            prop_assert!(g.h() > 0.0 && g.h().is_finite());
            prop_assert!((1..=MAX_INTERVALS).contains(&g.intervals()));
            prop_assert!(g.duration().is_finite());
            prop_assert_eq!(g.samples(), g.intervals() + 1);
        }
    }

    #[test]
    fn signal_and_reference(dof in count(), data in floats(30), h in float(), n in count()) {
        let s = no_panic("Signal::from_vec", || Signal::from_vec(dof, data.clone()));
        if let Ok(s) = &s {
            prop_assert_eq!(s.samples() * s.dof(), data.len());
        }
        if let (Ok(grid), Ok(s)) = (TimeGrid::new(h, n), s) {
            let r = no_panic("Reference::new", || {
                Reference::new(grid, s.clone(), s.clone(), s.clone())
            });
            if let Ok(r) = r {
                prop_assert_eq!(r.q().samples(), grid.samples());
                let (mut a, mut b) = (vec![0.0; r.dof()], vec![0.0; r.dof()]);
                for t in [h, -1.0, f64::NAN, f64::INFINITY, 1e300] {
                    no_panic("Reference::interpolate", || r.interpolate(t, &mut a, &mut b));
                }
            }
        }
    }

    #[test]
    fn waypoints(times in floats(4), rows in prop::collection::vec(floats(3), 0..4),
                 h in float(), n in count()) {
        if let Ok(grid) = TimeGrid::new(h, n) {
            let w = Waypoints { times, positions: rows };
            if let Ok(r) = no_panic("Waypoints::sample", || w.sample(grid)) {
                prop_assert!(r.q().as_slice().iter().all(|v| v.is_finite()));
            }
        }
    }

    #[test]
    fn constraint_box((lo, hi, vlo, vhi) in garbage_box()) {
        if let Ok(b) = no_panic("ConstraintBox::new", || ConstraintBox::new(lo, hi, vlo, vhi)) {
            prop_assert!(b.dof() >= 1);
            prop_assert!(b.q_min().iter().zip(b.q_max()).all(|(a, c)| a < c));
            prop_assert_eq!(b.qd_min().is_some(), b.qd_max().is_some());
        }
    }

    #[test]
    fn stop_monitor(rule in garbage_rule(), k in count(), y in floats(4), v in floats(4)) {
        let r = reference();
        if let Ok(m) = no_panic("StopMonitor::new", || StopMonitor::new(&rule, &r)) {
            let _ = no_panic("StopMonitor::check", || m.check(k, &y, &v));
            let _ = no_panic("StopMonitor::margin", || m.margin(k, &y, &v));
        }
    }

    #[test]
    fn trial_record_and_update(
        dof in count(),
        rows in prop::collection::vec((float(), any::<bool>(), floats(3)), 0..8),
        law in garbage_law(),
        u0 in floats(12),
        u in floats(12),
    ) {
        let r = reference();
        let rec = no_panic("TrialRecord::new", || TrialRecord::new(r.grid(), dof));
        let mut rec = match rec {
            Ok(rec) => rec,
            Err(_) => TrialRecord::new(r.grid(), 2).unwrap(),
        };
        for (i, (t, on_grid, x)) in rows.iter().enumerate() {
            // Mostly plausible times, so that rows get in.
            let t = if i % 2 == 0 { 0.1 * rec.grid_rows() as f64 } else { *t };
            let _ = no_panic("TrialRecord::push", || rec.push(t, *on_grid, x, x, x, x, x, x));
        }
        prop_assert!(rec.grid_rows() <= r.grid().samples());
        prop_assert!(rec.t().iter().all(|t| t.is_finite()));
        let ws = no_panic("LawWorkspace::new", || LawWorkspace::new(&law, &r));
        let est = models::planar_2r(0.5, 0.4, 1.0, 1.0);
        let ws2 = no_panic("LawWorkspace::with_estimate", || {
            LawWorkspace::with_estimate(&law, &r, &est)
        });
        for ws in [ws, ws2].into_iter().flatten() {
            let mut ws = ws;
            for (a, b) in [(u0.clone(), u.clone()), (vec![0.0; 8], vec![0.5; 8])] {
                let (Ok(s0), Ok(mut s)) = (Signal::from_vec(2, a), Signal::from_vec(2, b)) else {
                    continue;
                };
                let res = no_panic("LearningLaw::update", || {
                    law.update(&rec, &r, &s0, &mut s, &mut ws)
                });
                if res.is_ok() {
                    prop_assert!(s.as_slice().iter().all(|v| v.is_finite()));
                }
            }
        }
    }

    #[test]
    fn learning_state(trial in count(), u in floats(12), law in garbage_law(),
                      h in float(), n in count(), t in float(), e in float()) {
        let (Ok(grid), Ok(sig)) = (TimeGrid::new(h, n), Signal::from_vec(2, u)) else {
            return Ok(());
        };
        if let Ok(mut s) = no_panic("LearningState::new", || LearningState::new(trial, &sig, &law, grid)) {
            s.record_trial(t, StopReason::Braking(1), e);
            let text = s.to_json();
            let back = no_panic("LearningState::from_json", || LearningState::from_json(&text));
            if t.is_finite() && e.is_finite() {
                prop_assert_eq!(back.unwrap(), s);
            } else {
                prop_assert!(back.is_err());
            }
        }
    }

    #[test]
    fn ilc_settings(rule in garbage_rule(), law in garbage_law(),
                    (lo, hi, vlo, vhi) in garbage_box(), mu in float(), trials in count()) {
        if let Ok(b) = ConstraintBox::new(lo, hi, vlo, vhi) {
            let s = no_panic("IlcSettings::new", || IlcSettings::new(rule, law, b, mu, trials));
            if let Ok(s) = s {
                prop_assert!(s.mu() > 0.0 && s.trials() >= 1);
            }
        }
    }

    #[test]
    fn simulator(kp in floats(3), kd in floats(3), substeps in count(), tol in float(),
                 dq in prop::option::of((floats(3), floats(3))),
                 amp in floats(3), f in float(), u in floats(8), rule in garbage_rule(),
                 q in floats(3), qd in floats(3), a in floats(3), h in float(), tmax in float()) {
        let arm = models::planar_2r(0.5, 0.4, 1.0, 1.0);
        let config = SimConfig {
            substeps,
            event_tolerance: tol,
            initial_error: dq,
            disturbance: Disturbance::Sinusoid { amplitude: amp, frequency_hz: f, seed: 1 },
        };
        let ctl = ComputedTorque { kp, kd };
        let sim = no_panic("Simulator::new", || Simulator::new(arm.clone(), arm.clone(), ctl, config));
        let r = reference();
        let mut sim = match sim {
            Ok(sim) => sim,
            Err(_) => Simulator::new(
                arm.clone(),
                arm,
                ComputedTorque { kp: vec![1.0; 2], kd: vec![1.0; 2] },
                SimConfig {
                    event_tolerance: if tol.is_finite() && tol > 0.0 { tol.min(1.0) } else { 1e-10 },
                    ..SimConfig::default()
                },
            )
            .unwrap(),
        };
        let mut rec = TrialRecord::new(r.grid(), 2).unwrap();
        if let Ok(u) = Signal::from_vec(2, u) {
            let _ = no_panic("Simulator::run_trial", || sim.run_trial(0, &r, &u, &rule, &mut rec));
        }
        let b = ConstraintBox::positions(vec![-1.0, -1.0], vec![1.0, 1.0]).unwrap();
        // A bounded manoeuvre: at most 1e5 steps whatever h and tmax are.
        let tmax = if tmax.is_finite() && h.is_finite() && h > 0.0 { tmax.min(1e5 * h) } else { tmax };
        let _ = no_panic("Simulator::brake", || sim.brake(&q, &qd, &a, &b, h, tmax));
    }
}
