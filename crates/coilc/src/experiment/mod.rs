//! Experiments as data: one TOML file says everything a run does.
//!
//! The flow is one way:
//!
//! ```text
//! file (TOML) ──load::parse──▶ Experiment ──build::build──▶ Plan ──run::run_plan──▶ Outcome
//!      ▲  --set key=value           (serde value)       (models, y_d, box,     (per-trial metrics,
//!      │  edits the document                             checked settings)      kept trials, inputs)
//!      └── resolved.toml: the Experiment with every default filled in
//! ```
//!
//! Every problem a file can have is found before any trial runs and named
//! by `file:line:column` and key path ([`Problem`]). The built-in
//! experiments (`coilc example`) are files too ([`examples`]); the default
//! run is the `paper` example.
//!
//! A short file:
//!
//! ```
//! let text = r#"
//! name = "two-link"
//! [arm]
//! model = "planar2r"
//! payload = { mass_kg = 0.5, position_m = [0.0, 0.0, 0.0] }
//! [limits]
//! position_min_rad = [-1.0, -0.5]
//! position_max_rad = [1.2, 1.15]
//! torque_nm = [60.0, 30.0]
//! [trajectory]
//! start_rad = [0.0, 0.2]
//! segment = [{ to_rad = [0.8, 1.1], duration_s = 2.0 }, { to_rad = [0.0, 0.2], duration_s = 2.0 }]
//! [accuracy]
//! mu_rad = 0.02
//! delta_rad = 0.02
//! [feedback]
//! omega_n_rad_s = 8.0
//! [law]
//! signal = "pd"
//! gp_over_kp = 1.0
//! gd_over_kd = 1.0
//! [run]
//! trials = 4
//! "#;
//! let (exp, src) = coilc::experiment::parse("two-link.toml", text, &[]).unwrap();
//! let plan = coilc::experiment::build(&exp, &src, std::path::Path::new(".")).unwrap();
//! assert_eq!(plan.jobs.len(), 3); // standard, BEA, COILC
//! let out = coilc::experiment::run_plan(&plan, &Default::default(), |_, _| {}).unwrap();
//! assert!(out.runs.iter().all(|r| r.outcome.trials.len() == 4));
//! ```

mod build;
mod csv;
mod examples;
pub mod feasibility;
#[doc(hidden)]
pub mod fuzz;
pub(crate) mod load;
mod run;
mod spec;
pub mod study;
pub mod sweep;
pub mod tune;

use std::path::Path;

pub use build::{
    build, build_with, DesiredClearance, DroppedMethod, InputFile, Job, Plan, PlanPart,
    PlanWorkspace, INPUTS_DIR, MAIN_PART, MAX_INTERVALS, MAX_SUBSTEPS, SIMULATED_ARM,
};
pub use csv::{read_trajectory_csv, sha256_hex};
pub use examples::{example, examples, Example};
pub use load::{parse, KeyPath, Problem, Problems, Seg, Source};
pub use run::{
    job_key, keep_trial, run_plan, workspace_clearances, KeptTrial, Outcome, RunOptions, RunResult,
    SaveState,
};
pub use spec::*;
pub use study::{run_sweep, ScenarioOutput, Scenarios, StudyDone, StudyOptions, StudyProgress};
pub use sweep::{run_scenario, stalled, MethodRow, ScenarioInfo, ScenarioResult, Sweep};

/// Reads and parses the experiment file at `path` with `overrides`
/// (`key.path=value`). A missing, empty, binary or oversized file (more
/// than [`crate::persist::MAX_INPUT_BYTES`]) gets its own message naming
/// the file.
pub fn load_file(path: &Path, overrides: &[String]) -> Result<(Experiment, Source), Problems> {
    let origin = path.display().to_string();
    let one = |m: String| {
        Problems(vec![Problem {
            origin: origin.clone(),
            location: None,
            key: None,
            message: m,
        }])
    };
    let meta = std::fs::metadata(path).map_err(|e| one(format!("cannot read the file: {e}")))?;
    if meta.is_dir() {
        return Err(one("is a folder, not an experiment file".into()));
    }
    // Read through the one capped reader (crate::persist::read_capped): a
    // device such as /dev/zero states no length, so the cap is enforced on
    // the bytes read, not on the metadata.
    let bytes = crate::persist::read_capped(path, crate::persist::MAX_INPUT_BYTES)
        .map_err(|e| one(format!("cannot read the file: {e}")))?;
    let text = text_of(&bytes).map_err(one)?;
    parse(&origin, text, overrides)
}

/// The text of a file's bytes, or why it is not a text file.
pub fn text_of(bytes: &[u8]) -> Result<&str, String> {
    if bytes.contains(&0) {
        return Err("is a binary file, not TOML text".into());
    }
    std::str::from_utf8(bytes).map_err(|e| {
        format!(
            "is not UTF-8 text (invalid byte at offset {}), not a TOML file",
            e.valid_up_to()
        )
    })
}

/// The experiment as a TOML document (what `resolved.toml` holds).
pub fn to_toml(exp: &Experiment) -> String {
    toml::to_string(exp).unwrap_or_else(|e| format!("# cannot serialise: {e}\n"))
}

/// Parses, builds and reports: the plan, or every problem. The folder of
/// `path` is where relative files (a CSV trajectory, a URDF) are found.
pub fn prepare(path: &Path, overrides: &[String]) -> Result<Plan, Problems> {
    let (exp, src) = load_file(path, overrides)?;
    let base = path.parent().unwrap_or(Path::new("."));
    build(&exp, &src, base)
}
