//! `coilc::robot::Session`: one test per defect of the robot-side
//! drivers that issue 14 lists (each failed against the hand-wired pieces
//! or the old C/Python sessions), the predictive stop, and a random call
//! sequence property test.

use coilc::ilc::{
    ConstraintBox, LearningLaw, LearningSignal, StopReason, StopRule, Verdict, Weighting,
};
use coilc::robot::{ErrorKind, Session};
use coilc::{Reference, Signal, TimeGrid};
use proptest::prelude::*;

/// A 1-joint ramp `q_d = v·t` on `n` intervals of `h` s.
fn ramp(n: usize, h: f64, v: f64) -> Reference {
    let grid = TimeGrid::new(h, n).unwrap();
    let q = Signal::from_fn(n + 1, 1, |k, r| r[0] = v * k as f64 * h);
    let qd = Signal::from_fn(n + 1, 1, |_, r| r[0] = v);
    Reference::new(grid, q, qd, Signal::zeros(n + 1, 1)).unwrap()
}

fn d_law(gd: f64) -> LearningLaw {
    LearningLaw::new(LearningSignal::D { gd: vec![gd] })
}

fn coilc_rule(lo: f64, hi: f64) -> StopRule {
    StopRule::OutputConstraint {
        workspace: coilc::ilc::Workspace::none(),
        bounds: ConstraintBox::positions(vec![lo], vec![hi]).unwrap(),
    }
}

fn session(n: usize, rule: StopRule, law: LearningLaw) -> Session {
    let mut s = Session::new(ramp(n, 0.01, 1.0)).unwrap();
    s.set_rule(rule).unwrap();
    s.set_law(law, None).unwrap();
    s
}

/// Runs samples `0 … last` (inclusive) with the state `q = q_d + off`,
/// `q̇ = q̇_d + dv`; returns the verdict of the last check.
fn run(s: &mut Session, last: usize, off: f64, dv: f64) -> Verdict {
    let r = s.reference().clone();
    for k in 0..=last {
        let q = [r.q().get(k, 0) + off];
        let qd = [r.qd().get(k, 0) + dv];
        let v = s.check(k, &q, &qd).unwrap();
        if v != Verdict::Continue {
            return v;
        }
        let mut u = [0.0];
        s.input_at(k, &mut u).unwrap();
        s.push(k, &q, &qd, Some(&[0.0]), &u).unwrap();
    }
    Verdict::Continue
}

/// Defect: `LearningLaw::update` returned Ok with `u = ∞` when the
/// correction overflowed; the session then handed `∞` to the robot.
#[test]
fn an_overflowing_update_is_an_error_and_the_old_input_stays() {
    let mut s = session(10, StopRule::Never, d_law(1.7e308));
    s.set_predictive(false).unwrap();
    s.begin_trial().unwrap();
    run(&mut s, 10, 0.0, -1.0); // q̇ error +1 everywhere: u* = 1.7e308
    s.finish().unwrap();
    s.update().unwrap();
    let before = s.input().clone();
    assert!(before.as_slice().iter().all(|v| *v == 1.7e308));
    s.begin_trial().unwrap();
    run(&mut s, 10, 0.0, -1.0);
    s.finish().unwrap();
    let e = s.update().unwrap_err();
    assert_eq!(e.kind(), ErrorKind::NonFinite, "{e}");
    assert!(e.to_string().contains("updated input"), "{e}");
    assert_eq!(s.input(), &before, "a failed update rolls every row back");
    assert_eq!(s.trial(), 1);
    let mut u = [0.0];
    s.input_at(3, &mut u).unwrap();
    assert!(u[0].is_finite());
    // The library law itself reports the overflow.
    let r = s.reference().clone();
    let mut ws = coilc::ilc::LawWorkspace::new(&d_law(1.7e308), &r).unwrap();
    let mut u = before.clone();
    let err = d_law(1.7e308)
        .update(s.record(), &r, &Signal::zeros(10, 1), &mut u, &mut ws)
        .unwrap_err();
    assert!(err.to_string().contains("updated input"), "{err}");
}

