//! Internal consistency of the dynamics algorithms over random states, on
//! the built-in PUMA 560 models (consensus set with and without motor terms,
//! AKB set, AKB set mapped into the consensus coordinates) and on two random
//! 7-link arms mixing revolute and prismatic joints (one per DH convention)
//! with random physical inertias, motors, base, tool and a non-vertical
//! gravity. Properties: column `i` of the CRBA mass matrix equals
//! `RNEA(q, 0, eᵢ) − RNEA(q, 0, 0)`; ABA inverts RNEA (both ways); `M` is
//! symmetric positive definite; `RNEA = M q̈ + C q̇ + g + τ_f` with the
//! separate `coriolis`, `gravity`, `nonlinear_effects` and `joint_friction`;
//! `C(q, q̇) q̇` is quadratic in `q̇`; and the kinetic energy `½ q̇ᵀ M q̇`
//! equals the sum of the links' kinetic energies computed independently from
//! central finite differences of the forward-kinematics link poses, plus the
//! armature's `½ Σ G²Jm q̇²`.

mod common;

use coilc::{Data, Model};
use common::{max_abs, max_diff, random_nonzero, random_q, rel_dev, test_models, Rng};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// Random states per model.
const STATES: usize = 200;

fn mass(model: &Model, d: &mut Data, q: &[f64]) -> DMatrix<f64> {
    coilc::crba(model, d, q).unwrap().clone()
}

#[test]
fn mass_matrix_columns_are_rnea_differences() {
    // Each column is a difference of two torques of size |g| (up to ~1e2
    // N·m on the PUMA), so rounding leaves ~ε·|g|·n ≈ 1e-13; the bound
    // 1e-11·max(1, |g|, |M|) is loose for rounding yet far below any
    // real error (a missing armature term is ≥ 1e-2 kg·m²).
    let mut rng = Rng::new(1);
    for model in test_models() {
        let n = model.dof();
        let mut d = Data::new(&model);
        let zero = vec![0.0; n];
        let mut worst: f64 = 0.0;
        for _ in 0..STATES {
            let q = random_q(&mut rng, &model);
            let m = mass(&model, &mut d, &q);
            let g = coilc::rnea(&model, &mut d, &q, &zero, &zero)
                .unwrap()
                .to_vec();
            let scale = max_abs(&g).max(m.amax()).max(1.0);
            for i in 0..n {
                let mut e = zero.clone();
                e[i] = 1.0;
                let t = coilc::rnea(&model, &mut d, &q, &zero, &e).unwrap();
                let col: Vec<f64> = t.iter().zip(&g).map(|(a, b)| a - b).collect();
                let err = max_diff(&col, m.column(i).as_slice()) / scale;
                worst = worst.max(err);
                assert!(
                    err <= 1e-11,
                    "{}: column {i} of M differs from RNEA(q,0,e_i) − RNEA(q,0,0) by {err:e} (q = {q:?})",
                    model.name()
                );
            }
            // The torque at rest is g(q): gravity() must agree.
            let g2 = coilc::gravity(&model, &mut d, &q).unwrap();
            assert!(
                rel_dev(g2, &g) <= 1e-14,
                "{}: gravity() ≠ RNEA(q,0,0)",
                model.name()
            );
        }
        println!(
            "{}: M column vs RNEA difference, worst {worst:.2e}",
            model.name()
        );
    }
}

