//! A URDF arm with revolute, prismatic, continuous and fixed joints, random
//! non-unit axes, rotated joint origins and inertial frames, a mid-chain
//! fixed link, a massless `tool0` tip and an off-chain prismatic finger
//! (`common::hand_arm`), loaded through the URDF loader and checked against
//! kinematics and mass properties computed here from the file's numbers
//! with nalgebra (no loader code): link and frame poses, the mass matrix
//! from link Jacobians (`M = Σ m JᵥᵀJᵥ + Jωᵀ I Jω`, finite differences of
//! the poses), gravity as the gradient of the potential energy, and the
//! joint friction from `<dynamics>`. The algorithms' cross-checks (CRBA
//! columns vs RNEA, ABA∘RNEA, kinetic energy) run on it in
//! `consistency.rs`.

mod common;

use coilc::{Data, JointType};
use common::{hand_arm_model, max_abs, rel_dev, rot3, HandArm, Rng};
use nalgebra::{DMatrix, Matrix3, Vector3};

fn flat(m: &nalgebra::Matrix4<f64>) -> Vec<f64> {
    m.iter().copied().collect()
}

/// `M(q)` of the hand arm from its link Jacobians by central differences.
fn hand_mass_matrix(arm: &HandArm, q: &[f64]) -> DMatrix<f64> {
    let n = q.len();
    let h = 1e-6;
    let b0 = arm.bodies(q);
    let p0 = arm.poses(q);
    // Per body: linear and angular Jacobian columns.
    let mut jv = vec![vec![Vector3::zeros(); n]; b0.len()];
    let mut jw = vec![vec![Vector3::zeros(); n]; b0.len()];
    let massive: Vec<usize> = (0..arm.links.len())
        .filter(|&i| arm.links[i].inertial.is_some())
        .collect();
    for j in 0..n {
        let (mut qp, mut qm) = (q.to_vec(), q.to_vec());
        qp[j] += h;
        qm[j] -= h;
        let (bp, bm) = (arm.bodies(&qp), arm.bodies(&qm));
        let (pp, pm) = (arm.poses(&qp), arm.poses(&qm));
        for (k, &li) in massive.iter().enumerate() {
            jv[k][j] = (bp[k].1 - bm[k].1) / (2.0 * h);
            let w: Matrix3<f64> =
                (rot3(&pp[li]) - rot3(&pm[li])) / (2.0 * h) * rot3(&p0[li]).transpose();
            jw[k][j] = Vector3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]);
        }
    }
    DMatrix::from_fn(n, n, |r, c| {
        b0.iter()
            .enumerate()
            .map(|(k, (m, _, i))| m * jv[k][r].dot(&jv[k][c]) + jw[k][r].dot(&(i * jw[k][c])))
            .sum()
    })
}

fn hand_potential(arm: &HandArm, q: &[f64]) -> f64 {
    let g = Vector3::new(0.0, 0.0, -9.81);
    arm.bodies(q).iter().map(|(m, c, _)| -m * g.dot(c)).sum()
}

#[test]
fn kinematics_match_the_file() {
    for seed in [7, 8, 9] {
        let (arm, model) = hand_arm_model(seed, true);
        assert_eq!(model.dof(), 6);
        let kinds: Vec<JointType> = model.links().iter().map(|l| l.joint).collect();
        use JointType::{Prismatic as P, Revolute as R};
        assert_eq!(kinds, [R, P, R, R, P, R]);
        let mut d = Data::new(&model);
        let mut rng = Rng::new(seed);
        for _ in 0..10 {
            let q = rng.vec(6, -2.0, 2.0);
            let tool = *coilc::forward_kinematics(&model, &mut d, &q).unwrap();
            let want = arm.poses(&q);
            // Every link of the file: chain links, the merged mount, the
            // locked finger, the root, the tip.
            for (l, w) in arm.links.iter().zip(&want) {
                let got = model
                    .frame_pose(&d, &l.name)
                    .unwrap_or_else(|| panic!("{}", l.name));
                let e = rel_dev(&flat(&got), &flat(w));
                assert!(e < 1e-12, "seed {seed}: pose of {}: {e:e}", l.name);
            }
            let tip = arm.links.iter().position(|l| l.name == "tool0").unwrap();
            assert!(rel_dev(&flat(&tool), &flat(&want[tip])) < 1e-12);
        }
        assert!(model.frame_pose(&d, "no-such-link").is_none());
    }
}

