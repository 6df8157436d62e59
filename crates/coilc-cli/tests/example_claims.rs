//! What the shipped examples' comments say of them holds: each claim in a
//! file's header is checked here on a full run of that file.

mod common;

use common::{coilc, ok, run_summary, tmp};
use serde_json::Value;

fn run_example(name: &str) -> Value {
    let dir = tmp("claims", name);
    ok(&coilc(&["example", name, "--out", dir.to_str().unwrap()]));
    let file = dir.join(format!("{name}.toml"));
    let summary = run_summary(&file, &dir.join("results"), &[]);
    let _ = std::fs::remove_dir_all(&dir);
    summary
}

#[test]
fn planar_2link_does_what_its_header_says() {
    let s = run_example("planar-2link");
    let m = |name: &str| s["methods"][name].clone();
    let (standard, bea, coilc_m) = (m("standard"), m("bea"), m("coilc"));
    // "standard ILC leaves the box in its first trials"
    assert!(standard["violations"].as_u64().unwrap() > 0, "{standard}");
    assert!(standard["trials"][0]["violations"].as_u64().unwrap() > 0);
    // "COILC's first trials stop at the elbow's limits (its speed limit,
    // then its upper position limit) and it learns the payload away within
    // the 40 trials"
    let trials = coilc_m["trials"].as_array().unwrap();
    assert_eq!(trials[0]["stop_reason"], "velocity_max:2");
    assert_eq!(trials[1]["stop_reason"], "position_max:2");
    for t in trials {
        let reason = t["stop_reason"].as_str().unwrap();
        assert!(reason == "completed" || reason.ends_with(":2"), "{reason}");
    }
    assert_eq!(coilc_m["violations"].as_u64(), Some(0), "{coilc_m}");
    let first = coilc_m["first_accurate_trial"]
        .as_u64()
        .expect("COILC reaches mu");
    assert!(first < 40, "{first}");
    // "BEA stays inside the box too but does not reach mu within them"
    assert_eq!(bea["violations"].as_u64(), Some(0), "{bea}");
    assert!(bea["first_accurate_trial"].is_null(), "{bea}");
    assert_eq!(bea["trials"][0]["stop_reason"], "error_bound");
}

/// Every `docs/NAME.md` that a shipped example, the README or the
/// architecture notes point a reader to exists.
#[test]
fn every_docs_file_the_project_names_exists() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut texts = vec![
        std::fs::read_to_string(root.join("README.md")).unwrap(),
        std::fs::read_to_string(root.join("ARCHITECTURE.md")).unwrap(),
    ];
    for e in std::fs::read_dir(root.join("crates/coilc/experiments")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            texts.push(std::fs::read_to_string(p).unwrap());
        }
    }
    let mut named = 0;
    for t in &texts {
        for (i, _) in t.match_indices("docs/") {
            let rest = &t[i + 5..];
            let end = rest
                .find(|c: char| !(c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.'))
                .unwrap_or(rest.len());
            let name = rest[..end].trim_end_matches('.');
            if name.ends_with(".md") {
                named += 1;
                assert!(
                    root.join("docs").join(name).is_file(),
                    "docs/{name} is named but missing"
                );
            }
        }
    }
    assert!(
        named > 0,
        "no docs/*.md reference found: the scan is broken"
    );
}

/// Height (m, base frame) of the UR5's `tool0` at joint positions `q` by
/// the model's forward kinematics ([`coilc::forward_kinematics`] and
/// [`coilc::Model::frame_pose`]) — a second algorithm beside the
/// workspace rule's stack-only walk.
fn tool0_height(model: &coilc::Model, data: &mut coilc::Data, q: &[f64]) -> f64 {
    coilc::forward_kinematics(model, data, q).unwrap();
    model.frame_pose(data, "tool0").expect("the UR5 has tool0")[(2, 3)]
}

/// Rows of a trial CSV (`t_s, q1_rad … q6_rad, …`) with the tool below
/// `table_z`, and the smallest height minus `table_z` (m).
fn below_table_in_csv(path: &std::path::Path, model: &coilc::Model, table_z: f64) -> (usize, f64) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let cols: Vec<usize> = (1..=6)
        .map(|j| {
            let name = format!("q{j}_rad");
            header.iter().position(|h| *h == name).expect("q columns")
        })
        .collect();
    let mut data = coilc::Data::new(model);
    let (mut below, mut min) = (0, f64::INFINITY);
    let mut rows = 0;
    for line in lines {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let q: Vec<f64> = cols.iter().map(|&c| v[c]).collect();
        let c = tool0_height(model, &mut data, &q) - table_z;
        below += usize::from(c < 0.0);
        min = min.min(c);
        rows += 1;
    }
    assert!(rows > 0, "{} has no rows", path.display());
    (below, min)
}

