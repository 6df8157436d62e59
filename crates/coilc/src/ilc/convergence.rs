//! The convergence verdict: will this learning law, on this arm, under the
//! controller built on this estimate, make the error grow within the run's
//! trials? (docs/discrete-time.md, "The convergence verdict".)
//!
//! Two parts, both on the coupled, multi-joint linearisation of the closed
//! loop along `y_d` ([`LinearisedLoop`]):
//!
//! - **the predicted error per trial**: the linearised loop is run trial
//!   after trial from the experiment's own first-trial error, with the real
//!   update law ([`LearningLaw::update`]: signal, weighting, lead, `γ`,
//!   Q-filter, tail, clamp) between trials. This is the lifted learning map
//!   applied matrix-free, by simulation: `O(N·n²)` per trial instead of a
//!   dense `(N·n)²` matrix. For lead 0 and 1 the lifted matrix is block
//!   triangular, so its spectral radius (the diagonal) says nothing about
//!   the growth within a finite number of trials; the simulation does.
//! - **where the growth lives**: per frozen time point, the largest singular
//!   value of the learning operator's frequency response,
//!   `Q(ω)·((1 − γ)I + z^lead W P(z))`, `z = e^{jωh}`, over a frequency grid
//!   up to Nyquist; its peak names the joint and the band.
//!
//! The verdict is the worst over the plants given (the simulated arm, and
//! any uncertainty draws), naming the plant it holds for.

use nalgebra::{Complex, DMatrix, DVector};

use crate::error::{Error, Result};
use crate::ilc::law::{LawWorkspace, LearningLaw, LearningSignal, Weighting};
use crate::ilc::record::{StopReason, TrialRecord};
use crate::signal::{Reference, Signal};
use crate::sim::ComputedTorque;
use crate::{crba, rnea, CoulombLaw, Data, Model};

/// Predicted growth at or above which the verdict is
/// [`VerdictKind::TransientGrowth`]: the error of some trial exceeds the
/// first trial's by 10 %.
pub const GROWTH_FACTOR: f64 = 1.1;

/// Growth of the last trial's error over the first trial's at or above
/// which the verdict is [`VerdictKind::Diverges`].
pub const DIVERGENCE_FACTOR: f64 = 10.0;

/// A predicted error above this (rad) is a blow-up: the linearisation no
/// longer describes the arm, and the run is called divergent.
pub const BLOW_UP_RAD: f64 = 1e3;

/// A predicted first-trial error (rad) beyond which the linearisation is
/// not trusted to resolve growth below [`GROWTH_FACTOR`]: any predicted
/// increase is then reported as transient growth, never as monotone.
pub const LINEAR_RANGE_RAD: f64 = 0.2;

/// Smoothing velocity (rad/s) of a discontinuous Coulomb law in the
/// linearisation, when the simulated arm gives none.
const LINEARISATION_V_S: f64 = 1e-2;

/// Central-difference step of the linearisation, rad and rad/s.
const FD_STEP: f64 = 1e-6;

/// Frozen time points of the frequency analysis (at most).
const FROZEN_POINTS: usize = 32;

/// Frequencies per frozen time point.
const FREQUENCIES: usize = 160;

/// What the predicted error does within the run's trials.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum VerdictKind {
    /// No trial's predicted error exceeds the first trial's by
    /// [`GROWTH_FACTOR`].
    Monotone,
    /// Some trial's error exceeds the first's by [`GROWTH_FACTOR`] or more
    /// (by anything, when the first trial's error is beyond
    /// [`LINEAR_RANGE_RAD`]), and the last trial's stays below
    /// [`DIVERGENCE_FACTOR`] times it.
    TransientGrowth,
    /// The last trial's error is [`DIVERGENCE_FACTOR`] times the first's or
    /// more, or the predicted error blew up ([`BLOW_UP_RAD`]).
    Diverges,
}

impl VerdictKind {
    /// `"monotone"`, `"transient_growth"` or `"diverges"`.
    pub fn as_str(&self) -> &'static str {
        match self {
            VerdictKind::Monotone => "monotone",
            VerdictKind::TransientGrowth => "transient_growth",
            VerdictKind::Diverges => "diverges",
        }
    }
}

