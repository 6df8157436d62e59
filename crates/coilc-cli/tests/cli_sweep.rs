//! `coilc sweep` and `coilc merge` through the built binary: the rows do
//! not depend on threads or shards, a killed sweep resumes to the same
//! rows, a diverging scenario is a status and not a failed sweep, the stall
//! detector is quiet on the default experiment, `coilc check` reads the
//! `sweep` section, and every figure is a well-formed, labelled SVG at most
//! 1,200 px wide.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{coilc, ok};

fn tmp(name: &str) -> PathBuf {
    let d = common::tmp("sweep", name);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The shipped two-link example with `sweep` appended, written into `dir`.
fn two_link_sweep(dir: &Path, sweep: &str) -> PathBuf {
    let base = ok(&coilc(&["example", "planar-2link"]));
    let p = dir.join("sweep.toml");
    std::fs::write(&p, format!("{base}\n{sweep}")).unwrap();
    p
}

const RANDOM: &str = r#"
[sweep]
seed = 11
draws = 6
keep_scenarios = [1]

[[sweep.grid]]
key = "law.gd_over_kd"
values = [1.0, 1.5]

[[sweep.random]]
key = "arm.payload.mass_kg"
distribution = "uniform"
min = 0.2
max = 2.5

[[sweep.random]]
key = "feedback.omega_n_rad_s"
distribution = "log_uniform"
min = 6.0
max = 12.0

[[sweep.random]]
key = "trajectory.segment[0].to_rad[1]"
distribution = "normal"
mean = 2.0
std_dev = 0.1
min = 1.7
max = 2.3
"#;

fn sweep(file: &Path, out: &Path, extra: &[&str]) -> String {
    let mut a = vec![
        "sweep",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--set",
        "run.trials=6",
    ];
    a.extend_from_slice(extra);
    ok(&coilc(&a))
}

/// Journal rows without the header, as a set.
fn rows(dir: &Path) -> BTreeSet<String> {
    read(&dir.join("scenarios.csv"))
        .lines()
        .skip(1)
        .map(String::from)
        .collect()
}

#[test]
fn rows_do_not_depend_on_threads_or_shards() {
    let d = tmp("shards");
    let f = two_link_sweep(&d, RANDOM);
    let one = d.join("t1");
    let two = d.join("t2");
    sweep(&f, &one, &["--threads", "1"]);
    sweep(&f, &two, &["--threads", "2"]);
    let journal = read(&one.join("scenarios.csv"));
    assert_eq!(journal, read(&two.join("scenarios.csv")));
    // 12 scenarios × 3 methods, and the header names the swept keys.
    let mut lines = journal.lines();
    let head = lines.next().unwrap();
    assert!(head.starts_with("scenario,law.gd_over_kd,arm.payload.mass_kg,feedback.omega_n_rad_s,trajectory.segment[0].to_rad[1],redraws,method,first_accurate_trial,robot_time_s,violations,velocity_violations,early_stops,final_max_error_rad,stalled,status"), "{head}");
    assert_eq!(lines.count(), 36);
    // Different draws in different scenarios; values inside their bounds.
    let masses: BTreeSet<String> = journal
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap().to_string())
        .collect();
    assert_eq!(masses.len(), 12);
    for m in &masses {
        let m: f64 = m.parse().unwrap();
        assert!((0.2..=2.5).contains(&m), "{m}");
    }
    for n in [2usize, 3] {
        let mut dirs = Vec::new();
        for i in 0..n {
            let s = d.join(format!("s{n}_{i}"));
            sweep(&f, &s, &["--shard", &format!("{i}/{n}")]);
            dirs.push(s);
        }
        // A missing shard is named.
        let merged = d.join(format!("m{n}"));
        let mut a = vec!["merge".to_string()];
        a.extend(dirs[..n - 1].iter().map(|p| p.display().to_string()));
        a.extend(["--out".to_string(), merged.display().to_string()]);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        let o = coilc(&a);
        assert_eq!(o.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&o.stderr)
            .contains(&format!("missing shard(s): {}/{n}", n - 1)));
        let mut a = vec!["merge".to_string()];
        a.extend(dirs.iter().map(|p| p.display().to_string()));
        a.extend(["--out".to_string(), merged.display().to_string()]);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        ok(&coilc(&a));
        for file in [
            "scenarios.csv",
            "summary.json",
            "sweep.json",
            "resolved.toml",
            "report.html",
            "trials.svg",
            "ratio.svg",
            "trials.vl.json",
            "ratio.vl.json",
        ] {
            assert_eq!(
                without_header(&read(&merged.join(file))),
                without_header(&read(&one.join(file))),
                "{file} after merging {n} shards"
            );
        }
        assert!(merged.join("scenario_000001/coilc_q_rad.npy").is_file());
    }
    // Another sweep's shard is refused.
    let other = d.join("other");
    sweep(
        &f,
        &other,
        &["--shard", "1/2", "--set", "accuracy.mu_rad=0.03"],
    );
    let o = coilc(&[
        "merge",
        d.join("s2_0").to_str().unwrap(),
        other.to_str().unwrap(),
        "--out",
        d.join("bad").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("holds another sweep"));
}

