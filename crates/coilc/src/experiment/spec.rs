//! The experiment file's schema: plain serde types, every key with its unit
//! in its name, every default in the type (not in the parser).
//!
//! A file states what differs from the defaults; `resolved.toml` (written by
//! every run) states everything. Unknown keys are errors
//! (`deny_unknown_fields`), so a misspelt key never silently falls back to
//! a default.

use std::fmt;
use std::path::PathBuf;

use serde::de::{self, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::arm::ArmTable;
use crate::ilc::Method;

/// A per-joint number: one value for every joint (`zeta = 1.0`) or one
/// per joint (`zeta = [1.0, 0.9]`).
#[derive(Debug, Clone, PartialEq)]
pub enum PerJoint {
    /// The same value on every joint.
    All(f64),
    /// One value per joint, joint 1 first.
    Each(Vec<f64>),
}

impl PerJoint {
    /// The values for `dof` joints; `None` when `Each` has another length.
    pub fn expand(&self, dof: usize) -> Option<Vec<f64>> {
        match self {
            PerJoint::All(x) => Some(vec![*x; dof]),
            PerJoint::Each(v) if v.len() == dof => Some(v.clone()),
            PerJoint::Each(_) => None,
        }
    }

    /// The values written, for finiteness checks.
    pub fn values(&self) -> &[f64] {
        match self {
            PerJoint::All(x) => std::slice::from_ref(x),
            PerJoint::Each(v) => v,
        }
    }
}

impl Serialize for PerJoint {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            PerJoint::All(x) => s.serialize_f64(*x),
            PerJoint::Each(v) => v.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for PerJoint {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = PerJoint;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number or an array of numbers (one per joint)")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<PerJoint, E> {
                Ok(PerJoint::All(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<PerJoint, E> {
                Ok(PerJoint::All(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<PerJoint, E> {
                Ok(PerJoint::All(v as f64))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<PerJoint, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = seq.next_element::<f64>()? {
                    v.push(x);
                }
                Ok(PerJoint::Each(v))
            }
        }
        d.deserialize_any(V)
    }
}

/// The whole experiment (see the crate's `experiment` module docs for a
/// file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Experiment {
    /// A short name (used in reports).
    pub name: String,
    /// One paragraph on what the experiment shows.
    #[serde(default)]
    pub description: String,
    /// The simulated arm.
    pub arm: ArmSpec,
    /// The controller's model of the arm.
    #[serde(default)]
    pub estimate: EstimateSpec,
    /// The coordinates limits and trajectory are written in.
    #[serde(default)]
    pub joints: JointsSpec,
    /// The desired trajectory `y_d`.
    pub trajectory: TrajectorySpec,
    /// Position box, velocity and torque limits, desired-trajectory limits.
    #[serde(default)]
    pub limits: LimitsSpec,
    /// `μ`, and `δ` or `ε`.
    pub accuracy: AccuracySpec,
    /// Computed-torque feedback gains.
    pub feedback: FeedbackSpec,
    /// The learning law (parts may replace it).
    pub law: LawSpec,
    /// Integration, robustness terms.
    #[serde(default)]
    pub simulation: SimulationSpec,
    /// Iteration budget and termination.
    #[serde(default)]
    pub run: RunSpec,
    /// What the results folder keeps of each trial.
    #[serde(default)]
    pub output: OutputSpec,
    /// What the controller states it does not know about the arm (ranges
    /// around `[estimate]`); the braking-safe rule's deceleration bound
    /// covers every arm in it. Absent: the estimate is taken as exact.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uncertainty: Option<UncertaintySpec>,
    /// Workspace constraints (`[[workspace]]`, docs/workspace.md): points
    /// of the arm that must stay in regions of the base frame. COILC and
    /// the braking rule stop on them; every method's summary counts the
    /// samples outside them.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub workspace: Vec<WorkspaceSpec>,
    /// The parts of the experiment; none means one part `main` with
    /// standard ILC, BEA and COILC.
    #[serde(default, rename = "part", skip_serializing_if = "Vec::is_empty")]
    pub parts: Vec<PartSpec>,
    /// A study over many scenarios (`coilc sweep`); `coilc run` ignores it
    /// and runs the base experiment.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sweep: Option<SweepSpec>,
}

/// The simulated arm: exactly one of `model`, `urdf`, `table`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmSpec {
    /// A built-in model name (`coilc model list`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    /// A URDF file, relative to the experiment file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub urdf: Option<PathBuf>,
    /// The URDF link that ends the chain (needed when the tree branches).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tip: Option<String>,
    /// A DH table written in the file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub table: Option<ArmTable>,
    /// Joint friction (viscous and Coulomb) on (default true).
    #[serde(default = "yes")]
    pub friction: bool,
    /// Motor armature on (default true).
    #[serde(default = "yes")]
    pub armature: bool,
    /// How the simulation smooths Coulomb friction.
    #[serde(default)]
    pub coulomb: CoulombSpec,
    /// A payload the controller does not know.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub payload: Option<PayloadSpec>,
}

fn yes() -> bool {
    true
}

/// Coulomb friction in the simulation. RK4 cannot integrate the published
/// discontinuity at `q̇ = 0`, so it is smoothed with `s = tanh(q̇/v_s)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoulombSpec {
    /// `tanh` (one-sided: `|G|(max(s,0)·Tc⁺ + max(−s,0)·Tc⁻)`) or
    /// `tanh_symmetric` (`|G|((Tc⁺−Tc⁻)/2·s + (Tc⁺+Tc⁻)/2·s²)`).
    #[serde(default)]
    pub law: CoulombSmoothing,
    /// Smoothing velocity `v_s`, rad/s (default 0.01: RK4 at 1 ms stays
    /// stable on the PUMA 560's joint 1 down to about 3e-3).
    #[serde(default = "default_vs")]
    pub v_s_rad_s: f64,
}

fn default_vs() -> f64 {
    0.01
}

impl Default for CoulombSpec {
    fn default() -> Self {
        Self {
            law: CoulombSmoothing::Tanh,
            v_s_rad_s: default_vs(),
        }
    }
}

/// The Coulomb smoothing law (see [`CoulombSpec`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CoulombSmoothing {
    /// One-sided `tanh` (default).
    #[default]
    Tanh,
    /// Symmetric `tanh` with an `s²` term for asymmetric levels.
    TanhSymmetric,
}

/// A rigid payload at the last link.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadSpec {
    /// Mass, kg (≥ 0).
    pub mass_kg: f64,
    /// Centre of mass in the last link frame, m.
    #[serde(default)]
    pub position_m: [f64; 3],
    /// Inertia about its own centre of mass, last-link-frame axes, kg·m²
    /// (default: a point mass).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inertia_kg_m2: Option<[[f64; 3]; 3]>,
}

