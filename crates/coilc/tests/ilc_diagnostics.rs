//! Convergence diagnostics (docs/discrete-time.md) against closed forms and a brute-force
//! lifted matrix built by simulating the sampled loop.

use coilc::ilc::diagnostics::{
    acceleration_diagnostic, discrete_error_model, joint_loop_factor, linearised_loop_diagnostic,
    DiagnosticKind,
};
use coilc::ilc::{LearningLaw, LearningSignal, Weighting};
use coilc::{models, Reference, Signal, TimeGrid};
use nalgebra::DMatrix;

#[test]
fn continuous_d_type_factor_is_below_one_exactly_below_two_kd() {
    for (kp, kd) in [(100.0, 20.0), (25.0, 4.0), (400.0, 10.0)] {
        for frac in [0.05, 0.5, 0.99] {
            let gd = frac * 2.0 * kd;
            let f = joint_loop_factor(0, 0.0, gd, kp, kd, 0.0, 1, 1e-3).unwrap();
            assert!(
                f.continuous_factor < 1.0,
                "kd {kd} gd {gd}: {}",
                f.continuous_factor
            );
        }
        for frac in [1.02, 1.5, 3.0] {
            let gd = frac * 2.0 * kd;
            let f = joint_loop_factor(0, 0.0, gd, kp, kd, 0.0, 1, 1e-3).unwrap();
            assert!(
                f.continuous_factor > 1.0,
                "kd {kd} gd {gd}: {}",
                f.continuous_factor
            );
            // The excess is largest at the loop's natural frequency √Kp,
            // where the factor is |Kd − Γd|/Kd exactly.
            let at_wn = (kd - gd).abs() / kd;
            assert!((f.continuous_factor - at_wn).abs() < 1e-3 * at_wn, "{f:?}");
        }
    }
}

/// Brute-force lifted learning matrix: simulate the sampled loop
/// `ë = −Kp e_k − Kd ė_k − v_k` (held over each step; RK4 with 4 sub-steps)
/// for a unit `v` at sample `i`, read the signal `Γp e + Γd ė` at `k + lead`.
fn lifted(
    gp: f64,
    gd: f64,
    kp: f64,
    kd: f64,
    gamma: f64,
    lead: usize,
    h: f64,
    n: usize,
) -> DMatrix<f64> {
    let mut g = DMatrix::zeros(n, n);
    for i in 0..n {
        let (mut e, mut ed) = (0.0f64, 0.0f64);
        let mut z = vec![0.0; n + lead + 1];
        for k in 0..n + lead {
            z[k] = gp * e + gd * ed;
            let a = -kp * e - kd * ed - if k == i { 1.0 } else { 0.0 };
            let dt = h / 4.0;
            for _ in 0..4 {
                // RK4 on (e, ė)' = (ė, a), a held.
                let (k1e, k1v) = (ed, a);
                let (k2e, k2v) = (ed + 0.5 * dt * k1v, a);
                let (k3e, k3v) = (ed + 0.5 * dt * k2v, a);
                let (k4e, k4v) = (ed + dt * k3v, a);
                e += dt / 6.0 * (k1e + 2.0 * k2e + 2.0 * k3e + k4e);
                ed += dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            }
        }
        z[n + lead] = gp * e + gd * ed;
        for k in 0..n {
            g[(k, i)] = z[k + lead];
        }
    }
    DMatrix::identity(n, n) * (1.0 - gamma) + g
}

