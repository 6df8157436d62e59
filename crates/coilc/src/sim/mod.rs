//! The closed-loop trial simulator and the learning loop around it.
//!
//! One trial (docs/discrete-time.md): the simulated arm (the *true* model) under
//! computed-torque feedback built on the *estimated* model plus the learned
//! feedforward, torques saturated at the actuator limits, integrated with
//! fixed-step RK4 under a zero-order hold on the sample grid (optionally
//! several sub-steps per sample), from the same initial state every trial.
//!
//! Two decisions, written down once:
//! - **Torque held over each sample.** Feedback and feedforward are computed
//!   at `t_k` and held on `[t_k, t_{k+1})`, as a digital controller does.
//!   Within a sample the closed loop is then a fixed ODE, which is what makes
//!   re-integrating a shortened step from the step's start an exact way to
//!   locate a stop inside it.
//! - **Stops located inside the step.** After every (sub-)step the stop
//!   rule's margin is evaluated (the desired trajectory inside a step by
//!   cubic Hermite interpolation). When it is `≤ 0`, the step length is
//!   bisected, re-integrating from the step's start, until the bracket is
//!   below [`SimConfig::event_tolerance`]; the trial ends at the bracket's
//!   allowed end, so the final recorded row lies inside the box. An
//!   excursion that starts and ends within one sub-step is not seen: the
//!   detection resolution is `h / substeps`.
//!
//! The per-sample loop allocates nothing and calls no trait objects: every
//! buffer lives in [`Simulator`], the stop rule is an enum.

mod braking;
mod controller;
mod experiment;

pub use braking::{BrakingOutcome, CATCH_UP, MAX_BRAKE_STEPS, REST_SPEED};
pub use controller::ComputedTorque;
pub use experiment::{run_ilc, run_ilc_with, IlcOutcome, IlcSettings, RunHooks, MAX_TRIALS};

use crate::data::Data;
use crate::dynamics::aba_unchecked;
use crate::error::{Error, Result};
use crate::ilc::{StopReason, StopRule, TrialRecord};
use crate::model::{CoulombLaw, Model};
use crate::signal::{Reference, Signal};

/// A bounded, trial-varying joint-torque disturbance `ω_l(t)` (paper
/// assumption B), for robustness studies.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Disturbance {
    /// No disturbance (default).
    #[default]
    None,
    /// `τ_dist,j(t) = A_j · sin(2π f t + φ_{l,j})` (N·m), with a phase
    /// `φ_{l,j}` drawn per trial `l` and joint `j` from `seed` (SplitMix64),
    /// so every trial sees a different but reproducible disturbance bounded
    /// by `A_j`.
    Sinusoid {
        /// Amplitude per joint, N·m.
        amplitude: Vec<f64>,
        /// Frequency, Hz.
        frequency_hz: f64,
        /// Seed of the per-trial phases.
        seed: u64,
    },
}

/// Largest number of RK4 sub-steps per sample [`Simulator::new`] accepts
/// (a bound on the work per sample).
pub const MAX_SUBSTEPS: usize = 1000;

/// Largest number of halvings of one stop-time bisection: 1100 covers the
/// whole `f64` exponent range, so the bracket reaches the float spacing of
/// any step first.
pub const MAX_BISECTIONS: usize = 1100;

/// Integration and robustness settings of the simulator; every field has a
/// documented default.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    /// RK4 sub-steps per sample, 1 … [`MAX_SUBSTEPS`] (default 1: one RK4
    /// step per 1 ms sample).
    pub substeps: usize,
    /// Bracket width at which stop-time bisection ends, s (default 1e-10);
    /// a width below the float spacing of the step ends at that spacing.
    pub event_tolerance: f64,
    /// Initial-state error `x_l(0) − x_d(0)`: `(q, q̇)` offsets in rad and
    /// rad/s, the same every trial (default none).
    pub initial_error: Option<(Vec<f64>, Vec<f64>)>,
    /// Disturbance (default none).
    pub disturbance: Disturbance,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            substeps: 1,
            event_tolerance: 1e-10,
            initial_error: None,
            disturbance: Disturbance::None,
        }
    }
}

