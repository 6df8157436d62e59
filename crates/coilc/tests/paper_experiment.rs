//! The paper experiment (paper §4) in a shortened form that runs in seconds:
//! the desired trajectory is admissible for both methods and respects the
//! velocity limits; BEA and COILC never leave the box and both converge to
//! μ; their first trials are cut short, COILC's by a link limit, and
//! standard ILC — unconstrained — leaves the box in those trials; the
//! summary agrees with the per-trial records (the definitions in docs/discrete-time.md).

use coilc::ilc::admissibility::{check_bea, check_coilc, velocity_margin};
use coilc::ilc::metrics::TrialMetrics;
use coilc::ilc::Method;
use coilc::paper::PaperExperiment;
use coilc::sim::{run_ilc, IlcOutcome};

/// Trials of the shortened run; the default run spends 50.
const TRIALS: usize = 30;

fn run(exp: &PaperExperiment, method: Method, aggressive: bool) -> IlcOutcome {
    let reference = exp.reference().unwrap();
    let mut sim = exp.simulator().unwrap();
    let exp = PaperExperiment {
        trials: TRIALS,
        ..exp.clone()
    };
    let s = exp.settings(method, aggressive).unwrap();
    run_ilc(
        &mut sim,
        &reference,
        &s,
        &exp.u0().unwrap(),
        |_, _, _, _| {},
    )
    .unwrap()
}

fn first_accurate(trials: &[TrialMetrics], mu: f64) -> Option<usize> {
    trials
        .iter()
        .position(|m| m.reason.is_completed() && m.max_error_norm <= mu)
}

#[test]
fn default_trajectory_is_admissible_with_velocity_margin() {
    let exp = PaperExperiment::default();
    let r = exp.reference().unwrap();
    let b = exp.bounds().unwrap();
    check_bea(&r, &b, exp.eps()).unwrap();
    check_coilc(&r, &b, exp.mu).unwrap();
    let full = exp.table.full_box().unwrap();
    let v = velocity_margin(&r, &full).unwrap().unwrap();
    // At least 20 % of each joint's velocity limit stays unused.
    let j = v.output;
    assert!(
        v.margin >= 0.2 * exp.table.velocity[j],
        "joint {} margin {}",
        j + 1,
        v.margin
    );
    // The trajectory passes close to link 2's limits: within 0.15 rad.
    let near = (0..r.grid().samples())
        .map(|k| (r.q().get(k, 1) - b.q_min()[1]).min(b.q_max()[1] - r.q().get(k, 1)))
        .fold(f64::INFINITY, f64::min);
    assert!(near < 0.15, "joint 2 stays {near} rad from its limits");
}

#[test]
fn shortened_experiment_shows_what_the_paper_reports() {
    let exp = PaperExperiment::default();
    let std_ = run(&exp, Method::Standard, false);
    let bea = run(&exp, Method::Bea, false);
    let coilc = run(&exp, Method::Coilc, false);

    for out in [&bea, &coilc] {
        let outside: usize = out.trials.iter().map(|m| m.samples_outside).sum();
        assert_eq!(outside, 0, "{} left the box", out.method);
        assert!(
            out.summary.first_accurate_trial.is_some(),
            "{} did not converge",
            out.method
        );
        assert!(
            !out.trials[0].reason.is_completed(),
            "{} trial 0 ran to the end",
            out.method
        );
    }
    // COILC's first trial stops on a link limit, and in that trial the
    // unconstrained arm leaves the box.
    assert!(
        coilc.trials[0].reason.joint().is_some(),
        "COILC trial 0: {}",
        coilc.trials[0].reason
    );
    assert!(std_.trials[0].samples_outside > 0);
    // COILC runs at least as long as BEA in trial 0 (same input u_0).
    assert!(coilc.trials[0].stop_time >= bea.trials[0].stop_time);

    // The summary agrees with the per-trial records.
    for out in [&std_, &bea, &coilc] {
        let fa = first_accurate(&out.trials, exp.mu);
        assert_eq!(out.summary.first_accurate_trial, fa, "{}", out.method);
        let robot: Option<f64> = fa.map(|l| out.trials[..=l].iter().map(|m| m.stop_time).sum());
        match (out.summary.robot_time_s, robot) {
            (Some(a), Some(b)) => assert!((a - b).abs() < 1e-9),
            (a, b) => assert_eq!(a, b),
        }
        let total: f64 = out.trials.iter().map(|m| m.stop_time).sum();
        assert!((out.summary.total_time_s - total).abs() < 1e-9);
    }
}

