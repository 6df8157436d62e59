//! The convergence verdict in `coilc check` and `summary.json`: laws that
//! grow or diverge on the simulated arm under the estimate's controller are
//! called so, with the plant named; a PD law with a Q-filter that converges
//! is not called divergent; the README's two-link example gets a verdict
//! that says its torque saturates.

mod common;

use common::{coilc, ok, tmp};
use serde_json::Value;
use std::path::{Path, PathBuf};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

/// The two-link file of the README fixture with `law` as its `[law]`,
/// roomy torque limits and `trials` trials, written to a scratch file.
fn two_link(name: &str, law: &str, trials: usize) -> PathBuf {
    let base = std::fs::read_to_string(fixture("readme-two-link.toml")).unwrap();
    let head = base.split("[law]").next().unwrap();
    let text = format!(
        "{}[run]\ntrials = {trials}\n[law]\n{law}\n",
        head.replace("torque_nm = [60.0, 30.0]", "torque_nm = [200.0, 100.0]")
    );
    let dir = tmp("verdict", name);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("exp.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// The `verdict: …` phrase of `check`'s line for part `main`.
fn verdict_line(out: &str) -> String {
    let line = out
        .lines()
        .find(|l| l.trim_start().starts_with("part `main`"))
        .unwrap_or_else(|| panic!("no part line in\n{out}"));
    line.split("verdict: ")
        .nth(1)
        .unwrap_or_else(|| panic!("no verdict in {line}"))
        .to_string()
}

#[test]
fn aggressive_d_law_is_called_divergent_and_names_the_plant() {
    let f = two_link("d3", "signal = \"d\"\ngd_over_kd = 3.0", 20);
    let out = ok(&coilc(&["check", f.to_str().unwrap()]));
    let v = verdict_line(&out);
    assert!(
        v.starts_with("diverges within") || v.starts_with("transient growth"),
        "{v}"
    );
    assert!(v.contains("on the simulated arm"), "{v}");
    assert!(v.contains("joint "), "names the joint: {v}");
    assert!(
        out.contains("warning: part `main`: convergence verdict:"),
        "{out}"
    );
}

#[test]
fn pd_law_with_a_q_filter_is_not_called_divergent_and_summary_has_the_verdict() {
    let f = two_link(
        "pdq",
        "signal = \"pd\"\ngp_over_kp = 1.0\ngd_over_kd = 1.0\nq_filter_hz = 2.0",
        4,
    );
    let v = verdict_line(&ok(&coilc(&["check", f.to_str().unwrap()])));
    assert!(v.starts_with("monotone within 4 trials"), "{v}");
    // The run's summary carries the same verdict, and the trials did not grow.
    let out = tmp("verdict", "pdq-run");
    ok(&coilc(&[
        "run",
        f.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]));
    let s: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let d = &s["settings"]["diagnostic"]["verdict"];
    assert_eq!(d["kind"], "monotone", "{d}");
    assert_eq!(d["plant"], "the simulated arm");
    assert_eq!(d["predicted_max_error_rad"].as_array().unwrap().len(), 4);
    let trials = s["methods"]["standard"]["trials"].as_array().unwrap();
    let e: Vec<f64> = trials
        .iter()
        .map(|t| t["max_error_rad"].as_f64().unwrap())
        .collect();
    assert!(e.iter().all(|x| *x <= e[0]), "standard ILC errors {e:?}");
    // The prediction's first trial is the simulated one's within 10 %.
    let p0 = d["predicted_max_error_rad"][0].as_f64().unwrap();
    assert!(
        (p0 - e[0]).abs() <= 0.1 * e[0],
        "predicted {p0}, simulated {}",
        e[0]
    );
}

#[test]
fn readme_two_link_example_verdict_says_the_torque_saturates() {
    // As shipped, the path needs more torque than its limits: the
    // feasibility check refuses it before any verdict.
    let f = fixture("readme-two-link.toml");
    let o = coilc(&["check", f.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    // With limits just above y_d's own torque (80.6 N·m, 33.1 N·m), the
    // verdict says the learning transient still saturates joint 1: the
    // linearised loop's first trial needs about 82 N·m.
    let text = std::fs::read_to_string(&f)
        .unwrap()
        .replace("torque_nm = [60.0, 30.0]", "torque_nm = [82.0, 34.0]");
    let dir = tmp("verdict", "readme82");
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("exp.toml");
    std::fs::write(&f, text).unwrap();
    let out = ok(&coilc(&["check", f.to_str().unwrap()]));
    let v = verdict_line(&out);
    assert!(v.contains("on the simulated arm"), "{v}");
    let needs = v
        .split("joint 1 needs ")
        .nth(1)
        .unwrap_or_else(|| panic!("no saturation in {v}"));
    let nm: f64 = needs.split(' ').next().unwrap().parse().unwrap();
    assert!((82.0..90.0).contains(&nm), "{nm} N·m in {v}");
    assert!(v.contains("> 82.0 N·m"), "{v}");
    assert!(
        out.contains("warning: part `main`: convergence verdict:"),
        "{out}"
    );
}