/// Where the frozen-time frequency analysis finds the largest per-trial
/// gain of the learning operator.
#[derive(Debug, Clone, PartialEq)]
pub struct FrequencyPeak {
    /// The largest singular value of `Q(ω)((1 − γ)I + z^lead W P(z))` over
    /// the frozen time points and the frequency grid (above 1: that
    /// frequency grows from trial to trial, at least for a while).
    pub factor: f64,
    /// Where it is attained, rad/s.
    pub omega_rad_s: f64,
    /// At which time of `y_d`, s.
    pub time_s: f64,
    /// The 0-based joint with the largest component of the peak's output
    /// singular vector (the joint whose input grows).
    pub joint: usize,
    /// The contiguous band around the peak where the factor exceeds 1 at
    /// that time, rad/s (`None` when the peak factor is at most 1).
    pub band_rad_s: Option<(f64, f64)>,
}

/// The convergence verdict of a law on one plant (or the worst over
/// several).
#[derive(Debug, Clone, PartialEq)]
pub struct ConvergenceVerdict {
    /// What the predicted error does.
    pub kind: VerdictKind,
    /// The plant the verdict holds for (`"the simulated arm"`, or an
    /// uncertainty draw's name).
    pub plant: String,
    /// Trials the run has (`run.trials`).
    pub trials: usize,
    /// Predicted `sup_t ‖e(t)‖₂` per trial, rad (trial 0 first; shorter
    /// than `trials` when the prediction blew up).
    pub predicted_errors: Vec<f64>,
    /// `max_l e_l / e_0` over the predicted trials.
    pub growth: f64,
    /// The trial of the largest predicted error.
    pub peak_trial: usize,
    /// The first trial whose predicted error is [`DIVERGENCE_FACTOR`]
    /// times the first's or more (or that blew up).
    pub diverged_at: Option<usize>,
    /// The frozen-time frequency analysis.
    pub frequency: FrequencyPeak,
    /// The first predicted torque beyond the simulated arm's limits: the
    /// actuator clips there, which the linear prediction does not model.
    pub saturation: Option<PredictedSaturation>,
}

impl ConvergenceVerdict {
    /// One phrase: `monotone …`, `transient growth ×G within N trials …` or
    /// `diverges within N trials …`, with the joint, band and plant.
    pub fn text(&self) -> String {
        let mut t = self.text_linear();
        if let Some(s) = &self.saturation {
            t.push_str(&format!(
                "; but the torque saturates from trial {}: joint {} needs {:.1} N·m > {:.1} N·m at t = {:.3} s, \
                 and the prediction does not hold beyond",
                s.trial,
                s.joint + 1,
                s.torque_nm.abs(),
                s.limit_nm,
                s.time_s
            ));
        }
        t
    }

    fn text_linear(&self) -> String {
        let f = &self.frequency;
        let band = match f.band_rad_s {
            Some((lo, hi)) => format!(
                "joint {}, {}–{} rad/s ({}–{} Hz), factor {:.3} at t = {:.3} s",
                f.joint + 1,
                sig(lo),
                sig(hi),
                sig(lo / std::f64::consts::TAU),
                sig(hi / std::f64::consts::TAU),
                f.factor,
                f.time_s
            ),
            None => format!(
                "largest factor {:.4} at {} rad/s, joint {}",
                f.factor,
                sig(f.omega_rad_s),
                f.joint + 1
            ),
        };
        let last = self.predicted_errors.len().saturating_sub(1);
        let ratio =
            |l: usize| self.predicted_errors[l] / self.predicted_errors[0].max(f64::MIN_POSITIVE);
        match self.kind {
            VerdictKind::Monotone => format!(
                "monotone within {} trials (predicted error ×{} by trial {last}; {band}) on {}",
                self.trials,
                sig(ratio(last)),
                self.plant
            ),
            VerdictKind::TransientGrowth if self.growth < GROWTH_FACTOR => format!(
                "transient growth ×{} possible within {} trials (peak at trial {}, ×{} at trial {last}; \
                 the first trial's predicted error {:.3} rad is beyond the linear range, {LINEAR_RANGE_RAD} rad; \
                 {band}) on {}",
                sig(self.growth),
                self.peak_trial + 1,
                self.peak_trial,
                sig(ratio(last)),
                self.predicted_errors[0],
                self.plant
            ),
            VerdictKind::TransientGrowth => format!(
                "transient growth ×{} within {} trials (peak at trial {}, ×{} at trial {last}; {band}) on {}",
                sig(self.growth),
                self.peak_trial + 1,
                self.peak_trial,
                sig(ratio(last)),
                self.plant
            ),
            VerdictKind::Diverges if self.diverged_at == Some(0) => format!(
                "diverges within 1 trial: the feedback loop itself is unstable on this plant \
                 (the first trial's predicted error blows up; {band}) on {}",
                self.plant
            ),
            VerdictKind::Diverges => format!(
                "diverges within {} trials (predicted error ×{} by trial {}; {band}) on {}",
                self.diverged_at.map_or(self.trials, |l| l + 1),
                sig(self.growth),
                self.peak_trial,
                self.plant
            ),
        }
    }
}

