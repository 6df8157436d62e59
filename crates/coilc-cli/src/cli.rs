//! Command-line definitions (clap derive).
//!
//! One top-level [`Command`] variant per sub-command family; each carries
//! its own argument struct and is dispatched in `main.rs`. Adding a command
//! means adding a variant here, a module that implements it and one match
//! arm in `main.rs`.

use clap::{Args, Parser, Subcommand};

/// Iterative learning control for constrained robot arms.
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
    /// Inspect the built-in robot models: list them, show their parameters,
    /// evaluate their dynamics at a state.
    Model(ModelArgs),
    /// Run the paper experiment (PUMA 560; standard ILC, BEA and COILC,
    /// main and aggressive learning gain) and write its report.
    Run(RunArgs),
}

/// `coilc run [--out DIR] [--trials N] …`: with no arguments, the paper
/// experiment of SPEC §5 as built in.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Results folder (created if missing; files in it are overwritten).
    #[arg(long, value_name = "DIR", default_value = "coilc-results")]
    pub out: std::path::PathBuf,
    /// Iteration budget per method [default: the experiment's, 50].
    #[arg(long, value_name = "N")]
    pub trials: Option<usize>,
    /// End each run at its first accurate trial instead of spending the
    /// whole budget.
    #[arg(long)]
    pub stop_when_accurate: bool,
    /// Skip the transient-growth part (aggressive learning gain).
    #[arg(long)]
    pub skip_transient_growth: bool,
    /// Skip the ε study (BEA with two smaller margins δ, paper Fig. 3).
    #[arg(long)]
    pub skip_epsilon_study: bool,
    /// Unknown payload at the flange, kg [default: 2.5, the rated payload].
    #[arg(long, value_name = "KG")]
    pub payload: Option<f64>,
    /// Tool length: the payload's distance along the approach axis, m
    /// [default: 0.2].
    #[arg(long, value_name = "M")]
    pub tool: Option<f64>,
    /// Feedback natural frequency on every joint, rad/s (ζ = 1); the
    /// learning gains follow it [default: 10].
    #[arg(long, value_name = "RAD_S")]
    pub omega_n: Option<f64>,
    /// Accuracy μ, rad [default: 0.065].
    #[arg(long, value_name = "RAD")]
    pub mu: Option<f64>,
    /// BEA margin δ, rad; ε = μ + δ [default: 0.035].
    #[arg(long, value_name = "RAD")]
    pub delta: Option<f64>,
    /// RK4 sub-steps per 1 ms sample [default: 1].
    #[arg(long, value_name = "N")]
    pub substeps: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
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