/// Defect: a NaN velocity did not stop BEA, COILC without velocity
/// bounds, or the braking rule (its braking distance became 0).
#[test]
fn a_non_finite_argument_stops_every_rule() {
    let braking = StopRule::Braking {
        workspace: coilc::ilc::Workspace::none(),
        bounds: ConstraintBox::positions(vec![-1.0], vec![1.0]).unwrap(),
        a_max: vec![5.0],
        margin: 0.0,
    };
    for rule in [
        StopRule::Never,
        StopRule::ErrorBound { eps: 0.5 },
        coilc_rule(-1.0, 1.0),
        braking,
    ] {
        for predictive in [false, true] {
            for (q, qd) in [
                (0.0, f64::NAN),
                (f64::NAN, 0.0),
                (0.0, f64::INFINITY),
                (f64::NEG_INFINITY, 0.0),
            ] {
                let mut s = session(4, rule.clone(), d_law(1.0));
                s.set_predictive(predictive).unwrap();
                s.begin_trial().unwrap();
                let v = s.check(0, &[q], &[qd]).unwrap();
                assert_eq!(
                    v,
                    Verdict::Stop(StopReason::NonFinite(0)),
                    "{} q {q} qd {qd}",
                    rule.name()
                );
                assert!(s.push(0, &[0.0], &[0.0], None, &[0.0]).is_err());
            }
        }
    }
}

/// Defect: samples pushed without a `check` were accepted, and the Python
/// learner did not latch a stop, so samples after it were learned.
#[test]
fn push_needs_a_continuing_check_and_a_stop_is_latched() {
    let mut s = session(10, coilc_rule(-1.0, 0.05), d_law(1.0));
    s.set_predictive(false).unwrap();
    s.begin_trial().unwrap();
    let e = s.push(0, &[0.0], &[1.0], None, &[0.0]).unwrap_err();
    assert!(e.to_string().contains("not checked"), "{e}");
    assert_eq!(s.check(0, &[0.0], &[1.0]).unwrap(), Verdict::Continue);
    s.push(0, &[0.0], &[1.0], None, &[0.0]).unwrap();
    // One check allows one push.
    assert!(s.push(1, &[0.01], &[1.0], None, &[0.0]).is_err());
    assert_eq!(
        s.check(1, &[0.06], &[1.0]).unwrap(),
        Verdict::Stop(StopReason::PositionMax(0))
    );
    // Latched: a later in-box check repeats the stop, pushes are refused.
    assert_eq!(
        s.check(1, &[0.0], &[0.0]).unwrap(),
        Verdict::Stop(StopReason::PositionMax(0))
    );
    let e = s.push(1, &[0.0], &[0.0], None, &[0.0]).unwrap_err();
    assert!(e.to_string().contains("stopped at sample 1"), "{e}");
    let t = s.finish().unwrap();
    assert_eq!((t.samples, t.reason), (1, StopReason::PositionMax(0)));
    assert!((t.stop_time_s - 0.01).abs() < 1e-15);
    assert_eq!(s.record().len(), 1, "only the checked sample was learned");
}

