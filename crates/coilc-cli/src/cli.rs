//! Command-line definitions (clap derive).
//!
//! One top-level [`Command`] variant per sub-command family; each carries
//! its own argument struct and is dispatched in `main.rs`. Adding a command
//! means adding a variant here, a module that implements it and one match
//! arm in `main.rs`.

use clap::{Args, Parser, Subcommand};

/// Iterative learning control for constrained robot arms.
///
/// `coilc run` runs an experiment (the paper's PUMA 560 experiment by
/// default), `coilc check FILE` validates one, `coilc example` ships some,
/// `coilc model` inspects arms. Each command's options: `coilc COMMAND --help`.
#[derive(Debug, Parser)]
#[command(name = "coilc", version)]
#[command(propagate_version = true, arg_required_else_help = true)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The top-level commands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run an experiment file (or, with no file, the built-in `paper`
    /// experiment: PUMA 560, standard ILC, BEA and COILC) and write its
    /// results folder.
    Run(RunArgs),
    /// Check an experiment file without running it: every problem with its
    /// file, line, column and key; exit 0 when it can run, 2 when not.
    Check(CheckArgs),
    /// List the shipped experiments, print one, or write it (with its data
    /// files) into a folder.
    Example(ExampleArgs),
    /// Inspect the built-in robot models: list them, show their parameters,
    /// evaluate their dynamics at a state.
    Model(ModelArgs),
    /// Run the study in an experiment file's `sweep` section: every
    /// scenario on all cores (or one shard of them), journalled in
    /// `DIR/scenarios.csv` so that `--resume` continues a killed sweep.
    Sweep(SweepArgs),
    /// Combine the folders of every shard of one sweep into the folder a
    /// single unsharded run writes.
    Merge(MergeArgs),
    /// Search the learning law for one method on the experiment's
    /// simulated arm (and its `[uncertainty]` draws) and write the
    /// experiment with the best law found: exit 0 when some law reaches μ
    /// with no sample outside the box (or a `[[workspace]]` region), 3 when
    /// none does.
    ///
    /// Every candidate law runs the whole `run.trials` on the simulated arm
    /// and, when the file has an `[uncertainty]` section, on the same
    /// extreme draws the convergence verdict uses; a candidate scores as
    /// its worst plant (named in the table's `worst plant` column).
    /// Ranking: first the laws that reach μ with no sample outside the box
    /// or a workspace region and stay within μ in every later trial; then the laws that reach μ
    /// and lose it later (below every law that stays accurate, however much
    /// sooner they reach μ); then the rest. Within each, the fewest trials
    /// to μ, ties by robot time.
    Tune(TuneArgs),
}

/// `coilc tune FILE [--out TUNED.toml] [--method coilc] [--threads N] [--vary feedback] [--set …]`
#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct TuneArgs {
    /// The experiment file (TOML).
    #[arg(value_name = "FILE")]
    pub file: std::path::PathBuf,
    /// Overrides of the experiment, as for `coilc run`.
    #[arg(long = "set", value_name = "KEY=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
    /// The tuned experiment file [default: `STEM.tuned.toml` beside FILE];
    /// every candidate's result goes to `STEM.candidates.csv` beside it.
    /// Relative paths in FILE (a URDF, a CSV trajectory) are kept as
    /// written, so keep the tuned file in FILE's folder.
    #[arg(long, value_name = "TUNED.toml")]
    pub out: Option<std::path::PathBuf>,
    /// The method whose trials to μ are minimised.
    #[arg(long, value_name = "METHOD", default_value = "coilc")]
    pub method: String,
    /// Worker threads [default: all cores].
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Also vary `feedback`: the natural frequency at 0.7, 1 and 1.4 times
    /// the file's (only `feedback` is known).
    #[arg(long, value_name = "WHAT")]
    pub vary: Option<String>,
    /// No progress lines.
    #[arg(long)]
    pub quiet: bool,
}

/// `coilc sweep FILE [--out DIR] [--threads N] [--shard I/N] [--resume] [--quiet] [--set …]`
#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct SweepArgs {
    /// The experiment file with a `sweep` section (TOML).
    #[arg(value_name = "FILE")]
    pub file: std::path::PathBuf,
    /// Overrides of the base experiment, as for `coilc run`.
    #[arg(long = "set", value_name = "KEY=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
    /// Sweep folder (must be absent or empty, unless `--resume`).
    #[arg(long, value_name = "DIR", default_value = "coilc-sweep")]
    pub out: std::path::PathBuf,
    /// Worker threads [default: all cores].
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Run only shard I of N (scenario i belongs to shard i mod N; I from 0
    /// to N−1). `auto/N` takes I from `JOB_COMPLETION_INDEX` (a Kubernetes
    /// indexed Job) or `SLURM_ARRAY_TASK_ID` (`--array=0-(N−1)`).
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Continue the sweep in `--out`: skip every scenario its journal
    /// holds, run the rest (an absent or empty folder: start it).
    #[arg(long)]
    pub resume: bool,
    /// No progress bar and no progress lines.
    #[arg(long)]
    pub quiet: bool,
    /// Without a terminal (a batch job's log), print a progress line to
    /// stderr every SECONDS: done/total, scenarios/s, ETA, failures.
    #[arg(long, value_name = "SECONDS", default_value_t = 30.0)]
    pub progress_every: f64,
}

