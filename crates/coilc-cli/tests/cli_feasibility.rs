//! Feasibility before any trial: a trajectory that needs more torque than
//! the limits give (inverse dynamics on the simulated arm, payload
//! included) fails `coilc check` and `coilc run` with exit 2, naming the
//! joint, the time, the torque needed and the limit; the reported need is
//! the binding one (1 % above it passes with a warning, 1 % below fails);
//! a desired speed above a velocity limit fails in plain units; one above
//! COILC's velocity margin (90 % of a limit it stops on) drops COILC with a
//! warning naming joint, time and speed, and the other methods run.

mod common;

use std::path::{Path, PathBuf};

use common::{coilc, ok, tmp};

fn planar(dir: &Path) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let f = dir.join("planar.toml");
    std::fs::write(&f, ok(&coilc(&["example", "planar-2link"]))).unwrap();
    f
}

fn check(f: &Path, set: &str) -> (Option<i32>, String, String) {
    let o = coilc(&["check", f.to_str().unwrap(), "--set", set]);
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// `(joint, t, needed, allowed)` of every torque error in `err`.
fn torque_errors(err: &str) -> Vec<(usize, f64, f64, f64)> {
    err.lines()
        .filter_map(|l| {
            let rest = &l[l.find("`trajectory` needs ")? + "`trajectory` needs ".len()..];
            let needed: f64 = rest.split(' ').next()?.parse().ok()?;
            let joint: usize = rest[rest.find("on joint ")? + 9..]
                .split(' ')
                .next()?
                .parse()
                .ok()?;
            let t: f64 = rest[rest.find("at t = ")? + 7..]
                .split(' ')
                .next()?
                .parse()
                .ok()?;
            let allowed: f64 = rest[rest.find("`limits.torque_nm` ")? + 19..]
                .split(' ')
                .next()?
                .parse()
                .ok()?;
            Some((joint, t, needed, allowed))
        })
        .collect()
}

#[test]
fn a_torque_infeasible_file_fails_check_naming_joint_time_and_torque() {
    let d = tmp("feasibility", "torque");
    let f = planar(&d);
    // Only the elbow short of torque: the check names it.
    let (code, _, err) = check(&f, "limits.torque_nm=[1000.0, 10.0]");
    assert_eq!(code, Some(2), "{err}");
    let errors = torque_errors(&err);
    assert_eq!(errors.len(), 1, "{err}");
    let (joint, t, need, allowed) = errors[0];
    assert_eq!(joint, 2, "{err}");
    assert!((0.0..=3.4).contains(&t), "{err}");
    assert!(need > allowed && allowed == 10.0, "{err}");
    assert!(err.contains("`limits.torque_nm`"), "names the key: {err}");
    // The need is the binding one: 1 % above it passes (with a warning:
    // less than 10 % headroom), 1 % below it fails.
    let (code, out, err) = check(
        &f,
        &format!("limits.torque_nm=[1000.0, {:.4}]", need * 1.01),
    );
    assert_eq!(code, Some(0), "{err}");
    assert!(out.contains("little torque is left"), "{out}");
    let (code, _, err) = check(
        &f,
        &format!("limits.torque_nm=[1000.0, {:.4}]", need * 0.99),
    );
    assert_eq!(code, Some(2), "{err}");
    assert_eq!(torque_errors(&err).len(), 1, "{err}");
    let errors = torque_errors(&check(&f, "limits.torque_nm=[20.0, 10.0]").2);
    assert!(!errors.is_empty());
    // `run` refuses the file before any trial, with the same message.
    let o = coilc(&[
        "run",
        f.to_str().unwrap(),
        "--set",
        "limits.torque_nm=[20.0, 10.0]",
        "--quiet",
        "--out",
        d.join("out").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(torque_errors(&String::from_utf8_lossy(&o.stderr)), errors);
    assert!(!d.join("out").exists());
}

#[test]
fn a_desired_speed_above_its_limit_fails_in_plain_units() {
    let d = tmp("feasibility", "speed");
    let f = planar(&d);
    // The shoulder's quintic 0 → 1.2 rad in 1.5 s peaks at
    // 15/8 · 1.2 / 1.5 = 1.5 rad/s at t = 0.75 s.
    let (code, _, err) = check(&f, "limits.velocity_rad_s=[1.0, 3.0]");
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("desired speed 1.500 rad/s > limit 1 rad/s at t = 0.750 s, joint 1 (`limits.velocity_rad_s`)"),
        "{err}"
    );
}

#[test]
fn a_desired_speed_inside_coilcs_velocity_margin_drops_only_coilc() {
    let d = tmp("feasibility", "speed-margin");
    let f = planar(&d);
    // The shoulder peaks at 1.5 rad/s: 94 % of a 1.6 rad/s limit, above the
    // margin; 88 % of 1.7 rad/s, inside it.
    let (code, out, err) = check(&f, "limits.velocity_rad_s=[1.6, 3.0]");
    assert_eq!(code, Some(0), "{err}");
    let all = format!("{out}{err}");
    assert!(all.contains("2 run(s)"), "{all}");
    assert!(
        all.contains("`coilc` cannot run this trajectory: desired speed 1.500 rad/s is 94 % of the limit 1.600 rad/s at t = 0.750 s, joint 1")
            && all.contains("limits.coilc_stops_on_velocity = false")
            && all.contains("dropped from part `main`"),
        "{all}"
    );
    let (code, out, err) = check(&f, "limits.velocity_rad_s=[1.7, 3.0]");
    assert_eq!(code, Some(0), "{err}");
    assert!(
        out.contains("3 run(s)") && !format!("{out}{err}").contains("desired speed"),
        "{out}{err}"
    );
    // Stopping on positions only, the same speed is admissible for COILC.
    let o = coilc(&[
        "check",
        f.to_str().unwrap(),
        "--set",
        "limits.velocity_rad_s=[1.6, 3.0]",
        "--set",
        "limits.coilc_stops_on_velocity=false",
    ]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0));
    assert!(out.contains("3 run(s)"), "{out}");
}