/// `x` to three significant digits (exponent form outside `[0.01, 10⁴)`).
fn sig(x: f64) -> String {
    let a = x.abs();
    if !x.is_finite() {
        format!("{x}")
    } else if a != 0.0 && !(0.01..1e4).contains(&a) {
        format!("{x:.2e}")
    } else if a >= 100.0 {
        format!("{x:.0}")
    } else if a >= 10.0 {
        format!("{x:.1}")
    } else if a >= 1.0 {
        format!("{x:.2}")
    } else {
        format!("{x:.3}")
    }
}

/// The coupled linearisation of the closed loop along `y_d`, per sample
/// `k = 0 … N`, with `x = (e, ė)`, `e = q_d − q`:
///
/// ```text
/// ë = A21 e + A22 ė + Bc u + r,   held on [t_k, t_{k+1})
/// φ(e, ė) = τ_id(q_d − e, q̇_d − ė, q̈_d) − τ̂_id(q_d − e, q̇_d − ė, q̈_d + K_p e + K_d ė)
/// A21 = M⁻¹ ∂φ/∂e,  A22 = M⁻¹ ∂φ/∂ė,  Bc = −M⁻¹,  r = M⁻¹ φ(0, 0)
/// ```
///
/// (`τ_id` the simulated arm's inverse dynamics, `τ̂_id` the estimate's, `M`
/// the simulated arm's mass matrix, all at `q_d(t_k)`; derivatives by
/// central differences). With an exact estimate `A21 = −K_p`,
/// `A22 = −K_d`; otherwise the feedback acts through `M⁻¹M̂` and the
/// mismatch adds stiffness and damping. The error advances exactly as the
/// zero-order hold does:
/// `e_{k+1} = e_k + h ė_k + h²/2 ë_k + d_e[k]`,
/// `ė_{k+1} = ė_k + h ë_k + d_v[k]`, `d_e, d_v` the desired trajectory's
/// departure from constant acceleration over the step.
#[derive(Debug, Clone)]
pub struct LinearisedLoop {
    dof: usize,
    h: f64,
    a21: Vec<DMatrix<f64>>,
    a22: Vec<DMatrix<f64>>,
    bc: Vec<DMatrix<f64>>,
    m: Vec<DMatrix<f64>>,
    tau_d: Vec<f64>,
    torque_limit: Vec<Option<f64>>,
    r: Vec<DVector<f64>>,
    de: Vec<f64>,
    dv: Vec<f64>,
}