/// `coilc merge DIR… --out DIR`
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The shard folders (every shard of one sweep, once).
    #[arg(value_name = "DIR", required = true)]
    pub dirs: Vec<std::path::PathBuf>,
    /// The merged folder (absent or empty).
    #[arg(long, value_name = "DIR")]
    pub out: std::path::PathBuf,
}

/// Largest number of `--set` overrides (a command line is for a few keys;
/// more belong in a file).
pub const MAX_OVERRIDES: usize = 1000;

/// `coilc run [FILE] [--set key=value]… [--out DIR] …`
#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct RunArgs {
    /// The experiment file (TOML) [default: the built-in `paper`
    /// experiment; `coilc example paper` prints it].
    #[arg(value_name = "FILE")]
    pub file: Option<std::path::PathBuf>,
    /// Override any key of the file, e.g. `--set law.gd_over_kd=1.2` or
    /// `--set arm.payload.mass_kg=3` (repeatable; values are TOML, a bare
    /// word is a string). Checked exactly as the file is.
    #[arg(long = "set", value_name = "KEY=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
    /// Results folder. A run writes a fresh folder beside it and renames
    /// it into place when done; it replaces a folder an earlier coilc run
    /// wrote and refuses any other non-empty folder.
    #[arg(long, value_name = "DIR", default_value = "coilc-results")]
    pub out: std::path::PathBuf,
    /// Worker threads [default: all cores].
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Skip the part with this key (repeatable), e.g. `--skip-part epsilon_study`.
    #[arg(long, value_name = "KEY")]
    pub skip_part: Vec<String>,
    /// Skip the `transient_growth` part (same as `--skip-part transient_growth`).
    #[arg(long)]
    pub skip_transient_growth: bool,
    /// Skip the `epsilon_study` part (same as `--skip-part epsilon_study`).
    #[arg(long)]
    pub skip_epsilon_study: bool,
    /// Iteration budget per method (`--set run.trials=N`).
    #[arg(long, value_name = "N")]
    pub trials: Option<usize>,
    /// End each run at its first accurate trial (`--set run.stop_when_accurate=true`).
    #[arg(long)]
    pub stop_when_accurate: bool,
    /// Unknown payload mass, kg (`--set arm.payload.mass_kg=KG`).
    #[arg(long, value_name = "KG")]
    pub payload: Option<f64>,
    /// Payload distance along the last link's z axis, m
    /// (`--set arm.payload.position_m=[0,0,M]`).
    #[arg(long, value_name = "M")]
    pub tool: Option<f64>,
    /// Feedback natural frequency on every joint, rad/s, with ζ = 1
    /// (`--set feedback.omega_n_rad_s=W --set feedback.zeta=1`); laws given
    /// relative to K_d and K_p follow it.
    #[arg(long, value_name = "RAD_S")]
    pub omega_n: Option<f64>,
    /// Accuracy μ, rad (`--set accuracy.mu_rad=RAD`).
    #[arg(long, value_name = "RAD")]
    pub mu: Option<f64>,
    /// BEA margin δ, rad; ε = μ + δ (`--set accuracy.delta_rad=RAD`).
    #[arg(long, value_name = "RAD")]
    pub delta: Option<f64>,
    /// RK4 sub-steps per sample (`--set simulation.substeps=N`).
    #[arg(long, value_name = "N")]
    pub substeps: Option<usize>,
    /// Save every run's learning state (learned input, trial, law, stop
    /// history) into this folder after every update, atomically, as
    /// `PART-METHOD.json`: a crash loses nothing learned.
    #[arg(long, value_name = "DIR")]
    pub save_state: Option<std::path::PathBuf>,
    /// Continue every run whose `PART-METHOD.json` is in this folder from
    /// its saved state (same results as an uninterrupted run; a state of
    /// another arm, grid or law is refused, naming the difference).
    #[arg(long, value_name = "DIR")]
    pub resume_state: Option<std::path::PathBuf>,
    /// No progress bar and no progress lines.
    #[arg(long)]
    pub quiet: bool,
    /// Without a terminal (a batch job's log), print a progress line to
    /// stderr every SECONDS: done/total trials, trials/s, ETA.
    #[arg(long, value_name = "SECONDS", default_value_t = 30.0)]
    pub progress_every: f64,
}

/// `coilc check FILE [--set key=value]…`
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// The experiment file (TOML).
    #[arg(value_name = "FILE")]
    pub file: std::path::PathBuf,
    /// Overrides, as for `coilc run`.
    #[arg(long = "set", value_name = "KEY=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
}

