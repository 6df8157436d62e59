//! From a parsed [`Experiment`] to a runnable [`Plan`]: models, the
//! desired trajectory on the grid, the constraint box, one checked
//! [`IlcSettings`] per (part, method, δ) — or every problem, each naming
//! its key.
//!
//! Coordinates: the file writes limits (and, by default, the trajectory)
//! in *user* coordinates, `q_user = q_model + joints.offset_rad`, as a
//! datasheet gives them; the plan holds everything in the model's
//! coordinates, which is what the dynamics and the outputs use.

use std::path::{Path, PathBuf};

use crate::arm::ArmTable;
use crate::error::Error;
use crate::ilc::convergence::{worst_verdict, VerdictCase};
use crate::ilc::diagnostics::{acceleration_diagnostic, linearised_loop_diagnostic, Diagnostic};
use crate::ilc::{
    admissibility, AfterStop, ConstraintBox, LearningLaw, LearningSignal, Method, ModelUncertainty,
    QFilter, StopRule, Weighting, MAX_LEAD,
};
use crate::ilc::{Workspace, WorkspaceTag};
use crate::model::{CoulombLaw, JointLimits, Model};
use crate::models;
use crate::signal::{Reference, Signal, TimeGrid};
use crate::sim::{ComputedTorque, Disturbance, IlcSettings, SimConfig, MAX_TRIALS};
use crate::trajectory::Waypoints;

use super::csv::{read_trajectory_csv, sha256_hex};
use super::load::{kp, KeyPath, Problem, Problems, Source};
use super::spec::*;
use super::sweep::SplitMix64;

/// Largest RK4 sub-step count per sample a file may ask for.
pub const MAX_SUBSTEPS: usize = 1000;

/// Largest number of grid intervals (samples − 1) of one trial: 10⁶ is
/// 16.7 minutes at 1 kHz; every trial record preallocates that many rows
/// (about 56 bytes per joint and row), so the bound bounds memory.
pub const MAX_INTERVALS: usize = 1_000_000;

/// The key every default part uses, and the part `summary.json` puts at its
/// top level.
pub const MAIN_PART: &str = "main";

/// One run to do: a method with its settings, in a part.
#[derive(Debug, Clone)]
pub struct Job {
    /// Index of the part in [`Plan::parts`].
    pub part: usize,
    /// The method (what the stop rule implements).
    pub method: Method,
    /// BEA margin `δ` of this run, rad.
    pub delta: f64,
    /// BEA tube radius `ε = μ + δ`, rad.
    pub eps: f64,
    /// Whether this run is one of a part's `delta_rad` study.
    pub in_delta_study: bool,
    /// Checked settings.
    pub settings: IlcSettings,
}

/// One part of a plan.
#[derive(Debug, Clone)]
pub struct PlanPart {
    /// Key (`main`, `transient_growth`, …).
    pub key: String,
    /// Heading.
    pub title: String,
    /// The part's law as written.
    pub law_spec: LawSpec,
    /// The part's law.
    pub law: LearningLaw,
    /// The convergence diagnostic that fits the law.
    pub diagnostic: Diagnostic,
    /// Whether the part is a study over `δ` (`delta_rad` given).
    pub delta_study: bool,
}

/// A file the experiment read (a URDF, a trajectory CSV), kept whole so
/// that a results folder can carry it: `resolved.toml` names it by
/// [`InputFile::path`], relative to itself.
#[derive(Debug, Clone, PartialEq)]
pub struct InputFile {
    /// The key that named it (`arm.urdf`, `estimate.urdf`, `trajectory.csv`).
    pub key: String,
    /// Where a results folder keeps it, relative to the folder:
    /// `inputs/NAME` (the file's own name; `inputs/2-NAME` … when another
    /// input with that name differs). Two keys naming the same bytes share
    /// one path.
    pub path: PathBuf,
    /// The bytes read.
    pub bytes: Vec<u8>,
    /// SHA-256 of `bytes`, lower-case hex.
    pub sha256: String,
}

/// The folder of a results folder that holds its [`InputFile`]s.
pub const INPUTS_DIR: &str = "inputs";

/// Records `bytes` (read from `full` for `key`) among `inputs`; returns its
/// path in a results folder.
fn keep_input(inputs: &mut Vec<InputFile>, key: &str, full: &Path, bytes: &[u8]) -> PathBuf {
    let sha256 = sha256_hex(bytes);
    let path = match inputs.iter().find(|f| f.sha256 == sha256) {
        Some(f) => f.path.clone(),
        None => {
            let name = full
                .file_name()
                .map_or_else(|| "input".to_string(), |n| n.to_string_lossy().into_owned());
            // Forward slashes: resolved.toml is read on any system.
            let mut path = PathBuf::from(format!("{INPUTS_DIR}/{name}"));
            let mut i = 2;
            while inputs.iter().any(|f| f.path == path) {
                path = PathBuf::from(format!("{INPUTS_DIR}/{i}-{name}"));
                i += 1;
            }
            path
        }
    };
    inputs.push(InputFile {
        key: key.to_string(),
        path: path.clone(),
        bytes: bytes.to_vec(),
        sha256,
    });
    path
}

/// Everything a run needs, checked, in model coordinates.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The experiment with every default filled in (what `resolved.toml`
    /// holds).
    pub resolved: Experiment,
    /// The simulated arm (payload, limits, smoothed Coulomb law).
    pub truth: Model,
    /// The simulated arm without its payload (limits, Coulomb law):
    /// `truth` is this arm with `resolved.arm.payload` merged into its last
    /// link. What an exporter needs to write the payload as its own body.
    pub unloaded_truth: Model,
    /// The controller's model.
    pub estimate: Model,
    /// Feedback gains.
    pub controller: ComputedTorque,
    /// Simulator settings.
    pub sim: SimConfig,
    /// `y_d` on the grid, model coordinates.
    pub reference: Reference,
    /// `q_user − q_model` per joint, rad.
    pub offset: Vec<f64>,
    /// The box every trial is measured against (positions, and velocities
    /// when given), model coordinates.
    pub bounds: ConstraintBox,
    /// Torque limits, N·m (`None`: unlimited joint).
    pub torque_limits: Vec<Option<f64>>,
    /// Desired-trajectory limits (model coordinates), if given.
    pub desired_limits: Option<(Vec<f64>, Vec<f64>)>,
    /// `μ`, rad.
    pub mu: f64,
    /// The experiment's `δ`, rad.
    pub delta: f64,
    /// The initial feedforward, `N × dof`, N·m.
    pub u0: Signal,
    /// The parts.
    pub parts: Vec<PlanPart>,
    /// Every run, in part order.
    pub jobs: Vec<Job>,
    /// Things worth saying that do not stop the run (a predicted
    /// divergence or transient growth).
    pub warnings: Vec<String>,
    /// Physical-consistency findings of the arm model (published parameter
    /// sets have some; `coilc check` lists them).
    pub model_warnings: Vec<String>,
    /// The files the experiment read, in the order read; `resolved`
    /// names each by its [`InputFile::path`].
    pub inputs: Vec<InputFile>,
    /// Methods left out because the trajectory is not admissible for them
    /// while other methods of their part can run (also in `warnings`).
    pub dropped_methods: Vec<DroppedMethod>,
    /// The other plants the convergence verdict is the worst over: the
    /// `[uncertainty]` section's extreme draws (a name saying which, and the
    /// simulated arm with that draw's payload and link scales, limits and
    /// Coulomb law as `truth`); empty without an `[uncertainty]`. `coilc
    /// tune` runs its candidates on these too.
    pub uncertainty_draws: Vec<(String, Model)>,
    /// The `[[workspace]]` constraints (empty without them).
    pub workspace: PlanWorkspace,
}

/// The experiment's workspace constraints, resolved twice: on the
/// controller's model (what COILC's rule stops on, as a robot controller
/// would) and on the simulated arm (what every trial is measured against);
/// and the desired path's clearance per constraint.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlanWorkspace {
    /// On the controller's model: the COILC and braking rules stop on it.
    pub rule: Workspace,
    /// On the simulated arm: `min_workspace_clearance_m` and the samples
    /// outside, for every method.
    pub measured: Workspace,
    /// Per constraint (in [`Workspace::constraints`] order), the desired
    /// path's smallest clearance.
    pub desired: Vec<DesiredClearance>,
    /// Per constraint (same order), the desired path's clearance at every
    /// grid sample, m (what the report's clearance figures draw as `y_d`).
    pub desired_path_m: Vec<Vec<f64>>,
}

/// The smallest clearance of one constraint's point along `y_d` (grid
/// samples, simulated arm) and its sensitivity bound.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesiredClearance {
    /// `NAME@FRAME`.
    pub tag: WorkspaceTag,
    /// `min_k clearance(p(y_d(t_k)))`, m.
    pub min_clearance_m: f64,
    /// Where it is attained, s.
    pub time_s: f64,
    /// `‖R‖₂`, m/rad: a joint error `‖e‖₂ ≤ r` moves the point at most
    /// `‖R‖₂·r` ([`Workspace::sensitivity`]).
    pub sensitivity_m_per_rad: f64,
}

impl PlanWorkspace {
    /// The first constraint whose desired clearance is not more than
    /// `tube_rad·‖R‖₂`: the joint-space tube of radius `tube_rad` around
    /// `y_d` does not provably map inside it. `None` when every one fits.
    pub fn first_outside(&self, tube_rad: f64) -> Option<&DesiredClearance> {
        self.desired.iter().find(|d| {
            d.min_clearance_m.is_nan() || d.min_clearance_m <= tube_rad * d.sensitivity_m_per_rad
        })
    }
}

/// The name of the plan's own simulated arm (`truth`) among the plants a
/// verdict or a tune is the worst over (beside
/// [`Plan::uncertainty_draws`]).
pub const SIMULATED_ARM: &str = "the simulated arm";

/// A method [`build`] left out of a part (see [`Plan::dropped_methods`]).
#[derive(Debug, Clone, PartialEq)]
pub struct DroppedMethod {
    /// The part's key.
    pub part: String,
    /// The method.
    pub method: Method,
    /// Why, with the setting that would make it admissible.
    pub reason: String,
}