/// One method's trials recounted from their recorded joint positions.
#[derive(Debug, Default)]
struct Recount {
    /// Per trial, the recorded rows with the tool below the table.
    below: Vec<usize>,
    /// Smallest height above the table over every trial, m.
    min_clearance_m: f64,
}

/// The `ur5-table` example (`coilc example ur5-table`; README, "Workspace
/// constraints"): the UR5 carrying an unmodelled part along a path that
/// dips towards a table. Measured on the trials' recorded joint positions
/// (every trial, in a library run of the same file, and the trial files of
/// the CLI's run) with the model's forward kinematics: standard ILC drives
/// the tool through the table but stays finite; COILC never goes below it
/// and reaches μ; BEA is admissible (no refusal, no workspace warning) and
/// slower than COILC.
#[test]
fn ur5_table_does_what_its_header_says() {
    let dir = tmp("claims", "ur5-table");
    let written = ok(&coilc(&[
        "example",
        "ur5-table",
        "--out",
        dir.to_str().unwrap(),
    ]));
    assert_eq!(written.lines().count(), 2, "{written}");
    // The URDF written is the fixture, byte for byte, with the hash its
    // provenance line (crates/coilc/experiments/README.md) states.
    let fixture =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../coilc/tests/fixtures/ur5.urdf");
    let urdf = std::fs::read(dir.join("ur5.urdf")).unwrap();
    assert!(
        urdf == std::fs::read(fixture).unwrap(),
        "ur5.urdf differs from the fixture"
    );
    assert_eq!(
        coilc::experiment::sha256_hex(&urdf),
        "cede880fc2a987ef9dd23bbcda3e0ad1e7b1df8b58d638d100cfbff8ebc806cb"
    );
    let file = dir.join("ur5-table.toml");

    // `coilc check` passes it, reports the table's clearance, and has no
    // warning that BEA's tube leaves the table constraint.
    let check = ok(&coilc(&["check", file.to_str().unwrap()]));
    assert!(check.contains(": ok"), "{check}");
    assert!(check.contains("workspace `table@tool0`"), "{check}");
    assert!(!check.contains("BEA's tube"), "{check}");

    // The CLI's run: every method ran (none refused or dropped), finite.
    let s = run_summary(&file, &dir.join("results"), &[]);
    let m = |name: &str| s["methods"][name].clone();
    let (standard, bea, coilc_m) = (m("standard"), m("bea"), m("coilc"));
    for x in [&standard, &bea, &coilc_m] {
        assert_eq!(x["status"], "ok", "{x}");
        assert_eq!(x["trials"].as_array().unwrap().len(), 30, "{x}");
    }

    // The same file through the library, every trial kept whole.
    let plan = coilc::experiment::prepare(&file, &["output.trials=all".to_string()])
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(
        plan.offset.iter().all(|&o| o == 0.0),
        "user = model coordinates"
    );
    let ws = &plan.resolved.workspace;
    assert_eq!(ws.len(), 1);
    assert_eq!(
        (ws[0].name.as_str(), ws[0].frame.as_str()),
        ("table", "tool0")
    );
    assert_eq!(ws[0].halfspace.len(), 1);
    assert_eq!(ws[0].halfspace[0].normal, [0.0, 0.0, -1.0]);
    let table_z = -ws[0].halfspace[0].offset_m;
    let out = coilc::experiment::run_plan(&plan, &Default::default(), |_, _| {}).unwrap();
    let mut data = coilc::Data::new(&plan.truth);
    let mut recount = std::collections::HashMap::new();
    for r in &out.runs {
        let name = r.method.to_string();
        assert_eq!(
            r.kept.len(),
            r.outcome.trials.len(),
            "{name}: every trial kept"
        );
        let mut rc = Recount {
            min_clearance_m: f64::INFINITY,
            ..Default::default()
        };
        for (k, metrics) in r.kept.iter().zip(&r.outcome.trials) {
            let rec = &k.record;
            let mut below = 0;
            for row in 0..rec.len() {
                let c = tool0_height(&plan.truth, &mut data, rec.q().sample(row)) - table_z;
                below += usize::from(c < 0.0);
                rc.min_clearance_m = rc.min_clearance_m.min(c);
            }
            // The library's own count (the workspace rule's kinematics)
            // agrees with this recount.
            assert_eq!(
                metrics.workspace_samples_outside, below,
                "{name} trial {}",
                k.trial
            );
            rc.below.push(below);
        }
        // The library run is the CLI's run.
        let cli = m(&name);
        assert_eq!(
            cli["first_accurate_trial"].as_u64(),
            r.outcome.summary.first_accurate_trial.map(|t| t as u64),
            "{name}"
        );
        recount.insert(name, rc);
    }
    let (rs, rb, rcoilc) = (&recount["standard"], &recount["bea"], &recount["coilc"]);

    // Standard ILC drives the tool through the table, in its first trials.
    assert!(rs.below[0] > 0, "{rs:?}");
    assert!(rs.min_clearance_m < 0.0, "{rs:?}");
    // The CLI's trial file of standard ILC's trial 0 holds the same samples.
    let (below0, min0) = below_table_in_csv(
        &dir.join("results/standard/trial_000.csv"),
        &plan.truth,
        table_z,
    );
    assert_eq!(below0, rs.below[0]);
    assert!(min0 < 0.0, "{min0}");

    // COILC never goes below the table, stops at it first, and reaches μ.
    assert!(rcoilc.below.iter().all(|&b| b == 0), "{rcoilc:?}");
    assert!(rcoilc.min_clearance_m >= 0.0, "{rcoilc:?}");
    assert_eq!(coilc_m["trials"][0]["stop_reason"], "workspace:table@tool0");
    assert!(coilc_m["final_max_error_rad"].as_f64().unwrap() <= plan.mu);
    let first = coilc_m["first_accurate_trial"]
        .as_u64()
        .expect("COILC reaches mu");
    // Its trial files (0, 1, 2, 5, 10, the first accurate, the last) too.
    let mut files = 0;
    for t in coilc_m["trials"].as_array().unwrap() {
        let name = format!("coilc/trial_{:03}.csv", t["trial"].as_u64().unwrap());
        let p = dir.join("results").join(&name);
        if p.is_file() {
            let (below, min) = below_table_in_csv(&p, &plan.truth, table_z);
            assert_eq!(below, 0, "{name}");
            assert!(min >= 0.0, "{name}: {min}");
            files += 1;
        }
    }
    assert_eq!(files, 7, "the selected trials' files");

    // ... in as many trials as standard ILC, with less robot time.
    assert_eq!(standard["first_accurate_trial"].as_u64(), Some(first));
    let rt = |x: &Value| x["robot_time_s"].as_f64();
    assert!(rt(&coilc_m).unwrap() < rt(&standard).unwrap());

    // BEA never goes below it either, but is slower than COILC: its tube
    // cuts its trials short.
    assert!(rb.below.iter().all(|&b| b == 0), "{rb:?}");
    assert_eq!(bea["trials"][0]["stop_reason"], "error_bound");
    match bea["first_accurate_trial"].as_u64() {
        None => {}
        Some(b) => {
            assert!(b > first, "{bea}");
            assert!(rt(&bea).unwrap() > rt(&coilc_m).unwrap(), "{bea}");
        }
    }

    eprintln!(
        "ur5-table: method, first accurate, robot time (s), min clearance (m), samples below"
    );
    for (name, x, r) in [
        ("standard", &standard, rs),
        ("bea", &bea, rb),
        ("coilc", &coilc_m, rcoilc),
    ] {
        eprintln!(
            "{name:<9} {:>4} {:>9.3} {:>11.3e} {:>6}",
            x["first_accurate_trial"],
            rt(x).unwrap_or(f64::NAN),
            r.min_clearance_m,
            r.below.iter().sum::<usize>()
        );
    }

    // Regression check of the figures the README quotes.
    for t in 0..4 {
        let want = if t < 2 {
            "workspace:table@tool0"
        } else {
            "velocity_min:1"
        };
        assert_eq!(coilc_m["trials"][t]["stop_reason"], want, "trial {t}");
    }
    assert_eq!(
        standard["violations"].as_u64(),
        Some(0),
        "inside the joint box"
    );
    assert_eq!(&rs.below[..3], &[390, 321, 0]);
    assert_eq!(standard["first_accurate_trial"].as_u64(), Some(9));
    assert_eq!(bea["first_accurate_trial"].as_u64(), Some(27));
    assert_eq!(first, 9);
    let close = |x: &Value, want: f64| (rt(x).unwrap() - want).abs() <= 5e-4;
    assert!(close(&standard, 16.0), "{standard}");
    assert!(close(&bea, 23.273), "{bea}");
    assert!(close(&coilc_m, 13.288), "{coilc_m}");
    assert_eq!(rs.below.iter().sum::<usize>(), 711, "{rs:?}");
    assert!((rs.min_clearance_m - -0.0525).abs() <= 5e-5, "{rs:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