/// `coilc example [NAME] [--out DIR]`
#[derive(Debug, Args)]
pub struct ExampleArgs {
    /// The example to print (without a name: the list).
    #[arg(value_name = "NAME")]
    pub name: Option<String>,
    /// Write `NAME.toml` and its data files into this folder instead of
    /// printing.
    #[arg(long, value_name = "DIR")]
    pub out: Option<std::path::PathBuf>,
}

/// `coilc model …`
#[derive(Debug, Args)]
#[command(arg_required_else_help = true)]
pub struct ModelArgs {
    /// What to do with a model.
    #[command(subcommand)]
    pub command: ModelCommand,
}

/// The `model` sub-commands.
#[derive(Debug, Subcommand)]
pub enum ModelCommand {
    /// List the built-in model names with a one-line description.
    List,
    /// Print a model's parameters: DH table or joint origins, inertias,
    /// motors, limits and consistency warnings.
    Show {
        /// Model name (see `coilc model list`) or path of a URDF file.
        name: String,
        /// URDF only: the chain's last link (needed when the tree branches).
        #[arg(long, value_name = "LINK")]
        tip: Option<String>,
    },
    /// Evaluate the dynamics at one state: inverse dynamics, mass matrix,
    /// gravity, Coriolis vector, forward dynamics and tool pose.
    Eval(EvalArgs),
    /// Write a model in another tool's format (`--mjcf`: a MuJoCo model).
    Export(ExportArgs),
}

/// `coilc model export NAME|FILE.urdf|EXPERIMENT.toml --mjcf [--out F]
/// [--timestep S] [--integrator I] [--rigid] [--no-ranges]
/// [--no-torque-limits] [--no-dry-friction] [--no-visual]`
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// Model name (see `coilc model list`), a URDF file, or an experiment
    /// file (`*.toml`: its simulated arm, the payload as a body, the time
    /// step its h).
    pub name: String,
    /// Write MJCF, MuJoCo's XML model format (the one format so far).
    #[arg(long, required = true)]
    pub mjcf: bool,
    /// Write to this file (atomically) instead of stdout.
    #[arg(long, value_name = "FILE")]
    pub out: Option<std::path::PathBuf>,
    /// MuJoCo's time step, s [default: 0.001; an experiment's h for an
    /// experiment file].
    #[arg(long, value_name = "S", allow_hyphen_values = true)]
    pub timestep: Option<f64>,
    /// MuJoCo's integrator.
    #[arg(long, value_name = "I", default_value = "euler",
          value_parser = ["euler", "implicitfast", "implicit", "rk4"])]
    pub integrator: String,
    /// Rigid-body dynamics only: friction and motor armature off.
    #[arg(long)]
    pub rigid: bool,
    /// Do not write position limits as joint ranges.
    #[arg(long)]
    pub no_ranges: bool,
    /// Do not write torque limits as motor control ranges.
    #[arg(long)]
    pub no_torque_limits: bool,
    /// Do not write dry friction (`frictionloss`).
    #[arg(long)]
    pub no_dry_friction: bool,
    /// Do not write the visual capsules.
    #[arg(long)]
    pub no_visual: bool,
    /// URDF only: the chain's last link.
    #[arg(long, value_name = "LINK")]
    pub tip: Option<String>,
}

/// `coilc model eval NAME|FILE.urdf --q … [--qd …] [--qdd …] [--tau …]
/// [--rigid] [--tip LINK] [--frame LINK] [--json]`
///
/// Vectors are comma-separated, one entry per joint (`--q 0.1,0.2,0.3,0,0,0`);
/// a leading minus sign is fine (`--q -0.1,0,0,0,0,0`).
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Model name (see `coilc model list`) or path of a URDF file.
    pub name: String,
    /// Joint positions, rad (m for prismatic joints).
    #[arg(long, value_name = "Q1,Q2,…", allow_hyphen_values = true)]
    pub q: String,
    /// Joint velocities, rad/s [default: all zero].
    #[arg(long, value_name = "QD1,QD2,…", allow_hyphen_values = true)]
    pub qd: Option<String>,
    /// Joint accelerations for inverse dynamics, rad/s² [default: all zero].
    #[arg(long, value_name = "QDD1,QDD2,…", allow_hyphen_values = true)]
    pub qdd: Option<String>,
    /// Joint torques for forward dynamics, N·m; without it no forward
    /// dynamics is computed (`qdd` is null in the JSON output).
    #[arg(long, value_name = "TAU1,TAU2,…", allow_hyphen_values = true)]
    pub tau: Option<String>,
    /// Rigid-body dynamics only: switch the model's friction and motor
    /// armature off.
    #[arg(long)]
    pub rigid: bool,
    /// URDF only: the chain's last link, whose pose `pose` is [default: the
    /// child link of the last movable joint, when the tree has one chain].
    #[arg(long, value_name = "LINK")]
    pub tip: Option<String>,
    /// Report the pose of this link (or fixed frame) instead of the tip's.
    #[arg(long, value_name = "LINK")]
    pub frame: Option<String>,
    /// Print one JSON object instead of text (warnings go to stderr).
    #[arg(long)]
    pub json: bool,
}