impl Plan {
    /// `ε = μ + δ` of the experiment, rad.
    pub fn eps(&self) -> f64 {
        self.mu + self.delta
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.truth.dof()
    }
}

/// Collects problems while building.
struct Ck<'a> {
    src: &'a Source,
    problems: Vec<Problem>,
}

impl Ck<'_> {
    fn err(&mut self, key: KeyPath, msg: impl Into<String>) {
        self.problems.push(self.src.problem(Some(key), msg));
    }

    /// A per-joint vector of `dof` finite values.
    fn vec(&mut self, key: KeyPath, v: &[f64], dof: usize) -> Option<Vec<f64>> {
        if v.len() != dof {
            self.err(
                key,
                format!("has {} entries, the arm has {dof} joints", v.len()),
            );
            return None;
        }
        if let Some(j) = v.iter().position(|x| !x.is_finite()) {
            self.err(
                key.index(j),
                format!("must be a finite number, got {}", v[j]),
            );
            return None;
        }
        Some(v.to_vec())
    }

    fn per_joint(&mut self, key: KeyPath, v: &PerJoint, dof: usize) -> Option<Vec<f64>> {
        match v {
            PerJoint::All(x) if !x.is_finite() => {
                self.err(key, format!("must be a finite number, got {x}"));
                None
            }
            PerJoint::All(x) => Some(vec![*x; dof]),
            PerJoint::Each(e) => self.vec(key, e, dof),
        }
    }

    fn positive(&mut self, key: KeyPath, v: f64) -> Option<f64> {
        if v.is_finite() && v > 0.0 {
            Some(v)
        } else {
            self.err(key, format!("must be positive and finite, got {v}"));
            None
        }
    }

    fn all_positive(&mut self, key: KeyPath, v: Vec<f64>) -> Option<Vec<f64>> {
        if let Some(j) = v.iter().position(|x| *x <= 0.0) {
            self.err(key.index(j), format!("must be positive, got {}", v[j]));
            return None;
        }
        Some(v)
    }

    fn all_non_negative(&mut self, key: KeyPath, v: Vec<f64>) -> Option<Vec<f64>> {
        if let Some(j) = v.iter().position(|x| *x < 0.0) {
            self.err(key.index(j), format!("must be ≥ 0, got {}", v[j]));
            return None;
        }
        Some(v)
    }

    /// A library error turned into a problem about `key`.
    fn lib(&mut self, key: KeyPath, e: Error) {
        self.err(key, format!("is not valid: {e}"));
    }
}

/// Builds the plan of `exp`, parsed from `src`, with files relative to
/// `base_dir`. Returns every problem found when it cannot run.
pub fn build(exp: &Experiment, src: &Source, base_dir: &Path) -> Result<Plan, Problems> {
    build_with(exp, src, base_dir, true)
}

/// [`build`], computing the convergence verdict of every part
/// ([`crate::ilc::convergence`]) only when `verdict` is set: a sweep builds
/// one plan per draw and reports its outcomes, not a prediction, so it
/// skips the cost (about `run.trials` linearised trials per law).
pub fn build_with(
    exp: &Experiment,
    src: &Source,
    base_dir: &Path,
    verdict: bool,
) -> Result<Plan, Problems> {
    let mut ck = Ck {
        src,
        problems: Vec::new(),
    };
    let plan = build_inner(exp, &mut ck, base_dir, verdict);
    match plan {
        Some(p) if ck.problems.is_empty() => Ok(p),
        _ => {
            if ck.problems.is_empty() {
                ck.problems
                    .push(src.problem(None, "cannot be run (no detail available)"));
            }
            Err(Problems(ck.problems))
        }
    }
}

/// A model from one of `model`, `urdf`, `table` (a URDF's bytes go to
/// `inputs`).
// The arm's and the estimate's keys are separate fields (see EstimateSpec).
#[allow(clippy::too_many_arguments)]
fn source_model(
    ck: &mut Ck,
    key: &KeyPath,
    model: &Option<String>,
    urdf: &Option<PathBuf>,
    tip: &Option<String>,
    table: &Option<ArmTable>,
    base_dir: &Path,
    inputs: &mut Vec<InputFile>,
) -> Option<Option<Model>> {
    let given = [model.is_some(), urdf.is_some(), table.is_some()]
        .iter()
        .filter(|b| **b)
        .count();
    if given > 1 {
        ck.err(
            key.clone(),
            "gives more than one of `model`, `urdf` and `table`; keep one",
        );
        return None;
    }
    if tip.is_some() && urdf.is_none() {
        ck.err(
            key.key("tip"),
            "applies to a URDF arm only (`urdf = \"…\"`)",
        );
        return None;
    }
    if let Some(name) = model {
        return match models::by_name(name) {
            Some(m) => Some(Some(m)),
            None => {
                ck.err(
                    key.key("model"),
                    format!(
                        "names no built-in model: `{name}` (known: {})",
                        models::NAMES.join(", ")
                    ),
                );
                None
            }
        };
    }
    if let Some(path) = urdf {
        let full = base_dir.join(path);
        let opts = crate::urdf::UrdfOptions {
            tip: tip.clone(),
            rigid: false,
        };
        let file = full.display().to_string();
        let loaded = std::fs::read(&full)
            .map_err(|e| Error::Urdf {
                file: file.clone(),
                element: "file".into(),
                what: format!("cannot be read: {e}"),
            })
            .and_then(|bytes| {
                let m = crate::urdf::load_bytes(&bytes, &file, &opts)?;
                keep_input(inputs, &key.key("urdf").to_string(), &full, &bytes);
                Ok(m)
            });
        return match loaded {
            Ok(m) => Some(Some(m)),
            Err(e) => {
                ck.lib(key.key("urdf"), e);
                None
            }
        };
    }
    if let Some(t) = table {
        return match t.to_model() {
            Ok(m) => Some(Some(m)),
            Err(e) => {
                ck.lib(key.key("table"), e);
                None
            }
        };
    }
    Some(None)
}

fn build_inner(exp: &Experiment, ck: &mut Ck, base_dir: &Path, verdict: bool) -> Option<Plan> {
    let mut resolved = exp.clone();
    let mut warnings = Vec::new();

    let mut inputs = Vec::new();
    let (base, truth, model_warnings, offset) =
        arm_section(ck, exp, base_dir, &mut resolved, &mut inputs)?;
    let dof = base.dof();

    let lim = &exp.limits;
    let Limits {
        bounds,
        position_box,
        coilc_box,
        desired_limits,
        velocity,
        torque,
    } = limits_section(ck, exp, &base, &offset, &mut resolved)?;

    let (truth, unloaded_truth) =
        simulated_arm(ck, exp, &base, truth, &torque, velocity.as_deref())?;

    let (estimate, controller_model) =
        estimate_section(ck, exp, base_dir, &base, &truth, &mut inputs)?;
    let uncertainty = uncertainty(ck, exp.uncertainty.as_ref(), dof)?;
    let draws = uncertainty_draws(&unloaded_truth, &uncertainty);

    // The time grid and the trajectory.
    let sim = &exp.simulation;
    let h = ck.positive(kp!("simulation", "h_s"), sim.h_s)?;
    let reference = trajectory(
        ck,
        exp,
        h,
        &offset,
        dof,
        base_dir,
        &mut resolved,
        &mut inputs,
    )?;
    name_inputs(&mut resolved, &inputs);

    let (mu, delta) = accuracy_section(ck, exp)?;

    let controller = feedback_section(ck, exp, dof, &mut resolved)?;

    let sim_config = sim_section(ck, exp, h, dof)?;

    let u0 = initial_input(ck, exp, reference.grid().intervals, dof)?;

    // Admissibility of the trajectory that every method shares: inside the
    // box, desired speeds inside the velocity limits, inside the desired
    // limits.
    let plan_ws = plan_workspace(ck, &exp.workspace, &controller_model, &truth, &reference)
        .unwrap_or_default();
    let inside_box = shared_admissibility(
        ck,
        exp,
        &reference,
        &position_box,
        &bounds,
        desired_limits.as_ref(),
    );

    // Can the arm follow y_d at all (torque, speed, start pose)?
    feasibility_checks(
        ck,
        &mut warnings,
        &Feasible {
            truth: &truth,
            estimate: &estimate,
            reference: &reference,
            torque: &torque,
            torque_in_file: lim.torque_nm.is_some(),
            kp: &controller.kp,
            mu,
        },
    );

    // Parts and jobs: no part means one part `main` with the paper's three.
    if exp.parts.is_empty() {
        resolved.parts = vec![main_part()];
    }
    let ctx = LawCtx {
        dof,
        h,
        controller: &controller,
        torque: &torque,
        estimate: &estimate,
        truth: &truth,
        reference: &reference,
        draws: &draws,
    };
    let jc = JobCtx {
        exp,
        mu,
        bounds: &bounds,
        coilc_box: &coilc_box,
        position_box: &position_box,
        controller_model: &controller_model,
        uncertainty: &uncertainty,
        plan_ws: &plan_ws,
        reference: &reference,
        inside_box,
    };
    let part_specs = resolved.parts.clone();
    let (parts, jobs, refused) = build_parts(
        ck,
        exp,
        &part_specs,
        &ctx,
        &jc,
        delta,
        &u0,
        &sim_config,
        verdict,
        &mut warnings,
    );
    let dropped_methods = drop_or_refuse(ck, &mut warnings, &parts, &jobs, refused);
    resolved.accuracy = AccuracySpec {
        mu_rad: mu,
        delta_rad: Some(delta),
        eps_rad: None,
    };
    Some(Plan {
        resolved,
        truth,
        unloaded_truth,
        estimate,
        controller,
        sim: sim_config,
        reference,
        offset,
        bounds,
        torque_limits: torque,
        desired_limits,
        mu,
        delta,
        u0,
        parts,
        jobs,
        warnings,
        model_warnings,
        dropped_methods,
        inputs,
        uncertainty_draws: draws,
        workspace: plan_ws,
    })
}