/// The controller's estimate: another model, or the simulated arm
/// (without its payload) perturbed. (The model keys repeat [`ArmSpec`]'s:
/// serde's `flatten` would share them but cannot be combined with
/// `deny_unknown_fields`, and unknown keys must stay errors.)
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimateSpec {
    /// A built-in model name; with no `model`, `urdf` or `table` the
    /// estimate is the simulated arm without its payload.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    /// A URDF file, relative to the experiment file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub urdf: Option<PathBuf>,
    /// The URDF link that ends the chain (needed when the tree branches).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tip: Option<String>,
    /// A DH table written in the file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub table: Option<ArmTable>,
    /// Friction in the estimate (default: as the model comes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction: Option<bool>,
    /// Armature in the estimate (default: as the model comes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub armature: Option<bool>,
    /// Scales of the inertial parameters.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub perturb: Option<Perturbation>,
}

/// Per-link scales of the estimate's inertial parameters, optionally
/// randomised: link `i`'s mass becomes `mass[i]·(1 + r·u)`, `u` uniform
/// in `[−1, 1]` from `seed` (SplitMix64), `r = random_relative`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Perturbation {
    /// Mass scale per link (default 1).
    #[serde(default = "one")]
    pub mass_scale: PerJoint,
    /// Centre-of-mass scale per link (default 1).
    #[serde(default = "one")]
    pub com_scale: PerJoint,
    /// Inertia scale per link (default 1).
    #[serde(default = "one")]
    pub inertia_scale: PerJoint,
    /// Relative random spread on top of the scales (default 0: none).
    #[serde(default)]
    pub random_relative: f64,
    /// Seed of the random spread.
    #[serde(default)]
    pub seed: u64,
}

