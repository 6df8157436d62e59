//! Agreement with reference values from Robotics Toolbox for Python 1.5.0
//! (cross-checked against Pinocchio 4.1.0): every field of
//! `fixtures/puma560_rtb.json` (both `rigid_body` and `toolbox_default`) and
//! `fixtures/puma560akb_rtb.json`, to ≤ 1e-9 in the sense of docs/discrete-time.md,
//! `max|a − b| / max(1, max|b|)` per quantity. The fixtures are embedded at
//! compile time, so the test never reads outside the project.

use coilc::{models, Data, Model};
use serde_json::Value;

const PUMA: &str = include_str!("fixtures/puma560_rtb.json");
const AKB: &str = include_str!("fixtures/puma560akb_rtb.json");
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

/// The relative deviation of `a` from reference `b`.
fn dev(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
        / scale
}

/// Checks one state's fields against `model`; returns the largest deviation
/// per field.
fn check_state(model: &Model, s: &Value, fields: &Value, fk: &Value) -> Vec<(&'static str, f64)> {
    let mut d = Data::new(model);
    let (q, qd, qdd) = (vec(&s["q"]), vec(&s["qd"]), vec(&s["qdd"]));
    let mut out = Vec::new();
    out.push((
        "tau_rne",
        dev(
            coilc::rnea(model, &mut d, &q, &qd, &qdd).unwrap(),
            &vec(&fields["tau_rne"]),
        ),
    ));
    let m: Vec<f64> = {
        let m = coilc::crba(model, &mut d, &q).unwrap();
        (0..6)
            .flat_map(|r| (0..6).map(move |c| (r, c)))
            .map(|(r, c)| m[(r, c)])
            .collect()
    };
    out.push(("M", dev(&m, &mat(&fields["M"]))));
    out.push((
        "g",
        dev(
            coilc::gravity(model, &mut d, &q).unwrap(),
            &vec(&fields["g"]),
        ),
    ));
    out.push((
        "C_qd",
        dev(
            coilc::coriolis(model, &mut d, &q, &qd).unwrap(),
            &vec(&fields["C_qd"]),
        ),
    ));
    let tau = vec(&fields["tau_test"]);
    out.push((
        "qdd_accel",
        dev(
            coilc::aba(model, &mut d, &q, &qd, &tau).unwrap(),
            &vec(&fields["qdd_accel"]),
        ),
    ));
    let p = coilc::forward_kinematics(model, &mut d, &q).unwrap();
    let p: Vec<f64> = (0..4)
        .flat_map(|r| (0..4).map(move |c| (r, c)))
        .map(|(r, c)| p[(r, c)])
        .collect();
    out.push(("fkine", dev(&p, &mat(fk))));
    if let Some(f) = fields.get("friction_tau") {
        // RTB's friction() is the torque friction applies (−τ_f).
        let mut tf = vec![0.0; 6];
        coilc::joint_friction(model, &qd, &mut tf);
        let tf: Vec<f64> = tf.iter().map(|x| -x).collect();
        out.push(("friction_tau", dev(&tf, &vec(f))));
    }
    out
}

fn run(model: &Model, json: &str, variant: Option<&str>) -> f64 {
    let v: Value = serde_json::from_str(json).unwrap();
    let mut worst: f64 = 0.0;
    for s in v["states"].as_array().unwrap() {
        let fields = match variant {
            Some(k) => &s[k],
            None => s,
        };
        for (name, d) in check_state(model, s, fields, &s["fkine"]) {
            assert!(
                d <= TOL,
                "{} state {}: {name} deviates by {d:e}",
                model.name(),
                s["index"]
            );
            worst = worst.max(d);
        }
    }
    worst
}

#[test]
fn puma560_rigid_body_matches_toolbox() {
    let m = models::puma560().with_friction(false).with_armature(false);
    let worst = run(&m, PUMA, Some("rigid_body"));
    println!("puma560 rigid_body: largest deviation {worst:e}");
}

#[test]
fn puma560_toolbox_default_matches_toolbox() {
    let worst = run(&models::puma560(), PUMA, Some("toolbox_default"));
    println!("puma560 toolbox_default: largest deviation {worst:e}");
}

#[test]
fn puma560_akb_matches_toolbox() {
    let worst = run(&models::puma560_akb(), AKB, None);
    println!("puma560-akb: largest deviation {worst:e}");
}
