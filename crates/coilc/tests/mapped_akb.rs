//! `models::puma560_akb_mapped` — the AKB parameter set expressed in the
//! consensus model's joint coordinates (`q_akb = q + [0, π, π, 0,
//! 0, π]`, base `Tz(0.67183 m)·Rz(π)`) — describes the same physical arm as
//! `models::puma560`: over random `q` the tool positions differ by the
//! published `d4` difference (0.4331 vs 0.4318 m, so ≈ 1.3 mm: asserted in
//! (1.0, 1.4] mm, which a wrong offset or base would break by centimetres),
//! the orientations agree to 1e-12, and the gravity torques, which come from
//! two independently published inertial sets, agree within 0.5 N·m on every
//! joint. And the mapping is only a change of coordinates of `puma560_akb`:
//! `M` and `g` of the mapped model at `q` equal those of `puma560_akb` at
//! `q + [0, π, π, 0, 0, π]` to 1e-12 (a base rotation about the vertical
//! changes neither under vertical gravity), and its tool pose is the base
//! transform times the AKB pose.

mod common;

use coilc::{models, Data};
use common::{col3, max_abs, rel_dev, rot3, Rng};
use nalgebra::{Matrix4, Rotation3, Translation3, Vector3};
use std::f64::consts::PI;

const STATES: usize = 1000;
const MAP: [f64; 6] = [0.0, PI, PI, 0.0, 0.0, PI];

/// A random q inside the consensus model's published joint ranges.
fn random_q(rng: &mut Rng) -> Vec<f64> {
    models::puma560()
        .position_limits()
        .iter()
        .map(|l| {
            let (lo, hi) = l.unwrap();
            rng.uniform(lo, hi)
        })
        .collect()
}

#[test]
fn forward_kinematics_agree_to_the_d4_difference() {
    let (std_, akb) = (models::puma560(), models::puma560_akb_mapped());
    let (mut ds, mut da) = (Data::new(&std_), Data::new(&akb));
    let mut rng = Rng::new(41);
    let (mut lo, mut hi, mut rot_worst): (f64, f64, f64) = (f64::INFINITY, 0.0, 0.0);
    for _ in 0..STATES {
        let q = random_q(&mut rng);
        let ts = *coilc::forward_kinematics(&std_, &mut ds, &q).unwrap();
        let ta = *coilc::forward_kinematics(&akb, &mut da, &q).unwrap();
        let dp = (col3(&ts) - col3(&ta)).norm();
        lo = lo.min(dp);
        hi = hi.max(dp);
        assert!(
            dp > 1.0e-3 && dp <= 1.4e-3,
            "tool positions differ by {:.4} mm at q = {q:?}",
            dp * 1e3
        );
        // The 1.3 mm lies along the forearm (joint-4 axis, z of DH frame 3
        // of the consensus model): the wrist centre is just shifted.
        let z3 = rot3(&ds.link_poses()[2]).column(2).into_owned();
        let along = (col3(&ta) - col3(&ts)).dot(&z3);
        assert!(
            (along - 1.3e-3).abs() < 0.06e-3,
            "the difference along the forearm is {:.4} mm",
            along * 1e3
        );
        let dr = (rot3(&ts) - rot3(&ta)).abs().max();
        rot_worst = rot_worst.max(dr);
        assert!(dr <= 1e-12, "orientations differ by {dr:e} at q = {q:?}");
    }
    println!(
        "FK: position difference {:.4} … {:.4} mm, orientation worst {rot_worst:.2e}",
        lo * 1e3,
        hi * 1e3
    );
}

#[test]
fn gravity_torques_agree_within_half_a_newton_metre() {
    let (std_, akb) = (models::puma560(), models::puma560_akb_mapped());
    let (mut ds, mut da) = (Data::new(&std_), Data::new(&akb));
    let mut rng = Rng::new(42);
    let mut worst = [0.0f64; 6];
    let mut scale: f64 = 0.0;
    for _ in 0..STATES {
        let q = random_q(&mut rng);
        let gs = coilc::gravity(&std_, &mut ds, &q).unwrap().to_vec();
        let ga = coilc::gravity(&akb, &mut da, &q).unwrap();
        scale = scale.max(max_abs(&gs));
        for j in 0..6 {
            let e = (gs[j] - ga[j]).abs();
            worst[j] = worst[j].max(e);
            assert!(
                e <= 0.5,
                "joint {}: g differs by {e:.3} N·m ({} vs {}) at q = {q:?}",
                j + 1,
                gs[j],
                ga[j]
            );
        }
    }
    // |g₂| reaches ~46 N·m over the ranges: agreement within 0.5 N·m is
    // only possible if the mapping puts the AKB masses where the
    // consensus masses are (a wrong π on joint 2 or 3 flips a ~20 N·m
    // term).
    assert!(scale > 30.0, "implausibly small gravity torques ({scale})");
    let worst = worst.map(|w| format!("{w:.3e}"));
    println!("gravity: largest |Δg| per joint {worst:?} N·m (max |g| {scale:.1} N·m)");
}

#[test]
fn mapped_model_is_akb_in_shifted_coordinates() {
    let (akb, mapped) = (models::puma560_akb(), models::puma560_akb_mapped());
    let (mut d1, mut d2) = (Data::new(&akb), Data::new(&mapped));
    let base = Translation3::new(0.0, 0.0, 0.67183).to_homogeneous()
        * Rotation3::from_axis_angle(&Vector3::z_axis(), PI).to_homogeneous();
    assert!((mapped.base() - base).abs().max() < 1e-15);
    let mut rng = Rng::new(43);
    let (mut wm, mut wg, mut wt): (f64, f64, f64) = (0.0, 0.0, 0.0);
    for _ in 0..STATES {
        let q = rng.vec(6, -PI, PI);
        let qa: Vec<f64> = q.iter().zip(MAP).map(|(a, b)| a + b).collect();
        let m1 = coilc::crba(&akb, &mut d1, &qa).unwrap().clone();
        let m2 = coilc::crba(&mapped, &mut d2, &q).unwrap();
        let e = rel_dev(m2.as_slice(), m1.as_slice());
        wm = wm.max(e);
        assert!(e <= 1e-12, "M differs by {e:e} at q = {q:?}");
        let g1 = coilc::gravity(&akb, &mut d1, &qa).unwrap().to_vec();
        let g2 = coilc::gravity(&mapped, &mut d2, &q).unwrap();
        let e = rel_dev(g2, &g1);
        wg = wg.max(e);
        assert!(e <= 1e-12, "g differs by {e:e} at q = {q:?}");
        let t1: Matrix4<f64> = base * coilc::forward_kinematics(&akb, &mut d1, &qa).unwrap();
        let t2 = coilc::forward_kinematics(&mapped, &mut d2, &q).unwrap();
        let e = (t2 - t1).abs().max();
        wt = wt.max(e);
        assert!(e <= 1e-12, "pose differs by {e:e} at q = {q:?}");
    }
    println!("mapped vs AKB at q + offsets: M {wm:.2e}, g {wg:.2e}, pose {wt:.2e}");
}
