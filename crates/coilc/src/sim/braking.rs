//! The braking controller used after a braking-safe stop
//! ([`crate::ilc::StopRule::Braking`]): per joint a commanded deceleration
//! opposing the velocity, through the controller's model — the estimate,
//! never the simulated arm: what a real controller has — with a one-step
//! disturbance observer for the model error, saturated at the torque
//! limits.

use super::Simulator;
use crate::dynamics::rnea_unchecked;
use crate::error::{check_vec, Error, Result};
use crate::ilc::ConstraintBox;

/// Below this speed on every joint (rad/s or m/s) the arm is at rest.
pub const REST_SPEED: f64 = 1e-6;

/// Largest number of controller steps one [`Simulator::brake`] call may
/// take (`max_time / h`): a bound on its work.
pub const MAX_BRAKE_STEPS: usize = 10_000_000;

/// Gain of the braking controller's one-step disturbance observer, in
/// `(0, 1]`: `d̂ ← d̂ + β (d_measured − d̂)` (after the first step, which
/// takes its measurement whole). Below 1 it damps the step-to-step
/// alternation a mass-matrix error would otherwise sustain with the
/// dead-beat speed law.
pub const OBSERVER_GAIN: f64 = 0.5;

/// How far above `a_max` the braking controller may command to catch up
/// with its braking profile ([`Simulator::brake`]): the bound `a_max` holds
/// over the worst case of the box and the stated uncertainty, so the arm
/// at hand usually has the torque to spare; where it has not, the torque
/// saturates at the limit, which is still the largest deceleration there.
pub const CATCH_UP: f64 = 2.0;

/// What one braking manoeuvre did ([`Simulator::brake`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrakingOutcome {
    /// Time from the start of braking until every joint is below
    /// [`REST_SPEED`], s (`max_time` if it never got there).
    pub time_to_rest: f64,
    /// Whether the arm came to rest within `max_time`.
    pub at_rest: bool,
    /// Smallest signed distance of any joint to its position bound over
    /// the manoeuvre, start and end included, rad (negative: it left the
    /// box).
    pub min_bound_distance: f64,
    /// The joint (0-based) attaining `min_bound_distance`.
    pub min_bound_joint: usize,
    /// Steps in which the braking torque hit a torque limit.
    pub saturated_steps: usize,
}

