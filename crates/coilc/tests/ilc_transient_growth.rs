//! Classic linear transient-growth cases (Moore–Chen–Ahn; Longman/Bristow
//! `q/(q − 0.9)²`), driven through the library's `StopMonitor`,
//! `TrialRecord` and `LearningLaw`: P-type learning
//! `u_{l+1}[k] = u_l[k] + Γ e_l[k+1]` (the PD signal with `Γ_p = Γ`,
//! `Γ_d = 0`, lead 1) on a discrete SISO plant `x_{k+1} = A x_k + B u_k`,
//! `y_k = C x_k`, `x_0 = 0`, `y_d[k] = sin(2πk/N)`.
//!
//! A discrete plant has no continuous crossing: a trial stops at the first
//! sample where the rule fires, and that sample is the record's last row.

use coilc::ilc::{
    ConstraintBox, LawWorkspace, LearningLaw, LearningSignal, Method, StopMonitor, StopReason,
    StopRule, TrialRecord, Verdict,
};
use coilc::{Reference, Signal, TimeGrid};

struct Plant {
    a: [[f64; 2]; 2],
    b: [f64; 2],
    c: [f64; 2],
}

/// Moore, Chen & Ahn (2006): first Markov parameter `CB = 1`.
fn moore_chen_ahn() -> Plant {
    Plant {
        a: [[-0.8, -0.22], [1.0, 0.0]],
        b: [0.5, 1.0],
        c: [1.0, 0.5],
    }
}

/// `P(q) = q/(q − 0.9)²` in controllable canonical form: `CB = 1`, Markov
/// parameters `k·0.9^{k−1}` (DC gain 100).
fn bristow() -> Plant {
    Plant {
        a: [[1.8, -0.81], [1.0, 0.0]],
        b: [1.0, 0.0],
        c: [1.0, 0.0],
    }
}

struct Setup {
    reference: Reference,
    record: TrialRecord,
    law: LearningLaw,
    ws: LawWorkspace,
    u0: Signal,
    u: Signal,
}

impl Setup {
    /// The update between trials: `u ← law(record)`, in place.
    fn learn(&mut self) {
        self.law
            .update(
                &self.record,
                &self.reference,
                &self.u0,
                &mut self.u,
                &mut self.ws,
            )
            .unwrap();
    }
}

fn setup(n: usize, gain: f64) -> Setup {
    let grid = TimeGrid::new(1.0, n).unwrap();
    let w = 2.0 * std::f64::consts::PI / n as f64;
    let q = Signal::from_fn(n + 1, 1, |k, r| r[0] = (w * k as f64).sin());
    let reference =
        Reference::new(grid, q, Signal::zeros(n + 1, 1), Signal::zeros(n + 1, 1)).unwrap();
    let law = LearningLaw::new(LearningSignal::Pd {
        gp: vec![gain],
        gd: vec![0.0],
    });
    let ws = LawWorkspace::new(&law, &reference).unwrap();
    Setup {
        record: TrialRecord::new(grid, 1).unwrap(),
        reference,
        law,
        ws,
        u0: Signal::zeros(n, 1),
        u: Signal::zeros(n, 1),
    }
}

/// Runs one trial of `plant` under `s.u`, asking `monitor` at every sample.
fn run_trial(plant: &Plant, s: &mut Setup, monitor: &StopMonitor) {
    let n = s.reference.grid().intervals();
    s.record.clear();
    let mut x = [0.0f64; 2];
    for k in 0..=n {
        let y = plant.c[0] * x[0] + plant.c[1] * x[1];
        let e = s.reference.q().get(k, 0) - y;
        let uk = if k < n { s.u.get(k, 0) } else { 0.0 };
        s.record
            .push(k as f64, true, &[y], &[0.0], &[0.0], &[uk], &[uk], &[e])
            .unwrap();
        if let Verdict::Stop(reason) = monitor.check(k, &[y], &[0.0]).unwrap() {
            s.record.finish(k as f64, reason).unwrap();
            return;
        }
        if k < n {
            let a = &plant.a;
            x = [
                a[0][0] * x[0] + a[0][1] * x[1] + plant.b[0] * uk,
                a[1][0] * x[0] + a[1][1] * x[1] + plant.b[1] * uk,
            ];
        }
    }
    s.record.finish(n as f64, StopReason::Completed).unwrap();
}

