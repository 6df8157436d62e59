//! The update law (paper eqs. 2, 8, 14; docs/discrete-time.md): closed forms for truncation, γ/u₀, lead,
//! signals, model-based weighting, the Q-filter and the clamp.

use coilc::ilc::{
    LawWorkspace, LearningLaw, LearningSignal, LearningState, QFilter, StopReason, TrialRecord,
    Weighting,
};
use coilc::{models, Error, Reference, Signal, TimeGrid};

const N: usize = 20;
const H: f64 = 0.01;

/// Reference with known closed forms: q_d = sin(k/7) + j, q̇_d = cos(k/5) − j,
/// q̈_d = 0.1·k·(j+1).
fn reference(dof: usize) -> Reference {
    let grid = TimeGrid::new(H, N).unwrap();
    let s = N + 1;
    let q = Signal::from_fn(s, dof, |k, r| {
        for (j, v) in r.iter_mut().enumerate() {
            *v = (k as f64 / 7.0).sin() + j as f64;
        }
    });
    let qd = Signal::from_fn(s, dof, |k, r| {
        for (j, v) in r.iter_mut().enumerate() {
            *v = (k as f64 / 5.0).cos() - j as f64;
        }
    });
    let qdd = Signal::from_fn(s, dof, |k, r| {
        for (j, v) in r.iter_mut().enumerate() {
            *v = 0.1 * k as f64 * (j + 1) as f64;
        }
    });
    Reference::new(grid, q, qd, qdd).unwrap()
}

/// A record with grid rows 0..=last, measured q = q_d − eq(k, j),
/// q̇ = q̇_d − ev(k, j), q̈ = q̈_d − ea(k, j), and optionally a non-grid stop row
/// full of garbage (1e6 errors) that the law must ignore.
fn record(
    r: &Reference,
    last: usize,
    stop_row: bool,
    eq: impl Fn(usize, usize) -> f64,
    ev: impl Fn(usize, usize) -> f64,
    ea: impl Fn(usize, usize) -> f64,
) -> TrialRecord {
    let dof = r.dof();
    let mut rec = TrialRecord::new(r.grid(), dof).unwrap();
    let z = vec![0.0; dof];
    for k in 0..=last {
        let q: Vec<f64> = (0..dof).map(|j| r.q().get(k, j) - eq(k, j)).collect();
        let v: Vec<f64> = (0..dof).map(|j| r.qd().get(k, j) - ev(k, j)).collect();
        let a: Vec<f64> = (0..dof).map(|j| r.qdd().get(k, j) - ea(k, j)).collect();
        let e: Vec<f64> = (0..dof).map(|j| eq(k, j)).collect();
        rec.push(r.grid().time(k), true, &q, &v, &a, &z, &z, &e)
            .unwrap();
    }
    if stop_row {
        let t = r.grid().time(last) + 0.4 * H;
        let big = vec![1e6; dof];
        rec.push(t, false, &big, &big, &big, &z, &z, &big).unwrap();
        rec.finish(t, StopReason::PositionMax(0)).unwrap();
    } else {
        rec.finish(r.grid().time(last), StopReason::Completed)
            .unwrap();
    }
    rec
}

fn ramp(dof: usize, f: impl Fn(usize, usize) -> f64) -> Signal {
    Signal::from_fn(N, dof, |k, row| {
        for (j, v) in row.iter_mut().enumerate() {
            *v = f(k, j);
        }
    })
}

fn update(law: &LearningLaw, rec: &TrialRecord, r: &Reference, u0: &Signal, u: &mut Signal) {
    let mut ws = LawWorkspace::new(law, r).unwrap();
    law.update(rec, r, u0, u, &mut ws).unwrap();
}

