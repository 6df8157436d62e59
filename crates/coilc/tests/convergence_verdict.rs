//! The convergence verdict (`coilc::ilc::convergence`) against what the
//! simulated trials actually do, over random arms and laws.
//!
//! Each case: a random 2–4-link DH arm (or a perturbed PUMA 560), an
//! estimate with every link mass off by up to ±40 % (and a payload the
//! estimate does not know), random computed-torque gains, and a random
//! D or PD law (constant or model-based weighting, lead 0–3, with or
//! without a Q-filter, γ = 0 or 0.05, gains from gentle to aggressive),
//! on a short rest-to-rest trajectory. Standard ILC runs `TRIALS` trials
//! on the simulator; the run is classified like the verdict:
//!
//! - `diverged`: the simulated state became non-finite, or the last trial's
//!   `sup ‖e‖₂` is at least `DIVERGENCE_FACTOR` (10) times the first's;
//! - `grew`: some trial's error is at least `GROWTH_FACTOR` (1.1) times the
//!   first's;
//! - `no growth`: otherwise.
//!
//! CI runs `VERDICT_CASES` (default 20) cases; the full validation is
//! `COILC_VERDICT_CASES=120 cargo test -p coilc --test convergence_verdict
//! -- --nocapture`, which prints the confusion table.

use coilc::ilc::convergence::{
    verdict_for, VerdictCase, VerdictKind, DIVERGENCE_FACTOR, GROWTH_FACTOR,
};
use coilc::ilc::{ConstraintBox, LearningLaw, LearningSignal, QFilter, StopRule, Weighting};
use coilc::sim::{run_ilc, ComputedTorque, IlcSettings, SimConfig, Simulator};
use coilc::trajectory::Waypoints;
use coilc::{models, DhConvention, DhRow, LinkSpec, Model, ModelBuilder, Signal, TimeGrid};

const TRIALS: usize = 15;
const VERDICT_CASES: usize = 20;

/// SplitMix64: reproducible cases without a dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
    fn log_range(&mut self, lo: f64, hi: f64) -> f64 {
        (lo.ln() + (hi.ln() - lo.ln()) * self.next()).exp()
    }
    fn pick(&mut self, n: usize) -> usize {
        ((self.next() * n as f64) as usize).min(n - 1)
    }
}

/// A random DH arm and its estimate (masses scaled per link).
fn random_arm(rng: &mut Rng) -> (Model, Model) {
    let dof = 2 + rng.pick(3);
    let mut links = Vec::new();
    let mut scales = Vec::new();
    for i in 0..dof {
        let a = rng.range(0.15, 0.5);
        let alpha = [
            0.0,
            std::f64::consts::FRAC_PI_2,
            -std::f64::consts::FRAC_PI_2,
        ][rng.pick(3)];
        let d = if i == 0 { 0.0 } else { rng.range(0.0, 0.15) };
        let m = rng.range(0.5, 4.0);
        let i_c = m * a * a / 12.0 + 0.01;
        links.push((a, alpha, d, m, i_c));
        scales.push(rng.range(0.6, 1.4));
    }
    let build = |scale: &[f64]| {
        let mut b = ModelBuilder::new("random", DhConvention::Standard).gravity([0.0, 0.0, -9.81]);
        for (i, &(a, alpha, d, m, ic)) in links.iter().enumerate() {
            let s = scale[i];
            b = b.link(
                LinkSpec::revolute(
                    format!("l{i}"),
                    DhRow {
                        a,
                        alpha,
                        d,
                        ..DhRow::default()
                    },
                )
                .with_inertial(
                    m * s,
                    [-a / 2.0, 0.0, 0.0],
                    [[ic * s, 0.0, 0.0], [0.0, ic * s, 0.0], [0.0, 0.0, ic * s]],
                ),
            );
        }
        b.build().expect("random arm is valid")
    };
    let truth = build(&vec![1.0; dof]);
    let payload = rng.range(0.0, 1.0);
    let truth = truth.with_payload(payload, [0.0; 3]).unwrap();
    (truth, build(&scales))
}

/// The PUMA 560 with a payload, estimated without it.
fn puma(rng: &mut Rng) -> (Model, Model) {
    let est = models::puma560().with_friction(false);
    let truth = est
        .with_payload(rng.range(0.5, 3.0), [0.0, 0.0, 0.05])
        .unwrap();
    (truth, est)
}

struct Case {
    truth: Model,
    estimate: Model,
    controller: ComputedTorque,
    law: LearningLaw,
    reference: coilc::Reference,
    label: String,
}