#[test]
fn mass_matrix_and_gravity_match_the_file() {
    for seed in [7, 8, 9] {
        let (arm, model) = hand_arm_model(seed, true);
        let mut d = Data::new(&model);
        let mut rng = Rng::new(seed + 100);
        for _ in 0..5 {
            let q = rng.vec(6, -2.0, 2.0);
            let want = hand_mass_matrix(&arm, &q);
            let got = coilc::crba(&model, &mut d, &q).unwrap().clone();
            let e = rel_dev(got.as_slice(), want.as_slice());
            assert!(e < 1e-7, "seed {seed}: M deviates by {e:e}");
            // Gravity torque = ∂V/∂q.
            let h = 1e-6;
            let grad: Vec<f64> = (0..6)
                .map(|j| {
                    let (mut qp, mut qm) = (q.clone(), q.clone());
                    qp[j] += h;
                    qm[j] -= h;
                    (hand_potential(&arm, &qp) - hand_potential(&arm, &qm)) / (2.0 * h)
                })
                .collect();
            let g = coilc::gravity(&model, &mut d, &q).unwrap();
            assert!(max_abs(&grad) > 0.1, "a non-trivial gravity load");
            let e = rel_dev(g, &grad);
            assert!(
                e < 1e-7,
                "seed {seed}: g deviates by {e:e}: {g:?} vs {grad:?}"
            );
        }
    }
}

#[test]
fn dynamics_friction_is_viscous_plus_symmetric_coulomb() {
    let (arm, with) = hand_arm_model(7, false);
    let (_, rigid) = hand_arm_model(7, true);
    let q = [0.1, 0.05, -0.3, 0.7, -0.02, 1.0];
    let qd = [0.4, -0.2, 0.9, -1.1, 0.3, -0.5];
    let a = with.inverse_dynamics(&q, &qd, &[0.2; 6]).unwrap();
    let b = rigid.inverse_dynamics(&q, &qd, &[0.2; 6]).unwrap();
    let coords: Vec<_> = arm.joints.iter().filter(|j| j.coordinate).collect();
    for i in 0..6 {
        let want = coords[i].damping * qd[i] + coords[i].friction * qd[i].signum();
        assert!((a[i] - b[i] - want).abs() < 1e-12, "joint {}", i + 1);
    }
}

#[test]
fn limits_and_continuous_joints() {
    let (_, model) = hand_arm_model(7, false);
    let pos = model.position_limits();
    // j3 is continuous: its <limit lower upper> is ignored.
    assert_eq!(pos[2], None);
    for i in [0, 1, 3, 4, 5] {
        assert_eq!(pos[i], Some((-2.5, 2.5)), "joint {}", i + 1);
    }
    assert!(model.velocity_limits().iter().all(|v| *v == Some(2.0)));
    assert!(model.torque_limits().iter().all(|v| *v == Some(50.0)));
}

/// `--tip panda_hand` on the Panda-like file: the 7-joint arm carrying its
/// hand and both fingers (one a mimic joint), locked and merged exactly
/// into link 7; its total mass and centre of mass agree with the sum over
/// the file's links, at any joint position.
#[test]
fn panda_hand_carries_its_fingers() {
    let text = include_str!("fixtures/panda_like.urdf");
    let opts = coilc::urdf::UrdfOptions {
        tip: Some("panda_hand".into()),
        rigid: true,
    };
    let m = coilc::urdf::load_str(text, "panda_like.urdf", &opts).unwrap();
    assert_eq!(m.dof(), 7);
    let l7 = &m.links()[6];
    assert!(
        (l7.mass - (0.7355 + 0.73 + 2.0 * 0.015)).abs() < 1e-12,
        "{}",
        l7.mass
    );
    // Centre of mass of link 7's body in its frame: hand at z = 0.107 + 0.0415,
    // fingers at z = 0.107 + 0.0584 + 0.0269 (their ±y offsets cancel).
    let z =
        (0.7355 * 0.0616 + 0.73 * (0.107 + 0.0415) + 0.03 * (0.107 + 0.0584 + 0.0269)) / l7.mass;
    assert!((l7.com[2] - z).abs() < 1e-12, "{:?} vs {z}", l7.com);
    // The tip pose is the hand's: link 7 then 0.107 m along its z, −45° about it.
    let mut d = Data::new(&m);
    let q = [0.3, -0.5, 0.2, -1.8, 0.1, 1.4, 0.7];
    let tip = *coilc::forward_kinematics(&m, &mut d, &q).unwrap();
    let p7 = m.frame_pose(&d, "panda_link7").unwrap();
    let off = p7.fixed_view::<3, 3>(0, 0) * Vector3::new(0.0, 0.0, 0.107);
    for r in 0..3 {
        assert!((tip[(r, 3)] - p7[(r, 3)] - off[r]).abs() < 1e-12);
    }
    // Both fingers are frames fixed to link 7, at their closed (q = 0) place.
    for f in ["panda_leftfinger", "panda_rightfinger"] {
        let fr = m.frames().iter().find(|x| x.name() == f).unwrap();
        assert_eq!(fr.parent(), Some(6));
    }
}