/// Defects: a trial of 10 of 3,401 samples counted as accurate; an update
/// without `finish` was recorded as "completed at 0 s"; a second update
/// learned the same trial twice.
#[test]
fn cut_short_trials_are_not_accurate_and_each_trial_is_learned_once() {
    let mut s = session(100, StopRule::Never, d_law(1.0));
    s.begin_trial().unwrap();
    run(&mut s, 9, 0.0, 0.0);
    let e = s.update().unwrap_err();
    assert!(e.to_string().contains("not finished"), "{e}");
    let t = s.finish().unwrap();
    assert_eq!(t.reason, StopReason::EndedByDriver);
    assert_eq!(t.samples, 10);
    assert!(
        (t.stop_time_s - 0.09).abs() < 1e-15,
        "ends at the last pushed sample"
    );
    assert!(!t.accurate(1.0), "zero error, but cut short");
    s.update().unwrap();
    assert_eq!(s.trial(), 1);
    let e = s.update().unwrap_err();
    assert!(e.to_string().contains("already learned"), "{e}");
    assert_eq!((s.trial(), s.history().len()), (1, 1));
    // A full trial with zero error is accurate.
    s.begin_trial().unwrap();
    run(&mut s, 100, 0.0, 0.0);
    let t = s.finish().unwrap();
    assert_eq!(t.reason, StopReason::Completed);
    assert!(t.accurate(1e-12));
    assert!((t.stop_time_s - 1.0).abs() < 1e-12);
}

fn saved(s: &Session) -> String {
    s.to_json().unwrap()
}

/// Defect: loading a state ignored the trajectory, the stop rule and the
/// weighting model; a state with trial = 2⁶⁴−1 was accepted.
#[test]
fn a_state_of_another_setup_or_an_inconsistent_index_is_refused() {
    let mut a = session(10, coilc_rule(-1.0, 1.0), d_law(1.0));
    a.begin_trial().unwrap();
    run(&mut a, 10, 0.01, 0.1);
    a.finish().unwrap();
    a.update().unwrap();
    let text = saved(&a);

    let mut same = session(10, coilc_rule(-1.0, 1.0), d_law(1.0));
    same.load_json(&text).unwrap();
    assert_eq!((same.trial(), same.input()), (1, a.input()));

    let mut other_traj = Session::new(ramp(10, 0.01, 0.5)).unwrap();
    other_traj.set_rule(coilc_rule(-1.0, 1.0)).unwrap();
    other_traj.set_law(d_law(1.0), None).unwrap();
    let e = other_traj.load_json(&text).unwrap_err();
    assert!(e.to_string().contains("trajectory"), "{e}");

    let mut other_rule = session(10, coilc_rule(-1.0, 0.9), d_law(1.0));
    let e = other_rule.load_json(&text).unwrap_err();
    assert!(e.to_string().contains("stop rule"), "{e}");

    let mut other_pred = session(10, coilc_rule(-1.0, 1.0), d_law(1.0));
    other_pred.set_predictive(false).unwrap();
    assert!(other_pred
        .load_json(&text)
        .unwrap_err()
        .to_string()
        .contains("predictive"));

    // Model-based weighting with two different models.
    let m1 = coilc::models::planar_2r(0.6, 0.5, 2.0, 1.0);
    let m2 = coilc::models::planar_2r(0.6, 0.5, 2.5, 1.0);
    let two = |m: &coilc::Model| {
        let grid = TimeGrid::new(0.01, 10).unwrap();
        let z = Signal::zeros(11, 2);
        let r = Reference::new(grid, z.clone(), z.clone(), z).unwrap();
        let mut s = Session::new(r).unwrap();
        s.set_rule(StopRule::Never).unwrap();
        let mut law = LearningLaw::new(LearningSignal::D { gd: vec![1.0; 2] });
        law.weighting = Weighting::ModelBased;
        s.set_law(law, Some(m)).unwrap();
        s
    };
    let text2 = saved(&two(&m1));
    two(&m1).load_json(&text2).unwrap();
    let e = two(&m2).load_json(&text2).unwrap_err();
    assert!(e.to_string().contains("weighting model"), "{e}");

    // Trial index inconsistent with its history, and 2^64 − 1.
    for bad in ["\"trial\":0", "\"trial\":18446744073709551615"] {
        let t = text.replacen("\"trial\":1", bad, 1);
        assert_ne!(t, text);
        let mut s = session(10, coilc_rule(-1.0, 1.0), d_law(1.0));
        let e = s.load_json(&t).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Incompatible);
        assert!(e.to_string().contains("trial index"), "{e}");
        assert_eq!(s.trial(), 0, "nothing changed");
    }
}

