//! `coilc tune` through the built binary: on a file whose D law makes
//! COILC fail, the tuned file's law makes it reach μ with no sample outside
//! the box (checked by running the written file, not by trusting the
//! tune's own table); with no way to reach μ it exits 3 and says why.

mod common;

use std::path::Path;

use common::{coilc, ok, run_summary, tmp};
use serde_json::Value;

/// A two-link arm whose elbow passes 0.05 rad inside its limit, with an
/// aggressive D law (`Γ_d = 3 K_d`, above the `2 K_d` of monotone
/// convergence) and 15 trials.
const DIVERGING_D_LAW: &str = r#"
name = "two-link-d"
[arm]
model = "planar2r"
payload = { mass_kg = 0.5, position_m = [0.0, 0.0, 0.0] }
[limits]
position_min_rad = [-1.0, -0.5]
position_max_rad = [1.2, 1.15]
torque_nm = [60.0, 30.0]
[trajectory]
start_rad = [0.0, 0.2]
segment = [{ to_rad = [0.8, 1.1], duration_s = 2.0 }, { to_rad = [0.0, 0.2], duration_s = 2.0 }]
[accuracy]
mu_rad = 0.02
delta_rad = 0.02
[feedback]
omega_n_rad_s = 8.0
[law]
signal = "d"
gd_over_kd = 3.0
[run]
trials = 15
"#;

fn coilc_result(file: &Path, out: &Path) -> Value {
    let s = run_summary(
        file,
        out,
        &["--set", r#"part=[{ key = "main", methods = ["coilc"] }]"#],
    );
    s["methods"]["coilc"].clone()
}

#[test]
fn tune_turns_a_failing_d_law_into_one_under_which_coilc_reaches_mu() {
    let dir = tmp("tune", "diverging");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("two-link-d.toml");
    std::fs::write(&file, DIVERGING_D_LAW).unwrap();

    // The premise: with the file's own law COILC does not reach μ.
    let before = coilc_result(&file, &dir.join("before"));
    assert!(before["first_accurate_trial"].is_null(), "{before}");

    let tuned = dir.join("tuned.toml");
    let o = coilc(&[
        "tune",
        file.to_str().unwrap(),
        "--out",
        tuned.to_str().unwrap(),
        "--quiet",
    ]);
    let text = ok(&o);
    assert!(text.contains("chosen: "), "{text}");
    let csv = std::fs::read_to_string(dir.join("tuned.candidates.csv")).unwrap();
    // A header and one row per candidate (13 laws × 4 filters × 2 tails).
    assert_eq!(csv.lines().count(), 1 + 104, "{csv}");

    // The tuned file is a complete experiment whose law differs from the
    // file's, and under it COILC reaches μ with no sample outside the box.
    let tuned_text = std::fs::read_to_string(&tuned).unwrap();
    assert!(
        tuned_text.starts_with("# Tuned by `coilc tune`"),
        "{tuned_text}"
    );
    let doc: toml::Table = toml::from_str(&tuned_text).unwrap();
    assert_ne!(
        doc["law"].get("gd_over_kd").and_then(|v| v.as_float()),
        Some(3.0),
        "{tuned_text}"
    );
    let after = coilc_result(&tuned, &dir.join("after"));
    let first = after["first_accurate_trial"]
        .as_u64()
        .unwrap_or_else(|| panic!("COILC does not reach mu under the tuned law: {after}"));
    assert!(first < 15, "{after}");
    assert_eq!(after["violations"].as_u64(), Some(0), "{after}");
    // What the tune's table said of the chosen law is what the run did.
    assert!(
        text.contains(&format!("reaches μ at trial {first})")),
        "{text}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn tune_exits_3_and_names_the_limit_when_no_law_reaches_mu() {
    let dir = tmp("tune", "hopeless");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("one-trial.toml");
    // One trial: the unmodelled payload's error cannot be learned away
    // before the budget ends, whatever the law.
    std::fs::write(&file, DIVERGING_D_LAW.replace("trials = 15", "trials = 1")).unwrap();
    let o = coilc(&["tune", file.to_str().unwrap(), "--quiet"]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(3), "{stdout}");
    assert!(
        stdout.contains("no candidate made coilc reach μ"),
        "{stdout}"
    );
    assert!(stdout.contains("limited by: "), "{stdout}");
    // The tuned file is still written (with the closest law), beside FILE.
    let tuned = std::fs::read_to_string(dir.join("one-trial.tuned.toml")).unwrap();
    assert!(tuned.contains("No candidate reached mu"), "{tuned}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn tune_refuses_an_unknown_method_and_vary_key() {
    let dir = tmp("tune", "bad-args");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("f.toml");
    std::fs::write(&file, DIVERGING_D_LAW).unwrap();
    let o = coilc(&["tune", file.to_str().unwrap(), "--method", "pid"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown method `pid`"));
    let o = coilc(&["tune", file.to_str().unwrap(), "--vary", "gains"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("only `--vary feedback`"));
    assert!(!dir.join("f.tuned.toml").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