#[test]
fn a_killed_sweep_resumes_to_the_same_rows() {
    let d = tmp("resume");
    let f = two_link_sweep(&d, RANDOM);
    let full = d.join("full");
    sweep(&f, &full, &["--threads", "1", "--set", "run.trials=20"]);
    let killed = d.join("killed");
    // `--resume` on a fresh folder starts the sweep.
    let mut child = Command::new(env!("CARGO_BIN_EXE_coilc"))
        .args([
            "sweep",
            f.to_str().unwrap(),
            "--out",
            killed.to_str().unwrap(),
            "--quiet",
            "--resume",
            "--threads",
            "1",
            "--set",
            "run.trials=20",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    // Wait for two finished scenarios (6 rows and the header).
    loop {
        let n =
            std::fs::read_to_string(killed.join("scenarios.csv")).map_or(0, |t| t.lines().count());
        if n >= 7 {
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "the sweep wrote no rows"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(
        child.try_wait().unwrap().is_none(),
        "the sweep ended before it could be killed"
    );
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let before = rows(&killed);
    assert!(
        before.len() < rows(&full).len(),
        "the kill came after the last scenario"
    );
    let o = sweep(
        &f,
        &killed,
        &["--threads", "2", "--resume", "--set", "run.trials=20"],
    );
    assert!(o.contains("of 12 finished"), "{o}");
    assert_eq!(rows(&killed), rows(&full));
    assert!(before.is_subset(&rows(&full)));
    // Without --resume a used folder is refused.
    let o = coilc(&[
        "sweep",
        f.to_str().unwrap(),
        "--out",
        killed.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--resume"));
}

#[test]
fn ctrl_c_finishes_in_flight_scenarios_and_writes_their_summary() {
    let d = tmp("ctrlc");
    let f = two_link_sweep(&d, RANDOM);
    let out = d.join("out");
    let child = Command::new(env!("CARGO_BIN_EXE_coilc"))
        .args([
            "sweep",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
            "--threads",
            "1",
            "--set",
            "run.trials=20",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while std::fs::read_to_string(out.join("scenarios.csv")).map_or(0, |t| t.lines().count()) < 4 {
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "the sweep wrote no rows"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    let st = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("interrupted") && err.contains("--resume"),
        "{err}"
    );
    let s: serde_json::Value = serde_json::from_str(&read(&out.join("summary.json"))).unwrap();
    let finished = s["finished"].as_u64().unwrap() as usize;
    assert!((1..12).contains(&finished), "{finished}");
    assert_eq!(rows(&out).len(), 3 * finished);
}

#[test]
fn a_diverging_scenario_is_a_status_not_a_failed_sweep() {
    let d = tmp("diverge");
    // Γd = 10⁹·Kd with an unclamped input: standard ILC's error grows by
    // orders of magnitude.
    let f = two_link_sweep(
        &d,
        "[sweep]\n[[sweep.grid]]\nkey = \"law.gd_over_kd\"\nvalues = [1.5, 1e9]\n",
    );
    sweep(
        &f,
        &d.join("out"),
        &["--set", "law.clamp_to_torque_limits=false"],
    );
    let j = read(&d.join("out/scenarios.csv"));
    let status = |scenario: &str| -> Vec<String> {
        j.lines()
            .filter(|l| l.starts_with(&format!("{scenario},")))
            .map(|l| l.rsplit(',').next().unwrap().to_string())
            .collect()
    };
    assert!(status("0").iter().all(|s| s == "ok"), "{j}");
    assert!(status("1").iter().any(|s| s.starts_with("diverged")), "{j}");
    let s: serde_json::Value = serde_json::from_str(&read(&d.join("out/summary.json"))).unwrap();
    assert_eq!(s["finished"], 2);
}

#[test]
fn the_stall_detector_flags_a_creeping_coilc_run_and_not_the_default_experiment() {
    let d = tmp("stall");
    let paper = ok(&coilc(&["example", "paper"]));
    let f = d.join("paper-sweep.toml");
    // Four scenarios on a 0.267 m tool; scenario 3 (4.17 kg, ω_n 6.18
    // rad/s) is robustness scenario 33, where COILC's trials stop at joint
    // 5's velocity limit, each ~20 ms later than the one before. Only that
    // run is flagged.
    let sweep = r#"
[sweep]
stall = { min_advance_s = 0.15, trials = 5 }
[[sweep.grid]]
key = "arm.payload.mass_kg"
values = [2.5, 4.168296677035624]
[[sweep.grid]]
key = "feedback.omega_n_rad_s"
values = [10.0, 6.177002703063803]
"#;
    std::fs::write(&f, format!("{paper}\n{sweep}\n")).unwrap();
    let out = d.join("out");
    ok(&coilc(&[
        "sweep",
        f.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--set",
        "arm.payload.position_m=[0.0, 0.0, 0.26656520370214365]",
        "--set",
        "run.trials=30",
    ]));
    let j = read(&out.join("scenarios.csv"));
    // Columns: scenario, 2 swept keys, redraws, method, first, robot time, …, stalled, status.
    let rows: Vec<Vec<&str>> = j.lines().skip(1).map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 12, "{j}");
    for r in &rows {
        assert_eq!(r[12], "ok", "{j}");
        let stalled = r[11] == "true";
        assert_eq!(stalled, r[0] == "3" && r[4] == "coilc", "{j}");
    }
    // With the paper's tool (0.2 m) and budget the default experiment runs
    // as `coilc run` does: first accurate trials 9 / 23 / 12 (regression
    // pin), no stall.
    let f2 = d.join("paper-default.toml");
    std::fs::write(
        &f2,
        format!("{paper}\n[sweep]\nstall = {{ min_advance_s = 0.15, trials = 5 }}\n[[sweep.grid]]\nkey = \"run.trials\"\nvalues = [50]\n"),
    )
    .unwrap();
    let out2 = d.join("out2");
    ok(&coilc(&[
        "sweep",
        f2.to_str().unwrap(),
        "--out",
        out2.to_str().unwrap(),
        "--quiet",
    ]));
    let j = read(&out2.join("scenarios.csv"));
    let rows: Vec<Vec<&str>> = j.lines().skip(1).map(|l| l.split(',').collect()).collect();
    let first: Vec<(&str, &str)> = rows.iter().map(|r| (r[3], r[4])).collect();
    assert_eq!(first, [("standard", "9"), ("bea", "23"), ("coilc", "12")]);
    assert!(
        rows.iter().all(|r| r[10] == "false" && r[11] == "ok"),
        "{j}"
    );
}

#[test]
fn check_reads_the_sweep_section() {
    let d = tmp("check");
    for name in ["epsilon-sweep", "robustness"] {
        ok(&coilc(&["example", name, "--out", d.to_str().unwrap()]));
        let o = ok(&coilc(&[
            "check",
            d.join(format!("{name}.toml")).to_str().unwrap(),
        ]));
        assert!(o.contains("ok — sweep of"), "{o}");
    }
    let bad = two_link_sweep(&d, "[sweep]\n[[sweep.grid]]\nkey = \"arm.payload.mass\"\nvalues = [1.0]\n[[sweep.random]]\nkey = \"feedback.zeta\"\ndistribution = \"log_uniform\"\nmin = -1.0\nmax = 2.0\n");
    let o = coilc(&["check", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("log_uniform needs 0 < min"), "{e}");
    let bad = two_link_sweep(
        &d,
        "[sweep]\n[[sweep.grid]]\nkey = \"arm.payload.mass\"\nvalues = [1.0]\n",
    );
    let o = coilc(&["check", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("mass") && e.contains("unknown field"), "{e}");
}

/// A report without its header line (the version, date and command line:
/// provenance, which differs between a merge and a single run).
fn without_header(text: &str) -> String {
    text.lines()
        .filter(|l| !l.starts_with("<p class=\"subtitle\">"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The texts of an SVG document.
fn svg_texts(text: &str, what: &std::path::Path) -> Vec<String> {
    let doc =
        roxmltree::Document::parse(text).unwrap_or_else(|e| panic!("{}: {e}", what.display()));
    doc.descendants()
        .filter(|n| n.is_text())
        .map(|n| n.text().unwrap().trim().to_string())
        .collect()
}

/// `STEM.vl.json` beside `STEM.svg` parses as a Vega-Lite spec, and every
/// series in it is named in the SVG (the same series in both).
fn check_vega_lite(svg: &std::path::Path, texts: &[String]) {
    let stem = svg.file_stem().unwrap().to_string_lossy().to_string();
    let vl = svg.with_file_name(format!("{stem}.vl.json"));
    let v: serde_json::Value =
        serde_json::from_str(&read(&vl)).unwrap_or_else(|e| panic!("{}: {e}", vl.display()));
    assert!(v["$schema"].as_str().unwrap().contains("vega-lite"));
    let charts = v["concat"].as_array().unwrap();
    assert!(!charts.is_empty(), "{}", vl.display());
    // Every layer's legend name (its colour datum) and every data row's
    // series is a text of the SVG.
    let mut names = 0;
    for c in charts {
        for layer in c["layer"].as_array().unwrap() {
            let mut of_layer: Vec<&str> = layer["data"]["values"]
                .as_array()
                .into_iter()
                .flatten()
                .filter_map(|r| r["series"].as_str())
                .collect();
            of_layer.extend(layer["encoding"]["color"]["datum"].as_str());
            for n in of_layer {
                names += 1;
                assert!(
                    texts.iter().any(|t| t == n),
                    "{}: series {n} not in the SVG",
                    vl.display()
                );
            }
        }
    }
    assert!(names > 0, "{}: no series", vl.display());
}

#[test]
fn a_shortened_robustness_study_runs_and_its_figures_are_labelled_svg() {
    let d = tmp("figures");
    ok(&coilc(&[
        "example",
        "robustness",
        "--out",
        d.to_str().unwrap(),
    ]));
    let out = d.join("out");
    ok(&coilc(&[
        "sweep",
        d.join("robustness.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--set",
        "sweep.draws=4",
        "--set",
        "run.trials=12",
    ]));
    let s: serde_json::Value = serde_json::from_str(&read(&out.join("summary.json"))).unwrap();
    assert_eq!(s["finished"], 4);
    // The guarantee: BEA and COILC never leave the box.
    assert_eq!(s["methods"]["bea"]["violations"], 0);
    assert_eq!(s["methods"]["coilc"]["violations"], 0);
    let journal = read(&out.join("scenarios.csv"));
    let html = read(&out.join("report.html"));
    // The header names the version, the command and the date; the
    // settings come from resolved.toml.
    assert!(
        html.contains(concat!("coilc ", env!("CARGO_PKG_VERSION"))),
        "version"
    );
    assert!(
        html.contains("sweep.draws=4") && html.contains("trials per run"),
        "command, settings"
    );
    for f in [
        "scenario_000000/coilc_q_rad.npy",
        "scenario_000000/coilc_last_trial.csv",
        "report.html",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let mut svgs = 0;
    for e in std::fs::read_dir(&out).unwrap().flatten() {
        let p = e.path();
        if p.extension().is_some_and(|x| x == "svg") {
            svgs += 1;
            let text = read(&p);
            let doc = roxmltree::Document::parse(&text)
                .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            let w: f64 = doc
                .root_element()
                .attribute("width")
                .unwrap()
                .trim_end_matches("px")
                .parse()
                .unwrap();
            assert!(w <= 1200.0, "{}: {w} px", p.display());
            let texts = svg_texts(&text, &p);
            check_vega_lite(&p, &texts);
            let has = |s: &str| texts.iter().any(|t| t.contains(s));
            let name = p.file_name().unwrap().to_string_lossy().to_string();
            // Every method's accurate / never / diverged counts, from the
            // journal, appear in the legend of each distribution figure.
            let counted = || {
                for m in ["standard", "bea", "coilc"] {
                    let (a, n, dv) = counts(&journal, m);
                    let want = format!("{m}: {a} accurate, {n} never, {dv} diverged");
                    assert!(
                        texts.iter().any(|t| t == &want),
                        "{name}: {want} not in {texts:?}"
                    );
                }
                assert!(has("never in 12") && has("diverged"), "{name}: {texts:?}");
            };
            match name.as_str() {
                "trials.svg" => {
                    assert!(
                        has("first accurate trial") && has("scenarios"),
                        "{name}: {texts:?}"
                    );
                    counted();
                }
                "ratio.svg" => assert!(
                    has("scenario") && has("robot-time ratio") && has("both reach μ"),
                    "{name}: {texts:?}"
                ),
                _ => {
                    assert!(
                        has("first accurate trial") && has("coilc median"),
                        "{name}: {texts:?}"
                    );
                    counted();
                }
            }
        }
    }
    assert!(svgs >= 3, "{svgs} figures");
}

/// `(accurate, never, diverged)` runs of `method` in a journal's text
/// (diverged: any status but `ok`), counted here from the CSV.
fn counts(journal: &str, method: &str) -> (usize, usize, usize) {
    let mut lines = journal.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
    let (m, f, st) = (col("method"), col("first_accurate_trial"), col("status"));
    let mut c = (0, 0, 0);
    for l in lines {
        // The status (an error text) is last and may hold commas.
        let v: Vec<&str> = l.splitn(head.len(), ',').collect();
        if v[m] != method {
            continue;
        }
        if v[st] != "ok" {
            c.2 += 1;
        } else if v[f].is_empty() {
            c.1 += 1;
        } else {
            c.0 += 1;
        }
    }
    c
}

#[test]
fn every_figure_of_a_run_is_well_formed_labelled_and_at_most_1200_px_wide() {
    let d = tmp("run-figures");
    let out = d.join("out");
    ok(&coilc(&[
        "run",
        "--quiet",
        "--trials",
        "12",
        "--out",
        out.to_str().unwrap(),
    ]));
    let mut n = 0;
    for e in std::fs::read_dir(&out).unwrap().flatten() {
        let p = e.path();
        if p.extension().is_some_and(|x| x == "svg") {
            n += 1;
            let text = read(&p);
            let doc = roxmltree::Document::parse(&text)
                .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            let w: f64 = doc
                .root_element()
                .attribute("width")
                .unwrap()
                .parse()
                .unwrap();
            assert!(w <= 1200.0, "{}: {w} px", p.display());
            check_vega_lite(&p, &svg_texts(&text, &p));
            let texts: String = doc
                .descendants()
                .filter(|n| n.is_text())
                .map(|n| n.text().unwrap())
                .collect();
            assert!(
                texts.contains("trial") || texts.contains("t (s)") || texts.contains("robot time"),
                "{}: no axis label",
                p.display()
            );
            let name = p.file_name().unwrap().to_string_lossy().to_string();
            if name.starts_with("fig5") {
                assert!(
                    texts.contains("model coordinates") && texts.contains("link limits"),
                    "{name}"
                );
            }
            // Every figure of per-trial values marks the stopped trials.
            if ["fig1", "fig3", "fig6", "fig7"]
                .iter()
                .any(|f| name.starts_with(f))
            {
                assert!(texts.contains("stopped before T"), "{name}");
            }
        }
    }
    assert!(n >= 4, "{n} figures");
}

#[test]
fn a_run_of_another_experiment_gets_descriptive_figure_names_and_titles() {
    let d = tmp("planar-figures");
    ok(&coilc(&[
        "example",
        "planar-2link",
        "--out",
        d.to_str().unwrap(),
    ]));
    let out = d.join("out");
    ok(&coilc(&[
        "run",
        d.join("planar-2link.toml").to_str().unwrap(),
        "--quiet",
        "--trials",
        "4",
        "--out",
        out.to_str().unwrap(),
    ]));
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n.ends_with(".svg"))
        .collect();
    names.sort();
    for want in [
        "joint2_trajectories.svg",
        "duration_and_error_per_trial.svg",
        "error_vs_robot_time.svg",
    ] {
        assert!(names.iter().any(|n| n == want), "{want} not in {names:?}");
    }
    for n in &names {
        assert!(!n.starts_with("fig"), "{n}");
        let p = out.join(n);
        let text = read(&p);
        let texts = svg_texts(&text, &p);
        assert!(!texts.iter().any(|t| t.contains("Fig.")), "{n}: {texts:?}");
        check_vega_lite(&p, &texts);
    }
    let html = read(&out.join("report.html"));
    assert!(!html.contains("Fig. "), "the report names paper figures");
}