struct Run {
    /// `sup_k |e_l[k]|` over the recorded samples, per trial.
    sup_error: Vec<f64>,
    /// Trial length `S_l` in samples.
    length: Vec<f64>,
    /// Largest one-sample change `max_k |e[k] − e[k−1]|`, per trial.
    max_step: Vec<f64>,
}

fn run(plant: &Plant, n: usize, gain: f64, rule: &StopRule, trials: usize) -> Run {
    let mut s = setup(n, gain);
    let monitor = StopMonitor::new(rule, &s.reference).unwrap();
    let mut out = Run {
        sup_error: vec![],
        length: vec![],
        max_step: vec![],
    };
    for _ in 0..trials {
        run_trial(plant, &mut s, &monitor);
        out.sup_error.push(s.record.max_error_norm());
        out.length.push(s.record.stop_time());
        let e = s.record.e().component(0);
        let m = s.record.len();
        out.max_step
            .push((1..m).map(|k| (e[k] - e[k - 1]).abs()).fold(0.0, f64::max));
        s.learn();
    }
    out
}

/// First trial whose sup error is below `tol`.
fn first_below(v: &[f64], tol: f64) -> Option<usize> {
    v.iter().position(|e| *e < tol)
}

/// First trial that ran the whole grid with sup error below `tol`.
fn first_full_below(r: &Run, n: usize, tol: f64) -> Option<usize> {
    (0..r.sup_error.len()).find(|&l| r.length[l] == n as f64 && r.sup_error[l] < tol)
}

fn peak(v: &[f64]) -> (f64, usize) {
    v.iter().enumerate().fold(
        (0.0, 0),
        |(m, at), (l, e)| if *e > m { (*e, l) } else { (m, at) },
    )
}

const EPS: f64 = 0.2;

#[test]
fn moore_chen_ahn_grows_two_orders_then_converges() {
    // Measured: sup|e_0| = 1, peak 195 at trial 97, below 1e-3 at trial 181.
    let r = run(&moore_chen_ahn(), 60, 1.5, &StopRule::Never, 400);
    let (p, at) = peak(&r.sup_error);
    assert!(
        (r.sup_error[0] - 1.0).abs() < 1e-12,
        "trial 0 has u = 0, so e = y_d"
    );
    // The asymptotic factor is |1 − Γ·CB| = 0.5 < 1, yet the error first
    // grows by two orders of magnitude (peak/initial > 100) and late
    // (after trial 20), the signature of transient growth.
    assert!(p / r.sup_error[0] > 100.0, "growth {}", p / r.sup_error[0]);
    assert!(at > 20, "peak at trial {at}");
    // ... and then converges: below 1e-3 within 250 trials, to rounding by 400.
    assert!(first_below(&r.sup_error, 1e-3).unwrap() <= 250);
    assert!(r.sup_error[399] < 1e-10, "{}", r.sup_error[399]);
}

#[test]
fn bristow_growth_depends_on_the_trial_length() {
    // N = 50. Measured: peak 1.9e11 at trial 13, below 1e-3 at trial 147.
    let r50 = run(&bristow(), 50, 0.5, &StopRule::Never, 200);
    let (p50, _) = peak(&r50.sup_error);
    assert!(
        p50 / r50.sup_error[0] > 1e9,
        "growth {}",
        p50 / r50.sup_error[0]
    );
    assert!(first_below(&r50.sup_error, 1e-3).unwrap() <= 160);

    // N = 100. Measured: peak 4.4e23 at trial 26; 1.7e7 at trial 200;
    // below 1e-2 only at trial 273. The lifted matrix is still triangular
    // with eigenvalues 0.5, so in exact arithmetic it converges, but no
    // physical system survives 1e23: within a 200-trial budget (more than
    // N = 50 needed) the error is still above 1e6.
    let r100 = run(&bristow(), 100, 0.5, &StopRule::Never, 300);
    let (p100, _) = peak(&r100.sup_error);
    assert!(p100 > 1e20, "peak {p100}");
    assert!(
        r100.sup_error[199] > 1e6,
        "trial 199: {}",
        r100.sup_error[199]
    );
    assert!(first_below(&r100.sup_error[..200], 1e-3).is_none());
    let late = first_below(&r100.sup_error, 1e-2).expect("converges eventually in f64");
    assert!(late > 250, "{late}");
}