/// Every part's law, verdict, δ values and jobs (see [`part_jobs`]), in
/// the file's order; inadmissible methods go to the returned refusals.
#[allow(clippy::too_many_arguments)]
fn build_parts(
    ck: &mut Ck,
    exp: &Experiment,
    specs: &[PartSpec],
    ctx: &LawCtx,
    jc: &JobCtx,
    delta: f64,
    u0: &Signal,
    sim_config: &SimConfig,
    verdict: bool,
    warnings: &mut Vec<String>,
) -> (Vec<PlanPart>, Vec<Job>, Vec<Refusal>) {
    let mut parts = Vec::new();
    let mut jobs = Vec::new();
    let mut keys = std::collections::HashSet::new();
    let main_law = law(ck, &kp!("law"), &exp.law, ctx);
    // Parts that share a law and a trial count share its verdict.
    let mut verdicts: Vec<(LearningLaw, usize, Diagnostic)> = Vec::new();
    let mut refused: Vec<Refusal> = Vec::new();
    for (pi, part) in specs.iter().enumerate() {
        let pk = KeyPath::default().key("part").index(pi);
        if !part_header_ok(ck, part, &pk, &mut keys) {
            continue;
        }
        let (law_spec, part_law) = match &part.law {
            Some(l) => (l.clone(), law(ck, &pk.key("law"), l, ctx)),
            None => (exp.law.clone(), main_law.clone()),
        };
        let Some((part_law, diagnostic)) = part_law else {
            continue;
        };
        let trials = part.trials.unwrap_or(exp.run.trials);
        if !(1..=MAX_TRIALS).contains(&trials) {
            ck.err(
                pk.key("trials"),
                format!("must be 1 … {MAX_TRIALS}, got {trials}"),
            );
            continue;
        }
        let diagnostic = match verdicts
            .iter()
            .find(|(l, t, _)| *l == part_law && *t == trials)
        {
            _ if !verdict => diagnostic,
            Some((_, _, d)) => d.clone(),
            None => {
                let d = with_verdict(
                    diagnostic, &part_law, ctx, u0, sim_config, trials, warnings, &part.key,
                );
                verdicts.push((part_law.clone(), trials, d.clone()));
                d
            }
        };
        if let Some(w) = diagnostic.warning() {
            warnings.push(format!("part `{}`: {w}", part.key));
        }
        let stop_when_accurate = part
            .stop_when_accurate
            .unwrap_or(exp.run.stop_when_accurate);
        let Some(deltas) = part_deltas(ck, part, &pk, delta) else {
            continue;
        };
        let index = parts.len();
        parts.push(PlanPart {
            key: part.key.clone(),
            title: if part.title.is_empty() {
                part.key.clone()
            } else {
                part.title.clone()
            },
            law_spec,
            law: part_law.clone(),
            diagnostic,
            delta_study: part.delta_rad.is_some(),
        });
        part_jobs(
            ck,
            jc,
            part,
            &pk,
            index,
            &deltas,
            &part_law,
            trials,
            stop_when_accurate,
            warnings,
            &mut refused,
            &mut jobs,
        );
    }
    (parts, jobs, refused)
}

/// The part an experiment without `[[part]]` runs: standard ILC, BEA and
/// COILC with the file's law.
fn main_part() -> PartSpec {
    PartSpec {
        key: MAIN_PART.into(),
        title: "Standard ILC, BEA and COILC".into(),
        methods: Method::ALL.into_iter().map(MethodName).collect(),
        law: None,
        delta_rad: None,
        trials: None,
        stop_when_accurate: None,
        braking: None,
    }
}

/// The initial feedforward `u₀` (`law.u0`; every part's law shares it),
/// `intervals × dof`, N·m.
fn initial_input(ck: &mut Ck, exp: &Experiment, intervals: usize, dof: usize) -> Option<Signal> {
    Some(match &exp.law.u0.constant_nm {
        None => Signal::zeros(intervals, dof),
        Some(c) => {
            let c = ck.per_joint(kp!("law", "u0", "constant_nm"), c, dof)?;
            Signal::from_fn(intervals, dof, |_, row| row.copy_from_slice(&c))
        }
    })
}

/// What every part's jobs share (see [`part_jobs`]).
struct JobCtx<'a> {
    exp: &'a Experiment,
    mu: f64,
    bounds: &'a ConstraintBox,
    coilc_box: &'a ConstraintBox,
    position_box: &'a ConstraintBox,
    controller_model: &'a Model,
    uncertainty: &'a ModelUncertainty,
    plan_ws: &'a PlanWorkspace,
    reference: &'a Reference,
    inside_box: bool,
}

/// One part's jobs: per method and δ its stop rule (with the workspace
/// constraints for COILC), paper eqs. 11 and 13 and their workspace form,
/// and the checked settings; an inadmissible method goes to `refused`.
#[allow(clippy::too_many_arguments)]
fn part_jobs(
    ck: &mut Ck,
    jc: &JobCtx,
    part: &PartSpec,
    pk: &KeyPath,
    index: usize,
    deltas: &[f64],
    part_law: &LearningLaw,
    trials: usize,
    stop_when_accurate: bool,
    warnings: &mut Vec<String>,
    refused: &mut Vec<Refusal>,
    jobs: &mut Vec<Job>,
) {
    let JobCtx {
        exp,
        mu,
        bounds,
        coilc_box,
        position_box,
        controller_model,
        uncertainty,
        plan_ws,
        reference,
        inside_box,
    } = *jc;
    for (mi, m) in part.methods.iter().enumerate() {
        let mkey = pk.key("methods").index(mi);
        for &d in deltas {
            let eps = mu + d;
            let rule = match m.0 {
                Method::Standard => Ok(StopRule::Never),
                Method::Bea => Method::Bea.stop_rule(bounds, eps),
                Method::Coilc => Method::Coilc.stop_rule(coilc_box, eps),
                Method::CoilcBraking => {
                    braking_rule(ck, pk, part, coilc_box, controller_model, uncertainty)
                }
            };
            let rule = match rule {
                Ok(r)
                    if plan_ws.rule.is_empty()
                        || !matches!(m.0, Method::Coilc | Method::CoilcBraking) =>
                {
                    r
                }
                Ok(r) => match r.with_workspace(plan_ws.rule.clone()) {
                    Ok(r) => r,
                    Err(e) => {
                        ck.lib(mkey.clone(), e);
                        continue;
                    }
                },
                Err(e) => {
                    ck.lib(mkey.clone(), e);
                    continue;
                }
            };
            // Paper eq. 11 (BEA) and eq. 13 (COILC), before any trial
            // (a trajectory outside the box is reported once, above).
            if !inside_box {
                continue;
            }
            let adm = match m.0 {
                Method::Standard => Ok(()),
                Method::Bea => admissibility::check_bea(reference, position_box, eps).map(|_| ()),
                Method::Coilc | Method::CoilcBraking => {
                    admissibility::check_coilc(reference, position_box, mu).map(|_| ())
                }
            };
            if adm.is_ok() {
                if let Err(msg) = velocity_margin_admissible(coilc_box, reference, m.0) {
                    refused.push(Refusal {
                        part: index,
                        method: m.0,
                        key: kp!("limits", "coilc_stops_on_velocity"),
                        message: format!("`{}` cannot run this trajectory: {msg}", m.0.as_str()),
                    });
                    continue;
                }
                if let Err(msg) = workspace_admissible(plan_ws, m.0, mu, eps, warnings, &part.key) {
                    refused.push(Refusal {
                        part: index,
                        method: m.0,
                        key: kp!("workspace"),
                        message: format!(
                            "`{}` cannot run this trajectory: {msg}; a smaller `accuracy.mu_rad` \
                             or a desired path further from the constraint would be admissible",
                            m.0.as_str()
                        ),
                    });
                    continue;
                }
            }
            if let Err(e) = adm {
                let what = if part.delta_rad.is_some() {
                    format!("with δ = {d} rad: {e}")
                } else {
                    e.to_string()
                };
                let margin = admissibility::position_margin(reference, position_box)
                    .map_or(0.0, |w| w.margin);
                let (rule, fix) = box_refusal_text(m.0, margin, mu);
                refused.push(Refusal {
                    part: index,
                    method: m.0,
                    // A part the file does not write has no key of its
                    // own: name the setting the user wrote instead.
                    key: if exp.parts.is_empty() {
                        match m.0 {
                            Method::Bea => kp!("accuracy", "delta_rad"),
                            _ => kp!("accuracy", "mu_rad"),
                        }
                    } else {
                        mkey.clone()
                    },
                    message: format!(
                        "`{}` cannot run this trajectory: {what}{rule}{fix}",
                        m.0.as_str()
                    ),
                });
                continue;
            }
            match IlcSettings::new(rule, part_law.clone(), bounds.clone(), mu, trials)
                .and_then(|s| s.with_workspace(plan_ws.measured.clone()))
            {
                Ok(s) => jobs.push(Job {
                    part: index,
                    method: m.0,
                    delta: d,
                    eps,
                    in_delta_study: part.delta_rad.is_some(),
                    settings: s.with_stop_when_accurate(stop_when_accurate),
                }),
                Err(e) => ck.lib(mkey.clone(), e),
            }
        }
    }
}

/// A part's key (a folder name, unique) and its method list (non-empty,
/// no method twice); `false` when the part cannot be built.
fn part_header_ok(
    ck: &mut Ck,
    part: &PartSpec,
    pk: &KeyPath,
    keys: &mut std::collections::HashSet<String>,
) -> bool {
    let valid_key = !part.key.is_empty()
        && part
            .key
            .chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_' || c == '-');
    if !valid_key {
        ck.err(
            pk.key("key"),
            format!(
                "must be a non-empty name of a–z, 0–9, `_` and `-` (it names a folder), got `{}`",
                part.key
            ),
        );
        return false;
    }
    if !keys.insert(part.key.clone()) {
        ck.err(pk.key("key"), format!("`{}` names two parts", part.key));
        return false;
    }
    if part.methods.is_empty() {
        ck.err(
            pk.key("methods"),
            "is empty: a part runs at least one method",
        );
        return false;
    }
    let mut seen = Vec::new();
    for (mi, m) in part.methods.iter().enumerate() {
        if seen.contains(&m.0) {
            ck.err(
                pk.key("methods").index(mi),
                format!("lists `{}` twice", m.0),
            );
        }
        seen.push(m.0);
    }
    true
}