#[test]
fn discrete_asymptotic_factor_is_the_lifted_diagonal() {
    let (kp, kd, h) = (100.0, 20.0, 0.01);
    for (gp, gd, gamma) in [(0.0, 30.0, 0.0), (0.0, 120.0, 0.1), (400.0, 50.0, 0.0)] {
        let f = joint_loop_factor(0, gp, gd, kp, kd, gamma, 1, h).unwrap();
        let want = (1.0 - gamma - gd * h - gp * h * h / 2.0).abs();
        assert!((f.asymptotic.unwrap() - want).abs() < 1e-12);
        let l = lifted(gp, gd, kp, kd, gamma, 1, h, 40);
        for k in 0..40 {
            assert!((l[(k, k)].abs() - want).abs() < 1e-12, "diag {k}");
            for i in k + 1..40 {
                assert!(
                    l[(k, i)].abs() < 1e-15,
                    "lead 1 lifted matrix is lower-triangular"
                );
            }
        }
        // Toeplitz: constant along diagonals.
        assert!((l[(30, 10)] - l[(25, 5)]).abs() < 1e-12);
        // Lower-triangular with a constant diagonal: every eigenvalue is
        // the diagonal, so the spectral radius is the factor. (A numerical
        // eigen-solver cannot confirm it: the matrix is a 40-fold
        // defective eigenvalue, perturbed by ~ε^{1/40} — the same
        // non-normality that produces the transient growth.)
    }
    // The model the library states is the one simulated.
    let (a, b) = discrete_error_model(kp, kd, h);
    let l = lifted(1.0, 0.0, kp, kd, 0.0, 2, h, 3);
    assert!(
        (l[(0, 0)] - 1.0 - (a[0][0] * b[0] + a[0][1] * b[1])).abs() < 1e-15,
        "C A B with lead 2"
    );
    assert!(
        (l[(0, 1)] - b[0]).abs() < 1e-15,
        "C B above the diagonal with lead 2"
    );
}

#[test]
fn lifted_two_norm_approaches_the_frequency_factor() {
    // ζ = 1, ωn = 10 rad/s at h = 10 ms; 3 s trials resolve the resonance.
    let (kp, kd, h, n) = (100.0, 20.0, 0.01, 300);
    for gd in [10.0, 60.0] {
        let f = joint_loop_factor(0, 0.0, gd, kp, kd, 0.0, 1, h).unwrap();
        let norm = lifted(0.0, gd, kp, kd, 0.0, 1, h, n)
            .singular_values()
            .max();
        eprintln!(
            "gd {gd}: norm {norm} sup {} at {}",
            f.monotone_factor, f.monotone_omega
        );
        assert!(norm <= f.monotone_factor + 1e-9, "H∞ bounds every section");
        assert!(
            norm > 0.95 * f.monotone_factor,
            "{norm} vs {}",
            f.monotone_factor
        );
    }
}

#[test]
fn transient_growth_regime_is_a_warning_not_an_error() {
    let (kp, kd, h) = (100.0, 20.0, 1e-3);
    let law = |gd: f64| LearningLaw::new(LearningSignal::D { gd: vec![gd] });
    // 0 < Γd < 2Kd: monotone in the discrete loop too.
    let d = linearised_loop_diagnostic(&law(30.0), &[kp], &[kd], h).unwrap();
    assert_eq!(d.kind, DiagnosticKind::LinearisedLoop);
    assert!(
        d.monotone && !d.predicts_divergence && d.warning().is_none(),
        "{d:?}"
    );
    // Γd = 150 > 2Kd but Γd·h = 0.15 < 2: converges, not monotone.
    let d = linearised_loop_diagnostic(&law(150.0), &[kp], &[kd], h).unwrap();
    assert!(!d.predicts_divergence && !d.monotone, "{d:?}");
    assert!((d.value - 0.85).abs() < 1e-12);
    assert!(d.warning().unwrap().contains("not monotonically"));
    // Γd·h = 2.5 > 2: diverges.
    let d = linearised_loop_diagnostic(&law(2500.0), &[kp], &[kd], h).unwrap();
    assert!(d.predicts_divergence && (d.value - 1.5).abs() < 1e-12);
    assert!(d.warning().unwrap().contains("diverge"));
    // The acceleration signal needs the other diagnostic.
    let acc = LearningLaw::new(LearningSignal::Acceleration { ga: vec![0.5] });
    assert!(linearised_loop_diagnostic(&acc, &[kp], &[kd], h).is_err());
}

