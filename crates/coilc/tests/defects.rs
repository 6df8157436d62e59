//! One test per defect found by probing the public API as a robot driver
//! would (issue 8): each reproduces the input that hung, panicked, aborted
//! or silently gave a wrong answer, and asserts the corrected behaviour.
//! A panic is caught (`catch_unwind`) and a hang is bounded by a watchdog
//! thread, so a regression fails the test instead of stopping the suite.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::mpsc;
use std::time::Duration;

use coilc::ilc::diagnostics::{acceleration_diagnostic, linearised_loop_diagnostic};
use coilc::ilc::metrics::trial_metrics;
use coilc::ilc::{
    ConstraintBox, LawWorkspace, LearningLaw, LearningSignal, QFilter, StopReason, StopRule,
    TrialRecord,
};
use coilc::sim::{ComputedTorque, SimConfig, Simulator};
use coilc::{models, DhConvention, DhRow, LinkSpec, ModelBuilder, Reference, Signal, TimeGrid};

/// Runs `f` on another thread; fails if it takes longer than `secs`.
fn within<T: Send + 'static>(secs: u64, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    rx.recv_timeout(Duration::from_secs(secs))
        .unwrap_or_else(|_| panic!("did not finish within {secs} s (hang)"))
}

/// A free prismatic slider of mass `m` (no gravity, no feedback), pushed by
/// a constant force `f`: `q = f t²/(2m)`, `q̇ = f t/m`.
fn slider_trial(rule: StopRule, f: f64, m: f64, config: SimConfig) -> coilc::Result<TrialRecord> {
    let model = ModelBuilder::new("slider", DhConvention::Standard)
        .gravity([0.0, 0.0, 0.0])
        .link(
            LinkSpec::prismatic("slide", DhRow::default()).with_inertial(
                m,
                [0.0; 3],
                [[0.0; 3]; 3],
            ),
        )
        .build()?;
    let grid = TimeGrid::new(1e-3, 1000)?;
    let zeros = || Signal::zeros(grid.samples(), 1);
    let reference = Reference::new(grid, zeros(), zeros(), zeros())?;
    let ctl = ComputedTorque {
        kp: vec![0.0],
        kd: vec![0.0],
    };
    let mut sim = Simulator::new(model.clone(), model, ctl, config)?;
    let u = Signal::from_fn(grid.samples() - 1, 1, |_, r| r[0] = f);
    let mut rec = TrialRecord::new(grid, 1).unwrap();
    sim.run_trial(0, &reference, &u, &rule, &mut rec)?;
    Ok(rec)
}

#[test]
fn bisection_ends_for_an_event_tolerance_below_the_float_spacing() {
    let (m, f, y): (f64, f64, f64) = (2.0, 3.0, 0.3337);
    let t_star = (2.0 * m * y / f).sqrt();
    for tol in [1e-25, f64::MIN_POSITIVE] {
        let rec = within(30, move || {
            let bounds = ConstraintBox::positions(vec![-1.0], vec![y]).unwrap();
            let config = SimConfig {
                event_tolerance: tol,
                ..SimConfig::default()
            };
            slider_trial(
                StopRule::OutputConstraint {
                    bounds,
                    workspace: coilc::ilc::Workspace::none(),
                },
                f,
                m,
                config,
            )
        })
        .unwrap();
        assert_eq!(rec.reason(), StopReason::PositionMax(0));
        // The bracket shrinks to the float spacing: the stop time is as
        // exact as the arithmetic allows.
        assert!(
            (rec.stop_time() - t_star).abs() < 1e-12,
            "{}",
            rec.stop_time()
        );
    }
}

#[test]
fn stop_reason_is_the_first_crossing_inside_the_step() {
    // q = 500 t², q̇ = 1000 t. Within the step [0.100, 0.101] s the position
    // reaches q_max at t = 0.1002 s first, the velocity reaches v_max at
    // t = 0.1008 s later; at the step's end the velocity term is the more
    // negative one (−0.2 against −0.08), but the trial stops at the first
    // crossing, so the reason is the position bound.
    let (q_max, v_max) = (500.0 * 0.1002f64.powi(2), 1000.0 * 0.1008);
    let bounds =
        ConstraintBox::new(vec![-1.0], vec![q_max], Some(vec![-1.0]), Some(vec![v_max])).unwrap();
    let rec = slider_trial(
        StopRule::OutputConstraint {
            bounds,
            workspace: coilc::ilc::Workspace::none(),
        },
        1000.0,
        1.0,
        SimConfig::default(),
    )
    .unwrap();
    assert!(
        (rec.stop_time() - 0.1002).abs() < 1e-9,
        "{}",
        rec.stop_time()
    );
    assert_eq!(rec.reason(), StopReason::PositionMax(0));
}

fn grid4() -> TimeGrid {
    TimeGrid::new(0.1, 4).unwrap()
}