fn one() -> PerJoint {
    PerJoint::All(1.0)
}

/// Joint coordinates: `q_user = q_model + offset_rad`. Limits and the
/// trajectory are written in user coordinates (as a datasheet gives them).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointsSpec {
    /// Per-joint offset, rad (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset_rad: Option<Vec<f64>>,
}

/// The desired trajectory: rest-to-rest quintic segments from `start_rad`,
/// or samples from a CSV file.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrajectorySpec {
    /// The coordinates positions are written in: `user` (default, those of
    /// the limits: `q_model + joints.offset_rad`) or `model`.
    #[serde(default)]
    pub coordinates: TrajectoryCoordinates,
    /// Start pose, rad (user coordinates).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_rad: Option<Vec<f64>>,
    /// Segments, each a rest-to-rest quintic to `to_rad` in `duration_s`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub segment: Vec<SegmentSpec>,
    /// A CSV file (relative to the experiment file): `t_s`, then `q1_rad …
    /// qn_rad`, optionally `qd1_rad_s …` and `qdd1_rad_s2 …`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub csv: Option<PathBuf>,
    /// SHA-256 of the CSV file (written by `resolved.toml`; checked when
    /// present).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub csv_sha256: Option<String>,
}

/// The coordinates of a trajectory's positions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrajectoryCoordinates {
    /// `q_model + joints.offset_rad`, as the limits (default).
    #[default]
    User,
    /// The arm model's own joint coordinates.
    Model,
}

/// One quintic segment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentSpec {
    /// End pose, rad (user coordinates).
    pub to_rad: Vec<f64>,
    /// Duration, s (> 0).
    pub duration_s: f64,
}

/// The constraint box and actuator limits, in user coordinates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitsSpec {
    /// Lower position bounds `Y^min`, rad (default: the arm model's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position_min_rad: Option<Vec<f64>>,
    /// Upper position bounds `Y^max`, rad (default: the arm model's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position_max_rad: Option<Vec<f64>>,
    /// Symmetric velocity limits, rad/s (default: the arm model's, if any).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity_rad_s: Option<Vec<f64>>,
    /// Whether COILC stops on the velocity limits (default true); they are
    /// counted for every method either way.
    #[serde(default = "yes")]
    pub coilc_stops_on_velocity: bool,
    /// Symmetric actuator torque limits, N·m: the simulated torque
    /// saturates there (default: the arm model's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torque_nm: Option<Vec<f64>>,
    /// Limits the desired trajectory must keep, rad (the paper's Table 1
    /// "BEA y_d limits"; optional).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub desired_min_rad: Option<Vec<f64>>,
    /// Upper desired-trajectory limits, rad.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub desired_max_rad: Option<Vec<f64>>,
}

impl Default for LimitsSpec {
    fn default() -> Self {
        Self {
            position_min_rad: None,
            position_max_rad: None,
            velocity_rad_s: None,
            coilc_stops_on_velocity: true,
            torque_nm: None,
            desired_min_rad: None,
            desired_max_rad: None,
        }
    }
}

/// Accuracy and the BEA tube: `ε = μ + δ`; give `delta_rad` or `eps_rad`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AccuracySpec {
    /// Acceptable accuracy `μ`, rad: a full trial with `sup ‖e‖ ≤ μ` ends
    /// the learning.
    pub mu_rad: f64,
    /// BEA margin `δ`, rad.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delta_rad: Option<f64>,
    /// BEA tube radius `ε`, rad.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eps_rad: Option<f64>,
}

/// Computed-torque gains `τ = M̂(q̈_d + K_d ė + K_p e) + ĉ + ĝ`: either
/// `omega_n_rad_s` and `zeta` (`K_p = ω_n²`, `K_d = 2ζω_n`) or `kp`, `kd`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FeedbackSpec {
    /// Natural frequency, rad/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub omega_n_rad_s: Option<PerJoint>,
    /// Damping ratio (default 1 with `omega_n_rad_s`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub zeta: Option<PerJoint>,
    /// `K_p`, 1/s².
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kp: Option<PerJoint>,
    /// `K_d`, 1/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kd: Option<PerJoint>,
}

