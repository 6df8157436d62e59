//! Carrier of the test `tests/python.rs`: the Python package
//! `crates/coilc-py` lives outside the workspace (a pyo3 extension module
//! cannot be linked into a test binary), so this member's integration test
//! builds it with maturin into `target/py-venv` and runs its pytest suite.
//! The crate itself has no code.