fn random_case(seed: u64) -> Case {
    let mut rng = Rng(seed);
    let (truth, estimate) = if rng.pick(8) == 0 {
        puma(&mut rng)
    } else {
        random_arm(&mut rng)
    };
    let dof = truth.dof();
    let wn: Vec<f64> = (0..dof).map(|_| rng.log_range(5.0, 30.0)).collect();
    let zeta: Vec<f64> = (0..dof).map(|_| rng.range(0.5, 1.2)).collect();
    let controller = ComputedTorque::from_bandwidth(&wn, &zeta).unwrap();
    let gd_ratio = rng.log_range(0.2, 4.0);
    let gd: Vec<f64> = controller.kd.iter().map(|k| gd_ratio * k).collect();
    let pd = rng.pick(2) == 0;
    let signal = if pd {
        let r = rng.range(0.0, 1.5);
        LearningSignal::Pd {
            gp: controller.kp.iter().map(|k| r * k).collect(),
            gd,
        }
    } else {
        LearningSignal::D { gd }
    };
    let mut law = LearningLaw::new(signal);
    law.weighting = if rng.pick(2) == 0 {
        Weighting::ModelBased
    } else {
        Weighting::Constant
    };
    // Constant weighting: gains in N·m per unit of signal, scaled by each
    // joint's estimated inertia at the start, as a user would set them.
    let q_start: Vec<f64> = (0..dof).map(|_| rng.range(-0.5, 0.5)).collect();
    if law.weighting == Weighting::Constant {
        let m = estimate.mass_matrix(&q_start).unwrap();
        let scale = |g: &mut Vec<f64>| {
            for (j, v) in g.iter_mut().enumerate() {
                *v *= m[(j, j)];
            }
        };
        match &mut law.signal {
            LearningSignal::D { gd } => scale(gd),
            LearningSignal::Pd { gp, gd } => {
                scale(gp);
                scale(gd);
            }
            LearningSignal::Acceleration { .. } => unreachable!(),
        }
    }
    law.lead = [1, 1, 1, 0, 2, 3][rng.pick(6)];
    if rng.pick(2) == 0 {
        law.q_filter = Some(QFilter {
            cutoff_hz: rng.log_range(1.5, 25.0),
        });
    }
    if rng.pick(5) == 0 {
        law.gamma = 0.05;
    }
    let t = rng.range(0.5, 1.0);
    let grid = TimeGrid::new(1e-3, (t * 1000.0).round() as usize).unwrap();
    let q0 = q_start;
    let q1: Vec<f64> = q0.iter().map(|q| q + rng.range(-0.8, 0.8)).collect();
    let reference = Waypoints {
        times: vec![0.0, 0.5 * grid.duration(), grid.duration()],
        positions: vec![q0.clone(), q1, q0],
    }
    .sample(grid)
    .unwrap();
    let label = format!(
        "seed {seed}: {dof} joints, {} ×{gd_ratio:.2}, {:?}, lead {}, Q {:?}, γ {}",
        law.signal.name(),
        law.weighting,
        law.lead,
        law.q_filter.map(|f| f.cutoff_hz),
        law.gamma
    );
    Case {
        truth,
        estimate,
        controller,
        law,
        reference,
        label,
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Observed {
    NoGrowth,
    Grew,
    Diverged,
}

/// What standard ILC does on the simulator, and its per-trial errors.
fn observe(c: &Case) -> (Observed, Vec<f64>) {
    let dof = c.truth.dof();
    let mut sim = Simulator::new(
        c.truth.clone(),
        c.estimate.clone(),
        c.controller.clone(),
        SimConfig::default(),
    )
    .unwrap();
    let bounds = ConstraintBox::positions(vec![-1e3; dof], vec![1e3; dof]).unwrap();
    let settings = IlcSettings::new(StopRule::Never, c.law.clone(), bounds, 1e-12, TRIALS)
        .unwrap()
        .with_stop_when_accurate(false);
    let u0 = Signal::zeros(c.reference.grid().intervals(), dof);
    match run_ilc(&mut sim, &c.reference, &settings, &u0, |_, _, _, _| {}) {
        Err(_) => (Observed::Diverged, Vec::new()),
        Ok(out) => {
            let e: Vec<f64> = out.trials.iter().map(|m| m.max_error_norm).collect();
            let e0 = e[0].max(1e-12);
            let peak = e.iter().cloned().fold(0.0, f64::max);
            let class =
                if !e.iter().all(|x| x.is_finite()) || e[e.len() - 1] >= DIVERGENCE_FACTOR * e0 {
                    Observed::Diverged
                } else if peak >= GROWTH_FACTOR * e0 {
                    Observed::Grew
                } else {
                    Observed::NoGrowth
                };
            (class, e)
        }
    }
}

fn predict(c: &Case) -> coilc::ilc::convergence::ConvergenceVerdict {
    let u0 = Signal::zeros(c.reference.grid().intervals(), c.truth.dof());
    let case = VerdictCase {
        law: &c.law,
        estimate: &c.estimate,
        controller: &c.controller,
        reference: &c.reference,
        u0: &u0,
        initial_error: None,
        trials: TRIALS,
    };
    verdict_for(&case, "the simulated arm", &c.truth).unwrap()
}

#[test]
fn verdict_agrees_with_the_simulated_trials() {
    let cases: usize = std::env::var("COILC_VERDICT_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(VERDICT_CASES);
    // rows: predicted monotone / transient / diverges; columns: observed.
    let mut table = [[0usize; 3]; 3];
    let mut bad = Vec::new();
    let mut missed = Vec::new();
    for i in 0..cases {
        let c = random_case(1000 + i as u64);
        let v = predict(&c);
        let (obs, e) = observe(&c);
        let row = v.kind as usize;
        let col = obs as usize;
        table[row][col] += 1;
        let agree = row == col;
        if std::env::var_os("COILC_VERDICT_VERBOSE").is_some() {
            println!(
                "case {}: {} ×{:.3} / {obs:?}",
                c.label,
                v.kind.as_str(),
                v.growth
            );
        }
        if !agree {
            bad.push(format!(
                "{}: predicted {} (×{:.3}), observed {obs:?} (errors {:?}); predicted {:?}",
                c.label,
                v.kind.as_str(),
                v.growth,
                e.iter().map(|x| format!("{x:.3e}")).collect::<Vec<_>>(),
                v.predicted_errors
                    .iter()
                    .map(|x| format!("{x:.3e}"))
                    .collect::<Vec<_>>()
            ));
        }
        // The hard requirements, per case.
        if v.kind == VerdictKind::Monotone && obs != Observed::NoGrowth {
            missed.push(c.label.clone());
        }
    }
    let agree: usize = (0..3).map(|i| table[i][i]).sum();
    println!(
        "verdict (rows) vs simulated standard ILC over {TRIALS} trials (columns), {cases} cases"
    );
    println!(
        "{:>18} {:>10} {:>10} {:>10}",
        "", "no growth", "grew", "diverged"
    );
    for (name, row) in ["monotone", "transient growth", "diverges"]
        .iter()
        .zip(table)
    {
        println!("{name:>18} {:>10} {:>10} {:>10}", row[0], row[1], row[2]);
    }
    println!("agreement {agree}/{cases}");
    for b in &bad {
        println!("disagree: {b}");
    }
    assert!(
        missed.is_empty(),
        "called monotone, but the run grew: {missed:?}"
    );
    assert_eq!(
        table[VerdictKind::Diverges as usize][Observed::NoGrowth as usize],
        0,
        "a run that did not grow was called divergent:\n{}",
        bad.join("\n")
    );
    assert!(
        agree as f64 >= 0.9 * cases as f64,
        "agreement {agree}/{cases} < 90 %:\n{}",
        bad.join("\n")
    );
}

/// A gravity-free planar 2R arm (point masses) and a reference resting at
/// `q` for `n` samples.
fn resting(q: [f64; 2], n: usize) -> (Model, coilc::Reference) {
    let arm = scaled(1.0);
    let grid = TimeGrid::new(1e-3, n).unwrap();
    let qs = Signal::from_fn(n + 1, 2, |_, r| r.copy_from_slice(&q));
    let z = Signal::zeros(n + 1, 2);
    (arm, coilc::Reference::new(grid, qs, z.clone(), z).unwrap())
}

/// The gravity-free planar 2R arm of [`resting`] with every mass and
/// inertia scaled by `c`.
fn scaled(c: f64) -> Model {
    ModelBuilder::new("flat", DhConvention::Standard)
        .gravity([0.0, 0.0, 0.0])
        .link(
            LinkSpec::revolute(
                "l1",
                DhRow {
                    a: 0.5,
                    ..DhRow::default()
                },
            )
            .with_inertial(
                2.0 * c,
                [-0.25, 0.0, 0.0],
                [
                    [0.01 * c, 0.0, 0.0],
                    [0.0, 0.02 * c, 0.0],
                    [0.0, 0.0, 0.03 * c],
                ],
            ),
        )
        .link(
            LinkSpec::revolute(
                "l2",
                DhRow {
                    a: 0.4,
                    ..DhRow::default()
                },
            )
            .with_inertial(
                1.0 * c,
                [-0.2, 0.0, 0.0],
                [
                    [0.01 * c, 0.0, 0.0],
                    [0.0, 0.02 * c, 0.0],
                    [0.0, 0.0, 0.02 * c],
                ],
            ),
        )
        .build()
        .unwrap()
}

#[test]
fn linearisation_at_rest_is_the_feedback_through_m_inverse_m_hat() {
    use coilc::ilc::convergence::LinearisedLoop;
    let (truth, reference) = resting([0.3, 0.9], 10);
    let ct = ComputedTorque {
        kp: vec![100.0, 64.0],
        kd: vec![20.0, 16.0],
    };
    // Exact estimate: ë = −K_p e − K_d ė.
    // Estimate with every inertia ×c, at rest without gravity: ∂_q τ_id = 0
    // and the Coriolis term is quadratic in q̇, so A21 = −c K_p, A22 = −c K_d
    // (M⁻¹M̂ = c I).
    for c in [1.0, 0.6, 1.3] {
        let lin = LinearisedLoop::along(&truth, &scaled(c), &ct, &reference).unwrap();
        let (a21, a22, bc) = lin.at(5);
        for i in 0..2 {
            for j in 0..2 {
                let d = if i == j { 1.0 } else { 0.0 };
                assert!(
                    (a21[(i, j)] + c * d * ct.kp[i]).abs() < 1e-6,
                    "c {c}: A21 {a21}"
                );
                assert!(
                    (a22[(i, j)] + c * d * ct.kd[i]).abs() < 1e-6,
                    "c {c}: A22 {a22}"
                );
            }
        }
        let m = truth.mass_matrix(&[0.3, 0.9]).unwrap();
        assert!(
            (bc * m + nalgebra::DMatrix::<f64>::identity(2, 2)).norm() < 1e-9,
            "Bc = −M⁻¹"
        );
    }
}

#[test]
fn frequency_peak_with_an_exact_estimate_is_the_per_joint_factor() {
    use coilc::ilc::convergence::LinearisedLoop;
    use coilc::ilc::diagnostics::joint_loop_factor;
    let (truth, reference) = resting([0.3, 0.9], 200);
    let ct = ComputedTorque {
        kp: vec![100.0; 2],
        kd: vec![20.0; 2],
    };
    // Equal gains on every joint: E(z) = M diag(p) M⁻¹ + (1−γ)I = (1−γ+z p)I
    // for model-based weighting, so σ_max is the scalar factor of the
    // per-joint closed form, peaking at Nyquist for this D law.
    for gd in [30.0, 150.0] {
        let mut law = LearningLaw::new(LearningSignal::D { gd: vec![gd; 2] });
        law.weighting = Weighting::ModelBased;
        let lin = LinearisedLoop::along(&truth, &truth, &ct, &reference).unwrap();
        let peak = lin.frequency_peak(&law, &truth, &reference).unwrap();
        let old = joint_loop_factor(0, 0.0, gd, 100.0, 20.0, 0.0, 1, 1e-3).unwrap();
        // Γd = 150 > 2K_d peaks just below Nyquist (the 160-point grid finds
        // it to 1e-3); Γd = 30 tends to
        // 1 as ω → 0, below the verdict's lowest frequency 2π/T.
        assert!(
            peak.factor <= old.monotone_factor + 1e-9,
            "Γd {gd}: {} vs {}",
            peak.factor,
            old.monotone_factor
        );
        if gd > 40.0 {
            assert!(
                (peak.factor - old.monotone_factor).abs() < 1e-3 * old.monotone_factor,
                "Γd {gd}: {} vs {}",
                peak.factor,
                old.monotone_factor
            );
        }
        assert_eq!(peak.band_rad_s.is_some(), old.monotone_factor > 1.0);
    }
}

#[test]
fn predicted_first_trial_is_the_simulated_first_trial() {
    // A mild mismatch: the linearisation is right to first order, so the
    // first trial's error agrees closely with the simulator's.
    let c = random_case(7);
    let (_, e) = observe(&c);
    let v = predict(&c);
    assert!(
        (v.predicted_errors[0] - e[0]).abs() < 0.05 * e[0],
        "{}: predicted {} simulated {}",
        c.label,
        v.predicted_errors[0],
        e[0]
    );
}