/// Preallocated buffers of one RK4 step.
#[derive(Debug, Clone)]
struct Rk4Buffers {
    kq: [Vec<f64>; 4],
    kv: [Vec<f64>; 4],
    q: Vec<f64>,
    v: Vec<f64>,
    tau: Vec<f64>,
}

/// The closed-loop simulator: owns both models, their workspaces and every
/// buffer a trial needs. One per thread.
#[derive(Debug, Clone)]
pub struct Simulator {
    truth: Model,
    estimate: Model,
    controller: ComputedTorque,
    config: SimConfig,
    torque_limit: Vec<f64>,
    phases: Vec<f64>,
    d_truth: Data,
    d_est: Data,
    rk: Rk4Buffers,
    q: Vec<f64>,
    v: Vec<f64>,
    q_start: Vec<f64>,
    v_start: Vec<f64>,
    q_try: Vec<f64>,
    v_try: Vec<f64>,
    tau: Vec<f64>,
    acc0: Vec<f64>,
    qdd_ref: Vec<f64>,
    yd: Vec<f64>,
    yd_dot: Vec<f64>,
    e: Vec<f64>,
}

impl Simulator {
    /// A simulator of `truth` (the arm) controlled by `controller` on
    /// `estimate`. Torque limits are the truth model's
    /// ([`crate::JointLimits::torque`]; `None` is unlimited). The truth
    /// model's Coulomb friction must be smooth ([`CoulombLaw::Tanh`]) when
    /// present: RK4 does not integrate a discontinuity.
    pub fn new(
        truth: Model,
        estimate: Model,
        controller: ComputedTorque,
        config: SimConfig,
    ) -> Result<Self> {
        let n = truth.dof();
        if estimate.dof() != n {
            return Err(Error::DimensionMismatch {
                argument: "estimate model",
                expected: n,
                found: estimate.dof(),
            });
        }
        controller.validate(n)?;
        let has_coulomb = truth.friction_enabled()
            && truth
                .links()
                .iter()
                .any(|l| l.motor.coulomb != [0.0, 0.0] && l.motor.gear_ratio != 0.0);
        if has_coulomb && truth.coulomb_law() == CoulombLaw::Discontinuous {
            return Err(Error::InvalidParameter {
                name: "truth model Coulomb law".into(),
                reason: "the simulated arm has discontinuous Coulomb friction; \
                         set a smooth law (CoulombLaw::Tanh { v_s }) for RK4"
                    .into(),
            });
        }
        if !(1..=MAX_SUBSTEPS).contains(&config.substeps) {
            return Err(Error::InvalidParameter {
                name: "substeps".into(),
                reason: format!(
                    "1 … {MAX_SUBSTEPS} RK4 steps per sample, got {}",
                    config.substeps
                ),
            });
        }
        if !(config.event_tolerance.is_finite() && config.event_tolerance > 0.0) {
            return Err(Error::InvalidParameter {
                name: "event_tolerance".into(),
                reason: format!("must be positive, got {}", config.event_tolerance),
            });
        }
        if let Some((dq, dv)) = &config.initial_error {
            crate::error::check_vec("initial_error.q", dq, n)?;
            crate::error::check_vec("initial_error.qd", dv, n)?;
        }
        if let Disturbance::Sinusoid {
            amplitude,
            frequency_hz,
            ..
        } = &config.disturbance
        {
            crate::error::check_vec("disturbance.amplitude", amplitude, n)?;
            if !frequency_hz.is_finite() {
                return Err(Error::InvalidParameter {
                    name: "disturbance.frequency_hz".into(),
                    reason: "must be finite".into(),
                });
            }
        }
        let torque_limit = truth
            .torque_limits()
            .iter()
            .map(|l| l.unwrap_or(f64::INFINITY))
            .collect();
        let z = || vec![0.0; n];
        Ok(Self {
            d_truth: Data::new(&truth),
            d_est: Data::new(&estimate),
            truth,
            estimate,
            controller,
            config,
            torque_limit,
            phases: z(),
            rk: Rk4Buffers {
                kq: [z(), z(), z(), z()],
                kv: [z(), z(), z(), z()],
                q: z(),
                v: z(),
                tau: z(),
            },
            q: z(),
            v: z(),
            q_start: z(),
            v_start: z(),
            q_try: z(),
            v_try: z(),
            tau: z(),
            acc0: z(),
            qdd_ref: z(),
            yd: z(),
            yd_dot: z(),
            e: z(),
        })
    }

