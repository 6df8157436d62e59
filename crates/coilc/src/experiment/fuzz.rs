//! The bodies of the fuzz targets in `fuzz/` (and of the corpus replay in
//! `cargo test`): one place, so that what is fuzzed is what is tested.

use std::path::Path;

/// Parses and builds `data` as an experiment file; returns whether it
/// could run. Never panics on any input.
pub fn experiment(data: &[u8]) -> bool {
    let Ok(text) = super::text_of(data) else {
        return false;
    };
    match super::parse("fuzz.toml", text, &[]) {
        // Files it would read are looked up in a folder that does not exist.
        Ok((exp, src)) => super::build(&exp, &src, Path::new("/nonexistent-coilc-fuzz")).is_ok(),
        Err(_) => false,
    }
}

/// Reads `data` as a trajectory CSV for 1 and 2 joints at `h = 1 ms`;
/// returns whether either read. Never panics on any input.
pub fn trajectory_csv(data: &[u8]) -> bool {
    [1, 2]
        .iter()
        .any(|&dof| super::read_trajectory_csv("fuzz.csv", data, 1e-3, dof).is_ok())
}