#[test]
fn trial_record_push_refuses_more_grid_rows_than_the_grid_has() {
    let mut r = TrialRecord::new(grid4(), 1).unwrap();
    let z = [0.0];
    for k in 0..5 {
        r.push(0.1 * k as f64, true, &z, &z, &z, &z, &z, &z)
            .unwrap();
    }
    let e = r.push(0.5, true, &z, &z, &z, &z, &z, &z).unwrap_err();
    assert!(e.to_string().contains("grid"), "{e}");
    assert_eq!(r.grid_rows(), 5);
}

#[test]
fn trial_record_push_refuses_a_time_off_the_grid() {
    let mut r = TrialRecord::new(grid4(), 1).unwrap();
    let z = [0.0];
    // Grid row k must be at k·h.
    let e = r.push(0.05, true, &z, &z, &z, &z, &z, &z).unwrap_err();
    assert!(e.to_string().contains("t = 0.05"), "{e}");
    r.push(0.0, true, &z, &z, &z, &z, &z, &z).unwrap();
    // 0.1 up to rounding is sample 1.
    r.push(0.1 + 1e-15, true, &z, &z, &z, &z, &z, &z).unwrap();
    // A stop row lies strictly after the last grid row, before the next.
    assert!(r.push(0.05, false, &z, &z, &z, &z, &z, &z).is_err());
    assert!(r.push(0.25, false, &z, &z, &z, &z, &z, &z).is_err());
    assert!(r.push(f64::NAN, false, &z, &z, &z, &z, &z, &z).is_err());
    r.push(0.15, false, &z, &z, &z, &z, &z, &z).unwrap();
}

#[test]
fn trial_record_push_refuses_non_finite_values_naming_sample_and_joint() {
    let mut r = TrialRecord::new(grid4(), 2).unwrap();
    let z = [0.0, 0.0];
    r.push(0.0, true, &z, &z, &z, &z, &z, &z).unwrap();
    let e = r
        .push(0.1, true, &z, &[0.0, f64::NAN], &z, &z, &z, &z)
        .unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("qd") && msg.contains("sample 1") && msg.contains("joint 2"),
        "{msg}"
    );
    assert_eq!(r.len(), 1, "a refused row is not recorded");
}

#[test]
fn update_with_lead_two_after_an_overfull_record_does_not_panic() {
    // The reported case: 4 intervals, 6 rows pushed as grid rows, lead 2:
    // "range end index 5 out of range for slice of length 4".
    let grid = grid4();
    let z = Signal::zeros(5, 1);
    let reference = Reference::new(grid, z.clone(), z.clone(), z).unwrap();
    let mut law = LearningLaw::new(LearningSignal::D { gd: vec![1.0] });
    law.lead = 2;
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        let mut r = TrialRecord::new(grid, 1).unwrap();
        let v = [0.0];
        for k in 0..6 {
            let _ = r.push(0.1 * k as f64, true, &v, &v, &v, &v, &v, &v);
        }
        let mut ws = LawWorkspace::new(&law, &reference).unwrap();
        let mut u = Signal::zeros(4, 1);
        law.update(&r, &reference, &Signal::zeros(4, 1), &mut u, &mut ws)
    }));
    assert!(outcome.is_ok(), "update panicked");
    assert!(outcome.unwrap().is_ok());
}

#[test]
fn q_filter_padding_is_bounded_for_tiny_cutoffs() {
    let grid = TimeGrid::new(1e-3, 1000).unwrap();
    let z = Signal::zeros(1001, 1);
    let reference = Reference::new(grid, z.clone(), z.clone(), z).unwrap();
    // 1e-10 Hz asked for a 160 TB buffer (abort), 1e-300 Hz wrapped (panic).
    for cutoff_hz in [1e-10, 1e-300, 0.5] {
        let mut law = LearningLaw::new(LearningSignal::D { gd: vec![1.0] });
        law.q_filter = Some(QFilter { cutoff_hz });
        let r = catch_unwind(|| LawWorkspace::new(&law, &reference));
        let e = r.expect("no panic").unwrap_err().to_string();
        assert!(
            e.contains("q_filter.cutoff_hz") && e.contains("period"),
            "{e}"
        );
    }
    // One period of the cutoff inside the 1 s trial is accepted.
    let mut law = LearningLaw::new(LearningSignal::D { gd: vec![1.0] });
    law.q_filter = Some(QFilter { cutoff_hz: 1.0 });
    assert!(LawWorkspace::new(&law, &reference).is_ok());
}

#[test]
fn time_grid_from_duration_refuses_overflowing_interval_counts() {
    for (h, d) in [(1e-300, 1.0), (1e-3, 1e300), (f64::MIN_POSITIVE, 1.0)] {
        let r = catch_unwind(|| TimeGrid::from_duration(h, d).map(|g| g.samples()));
        assert!(r.expect("no panic").is_err(), "h {h} duration {d}");
    }
    assert!(
        catch_unwind(|| TimeGrid::new(1e-3, usize::MAX).map(|g| g.samples()))
            .expect("no panic")
            .is_err()
    );
}