/// The part's δ values (`delta_rad`, each > 0), else the experiment's.
fn part_deltas(ck: &mut Ck, part: &PartSpec, pk: &KeyPath, delta: f64) -> Option<Vec<f64>> {
    let deltas = match &part.delta_rad {
        None => vec![delta],
        Some(ds) if ds.is_empty() => {
            ck.err(pk.key("delta_rad"), "is empty; give at least one δ");
            return None;
        }
        Some(ds) => {
            let mut ok = Vec::new();
            for (i, d) in ds.iter().enumerate() {
                if let Some(d) = ck.positive(pk.key("delta_rad").index(i), *d) {
                    ok.push(d);
                }
            }
            ok
        }
    };
    Some(deltas)
}

/// The arm model (`[arm]`): its source, friction and armature, the
/// payload, the joint coordinates' offset. Returns the model without and
/// with the payload, its consistency findings and the offset.
fn arm_section(
    ck: &mut Ck,
    exp: &Experiment,
    base_dir: &Path,
    resolved: &mut Experiment,
    inputs: &mut Vec<InputFile>,
) -> Option<(Model, Model, Vec<String>, Vec<f64>)> {
    // The arm.
    let arm_key = kp!("arm");
    let a = &exp.arm;
    let base = match source_model(
        ck, &arm_key, &a.model, &a.urdf, &a.tip, &a.table, base_dir, inputs,
    )? {
        Some(m) => m,
        None => {
            ck.err(arm_key, "needs one of `model`, `urdf` or `table`");
            return None;
        }
    };
    let dof = base.dof();
    let model_warnings: Vec<String> = base
        .warnings()
        .iter()
        .map(|w| format!("arm model {}: {w}", base.name()))
        .collect();
    let base = base.with_friction(a.friction).with_armature(a.armature);
    let mut truth = base.clone();
    if let Some(p) = &a.payload {
        truth = payload(ck, &truth, p)?;
    }

    // Joint coordinates.
    let offset = match &exp.joints.offset_rad {
        Some(o) => ck.vec(kp!("joints", "offset_rad"), o, dof)?,
        None => vec![0.0; dof],
    };
    resolved.joints.offset_rad = Some(offset.clone());

    Some((base, truth, model_warnings, offset))
}

/// The box and limits (`[limits]`), from the file's user coordinates into
/// model coordinates, the arm model's where the file is silent.
fn limits_section(
    ck: &mut Ck,
    exp: &Experiment,
    base: &Model,
    offset: &[f64],
    resolved: &mut Experiment,
) -> Option<Limits> {
    // Limits (user coordinates in the file, model coordinates here).
    let lim = &exp.limits;
    let dof = base.dof();
    let model_pos = base.position_limits();
    let pos =
        |ck: &mut Ck, name: &str, given: &Option<Vec<f64>>, upper: bool| -> Option<Vec<f64>> {
            let key = kp!("limits", name);
            match given {
                Some(v) => ck.vec(key, v, dof),
                None => {
                    let mut out = Vec::with_capacity(dof);
                    for (j, l) in model_pos.iter().enumerate() {
                        match l {
                            Some((lo, hi)) => out.push(if upper { *hi } else { *lo } + offset[j]),
                            None => {
                                ck.err(
                                    key.clone(),
                                    format!(
                                    "is needed: the arm model has no position limit for joint {}",
                                    j + 1
                                ),
                                );
                                return None;
                            }
                        }
                    }
                    Some(out)
                }
            }
        };
    let pmin = pos(ck, "position_min_rad", &lim.position_min_rad, false);
    let pmax = pos(ck, "position_max_rad", &lim.position_max_rad, true);
    let (pmin, pmax) = (pmin?, pmax?);
    if let Some(j) = (0..dof).find(|&j| pmin[j] >= pmax[j]) {
        ck.err(
            kp!("limits", "position_min_rad").index(j),
            format!(
                "= {} is not below `limits.position_max_rad[{j}]` = {} (joint {})",
                pmin[j],
                pmax[j],
                j + 1
            ),
        );
        return None;
    }
    resolved.limits.position_min_rad = Some(pmin.clone());
    resolved.limits.position_max_rad = Some(pmax.clone());
    let velocity = match &lim.velocity_rad_s {
        Some(v) => {
            let v = ck.vec(kp!("limits", "velocity_rad_s"), v, dof)?;
            Some(ck.all_positive(kp!("limits", "velocity_rad_s"), v)?)
        }
        None => {
            let v = base.velocity_limits();
            v.iter()
                .all(Option::is_some)
                .then(|| v.iter().map(|x| x.unwrap_or(0.0)).collect())
        }
    };
    resolved.limits.velocity_rad_s = velocity.clone();
    let torque: Vec<Option<f64>> = match &lim.torque_nm {
        Some(v) => {
            let v = ck.vec(kp!("limits", "torque_nm"), v, dof)?;
            ck.all_positive(kp!("limits", "torque_nm"), v)?
                .into_iter()
                .map(Some)
                .collect()
        }
        None => base.torque_limits(),
    };
    if torque.iter().all(Option::is_some) {
        resolved.limits.torque_nm = Some(torque.iter().map(|t| t.unwrap_or(0.0)).collect());
    }
    let to_model = |v: &[f64]| -> Vec<f64> { v.iter().zip(offset).map(|(x, o)| x - o).collect() };
    let q_min = to_model(&pmin);
    let q_max = to_model(&pmax);
    let bounds = match ConstraintBox::new(
        q_min.clone(),
        q_max.clone(),
        velocity.as_ref().map(|v| v.iter().map(|x| -x).collect()),
        velocity.clone(),
    ) {
        Ok(b) => b,
        Err(e) => {
            ck.lib(kp!("limits"), e);
            return None;
        }
    };
    let position_box = ConstraintBox::positions(q_min, q_max).ok()?;
    let coilc_box = if lim.coilc_stops_on_velocity {
        bounds.clone()
    } else {
        position_box.clone()
    };
    let desired_limits = match (&lim.desired_min_rad, &lim.desired_max_rad) {
        (None, None) => None,
        (Some(lo), Some(hi)) => {
            let lo = ck.vec(kp!("limits", "desired_min_rad"), lo, dof)?;
            let hi = ck.vec(kp!("limits", "desired_max_rad"), hi, dof)?;
            Some((to_model(&lo), to_model(&hi)))
        }
        (Some(_), None) | (None, Some(_)) => {
            ck.err(
                kp!("limits"),
                "gives only one of `desired_min_rad` and `desired_max_rad`; they come as a pair",
            );
            return None;
        }
    };

    Some(Limits {
        bounds,
        position_box,
        coilc_box,
        desired_limits,
        velocity,
        torque,
    })
}

/// What [`limits_section`] makes of `[limits]` (model coordinates).
struct Limits {
    bounds: ConstraintBox,
    position_box: ConstraintBox,
    coilc_box: ConstraintBox,
    desired_limits: Option<(Vec<f64>, Vec<f64>)>,
    velocity: Option<Vec<f64>>,
    torque: Vec<Option<f64>>,
}

/// The simulated arm with the run's limits and smoothed Coulomb law, and
/// the same arm without the payload.
fn simulated_arm(
    ck: &mut Ck,
    exp: &Experiment,
    base: &Model,
    truth: Model,
    torque: &[Option<f64>],
    velocity: Option<&[f64]>,
) -> Option<(Model, Model)> {
    let a = &exp.arm;
    // The simulated arm: limits, smoothed Coulomb law.
    let limits: Vec<JointLimits> = truth
        .links()
        .iter()
        .enumerate()
        .map(|(j, l)| JointLimits {
            torque: torque[j],
            velocity: velocity.map(|v| v[j]),
            ..l.limits
        })
        .collect();
    let truth = match truth.with_limits(&limits) {
        Ok(m) => m,
        Err(e) => {
            ck.lib(kp!("limits"), e);
            return None;
        }
    };
    let vs = ck.positive(kp!("arm", "coulomb", "v_s_rad_s"), a.coulomb.v_s_rad_s)?;
    let coulomb = match a.coulomb.law {
        CoulombSmoothing::Tanh => CoulombLaw::Tanh { v_s: vs },
        CoulombSmoothing::TanhSymmetric => CoulombLaw::TanhSymmetric { v_s: vs },
    };
    let truth = truth.with_coulomb_law(coulomb).ok()?;
    // The same arm without the payload (the limits are the base's: the
    // payload changes no link's limits).
    let unloaded_truth = base
        .with_limits(&limits)
        .ok()?
        .with_coulomb_law(coulomb)
        .ok()?;

    Some((truth, unloaded_truth))
}

/// The controller's model (`[estimate]`, else the arm without its
/// payload) and the same with the actuator limits a controller knows.
fn estimate_section(
    ck: &mut Ck,
    exp: &Experiment,
    base_dir: &Path,
    base: &Model,
    truth: &Model,
    inputs: &mut Vec<InputFile>,
) -> Option<(Model, Model)> {
    let dof = base.dof();
    // The estimate.
    let e = &exp.estimate;
    let est_key = kp!("estimate");
    let mut estimate = match source_model(
        ck, &est_key, &e.model, &e.urdf, &e.tip, &e.table, base_dir, inputs,
    )? {
        Some(m) => m,
        None => base.clone(),
    };
    if estimate.dof() != dof {
        ck.err(
            est_key,
            format!("has {} joints, the arm has {dof}", estimate.dof()),
        );
        return None;
    }
    if let Some(f) = e.friction {
        estimate = estimate.with_friction(f);
    }
    if let Some(a) = e.armature {
        estimate = estimate.with_armature(a);
    }
    if let Some(p) = &e.perturb {
        estimate = perturb(ck, &estimate, p)?;
    }
    // What the controller knows for the braking bound: its estimate, its
    // actuators' limits (the file's, else the arm model's datasheet values:
    // a controller knows its torque limits) and the stated uncertainty —
    // never the simulated arm's inertial parameters or payload.
    let known_limits: Vec<JointLimits> = estimate
        .links()
        .iter()
        .zip(truth.links())
        .map(|(e, t)| JointLimits {
            torque: t.limits.torque,
            velocity: t.limits.velocity,
            ..e.limits
        })
        .collect();
    let controller_model = match estimate.with_limits(&known_limits) {
        Ok(m) => m,
        Err(e) => {
            ck.lib(est_key, e);
            return None;
        }
    };
    Some((estimate, controller_model))
}