#[test]
fn pd_update_with_forgetting_and_truncation_matches_closed_form() {
    let r = reference(2);
    let last = 11; // K: the trial stopped between t_11 and t_12
    let eq = |k: usize, j: usize| 0.01 * (k as f64 + 1.0) * (j as f64 + 1.0);
    let ev = |k: usize, j: usize| 0.1 * ((k * (j + 2)) as f64).sin();
    let rec = record(&r, last, true, eq, ev, |_, _| 0.0);
    let (gp, gd, gamma) = ([3.0, 5.0], [0.7, 0.2], 0.25);
    let mut law = LearningLaw::new(LearningSignal::Pd {
        gp: gp.to_vec(),
        gd: gd.to_vec(),
    });
    law.gamma = gamma;
    let ul = ramp(2, |k, j| 1.0 + 0.1 * k as f64 - j as f64);
    let u0 = ramp(2, |k, j| -0.5 + 0.02 * (k * j) as f64);
    let mut u = ul.clone();
    update(&law, &rec, &r, &u0, &mut u);
    for k in 0..N {
        for j in 0..2 {
            // u* from sample k + 1 while k + 1 ≤ K (k < K), then 0 (docs/discrete-time.md); the
            // garbage stop row never enters.
            let star = if k < last {
                gp[j] * eq(k + 1, j) + gd[j] * ev(k + 1, j)
            } else {
                0.0
            };
            let want = (1.0 - gamma) * ul.get(k, j) + gamma * u0.get(k, j) + star;
            assert!((u.get(k, j) - want).abs() < 1e-13, "k {k} j {j}");
        }
    }
}

#[test]
fn after_a_stop_the_input_keeps_its_value_with_gamma_zero() {
    let r = reference(1);
    let rec = record(&r, 4, true, |_, _| 0.3, |_, _| 0.3, |_, _| 0.3);
    let law = LearningLaw::new(LearningSignal::D { gd: vec![2.0] });
    let ul = ramp(1, |k, _| k as f64);
    let mut u = ul.clone();
    update(&law, &rec, &r, &Signal::zeros(N, 1), &mut u);
    for k in 0..N {
        let want = ul.get(k, 0) + if k < 4 { 0.6 } else { 0.0 };
        assert!((u.get(k, 0) - want).abs() < 1e-14, "k {k}");
    }
}

#[test]
fn lead_shifts_the_signal() {
    let r = reference(1);
    // A single velocity-error spike at sample 9.
    let ev = |k: usize, _: usize| if k == 9 { 1.0 } else { 0.0 };
    let rec = record(&r, N, false, |_, _| 0.0, ev, |_, _| 0.0);
    for lead in 0..4 {
        let mut law = LearningLaw::new(LearningSignal::D { gd: vec![4.0] });
        law.lead = lead;
        let mut u = Signal::zeros(N, 1);
        update(&law, &rec, &r, &Signal::zeros(N, 1), &mut u);
        for k in 0..N {
            let want = if k + lead == 9 { 4.0 } else { 0.0 };
            assert_eq!(u.get(k, 0), want, "lead {lead} k {k}");
        }
    }
    // A lead past the end: the last samples get nothing (k + lead > K = N).
    let rec = record(&r, N, false, |_, _| 0.0, |_, _| 1.0, |_, _| 0.0);
    let mut law = LearningLaw::new(LearningSignal::D { gd: vec![1.0] });
    law.lead = 3;
    let mut u = Signal::zeros(N, 1);
    update(&law, &rec, &r, &Signal::zeros(N, 1), &mut u);
    let learned: Vec<usize> = (0..N).filter(|&k| u.get(k, 0) != 0.0).collect();
    assert_eq!(learned, (0..=N - 3).collect::<Vec<_>>());
}

#[test]
fn acceleration_signal_uses_the_recorded_acceleration() {
    let r = reference(2);
    let ea = |k: usize, j: usize| (k as f64 - 3.0) * (j as f64 + 0.5);
    let rec = record(&r, N, false, |_, _| 9.0, |_, _| 9.0, ea);
    let mut law = LearningLaw::new(LearningSignal::Acceleration { ga: vec![0.5, 2.0] });
    law.lead = 0;
    let mut u = Signal::zeros(N, 2);
    update(&law, &rec, &r, &Signal::zeros(N, 2), &mut u);
    for k in 0..N {
        assert!((u.get(k, 0) - 0.5 * ea(k, 0)).abs() < 1e-12);
        assert!((u.get(k, 1) - 2.0 * ea(k, 1)).abs() < 1e-12);
    }
}