impl LinearisedLoop {
    /// Linearises `truth` under `controller` on `estimate` along
    /// `reference` (same `dof` everywhere). Errors name the sample where
    /// the simulated arm's mass matrix is singular or a value is not finite.
    pub fn along(
        truth: &Model,
        estimate: &Model,
        controller: &ComputedTorque,
        reference: &Reference,
    ) -> Result<Self> {
        let n = reference.dof();
        for (name, m) in [("true model", truth), ("estimate model", estimate)] {
            if m.dof() != n {
                return Err(Error::DimensionMismatch {
                    argument: name,
                    expected: n,
                    found: m.dof(),
                });
            }
        }
        controller.validate(n)?;
        // A discontinuous Coulomb term has no derivative at q̇ = 0 (the
        // rests of y_d): a difference quotient across it is a stiffness of
        // order Tc/step that no arm has. At rest the controller's sign(q̇)
        // chatters about the smoothed value, so both models are linearised
        // with the simulated arm's smoothing (the tanh law when it has none).
        let smooth = match truth.coulomb_law() {
            CoulombLaw::Discontinuous => CoulombLaw::Tanh {
                v_s: LINEARISATION_V_S,
            },
            law => law,
        };
        let smoothed = |m: &Model| match m.coulomb_law() {
            CoulombLaw::Discontinuous => m.with_coulomb_law(smooth),
            _ => Ok(m.clone()),
        };
        let (truth, estimate) = (&smoothed(truth)?, &smoothed(estimate)?);
        let grid = reference.grid();
        let (h, samples) = (grid.h, grid.samples());
        let (mut dt, mut de) = (Data::new(truth), Data::new(estimate));
        let (mut q, mut v, mut a_ref) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let mut phi = |e: &[f64], ed: &[f64], k: usize, out: &mut [f64]| -> Result<()> {
            let (qd, vd, ad) = (
                reference.q().sample(k),
                reference.qd().sample(k),
                reference.qdd().sample(k),
            );
            for j in 0..n {
                q[j] = qd[j] - e[j];
                v[j] = vd[j] - ed[j];
                a_ref[j] = ad[j] + controller.kp[j] * e[j] + controller.kd[j] * ed[j];
            }
            out.copy_from_slice(rnea(truth, &mut dt, &q, &v, ad)?);
            let t_hat = rnea(estimate, &mut de, &q, &v, &a_ref)?;
            for j in 0..n {
                out[j] -= t_hat[j];
            }
            Ok(())
        };
        let mut lin = Self {
            dof: n,
            h,
            a21: Vec::with_capacity(samples),
            a22: Vec::with_capacity(samples),
            bc: Vec::with_capacity(samples),
            m: Vec::with_capacity(samples),
            tau_d: vec![0.0; samples * n],
            torque_limit: truth.torque_limits(),
            r: Vec::with_capacity(samples),
            de: vec![0.0; samples * n],
            dv: vec![0.0; samples * n],
        };
        let mut dm = Data::new(truth);
        let (mut e, mut ed) = (vec![0.0; n], vec![0.0; n]);
        let (mut fp, mut fm, mut f0) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for k in 0..samples {
            let m = crba(truth, &mut dm, reference.q().sample(k))?.clone();
            let m_inv = m.clone().try_inverse().ok_or_else(|| Error::InvalidParameter {
                name: "true model".into(),
                reason: format!(
                    "the mass matrix is singular at sample {k} (t = {} s) of the desired trajectory",
                    grid.time(k)
                ),
            })?;
            e.fill(0.0);
            ed.fill(0.0);
            phi(&e, &ed, k, &mut f0)?;
            let (mut pe, mut pv) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
            for j in 0..n {
                e[j] = FD_STEP;
                phi(&e, &ed, k, &mut fp)?;
                e[j] = -FD_STEP;
                phi(&e, &ed, k, &mut fm)?;
                e[j] = 0.0;
                for i in 0..n {
                    pe[(i, j)] = (fp[i] - fm[i]) / (2.0 * FD_STEP);
                }
                ed[j] = FD_STEP;
                phi(&e, &ed, k, &mut fp)?;
                ed[j] = -FD_STEP;
                phi(&e, &ed, k, &mut fm)?;
                ed[j] = 0.0;
                for i in 0..n {
                    pv[(i, j)] = (fp[i] - fm[i]) / (2.0 * FD_STEP);
                }
            }
            let r = &m_inv * DVector::from_column_slice(&f0);
            let a21 = &m_inv * pe;
            let a22 = &m_inv * pv;
            if let Some(i) = a21
                .iter()
                .chain(a22.iter())
                .chain(r.iter())
                .position(|x| !x.is_finite())
            {
                return Err(Error::InvalidParameter {
                    name: "linearisation".into(),
                    reason: format!(
                        "a non-finite coefficient at sample {k} (t = {} s), entry {i}",
                        grid.time(k)
                    ),
                });
            }
            lin.a21.push(a21);
            lin.a22.push(a22);
            lin.bc.push(-m_inv);
            lin.m.push(m);
            let td = rnea(
                truth,
                &mut dm,
                reference.q().sample(k),
                reference.qd().sample(k),
                reference.qdd().sample(k),
            )?;
            lin.tau_d[k * n..(k + 1) * n].copy_from_slice(td);
            lin.r.push(r);
            if k + 1 < samples {
                let (q0, q1) = (reference.q().sample(k), reference.q().sample(k + 1));
                let (v0, v1) = (reference.qd().sample(k), reference.qd().sample(k + 1));
                let a0 = reference.qdd().sample(k);
                for j in 0..n {
                    lin.de[k * n + j] = q1[j] - q0[j] - h * v0[j] - 0.5 * h * h * a0[j];
                    lin.dv[k * n + j] = v1[j] - v0[j] - h * a0[j];
                }
            }
        }
        Ok(lin)
    }