/// BEA invariant: every row before the stop row is inside the tube, and the
/// stop row exceeds ε by at most that trial's largest one-sample change.
fn assert_bea_bounded(r: &Run) {
    for l in 0..r.sup_error.len() {
        assert!(
            r.sup_error[l] <= EPS + r.max_step[l] + 1e-12,
            "trial {l}: {} > ε + {}",
            r.sup_error[l],
            r.max_step[l]
        );
    }
}

fn bea_case(plant: &Plant, n: usize, gain: f64, budget: usize, bound: f64) -> Run {
    let bx = ConstraintBox::positions(vec![-10.0], vec![10.0]).unwrap();
    let rule = Method::Bea.stop_rule(&bx, EPS).unwrap();
    let mut s = setup(n, gain);
    let monitor = StopMonitor::new(&rule, &s.reference).unwrap();
    // Row-level check on trial 0: all rows but the last are inside the tube.
    run_trial(plant, &mut s, &monitor);
    assert_eq!(s.record.reason(), StopReason::ErrorBound);
    let m = s.record.len();
    assert!((0..m - 1).all(|k| s.record.e().get(k, 0).abs() < EPS));
    assert!(s.record.e().get(m - 1, 0).abs() >= EPS);

    let r = run(plant, n, gain, &rule, budget);
    assert_bea_bounded(&r);
    let (p, _) = peak(&r.sup_error);
    assert!(p < bound, "BEA error peaked at {p}");
    r
}

#[test]
fn bea_with_the_same_gain_never_grows() {
    // Measured with ε = 0.2 (trials until a full trial with sup|e| < 0.01;
    // standard ILC reaches 0.01 at trials 174, 139, 273):
    // MCA N = 60: 172 (peak 1.48); Bristow N = 50: 137 (peak 0.46);
    // Bristow N = 100: 275 (peak 0.47). BEA converges in all three, in
    // about as many trials as standard ILC, without the growth.
    let r = bea_case(&moore_chen_ahn(), 60, 1.5, 200, 2.0);
    assert!(first_full_below(&r, 60, 0.01).unwrap() <= 200);
    let r = bea_case(&bristow(), 50, 0.5, 150, 0.5);
    assert!(first_full_below(&r, 50, 0.01).unwrap() <= 150);
    let r = bea_case(&bristow(), 100, 0.5, 300, 0.5);
    let first = first_full_below(&r, 100, 0.01).unwrap();
    assert!((250..=300).contains(&first), "{first}");
}

#[test]
fn coilc_keeps_every_row_but_the_last_inside_the_box() {
    // Box ±1.5 around y_d = sin (margin 0.5). Measured: the first trials run
    // full length (u = 0 gives y = 0), later ones are cut at the box while
    // the error grows; full trials with sup|e| < 0.01 at 174, 138, 276.
    let bx = ConstraintBox::positions(vec![-1.5], vec![1.5]).unwrap();
    let rule = Method::Coilc.stop_rule(&bx, EPS).unwrap();
    for (plant, n, gain, budget) in [
        (moore_chen_ahn(), 60, 1.5, 200),
        (bristow(), 50, 0.5, 150),
        (bristow(), 100, 0.5, 300),
    ] {
        let mut s = setup(n, gain);
        let monitor = StopMonitor::new(&rule, &s.reference).unwrap();
        let mut stopped = 0;
        let mut done = None;
        for l in 0..budget {
            run_trial(&plant, &mut s, &monitor);
            let m = s.record.len();
            assert!(
                (0..m - 1).all(|k| s.record.q().get(k, 0).abs() < 1.5),
                "trial {l}"
            );
            if s.record.reason().is_completed() {
                if done.is_none() && s.record.max_error_norm() < 0.01 {
                    done = Some(l);
                }
            } else {
                stopped += 1;
                assert!(matches!(
                    s.record.reason(),
                    StopReason::PositionMin(0) | StopReason::PositionMax(0)
                ));
            }
            s.learn();
        }
        assert!(stopped > 0, "the box must cut some trials short");
        assert!(
            done.is_some(),
            "N = {n}: no accurate full trial in {budget}"
        );
    }
}
