//! `[[workspace]]` constraints in a run's and a sweep's outputs, through
//! the built binary: `summary.json`'s counts are a recount of the kept
//! trials' per-sample files with the tip's height in closed form, COILC
//! never leaves the region, the report holds the clearance figure, a run
//! without constraints keeps its keys, and workspace keys are sweepable.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

mod common;
use common::{coilc, ok, run_summary};

use serde_json::Value;

fn tmp(name: &str) -> PathBuf {
    let d = common::tmp("workspace", name);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The floor under the two-link arm's tip: allowed where `y ≥ 0.06 m`
/// (`−y ≤ −0.06`). Trial 0's elbow sag (0.3 rad, `coilc check`) takes
/// standard ILC's tip below it.
const FLOOR: &str = r#"
[[workspace]]
name = "floor"
frame = "tip"
halfspace = [{ normal = [0.0, -1.0, 0.0], offset_m = -0.06 }]
"#;

/// The shipped two-link example with `extra` appended, written into `dir`.
fn two_link(dir: &Path, extra: &str) -> PathBuf {
    let base = ok(&coilc(&["example", "planar-2link"]));
    let p = dir.join("ws.toml");
    std::fs::write(&p, format!("{base}\n{extra}")).unwrap();
    p
}

/// The tip's clearance above a floor at `floor_m` in closed form: the DH
/// table's links are `a = 0.5 m` and `0.4 m` in the x-y plane, so the tip
/// is at `y = 0.5 sin q1 + 0.4 sin(q1 + q2)` (a second algorithm to the
/// library's forward kinematics).
fn clearance(q1: f64, q2: f64, floor_m: f64) -> f64 {
    0.5 * q1.sin() + 0.4 * (q1 + q2).sin() - floor_m
}

/// Per recorded row of a `trial_LLL.csv`, the closed-form clearance.
fn trial_clearances(path: &Path, floor_m: f64) -> Vec<f64> {
    let text = read(path);
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let (i1, i2) = (
        head.iter().position(|c| *c == "q1_rad").unwrap(),
        head.iter().position(|c| *c == "q2_rad").unwrap(),
    );
    lines
        .map(|l| {
            let f: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            clearance(f[i1], f[i2], floor_m)
        })
        .collect()
}

#[test]
fn summary_counts_are_a_recount_of_the_kept_trials_and_the_report_draws_the_clearance() {
    let d = tmp("run");
    let f = two_link(&d, FLOOR);
    let out = d.join("out");
    let o = coilc(&[
        "run",
        f.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--set",
        "run.trials=3",
        "--set",
        "output.trials=all",
    ]);
    let stdout = ok(&o);
    let s: Value = serde_json::from_str(&read(&out.join("summary.json"))).unwrap();
    let methods = s["methods"].as_object().unwrap();
    assert_eq!(
        methods.keys().cloned().collect::<BTreeSet<_>>(),
        ["bea", "coilc", "standard"]
            .map(String::from)
            .into_iter()
            .collect()
    );
    for (name, m) in methods {
        let trials = m["trials"].as_array().unwrap();
        let mut total = 0;
        for t in trials {
            let l = t["trial"].as_u64().unwrap();
            let c = trial_clearances(&out.join(name).join(format!("trial_{l:03}.csv")), 0.06);
            // A stop on the constraint records its row on the allowed side
            // (to the event tolerance), so a hair below 0 in the closed form
            // is still inside.
            let outside = c.iter().filter(|&&x| x < -1e-12).count();
            let near = c.iter().filter(|&&x| x.abs() <= 1e-12).count();
            let counted = t["workspace_violations"].as_u64().unwrap() as usize;
            assert!(
                (outside..=outside + near).contains(&counted),
                "{name} trial {l}: summary {counted}, recount {outside} (+{near} on the plane)"
            );
            let min = c.iter().copied().fold(f64::INFINITY, f64::min);
            let reported = t["min_workspace_clearance_m"].as_f64().unwrap();
            assert!(
                (reported - min).abs() < 1e-12,
                "{name} trial {l}: min clearance {reported} m, closed form {min} m"
            );
            total += counted;
        }
        assert_eq!(m["workspace_violations"].as_u64().unwrap() as usize, total);
        assert_eq!(
            m["workspace_violations_by_constraint"],
            serde_json::json!({ "floor@tip": total }),
            "{name}"
        );
    }
    // Standard ILC crosses the floor; COILC stops before it.
    assert!(
        s["methods"]["standard"]["workspace_violations"]
            .as_u64()
            .unwrap()
            > 0
    );
    assert_eq!(s["methods"]["coilc"]["workspace_violations"], 0);
    // The terminal's methods table has the column, standard's count in it.
    assert!(stdout.contains("workspace violations"), "{stdout}");
    // trials.csv too.
    let tc = read(&out.join("standard").join("trials.csv"));
    assert!(tc
        .lines()
        .next()
        .unwrap()
        .ends_with(",workspace_violations,min_workspace_clearance_m"));

    // The clearance figure: SVG and Vega-Lite, named by the constraint, in
    // the report; its trial-0 standard series dips below the limit at 0,
    // as the recount says.
    let svg = read(&out.join("workspace_floor_clearance.svg"));
    assert!(svg.contains("floor@tip"));
    let vl: Value =
        serde_json::from_str(&read(&out.join("workspace_floor_clearance.vl.json"))).unwrap();
    let text = vl.to_string();
    assert!(text.contains("floor@tip") && text.contains("limit (clearance 0)"));
    let panels = vl["concat"].as_array().unwrap();
    assert_eq!(panels.len(), 3, "one panel per method");
    let lowest = |panel: &Value, series: &str| -> f64 {
        panel["layer"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|l| l["data"]["values"].as_array().cloned().unwrap_or_default())
            .filter(|v| v["series"] == series)
            .filter_map(|v| v["y"].as_f64())
            .fold(f64::INFINITY, f64::min)
    };
    let std_min = s["methods"]["standard"]["trials"][0]["min_workspace_clearance_m"]
        .as_f64()
        .unwrap();
    assert!(std_min < 0.0);
    let drawn = lowest(&panels[0], "trial 0");
    // The drawn series is thinned for the chart but keeps the dip.
    assert!(
        drawn < 0.0 && drawn >= std_min - 1e-12,
        "{drawn} vs {std_min}"
    );
    let html = read(&out.join("report.html"));
    assert!(html.contains("Workspace constraint floor@tip: clearance"));
    assert!(html.contains("workspace constraint floor@tip"));
}

/// The method keys of `summary.json` before workspace constraints existed
/// (a regression check: a run without `[[workspace]]` keeps its files).
const METHOD_KEYS: [&str; 18] = [
    "accuracy_lost_at_trial",
    "diverged",
    "early_stops",
    "final_fraction_of_T",
    "final_max_error_rad",
    "final_stop_reason",
    "final_stop_time_s",
    "first_accurate_trial",
    "first_trial",
    "robot_time_s",
    "saturated_samples",
    "stayed_accurate",
    "status",
    "total_time_s",
    "trials",
    "velocity_violations",
    "violations",
    "workspace_violations",
];

#[test]
fn a_run_without_workspace_constraints_keeps_its_keys_and_columns() {
    let d = tmp("none");
    let f = two_link(&d, "");
    let out = d.join("out");
    let s = run_summary(&f, &out, &["--set", "run.trials=2"]);
    let text = read(&out.join("summary.json"));
    assert!(!text.contains("workspace"), "{text}");
    let expected: BTreeSet<&str> = METHOD_KEYS[..17].iter().copied().collect();
    for (name, m) in s["methods"].as_object().unwrap() {
        let keys: BTreeSet<&str> = m.as_object().unwrap().keys().map(String::as_str).collect();
        assert_eq!(keys, expected, "{name}");
        let trial: BTreeSet<&str> = m["trials"][0]
            .as_object()
            .unwrap()
            .keys()
            .map(String::as_str)
            .collect();
        assert_eq!(
            trial,
            [
                "trial",
                "stop_time_s",
                "stop_reason",
                "max_error_rad",
                "violations",
                "velocity_violations",
                "saturated_samples",
                "min_bound_distance_rad"
            ]
            .into_iter()
            .collect(),
            "{name}"
        );
        let tc = read(&out.join(name).join("trials.csv"));
        assert!(!tc.contains("workspace"), "{tc}");
    }
    let html = read(&out.join("report.html"));
    assert!(!html.contains("Workspace constraint") && !html.contains("workspace violations"));
    assert!(!out.join("workspace_floor_clearance.svg").exists());
    // With the floor the same run gains exactly the workspace keys.
    let f = two_link(&d, FLOOR);
    let s = run_summary(&f, &d.join("out2"), &["--set", "run.trials=2"]);
    let with: BTreeSet<&str> = s["methods"]["coilc"]
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    let mut all: BTreeSet<&str> = METHOD_KEYS.iter().copied().collect();
    all.insert("workspace_violations_by_constraint");
    assert_eq!(with, all);
}

#[test]
fn a_sweep_over_a_workspace_key_counts_its_violations() {
    let d = tmp("sweep");
    // The grid spells the key with brackets, `--set` with dotted indices.
    let f = two_link(
        &d,
        &format!(
            "{FLOOR}\n[sweep]\n\n[[sweep.grid]]\nkey = \"workspace[0].halfspace[0].offset_m\"\nvalues = [-0.06, -0.03]\n"
        ),
    );
    let out = d.join("sweep");
    ok(&coilc(&[
        "sweep",
        f.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--set",
        "run.trials=3",
    ]));
    let journal = read(&out.join("scenarios.csv"));
    let mut lines = journal.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(head.last(), Some(&"workspace_violations"));
    assert_eq!(head[1], "workspace[0].halfspace[0].offset_m");
    let (mi, wi) = (
        head.iter().position(|c| *c == "method").unwrap(),
        head.len() - 1,
    );
    // Standard ILC's count per scenario, and everyone's sum per method.
    let mut standard = [0u64; 2];
    let mut sums = std::collections::BTreeMap::<String, u64>::new();
    for l in lines {
        let c: Vec<&str> = l.split(',').collect();
        let n: u64 = c[wi].parse().unwrap();
        if c[mi] == "standard" {
            standard[c[0].parse::<usize>().unwrap()] = n;
        }
        if c[mi] == "coilc" {
            assert_eq!(n, 0, "COILC crossed the floor: {l}");
        }
        *sums.entry(c[mi].to_string()).or_default() += n;
    }
    // A floor 3 cm lower is crossed by fewer samples, and still crossed.
    assert!(standard[0] > standard[1] && standard[1] > 0, "{standard:?}");
    let s: Value = serde_json::from_str(&read(&out.join("summary.json"))).unwrap();
    for (m, n) in &sums {
        assert_eq!(
            s["methods"][m]["workspace_violations"].as_u64(),
            Some(*n),
            "{m}"
        );
    }
    let printed = ok(&coilc(&["check", f.to_str().unwrap()]));
    assert!(
        printed.contains("sweep of") && printed.contains("workspace[0].halfspace[0].offset_m"),
        "{printed}"
    );

    // `coilc run` with the second grid point set on the command line
    // (dotted indices) counts what the sweep's scenario 1 counted.
    let run = run_summary(
        &f,
        &d.join("run"),
        &[
            "--set",
            "run.trials=3",
            "--set",
            "workspace.0.halfspace.0.offset_m=-0.03",
        ],
    );
    assert_eq!(
        run["methods"]["standard"]["workspace_violations"].as_u64(),
        Some(standard[1])
    );
}