/// `μ` and `δ` (`[accuracy]`: `delta_rad` or `eps_rad = μ + δ`), rad.
fn accuracy_section(ck: &mut Ck, exp: &Experiment) -> Option<(f64, f64)> {
    // Accuracy.
    let mu = ck.positive(kp!("accuracy", "mu_rad"), exp.accuracy.mu_rad)?;
    let delta = match (exp.accuracy.delta_rad, exp.accuracy.eps_rad) {
        (Some(d), None) => ck.positive(kp!("accuracy", "delta_rad"), d)?,
        (None, Some(eps)) => {
            if !(eps.is_finite() && eps > mu) {
                ck.err(
                    kp!("accuracy", "eps_rad"),
                    format!("must be larger than `accuracy.mu_rad` = {mu}, got {eps}"),
                );
                return None;
            }
            eps - mu
        }
        _ => {
            ck.err(
                kp!("accuracy"),
                "needs exactly one of `delta_rad` (ε = μ + δ) and `eps_rad`",
            );
            return None;
        }
    };

    Some((mu, delta))
}

/// The computed-torque gains (`[feedback]`: a bandwidth and damping, or
/// `kp` and `kd`).
fn feedback_section(
    ck: &mut Ck,
    exp: &Experiment,
    dof: usize,
    resolved: &mut Experiment,
) -> Option<ComputedTorque> {
    // Feedback.
    let fb = &exp.feedback;
    let controller = match (&fb.omega_n_rad_s, &fb.kp, &fb.kd) {
        (Some(w), None, None) => {
            let w = ck.per_joint(kp!("feedback", "omega_n_rad_s"), w, dof)?;
            let w = ck.all_positive(kp!("feedback", "omega_n_rad_s"), w)?;
            let z = fb.zeta.clone().unwrap_or(PerJoint::All(1.0));
            let zv = ck.per_joint(kp!("feedback", "zeta"), &z, dof)?;
            let zv = ck.all_positive(kp!("feedback", "zeta"), zv)?;
            resolved.feedback.zeta = Some(z);
            ComputedTorque::from_bandwidth(&w, &zv).ok()?
        }
        (None, Some(p), Some(d)) if fb.zeta.is_none() => {
            let p = ck.per_joint(kp!("feedback", "kp"), p, dof)?;
            let d = ck.per_joint(kp!("feedback", "kd"), d, dof)?;
            ComputedTorque {
                kp: ck.all_non_negative(kp!("feedback", "kp"), p)?,
                kd: ck.all_non_negative(kp!("feedback", "kd"), d)?,
            }
        }
        _ => {
            ck.err(
                kp!("feedback"),
                "needs either `omega_n_rad_s` (and optionally `zeta`) or both `kp` and `kd`",
            );
            return None;
        }
    };

    Some(controller)
}

/// The simulator's settings (`[simulation]`: sub-steps, event tolerance,
/// initial-state error, disturbance) and the trial budget's range.
fn sim_section(ck: &mut Ck, exp: &Experiment, h: f64, dof: usize) -> Option<SimConfig> {
    let sim = &exp.simulation;
    // Simulation settings.
    if !(1..=MAX_SUBSTEPS).contains(&sim.substeps) {
        ck.err(
            kp!("simulation", "substeps"),
            format!("must be 1 … {MAX_SUBSTEPS}, got {}", sim.substeps),
        );
    }
    let tol = sim.event_tolerance_s;
    if !(tol.is_finite() && tol >= 1e-15 && tol < h) {
        ck.err(
            kp!("simulation", "event_tolerance_s"),
            format!("must lie in [1e-15, h = {h}) s, got {tol}"),
        );
    }
    let initial_error = match &sim.initial_error {
        None => None,
        Some(ie) => Some((
            ck.per_joint(kp!("simulation", "initial_error", "q_rad"), &ie.q_rad, dof)?,
            ck.per_joint(
                kp!("simulation", "initial_error", "qd_rad_s"),
                &ie.qd_rad_s,
                dof,
            )?,
        )),
    };
    let disturbance = match &sim.disturbance {
        None => Disturbance::None,
        Some(d) => {
            let amplitude = ck.per_joint(
                kp!("simulation", "disturbance", "amplitude_nm"),
                &d.amplitude_nm,
                dof,
            )?;
            let amplitude =
                ck.all_non_negative(kp!("simulation", "disturbance", "amplitude_nm"), amplitude)?;
            if !(d.frequency_hz.is_finite() && d.frequency_hz >= 0.0) {
                ck.err(
                    kp!("simulation", "disturbance", "frequency_hz"),
                    format!("must be finite and ≥ 0, got {}", d.frequency_hz),
                );
                return None;
            }
            Disturbance::Sinusoid {
                amplitude,
                frequency_hz: d.frequency_hz,
                seed: d.seed,
            }
        }
    };
    let sim_config = SimConfig {
        substeps: sim.substeps,
        event_tolerance: tol,
        initial_error,
        disturbance,
    };
    if !(1..=MAX_TRIALS).contains(&exp.run.trials) {
        ck.err(
            kp!("run", "trials"),
            format!("must be 1 … {MAX_TRIALS}, got {}", exp.run.trials),
        );
    }

    Some(sim_config)
}

/// The admissibility every method shares: `y_d` inside the position box,
/// desired speeds inside the velocity limits, inside the desired limits.
/// Returns whether `y_d` is strictly inside the box.
fn shared_admissibility(
    ck: &mut Ck,
    exp: &Experiment,
    reference: &Reference,
    position_box: &ConstraintBox,
    bounds: &ConstraintBox,
    desired_limits: Option<&(Vec<f64>, Vec<f64>)>,
) -> bool {
    let lim = &exp.limits;
    let inside_box = matches!(
        admissibility::position_margin(reference, position_box),
        Ok(w) if w.margin > 0.0
    );
    match admissibility::position_margin(reference, position_box) {
        Ok(w) if w.margin <= 0.0 => ck.err(
            kp!("trajectory"),
            format!(
                "leaves the position box: joint {} at t = {:.4} s is {:.4} rad outside its limit",
                w.output + 1,
                w.time,
                -w.margin
            ),
        ),
        Ok(_) => {}
        Err(e) => ck.lib(kp!("trajectory"), e),
    }
    // Desired speeds in plain units: the worst joint against its limit.
    if let Ok(Some(w)) = admissibility::velocity_margin(reference, bounds) {
        let j = w.output;
        let v = reference.qd().get(w.sample, j);
        let limit = match (bounds.qd_min(), bounds.qd_max()) {
            (Some(lo), _) if v < 0.0 => -lo[j],
            (_, Some(hi)) => hi[j],
            _ => f64::INFINITY,
        };
        let src = if lim.velocity_rad_s.is_some() {
            "`limits.velocity_rad_s`"
        } else {
            "the arm model's"
        };
        if w.margin < 0.0 {
            ck.err(
                kp!("trajectory"),
                format!(
                    "is too fast: desired speed {:.3} rad/s > limit {limit} rad/s at t = {:.3} s, joint {} ({src}); slow the trajectory down",
                    v.abs(),
                    w.time,
                    j + 1
                ),
            );
        }
    }
    if let Some((lo, hi)) = &desired_limits {
        if let Ok(b) = ConstraintBox::positions(lo.clone(), hi.clone()) {
            if let Ok(w) = admissibility::position_margin(reference, &b) {
                if w.margin < 0.0 {
                    ck.err(
                        kp!("trajectory"),
                        format!(
                            "leaves `limits.desired_min_rad`/`desired_max_rad`: joint {} at t = {:.4} s by {:.4} rad",
                            w.output + 1,
                            w.time,
                            -w.margin
                        ),
                    );
                }
            }
        }
    }

    inside_box
}

/// `resolved.toml` names every file by its copy in the results folder.
fn name_inputs(resolved: &mut Experiment, inputs: &[InputFile]) {
    for f in inputs {
        match f.key.as_str() {
            "arm.urdf" => resolved.arm.urdf = Some(f.path.clone()),
            "estimate.urdf" => resolved.estimate.urdf = Some(f.path.clone()),
            _ => {}
        }
    }
}

/// The rule a method's box refusal cites (paper eq. 11 for BEA, eq. 13
/// for COILC) and the setting that would make it admissible, from the
/// desired path's smallest distance to a position bound `margin` (rad).
fn box_refusal_text(method: Method, margin: f64, mu: f64) -> (&'static str, String) {
    match method {
        Method::Bea => (
            " (paper eq. 11: y_d stays at least ε inside every position bound)",
            format!(
                "; a BEA margin `accuracy.delta_rad` ≤ {:.4} rad would be admissible (ε ≤ {margin:.4} rad)",
                margin - mu
            ),
        ),
        _ => (
            " (paper eq. 13: y_d stays more than μ inside every position bound)",
            format!(
                "; `accuracy.mu_rad` < {margin:.4} rad would be admissible, or keep y_d further inside the box"
            ),
        ),
    }
}

/// COILC's velocity margin: where it stops on velocity limits, the desired
/// speed stays at most [`SPEED_MARGIN_FRACTION`](super::feasibility::SPEED_MARGIN_FRACTION)
/// of each limit (`experiment::feasibility`); an `Err` names joint, time,
/// speed and limit and the two ways out.
fn velocity_margin_admissible(
    coilc_box: &ConstraintBox,
    reference: &Reference,
    method: Method,
) -> std::result::Result<(), String> {
    use super::feasibility::{speed_peak, SPEED_MARGIN_FRACTION};
    if !matches!(method, Method::Coilc | Method::CoilcBraking) {
        return Ok(());
    }
    let Some(hi) = coilc_box.qd_max() else {
        return Ok(());
    };
    match speed_peak(reference, hi) {
        Some((j, t, speed, lim)) if speed.abs() > SPEED_MARGIN_FRACTION * lim => Err(format!(
            "desired speed {:.3} rad/s is {:.0} % of the limit {lim:.3} rad/s at t = {t:.3} s, \
             joint {}, more than the {:.0} % COILC admits where it stops on velocity limits (its \
             trials would stall at the limit: the velocity form of paper eq. 13's margin); slow \
             the trajectory down, or set `limits.coilc_stops_on_velocity = false` to stop on \
             positions only",
            speed.abs(),
            100.0 * speed.abs() / lim,
            j + 1,
            100.0 * SPEED_MARGIN_FRACTION
        )),
        _ => Ok(()),
    }
}