#[test]
fn acceleration_rho_with_an_exact_estimate_is_one_minus_gamma_minus_gain() {
    let robot = models::puma560();
    let grid = TimeGrid::new(0.1, 10).unwrap();
    let q = Signal::from_fn(11, 6, |k, r| {
        for (j, v) in r.iter_mut().enumerate() {
            *v = 0.1 * k as f64 - 0.2 * j as f64;
        }
    });
    let reference = Reference::new(grid, q, Signal::zeros(11, 6), Signal::zeros(11, 6)).unwrap();
    let mut law = LearningLaw::new(LearningSignal::Acceleration { ga: vec![0.6; 6] });
    law.weighting = Weighting::ModelBased;
    law.gamma = 0.1;
    let d = acceleration_diagnostic(&law, &robot, &robot, &reference).unwrap();
    assert_eq!(d.kind, DiagnosticKind::Acceleration);
    assert!(
        (d.value - 0.3).abs() < 1e-9,
        "‖(1−γ−Γ)I‖ = 0.3, got {}",
        d.value
    );
    assert!(!d.predicts_divergence && d.monotone);
    // The AKB estimate lacks nothing structural but differs: ρ moves away.
    let est = models::puma560_akb_mapped();
    let d2 = acceleration_diagnostic(&law, &est, &robot, &reference).unwrap();
    assert!((d2.value - 0.3).abs() > 1e-3, "{}", d2.value);
    assert!(d2.worst_time.is_some());
    let dl = LearningLaw::new(LearningSignal::D { gd: vec![1.0; 6] });
    assert!(acceleration_diagnostic(&dl, &robot, &robot, &reference).is_err());
}

/// `‖M^p‖^{1/p}` for `p = 2^squarings` (Gelfand's formula: it is `≥ ρ(M)`
/// for every `p` and tends to `ρ(M)`), by normalised repeated squaring.
fn gelfand(m: &DMatrix<f64>, squarings: u32) -> f64 {
    let mut x = m.clone();
    let mut log = 0.0; // ln ‖M^p‖ accumulated as Σ 2^(s−i) ln ‖X_i‖
    for _ in 0..squarings {
        let nrm = x.norm();
        log = 2.0 * (log + nrm.ln());
        x /= nrm;
        x = &x * &x;
    }
    let p = 2f64.powi(squarings as i32);
    ((log + x.norm().ln()) / p).exp()
}

#[test]
fn spectral_radius_bounds_hold_for_any_lead_against_the_lifted_matrix() {
    let (kp, kd, h, n) = (100.0, 20.0, 1e-3, 20);
    for (gp, gd, gamma, lead) in [
        (0.0, 3000.0, 0.0, 2),
        (0.0, 30.0, 0.0, 2),
        (0.0, 150.0, 0.05, 3),
        (400.0, 60.0, 0.0, 2),
        (0.0, 60.0, 0.0, 1),
        (0.0, 60.0, 0.1, 0),
    ] {
        let f = joint_loop_factor(0, gp, gd, kp, kd, gamma, lead, h).unwrap();
        let (lo, hi) = f.spectral_radius_bounds;
        assert!(lo <= hi, "{lo} {hi}");
        // The library's model and the brute-force simulation agree, so the
        // lifted matrix is the one the bounds describe.
        let m = lifted(gp, gd, kp, kd, gamma, lead, h, n);
        let rho = gelfand(&m, 24);
        assert!(
            rho >= lo * (1.0 - 1e-6),
            "lead {lead} gd {gd}: ρ ≈ {rho} < {lo}"
        );
        assert!(rho <= hi * 1.02, "lead {lead} gd {gd}: ρ ≈ {rho} > {hi}");
        if lead <= 1 {
            assert_eq!(Some(lo), f.asymptotic);
        }
    }
    // The case diverges, and the diagnostic says so.
    let f = joint_loop_factor(0, 0.0, 3000.0, kp, kd, 0.0, 2, h).unwrap();
    assert!(f.spectral_radius_bounds.0 > 1.9);
}