/// The learning signal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SignalKind {
    /// `Γ_d ė` (the paper's form).
    D,
    /// `Γ_p e + Γ_d ė`.
    Pd,
    /// `Γ_a (q̈_d − q̈)`.
    Acceleration,
}

/// The weighting of the learning signal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WeightingKind {
    /// `L = Γ`.
    Constant,
    /// `L = M̂(q)·Γ`: the learned term is a torque (default).
    #[default]
    Model,
}

/// The initial feedforward `u_0`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct U0Spec {
    /// A constant torque per joint, N·m (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub constant_nm: Option<PerJoint>,
}

/// The update law `u_{l+1} = (1−γ)u_l + γu_0 + L·s` (paper eqs. 2, 8, 14).
/// Gains are absolute (`gd`, `gp`, `ga`) or relative to the feedback
/// (`gd_over_kd`: `Γ_d = r·K_d`, `gp_over_kp`: `Γ_p = r·K_p`), so that a
/// change of the feedback gains keeps the law's place in the convergence
/// map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LawSpec {
    /// `d`, `pd` or `acceleration`.
    pub signal: SignalKind,
    /// `Γ_d`, 1/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gd: Option<PerJoint>,
    /// `Γ_d / K_d`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gd_over_kd: Option<f64>,
    /// `Γ_p`, 1/s².
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gp: Option<PerJoint>,
    /// `Γ_p / K_p`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gp_over_kp: Option<f64>,
    /// `Γ_a` (dimensionless).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ga: Option<PerJoint>,
    /// `constant` or `model` (default).
    #[serde(default)]
    pub weighting: WeightingKind,
    /// Samples of lead: the signal at `k + lead` drives `u[k]` (default 1).
    #[serde(default = "default_lead")]
    pub lead: usize,
    /// Forgetting factor `γ ∈ [0, 1)` (default 0).
    #[serde(default)]
    pub gamma: f64,
    /// The initial feedforward (default zero).
    #[serde(default)]
    pub u0: U0Spec,
    /// Zero-phase low-pass cutoff of the Q-filter, Hz (default none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub q_filter_hz: Option<f64>,
    /// Clamp the learned input at the torque limits (default true).
    #[serde(default = "yes")]
    pub clamp_to_torque_limits: bool,
    /// What the updated input is past a stopped trial's last learned
    /// sample (default `keep`, the paper's rule).
    #[serde(default, skip_serializing_if = "TailKind::is_keep")]
    pub tail: TailKind,
}

/// What the learned input does past the stop of a trial (`law.tail`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TailKind {
    /// Keep the previous trial's input there (paper eqs. 8, 14).
    #[default]
    Keep,
    /// Add the last learned correction `u*` (the one at the stop) to every
    /// later sample too.
    HoldCorrection,
    /// Continue the updated input's value at the last learned sample to
    /// `T`.
    HoldInput,
}

impl TailKind {
    /// `true` for the default, [`TailKind::Keep`].
    pub fn is_keep(&self) -> bool {
        *self == TailKind::Keep
    }
}

fn default_lead() -> usize {
    1
}

/// Initial-state error: `x_l(0) − x_d(0)`, the same every trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialErrorSpec {
    /// Position offsets, rad.
    pub q_rad: PerJoint,
    /// Velocity offsets, rad/s (default 0).
    #[serde(default = "zero")]
    pub qd_rad_s: PerJoint,
}

fn zero() -> PerJoint {
    PerJoint::All(0.0)
}

/// A bounded trial-varying torque disturbance
/// `A_j sin(2π f t + φ_{l,j})`, phases drawn per trial from `seed`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DisturbanceSpec {
    /// Amplitude per joint, N·m.
    pub amplitude_nm: PerJoint,
    /// Frequency, Hz.
    pub frequency_hz: f64,
    /// Seed of the phases.
    #[serde(default)]
    pub seed: u64,
}