/// The workspace form of paper eq. 13 for COILC: the desired path stays
/// more than `μ·‖R‖₂` inside every constraint (an `Err` refuses the
/// method, named by constraint, time and clearance); and for BEA, whether
/// its ε-tube maps inside every constraint (then BEA's stop time is at most
/// COILC's and the paper's convergence argument carries over) — if not, a
/// warning: BEA runs, but may cross the constraint, which it does not stop
/// on (docs/workspace.md).
fn workspace_admissible(
    pw: &PlanWorkspace,
    method: Method,
    mu: f64,
    eps: f64,
    warnings: &mut Vec<String>,
    part: &str,
) -> std::result::Result<(), String> {
    match method {
        Method::Standard => Ok(()),
        Method::Bea => {
            if let Some(d) = pw.first_outside(eps) {
                warnings.push(format!(
                    "part `{part}`: BEA's tube ε = {eps:.4} rad does not provably map inside \
                     workspace constraint {}: ε·‖R‖ = {:.4} m ≥ the desired path's clearance \
                     {:.4} m at t = {:.4} s; BEA may cross it (it stops only on ε), and COILC's \
                     stop times are not bounded below by BEA's",
                    d.tag,
                    eps * d.sensitivity_m_per_rad,
                    d.min_clearance_m,
                    d.time_s
                ));
            }
            Ok(())
        }
        Method::Coilc | Method::CoilcBraking => match pw.first_outside(mu) {
            None => Ok(()),
            Some(d) => Err(format!(
                "the desired path comes within {:.4} m of workspace constraint {} at t = {:.4} s, \
                 not more than μ·‖R‖ = {:.4} m (μ = {mu} rad, ‖R‖ = {:.3} m/rad: the \
                 workspace form of paper eq. 13)",
                d.min_clearance_m,
                d.tag,
                d.time_s,
                mu * d.sensitivity_m_per_rad,
                d.sensitivity_m_per_rad
            )),
        },
    }
}

/// Resolves the `[[workspace]]` tables on the controller's model and on
/// the simulated arm and measures the desired path's clearance; every
/// problem is named by its table.
fn plan_workspace(
    ck: &mut Ck,
    specs: &[WorkspaceSpec],
    known: &Model,
    truth: &Model,
    reference: &Reference,
) -> Option<PlanWorkspace> {
    if specs.is_empty() {
        return Some(PlanWorkspace::default());
    }
    let mut constraints = Vec::new();
    for (i, w) in specs.iter().enumerate() {
        match w.to_constraint(i + 1) {
            Ok(c) => constraints.push(c),
            Err(e) => ck.lib(kp!("workspace").index(i), e),
        }
    }
    if constraints.len() != specs.len() {
        return None;
    }
    let resolve = |ck: &mut Ck, m: &Model| match Workspace::new(m, constraints.clone()) {
        Ok(w) => Some(w),
        Err(e) => {
            ck.lib(kp!("workspace"), e);
            None
        }
    };
    let rule = resolve(ck, known)?;
    let measured = resolve(ck, truth)?;
    let mut desired: Vec<DesiredClearance> = measured
        .constraints()
        .enumerate()
        .map(|(i, c)| DesiredClearance {
            tag: c.tag(),
            min_clearance_m: f64::INFINITY,
            time_s: 0.0,
            sensitivity_m_per_rad: measured.sensitivity(i),
        })
        .collect();
    let mut c = vec![0.0; measured.len()];
    let grid = reference.grid();
    let mut desired_path_m = vec![Vec::with_capacity(grid.samples()); measured.len()];
    for k in 0..grid.samples() {
        if let Err(e) = measured.clearances(reference.q().sample(k), &mut c) {
            ck.lib(kp!("workspace"), e);
            return None;
        }
        for (path, &x) in desired_path_m.iter_mut().zip(&c) {
            path.push(x);
        }
        for (d, &x) in desired.iter_mut().zip(&c) {
            if x < d.min_clearance_m || x.is_nan() {
                d.min_clearance_m = x;
                d.time_s = grid.time(k);
            }
        }
    }
    for d in &desired {
        if d.min_clearance_m.is_nan() || d.min_clearance_m <= 0.0 {
            let i = specs
                .iter()
                .position(|s| s.name == d.tag.name())
                .unwrap_or(0);
            ck.err(
                kp!("workspace").index(i),
                format!(
                    "the desired path takes {} outside its region: clearance {:.4} m at t = {:.4} s",
                    d.tag, d.min_clearance_m, d.time_s
                ),
            );
        }
    }
    Some(PlanWorkspace {
        rule,
        measured,
        desired,
        desired_path_m,
    })
}

/// A method the trajectory is not admissible for (paper eqs. 11, 13).
struct Refusal {
    part: usize,
    method: Method,
    key: KeyPath,
    message: String,
}

/// A part keeps the methods that can run: an inadmissible method is
/// dropped with a warning when another method of its part runs, and is an
/// error otherwise (a part with nothing to run). Returns what was dropped.
fn drop_or_refuse(
    ck: &mut Ck,
    warnings: &mut Vec<String>,
    parts: &[PlanPart],
    jobs: &[Job],
    refused: Vec<Refusal>,
) -> Vec<DroppedMethod> {
    let mut dropped = Vec::new();
    for r in refused {
        if jobs.iter().any(|j| j.part == r.part) {
            let part = parts[r.part].key.clone();
            warnings.push(format!(
                "{}; it is dropped from part `{part}`, the other methods run",
                r.message
            ));
            dropped.push(DroppedMethod {
                part,
                method: r.method,
                reason: r.message,
            });
        } else {
            ck.err(r.key, r.message);
        }
    }
    dropped
}

/// What a law's gains and checks depend on.
struct LawCtx<'a> {
    dof: usize,
    h: f64,
    controller: &'a ComputedTorque,
    torque: &'a [Option<f64>],
    estimate: &'a Model,
    truth: &'a Model,
    reference: &'a Reference,
    /// Plants the verdict also holds for: the `[uncertainty]` draws.
    draws: &'a [(String, Model)],
}

/// The law of `spec` (at `key`) and the diagnostic that fits it.
/// The learning signal of `law` (`signal` and its gains, absolute or
/// relative to the feedback gains); keys that do not apply are errors.
fn learning_signal(
    ck: &mut Ck,
    key: &KeyPath,
    spec: &LawSpec,
    c: &LawCtx,
) -> Option<LearningSignal> {
    let dof = c.dof;
    let gain = |ck: &mut Ck,
                abs: &Option<PerJoint>,
                rel: Option<f64>,
                name: &str,
                rel_name: &str,
                base: &[f64]|
     -> Option<Vec<f64>> {
        match (abs, rel) {
            (Some(g), None) => ck.per_joint(key.key(name), g, dof),
            (None, Some(r)) if r.is_finite() => Some(base.iter().map(|k| r * k).collect()),
            (None, Some(r)) => {
                ck.err(key.key(rel_name), format!("must be finite, got {r}"));
                None
            }
            (None, None) => {
                ck.err(
                    key.clone(),
                    format!(
                        "needs `{name}` or `{rel_name}` for the `{}` signal",
                        signal_name(spec.signal)
                    ),
                );
                None
            }
            (Some(_), Some(_)) => {
                ck.err(
                    key.clone(),
                    format!("gives both `{name}` and `{rel_name}`; keep one"),
                );
                None
            }
        }
    };
    let unused = |ck: &mut Ck, names: &[(&str, bool)]| {
        for (n, present) in names {
            if *present {
                ck.err(
                    key.key(n),
                    format!(
                        "does not apply to the `{}` signal",
                        signal_name(spec.signal)
                    ),
                );
            }
        }
    };
    let gd_gain = |ck: &mut Ck| {
        gain(
            ck,
            &spec.gd,
            spec.gd_over_kd,
            "gd",
            "gd_over_kd",
            &c.controller.kd,
        )
    };
    let signal = match spec.signal {
        SignalKind::D => {
            unused(
                ck,
                &[
                    ("gp", spec.gp.is_some()),
                    ("gp_over_kp", spec.gp_over_kp.is_some()),
                    ("ga", spec.ga.is_some()),
                ],
            );
            LearningSignal::D { gd: gd_gain(ck)? }
        }
        SignalKind::Pd => {
            unused(ck, &[("ga", spec.ga.is_some())]);
            let gp = gain(
                ck,
                &spec.gp,
                spec.gp_over_kp,
                "gp",
                "gp_over_kp",
                &c.controller.kp,
            );
            let gd = gd_gain(ck);
            LearningSignal::Pd { gp: gp?, gd: gd? }
        }
        SignalKind::Acceleration => {
            unused(
                ck,
                &[
                    ("gd", spec.gd.is_some()),
                    ("gd_over_kd", spec.gd_over_kd.is_some()),
                    ("gp", spec.gp.is_some()),
                    ("gp_over_kp", spec.gp_over_kp.is_some()),
                ],
            );
            match &spec.ga {
                Some(g) => LearningSignal::Acceleration {
                    ga: ck.per_joint(key.key("ga"), g, dof)?,
                },
                None => {
                    ck.err(key.clone(), "needs `ga` for the `acceleration` signal");
                    return None;
                }
            }
        }
    };
    Some(signal)
}