/// Defect: a driver keeping time with `t += h` was refused after 334,586
/// samples (a tolerance on `t` relative to `h`). The session takes sample
/// indices, and `sample_of` maps a drifting time to its index.
#[test]
fn sample_indices_do_not_drift() {
    let n = 400_000;
    let mut s = Session::new(ramp(n, 1e-3, 0.0)).unwrap();
    s.set_rule(StopRule::Never).unwrap();
    s.set_law(d_law(1.0), None).unwrap();
    s.begin_trial().unwrap();
    let mut t = 0.0f64;
    let (z, u) = ([0.0], [0.0]);
    for k in 0..=n {
        assert_eq!(s.sample_of(t).unwrap(), k);
        assert_eq!(s.check(k, &z, &z).unwrap(), Verdict::Continue);
        s.push(k, &z, &z, None, &u).unwrap();
        t += 1e-3;
    }
    assert!((t - 1e-3 * (n + 1) as f64).abs() > 1e-9, "the sum drifted");
    let k_end = s.sample_of(t - 1e-3).unwrap();
    assert_eq!(s.finish_at(k_end).unwrap().reason, StopReason::Completed);
    assert!(s.sample_of(0.0005).is_err(), "half a step is off the grid");
}

/// The predictive stop: a constant-velocity approach to `q_max` stops at
/// the last sample inside the box; without it the stop sample lies past
/// the bound. Braking likewise stops one sample earlier.
#[test]
fn the_predictive_stop_keeps_every_measured_sample_inside() {
    // q = 0.37·t on h = 0.01: q_k = 0.0037·k; q_max = 0.1 is crossed
    // between k = 27 (0.0999) and k = 28 (0.1036).
    for (predictive, stop_k, inside) in [(false, 28, false), (true, 27, true)] {
        let mut s = Session::new(ramp(100, 0.01, 0.37)).unwrap();
        s.set_rule(coilc_rule(-1.0, 0.1)).unwrap();
        s.set_law(d_law(1.0), None).unwrap();
        s.set_predictive(predictive).unwrap();
        s.begin_trial().unwrap();
        let v = run(&mut s, 100, 0.0, 0.0);
        assert_eq!(v, Verdict::Stop(StopReason::PositionMax(0)));
        let (k, _) = s.latched_stop().unwrap();
        assert_eq!(k, stop_k, "predictive {predictive}");
        let q = s.reference().q().get(k, 0);
        assert_eq!(q < 0.1, inside, "q at the stop sample {q}");
        for i in 0..s.record().len() {
            assert!(s.record().q().get(i, 0) < 0.1);
        }
    }
    // Without a pushed q̈ the session estimates it from the velocities: a
    // constant acceleration a = 2 from rest, q = t², crosses 0.25 between
    // k = 49 (0.2401) and k = 50 (0.25) for a bound just below 0.25;
    // predicted with q̈ = 2 from k = 49:
    // 0.2401 + 0.01·0.98 + 0.5·1e-4·2 = 0.2500 ≥ 0.2499995 → stop at 49.
    let grid = TimeGrid::new(0.01, 100).unwrap();
    let q = Signal::from_fn(101, 1, |k, r| r[0] = (k as f64 * 0.01).powi(2));
    let qd = Signal::from_fn(101, 1, |k, r| r[0] = 2.0 * k as f64 * 0.01);
    let r = Reference::new(grid, q, qd, Signal::zeros(101, 1)).unwrap();
    let mut s = Session::new(r.clone()).unwrap();
    s.set_rule(coilc_rule(-1.0, 0.2499995)).unwrap();
    s.set_law(d_law(1.0), None).unwrap();
    s.begin_trial().unwrap();
    let mut stop = None;
    for k in 0..=100 {
        let (q, qd) = ([r.q().get(k, 0)], [r.qd().get(k, 0)]);
        if let Verdict::Stop(_) = s.check(k, &q, &qd).unwrap() {
            stop = Some(k);
            break;
        }
        s.push(k, &q, &qd, None, &[0.0]).unwrap();
    }
    assert_eq!(stop, Some(49));
}