impl Simulator {
    /// Brakes the simulated arm from `(q, qd)` (rad, rad/s; len `dof`)
    /// until it rests or `max_time` (s, ≤ 1e6 and ≤ [`MAX_BRAKE_STEPS`]
    /// steps) has passed, with the controller
    /// running every `h` s (torque held over each step, integrated with the
    /// configured RK4 sub-steps):
    ///
    /// `q̈_des,j = −clamp(q̇_j/h, −a_j, a_j)` with `a_j` the deceleration
    /// that stops joint `j` at the point `a_max,j` would have stopped it
    /// from the start (`q_j + q̇_j|q̇_j|/(2a_max,j)`), between `a_max,j` and
    /// [`CATCH_UP`]`·a_max,j`,
    /// `τ = sat(M̂(q̄) (q̈_des − d̂) + ĉ(q̄, v̄) + ĝ(q̄) + τ̂_f(v̄))`, `d̂` the
    /// last step's acceleration error (measured `Δq̇/h` minus commanded,
    /// 0 at the start: a one-step disturbance observer for model error) (one RNEA of the
    /// estimate at the predicted mid-step state `q̄ = q + q̇h/2 + q̈_des h²/8`,
    /// `v̄ = q̇ + q̈_des h/2`), saturated at the arm's torque limits — full deceleration
    /// until a joint's speed is below `a_max,j·h`, then the speed is taken
    /// out in one step. Distances are measured against `bounds`' position
    /// bounds. The final state is [`Simulator::state`]. Allocation-free.
    pub fn brake(
        &mut self,
        q: &[f64],
        qd: &[f64],
        a_max: &[f64],
        bounds: &ConstraintBox,
        h: f64,
        max_time: f64,
    ) -> Result<BrakingOutcome> {
        let n = self.truth.dof();
        check_vec("q", q, n)?;
        check_vec("qd", qd, n)?;
        check_vec("a_max", a_max, n)?;
        if bounds.dof() != n {
            return Err(Error::DimensionMismatch {
                argument: "constraint box",
                expected: n,
                found: bounds.dof(),
            });
        }
        if let Some(j) = a_max.iter().position(|a| *a <= 0.0) {
            return Err(Error::InvalidParameter {
                name: "a_max".into(),
                reason: format!("joint {}: the deceleration must be positive", j + 1),
            });
        }
        if !(h.is_finite() && h > 0.0) {
            return Err(Error::InvalidParameter {
                name: "h".into(),
                reason: format!("the controller period must be positive and finite, got {h}"),
            });
        }
        if !(max_time.is_finite() && (0.0..=1e6).contains(&max_time)) {
            return Err(Error::InvalidParameter {
                name: "max_time".into(),
                reason: format!("must be in [0, 1e6] s, got {max_time}"),
            });
        }
        self.q.copy_from_slice(q);
        self.v.copy_from_slice(qd);
        // The acceleration error of the last step, d̂ (rad/s²).
        self.e.fill(0.0);
        // Where each joint stops at a_max: the stop the braking rule
        // counted on (`yd_dot` is free outside a trial).
        for j in 0..n {
            self.yd_dot[j] = q[j] + qd[j] * qd[j].abs() / (2.0 * a_max[j]);
        }
        let mut out = BrakingOutcome {
            time_to_rest: max_time,
            at_rest: false,
            min_bound_distance: f64::INFINITY,
            min_bound_joint: 0,
            saturated_steps: 0,
        };
        let sub = self.config.substeps;
        let dt = h / sub as f64;
        let steps = (max_time / h).ceil();
        if steps > MAX_BRAKE_STEPS as f64 {
            return Err(Error::InvalidParameter {
                name: "max_time".into(),
                reason: format!(
                    "{max_time} s at {h} s per step is more than {MAX_BRAKE_STEPS} steps"
                ),
            });
        }
        let steps = steps as usize;
        for step in 0..=steps {
            let t = step as f64 * h;
            for j in 0..n {
                let (d, _) = bounds.position_distance(j, self.q[j]);
                if d < out.min_bound_distance {
                    out.min_bound_distance = d;
                    out.min_bound_joint = j;
                }
            }
            if self.v.iter().all(|v| v.abs() < REST_SPEED) {
                out.time_to_rest = t;
                out.at_rest = true;
                break;
            }
            if step == steps {
                break;
            }
            // The torque is held over the step; evaluating the model at the
            // predicted mid-step state (q + v h/2 + q̈ h²/8, v + q̈ h/2)
            // makes the held torque's deceleration error O(h²) instead of
            // O(h), which would otherwise add up over a long braking. The
            // command subtracts the last step's acceleration error d̂
            // (measured `(q̇_{k+1} − q̇_k)/h` minus commanded), so a model
            // error that changes slowly — an unmodelled payload — is taken
            // out one step after it shows.
            for j in 0..n {
                let cap = self.catch_up(j, a_max[j]);
                let a = -(self.v[j] / h).clamp(-cap, cap);
                self.qdd_ref[j] = a - self.e[j];
                self.q_try[j] = self.q[j] + 0.5 * h * self.v[j] + 0.125 * h * h * a;
                self.v_try[j] = self.v[j] + 0.5 * h * a;
            }
            let tau = rnea_unchecked(
                &self.estimate,
                &mut self.d_est,
                &self.q_try,
                &self.v_try,
                &self.qdd_ref,
            );
            self.tau.copy_from_slice(tau);
            if self.saturate() {
                out.saturated_steps += 1;
            }
            self.yd.copy_from_slice(&self.v);
            for s in 0..sub {
                let t0 = t + s as f64 * dt;
                self.q_start.copy_from_slice(&self.q);
                self.v_start.copy_from_slice(&self.v);
                self.acceleration_at(t0);
                self.rk4(t0, dt);
                std::mem::swap(&mut self.q, &mut self.q_try);
                std::mem::swap(&mut self.v, &mut self.v_try);
            }
            // The first measurement replaces the uninformed start d̂ = 0
            // whole (gain 1): every step the observer lags costs braking
            // distance; afterwards the gain damps the alternation.
            let gain = if step == 0 { 1.0 } else { OBSERVER_GAIN };
            for j in 0..n {
                let measured = (self.v[j] - self.yd[j]) / h - self.qdd_ref[j];
                self.e[j] += gain * (measured - self.e[j]);
            }
            if self.q.iter().chain(&self.v).any(|x| !x.is_finite()) {
                return Err(Error::NonFiniteState {
                    trial: 0,
                    time: t + h,
                });
            }
        }
        Ok(out)
    }

    /// The deceleration joint `j` needs to stop at its planned stop point
    /// from the current state, `v²/(2d)`, at least `a_max` and at most
    /// [`CATCH_UP`]`·a_max` (the whole cap once the point is passed): a
    /// joint that fell behind its braking profile (the observer's lag under
    /// model error) catches up instead of stopping late.
    fn catch_up(&self, j: usize, a_max: f64) -> f64 {
        let v = self.v[j];
        let left = (self.yd_dot[j] - self.q[j]) * v.signum();
        if v == 0.0 {
            return a_max;
        }
        if left <= 0.0 {
            return CATCH_UP * a_max;
        }
        let needed = v * v / (2.0 * left);
        if needed.is_nan() {
            // ∞/∞ from a speed or bound near the f64 range: brake as hard
            // as allowed (a NaN cap would poison the clamp of the command).
            return CATCH_UP * a_max;
        }
        needed.clamp(a_max, CATCH_UP * a_max)
    }

    /// The simulated state `(q, q̇)` left by the last trial or braking
    /// manoeuvre (rad, rad/s).
    pub fn state(&self) -> (&[f64], &[f64]) {
        (&self.q, &self.v)
    }
}