/// Integration settings and robustness terms.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationSpec {
    /// Sample step `h`, s (default 1e-3).
    #[serde(default = "default_h")]
    pub h_s: f64,
    /// RK4 sub-steps per sample (default 1).
    #[serde(default = "default_substeps")]
    pub substeps: usize,
    /// Stop-time bisection tolerance, s (default 1e-10).
    #[serde(default = "default_tol")]
    pub event_tolerance_s: f64,
    /// Initial-state error (default none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_error: Option<InitialErrorSpec>,
    /// Disturbance (default none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub disturbance: Option<DisturbanceSpec>,
}

fn default_h() -> f64 {
    1e-3
}
fn default_substeps() -> usize {
    1
}
fn default_tol() -> f64 {
    1e-10
}

impl Default for SimulationSpec {
    fn default() -> Self {
        Self {
            h_s: default_h(),
            substeps: default_substeps(),
            event_tolerance_s: default_tol(),
            initial_error: None,
            disturbance: None,
        }
    }
}

/// What a results folder keeps (`[output]`): which trials get a
/// per-sample file, and in which format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Which trials get a per-sample file (default `selected`).
    #[serde(default)]
    pub trials: KeptTrials,
    /// The per-sample files' format (default `csv`).
    #[serde(default)]
    pub format: SampleFormat,
}

/// Which trials a results folder keeps sample by sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KeptTrials {
    /// None (the per-trial numbers, the learned input and the figures are
    /// still written).
    None,
    /// The last and the first accurate trial of every run; in the main
    /// comparison also trials 0, 1, 2, 5 and 10, which the trajectory
    /// figures draw (default).
    #[default]
    Selected,
    /// Every trial (held in memory until the run ends: about
    /// `8 · 6 · dof · (N + 2)` bytes a trial).
    All,
}

/// The format of a per-sample file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SampleFormat {
    /// `trial_LLL.csv`: a header row, then one row a sample, numbers in
    /// shortest round-trip form (default).
    #[default]
    Csv,
    /// `trial_LLL.npy` and `learned_input.npy`: little-endian float64
    /// NumPy arrays, one row a sample, the CSV's columns in the CSV's order
    /// (named in `trial_columns.txt` and `learned_input_columns.txt` beside
    /// them); exact, and 40 % of the CSV's size.
    Npy,
}

/// Iteration budget and termination.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSpec {
    /// Trials per method (default 50, the paper's budget).
    #[serde(default = "default_trials")]
    pub trials: usize,
    /// End each run at its first accurate trial (default false: spend the
    /// budget, as the paper did).
    #[serde(default)]
    pub stop_when_accurate: bool,
}

fn default_trials() -> usize {
    50
}

impl Default for RunSpec {
    fn default() -> Self {
        Self {
            trials: default_trials(),
            stop_when_accurate: false,
        }
    }
}

/// Extra settings of the braking-safe COILC rule.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BrakingSpec {
    /// Distance kept from every bound besides the braking distance, rad
    /// (default 0.01, `coilc::paper::BRAKING_MARGIN`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub margin_rad: Option<f64>,
    /// Deceleration per joint, rad/s² (default: derived from the torque
    /// limits and the model).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a_max_rad_s2: Option<PerJoint>,
}

/// The `[uncertainty]` section: ranges around the controller's model
/// (`[estimate]`), in the units and under the names of the arm keys they
/// range over (`arm.payload.mass_kg`, `arm.payload.position_m`,
/// `estimate.perturb.mass_scale`), so that the same ranges can later drive
/// sweep draws. A range is `[min, max]`; a per-element range is
/// `{ min = [..], max = [..] }`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UncertaintySpec {
    /// Payload mass range `[min, max]`, kg (`0 ≤ min ≤ max`; needs
    /// `payload_position_m`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub payload_mass_kg: Option<[f64; 2]>,
    /// Where the payload's centre may be, last link frame, m: a point
    /// `[x, y, z]` or a box `{ min = [x, y, z], max = [x, y, z] }`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub payload_position_m: Option<Span<3>>,
    /// Per-link scale of the estimate's inertial parameters (mass, first
    /// moment and inertia together): `[min, max]` for every link, or
    /// `{ min = [..], max = [..] }` with one entry per link (default 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link_mass_scale: Option<ScaleSpan>,
}