#[test]
fn aba_inverts_rnea() {
    // ABA solves M q̈ = τ − h without forming M; the rounding it can
    // leave in q̈ is ~cond(M)·ε relative to |q̈|. The bound is
    // 1e3·cond(M)·ε relative to max(1, |q̈|) (the PUMA without armature
    // has cond(M) ~ 1e4, so this stays ≲ 1e-9 there).
    let mut rng = Rng::new(2);
    for model in test_models() {
        let n = model.dof();
        let mut d = Data::new(&model);
        let (mut worst_qdd, mut worst_tau, mut worst_cond): (f64, f64, f64) = (0.0, 0.0, 0.0);
        for _ in 0..STATES {
            let q = random_q(&mut rng, &model);
            let qd = random_nonzero(&mut rng, n, 1.5);
            let qdd = rng.vec(n, -5.0, 5.0);
            let m = mass(&model, &mut d, &q);
            let eig = m.clone().symmetric_eigen().eigenvalues;
            let cond = eig.max() / eig.min();
            worst_cond = worst_cond.max(cond);
            let tol = 1e3 * cond * f64::EPSILON;

            // ABA(q, q̇, RNEA(q, q̇, q̈)) = q̈.
            let tau = coilc::rnea(&model, &mut d, &q, &qd, &qdd).unwrap().to_vec();
            let back = coilc::aba(&model, &mut d, &q, &qd, &tau).unwrap();
            let err = rel_dev(back, &qdd);
            worst_qdd = worst_qdd.max(err / (cond * f64::EPSILON));
            assert!(
                err <= tol,
                "{}: ABA(RNEA(q̈)) deviates by {err:e} > {tol:e}",
                model.name()
            );

            // RNEA(q, q̇, ABA(q, q̇, τ)) = τ for a random τ: q̈ may be
            // large (1e3 rad/s² at the wrist without armature), τ not.
            let tau = rng.vec(n, -50.0, 50.0);
            let qdd = coilc::aba(&model, &mut d, &q, &qd, &tau).unwrap().to_vec();
            let back = coilc::rnea(&model, &mut d, &q, &qd, &qdd).unwrap();
            let err = rel_dev(back, &tau);
            worst_tau = worst_tau.max(err / (cond * f64::EPSILON));
            assert!(
                err <= tol,
                "{}: RNEA(ABA(τ)) deviates by {err:e} > {tol:e}",
                model.name()
            );
        }
        println!(
            "{}: ABA∘RNEA worst {worst_qdd:.2e}·cond·ε, RNEA∘ABA worst {worst_tau:.2e}·cond·ε, max cond(M) {worst_cond:.2e}",
            model.name()
        );
    }
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    let mut rng = Rng::new(3);
    for model in test_models() {
        let mut d = Data::new(&model);
        let mut min_ratio = f64::INFINITY;
        for _ in 0..STATES {
            let q = random_q(&mut rng, &model);
            let m = mass(&model, &mut d, &q);
            let asym = (&m - m.transpose()).amax() / m.amax();
            assert!(
                asym <= 1e-15,
                "{}: M not symmetric ({asym:e})",
                model.name()
            );
            assert!(
                m.clone().cholesky().is_some(),
                "{}: Cholesky of M fails at q = {q:?}",
                model.name()
            );
            let eig = m.clone().symmetric_eigen().eigenvalues;
            assert!(
                eig.min() > 0.0,
                "{}: min eigenvalue {} at q = {q:?}",
                model.name(),
                eig.min()
            );
            min_ratio = min_ratio.min(eig.min() / eig.max());
        }
        println!(
            "{}: smallest λ_min/λ_max of M {min_ratio:.2e}",
            model.name()
        );
    }
}