#[test]
fn model_based_weighting_is_the_mass_matrix_at_the_measured_q() {
    // Planar 2R with tip masses: closed-form
    // M = [[(m1+m2)l1² + m2l2² + 2m2l1l2c2, m2l2² + m2l1l2c2], [·, m2l2²]].
    let (l1, l2, m1, m2) = (0.7, 0.4, 2.0, 1.5);
    let model = models::planar_2r(l1, l2, m1, m2);
    let r = reference(2);
    let ev = |k: usize, j: usize| 0.1 + 0.01 * k as f64 - 0.2 * j as f64;
    let eq = |k: usize, j: usize| 0.05 * (k as f64).cos() + 0.1 * j as f64;
    let rec = record(&r, 15, false, eq, ev, |_, _| 0.0);
    let gd = [3.0, 2.0];
    let mut law = LearningLaw::new(LearningSignal::D { gd: gd.to_vec() });
    law.weighting = Weighting::ModelBased;
    assert!(matches!(
        LawWorkspace::new(&law, &r),
        Err(Error::InvalidParameter { ref name, .. }) if name == "weighting"
    ));
    let mut ws = LawWorkspace::with_estimate(&law, &r, &model).unwrap();
    let mut u = Signal::zeros(N, 2);
    law.update(&rec, &r, &Signal::zeros(N, 2), &mut u, &mut ws)
        .unwrap();
    for k in 0..N {
        if k + 1 > 15 {
            assert_eq!(u.sample(k), &[0.0, 0.0]);
            continue;
        }
        let q2 = rec.q().get(k + 1, 1);
        let c2 = q2.cos();
        let m11 = (m1 + m2) * l1 * l1 + m2 * l2 * l2 + 2.0 * m2 * l1 * l2 * c2;
        let m12 = m2 * l2 * l2 + m2 * l1 * l2 * c2;
        let m22 = m2 * l2 * l2;
        let s = [gd[0] * ev(k + 1, 0), gd[1] * ev(k + 1, 1)];
        let want = [m11 * s[0] + m12 * s[1], m12 * s[0] + m22 * s[1]];
        for j in 0..2 {
            assert!((u.get(k, j) - want[j]).abs() < 1e-12, "k {k} j {j}");
        }
    }
}

/// Runs only the Q-filter (zero error, γ = 0) on `u`.
fn filtered(u: &Signal, cutoff_hz: f64, last: usize) -> Signal {
    let grid = TimeGrid::new(1e-3, u.samples()).unwrap();
    let s = grid.samples();
    let r = Reference::new(
        grid,
        Signal::zeros(s, 1),
        Signal::zeros(s, 1),
        Signal::zeros(s, 1),
    )
    .unwrap();
    let mut rec = TrialRecord::new(grid, 1).unwrap();
    for k in 0..=last {
        rec.push(
            grid.time(k),
            true,
            &[0.0],
            &[0.0],
            &[0.0],
            &[0.0],
            &[0.0],
            &[0.0],
        )
        .unwrap();
    }
    let mut law = LearningLaw::new(LearningSignal::D { gd: vec![1.0] });
    law.q_filter = Some(QFilter { cutoff_hz });
    let mut ws = LawWorkspace::new(&law, &r).unwrap();
    let mut out = u.clone();
    law.update(&rec, &r, &Signal::zeros(u.samples(), 1), &mut out, &mut ws)
        .unwrap();
    out
}