    /// Joints.
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// `(A21, A22, Bc)` at sample `k` (1/s², 1/s, 1/(kg·m²)).
    pub fn at(&self, k: usize) -> (&DMatrix<f64>, &DMatrix<f64>, &DMatrix<f64>) {
        (&self.a21[k], &self.a22[k], &self.bc[k])
    }

    /// Runs one linearised trial with feedforward `u` (`N × dof`, N·m)
    /// from the initial error `(e_0, ė_0)` into `record` (cleared first;
    /// `q = q_d − e` etc., completed at `T`). Returns `false`, leaving the
    /// record incomplete, when the error exceeds [`BLOW_UP_RAD`].
    pub fn run_trial(
        &self,
        reference: &Reference,
        u: &Signal,
        e0: (&[f64], &[f64]),
        record: &mut TrialRecord,
    ) -> Result<bool> {
        let n = self.dof;
        let grid = reference.grid();
        record.clear();
        let (mut e, mut ed) = (e0.0.to_vec(), e0.1.to_vec());
        let (mut q, mut v, mut acc, mut a) =
            (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let mut tau = vec![0.0; n];
        let h = self.h;
        for k in 0..=grid.intervals {
            let uk = u.sample(k.min(grid.intervals - 1));
            let (a21, a22, bc) = self.at(k);
            for i in 0..n {
                let mut s = self.r[k][i];
                for j in 0..n {
                    s += a21[(i, j)] * e[j] + a22[(i, j)] * ed[j] + bc[(i, j)] * uk[j];
                }
                a[i] = s;
            }
            let (qd, vd, ad) = (
                reference.q().sample(k),
                reference.qd().sample(k),
                reference.qdd().sample(k),
            );
            for j in 0..n {
                q[j] = qd[j] - e[j];
                v[j] = vd[j] - ed[j];
                acc[j] = ad[j] - a[j];
            }
            if e.iter()
                .chain(&ed)
                .chain(&a)
                .any(|x| x.is_nan() || x.abs() > BLOW_UP_RAD)
            {
                return Ok(false);
            }
            // τ = τ_id(q, q̇, q̈_d) − M ë ≈ τ_d − M ë (first order in the
            // correction, the configuration's change neglected).
            for i in 0..n {
                tau[i] = self.tau_d[k * n + i];
                for j in 0..n {
                    tau[i] -= self.m[k][(i, j)] * a[j];
                }
            }
            record.push(grid.time(k), true, &q, &v, &acc, &tau, uk, &e)?;
            if k == grid.intervals {
                break;
            }
            for j in 0..n {
                e[j] += h * ed[j] + 0.5 * h * h * a[j] + self.de[k * n + j];
                ed[j] += h * a[j] + self.dv[k * n + j];
            }
        }
        record.finish(grid.duration(), StopReason::Completed)?;
        Ok(true)
    }

    /// The predicted `sup_t ‖e‖₂` of trials `0 … trials − 1` of standard
    /// ILC with `law` (the real update between trials) from `u0`, whether
    /// the prediction blew up (then the list ends at the trial that did),
    /// and the first predicted torque beyond the simulated arm's limits.
    /// `initial_error` is the simulator's `x_l(0) − x_d(0)`.
    pub fn predicted_errors(
        &self,
        law: &LearningLaw,
        estimate: &Model,
        reference: &Reference,
        u0: &Signal,
        initial_error: Option<(&[f64], &[f64])>,
        trials: usize,
    ) -> Result<Prediction> {
        let n = self.dof;
        let (e0, ed0): (Vec<f64>, Vec<f64>) = match initial_error {
            Some((dq, dv)) => (
                dq.iter().map(|x| -x).collect(),
                dv.iter().map(|x| -x).collect(),
            ),
            None => (vec![0.0; n], vec![0.0; n]),
        };
        let mut ws = match law.weighting {
            Weighting::Constant => LawWorkspace::new(law, reference)?,
            Weighting::ModelBased => LawWorkspace::with_estimate(law, reference, estimate)?,
        };
        let mut record = TrialRecord::new(reference.grid(), n)?;
        let mut u = u0.clone();
        let mut p = Prediction {
            errors: Vec::with_capacity(trials),
            blew_up: false,
            saturation: None,
        };
        for l in 0..trials {
            if !self.run_trial(reference, &u, (&e0, &ed0), &mut record)? {
                p.errors.push(f64::INFINITY);
                p.blew_up = true;
                return Ok(p);
            }
            p.errors.push(record.max_error_norm());
            if p.saturation.is_none() {
                p.saturation = self.first_saturation(&record, l);
            }
            if l + 1 < trials && law.update(&record, reference, u0, &mut u, &mut ws).is_err() {
                // The learned input overflowed: a blow-up.
                p.errors.push(f64::INFINITY);
                p.blew_up = true;
                return Ok(p);
            }
        }
        Ok(p)
    }

    /// The sample and joint of `record` (trial `trial`) whose predicted
    /// torque exceeds the simulated arm's limit the most (by ratio), if any.
    fn first_saturation(&self, record: &TrialRecord, trial: usize) -> Option<PredictedSaturation> {
        let mut worst: Option<(f64, PredictedSaturation)> = None;
        for k in 0..record.grid_rows() {
            for (j, lim) in self.torque_limit.iter().enumerate() {
                let (Some(l), t) = (lim, record.tau().get(k, j)) else {
                    continue;
                };
                let ratio = t.abs() / l;
                if ratio > 1.0 && worst.as_ref().is_none_or(|(r, _)| ratio > *r) {
                    worst = Some((
                        ratio,
                        PredictedSaturation {
                            trial,
                            time_s: record.t()[k],
                            joint: j,
                            torque_nm: t,
                            limit_nm: *l,
                        },
                    ));
                }
            }
        }
        worst.map(|(_, s)| s)
    }

    /// The frozen-time frequency analysis of `law` (see [`FrequencyPeak`]);
    /// `estimate` gives `W = M̂(q_d)` for model-based weighting.
    pub fn frequency_peak(
        &self,
        law: &LearningLaw,
        estimate: &Model,
        reference: &Reference,
    ) -> Result<FrequencyPeak> {
        let n = self.dof;
        let samples = self.a21.len();
        let h = self.h;
        let mut dm = Data::new(estimate);
        let points = FROZEN_POINTS.min(samples);
        let top = std::f64::consts::PI / h;
        let bottom = (std::f64::consts::TAU / reference.grid().duration()).min(top * 1e-3);
        let omegas: Vec<f64> = (0..FREQUENCIES)
            .map(|i| bottom * (top / bottom).powf(i as f64 / (FREQUENCIES - 1) as f64))
            .collect();
        let mut best = FrequencyPeak {
            factor: f64::NEG_INFINITY,
            omega_rad_s: 0.0,
            time_s: 0.0,
            joint: 0,
            band_rad_s: None,
        };
        let (mut curves, mut best_point) = (Vec::with_capacity(points), 0);
        for p in 0..points {
            let k = if points > 1 {
                p * (samples - 1) / (points - 1)
            } else {
                0
            };
            let w = match law.weighting {
                Weighting::Constant => DMatrix::identity(n, n),
                Weighting::ModelBased => crba(estimate, &mut dm, reference.q().sample(k))?.clone(),
            };
            let mut curve = Vec::with_capacity(FREQUENCIES);
            for &om in &omegas {
                let (s, joint) = self.operator_gain(law, &w, k, om);
                curve.push(s);
                if s > best.factor {
                    best = FrequencyPeak {
                        factor: s,
                        omega_rad_s: om,
                        time_s: reference.grid().time(k),
                        joint,
                        band_rad_s: None,
                    };
                    best_point = p;
                }
            }
            curves.push(curve);
        }
        let best_curve = &curves[best_point];
        if best.factor > 1.0 {
            let i = omegas
                .iter()
                .position(|w| *w == best.omega_rad_s)
                .unwrap_or(0);
            let (mut lo, mut hi) = (i, i);
            while lo > 0 && best_curve[lo - 1] > 1.0 {
                lo -= 1;
            }
            while hi + 1 < omegas.len() && best_curve[hi + 1] > 1.0 {
                hi += 1;
            }
            best.band_rad_s = Some((omegas[lo], omegas[hi]));
        }
        Ok(best)
    }

    /// `σ_max(Q(ω)((1 − γ)I + z^lead W P(z)))` at sample `k` and the joint
    /// of the largest output-singular-vector component.
    fn operator_gain(
        &self,
        law: &LearningLaw,
        w: &DMatrix<f64>,
        k: usize,
        omega: f64,
    ) -> (f64, usize) {
        let n = self.dof;
        let h = self.h;
        let (a21, a22, bc) = self.at(k);
        let c = |x: f64| Complex::new(x, 0.0);
        // x_{k+1} = A x_k + B u_k, x = (e, ė).
        let mut a = DMatrix::<Complex<f64>>::zeros(2 * n, 2 * n);
        let mut b = DMatrix::<Complex<f64>>::zeros(2 * n, n);
        for i in 0..n {
            for j in 0..n {
                let id = if i == j { 1.0 } else { 0.0 };
                a[(i, j)] = c(id + 0.5 * h * h * a21[(i, j)]);
                a[(i, n + j)] = c(h * id + 0.5 * h * h * a22[(i, j)]);
                a[(n + i, j)] = c(h * a21[(i, j)]);
                a[(n + i, n + j)] = c(id + h * a22[(i, j)]);
                b[(i, j)] = c(0.5 * h * h * bc[(i, j)]);
                b[(n + i, j)] = c(h * bc[(i, j)]);
            }
        }
        // The signal s = C x + D u.
        let mut cm = DMatrix::<Complex<f64>>::zeros(n, 2 * n);
        let mut dm = DMatrix::<Complex<f64>>::zeros(n, n);
        match &law.signal {
            LearningSignal::D { gd } => {
                for j in 0..n {
                    cm[(j, n + j)] = c(gd[j]);
                }
            }
            LearningSignal::Pd { gp, gd } => {
                for j in 0..n {
                    cm[(j, j)] = c(gp[j]);
                    cm[(j, n + j)] = c(gd[j]);
                }
            }
            LearningSignal::Acceleration { ga } => {
                for i in 0..n {
                    for j in 0..n {
                        cm[(i, j)] = c(ga[i] * a21[(i, j)]);
                        cm[(i, n + j)] = c(ga[i] * a22[(i, j)]);
                        dm[(i, j)] = c(ga[i] * bc[(i, j)]);
                    }
                }
            }
        }
        let z = Complex::new(0.0, omega * h).exp();
        let mut zi_a = -a;
        for i in 0..2 * n {
            zi_a[(i, i)] += z;
        }
        let Some(x) = zi_a.lu().solve(&b) else {
            // z is an eigenvalue of A: the loop itself resonates there.
            return (f64::INFINITY, 0);
        };
        let p = cm * x + dm;
        let wc = w.map(c);
        let q = law.q_filter.map_or(1.0, |f| f.gain(omega, h));
        let mut e = wc * p * z.powu(law.lead as u32);
        for i in 0..n {
            e[(i, i)] += c(1.0 - law.gamma);
        }
        let e = e * c(q);
        let svd = e.svd(true, false);
        let (mut imax, mut smax) = (0, f64::NEG_INFINITY);
        for (i, s) in svd.singular_values.iter().enumerate() {
            if *s > smax {
                (imax, smax) = (i, *s);
            }
        }
        let joint = svd
            .u
            .as_ref()
            .map(|u| {
                (0..n)
                    .max_by(|&x, &y| u[(x, imax)].norm().total_cmp(&u[(y, imax)].norm()))
                    .unwrap_or(0)
            })
            .unwrap_or(0);
        (smax, joint)
    }
}

/// What [`LinearisedLoop::predicted_errors`] predicts.
#[derive(Debug, Clone, PartialEq)]
pub struct Prediction {
    /// `sup_t ‖e‖₂` per trial, rad.
    pub errors: Vec<f64>,
    /// The prediction exceeded [`BLOW_UP_RAD`] (the last entry of
    /// `errors` is then infinite).
    pub blew_up: bool,
    /// The first trial whose predicted torque exceeds the simulated arm's
    /// limits, at its worst sample.
    pub saturation: Option<PredictedSaturation>,
}

/// A predicted torque beyond a joint's limit: the linear prediction does not
/// hold from there on (the actuator clips).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PredictedSaturation {
    /// The trial (0-based).
    pub trial: usize,
    /// When, s.
    pub time_s: f64,
    /// The 0-based joint.
    pub joint: usize,
    /// The torque the loop would need, N·m.
    pub torque_nm: f64,
    /// The joint's limit, N·m.
    pub limit_nm: f64,
}