/// One `[[workspace]]` table: a point fixed to a frame of the arm and the
/// region of the base frame it must stay in — either `halfspace` (every
/// `normal·p ≤ offset_m` holds) or `box_min_m`/`box_max_m` with `keep`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorkspaceSpec {
    /// Names the constraint in stop reasons (`workspace:NAME@FRAME`).
    pub name: String,
    /// `tip` (the tool frame), a link name, a named URDF frame, or `linkN`
    /// (1-based).
    pub frame: String,
    /// The point's offset in that frame, m (default the frame's origin).
    #[serde(default)]
    pub point_m: [f64; 3],
    /// Half-spaces `normal·p ≤ offset_m` (base frame, m), all of which must
    /// hold.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub halfspace: Vec<HalfspaceSpec>,
    /// A box's lower corner, base frame, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub box_min_m: Option<[f64; 3]>,
    /// A box's upper corner, base frame, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub box_max_m: Option<[f64; 3]>,
    /// `inside` (a work cell) or `outside` (a keep-out box); only with a
    /// box, where it is required.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub keep: Option<KeepSpec>,
}

/// One half-space `normal·p ≤ offset_m` of a `[[workspace]]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HalfspaceSpec {
    /// Outward normal (any non-zero length), base frame.
    pub normal: [f64; 3],
    /// Offset, m (the plane is `normal·p = offset_m`).
    pub offset_m: f64,
}

/// Which side of a workspace box is allowed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KeepSpec {
    /// Stay inside the box.
    Inside,
    /// Stay outside the box.
    Outside,
}

impl WorkspaceSpec {
    /// The library constraint this table describes; the error names the
    /// table (1-based `index`) and the key.
    pub fn to_constraint(&self, index: usize) -> crate::Result<crate::ilc::WorkspaceConstraint> {
        use crate::ilc::{Halfspace, Keep, Region, WorkspaceConstraint};
        let bad = |key: &str, reason: String| crate::Error::InvalidParameter {
            name: if key.is_empty() {
                format!("workspace[{index}]")
            } else {
                format!("workspace[{index}] ('{}').{key}", self.name)
            },
            reason,
        };
        let region = match (
            &self.halfspace[..],
            self.box_min_m,
            self.box_max_m,
            self.keep,
        ) {
            ([], Some(min), Some(max), Some(keep)) => Region::Box {
                min,
                max,
                keep: match keep {
                    KeepSpec::Inside => Keep::Inside,
                    KeepSpec::Outside => Keep::Outside,
                },
            },
            ([], Some(_), Some(_), None) => {
                return Err(bad(
                    "keep",
                    "a box needs keep = \"inside\" or \"outside\"".into(),
                ))
            }
            ([], None, None, _) => {
                return Err(bad(
                    "halfspace",
                    "give halfspace = [{ normal, offset_m }, …] or box_min_m/box_max_m".into(),
                ))
            }
            ([], _, _, _) => {
                return Err(bad(
                    "box_min_m",
                    "a box needs both box_min_m and box_max_m".into(),
                ))
            }
            (hs, None, None, None) => Region::Halfspaces(
                hs.iter()
                    .enumerate()
                    .map(|(i, h)| {
                        Halfspace::new(h.normal, h.offset_m)
                            .map_err(|e| bad(&format!("halfspace[{}]", i + 1), e.to_string()))
                    })
                    .collect::<crate::Result<_>>()?,
            ),
            _ => {
                return Err(bad(
                    "halfspace",
                    "give either half-spaces or a box, not both".into(),
                ))
            }
        };
        WorkspaceConstraint::new(&self.name, &self.frame, self.point_m, region)
            .map_err(|e| bad("", e.to_string()))
    }
}

/// A point of `N` numbers (`[x, y, z]`) or a box of them
/// (`{ min = [..], max = [..] }`).
#[derive(Debug, Clone, PartialEq)]
pub enum Span<const N: usize> {
    /// One known value.
    Point([f64; N]),
    /// Anywhere with `min[i] ≤ v[i] ≤ max[i]`.
    Range {
        /// Lower corner.
        min: [f64; N],
        /// Upper corner.
        max: [f64; N],
    },
}