#[test]
fn rnea_splits_into_mass_coriolis_gravity_friction() {
    // Everything is a sum of O(10²) N·m terms; 1e-12 relative to
    // max(1, |τ|) is ~50ε·n of headroom for rounding.
    let mut rng = Rng::new(4);
    for model in test_models() {
        let n = model.dof();
        let mut d = Data::new(&model);
        let mut worst: f64 = 0.0;
        for _ in 0..STATES {
            let q = random_q(&mut rng, &model);
            let qd = random_nonzero(&mut rng, n, 1.5);
            let qdd = rng.vec(n, -5.0, 5.0);
            let tau = coilc::rnea(&model, &mut d, &q, &qd, &qdd).unwrap().to_vec();
            let m = mass(&model, &mut d, &q);
            let c = coilc::coriolis(&model, &mut d, &q, &qd).unwrap().to_vec();
            let g = coilc::gravity(&model, &mut d, &q).unwrap().to_vec();
            let mut f = vec![0.0; n];
            coilc::joint_friction(&model, &qd, &mut f);
            // The PUMA consensus set publishes friction (and q̇ ≠ 0 here);
            // the AKB set has none; switched off means none.
            let has_friction = model.links().iter().any(|l| l.motor.viscous > 0.0);
            if model.friction_enabled() && has_friction {
                assert!(max_abs(&f) > 0.0, "{}: friction on but zero", model.name());
            } else {
                assert_eq!(
                    max_abs(&f),
                    0.0,
                    "{}: friction off but non-zero",
                    model.name()
                );
            }
            let mq = &m * DVector::from_column_slice(&qdd);
            let sum: Vec<f64> = (0..n).map(|i| mq[i] + c[i] + g[i] + f[i]).collect();
            let err = rel_dev(&sum, &tau);
            worst = worst.max(err);
            assert!(
                err <= 1e-12,
                "{}: RNEA ≠ Mq̈ + Cq̇ + g + τ_f by {err:e}",
                model.name()
            );

            // h(q, q̇) = C q̇ + g + τ_f, and RNEA(q, q̇, 0) = h.
            let h = coilc::nonlinear_effects(&model, &mut d, &q, &qd)
                .unwrap()
                .to_vec();
            let cgf: Vec<f64> = (0..n).map(|i| c[i] + g[i] + f[i]).collect();
            assert!(
                rel_dev(&h, &cgf) <= 1e-12,
                "{}: nonlinear_effects",
                model.name()
            );
            let z = vec![0.0; n];
            let h0 = coilc::rnea(&model, &mut d, &q, &qd, &z).unwrap();
            assert!(
                rel_dev(h0, &h) <= 1e-12,
                "{}: RNEA(q,q̇,0) ≠ h",
                model.name()
            );

            // C(q, q̇) q̇ is a quadratic form in q̇: C(q, 2q̇)·2q̇ = 4 C q̇,
            // and C(q, −q̇)(−q̇) = C q̇.
            let qd2: Vec<f64> = qd.iter().map(|v| 2.0 * v).collect();
            let c2 = coilc::coriolis(&model, &mut d, &q, &qd2).unwrap().to_vec();
            let c4: Vec<f64> = c.iter().map(|v| 4.0 * v).collect();
            assert!(
                rel_dev(&c2, &c4) <= 1e-12,
                "{}: C q̇ not quadratic",
                model.name()
            );
            let qdm: Vec<f64> = qd.iter().map(|v| -v).collect();
            let cm = coilc::coriolis(&model, &mut d, &q, &qdm).unwrap();
            assert!(
                rel_dev(cm, &c) <= 1e-12,
                "{}: C q̇ not even in q̇",
                model.name()
            );
        }
        println!("{}: RNEA split worst {worst:.2e}", model.name());
    }
}

/// World angular velocity by central differences: `Ṙ = [ω]R`, so
/// `[ω] ≈ (R₊ − R₋)R₀ᵀ / 2h` (its skew part; the symmetric part is the
/// O(h²) error). Taking the log of `R₊R₋ᵀ` instead would go through
/// `acos` near 1 and lose half the digits.
fn omega_fd(rp: &Matrix3<f64>, rm: &Matrix3<f64>, r0: &Matrix3<f64>, h: f64) -> Vector3<f64> {
    let w = (rp - rm) * r0.transpose() / (2.0 * h);
    Vector3::new(
        w[(2, 1)] - w[(1, 2)],
        w[(0, 2)] - w[(2, 0)],
        w[(1, 0)] - w[(0, 1)],
    ) * 0.5
}

