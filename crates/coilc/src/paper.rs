//! The paper's PUMA 560 experiment (Yovchev 2020 §4; the shipped `experiments/paper.toml` describes the same), as data.
//!
//! [`PaperExperiment::default`] is `coilc run`'s built-in default: the
//! consensus PUMA 560 (armature, friction, and a payload the controller does
//! not know) as the simulated robot, the Armstrong–Khatib–Burdick set in the
//! same joint coordinates as the controller's estimate, Table 1's
//! constraints, `μ = 0.065`, `δ = 0.035`, `ε = 0.10` rad, 50 trials. Every
//! choice is a public field, so a study can change one and rerun.

use std::f64::consts::{FRAC_PI_2, PI};

use crate::error::Result;
use crate::ilc::{
    ConstraintBox, LearningLaw, LearningSignal, Method, ModelUncertainty, StopRule, Weighting,
};
use crate::model::{CoulombLaw, JointLimits, Model};
use crate::models;
use crate::signal::{Reference, Signal, TimeGrid};
use crate::sim::{ComputedTorque, IlcSettings, SimConfig, Simulator};
use crate::trajectory::Waypoints;

/// Offsets from the consensus model's joint coordinates `q` to the
/// coordinates Table 1 is written in: `q_table = q + TABLE_OFFSET`
/// (one reading of the paper's undefined coordinates; it puts Table 1 inside the published joint ranges).
pub const TABLE_OFFSET: [f64; 6] = [0.0, 0.0, PI, FRAC_PI_2, FRAC_PI_2, 0.0];

/// Table 1 of the paper, in its own (table) coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct Table1 {
    /// Torque limits, N·m (symmetric).
    pub torque: [f64; 6],
    /// Velocity limits, rad/s (symmetric).
    pub velocity: [f64; 6],
    /// Link (position) limits, rad: min.
    pub position_min: [f64; 6],
    /// Link (position) limits, rad: max.
    pub position_max: [f64; 6],
    /// The limits BEA's desired trajectory must keep (hyper-tube), rad: min.
    pub bea_min: [f64; 6],
    /// BEA's desired-trajectory limits, rad: max.
    pub bea_max: [f64; 6],
}

impl Default for Table1 {
    fn default() -> Self {
        Self {
            torque: [100.0, 180.0, 90.0, 25.0, 25.0, 25.0],
            velocity: [1.0, 1.0, 1.5, 2.0, 2.0, 2.0],
            position_min: [-PI, 1.75, 0.0, 1.5, 0.0, -PI],
            position_max: [PI, 2.99, PI, 3.2, PI, PI],
            bea_min: [-3.04, 1.85, 0.10, 1.6, 0.1, -3.04],
            bea_max: [3.04, 2.89, 3.04, 3.1, 3.04, 3.04],
        }
    }
}

impl Table1 {
    /// Position box in the consensus model's coordinates (`q = q_table −
    /// TABLE_OFFSET`).
    pub fn position_box(&self) -> Result<ConstraintBox> {
        ConstraintBox::positions(
            (0..6)
                .map(|j| self.position_min[j] - TABLE_OFFSET[j])
                .collect(),
            (0..6)
                .map(|j| self.position_max[j] - TABLE_OFFSET[j])
                .collect(),
        )
    }

    /// Position box plus Table 1's velocity limits as bounds.
    pub fn full_box(&self) -> Result<ConstraintBox> {
        let p = self.position_box()?;
        ConstraintBox::new(
            p.q_min().to_vec(),
            p.q_max().to_vec(),
            Some(self.velocity.iter().map(|v| -v).collect()),
            Some(self.velocity.to_vec()),
        )
    }

    /// BEA's desired-trajectory limits in model coordinates, `(min, max)`.
    pub fn bea_limits(&self) -> (Vec<f64>, Vec<f64>) {
        (
            (0..6).map(|j| self.bea_min[j] - TABLE_OFFSET[j]).collect(),
            (0..6).map(|j| self.bea_max[j] - TABLE_OFFSET[j]).collect(),
        )
    }
}