fn law(
    ck: &mut Ck,
    key: &KeyPath,
    spec: &LawSpec,
    c: &LawCtx,
) -> Option<(LearningLaw, Diagnostic)> {
    let dof = c.dof;
    let signal = learning_signal(ck, key, spec, c)?;
    let mut law = LearningLaw::new(signal);
    law.weighting = match spec.weighting {
        WeightingKind::Constant => Weighting::Constant,
        WeightingKind::Model => Weighting::ModelBased,
    };
    if spec.lead > MAX_LEAD {
        ck.err(
            key.key("lead"),
            format!("must be 0 … {MAX_LEAD} samples, got {}", spec.lead),
        );
        return None;
    }
    law.lead = spec.lead;
    if !(spec.gamma.is_finite() && (0.0..1.0).contains(&spec.gamma)) {
        ck.err(
            key.key("gamma"),
            format!("must lie in [0, 1), got {}", spec.gamma),
        );
        return None;
    }
    law.gamma = spec.gamma;
    if let Some(f) = spec.q_filter_hz {
        let nyquist = 0.5 / c.h;
        if !(f.is_finite() && f > 0.0 && f < nyquist) {
            ck.err(
                key.key("q_filter_hz"),
                format!(
                    "must lie in (0, {nyquist}) Hz (below the Nyquist frequency of h), got {f}"
                ),
            );
            return None;
        }
        law.q_filter = Some(QFilter { cutoff_hz: f });
    }
    if spec.clamp_to_torque_limits {
        if let Some(j) = c.torque.iter().position(Option::is_none) {
            ck.err(
                key.key("clamp_to_torque_limits"),
                format!("needs a torque limit on every joint; joint {} has none (set `limits.torque_nm` or `clamp_to_torque_limits = false`)", j + 1),
            );
            return None;
        }
        law.torque_limit = Some(
            c.torque
                .iter()
                .map(|t| t.unwrap_or(f64::INFINITY))
                .collect(),
        );
    }
    law.after_stop = match spec.tail {
        TailKind::Keep => AfterStop::Keep,
        TailKind::HoldCorrection => AfterStop::HoldCorrection,
        TailKind::HoldInput => AfterStop::HoldInput,
    };
    if let Err(e) = law.validate(dof) {
        ck.lib(key.clone(), e);
        return None;
    }
    let diag = match law.signal {
        LearningSignal::Acceleration { .. } => {
            acceleration_diagnostic(&law, c.estimate, c.truth, c.reference)
        }
        LearningSignal::D { .. } | LearningSignal::Pd { .. } => {
            linearised_loop_diagnostic(&law, &c.controller.kp, &c.controller.kd, c.h)
        }
    };
    match diag {
        Ok(d) => Some((law, d)),
        Err(e) => {
            ck.lib(key.clone(), e);
            None
        }
    }
}

/// The plants of the `[uncertainty]` section the verdict also holds for:
/// the simulated arm without its own payload, carrying the heaviest stated
/// payload at the far corner of its position box with every link at its
/// largest scale, and the lightest at the near corner with every link at
/// its smallest (the extremes of the stated ranges; none without an
/// uncertainty). A draw the model cannot take is left out.
fn uncertainty_draws(unloaded: &Model, u: &ModelUncertainty) -> Vec<(String, Model)> {
    let [m_lo, m_hi] = u.payload_mass_kg();
    let [p_lo, p_hi] = u.payload_position_m();
    let scales = u.link_mass_scale();
    let trivial = m_hi == 0.0 && scales.iter().all(|s| *s == [1.0, 1.0]);
    if trivial {
        return Vec::new();
    }
    let scale_of = |i: usize, hi: bool| -> f64 {
        let s = match scales.len() {
            0 => [1.0, 1.0],
            1 => scales[0],
            _ => scales.get(i).copied().unwrap_or([1.0, 1.0]),
        };
        if hi {
            s[1]
        } else {
            s[0]
        }
    };
    let draw = |mass: f64, pos: [f64; 3], hi: bool| -> Option<(String, Model)> {
        let mut b = unloaded.to_builder();
        for i in 0..unloaded.dof() {
            let f = scale_of(i, hi);
            if let Some(l) = b.link_mut(i) {
                l.mass *= f;
                for row in &mut l.inertia {
                    for v in row {
                        *v *= f;
                    }
                }
            }
        }
        let m = b.build().ok()?.with_payload(mass, pos).ok()?;
        let scaled = if scales.is_empty() {
            String::new()
        } else {
            format!(
                ", links at their {} stated scale",
                if hi { "largest" } else { "smallest" }
            )
        };
        Some((
            format!(
                "the arm with a {mass} kg payload at [{}, {}, {}] m{scaled} ([uncertainty])",
                pos[0], pos[1], pos[2]
            ),
            m,
        ))
    };
    let mut out: Vec<(String, Model)> = Vec::new();
    for d in [draw(m_hi, p_hi, true), draw(m_lo, p_lo, false)]
        .into_iter()
        .flatten()
    {
        if !out.iter().any(|(n, _)| *n == d.0) {
            out.push(d);
        }
    }
    out
}

/// `diagnostic` with the convergence verdict of `law` over `trials`
/// ([`crate::ilc::convergence`]), the worst over the plants: the simulated
/// arm and, when the experiment gives an `[uncertainty]`, its extreme draws
/// ([`uncertainty_draws`]). A verdict that cannot be computed is a
/// warning, not an error: a diagnostic never stops a run.
#[allow(clippy::too_many_arguments)]
fn with_verdict(
    diagnostic: Diagnostic,
    law: &LearningLaw,
    c: &LawCtx,
    u0: &Signal,
    sim: &SimConfig,
    trials: usize,
    warnings: &mut Vec<String>,
    part: &str,
) -> Diagnostic {
    let case = VerdictCase {
        law,
        estimate: c.estimate,
        controller: c.controller,
        reference: c.reference,
        u0,
        initial_error: sim
            .initial_error
            .as_ref()
            .map(|(q, v)| (q.as_slice(), v.as_slice())),
        trials,
    };
    let mut plants: Vec<(&str, &Model)> = vec![(SIMULATED_ARM, c.truth)];
    plants.extend(c.draws.iter().map(|(n, m)| (n.as_str(), m)));
    match worst_verdict(&case, &plants) {
        Ok(v) => diagnostic.with_verdict(v),
        Err(e) => {
            warnings.push(format!(
                "part `{part}`: the convergence verdict could not be computed: {e}"
            ));
            diagnostic
        }
    }
}

fn signal_name(s: SignalKind) -> &'static str {
    match s {
        SignalKind::D => "d",
        SignalKind::Pd => "pd",
        SignalKind::Acceleration => "acceleration",
    }
}

/// The braking-safe rule of a part ([`StopRule::braking_for`]): the
/// deceleration per joint is the file's `a_max_rad_s2`, or bounded from
/// what the controller knows — its model (the estimate with the actuators'
/// limits) and the stated `[uncertainty]` — over the box; the margin is the
/// file's (default [`crate::paper::BRAKING_MARGIN`]).
fn braking_rule(
    ck: &mut Ck,
    pk: &KeyPath,
    part: &PartSpec,
    bounds: &ConstraintBox,
    known: &Model,
    uncertainty: &ModelUncertainty,
) -> crate::error::Result<StopRule> {
    let dof = bounds.dof();
    let b = part.braking.clone().unwrap_or_default();
    let key = pk.key("braking");
    let a_max = match &b.a_max_rad_s2 {
        None => None,
        Some(a) => Some(
            ck.per_joint(key.key("a_max_rad_s2"), a, dof)
                .ok_or_else(|| Error::InvalidParameter {
                    name: format!("{key}.a_max_rad_s2"),
                    reason: "see the problem above".into(),
                })?,
        ),
    };
    let margin = b.margin_rad.unwrap_or(crate::paper::BRAKING_MARGIN);
    StopRule::braking_for(known, uncertainty, bounds, margin, a_max)
}

/// The `[uncertainty]` section as a checked [`ModelUncertainty`] (none when
/// absent); problems name the key.
fn uncertainty(
    ck: &mut Ck,
    spec: Option<&UncertaintySpec>,
    dof: usize,
) -> Option<ModelUncertainty> {
    let Some(u) = spec else {
        return Some(ModelUncertainty::none());
    };
    let key = kp!("uncertainty");
    let (mass, position) = match (u.payload_mass_kg, &u.payload_position_m) {
        (None, None) => ([0.0, 0.0], [[0.0; 3]; 2]),
        (Some(m), Some(p)) => (m, p.bounds()),
        (Some(_), None) => {
            ck.err(
                key.key("payload_position_m"),
                "is needed with `payload_mass_kg`: where the payload may sit, a point [x, y, z] or { min = [..], max = [..] } (m, last link frame)",
            );
            return None;
        }
        (None, Some(_)) => {
            ck.err(
                key.key("payload_mass_kg"),
                "is needed with `payload_position_m`: the payload's mass range [min, max] (kg)",
            );
            return None;
        }
    };
    let scales = match &u.link_mass_scale {
        None => Vec::new(),
        Some(ScaleSpan::All(r)) => vec![*r],
        Some(ScaleSpan::Each { min, max }) => {
            let lo = ck.vec(key.key("link_mass_scale").key("min"), min, dof)?;
            let hi = ck.vec(key.key("link_mass_scale").key("max"), max, dof)?;
            lo.into_iter().zip(hi).map(|(a, b)| [a, b]).collect()
        }
    };
    match ModelUncertainty::new(mass, position, scales) {
        Ok(u) => Some(u),
        Err(e) => {
            let name = match &e {
                Error::InvalidParameter { name, .. } => name.clone(),
                _ => String::new(),
            };
            let k = if name.is_empty() { key } else { key.key(&name) };
            ck.lib(k, e);
            None
        }
    }
}