/// Kinetic energy of the links and rotors at (q, q̇), by central finite
/// differences of the link poses along q + t·q̇, with step `h` (s).
fn kinetic_energy_fd(model: &Model, d: &mut Data, q: &[f64], qd: &[f64], h: f64) -> f64 {
    let shift = |s: f64| -> Vec<f64> { q.iter().zip(qd).map(|(a, b)| a + s * b).collect() };
    coilc::forward_kinematics(model, d, q).unwrap();
    let poses0 = d.link_poses().to_vec();
    coilc::forward_kinematics(model, d, &shift(h)).unwrap();
    let poses_p = d.link_poses().to_vec();
    coilc::forward_kinematics(model, d, &shift(-h)).unwrap();
    let poses_m = d.link_poses().to_vec();
    let mut ke = 0.0;
    for (i, link) in model.links().iter().enumerate() {
        let c = Vector3::from(link.com);
        let com = |t: &nalgebra::Matrix4<f64>| common::col3(t) + common::rot3(t) * c;
        let v = (com(&poses_p[i]) - com(&poses_m[i])) / (2.0 * h);
        let r = common::rot3(&poses0[i]);
        let w = omega_fd(
            &common::rot3(&poses_p[i]),
            &common::rot3(&poses_m[i]),
            &r,
            h,
        );
        let ic = Matrix3::from_fn(|a, b| link.inertia[a][b]);
        let iw = r * ic * r.transpose();
        ke += 0.5 * link.mass * v.norm_squared() + 0.5 * w.dot(&(iw * w));
    }
    let arm = model.armature();
    ke + 0.5 * arm.iter().zip(qd).map(|(a, v)| a * v * v).sum::<f64>()
}

#[test]
fn kinetic_energy_matches_finite_differences_of_link_poses() {
    // Central differences with step h = 1e-5 s: truncation ~h²·|p⃛|/6 ≈
    // 2e-11 (|q̇| ≤ 1.5, lengths ≤ 1 m), rounding ~ε·|p|/h ≈ 2e-11 per
    // coordinate. Measured: the relative energy error falls as h² from
    // h = 1e-2 (≈1e-5) to h = 1e-5 (≈1e-11 … 3e-10 over 200 states) and
    // then rises as rounding takes over. Bound: 1e-8 relative to the
    // kinetic energy, ~30× the worst measured, while a wrong COM, inertia
    // rotation or a missing armature term shows up at 1e-3 or more.
    let h = 1e-5;
    let mut rng = Rng::new(5);
    for model in test_models() {
        let n = model.dof();
        let mut d = Data::new(&model);
        let mut worst: f64 = 0.0;
        for _ in 0..STATES {
            let q = random_q(&mut rng, &model);
            let qd = random_nonzero(&mut rng, n, 1.5);
            let m = mass(&model, &mut d, &q);
            let v = DVector::from_column_slice(&qd);
            let ke = 0.5 * v.dot(&(&m * &v));
            let ke_fd = kinetic_energy_fd(&model, &mut d, &q, &qd, h);
            let err = (ke - ke_fd).abs() / ke;
            worst = worst.max(err);
            assert!(
                err <= 1e-8,
                "{}: ½q̇ᵀMq̇ = {ke} but the links carry {ke_fd} (rel {err:e}) at q = {q:?}, q̇ = {qd:?}",
                model.name()
            );
        }
        // A coarse step shows the O(h²) error of the FD side: with
        // h = 1e-2 s the error must be visibly larger than at 1e-5 s,
        // which is what makes the tight agreement meaningful.
        let q = random_q(&mut rng, &model);
        let qd = random_nonzero(&mut rng, n, 1.5);
        let m = mass(&model, &mut d, &q);
        let v = DVector::from_column_slice(&qd);
        let ke = 0.5 * v.dot(&(&m * &v));
        let e1 = (ke - kinetic_energy_fd(&model, &mut d, &q, &qd, 1e-2)).abs() / ke;
        let e2 = (ke - kinetic_energy_fd(&model, &mut d, &q, &qd, 5e-3)).abs() / ke;
        assert!(
            e1 > 1e-7,
            "{}: coarse FD error {e1:e} implausibly small",
            model.name()
        );
        let ratio = e1 / e2;
        assert!(
            (3.0..5.0).contains(&ratio),
            "{}: FD error ratio for h = 1e-2 vs 5e-3 is {ratio} (second order wants 4)",
            model.name()
        );
        println!(
            "{}: KE vs FD (h = {h:e}) worst rel {worst:.2e}; coarse h 1e-2/5e-3 errors {e1:.2e}/{e2:.2e}",
            model.name()
        );
    }
}
