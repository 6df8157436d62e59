//! The README's "Your own experiment" file does what the README says of it:
//! the first ```toml block under that heading is extracted and run.

mod common;

use common::{coilc, ok, run_summary, tmp};
use serde_json::Value;

/// The first ```toml block after the heading `## Your own experiment`.
fn readme_experiment() -> String {
    let readme = include_str!("../../../README.md");
    let section = readme
        .split("\n## Your own experiment\n")
        .nth(1)
        .expect("README has a `## Your own experiment` section");
    let block = section
        .split("```toml\n")
        .nth(1)
        .expect("the section has a ```toml block");
    block.split("\n```").next().unwrap().to_string() + "\n"
}

fn method<'a>(summary: &'a Value, name: &str) -> &'a Value {
    &summary["methods"][name]
}

fn int(v: &Value, key: &str) -> Option<u64> {
    v[key].as_u64()
}

#[test]
fn the_readme_experiment_does_what_the_readme_says() {
    let dir = tmp("readme", "own-experiment");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("two-link.toml");
    std::fs::write(&file, readme_experiment()).unwrap();
    let out = dir.join("results");
    ok(&coilc(&["check", file.to_str().unwrap()]));
    let summary = run_summary(&file, &out, &[]);
    let (standard, bea, coilc_m) = (
        method(&summary, "standard"),
        method(&summary, "bea"),
        method(&summary, "coilc"),
    );

    // Standard ILC leaves the box; the constrained methods never do.
    assert!(int(standard, "violations").unwrap() > 0, "{standard}");
    assert_eq!(int(bea, "violations"), Some(0), "{bea}");
    assert_eq!(int(coilc_m, "violations"), Some(0), "{coilc_m}");
    // COILC stops early at least once, at the elbow's upper limit, then reaches μ.
    assert!(int(coilc_m, "early_stops").unwrap() >= 1, "{coilc_m}");
    let first_stop = &coilc_m["trials"][0]["stop_reason"];
    assert_eq!(first_stop, "position_max:2", "{coilc_m}");
    // No motor saturates on this path (the README's comment on torque_nm).
    for m in [standard, bea, coilc_m] {
        assert_eq!(int(m, "saturated_samples"), Some(0), "{m}");
    }
    // Regression check of the figures the README quotes: COILC accurate at
    // trial 3, BEA at trial 16, robot time 11.7 s and 37.2 s.
    assert_eq!(int(coilc_m, "first_accurate_trial"), Some(3), "{coilc_m}");
    assert_eq!(int(bea, "first_accurate_trial"), Some(16), "{bea}");
    let rt = |m: &Value| m["robot_time_s"].as_f64().unwrap();
    // `<=` is false for NaN, so a NaN robot time fails.
    assert!((rt(coilc_m) - 11.7).abs() <= 0.05, "{coilc_m}");
    assert!((rt(bea) - 37.2).abs() <= 0.05, "{bea}");
    assert_eq!(int(standard, "violations"), Some(633), "{standard}");
    let _ = std::fs::remove_dir_all(&dir);
}