/// Everything the verdict needs besides the plant.
#[derive(Debug, Clone, Copy)]
pub struct VerdictCase<'a> {
    /// The learning law.
    pub law: &'a LearningLaw,
    /// The controller's model.
    pub estimate: &'a Model,
    /// The feedback gains.
    pub controller: &'a ComputedTorque,
    /// `y_d` on the grid.
    pub reference: &'a Reference,
    /// The initial feedforward, `N × dof`, N·m.
    pub u0: &'a Signal,
    /// The simulator's initial-state error `(q, q̇)` offsets, rad, rad/s.
    pub initial_error: Option<(&'a [f64], &'a [f64])>,
    /// Trials of the run.
    pub trials: usize,
}

/// The verdict on one plant (`name` says which, e.g. `"the simulated
/// arm"`): [`LinearisedLoop::along`], then the predicted errors and the
/// frequency peak, classified by [`GROWTH_FACTOR`] and
/// [`DIVERGENCE_FACTOR`].
pub fn verdict_for(case: &VerdictCase, name: &str, plant: &Model) -> Result<ConvergenceVerdict> {
    if case.trials == 0 {
        return Err(Error::InvalidParameter {
            name: "trials".into(),
            reason: "the verdict needs at least one trial".into(),
        });
    }
    let lin = LinearisedLoop::along(plant, case.estimate, case.controller, case.reference)?;
    let p = lin.predicted_errors(
        case.law,
        case.estimate,
        case.reference,
        case.u0,
        case.initial_error,
        case.trials,
    )?;
    let frequency = lin.frequency_peak(case.law, case.estimate, case.reference)?;
    let mut v = classify(p.errors, p.blew_up, case.trials, name, frequency);
    v.saturation = p.saturation;
    Ok(v)
}