    /// The simulated (true) model.
    pub fn truth(&self) -> &Model {
        &self.truth
    }

    /// The controller's estimate.
    pub fn estimate(&self) -> &Model {
        &self.estimate
    }

    /// The feedback law.
    pub fn controller(&self) -> &ComputedTorque {
        &self.controller
    }

    /// The integration settings.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// Runs trial `trial` (0-based; selects the disturbance phases) of
    /// `reference` with feedforward `u` (`N × dof`, N·m, `u[k]` held on
    /// `[t_k, t_{k+1})`) until `rule` fires or `t = T`, filling `record`
    /// (cleared first). A stop is a normal outcome, recorded in
    /// `record.reason`; errors are bad input or a non-finite state.
    /// Allocation-free.
    pub fn run_trial(
        &mut self,
        trial: usize,
        reference: &Reference,
        u: &Signal,
        rule: &StopRule,
        record: &mut TrialRecord,
    ) -> Result<()> {
        let n = self.truth.dof();
        let grid = reference.grid();
        self.check_shapes(reference, u, rule, record)?;
        record.clear();
        self.draw_phases(trial);

        // x_l(0) = x_d(0) (+ the configured initial-state error).
        self.q.copy_from_slice(reference.q().sample(0));
        self.v.copy_from_slice(reference.qd().sample(0));
        if let Some((dq, dv)) = &self.config.initial_error {
            for j in 0..n {
                self.q[j] += dq[j];
                self.v[j] += dv[j];
            }
        }
        let (m0, why) = rule.margin(&self.q, reference.q().sample(0), &self.v);
        if m0 <= 0.0 {
            return Err(Error::InvalidParameter {
                name: "initial state".into(),
                reason: format!("the trial would stop at t = 0 ({why}, margin {m0:.3e})"),
            });
        }

        let h = grid.h;
        let sub = self.config.substeps;
        let dt = h / sub as f64;
        for k in 0..=grid.intervals {
            let t = grid.time(k);
            // Torque for [t_k, t_{k+1}); at t_N the last input stays in force.
            let uk = u.sample(k.min(grid.intervals - 1));
            self.feedback(
                reference.q().sample(k),
                reference.qd().sample(k),
                reference.qdd().sample(k),
                uk,
            );
            let saturated = self.saturate();
            self.acceleration_at(t);
            for j in 0..n {
                self.e[j] = reference.q().get(k, j) - self.q[j];
            }
            record.push(
                t, true, &self.q, &self.v, &self.acc0, &self.tau, uk, &self.e,
            )?;
            // The last row's torque is never applied (the trial ends at T).
            if saturated && k < grid.intervals {
                record.count_saturated();
            }
            if k == grid.intervals {
                break;
            }
            for s in 0..sub {
                let t0 = t + s as f64 * dt;
                self.q_start.copy_from_slice(&self.q);
                self.v_start.copy_from_slice(&self.v);
                if s > 0 {
                    self.acceleration_at(t0);
                }
                self.rk4(t0, dt);
                std::mem::swap(&mut self.q, &mut self.q_try);
                std::mem::swap(&mut self.v, &mut self.v_try);
                let t1 = t0 + dt;
                if self.q.iter().chain(&self.v).any(|x| !x.is_finite()) {
                    return Err(Error::NonFiniteState { trial, time: t1 });
                }
                let on_grid = s + 1 == sub;
                if on_grid {
                    self.yd.copy_from_slice(reference.q().sample(k + 1));
                } else {
                    reference.interpolate(t1, &mut self.yd, &mut self.yd_dot);
                }
                let (m, reason) = rule.margin(&self.q, &self.yd, &self.v);
                if m <= 0.0 {
                    let (ts, reason) = self.locate(rule, reference, t0, dt, reason);
                    return self.finish_stopped(reference, uk, ts, reason, record);
                }
            }
        }
        record.finish(grid.duration(), StopReason::Completed)?;
        Ok(())
    }

