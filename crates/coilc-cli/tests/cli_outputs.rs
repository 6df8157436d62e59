//! Results folders that travel and keep what `[output]` says: a run of a
//! URDF + CSV experiment copies both into `inputs/` (with `SHA256SUMS`),
//! its `resolved.toml` names the copies, and running that file after the
//! folder was moved and the originals deleted reproduces `summary.json`; no
//! output names the machine's folders; `[output] trials` and `format` give
//! the per-sample files they promise.

mod common;

use std::path::{Path, PathBuf};

use common::{coilc, ok, tmp};
use serde_json::Value;

fn json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

const UR5: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../coilc/tests/fixtures/ur5.urdf"
);

/// A UR5 experiment (URDF) following a CSV trajectory: every joint moves
/// `0.1·(1 − cos(π t / T))` rad from a pose with the upper arm level.
fn ur5_experiment(dir: &Path) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    std::fs::copy(UR5, dir.join("ur5.urdf")).unwrap();
    let start = [0.0, -1.2, 1.0, -1.4, -1.57, 0.0];
    let mut csv = String::from("t_s,q1_rad,q2_rad,q3_rad,q4_rad,q5_rad,q6_rad\n");
    for k in 0..=50 {
        let t = k as f64 * 0.01;
        let d = 0.1 * (1.0 - (std::f64::consts::PI * t / 0.5).cos());
        let q: Vec<String> = start.iter().map(|s| format!("{}", s + d)).collect();
        csv.push_str(&format!("{t},{}\n", q.join(",")));
    }
    std::fs::write(dir.join("path.csv"), csv).unwrap();
    let f = dir.join("ur5.toml");
    std::fs::write(
        &f,
        r#"name = "ur5-csv"
[arm]
urdf = "ur5.urdf"
payload = { mass_kg = 0.5, position_m = [0.0, 0.0, 0.05] }
[trajectory]
csv = "path.csv"
[accuracy]
mu_rad = 0.02
delta_rad = 0.04
[feedback]
omega_n_rad_s = 8.0
[law]
signal = "d"
gd_over_kd = 1.0
[run]
trials = 2
"#,
    )
    .unwrap();
    f
}

/// Every file under `dir`, relative paths.
fn files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p.strip_prefix(dir).unwrap().to_path_buf());
            }
        }
    }
    out.sort();
    out
}

#[test]
fn a_moved_results_folder_reruns_to_the_same_summary() {
    let d = tmp("outputs", "travel");
    let src = d.join("original");
    let f = ur5_experiment(&src);
    let r1 = d.join("r1");
    // Paths as a user types them, relative to where they stand.
    assert_eq!(f, d.join("original/ur5.toml"));
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_coilc"))
        .args(["run", "original/ur5.toml", "--quiet", "--out", "r1"])
        .current_dir(&d)
        .output()
        .unwrap();
    ok(&o);

    // The inputs travel with their SHA-256, and resolved.toml names them.
    let urdf = std::fs::read(UR5).unwrap();
    assert_eq!(std::fs::read(r1.join("inputs/ur5.urdf")).unwrap(), urdf);
    assert_eq!(
        std::fs::read(r1.join("inputs/path.csv")).unwrap(),
        std::fs::read(src.join("path.csv")).unwrap()
    );
    let sums = std::fs::read_to_string(r1.join("inputs/SHA256SUMS")).unwrap();
    let urdf_sha = coilc::experiment::sha256_hex(&urdf);
    assert!(sums.contains(&format!("{urdf_sha}  ur5.urdf\n")), "{sums}");
    let resolved = std::fs::read_to_string(r1.join("resolved.toml")).unwrap();
    assert!(
        resolved.contains(r#"urdf = "inputs/ur5.urdf""#),
        "{resolved}"
    );
    assert!(
        resolved.contains(r#"csv = "inputs/path.csv""#),
        "{resolved}"
    );

    // No output names this machine's folders; the command is as typed.
    let root = d.to_str().unwrap();
    for file in files(&r1) {
        let bytes = std::fs::read(r1.join(&file)).unwrap();
        let text = String::from_utf8_lossy(&bytes);
        assert!(!text.contains(root), "{} names {root}", file.display());
    }
    let s1 = json(&r1.join("summary.json"));
    let provenance = json(&r1.join("provenance.json"));
    let cmd = provenance["command"].as_str().unwrap();
    assert_eq!(cmd, "coilc run original/ur5.toml --quiet --out r1");

    // Move the folder, delete the originals, run its resolved.toml.
    let moved = d.join("elsewhere/r1");
    std::fs::create_dir_all(moved.parent().unwrap()).unwrap();
    std::fs::rename(&r1, &moved).unwrap();
    std::fs::remove_dir_all(&src).unwrap();
    let r2 = d.join("r2");
    ok(&coilc(&[
        "run",
        moved.join("resolved.toml").to_str().unwrap(),
        "--quiet",
        "--out",
        r2.to_str().unwrap(),
    ]));
    let s2 = json(&r2.join("summary.json"));
    for key in ["settings", "methods", "inputs", "experiment"] {
        assert_eq!(s1[key], s2[key], "{key}");
    }
    assert_eq!(s1["inputs"].as_array().unwrap().len(), 2);
    assert_eq!(
        std::fs::read_to_string(moved.join("resolved.toml")).unwrap(),
        std::fs::read_to_string(r2.join("resolved.toml")).unwrap(),
        "resolved.toml is a fixed point"
    );
}

/// The planar two-link example, 3 trials, with `sets` applied; its folder.
fn two_link(name: &str, sets: &[&str]) -> PathBuf {
    let d = tmp("outputs", name);
    std::fs::create_dir_all(&d).unwrap();
    let f = d.join("p.toml");
    std::fs::write(&f, ok(&coilc(&["example", "planar-2link"]))).unwrap();
    let out = d.join("out");
    let mut args = vec!["run", f.to_str().unwrap(), "--trials", "3", "--quiet"];
    for s in sets {
        args.extend(["--set", s]);
    }
    args.extend(["--out", out.to_str().unwrap()]);
    ok(&coilc(&args));
    out
}

fn sample_files(dir: &Path, ext: &str) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("trial_") && n.ends_with(ext) && n != "trial_columns.txt")
        .collect();
    v.sort();
    v
}