#[test]
fn a_nan_error_row_never_counts_as_accurate() {
    let grid = grid4();
    let bounds = ConstraintBox::positions(vec![-1.0], vec![1.0]).unwrap();
    let mut r = TrialRecord::new(grid, 1).unwrap();
    let z = [0.0];
    let mut refused = false;
    for k in 0..5 {
        let e = if k == 2 { [f64::NAN] } else { [0.001] };
        refused |= r
            .push(0.1 * k as f64, true, &z, &z, &z, &z, &z, &e)
            .is_err();
    }
    r.finish(0.4, StopReason::Completed).unwrap();
    // Either the NaN never enters the record, or the metrics refuse it or
    // carry it; a NaN trial never counts as accurate.
    if !refused {
        if let Ok(m) = trial_metrics(&r, &bounds) {
            assert!(!m.is_accurate(0.1), "NaN trial counted as accurate: {m:?}");
        }
    }
    assert!(r.max_error_norm().is_nan() || refused);
}

#[test]
fn lead_two_divergent_law_is_not_called_convergent() {
    // Γ_d = 3000 with lead 2 under K_p = 100, K_d = 20, h = 1 ms: the
    // lifted matrix's diagonal is 1 + C_L A_d B_d ≈ −1.94, so its spectral
    // radius is ≥ 1.94 (|trace|/N) and the learning diverges.
    let mut law = LearningLaw::new(LearningSignal::D { gd: vec![3000.0] });
    law.lead = 2;
    let d = linearised_loop_diagnostic(&law, &[100.0], &[20.0], 1e-3).unwrap();
    assert!(d.predicts_divergence, "{d:?}");
    let w = d.warning().unwrap();
    assert!(w.contains("diverge") && !w.contains("converges"), "{w}");
}

#[test]
fn acceleration_law_default_lead_is_the_one_its_diagnostic_assumes() {
    // Paper eq. 3 relates u[k] to the acceleration it drives at t_k⁺:
    // lead 0.
    let law = LearningLaw::new(LearningSignal::Acceleration { ga: vec![0.5; 6] });
    assert_eq!(law.lead, 0);
    // With another lead eq. 3 does not apply; the diagnostic must not
    // claim a contraction.
    let mut led = law.clone();
    led.lead = 1;
    let robot = models::puma560();
    let grid = TimeGrid::new(0.1, 2).unwrap();
    let q = Signal::zeros(3, 6);
    let reference = Reference::new(grid, q.clone(), q.clone(), q).unwrap();
    let d = acceleration_diagnostic(&led, &robot, &robot, &reference).unwrap();
    assert!(!d.monotone, "{d:?}");
    assert!(d.warning().unwrap().contains("lead"), "{:?}", d.warning());
}

#[test]
fn trial_record_finish_refuses_a_stop_time_outside_the_trial() {
    let mut r = TrialRecord::new(grid4(), 1).unwrap();
    let z = [0.0];
    r.push(0.0, true, &z, &z, &z, &z, &z, &z).unwrap();
    r.push(0.1, true, &z, &z, &z, &z, &z, &z).unwrap();
    for t in [f64::NAN, f64::INFINITY, 0.05, 0.5] {
        assert!(r.finish(t, StopReason::Completed).is_err(), "S = {t}");
    }
    assert_eq!(r.stop_time(), 0.0, "a refused stop is not recorded");
    r.finish(0.1, StopReason::ErrorBound).unwrap();
    assert_eq!((r.stop_time(), r.reason()), (0.1, StopReason::ErrorBound));
}

#[test]
fn update_refuses_a_nan_input_naming_sample_and_joint() {
    let grid = grid4();
    let z = Signal::zeros(5, 2);
    let reference = Reference::new(grid, z.clone(), z.clone(), z).unwrap();
    let law = LearningLaw::new(LearningSignal::D { gd: vec![1.0; 2] });
    let mut ws = LawWorkspace::new(&law, &reference).unwrap();
    let mut rec = TrialRecord::new(grid, 2).unwrap();
    let v = [0.0; 2];
    rec.push(0.0, true, &v, &v, &v, &v, &v, &v).unwrap();
    let mut u0 = Signal::zeros(4, 2);
    u0.sample_mut(3)[1] = f64::NAN;
    let mut u = Signal::zeros(4, 2);
    let e = law
        .update(&rec, &reference, &u0, &mut u, &mut ws)
        .unwrap_err();
    assert!(
        e.to_string().contains("`u0`") && e.to_string().contains("sample 3 joint 2"),
        "{e}"
    );
    assert!(u.as_slice().iter().all(|x| *x == 0.0), "nothing changed");
}