#[test]
fn q_filter_has_zero_phase() {
    // 2 Hz sinusoid sampled at 1 kHz over 1 s, filter cutoff 20 Hz: the
    // forward–backward pass must not move the peaks (a single pass of a
    // 2nd-order Butterworth would delay by about √2/(2π·20) s ≈ 11 ms).
    let n = 1000;
    let u = Signal::from_fn(n, 1, |k, r| {
        r[0] = (2.0 * std::f64::consts::PI * 2.0 * k as f64 * 1e-3).sin()
    });
    let f = filtered(&u, 20.0, n);
    let argmax = |s: &Signal, range: std::ops::Range<usize>| {
        range
            .max_by(|&a, &b| s.get(a, 0).total_cmp(&s.get(b, 0)))
            .unwrap()
    };
    assert_eq!(argmax(&u, 0..500), 125);
    assert_eq!(argmax(&f, 0..500), 125);
    assert_eq!(argmax(&f, 500..1000), 625);
    // Gain at 2 Hz of |H|² is 1/(1 + (2/20)⁴) ≈ 0.9999: amplitude kept.
    assert!((f.get(125, 0) - 1.0).abs() < 1e-3);
    // A 200 Hz component is removed: |H(200 Hz)|² = 1/(1 + 10⁴) ≈ 1e-4.
    let hf = Signal::from_fn(n, 1, |k, r| {
        r[0] = (2.0 * std::f64::consts::PI * 200.0 * k as f64 * 1e-3).sin()
    });
    let g = filtered(&hf, 20.0, n);
    let mid = (100..900).map(|k| g.get(k, 0).abs()).fold(0.0, f64::max);
    assert!(mid < 1e-3, "{mid}");
}

#[test]
fn q_filter_passes_constants_and_leaves_the_unexecuted_input_alone() {
    let n = 300;
    let u = Signal::from_fn(n, 1, |k, r| r[0] = if k < 200 { 0.8 } else { 5.0 });
    // Executed range 0..=149: the constant 0.8 passes, edges included, and
    // samples 150.. keep their values (γ = 0, u* = 0).
    let f = filtered(&u, 10.0, 149);
    for k in 0..n {
        assert!(
            (f.get(k, 0) - u.get(k, 0)).abs() < 1e-12,
            "k {k}: {}",
            f.get(k, 0)
        );
    }
}

#[test]
fn clamp_limits_the_whole_input_after_filtering() {
    let r = reference(2);
    let rec = record(&r, N, false, |_, _| 0.0, |k, _| k as f64, |_, _| 0.0);
    let mut law = LearningLaw::new(LearningSignal::D {
        gd: vec![1.0, -1.0],
    });
    law.torque_limit = Some(vec![5.0, 3.0]);
    let ul = ramp(2, |k, _| if k == 19 { 100.0 } else { 0.0 });
    let mut u = ul.clone();
    update(&law, &rec, &r, &Signal::zeros(N, 2), &mut u);
    for k in 0..N {
        let raw0 = ul.get(k, 0) + (k + 1) as f64;
        let raw1 = ul.get(k, 1) - (k + 1) as f64;
        assert_eq!(u.get(k, 0), raw0.clamp(-5.0, 5.0), "k {k}");
        assert_eq!(u.get(k, 1), raw1.clamp(-3.0, 3.0), "k {k}");
    }
}

#[test]
fn validation_names_the_field() {
    let name = |law: &LearningLaw| match law.validate(2).unwrap_err() {
        Error::InvalidParameter { name, .. } => name,
        Error::DimensionMismatch { argument, .. } => argument.to_string(),
        Error::NonFinite { argument, .. } => argument.to_string(),
        e => panic!("{e}"),
    };
    let mut law = LearningLaw::new(LearningSignal::D { gd: vec![1.0] });
    assert_eq!(name(&law), "gd");
    law.signal = LearningSignal::Pd {
        gp: vec![1.0, f64::NAN],
        gd: vec![1.0, 1.0],
    };
    assert_eq!(name(&law), "gp");
    law.signal = LearningSignal::D { gd: vec![1.0, 1.0] };
    law.gamma = 1.0;
    assert_eq!(name(&law), "gamma");
    law.gamma = 0.0;
    law.q_filter = Some(QFilter { cutoff_hz: -1.0 });
    assert_eq!(name(&law), "q_filter.cutoff_hz");
    law.q_filter = None;
    law.torque_limit = Some(vec![1.0, 0.0]);
    assert_eq!(name(&law), "torque_limit");
    law.torque_limit = None;
    assert!(law.validate(2).is_ok());
    // Nyquist: 1/(2h) = 50 Hz for h = 10 ms.
    law.q_filter = Some(QFilter { cutoff_hz: 50.0 });
    assert!(LawWorkspace::new(&law, &reference(2))
        .unwrap_err()
        .to_string()
        .contains("Nyquist"));
}

