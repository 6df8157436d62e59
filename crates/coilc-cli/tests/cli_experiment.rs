//! Experiment files through the built binary: every shipped example checks
//! and runs, the default run is the `paper` file, `resolved.toml`
//! reproduces its run, every broken file gets its own message (and exit 2,
//! and no results folder), and a results folder is never left half-written.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use serde_json::Value;

mod common;
use common::{coilc, ok};

fn tmp(name: &str) -> PathBuf {
    common::tmp("exp", name)
}

fn summary(dir: &Path) -> Value {
    // Deterministic as a whole: the wall time, date and command line are
    // in provenance.json.
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

const EXAMPLES: [&str; 5] = [
    "paper",
    "paper-pd",
    "planar-2link",
    "csv-trajectory",
    "ur5-table",
];

#[test]
fn every_shipped_example_is_listed_checks_and_runs() {
    let list = ok(&coilc(&["example"]));
    for name in EXAMPLES {
        assert!(
            list.lines().any(|l| l.starts_with(name)),
            "{name} in\n{list}"
        );
    }
    let dir = tmp("examples");
    for name in EXAMPLES {
        ok(&coilc(&["example", name, "--out", dir.to_str().unwrap()]));
        let file = dir.join(format!("{name}.toml"));
        // Printing and writing give the same text.
        assert_eq!(
            ok(&coilc(&["example", name])),
            std::fs::read_to_string(&file).unwrap()
        );
        let check = ok(&coilc(&["check", file.to_str().unwrap()]));
        assert!(check.contains(": ok"), "{check}");
        let out = dir.join(format!("{name}-results"));
        ok(&coilc(&[
            "run",
            file.to_str().unwrap(),
            "--set",
            "run.trials=2",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ]));
        let s = summary(&out);
        assert_eq!(s["experiment"], name);
        for m in ["standard", "bea", "coilc"] {
            assert_eq!(
                s["methods"][m]["trials"].as_array().unwrap().len(),
                2,
                "{name} {m}"
            );
        }
    }
    assert!(
        dir.join("csv-trajectory.csv").is_file(),
        "the data file is written too"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_default_run_is_the_paper_file_and_resolved_toml_reproduces_it() {
    let dir = tmp("default");
    ok(&coilc(&[
        "example",
        "paper",
        "--out",
        dir.to_str().unwrap(),
    ]));
    let args = ["--trials", "3", "--quiet", "--out"];
    let a = dir.join("a");
    let b = dir.join("b");
    let c = dir.join("c");
    let mut run_a = vec!["run"];
    run_a.extend(args);
    run_a.push(a.to_str().unwrap());
    ok(&coilc(&run_a));
    let file = dir.join("paper.toml");
    let mut run_b = vec!["run", file.to_str().unwrap()];
    run_b.extend(args);
    run_b.push(b.to_str().unwrap());
    ok(&coilc(&run_b));
    assert_eq!(
        summary(&a),
        summary(&b),
        "built-in default = the paper file"
    );
    // The resolved file states everything (no --trials needed).
    let resolved = b.join("resolved.toml");
    ok(&coilc(&[
        "run",
        resolved.to_str().unwrap(),
        "--quiet",
        "--out",
        c.to_str().unwrap(),
    ]));
    assert_eq!(summary(&b), summary(&c), "resolved.toml reproduces the run");
    assert_eq!(
        std::fs::read_to_string(&resolved).unwrap(),
        std::fs::read_to_string(c.join("resolved.toml")).unwrap(),
        "resolving a resolved file changes nothing"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn resolved_csv_trajectory_records_its_checksum() {
    let dir = tmp("csvsum");
    ok(&coilc(&[
        "example",
        "csv-trajectory",
        "--out",
        dir.to_str().unwrap(),
    ]));
    let out = dir.join("r");
    let file = dir.join("csv-trajectory.toml");
    ok(&coilc(&[
        "run",
        file.to_str().unwrap(),
        "--set",
        "run.trials=1",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]));
    let resolved = std::fs::read_to_string(out.join("resolved.toml")).unwrap();
    assert!(resolved.contains("csv_sha256 = \""), "{resolved}");
    // A changed trajectory file no longer matches the resolved experiment
    // (which names its copy in the results folder).
    assert!(
        resolved.contains("csv = \"inputs/csv-trajectory.csv\""),
        "{resolved}"
    );
    let csv = out.join("inputs/csv-trajectory.csv");
    let mut text = std::fs::read_to_string(&csv).unwrap();
    text.push_str("3.41,0,0.3\n");
    std::fs::write(&csv, text).unwrap();
    let o = coilc(&["check", out.join("resolved.toml").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("the trajectory file changed"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Edits of the shipped paper file that break it, each with the message it
/// must give. Every case exits 2 and writes no results folder.
#[test]
fn broken_files_each_get_their_own_message() {
    let dir = tmp("broken");
    std::fs::create_dir_all(&dir).unwrap();
    let paper = ok(&coilc(&["example", "paper"]));
    let edit = |from: &str, to: &str| -> String {
        assert!(paper.contains(from), "{from}");
        paper.replacen(from, to, 1)
    };
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "unknown-key",
            edit("trials = 50", "trials = 50\nbogus = 1").into(),
            "`run.bogus` is not a known key",
        ),
        (
            "wrong-type",
            edit("mu_rad = 0.065", "mu_rad = \"abc\"").into(),
            "`accuracy.mu_rad` has the wrong type",
        ),
        (
            "wrong-length",
            edit("omega_n_rad_s = 10.0", "omega_n_rad_s = [10.0, 10.0, 10.0]").into(),
            "`feedback.omega_n_rad_s` has 3 entries, the arm has 6 joints",
        ),
        (
            "min-above-max",
            edit(
                "position_min_rad = [-3.141592653589793, 1.75",
                "position_min_rad = [-3.141592653589793, 3.5",
            )
            .into(),
            "`limits.position_min_rad[1]` = 3.5 is not below",
        ),
        (
            "nan",
            edit("mu_rad = 0.065", "mu_rad = nan").into(),
            "`accuracy.mu_rad` must be positive and finite, got NaN",
        ),
        (
            "inf",
            edit("v_s_rad_s = 0.01", "v_s_rad_s = inf").into(),
            "`arm.coulomb.v_s_rad_s` must be positive and finite",
        ),
        (
            "outside-box",
            edit(
                "position_max_rad = [3.141592653589793, 2.99",
                "position_max_rad = [3.141592653589793, 2.8",
            )
            .into(),
            "`trajectory` leaves the position box: joint 2",
        ),
        (
            // A part with BEA alone, at a margin the trajectory does not
            // admit (beside other methods it would be dropped with a
            // warning instead).
            "bea-margin",
            edit("delta_rad = [0.01, 0.02, 0.035]", "delta_rad = [0.06]").into(),
            "paper eq. 11",
        ),
        (
            "unknown-model",
            edit("model = \"puma560\"", "model = \"puma561\"").into(),
            "names no built-in model: `puma561`",
        ),
        ("empty", Vec::new(), "the file is empty"),
        (
            "cut-before-feedback",
            paper.as_bytes()[..paper.find("[feedback]").unwrap()].to_vec(),
            "missing key `feedback`",
        ),
        ("binary", vec![0u8, 159, 146, 150, 0, 1], "is a binary file"),
        (
            "cut-in-value",
            paper.as_bytes()[..paper.find("position_min_rad = [-3.14").unwrap() + 24].to_vec(),
            "not valid TOML",
        ),
        (
            "cut-in-table",
            paper.as_bytes()[..paper.find("[[part]]").unwrap() + 4].to_vec(),
            "not valid TOML",
        ),
        (
            "too-fast",
            edit("velocity_rad_s = [1.0, 1.0,", "velocity_rad_s = [1.0, 0.1,").into(),
            "too fast",
        ),
        (
            "bad-method",
            edit("methods = [\"bea\"]", "methods = [\"bae\"]").into(),
            "unknown method `bae`",
        ),
        (
            "csv-missing",
            edit(
                "coordinates = \"model\"",
                "csv = \"nope.csv\"\ncoordinates = \"model\"",
            )
            .into(),
            "gives both waypoints",
        ),
    ];
    for (name, text, want) in &cases {
        let f = dir.join(format!("{name}.toml"));
        std::fs::write(&f, text).unwrap();
        for cmd in ["check", "run"] {
            let out = dir.join(format!("{name}-out"));
            let o = if cmd == "check" {
                coilc(&["check", f.to_str().unwrap()])
            } else {
                coilc(&[
                    "run",
                    f.to_str().unwrap(),
                    "--quiet",
                    "--out",
                    out.to_str().unwrap(),
                ])
            };
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{name} ({cmd}): {err}");
            assert!(
                err.contains(want),
                "{name} ({cmd}): expected `{want}` in\n{err}"
            );
            assert!(
                err.contains(&format!("{name}.toml")),
                "{name}: names the file\n{err}"
            );
            assert!(!err.contains("panicked"), "{name}");
            assert!(!out.exists(), "{name}: a refused run writes nothing");
        }
    }
    // Line and column where the parser knows them.
    let f = dir.join("wrong-length.toml");
    let err = String::from_utf8_lossy(&coilc(&["check", f.to_str().unwrap()]).stderr).to_string();
    let line = paper
        .lines()
        .position(|l| l.starts_with("omega_n_rad_s"))
        .unwrap()
        + 1;
    assert!(
        err.contains(&format!("wrong-length.toml:{line}:1: ")),
        "{err}"
    );
    // A missing file.
    let o = coilc(&["check", dir.join("absent.toml").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("absent.toml: cannot read the file"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn trajectory_csv_problems_name_the_file_row_and_column() {
    let dir = tmp("csvbad");
    ok(&coilc(&[
        "example",
        "csv-trajectory",
        "--out",
        dir.to_str().unwrap(),
    ]));
    let file = dir.join("csv-trajectory.toml");
    let csv = dir.join("csv-trajectory.csv");
    let good = std::fs::read_to_string(&csv).unwrap();
    let cases = [
        (
            good.replacen("q2_rad", "q3_rad", 1),
            "missing column `q2_rad`",
        ),
        (
            good.replacen("0.01,", "0.01x,", 1),
            "row 3, column `t_s`: `0.01x` is not a number",
        ),
        (good.replacen("0.02,", "0.025,", 1), "unequal time steps"),
        (
            good.lines().next().unwrap().to_string() + "\n0,0,0.3\n",
            "at least 2",
        ),
    ];
    for (text, want) in cases {
        std::fs::write(&csv, text).unwrap();
        let o = coilc(&["check", file.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(
            err.contains(want) && err.contains("csv-trajectory.csv"),
            "{want}: {err}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn set_overrides_and_negative_numbers() {
    let out = tmp("set");
    // A negative tool length and a negative override value parse as numbers.
    let o = ok(&coilc(&[
        "run",
        "--trials",
        "1",
        "--tool",
        "-0.2",
        "--set",
        "joints.offset_rad[0]=-1",
        "--set",
        "limits.position_min_rad[0]=-4.5",
        "--set",
        "limits.position_max_rad[0]=2.5",
        "--skip-part",
        "transient_growth",
        "--skip-epsilon-study",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]));
    assert!(o.contains("results in"));
    let s = summary(&out);
    assert_eq!(
        s["settings"]["arm"]["payload"]["position_m"][2].as_f64(),
        Some(-0.2)
    );
    assert_eq!(
        s["settings"]["limits"]["joint_offset_rad"][0].as_f64(),
        Some(-1.0)
    );
    // Model coordinates: q_min = -4.5 - (-1).
    assert_eq!(s["settings"]["box_q_min_rad"][0].as_f64(), Some(-3.5));
    assert!(s.get("transient_growth").is_none() && s.get("epsilon_study").is_none());
    // Bad overrides.
    for (arg, want) in [
        ("nokey", "expected `key.path=value`"),
        ("a..b=1", "is not a key path"),
        ("run.trials.x=1", "is not a table"),
        (
            "simulation.substeps=1000000",
            "`simulation.substeps` must be 1 … 1000",
        ),
        ("law.lead=-1", "`law.lead`"),
    ] {
        let dir = tmp("setbad");
        ok(&coilc(&[
            "example",
            "paper",
            "--out",
            dir.to_str().unwrap(),
        ]));
        let f = dir.join("paper.toml");
        let o = coilc(&["check", f.to_str().unwrap(), "--set", arg]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{arg}: {err}");
        assert!(err.contains(want), "{arg}: expected `{want}` in {err}");
        let _ = std::fs::remove_dir_all(&dir);
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// Starts a long run into `out` and kills it (SIGKILL) part-way.
fn run_and_kill(out: &Path) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_coilc"))
        .args([
            "run",
            "--trials",
            "2000",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(700));
    child.kill().unwrap();
    child.wait().unwrap();
}

#[test]
fn a_results_folder_is_never_left_half_written() {
    let dir = tmp("owned");
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("results");
    // A folder coilc did not write is refused, untouched.
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("mine.txt"), "keep me").unwrap();
    let o = coilc(&[
        "run",
        "--trials",
        "1",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("was not written by coilc"));
    assert_eq!(
        std::fs::read_to_string(out.join("mine.txt")).unwrap(),
        "keep me"
    );
    std::fs::remove_dir_all(&out).unwrap();

    // A first result, then a second run into the same folder replaces it
    // whole: no stale trial files of the first.
    ok(&coilc(&[
        "run",
        "--trials",
        "12",
        "--skip-transient-growth",
        "--skip-epsilon-study",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]));
    // paper.toml writes per-sample files as .npy.
    assert!(out.join("coilc").join("trial_011.npy").exists());
    let first = summary(&out);
    ok(&coilc(&[
        "run",
        "--trials",
        "2",
        "--skip-transient-growth",
        "--skip-epsilon-study",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]));
    assert!(
        !out.join("coilc").join("trial_011.npy").exists(),
        "stale files are gone"
    );
    let second = summary(&out);
    assert_ne!(first, second);

    // Killed mid-run (SIGKILL): the folder still holds the second result,
    // byte for byte; nothing half-written appears under the target name.
    run_and_kill(&out);
    assert_eq!(
        summary(&out),
        second,
        "the previous complete result survives a kill"
    );
    // The next run cleans up the killed run's staging folder.
    ok(&coilc(&[
        "run",
        "--trials",
        "1",
        "--skip-transient-growth",
        "--skip-epsilon-study",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]));
    let stray: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n != "results")
        .collect();
    assert!(stray.is_empty(), "{stray:?}");

    // Killed before any result existed: the target is absent.
    let fresh = dir.join("fresh");
    run_and_kill(&fresh);
    assert!(!fresh.exists());

    // Ctrl-C (SIGINT): the runs in flight finish, nothing is written, and
    // the message says what the target holds.
    // Jobs are the unit of cancellation: 60 trials keep each one short.
    let child = Command::new(env!("CARGO_BIN_EXE_coilc"))
        .args([
            "run",
            "--trials",
            "60",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status();
    let o = child.wait_with_output().unwrap();
    if kill.is_ok_and(|s| s.success()) {
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(
            err.contains("interrupted") && err.contains("still holds the previous complete result"),
            "{err}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--save-state` after every update, a kill, `--resume-state`: the resumed
/// run ends with the same learned input and the same trial rows as an
/// uninterrupted one (wherever the kill fell).
#[test]
fn save_kill_resume_gives_the_uninterrupted_results() {
    let dir = tmp("resume");
    let (a, b, sa, sb) = (dir.join("a"), dir.join("b"), dir.join("sa"), dir.join("sb"));
    let args = |out: &Path, flag: &str, state: &Path| -> Vec<String> {
        [
            "run",
            "--trials",
            "14",
            "--skip-transient-growth",
            "--skip-epsilon-study",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
            flag,
            state.to_str().unwrap(),
        ]
        .map(String::from)
        .to_vec()
    };
    let run = |v: Vec<String>| {
        Command::new(env!("CARGO_BIN_EXE_coilc"))
            .args(v)
            .output()
            .unwrap()
    };
    ok(&run(args(&a, "--save-state", &sa)));
    for m in ["standard", "bea", "coilc"] {
        let s = std::fs::read_to_string(sa.join(format!("main-{m}.json"))).unwrap();
        assert!(s.contains("\"version\""), "{m}: a versioned state file");
    }
    let mut child = Command::new(env!("CARGO_BIN_EXE_coilc"))
        .args(args(&b, "--save-state", &sb))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Kill it mid-run: once its first state is saved (building the plan,
    // the convergence verdict included, takes a moment on a loaded
    // machine), or after 20 s.
    let t0 = std::time::Instant::now();
    while !sb.is_dir() && t0.elapsed() < Duration::from_secs(20) {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(100));
    child.kill().unwrap();
    child.wait().unwrap();
    ok(&run(args(&b, "--resume-state", &sb)));
    // Deterministically mid-way: a state saved after trial 6 (a 7-trial
    // budget is the 14-trial run stopped there) continues at trial 7.
    let mut seven = args(&dir.join("b7"), "--save-state", &sb);
    seven[2] = "7".into();
    ok(&run(seven));
    ok(&run(args(&b, "--resume-state", &sb)));
    let (sa_, sb_) = (summary(&a), summary(&b));
    for m in ["standard", "bea", "coilc"] {
        assert_eq!(
            sb_["methods"][m]["first_trial"], 7,
            "{m} resumed at trial 7"
        );
    }
    for m in ["standard", "bea", "coilc"] {
        let (x, y) = (&sa_["methods"][m], &sb_["methods"][m]);
        assert_eq!(x["first_accurate_trial"], y["first_accurate_trial"], "{m}");
        assert_eq!(x["robot_time_s"], y["robot_time_s"], "{m}");
        let first = y["first_trial"].as_u64().unwrap() as usize;
        let xt = &x["trials"].as_array().unwrap()[first..];
        assert_eq!(
            xt,
            y["trials"].as_array().unwrap().as_slice(),
            "{m}: trial rows"
        );
        assert_eq!(
            // paper.toml writes per-sample files as .npy.
            std::fs::read(a.join(m).join("learned_input.npy")).unwrap(),
            std::fs::read(b.join(m).join("learned_input.npy")).unwrap(),
            "{m}: learned input"
        );
    }
    // A state of another law is refused, naming the difference.
    let o = coilc(&[
        "run",
        "--trials",
        "14",
        "--skip-transient-growth",
        "--skip-epsilon-study",
        "--quiet",
        "--set",
        "law.gd_over_kd=1.0",
        "--out",
        dir.join("c").to_str().unwrap(),
        "--resume-state",
        sa.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("main-") && err.contains(".json"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