    fn check_shapes(
        &self,
        reference: &Reference,
        u: &Signal,
        rule: &StopRule,
        record: &TrialRecord,
    ) -> Result<()> {
        let n = self.truth.dof();
        if reference.dof() != n {
            return Err(Error::DimensionMismatch {
                argument: "reference joints",
                expected: n,
                found: reference.dof(),
            });
        }
        if u.dof() != n || u.samples() != reference.grid().intervals {
            return Err(Error::DimensionMismatch {
                argument: "feedforward samples",
                expected: reference.grid().intervals,
                found: u.samples(),
            });
        }
        if record.dof() != n || record.grid() != reference.grid() {
            return Err(Error::DimensionMismatch {
                argument: "trial record",
                expected: reference.grid().samples(),
                found: record.grid().samples(),
            });
        }
        rule.validate(n)
    }

    /// Computed-torque feedback plus feedforward into `self.tau`.
    fn feedback(&mut self, q_des: &[f64], qd_des: &[f64], qdd_des: &[f64], uk: &[f64]) {
        self.controller.torque(
            &self.estimate,
            &mut self.d_est,
            &self.q,
            &self.v,
            q_des,
            qd_des,
            qdd_des,
            &mut self.qdd_ref,
            &mut self.tau,
        );
        for (t, u) in self.tau.iter_mut().zip(uk) {
            *t += u;
        }
    }

    /// Clips `self.tau` at the actuator limits; `true` if any joint clipped.
    fn saturate(&mut self) -> bool {
        let mut any = false;
        for (t, &lim) in self.tau.iter_mut().zip(&self.torque_limit) {
            if t.abs() > lim {
                *t = t.clamp(-lim, lim);
                any = true;
            }
        }
        any
    }

    fn draw_phases(&mut self, trial: usize) {
        if let Disturbance::Sinusoid { seed, .. } = &self.config.disturbance {
            for (j, p) in self.phases.iter_mut().enumerate() {
                let x = splitmix64(seed ^ ((trial as u64) << 32) ^ j as u64);
                *p = (x >> 11) as f64 / (1u64 << 53) as f64 * std::f64::consts::TAU;
            }
        }
    }

    /// The plant's acceleration at the current `(q, q̇)` and time `t` under
    /// the held torque, into `self.acc0` (the RK4 stage `k1`, and `q̈(t⁺)` of
    /// a row).
    fn acceleration_at(&mut self, t: f64) {
        add_disturbance(
            &self.config.disturbance,
            &self.phases,
            t,
            &self.tau,
            &mut self.rk.tau,
        );
        let a = aba_unchecked(
            &self.truth,
            &mut self.d_truth,
            &self.q,
            &self.v,
            &self.rk.tau,
        );
        self.acc0.copy_from_slice(a);
    }