#[test]
fn update_refuses_bad_shapes() {
    let r = reference(2);
    let law = LearningLaw::new(LearningSignal::D { gd: vec![1.0, 1.0] });
    let mut ws = LawWorkspace::new(&law, &r).unwrap();
    let rec = record(&r, 5, false, |_, _| 0.0, |_, _| 0.0, |_, _| 0.0);
    let mut short = Signal::zeros(N - 1, 2);
    let e = law
        .update(&rec, &r, &Signal::zeros(N, 2), &mut short, &mut ws)
        .unwrap_err();
    assert!(
        matches!(e, Error::DimensionMismatch { argument: "u", .. }),
        "{e}"
    );
    let empty = TrialRecord::new(r.grid(), 2).unwrap();
    let mut u = Signal::zeros(N, 2);
    assert!(law
        .update(&empty, &r, &Signal::zeros(N, 2), &mut u, &mut ws)
        .is_err());
    // A workspace built for another Q-filter, or a law edited into bad
    // shape after the workspace was built, is refused (no panic).
    let mut filtered = law.clone();
    filtered.q_filter = Some(QFilter { cutoff_hz: 5.0 });
    let e = filtered
        .update(&rec, &r, &Signal::zeros(N, 2), &mut u, &mut ws)
        .unwrap_err();
    assert!(e.to_string().contains("workspace"), "{e}");
    let mut short_gain = law.clone();
    short_gain.signal = LearningSignal::D { gd: vec![1.0] };
    let e = short_gain
        .update(&rec, &r, &Signal::zeros(N, 2), &mut u, &mut ws)
        .unwrap_err();
    assert!(
        matches!(e, Error::DimensionMismatch { argument: "gd", .. }),
        "{e}"
    );
    // A NaN cannot enter a record: push refuses it, naming sample and joint.
    let mut bad = TrialRecord::new(r.grid(), 2).unwrap();
    let z = [0.0; 2];
    bad.push(0.0, true, &z, &z, &z, &z, &z, &z).unwrap();
    let e = bad
        .push(H, true, &z, &[0.0, f64::NAN], &z, &z, &z, &z)
        .unwrap_err();
    assert!(e.to_string().contains("sample 1 joint 2"), "{e}");
    // A finite record whose learning signal overflows is refused the same way.
    let huge = record(
        &r,
        5,
        false,
        |_, _| 0.0,
        |k, j| if k == 3 && j == 1 { f64::MAX } else { 0.0 },
        |_, _| 0.0,
    );
    let mut strong = law.clone();
    strong.signal = LearningSignal::D { gd: vec![10.0; 2] };
    let e = strong
        .update(&huge, &r, &Signal::zeros(N, 2), &mut u, &mut ws)
        .unwrap_err();
    assert!(e.to_string().contains("sample 3 joint 2"), "{e}");
}

#[test]
fn learning_state_keeps_the_input() {
    let u = ramp(2, |k, j| k as f64 * 0.5 - j as f64);
    let law = LearningLaw::new(LearningSignal::D { gd: vec![1.0; 2] });
    let grid = TimeGrid::new(H, N).unwrap();
    let s = LearningState::new(7, &u, &law, grid).unwrap();
    assert_eq!((s.trial(), s.dof(), s.grid()), (7, 2, grid));
    assert_eq!(s.input().unwrap(), u);
    assert!(LearningState::new(7, &u, &law, TimeGrid::new(H, N + 1).unwrap()).is_err());
}