/// The verdict from the predicted errors.
fn classify(
    errors: Vec<f64>,
    blew_up: bool,
    trials: usize,
    name: &str,
    frequency: FrequencyPeak,
) -> ConvergenceVerdict {
    // A first trial with no error at all (exact model, y_d the hold's own
    // path) cannot grow relative to itself; round-off is the floor.
    let e0 = errors[0].max(1e-12);
    let (mut peak_trial, mut peak) = (0, f64::NEG_INFINITY);
    for (l, e) in errors.iter().enumerate() {
        if *e > peak {
            (peak_trial, peak) = (l, *e);
        }
    }
    let growth = if blew_up { f64::INFINITY } else { peak / e0 };
    let diverged_at = errors.iter().position(|e| *e >= DIVERGENCE_FACTOR * e0);
    let last = errors[errors.len() - 1];
    let kind = if blew_up || last >= DIVERGENCE_FACTOR * e0 {
        VerdictKind::Diverges
    } else if growth >= GROWTH_FACTOR || (errors[0] > LINEAR_RANGE_RAD && growth > 1.0 + 1e-6) {
        VerdictKind::TransientGrowth
    } else {
        VerdictKind::Monotone
    };
    ConvergenceVerdict {
        kind,
        plant: name.to_string(),
        trials,
        predicted_errors: errors,
        growth,
        peak_trial,
        diverged_at: if kind == VerdictKind::Diverges {
            diverged_at.or(Some(peak_trial))
        } else {
            None
        },
        frequency,
        saturation: None,
    }
}

/// The worst verdict over `plants` (`(name, model)`, at least one): the
/// most severe [`VerdictKind`], then the largest growth.
pub fn worst_verdict(case: &VerdictCase, plants: &[(&str, &Model)]) -> Result<ConvergenceVerdict> {
    let mut worst: Option<ConvergenceVerdict> = None;
    for (name, model) in plants {
        let v = verdict_for(case, name, model)?;
        let worse = match &worst {
            None => true,
            Some(w) => (v.kind, v.growth) > (w.kind, w.growth),
        };
        if worse {
            worst = Some(v);
        }
    }
    worst.ok_or_else(|| Error::InvalidParameter {
        name: "plants".into(),
        reason: "the verdict needs at least one plant".into(),
    })
}