    /// One RK4 step of length `dt` from `(q_start, v_start)` at `t0` into
    /// `(q_try, v_try)`; stage `k1` is `acc0` (computed at the start state).
    fn rk4(&mut self, t0: f64, dt: f64) {
        let n = self.q.len();
        let Rk4Buffers { kq, kv, q, v, tau } = &mut self.rk;
        kq[0].copy_from_slice(&self.v_start);
        kv[0].copy_from_slice(&self.acc0);
        for stage in 1..4 {
            let c = if stage == 3 { dt } else { 0.5 * dt };
            for j in 0..n {
                q[j] = self.q_start[j] + c * kq[stage - 1][j];
                v[j] = self.v_start[j] + c * kv[stage - 1][j];
            }
            add_disturbance(
                &self.config.disturbance,
                &self.phases,
                t0 + c,
                &self.tau,
                tau,
            );
            let a = aba_unchecked(&self.truth, &mut self.d_truth, q, v, tau);
            kv[stage].copy_from_slice(a);
            kq[stage].copy_from_slice(v);
        }
        let w = dt / 6.0;
        for j in 0..n {
            self.q_try[j] =
                self.q_start[j] + w * (kq[0][j] + 2.0 * kq[1][j] + 2.0 * kq[2][j] + kq[3][j]);
            self.v_try[j] =
                self.v_start[j] + w * (kv[0][j] + 2.0 * kv[1][j] + 2.0 * kv[2][j] + kv[3][j]);
        }
    }

    /// Bisects the step length in `(0, dt]` from `(q_start, v_start)` at
    /// `t0` until the bracket is below the tolerance — or no longer shrinks
    /// in floating point, so any tolerance ends (at most
    /// [`MAX_BISECTIONS`] halvings); leaves the allowed-side state in
    /// `(q, v)` and returns its time and the reason of the crossing: the
    /// constraint attaining the margin at the bracket's far end, the first
    /// crossing inside the step (not whichever term is smallest at the
    /// step's end). `reason` is the step end's.
    fn locate(
        &mut self,
        rule: &StopRule,
        reference: &Reference,
        t0: f64,
        dt: f64,
        mut reason: StopReason,
    ) -> (f64, StopReason) {
        let (mut lo, mut hi) = (0.0, dt);
        self.q.copy_from_slice(&self.q_start);
        self.v.copy_from_slice(&self.v_start);
        for _ in 0..MAX_BISECTIONS {
            if hi - lo <= self.config.event_tolerance {
                break;
            }
            let mid = 0.5 * (lo + hi);
            // The times t0 + lo < t0 + mid < t0 + hi must differ, or the
            // bracket cannot shrink any more.
            if !(t0 + lo < t0 + mid && t0 + mid < t0 + hi) {
                break;
            }
            self.rk4(t0, mid);
            reference.interpolate(t0 + mid, &mut self.yd, &mut self.yd_dot);
            let (m, why) = rule.margin(&self.q_try, &self.yd, &self.v_try);
            if m > 0.0 {
                lo = mid;
                self.q.copy_from_slice(&self.q_try);
                self.v.copy_from_slice(&self.v_try);
            } else {
                hi = mid;
                reason = why;
            }
        }
        (t0 + lo, reason)
    }

    /// Records the stop row at `ts` (the state left by [`Self::locate`]) and
    /// ends the trial.
    fn finish_stopped(
        &mut self,
        reference: &Reference,
        uk: &[f64],
        ts: f64,
        reason: StopReason,
        record: &mut TrialRecord,
    ) -> Result<()> {
        reference.interpolate(ts, &mut self.yd, &mut self.yd_dot);
        self.acceleration_at(ts);
        for j in 0..self.e.len() {
            self.e[j] = self.yd[j] - self.q[j];
        }
        // A stop found at the very start of a sample's first sub-step is that
        // sample's row, already recorded.
        if record.t().last() != Some(&ts) {
            record.push(
                ts, false, &self.q, &self.v, &self.acc0, &self.tau, uk, &self.e,
            )?;
        }
        record.finish(ts, reason)?;
        Ok(())
    }
}

/// `out = tau + ω(t)`.
#[inline]
fn add_disturbance(d: &Disturbance, phases: &[f64], t: f64, tau: &[f64], out: &mut [f64]) {
    out.copy_from_slice(tau);
    if let Disturbance::Sinusoid {
        amplitude,
        frequency_hz,
        ..
    } = d
    {
        let w = std::f64::consts::TAU * frequency_hz * t;
        for j in 0..out.len() {
            out[j] += amplitude[j] * (w + phases[j]).sin();
        }
    }
}

/// SplitMix64: a small, well-known mixing function, so seeds reproduce on
/// every platform and version.
fn splitmix64(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}