/// The arm with a payload (point mass plus its own inertia).
fn payload(ck: &mut Ck, m: &Model, p: &PayloadSpec) -> Option<Model> {
    let key = kp!("arm", "payload");
    if !(p.mass_kg.is_finite() && p.mass_kg >= 0.0) {
        ck.err(
            key.key("mass_kg"),
            format!("must be a finite mass ≥ 0 kg, got {}", p.mass_kg),
        );
        return None;
    }
    if p.position_m.iter().any(|v| !v.is_finite()) {
        ck.err(key.key("position_m"), "must be finite");
        return None;
    }
    let mut out = match m.with_payload(p.mass_kg, p.position_m) {
        Ok(m) => m,
        Err(e) => {
            ck.lib(key, e);
            return None;
        }
    };
    if let Some(i) = &p.inertia_kg_m2 {
        if i.iter().flatten().any(|v| !v.is_finite()) {
            ck.err(key.key("inertia_kg_m2"), "must be finite");
            return None;
        }
        // The payload's own inertia about its centre adds to the link's
        // inertia about the combined centre (the point-mass part is
        // already shifted there by `with_payload`).
        let mut b = out.to_builder();
        let n = out.dof();
        if let Some(l) = b.link_mut(n - 1) {
            for r in 0..3 {
                for c in 0..3 {
                    l.inertia[r][c] += i[r][c];
                }
            }
        }
        out = match b.build() {
            Ok(m) => m,
            Err(e) => {
                ck.lib(key.key("inertia_kg_m2"), e);
                return None;
            }
        };
    }
    Some(out)
}

/// The estimate with its inertial parameters scaled (and randomised).
fn perturb(ck: &mut Ck, m: &Model, p: &Perturbation) -> Option<Model> {
    let key = kp!("estimate", "perturb");
    let dof = m.dof();
    let ms = ck.per_joint(key.key("mass_scale"), &p.mass_scale, dof)?;
    let cs = ck.per_joint(key.key("com_scale"), &p.com_scale, dof)?;
    let is = ck.per_joint(key.key("inertia_scale"), &p.inertia_scale, dof)?;
    let ms = ck.all_non_negative(key.key("mass_scale"), ms)?;
    let is = ck.all_non_negative(key.key("inertia_scale"), is)?;
    if !(p.random_relative.is_finite() && (0.0..1.0).contains(&p.random_relative)) {
        ck.err(
            key.key("random_relative"),
            format!("must lie in [0, 1), got {}", p.random_relative),
        );
        return None;
    }
    let mut rng = SplitMix64::new(p.seed);
    let mut b = m.to_builder();
    for j in 0..dof {
        let mut draw = || 1.0 + p.random_relative * (2.0 * rng.next_f64() - 1.0);
        let (fm, fc, fi) = (ms[j] * draw(), cs[j] * draw(), is[j] * draw());
        if let Some(l) = b.link_mut(j) {
            l.mass *= fm;
            for c in &mut l.com {
                *c *= fc;
            }
            for row in &mut l.inertia {
                for v in row {
                    *v *= fi;
                }
            }
        }
    }
    match b.build() {
        Ok(m) => Some(m.renamed(format!("{} (perturbed)", m.name()))),
        Err(e) => {
            ck.lib(key, e);
            None
        }
    }
}

/// The desired trajectory on the grid, in model coordinates.
#[allow(clippy::too_many_arguments)] // the pieces of the plan a trajectory needs
fn trajectory(
    ck: &mut Ck,
    exp: &Experiment,
    h: f64,
    offset: &[f64],
    dof: usize,
    base_dir: &Path,
    resolved: &mut Experiment,
    inputs: &mut Vec<InputFile>,
) -> Option<Reference> {
    let t = &exp.trajectory;
    let key = kp!("trajectory");
    let shift: Vec<f64> = match t.coordinates {
        TrajectoryCoordinates::User => offset.to_vec(),
        TrajectoryCoordinates::Model => vec![0.0; dof],
    };
    let waypoints = t.start_rad.is_some() || !t.segment.is_empty();
    match (waypoints, &t.csv) {
        (true, Some(_)) => {
            ck.err(
                key,
                "gives both waypoints (`start_rad`, `segment`) and `csv`; keep one",
            );
            None
        }
        (false, None) => {
            ck.err(
                key,
                "needs `start_rad` and `[[trajectory.segment]]`, or `csv`",
            );
            None
        }
        (true, None) => {
            let Some(start) = &t.start_rad else {
                ck.err(key.key("start_rad"), "is needed with `segment`");
                return None;
            };
            if t.segment.is_empty() {
                ck.err(
                    key.key("segment"),
                    "is empty; give at least one `[[trajectory.segment]]`",
                );
                return None;
            }
            let start = ck.vec(key.key("start_rad"), start, dof)?;
            let to_model =
                |v: &[f64]| -> Vec<f64> { v.iter().zip(&shift).map(|(x, o)| x - o).collect() };
            let mut times = vec![0.0];
            let mut positions = vec![to_model(&start)];
            for (i, s) in t.segment.iter().enumerate() {
                let sk = key.key("segment").index(i);
                let p = ck.vec(sk.key("to_rad"), &s.to_rad, dof);
                let d = ck.positive(sk.key("duration_s"), s.duration_s);
                let (p, d) = (p?, d?);
                times.push(times[i] + d);
                positions.push(to_model(&p));
            }
            let duration = *times.last()?;
            let grid = grid(ck, key.key("segment"), h, duration)?;
            match (Waypoints { times, positions }).sample(grid) {
                Ok(r) => Some(r),
                Err(e) => {
                    ck.lib(key, e);
                    None
                }
            }
        }
        (false, Some(path)) => {
            let full = base_dir.join(path);
            let bytes = match crate::persist::read_capped(&full, crate::persist::MAX_INPUT_BYTES) {
                Ok(b) => b,
                Err(e) => {
                    ck.err(
                        key.key("csv"),
                        format!("cannot read `{}`: {e}", full.display()),
                    );
                    return None;
                }
            };
            let digest = sha256_hex(&bytes);
            if let Some(want) = &t.csv_sha256 {
                if !want.eq_ignore_ascii_case(&digest) {
                    ck.err(
                        key.key("csv_sha256"),
                        format!("does not match `{}` (its SHA-256 is {digest}): the trajectory file changed", full.display()),
                    );
                    return None;
                }
            }
            resolved.trajectory.csv = Some(keep_input(inputs, "trajectory.csv", &full, &bytes));
            resolved.trajectory.csv_sha256 = Some(digest);
            let name = full.display().to_string();
            match read_trajectory_csv(&name, &bytes, h, dof) {
                Ok(r) => {
                    // Shift positions into model coordinates.
                    let mut q = r.q().clone();
                    for k in 0..q.samples() {
                        for (x, o) in q.sample_mut(k).iter_mut().zip(&shift) {
                            *x -= o;
                        }
                    }
                    match Reference::new(r.grid(), q, r.qd().clone(), r.qdd().clone()) {
                        Ok(r) if r.grid().intervals <= MAX_INTERVALS => Some(r),
                        Ok(r) => {
                            ck.err(
                                key.key("csv"),
                                format!(
                                    "has {} intervals of h; at most {MAX_INTERVALS}",
                                    r.grid().intervals
                                ),
                            );
                            None
                        }
                        Err(e) => {
                            ck.lib(key.key("csv"), e);
                            None
                        }
                    }
                }
                Err(msg) => {
                    ck.err(key.key("csv"), msg);
                    None
                }
            }
        }
    }
}

/// The grid of a trajectory of `duration` s with step `h`.
fn grid(ck: &mut Ck, key: KeyPath, h: f64, duration: f64) -> Option<TimeGrid> {
    let n = duration / h;
    if !(n.is_finite() && n.round() >= 1.0 && n.round() <= MAX_INTERVALS as f64) {
        ck.err(
            key,
            format!("lasts {duration} s: with h = {h} s that is {n:.0} intervals, outside 1 … {MAX_INTERVALS}"),
        );
        return None;
    }
    match TimeGrid::from_duration(h, duration) {
        Ok(g) => Some(g),
        Err(_) => {
            ck.err(
                key,
                format!(
                    "lasts {duration} s in all, which is not a whole number of h = {h} s steps"
                ),
            );
            None
        }
    }
}

/// What the feasibility checks look at.
struct Feasible<'a> {
    truth: &'a Model,
    estimate: &'a Model,
    reference: &'a Reference,
    torque: &'a [Option<f64>],
    /// `limits.torque_nm` was written (else the limits are the model's).
    torque_in_file: bool,
    kp: &'a [f64],
    mu: f64,
}

/// Torque of `y_d` on the simulated arm and the estimate against the
/// limits, desired speeds against velocity limits COILC stops on, and the
/// start pose's sag under the unmodelled load (see [`super::feasibility`]).
fn feasibility_checks(ck: &mut Ck, warnings: &mut Vec<String>, f: &Feasible) {
    use super::feasibility::{start_sag, torque_peak, TORQUE_WARNING_FRACTION};
    let limit_key = if f.torque_in_file {
        "`limits.torque_nm`"
    } else {
        "the arm model's torque limit"
    };
    if let Some(p) = torque_peak(f.truth, f.reference, f.torque) {
        let what = format!(
            "needs {:.1} N·m on joint {} at t = {:.3} s on the simulated arm (payload included), {:.0} % of {limit_key} {:.1} N·m",
            p.needed.abs(),
            p.joint + 1,
            p.time,
            100.0 * p.fraction(),
            p.allowed
        );
        if p.fraction() > 1.0 {
            ck.err(
                kp!("trajectory"),
                format!(
                    "{what}: no law can track it; slow the trajectory down or lighten the payload"
                ),
            );
        } else if p.fraction() > TORQUE_WARNING_FRACTION {
            warnings.push(format!(
                "the trajectory {what}: little torque is left for the feedback, expect saturation"
            ));
        }
    }
    if let Some(p) = torque_peak(f.estimate, f.reference, f.torque) {
        if p.fraction() > TORQUE_WARNING_FRACTION {
            warnings.push(format!(
                "the controller's model commands {:.1} N·m on joint {} at t = {:.3} s for the trajectory, {:.0} % of {limit_key} {:.1} N·m: its feedforward saturates before learning",
                p.needed.abs(),
                p.joint + 1,
                p.time,
                100.0 * p.fraction(),
                p.allowed
            ));
        }
    }
    if let Some(sag) = start_sag(f.truth, f.estimate, f.kp, f.reference.q().sample(0)) {
        if let Some((j, e)) = sag
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
        {
            if e.abs() > f.mu {
                warnings.push(format!(
                    "the feedback holds the start pose against the unmodelled load only with a sag of {:.4} rad on joint {} (more than μ = {} rad): trial 0 starts with that error, and learning must remove it",
                    e.abs(),
                    j + 1,
                    f.mu
                ));
            }
        }
    }
}
