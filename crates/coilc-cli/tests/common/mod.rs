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

/// The shared two-link experiment (`crates/coilc/tests/fixtures/two-link-d.toml`:
/// planar2r, an unmodelled 0.5 kg payload, a diverging D law, 15 trials).
pub fn two_link_d() -> String {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../coilc/tests/fixtures/two-link-d.toml"
    );
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// `text` with the line `from` replaced by `to` (it must be there: a
/// variant that silently kept the original would test the wrong file).
pub fn with_line(text: &str, from: &str, to: &str) -> String {
    assert!(
        text.lines().any(|l| l == from),
        "no line `{from}` in\n{text}"
    );
    text.lines()
        .map(|l| if l == from { to } else { l })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n"
}