/// Every setting of the paper experiment. See the field docs for why each
/// default is what it is.
///
/// How the defaults make the experiment exercise the constraints:
/// the trajectory swings an unknown 2.5 kg payload on a 0.2 m tool from
/// "tool pointing down" (no payload torque on the wrist) to "tool
/// horizontal" with the wrist pitch (joint 5) 0.121 rad below its upper
/// link limit and joint 2 0.105 rad below its own. The payload's gravity
/// then pulls joint 5 *outward* with ≈4.9 N·m against ≈0.7 N·m of Coulomb
/// friction and a closed-loop stiffness of only `M̂₅₅·ω_n² ≈ 18 N·m/rad`, so
/// in trial 0 the wrist overshoots its desired angle by ≈0.25 rad: standard
/// ILC leaves the box by ≈0.13 rad, COILC's first trials stop at
/// `position_max:5`, BEA's (whose `ε` counts all six joints) earlier still.
/// Joint 2 cannot play that role with realistic settings: at `ω_n = 10`
/// its stiffness is `M̂₂₂·ω_n² ≈ 760 N·m/rad`, and the outward push of the
/// payload (≈16 N·m) barely exceeds its Coulomb friction (13.6 N·m), so
/// its errors at the turning point point into the box.
#[derive(Debug, Clone, PartialEq)]
pub struct PaperExperiment {
    /// Sample step `h`, s (1 ms).
    pub h: f64,
    /// The desired trajectory, in the consensus model's coordinates; see
    /// `default_waypoints` (3.2 s, rest to rest).
    pub waypoints: Waypoints,
    /// Table 1.
    pub table: Table1,
    /// Acceptable accuracy `μ`, rad (paper: 0.065).
    pub mu: f64,
    /// BEA margin `δ`, rad (`ε = μ + δ`; paper: 0.035).
    pub delta: f64,
    /// Iteration budget (paper: 50).
    pub trials: usize,
    /// Payload at the flange that the controller's model does not know, kg.
    /// Default 2.5 kg, the PUMA 560's rated payload: the unmodelled load is
    /// the error source that points *out of* the box (its gravity drags the
    /// wrist past its desired angle), where friction and lag only ever
    /// point into it. The qualitative result holds from 2.0 to 3.0 kg.
    pub payload_kg: f64,
    /// Where the payload sits in the last DH link frame, m. Default
    /// `[0, 0, 0.2]`: 0.2 m along the approach axis, a realistic tool
    /// length, which is the lever of the payload about the wrist pitch axis
    /// (≈4.9 N·m at 2.5 kg with the tool horizontal).
    pub payload_offset: [f64; 3],
    /// What the controller states it does not know about the arm, the
    /// braking-safe rule's deceleration bound covers every arm in it
    /// ([`crate::ilc::deceleration_bound`]). Default
    /// [`paper_uncertainty`]: a payload of 0 to 3 kg (the rated 2.5 kg and
    /// a fifth more) anywhere in a box of the last link frame around the
    /// approach axis; the estimate's links as they are.
    pub uncertainty: ModelUncertainty,
    /// Smoothing velocity of the simulated Coulomb friction, rad/s (0.01:
    /// stable with RK4 at 1 ms down to about 3e-3 on joint 1).
    pub coulomb_vs: f64,
    /// Closed-loop natural frequency per joint, rad/s. Default 10 on every
    /// joint: weak enough that the unknown payload
    /// gives the wrist a 0.25 rad error for learning to remove, and no
    /// joint needs a special, softer tuning to make the experiment work
    /// (the result holds for 9 and 11).
    pub omega_n: [f64; 6],
    /// Closed-loop damping ratio per joint (1: critically damped, so
    /// feedback alone never overshoots).
    pub zeta: [f64; 6],
    /// The learning law of the main comparison. Default: D-type (the
    /// paper's literal form) with model weighting, `L = M̂(q)·Γ_d`,
    /// `Γ_d = 1.5·K_d`, lead 1, clamped to Table 1's torque limits. With
    /// `Γ_d < 2K_d` every frequency contracts (docs/discrete-time.md, Convergence diagnostics), so standard ILC
    /// converges without transient growth, at a pace that leaves the stop
    /// rules something to show: in the default run standard ILC is
    /// accurate at trial 9, COILC at 12, BEA at 23. A PD law with
    /// `Γ_p = K_p`, `Γ_d = K_d` learns the payload's quasi-static sag in one
    /// or two trials (standard ILC accurate at trial 2), so the comparison
    /// then measures little but how many ε-stops BEA's early trials take
    /// (BEA 22 against COILC 8); `Γ_d = K_d` is slower (34 against 19),
    /// `1.9·K_d` sits at the monotonicity edge (19 against 10). 1.5 is the
    /// middle of the monotone range and a fixed fifth of the aggressive
    /// gain.
    pub law: LearningLaw,
    /// The aggressive law of the transient-growth part (paper Fig. 1):
    /// the main law with five times the gain, `Γ_d = 7.5·K_d` — above
    /// `2K_d`, so not monotone, but `Γ_d·h = 0.15 < 2`, so asymptotically
    /// convergent in discrete time with lead 1 (docs/discrete-time.md). Standard ILC's
    /// error grows ≈5× within five trials and leaves the box by up to
    /// ≈1.3 rad; BEA and COILC stay inside (and do not converge within 50
    /// trials: their trials end ever earlier).
    pub aggressive_law: LearningLaw,
    /// Simulator settings (sub-steps, event tolerance, robustness terms).
    pub sim: SimConfig,
}

