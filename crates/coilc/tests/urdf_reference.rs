//! The UR5 loaded from its URDF file (`fixtures/ur5.urdf`, example-robot-data
//! 6.0.0) against Pinocchio 4.1.0 (`fixtures/ur5_pinocchio.json`): inverse
//! dynamics, mass matrix, gravity, Coriolis vector, forward dynamics, the
//! pose of `wrist_3_link` (the child of the last movable joint, the default
//! tip) and of the fixed frames `ee_link` and `tool0`, at 30 random states,
//! each to ≤ 1e-9 as `max|a − b| / max(1, max|b|)` per quantity. Rigid
//! body only (the reference has no friction; the file's are zero anyway).
//! The fixtures are embedded at compile time.

use coilc::urdf::{load_str, UrdfOptions};
use coilc::{Data, Model};
use serde_json::Value;

const URDF: &str = include_str!("fixtures/ur5.urdf");
const REF: &str = include_str!("fixtures/ur5_pinocchio.json");
const TOL: f64 = 1e-9;

fn vec(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn mat(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().flat_map(vec).collect()
}

/// Deviation of `a` from reference `b`: `max|a − b| / max(1, max|b|)`;
/// NaN in `a` fails (it compares as not ≤ anything).
fn dev(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            let d = (x - y).abs();
            if d.is_nan() {
                f64::INFINITY
            } else {
                d
            }
        })
        .fold(0.0, f64::max)
        / scale
}

fn flat(m: &nalgebra::Matrix4<f64>) -> Vec<f64> {
    (0..4)
        .flat_map(|r| (0..4).map(move |c| m[(r, c)]))
        .collect()
}

fn ur5(rigid: bool) -> Model {
    load_str(URDF, "ur5.urdf", &UrdfOptions { tip: None, rigid }).unwrap()
}

#[test]
fn ur5_matches_pinocchio() {
    let reference: Value = serde_json::from_str(REF).unwrap();
    let model = ur5(true);
    assert_eq!(model.dof(), 6);
    let names: Vec<&str> = model.links().iter().map(|l| l.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "shoulder_link",
            "upper_arm_link",
            "forearm_link",
            "wrist_1_link",
            "wrist_2_link",
            "wrist_3_link"
        ]
    );
    let mut worst: Vec<(&str, f64)> = [
        "tau",
        "mass_matrix",
        "gravity",
        "coriolis",
        "qdd",
        "pose",
        "ee_link",
        "tool0",
    ]
    .iter()
    .map(|&k| (k, 0.0))
    .collect();
    let mut d = Data::new(&model);
    let states = reference["states"].as_array().unwrap();
    assert_eq!(states.len(), 30);
    for s in states {
        let (i, o) = (&s["input"], &s["output"]);
        let (q, qd, qdd, tau) = (vec(&i["q"]), vec(&i["qd"]), vec(&i["qdd"]), vec(&i["tau"]));
        let mut got: Vec<(usize, f64)> = Vec::new();
        got.push((
            0,
            dev(
                coilc::rnea(&model, &mut d, &q, &qd, &qdd).unwrap(),
                &vec(&o["tau"]),
            ),
        ));
        let m = coilc::crba(&model, &mut d, &q).unwrap();
        let mf: Vec<f64> = (0..6)
            .flat_map(|r| (0..6).map(move |c| (r, c)))
            .map(|(r, c)| m[(r, c)])
            .collect();
        got.push((1, dev(&mf, &mat(&o["mass_matrix"]))));
        got.push((
            2,
            dev(
                coilc::gravity(&model, &mut d, &q).unwrap(),
                &vec(&o["gravity"]),
            ),
        ));
        got.push((
            3,
            dev(
                coilc::coriolis(&model, &mut d, &q, &qd).unwrap(),
                &vec(&o["coriolis"]),
            ),
        ));
        got.push((
            4,
            dev(
                coilc::aba(&model, &mut d, &q, &qd, &tau).unwrap(),
                &vec(&o["qdd"]),
            ),
        ));
        let pose = *coilc::forward_kinematics(&model, &mut d, &q).unwrap();
        got.push((5, dev(&flat(&pose), &mat(&o["pose"]))));
        let wrist3 = model.frame_pose(&d, "wrist_3_link").unwrap();
        got.push((5, dev(&flat(&wrist3), &mat(&o["pose"]))));
        for (k, name) in [(6, "ee_link"), (7, "tool0")] {
            let p = model.frame_pose(&d, name).unwrap();
            got.push((k, dev(&flat(&p), &mat(&s["frames"][name]))));
        }
        for (k, e) in got {
            worst[k].1 = worst[k].1.max(e);
        }
    }
    eprintln!("worst relative deviation from Pinocchio per quantity: {worst:?}");
    for (k, e) in worst {
        assert!(e <= TOL, "{k}: {e:e} > {TOL:e}");
    }
}

/// The friction-free file gives the same dynamics with friction on: its
/// `<dynamics damping="0.0" friction="0.0">` are zero, and URDF has no
/// motor inertia, so `--rigid` changes nothing here.
#[test]
fn ur5_friction_terms_are_zero() {
    let (a, b) = (ur5(false), ur5(true));
    let q = [0.3, -1.0, 0.5, 0.2, -0.4, 1.1];
    let qd = [1.0, -0.5, 0.7, 2.0, -1.5, 0.3];
    let x = a.inverse_dynamics(&q, &qd, &[0.0; 6]).unwrap();
    let y = b.inverse_dynamics(&q, &qd, &[0.0; 6]).unwrap();
    assert_eq!(x, y);
    assert!(a.friction_enabled() && !b.friction_enabled());
}

/// Limits as the file gives them, the elbow's ±π included; no armature.
#[test]
fn ur5_limits_come_from_the_file() {
    let m = ur5(false);
    let reference: Value = serde_json::from_str(REF).unwrap();
    for (i, j) in reference["robot"]["joints"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
    {
        assert_eq!(
            m.position_limits()[i],
            Some((j["lower"].as_f64().unwrap(), j["upper"].as_f64().unwrap())),
            "joint {}",
            i + 1
        );
        assert_eq!(m.velocity_limits()[i], j["velocity"].as_f64());
        assert_eq!(m.torque_limits()[i], j["effort"].as_f64());
    }
    assert!(m.armature().iter().all(|&a| a == 0.0));
}
