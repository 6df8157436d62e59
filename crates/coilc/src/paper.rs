//! The paper's PUMA 560 experiment (Yovchev 2020 §4, SPEC §5), as data.
//!
//! [`PaperExperiment::default`] is `coilc run`'s built-in default: the
//! consensus PUMA 560 (armature, friction, and a payload the controller does
//! not know) as the simulated robot, the Armstrong–Khatib–Burdick set in the
//! same joint coordinates as the controller's estimate, Table 1's
//! constraints, `μ = 0.065`, `δ = 0.035`, `ε = 0.10` rad, 50 trials. Every
//! choice is a public field, so a study can change one and rerun.

use std::f64::consts::{FRAC_PI_2, PI};

use crate::error::Result;
use crate::ilc::{ConstraintBox, LearningLaw, LearningSignal, Method, StopRule, Weighting};
use crate::model::{CoulombLaw, JointLimits, Model};
use crate::models;
use crate::signal::{Reference, Signal, TimeGrid};
use crate::sim::{ComputedTorque, IlcSettings, SimConfig, Simulator};
use crate::trajectory::Waypoints;

/// Offsets from the consensus model's joint coordinates `q` to the
/// coordinates Table 1 is written in: `q_table = q + TABLE_OFFSET`
/// (SPEC §5's reading; it puts Table 1 inside the published joint ranges).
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
            p.q_min,
            p.q_max,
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
#[derive(Debug, Clone, PartialEq)]
pub struct PaperExperiment {
    /// Sample step `h`, s (1 ms).
    pub h: f64,
    /// The desired trajectory, in the consensus model's coordinates.
    pub waypoints: Waypoints,
    /// Table 1.
    pub table: Table1,
    /// Acceptable accuracy `μ`, rad.
    pub mu: f64,
    /// BEA margin `δ`, rad (`ε = μ + δ`).
    pub delta: f64,
    /// Iteration budget.
    pub trials: usize,
    /// Payload at the flange that the controller's model does not know, kg.
    pub payload_kg: f64,
    /// Where the payload sits in the last DH link frame, m.
    pub payload_offset: [f64; 3],
    /// Smoothing velocity of the simulated Coulomb friction, rad/s.
    pub coulomb_vs: f64,
    /// Closed-loop natural frequency per joint, rad/s.
    pub omega_n: [f64; 6],
    /// Closed-loop damping ratio per joint.
    pub zeta: [f64; 6],
    /// The learning law of the main comparison.
    pub law: LearningLaw,
    /// The aggressive law of the transient-growth part (Fig. 1).
    pub aggressive_law: LearningLaw,
    /// Simulator settings (sub-steps, event tolerance, robustness terms).
    pub sim: SimConfig,
}

impl Default for PaperExperiment {
    fn default() -> Self {
        let omega_n = [10.0; 6];
        let zeta = [1.0; 6];
        let kp: Vec<f64> = omega_n.iter().map(|w| w * w).collect();
        let kd: Vec<f64> = omega_n.iter().zip(zeta).map(|(w, z)| 2.0 * z * w).collect();
        let mut law = LearningLaw::new(LearningSignal::Pd {
            gp: kp.clone(),
            gd: kd.clone(),
        });
        law.weighting = Weighting::ModelBased;
        law.torque_limit = Some(Table1::default().torque.to_vec());
        let mut aggressive_law = LearningLaw::new(LearningSignal::D {
            gd: kd.iter().map(|k| 7.5 * k).collect(),
        });
        aggressive_law.weighting = Weighting::ModelBased;
        aggressive_law.torque_limit = law.torque_limit.clone();
        Self {
            h: 1e-3,
            waypoints: default_waypoints(),
            table: Table1::default(),
            mu: 0.065,
            delta: 0.035,
            trials: 50,
            payload_kg: 2.5,
            payload_offset: [0.0, 0.0, 0.1],
            coulomb_vs: 0.01,
            omega_n,
            zeta,
            law,
            aggressive_law,
            sim: SimConfig::default(),
        }
    }
}

/// The default desired trajectory (consensus-model coordinates, rad): joint 2
/// rises to 2.885 rad (0.105 rad below its 2.99 rad link limit, inside the
/// BEA `y_d` limit 2.89), dwells there for 0.6 s while the other joints
/// move, and returns; every joint's desired speed stays at or below 70 % of
/// its Table 1 limit.
fn default_waypoints() -> Waypoints {
    Waypoints {
        times: vec![0.0, 1.6, 2.2, 3.6, 4.0],
        positions: vec![
            vec![0.0, 2.25, -0.8, 0.8, 0.6, 0.0],
            vec![0.5, 2.885, -0.4, 1.1, 1.40, 1.0],
            vec![0.35, 2.885, -0.5, 1.05, 1.35, 0.7],
            vec![-0.15, 2.35, -1.2, 0.6, 0.5, -0.3],
            vec![-0.2, 2.30, -1.25, 0.6, 0.45, -0.35],
        ],
    }
}

impl PaperExperiment {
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
    /// law.
    pub fn settings(&self, method: Method, aggressive: bool) -> Result<IlcSettings> {
        let bounds = self.bounds()?;
        let rule: StopRule = method.stop_rule(&bounds, self.eps())?;
        Ok(IlcSettings {
            method,
            rule,
            law: if aggressive {
                self.aggressive_law.clone()
            } else {
                self.law.clone()
            },
            bounds,
            mu: self.mu,
            trials: self.trials,
            stop_when_accurate: false,
        })
    }

    /// The initial feedforward `u_0 = 0` (`N × 6`).
    pub fn u0(&self) -> Result<Signal> {
        Ok(Signal::zeros(self.grid()?.intervals, 6))
    }
}