/// Distance the braking-safe rule ([`Method::CoilcBraking`]) keeps from
/// every bound beyond the braking distance, rad: 10 mrad covers a real
/// controller's reaction delay of one 1 ms sample at up to 5 rad/s (Table
/// 1's fastest joints), and the braking controller's deviation under this
/// experiment's model error (braked on the estimate, which lacks the
/// payload, the wrist comes up to ≈ 6 mrad closer to its bound than the
/// braking distance; example `braking_vs_coilc`).
pub const BRAKING_MARGIN: f64 = 0.01;

/// The paper experiment's stated uncertainty (the `[uncertainty]` of
/// `experiments/paper.toml`): payload mass 0–3 kg (the rated 2.5 kg and a
/// fifth more; at 0–6 kg the bound leaves joint 2 only 0.42 rad/s², whose
/// braking distance at its desired speed exceeds its 0.105 rad clearance,
/// so no trial reaches T), its centre in
/// `[−0.01, 0.01] × [−0.01, 0.01] × [0, 0.2]` m of the last DH link frame
/// (a tool up to 0.2 m long on the approach axis, a little off it); link
/// scales 1. (At 6 kg on a 0.25 m tool the wrist's 25 N·m no longer cover
/// the payload's weight over the whole box: the bound refuses it.)
pub fn paper_uncertainty() -> ModelUncertainty {
    ModelUncertainty::payload(PAPER_PAYLOAD_KG, PAPER_PAYLOAD_POSITION_M)
        .expect("the paper's uncertainty is valid")
}

/// Payload mass range of [`paper_uncertainty`], kg.
pub const PAPER_PAYLOAD_KG: [f64; 2] = [0.0, 3.0];

/// Payload position box of [`paper_uncertainty`] (`[min, max]`, last DH
/// link frame), m.
pub const PAPER_PAYLOAD_POSITION_M: [[f64; 3]; 2] = [[-0.01, -0.01, 0.0], [0.01, 0.01, 0.2]];

/// The main law's D-type gain as a multiple of `K_d` (see
/// [`PaperExperiment::law`]).
pub const MAIN_GAIN_RATIO: f64 = 1.5;

/// The aggressive law's D-type gain as a multiple of `K_d` (see
/// [`PaperExperiment::aggressive_law`]).
pub const AGGRESSIVE_GAIN_RATIO: f64 = 7.5;

