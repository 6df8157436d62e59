//! `coilc run` end to end on a short budget: every promised file is written,
//! `summary.json` has the documented shape and agrees with the per-method
//! `trials.csv` and the sample files, and bad arguments fail with exit 2.

use std::path::PathBuf;
use std::process::Command;

use serde_json::Value;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("coilc-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn coilc(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_coilc"))
        .args(args)
        .output()
        .unwrap()
}

fn csv(path: &PathBuf) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    (
        header,
        lines
            .map(|l| l.split(',').map(String::from).collect())
            .collect(),
    )
}

#[test]
fn short_run_writes_a_consistent_report() {
    let out = tmp("short");
    let o = coilc(&[
        "run",
        "--trials",
        "3",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("first accurate trial"), "{stdout}");

    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for part in [&summary["methods"], &summary["transient_growth"]["methods"]] {
        for m in ["standard", "bea", "coilc"] {
            let s = &part[m];
            assert!(s["first_accurate_trial"].is_null() || s["first_accurate_trial"].is_u64());
            assert!(s["violations"].is_u64());
            assert_eq!(s["trials"].as_array().unwrap().len(), 3, "{m}");
        }
    }
    assert!(summary["settings"]["learning_law"]["description"].is_string());
    assert!(summary["transient_growth"]["settings"]["diagnostic"]["kind"].is_string());
    assert_eq!(summary["settings"]["eps_rad"].as_f64().unwrap(), 0.1);

    for m in ["standard", "bea", "coilc"] {
        let dir = out.join(m);
        let (header, rows) = csv(&dir.join("trials.csv"));
        assert_eq!(
            header[..4],
            ["trial", "stop_time_s", "stop_reason", "max_error_rad"]
        );
        let trials = summary["methods"][m]["trials"].as_array().unwrap();
        for (row, t) in rows.iter().zip(trials) {
            let s: f64 = row[1].parse().unwrap();
            assert!((s - t["stop_time_s"].as_f64().unwrap()).abs() < 1e-12);
            assert_eq!(row[2], t["stop_reason"].as_str().unwrap());
        }
        // Sample file of trial 0: headers with units, last row at S_0, the
        // desired position is q + e.
        let (header, rows) = csv(&dir.join("trial_000.csv"));
        assert_eq!(header.len(), 1 + 6 * 6);
        assert_eq!(header[31], "yd1_rad");
        for row in rows.iter().step_by(97) {
            let v: Vec<f64> = row.iter().map(|c| c.parse().unwrap()).collect();
            for j in 0..6 {
                assert!((v[31 + j] - (v[1 + j] + v[25 + j])).abs() < 1e-12);
            }
        }
        assert_eq!(header[0], "t_s");
        assert_eq!(header[1], "q1_rad");
        assert_eq!(header[7], "qd1_rad_s");
        assert_eq!(header[13], "tau1_Nm");
        assert_eq!(header[19], "u1_Nm");
        assert_eq!(header[25], "e1_rad");
        let t_last: f64 = rows.last().unwrap()[0].parse().unwrap();
        assert!((t_last - trials[0]["stop_time_s"].as_f64().unwrap()).abs() < 1e-12);
        assert!(dir.join("learned_input.csv").exists());
    }
    for f in [
        "fig1_transient_growth.svg",
        "fig5_link2_trajectories.svg",
        "fig6_duration_and_error.svg",
        "fig7_tracking_process.svg",
    ] {
        let svg = std::fs::read_to_string(out.join(f)).unwrap();
        assert!(svg.starts_with("<svg") || svg.starts_with("<?xml"), "{f}");
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("<svg") && !html.contains("src=\"http"));
    assert_eq!(
        html.matches("<figure").count(),
        html.matches("</figure>").count()
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn bad_arguments_fail_cleanly() {
    let o = coilc(&[
        "run",
        "--trials",
        "0",
        "--quiet",
        "--out",
        tmp("bad").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("`run.trials` must be 1") && err.contains("set on the command line"),
        "{err}"
    );
    assert!(!err.contains("panicked"));
    let o = coilc(&["run", "--trials", "x"]);
    assert_eq!(o.status.code(), Some(2));
    // ε = μ + δ = 0.125 rad is wider than y_d's 0.105 rad margin on joint 2:
    // BEA's eq. 11 refuses the trajectory before any trial runs. Where BEA
    // is the part's only method the run is refused...
    let out = tmp("inadmissible");
    let o = coilc(&[
        "run",
        "--delta",
        "0.06",
        "--set",
        r#"part=[{ key = "main", methods = ["bea"] }]"#,
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("`bea` cannot run") && err.contains("joint 2") && err.contains("0.1050"),
        "{err}"
    );
    // ... naming the δ that would be admissible (0.105 − μ = 0.040 rad).
    assert!(err.contains("`accuracy.delta_rad` ≤ 0.0400 rad"), "{err}");
    assert!(!out.exists(), "a refused run writes nothing");
    // ... and beside other methods it is dropped with a warning.
    let dir = tmp("paper-file");
    assert!(coilc(&["example", "paper", "--out", dir.to_str().unwrap()])
        .status
        .success());
    let paper = dir.join("paper.toml");
    let o = coilc(&[
        "check",
        "--set",
        "accuracy.delta_rad=0.06",
        paper.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{o:?}");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("warning: `bea` cannot run")
            && stdout.contains("dropped from part `main`, the other methods run"),
        "{stdout}"
    );
    let o = coilc(&["run", "--payload", "-1", "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("arm.payload.mass_kg"), "{err}");
}

/// `first_accurate_trial` and `robot_time_s` in `summary.json` follow from
/// the per-trial CSV by their definitions: the first full-length trial
/// with `sup ‖e‖ ≤ μ`, and `Σ S_l` over trials `0 …` that one.
#[test]
fn summary_follows_from_the_trial_rows() {
    let out = tmp("defs");
    let o = coilc(&[
        "run",
        "--trials",
        "12",
        "--skip-transient-growth",
        "--skip-epsilon-study",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let mu = summary["settings"]["mu_rad"].as_f64().unwrap();
    let mut accurate_somewhere = false;
    for m in ["standard", "bea", "coilc"] {
        let (_, rows) = csv(&out.join(m).join("trials.csv"));
        let first = rows
            .iter()
            .position(|r| r[2] == "completed" && r[3].parse::<f64>().unwrap() <= mu);
        let s = &summary["methods"][m];
        assert_eq!(
            s["first_accurate_trial"].as_u64().map(|v| v as usize),
            first,
            "{m}"
        );
        match first {
            Some(l) => {
                accurate_somewhere = true;
                let robot: f64 = rows[..=l]
                    .iter()
                    .map(|r| r[1].parse::<f64>().unwrap())
                    .sum();
                assert!(
                    (s["robot_time_s"].as_f64().unwrap() - robot).abs() < 1e-9,
                    "{m}"
                );
            }
            None => assert!(s["robot_time_s"].is_null()),
        }
        let outside: u64 = rows.iter().map(|r| r[4].parse::<u64>().unwrap()).sum();
        assert_eq!(s["violations"].as_u64().unwrap(), outside, "{m}");
    }
    // With 12 trials at least one method is accurate, so the Some branch ran.
    assert!(accurate_somewhere);
    let _ = std::fs::remove_dir_all(&out);
}