#[derive(Debug, Clone)]
enum Call {
    Begin,
    Check(usize, bool),
    Input(usize),
    Push(usize, bool),
    Finish,
    Update,
    SaveLoad,
    Abort,
}

fn call() -> impl Strategy<Value = Call> {
    prop_oneof![
        Just(Call::Begin),
        (0usize..14, any::<bool>()).prop_map(|(k, out)| Call::Check(k, out)),
        (0usize..14).prop_map(Call::Input),
        (0usize..14, any::<bool>()).prop_map(|(k, nan)| Call::Push(k, nan)),
        Just(Call::Finish),
        Just(Call::Update),
        Just(Call::SaveLoad),
        Just(Call::Abort),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]
    /// Random call sequences never panic, never record an unchecked or
    /// post-stop sample (every recorded row is inside the box and was
    /// checked), and the learned input equals the one an uninterrupted
    /// replay of the accepted calls on a fresh session produces.
    #[test]
    fn random_call_sequences_keep_the_contract(calls in proptest::collection::vec(call(), 0..80)) {
        let mk = || {
            let mut s = session(12, coilc_rule(-0.5, 0.05), d_law(0.5));
            s.set_predictive(false).unwrap();
            s
        };
        let mut s = mk();
        let mut accepted: Vec<Call> = Vec::new();
        for c in calls {
            let q_of = |k: usize, out: bool| if out { 0.2 } else { 0.001 * k as f64 };
            let ok = match &c {
                Call::Begin => s.begin_trial().is_ok(),
                Call::Check(k, out) => s.check(*k, &[q_of(*k, *out)], &[0.1]).is_ok(),
                Call::Input(k) => { let mut u = [0.0]; let _ = s.input_at(*k, &mut u); prop_assert!(u[0].is_finite()); false }
                Call::Push(k, nan) => {
                    let q = if *nan { f64::NAN } else { 0.001 * *k as f64 };
                    s.push(*k, &[q], &[0.1], None, &[0.0]).is_ok()
                }
                Call::Finish => s.finish().is_ok(),
                Call::Update => s.update().is_ok(),
                Call::SaveLoad => {
                    match s.to_json() {
                        Ok(t) => { let before = s.input().clone(); let r = s.load_json(&t); if r.is_ok() { prop_assert_eq!(s.input(), &before); } false }
                        Err(_) => false,
                    }
                }
                Call::Abort => s.abort_trial().is_ok(),
            };
            for i in 0..s.record().len() {
                prop_assert!(s.record().q().get(i, 0) < 0.05, "a recorded row is outside the box");
                prop_assert!(s.record().q().get(i, 0).is_finite());
            }
            prop_assert_eq!(s.history().len(), s.trial());
            if ok { accepted.push(c); }
        }
        // Replay only the accepted calls: every one must be accepted again
        // and the state must be the same.
        let mut r = mk();
        for c in &accepted {
            let ok = match c {
                Call::Begin => r.begin_trial().is_ok(),
                Call::Check(k, out) => r.check(*k, &[if *out { 0.2 } else { 0.001 * *k as f64 }], &[0.1]).is_ok(),
                Call::Push(k, _) => r.push(*k, &[0.001 * *k as f64], &[0.1], None, &[0.0]).is_ok(),
                Call::Finish => r.finish().is_ok(),
                Call::Update => r.update().is_ok(),
                Call::Abort => r.abort_trial().is_ok(),
                Call::Input(_) | Call::SaveLoad => true,
            };
            prop_assert!(ok, "replayed {:?} refused", c);
        }
        prop_assert_eq!(r.input(), s.input());
        prop_assert_eq!(r.trial(), s.trial());
        prop_assert_eq!(r.history(), s.history());
    }
}