/// The paper experiment's D-type law `L = M̂(q)·(ratio·K_d)`, lead 1,
/// clamped at Table 1's torque limits.
fn d_law(kd: &[f64], ratio: f64) -> LearningLaw {
    let mut law = LearningLaw::new(LearningSignal::D {
        gd: kd.iter().map(|k| ratio * k).collect(),
    });
    law.weighting = Weighting::ModelBased;
    law.torque_limit = Some(Table1::default().torque.to_vec());
    law
}

impl Default for PaperExperiment {
    fn default() -> Self {
        let omega_n = [10.0; 6];
        let zeta = [1.0; 6];
        let kd: Vec<f64> = omega_n.iter().zip(zeta).map(|(w, z)| 2.0 * z * w).collect();
        let law = d_law(&kd, MAIN_GAIN_RATIO);
        let aggressive_law = d_law(&kd, AGGRESSIVE_GAIN_RATIO);
        Self {
            h: 1e-3,
            waypoints: default_waypoints(),
            table: Table1::default(),
            mu: 0.065,
            delta: 0.035,
            trials: 50,
            payload_kg: 2.5,
            payload_offset: [0.0, 0.0, 0.2],
            uncertainty: paper_uncertainty(),
            coulomb_vs: 0.01,
            omega_n,
            zeta,
            law,
            aggressive_law,
            sim: SimConfig::default(),
        }
    }
}

/// The default desired trajectory (consensus-model coordinates, rad; three
/// rest-to-rest quintic segments, 3.2 s):
///
/// - 0 → 1.35 s: the arm lifts (joint 2 2.40 → 2.885, 0.105 rad below its
///   2.99 link limit and inside the BEA `y_d` limit 2.89) while the wrist
///   pitches up (joint 5 0.6 → 1.45, 0.121 rad below its π/2 link limit
///   and inside the BEA limit 1.4708). The start pose has the tool
///   pointing down (`q2 + q3 + q5 ≈ 0.15`), so the unknown payload loads
///   the wrist hardly at all at t = 0 and the error builds during the
///   motion, not from the first sample; the end pose has the tool
///   horizontal, where the payload's pull on joint 5 is largest and
///   outward.
/// - 1.35 → 1.85 s: joints 2 and 5 dwell at their near-limit angles while
///   joints 1, 3, 4, 6 keep moving.
/// - 1.85 → 3.2 s: back to the start pose (an ILC trial starts from the
///   same state every time).
///
/// Joint 1 turns 0.2 rad and joint 6 0.5 rad so that every joint moves (and
/// BEA's `ε`, a norm over all six, sees every joint's error). Desired
/// speeds peak at 67 % (joint 2), 59 % (joint 5) and ≤ 35 % (the others) of
/// Table 1's velocity limits. T = 3.2 s keeps the whole default run fast.
fn default_waypoints() -> Waypoints {
    let start = vec![0.1, 2.40, -2.85, 0.2, 0.6, 0.0];
    Waypoints {
        times: vec![0.0, 1.35, 1.85, 3.2],
        positions: vec![
            start.clone(),
            vec![0.3, 2.885, -2.75, 0.3, 1.45, 0.5],
            vec![0.25, 2.885, -2.70, 0.35, 1.45, 0.45],
            start,
        ],
    }
}

impl PaperExperiment {
    /// Sets the feedback bandwidth (`ω_n`, rad/s, and `ζ` on every joint)
    /// and rescales both learning laws with it, keeping their gains at
    /// [`MAIN_GAIN_RATIO`] and [`AGGRESSIVE_GAIN_RATIO`] times the new
    /// `K_d = 2ζω_n` — so a robustness study of the gains changes the loop,
    /// not the laws' place in the convergence map.
    pub fn with_bandwidth(mut self, omega_n: f64, zeta: f64) -> Self {
        self.omega_n = [omega_n; 6];
        self.zeta = [zeta; 6];
        let kd = [2.0 * zeta * omega_n; 6];
        self.law = d_law(&kd, MAIN_GAIN_RATIO);
        self.aggressive_law = d_law(&kd, AGGRESSIVE_GAIN_RATIO);
        self
    }

    /// `ε = μ + δ`, rad.
    pub fn eps(&self) -> f64 {
        self.mu + self.delta
    }