impl<const N: usize> Span<N> {
    /// `[min, max]` (a point is its own min and max).
    pub fn bounds(&self) -> [[f64; N]; 2] {
        match self {
            Span::Point(p) => [*p, *p],
            Span::Range { min, max } => [*min, *max],
        }
    }
}

/// A scale range for every link (`[min, max]`) or per link
/// (`{ min = [..], max = [..] }`, one entry per link).
#[derive(Debug, Clone, PartialEq)]
pub enum ScaleSpan {
    /// The same range on every link.
    All([f64; 2]),
    /// One range per link, link 1 first.
    Each {
        /// Lower scales.
        min: Vec<f64>,
        /// Upper scales.
        max: Vec<f64>,
    },
}

/// The `{ min = .., max = .. }` form of a span (unknown keys refused).
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct MinMax<T> {
    min: T,
    max: T,
}

impl<const N: usize> Serialize for Span<N> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Span::Point(p) => p.as_slice().serialize(s),
            Span::Range { min, max } => MinMax {
                min: min.as_slice(),
                max: max.as_slice(),
            }
            .serialize(s),
        }
    }
}

fn array_of<const N: usize, E: de::Error>(v: Vec<f64>) -> Result<[f64; N], E> {
    let k = v.len();
    v.try_into()
        .map_err(|_| E::custom(format!("expected {N} numbers, got {k}")))
}

impl<'de, const N: usize> Deserialize<'de> for Span<N> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<const N: usize>;
        impl<'de, const N: usize> Visitor<'de> for V<N> {
            type Value = Span<N>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                write!(
                    f,
                    "{N} numbers, or a table {{ min = [{N} numbers], max = [{N} numbers] }}"
                )
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Span<N>, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = seq.next_element::<f64>()? {
                    v.push(x);
                }
                Ok(Span::Point(array_of(v)?))
            }
            fn visit_map<A: de::MapAccess<'de>>(self, map: A) -> Result<Span<N>, A::Error> {
                let m: MinMax<Vec<f64>> =
                    Deserialize::deserialize(de::value::MapAccessDeserializer::new(map))?;
                Ok(Span::Range {
                    min: array_of(m.min)?,
                    max: array_of(m.max)?,
                })
            }
        }
        d.deserialize_any(V::<N>)
    }
}

impl Serialize for ScaleSpan {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            ScaleSpan::All(r) => r.serialize(s),
            ScaleSpan::Each { min, max } => MinMax { min, max }.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for ScaleSpan {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = ScaleSpan;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str(
                    "[min, max] for every link, or a table { min = [one per link], max = [one per link] }",
                )
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<ScaleSpan, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = seq.next_element::<f64>()? {
                    v.push(x);
                }
                Ok(ScaleSpan::All(array_of(v)?))
            }
            fn visit_map<A: de::MapAccess<'de>>(self, map: A) -> Result<ScaleSpan, A::Error> {
                let m: MinMax<Vec<f64>> =
                    Deserialize::deserialize(de::value::MapAccessDeserializer::new(map))?;
                Ok(ScaleSpan::Each {
                    min: m.min,
                    max: m.max,
                })
            }
        }
        d.deserialize_any(V)
    }
}

/// One part of an experiment: which methods run, with which law.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PartSpec {
    /// Key in `summary.json` and folder name (`main` is the comparison:
    /// top-level `methods`, folders `DIR/METHOD`).
    pub key: String,
    /// Heading in reports.
    #[serde(default)]
    pub title: String,
    /// The methods (`standard`, `bea`, `coilc`, `coilc_braking`).
    pub methods: Vec<MethodName>,
    /// The law of this part (default: the experiment's `law`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub law: Option<LawSpec>,
    /// A study over BEA margins: one run per `δ` and method, rad.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delta_rad: Option<Vec<f64>>,
    /// Trials per method (default: `run.trials`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trials: Option<usize>,
    /// End at the first accurate trial (default: `run.stop_when_accurate`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stop_when_accurate: Option<bool>,
    /// Settings of `coilc_braking`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub braking: Option<BrakingSpec>,
}

