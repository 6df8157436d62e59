//! What `docs/your-arm.md` says of its worked example holds: the first
//! UR5 file is predicted to diverge and sags at its start pose, and the
//! tuned file makes COILC accurate at trial 15 with no sample outside the
//! box (a regression check of the guide's table).

mod common;

use std::path::PathBuf;

use common::{coilc, ok, run_summary, tmp};

fn guide_file(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../docs/your-arm")
        .join(name)
}

#[test]
fn the_first_ur5_file_is_called_diverging_and_its_sag_is_reported() {
    let stdout = ok(&coilc(&[
        "check",
        guide_file("ur5-first.toml").to_str().unwrap(),
    ]));
    assert!(
        stdout.contains("verdict: diverges within 7 trials"),
        "{stdout}"
    );
    assert!(stdout.contains("on the simulated arm"), "{stdout}");
    assert!(stdout.contains("sag of 0.4148 rad on joint 3"), "{stdout}");
}

#[test]
fn the_tuned_ur5_file_does_what_the_guide_says() {
    let out = tmp("your-arm", "tuned");
    let s = run_summary(&guide_file("ur5-tuned.toml"), &out, &[]);
    let m = |name: &str| s["methods"][name].clone();
    let (standard, bea, coilc_m) = (m("standard"), m("bea"), m("coilc"));
    assert_eq!(
        coilc_m["first_accurate_trial"].as_u64(),
        Some(15),
        "{coilc_m}"
    );
    assert_eq!(
        coilc_m["stayed_accurate"].as_bool(),
        Some(false),
        "{coilc_m}"
    );
    assert_eq!(
        coilc_m["accuracy_lost_at_trial"].as_u64(),
        Some(16),
        "{coilc_m}"
    );
    assert!((coilc_m["robot_time_s"].as_f64().unwrap() - 17.115).abs() <= 5e-4);
    assert_eq!(
        standard["first_accurate_trial"].as_u64(),
        Some(27),
        "{standard}"
    );
    assert!(bea["first_accurate_trial"].is_null(), "{bea}");
    for x in [&standard, &bea, &coilc_m] {
        assert_eq!(x["violations"].as_u64(), Some(0), "{x}");
    }
    let _ = std::fs::remove_dir_all(&out);
}