    /// The sample grid.
    pub fn grid(&self) -> Result<TimeGrid> {
        TimeGrid::from_duration(self.h, *self.waypoints.times.last().unwrap_or(&0.0))
    }

    /// The desired trajectory on the grid.
    pub fn reference(&self) -> Result<Reference> {
        self.waypoints.sample(self.grid()?)
    }

    /// The simulated robot: `puma560` with armature and friction (Coulomb
    /// smoothed with `tanh(q̇/v_s)`), the payload, Table 1's torque limits.
    pub fn truth(&self) -> Result<Model> {
        let base = models::puma560().with_payload(self.payload_kg, self.payload_offset)?;
        let limits: Vec<JointLimits> = base
            .links()
            .iter()
            .enumerate()
            .map(|(j, l)| JointLimits {
                torque: Some(self.table.torque[j]),
                velocity: Some(self.table.velocity[j]),
                ..l.limits
            })
            .collect();
        base.with_limits(&limits)?
            .with_coulomb_law(CoulombLaw::Tanh {
                v_s: self.coulomb_vs,
            })
    }

    /// The controller's estimate: the AKB set in the consensus coordinates.
    pub fn estimate(&self) -> Model {
        models::puma560_akb_mapped()
    }

    /// What the controller knows of the arm: the estimate with Table 1's
    /// torque and velocity limits (the actuators' datasheet values).
    pub fn controller_model(&self) -> Result<Model> {
        let est = self.estimate();
        let limits: Vec<JointLimits> = est
            .links()
            .iter()
            .enumerate()
            .map(|(j, l)| JointLimits {
                torque: Some(self.table.torque[j]),
                velocity: Some(self.table.velocity[j]),
                ..l.limits
            })
            .collect();
        est.with_limits(&limits)
    }

    /// Computed-torque gains from `omega_n`, `zeta`.
    pub fn controller(&self) -> Result<ComputedTorque> {
        ComputedTorque::from_bandwidth(&self.omega_n, &self.zeta)
    }

    /// A simulator for this experiment.
    pub fn simulator(&self) -> Result<Simulator> {
        Simulator::new(
            self.truth()?,
            self.estimate(),
            self.controller()?,
            self.sim.clone(),
        )
    }

    /// The constraint box (Table 1 link limits, model coordinates).
    pub fn bounds(&self) -> Result<ConstraintBox> {
        self.table.position_box()
    }

    /// The settings of one method's run, with the main or the aggressive
    /// law. COILC stops on the full Table 1 box — link limits and velocity
    /// limits (velocity limits, where present, are a COILC stop
    /// condition); BEA stops on `ε` only, so its guarantee covers the
    /// position box, and velocity limits are a reported check for it and
    /// for standard ILC. Every trial is measured against the full box.
    /// [`Method::CoilcBraking`] stops on the full box with
    /// [`StopRule::braking_for`] on what the controller knows: the
    /// estimate with Table 1's torque and velocity limits, the stated
    /// [`PaperExperiment::uncertainty`], [`BRAKING_MARGIN`].
    pub fn settings(&self, method: Method, aggressive: bool) -> Result<IlcSettings> {
        let bounds = self.table.full_box()?;
        let rule: StopRule = match method {
            // The deceleration bound comes from the controller's model, its
            // actuators' Table 1 limits and the stated uncertainty — never
            // from the simulated arm (payload included), which a real
            // controller does not have.
            Method::CoilcBraking => StopRule::braking_for(
                &self.controller_model()?,
                &self.uncertainty,
                &bounds,
                BRAKING_MARGIN,
                None,
            )?,
            _ => method.stop_rule(&bounds, self.eps())?,
        };
        let law = if aggressive {
            self.aggressive_law.clone()
        } else {
            self.law.clone()
        };
        IlcSettings::new(rule, law, bounds, self.mu, self.trials)
    }

    /// The initial feedforward `u_0 = 0` (`N × 6`).
    pub fn u0(&self) -> Result<Signal> {
        Ok(Signal::zeros(self.grid()?.intervals, 6))
    }
}