/// A method as written in a file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MethodName(pub Method);

impl Serialize for MethodName {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.0.as_str())
    }
}

impl<'de> Deserialize<'de> for MethodName {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse::<Method>().map(MethodName).map_err(|_| {
            de::Error::custom(format!(
                "unknown method `{s}`, expected one of standard, bea, coilc, coilc_braking"
            ))
        })
    }
}

/// A study: scenarios that are the base experiment with some keys changed,
/// exactly as `--set KEY=VALUE` would change them (so each scenario meets
/// every check a file meets).
///
/// The scenarios are the Cartesian product of the `grid` axes (first axis
/// slowest), each repeated `draws` times with the `random` keys drawn
/// afresh. Scenario `i`'s random numbers come from
/// `SplitMix64(seed ⊕ SplitMix64(i))` alone, so a scenario's result never
/// depends on the threads or shards that ran it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// Seed of every random draw (default 0).
    #[serde(default)]
    pub seed: u64,
    /// Monte Carlo draws per grid point (default 1; needs `random` when
    /// above 1).
    #[serde(default = "one_draw")]
    pub draws: usize,
    /// Grid axes: `{ key = "accuracy.delta_rad", values = [0.01, 0.02] }`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub grid: Vec<GridAxis>,
    /// Randomly drawn keys.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub random: Vec<RandomKey>,
    /// A scenario whose draw the plan's checks refuse (a desired trajectory
    /// outside the BEA / COILC admissible region, say) is drawn again, at
    /// most this many times (default 100); the redraws are counted in the
    /// `redraws` column.
    #[serde(default = "default_redraws")]
    pub max_redraws: usize,
    /// The stall detector.
    #[serde(default)]
    pub stall: StallSpec,
    /// Scenarios whose last trial of every method is written sample by
    /// sample (`.npy` and CSV; default the first).
    #[serde(default = "first_scenario")]
    pub keep_scenarios: Vec<usize>,
}

fn one_draw() -> usize {
    1
}
fn default_redraws() -> usize {
    100
}
fn first_scenario() -> Vec<usize> {
    vec![0]
}

/// One grid axis: a key path and its values (numbers, or any TOML values).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridAxis {
    /// The key path, as for `--set` (`arm.payload.position_m[2]`).
    pub key: String,
    /// The values, in order.
    pub values: Vec<toml::Value>,
}

/// A named distribution.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Distribution {
    /// Uniform on `[min, max]`.
    Uniform,
    /// Normal with `mean` and `std_dev`, redrawn outside `[min, max]`
    /// when given (a truncated normal).
    Normal,
    /// `exp(U(ln min, ln max))`, `0 < min < max`.
    LogUniform,
    /// One of `values`, each equally likely.
    Choice,
}

/// A key drawn at random per scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomKey {
    /// The key path, as for `--set`.
    pub key: String,
    /// The distribution.
    pub distribution: Distribution,
    /// Lower bound (`uniform`, `log_uniform`; optional truncation of `normal`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min: Option<f64>,
    /// Upper bound.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max: Option<f64>,
    /// Mean of `normal`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean: Option<f64>,
    /// Standard deviation of `normal`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub std_dev: Option<f64>,
    /// The values of `choice`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub values: Option<Vec<toml::Value>>,
}

/// When a COILC run counts as stalled: its stop time advanced by less than
/// `min_advance_s` in total over `trials` consecutive stopped trials. (BEA
/// stops at its error tube by design; only the output-constraint rules,
/// whose stop is the box, are flagged.)
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StallSpec {
    /// Smallest advance of the stop time over the window, s (default 0.05).
    #[serde(default = "default_stall_step")]
    pub min_advance_s: f64,
    /// Window, trials (default 5).
    #[serde(default = "default_stall_trials")]
    pub trials: usize,
}

fn default_stall_step() -> f64 {
    0.05
}
fn default_stall_trials() -> usize {
    5
}

impl Default for StallSpec {
    fn default() -> Self {
        Self {
            min_advance_s: default_stall_step(),
            trials: default_stall_trials(),
        }
    }
}
