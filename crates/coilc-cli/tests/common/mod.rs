//! Helpers shared by the binary's tests: a fresh scratch folder, running
//! the built `coilc`, and asserting success with its output shown.

#![allow(dead_code)] // each test file uses its own subset

use std::path::PathBuf;
use std::process::{Command, Output};

/// A fresh (removed, not created) scratch path unique to this process.
pub fn tmp(prefix: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("coilc-{prefix}-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Runs the built binary with `args`.
pub fn coilc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_coilc"))
        .args(args)
        .output()
        .unwrap()
}

/// Asserts the command succeeded (showing its output if not); its stdout.
pub fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).to_string()
}

/// Runs `coilc run FILE --out OUT --quiet EXTRA…`, asserting success, and
/// returns the folder's `summary.json`.
pub fn run_summary(
    file: &std::path::Path,
    out: &std::path::Path,
    extra: &[&str],
) -> serde_json::Value {
    let mut args = vec![
        "run",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ];
    args.extend_from_slice(extra);
    ok(&coilc(&args));
    let text = std::fs::read_to_string(out.join("summary.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}
