//! `cargo test --workspace` also tests the Python package: creates (once)
//! the virtual environment `target/py-venv` with `python3 -m venv`, installs
//! `maturin`, `pytest`, `numpy`, `mujoco` (the foreign plant of
//! `tests/test_mujoco.py`) and `dask[distributed]` (for the Dask test)
//! there from the package registry, builds and installs `crates/coilc-py`
//! into it with `maturin develop --release` (sharing the workspace's
//! target folder, so `coilc` is compiled once) and runs
//! `pytest -q crates/coilc-py/tests`.
//!
//! Where `python3 -m venv` or the registry is unavailable the test prints
//! `SKIPPED: ...` and passes — unless `COILC_REQUIRE_PYTHON=1` (set by
//! `.ci/run`), which makes a skip a failure. Without `mujoco` (a wheel for
//! this platform missing) only `tests/test_mujoco.py` is skipped, and with
//! `COILC_REQUIRE_PYTHON=1` that file fails instead.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .map(|p| if p.is_absolute() { p } else { root().join(p) })
        .unwrap_or_else(|| root().join("target"))
}

fn skip(why: &str) {
    if std::env::var("COILC_REQUIRE_PYTHON").as_deref() == Ok("1") {
        panic!("the Python test cannot run and COILC_REQUIRE_PYTHON=1: {why}");
    }
    eprintln!("SKIPPED: the Python package's tests did not run: {why}");
    println!("SKIPPED: the Python package's tests did not run: {why}");
}

fn run(cmd: &mut Command) -> Result<(), String> {
    let shown = format!("{cmd:?}");
    match cmd.status() {
        Ok(s) if s.success() => Ok(()),
        Ok(s) => Err(format!("`{shown}` failed ({s})")),
        Err(e) => Err(format!("`{shown}` could not start: {e}")),
    }
}

#[test]
fn python_package_builds_and_its_pytest_suite_passes() {
    let root = root();
    let target = target_dir();
    let venv = target.join("py-venv");
    let bin = venv.join("bin");
    let python = bin.join("python");
    if !python.exists() {
        if let Err(e) = run(Command::new("python3").args(["-m", "venv"]).arg(&venv)) {
            return skip(&format!("no virtual environment: {e}"));
        }
    }
    let have = Command::new(&python)
        .args(["-c", "import maturin, pytest, numpy"])
        .output()
        .is_ok_and(|o| o.status.success())
        && bin.join("maturin").exists();
    if !have {
        let pip = Command::new(&python)
            .args(["-m", "pip", "install", "-q", "maturin", "pytest", "numpy"])
            .status();
        if !pip.is_ok_and(|s| s.success()) {
            return skip("`pip install maturin pytest numpy` failed (no registry access?)");
        }
    }
    // MuJoCo, the foreign plant of tests/test_mujoco.py: without it only
    // that file is skipped (and with COILC_REQUIRE_PYTHON=1 it fails).
    let has_mujoco = |python: &Path| {
        Command::new(python)
            .args(["-c", "import mujoco"])
            .output()
            .is_ok_and(|o| o.status.success())
    };
    if !has_mujoco(&python) {
        let pip = Command::new(&python)
            .args(["-m", "pip", "install", "-q", "mujoco"])
            .status();
        if !pip.is_ok_and(|s| s.success()) || !has_mujoco(&python) {
            eprintln!("`pip install mujoco` failed: tests/test_mujoco.py will be skipped");
        }
    }
    // Dask for tests/test_dask.py (which skips without it, and fails
    // under COILC_REQUIRE_PYTHON=1).
    let have_dask = Command::new(&python)
        .args(["-c", "import distributed"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !have_dask {
        let _ = Command::new(&python)
            .args(["-m", "pip", "install", "-q", "dask[distributed]"])
            .status();
    }
    // The build is a real failure, not a skip: the toolchain is here.
    run(Command::new(bin.join("maturin"))
        .args(["develop", "--release", "--quiet"])
        .current_dir(root.join("crates/coilc-py"))
        .env("VIRTUAL_ENV", &venv)
        .env("CARGO_TARGET_DIR", &target)
        .env_remove("CARGO_ENCODED_RUSTFLAGS")
        .env_remove("RUSTFLAGS"))
    .expect("maturin develop builds the package");
    run(Command::new(&python)
        .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
        .arg(root.join("crates/coilc-py/tests"))
        .current_dir(&root)
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .env("CARGO_TARGET_DIR", &target))
    .expect("the Python package's pytest suite passes");
}