#[test]
fn aggressive_gain_grows_for_standard_ilc_and_the_stop_rules_contain_it() {
    let exp = PaperExperiment::default();
    let std_ = run(&exp, Method::Standard, true);
    let e0 = std_.trials[0].max_error_norm;
    let peak = std_
        .trials
        .iter()
        .map(|m| m.max_error_norm)
        .fold(0.0, f64::max);
    assert!(
        peak > 3.0 * e0,
        "no transient growth: peak {peak} vs trial 0 {e0}"
    );
    assert!(std_.trials.iter().any(|m| m.samples_outside > 0));
    for m in [Method::Bea, Method::Coilc] {
        let out = run(&exp, m, true);
        let outside: usize = out.trials.iter().map(|t| t.samples_outside).sum();
        assert_eq!(outside, 0, "{m} left the box with the aggressive gain");
    }
}

#[test]
fn coilc_braking_stops_earlier_and_stays_in_the_box() {
    let exp = PaperExperiment::default();
    let coilc = run(&exp, Method::Coilc, false);
    let brake = run(&exp, Method::CoilcBraking, false);
    let outside: usize = brake.trials.iter().map(|m| m.samples_outside).sum();
    assert_eq!(outside, 0, "coilc_braking left the box");
    // Same input in trial 0: the braking rule fires while the arm can still
    // stop, before COILC's rule fires at the bound itself.
    assert!(matches!(
        brake.trials[0].reason,
        coilc::ilc::StopReason::Braking(_)
    ));
    assert!(brake.trials[0].stop_time < coilc.trials[0].stop_time);
    assert!(brake.trials[0].min_bound_distance > 0.0);
    let fa = first_accurate(&brake.trials, exp.mu);
    assert_eq!(brake.summary.first_accurate_trial, fa);
}

/// Regression check (pinned figures, not a property): the default
/// experiment's braking-safe COILC — its deceleration bound from the
/// controller's estimate and the stated 0–3 kg payload uncertainty, not
/// from the simulated arm — is first accurate at trial 14 after 32.427 s of
/// robot time (COILC: 12, 29.506 s). Changes to the simulator, the law, the
/// deceleration bound or the stated uncertainty move these numbers; update
/// them deliberately, with the lead.
#[test]
fn regression_check_coilc_braking_on_the_paper_experiment() {
    let exp = PaperExperiment::default();
    let coilc = run(&exp, Method::Coilc, false);
    let brake = run(&exp, Method::CoilcBraking, false);
    assert_eq!(coilc.summary.first_accurate_trial, Some(12));
    assert!((coilc.summary.robot_time_s.unwrap() - 29.506).abs() < 5e-4);
    assert_eq!(brake.summary.first_accurate_trial, Some(14));
    assert!((brake.summary.robot_time_s.unwrap() - 32.427).abs() < 5e-4);
}

/// After trial 0's braking stop, the arm braked by the simulator's braking
/// controller running on the controller's estimate (which lacks the 2.5 kg
/// payload) comes to rest inside the box: the margin covers this
/// experiment's model error.
#[test]
fn braking_on_the_estimate_after_a_braking_stop_rests_inside_the_box() {
    let exp = PaperExperiment::default();
    let reference = exp.reference().unwrap();
    let s = exp.settings(Method::CoilcBraking, false).unwrap();
    let coilc::ilc::StopRule::Braking { a_max, .. } = s.rule() else {
        panic!("not a braking rule")
    };
    let mut sim = exp.simulator().unwrap();
    let mut rec = coilc::ilc::TrialRecord::new(reference.grid(), 6).unwrap();
    sim.run_trial(0, &reference, &exp.u0().unwrap(), s.rule(), &mut rec)
        .unwrap();
    assert!(matches!(rec.reason(), coilc::ilc::StopReason::Braking(_)));
    let (q, qd) = (sim.state().0.to_vec(), sim.state().1.to_vec());
    assert!(qd.iter().any(|v| v.abs() > 0.5), "the arm was moving");
    let out = sim.brake(&q, &qd, a_max, s.bounds(), exp.h, 5.0).unwrap();
    assert!(out.at_rest, "{out:?}");
    assert!(out.min_bound_distance > 0.0, "{out:?}");
}