/// An `.npy` file's shape and data (format 1.0, `<f8`, C order).
fn read_npy(bytes: &[u8]) -> ((usize, usize), Vec<f64>) {
    assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00");
    let hl = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let header = std::str::from_utf8(&bytes[10..10 + hl]).unwrap();
    assert!(header.contains("'descr': '<f8'") && header.contains("'fortran_order': False"));
    let shape = &header[header.find("'shape': (").unwrap() + 10..];
    let shape: Vec<usize> = shape[..shape.find(')').unwrap()]
        .split(',')
        .map(|x| x.trim().parse().unwrap())
        .collect();
    let data: Vec<f64> = bytes[10 + hl..]
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect();
    ((shape[0], shape[1]), data)
}

#[test]
fn output_trials_and_format_give_the_files_they_promise() {
    let selected = two_link("selected", &[]);
    let none = two_link("none", &["output.trials=\"none\""]);
    let all = two_link("all", &["output.trials=\"all\""]);
    let npy = two_link("npy", &["output.format=\"npy\""]);
    for m in ["standard", "bea", "coilc"] {
        assert!(sample_files(&none.join(m), "").is_empty(), "{m}");
        // The per-trial numbers are still there.
        assert!(none.join(m).join("trials.csv").is_file());
        assert_eq!(
            sample_files(&all.join(m), ".csv"),
            ["trial_000.csv", "trial_001.csv", "trial_002.csv"],
            "{m}"
        );
        let csvs = sample_files(&selected.join(m), ".csv");
        let npys = sample_files(&npy.join(m), ".npy");
        assert!(!csvs.is_empty());
        assert_eq!(
            csvs.iter()
                .map(|n| n.replace(".csv", ".npy"))
                .collect::<Vec<_>>(),
            npys,
            "{m}"
        );
        assert!(sample_files(&npy.join(m), ".csv").is_empty(), "{m}");
        // Same numbers, bit for bit (the CSV's are shortest round-trip).
        let columns = std::fs::read_to_string(npy.join(m).join("trial_columns.txt")).unwrap();
        for (c, n) in csvs.iter().zip(&npys) {
            let text = std::fs::read_to_string(selected.join(m).join(c)).unwrap();
            let mut lines = text.lines();
            let header: Vec<&str> = lines.next().unwrap().split(',').collect();
            assert_eq!(header, columns.lines().collect::<Vec<_>>(), "{m}");
            let rows: Vec<Vec<f64>> = lines
                .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
                .collect();
            let ((r, k), data) = read_npy(&std::fs::read(npy.join(m).join(n)).unwrap());
            assert_eq!((r, k), (rows.len(), header.len()), "{m} {n}");
            let flat: Vec<f64> = rows.into_iter().flatten().collect();
            assert!(
                flat.iter()
                    .zip(&data)
                    .all(|(a, b)| a.to_bits() == b.to_bits()),
                "{m} {n}"
            );
        }
    }
    let rtoml = std::fs::read_to_string(npy.join("resolved.toml")).unwrap();
    assert!(
        rtoml.contains("[output]") && rtoml.contains(r#"format = "npy""#),
        "{rtoml}"
    );
}
