//! Runs that survive a diverging method and summaries that tell the truth:
//! standard ILC blowing up on the planar two-link arm leaves BEA's and
//! COILC's results written (exactly as a run without it writes them), with
//! the standard run's `status`; every method reports whether accuracy held,
//! and a stopped final trial's error comes with its stop time.

mod common;

use std::path::{Path, PathBuf};

use common::{coilc, ok, tmp};
use serde_json::Value;

fn json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

/// The planar two-link example with an aggressive, unclamped D law and
/// torque limits far beyond the motors': standard ILC's input grows without
/// bound until the simulated state overflows; BEA's and COILC's trials stop.
fn diverging(dir: &Path) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let base = ok(&coilc(&["example", "planar-2link"]));
    let f = dir.join("diverging.toml");
    std::fs::write(&f, base).unwrap();
    f
}

const DIVERGING: [&str; 8] = [
    "--set",
    "law.gd_over_kd=12.0",
    "--set",
    "law.clamp_to_torque_limits=false",
    "--set",
    "limits.torque_nm=[1e6, 1e6]",
    "--trials",
    "8",
];

#[test]
fn a_diverging_standard_run_keeps_the_other_methods_results() {
    let d = tmp("outcomes", "diverge");
    let f = diverging(&d);
    let out = d.join("out");
    let mut args = vec![
        "run",
        f.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(DIVERGING);
    let o = coilc(&args);
    let stdout = ok(&o);
    let stderr = String::from_utf8_lossy(&o.stderr);
    let s = json(&out.join("summary.json"));
    let st = &s["methods"]["standard"];
    let status = st["status"].as_str().unwrap();
    assert!(
        status.starts_with("diverged at trial ")
            && status.contains(": the simulated state became non-finite at t = "),
        "{status}"
    );
    assert_eq!(st["diverged"], true);
    // The trials before the blow-up are kept: as many as the status says.
    let at: usize = status["diverged at trial ".len()..]
        .split(':')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!((1..8).contains(&at), "{status}");
    assert_eq!(st["trials"].as_array().unwrap().len(), at);
    assert!(out.join("standard/trials.csv").is_file());
    // The table and the warning say so, and how to drop the method.
    assert!(stdout.contains(status), "{stdout}");
    assert!(
        stderr.contains(r#"--set 'part=[{ key = "main", methods = ["bea", "coilc"] }]'"#),
        "{stderr}"
    );
    for m in ["bea", "coilc"] {
        assert_eq!(s["methods"][m]["status"], "ok", "{m}");
        assert_eq!(s["methods"][m]["diverged"], false, "{m}");
        assert_eq!(
            s["methods"][m]["trials"].as_array().unwrap().len(),
            8,
            "{m}"
        );
        assert!(out.join(m).join("trials.csv").is_file(), "{m}");
    }

    // Dropping the method as the warning says gives BEA and COILC the same
    // results: the blow-up did not touch them.
    let out2 = d.join("out2");
    let mut args = vec![
        "run",
        f.to_str().unwrap(),
        "--quiet",
        "--out",
        out2.to_str().unwrap(),
    ];
    args.extend(DIVERGING);
    args.extend([
        "--set",
        r#"part=[{ key = "main", methods = ["bea", "coilc"] }]"#,
    ]);
    ok(&coilc(&args));
    let s2 = json(&out2.join("summary.json"));
    assert!(s2["methods"]["standard"].is_null());
    for m in ["bea", "coilc"] {
        assert_eq!(s["methods"][m]["trials"], s2["methods"][m]["trials"], "{m}");
    }
}

#[test]
fn the_summary_says_whether_accuracy_held_and_qualifies_a_stopped_error() {
    let d = tmp("outcomes", "truth");
    let out = d.join("out");
    // The paper's main comparison on a short budget.
    let o = coilc(&[
        "run",
        "--trials",
        "4",
        "--skip-part",
        "transient_growth",
        "--skip-part",
        "epsilon_study",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    ok(&o);
    let s = json(&out.join("summary.json"));
    let duration = s["settings"]["duration_s"].as_f64().unwrap();
    let mu = s["settings"]["mu_rad"].as_f64().unwrap();
    for (name, m) in s["methods"].as_object().unwrap() {
        let trials = m["trials"].as_array().unwrap();
        // A trial is accurate only if it ran to T with max|e| ≤ μ: recompute
        // from the per-trial rows.
        let accurate: Vec<bool> = trials
            .iter()
            .map(|t| t["stop_reason"] == "completed" && t["max_error_rad"].as_f64().unwrap() <= mu)
            .collect();
        let first = accurate.iter().position(|&a| a);
        assert_eq!(
            m["first_accurate_trial"].as_u64().map(|x| x as usize),
            first,
            "{name}"
        );
        let lost = first.and_then(|f| (f + 1..accurate.len()).find(|&l| !accurate[l]));
        assert_eq!(
            m["accuracy_lost_at_trial"].as_u64().map(|x| x as usize),
            lost,
            "{name}"
        );
        assert_eq!(
            m["stayed_accurate"],
            first.is_some() && lost.is_none(),
            "{name}"
        );
        let last = trials.last().unwrap();
        assert_eq!(m["final_max_error_rad"], last["max_error_rad"], "{name}");
        assert_eq!(m["final_stop_time_s"], last["stop_time_s"], "{name}");
        assert_eq!(m["final_stop_reason"], last["stop_reason"], "{name}");
        let frac = m["final_fraction_of_T"].as_f64().unwrap();
        let want = last["stop_time_s"].as_f64().unwrap() / duration;
        assert!((frac - want).abs() < 1e-12, "{name}: {frac} vs {want}");
    }
    // BEA's and COILC's first trials stop before T in the paper's setup
    // (error bound, position limit): the table gives the last one's error
    // with its stop time and the fraction of T, as summary.json has them.
    let stdout = String::from_utf8_lossy(&o.stdout);
    for name in ["bea", "coilc"] {
        let m = &s["methods"][name];
        assert_ne!(m["final_stop_reason"], "completed", "{name}");
        let stop = m["final_stop_time_s"].as_f64().unwrap();
        let want = format!(
            "{:.4} over [0, {stop:.3} s] ({:.1} % of T)",
            m["final_max_error_rad"].as_f64().unwrap(),
            100.0 * stop / duration
        );
        assert!(stdout.contains(&want), "{name}: {want}\n{stdout}");
        assert_eq!(m["stayed_accurate"], false, "{name}: never accurate");
    }
}
