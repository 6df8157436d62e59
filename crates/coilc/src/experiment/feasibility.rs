//! Can the arm follow the desired trajectory at all? Checks made before
//! any trial runs, so that a file that cannot work says so in `coilc
//! check` instead of ending every method at `never`.
//!
//! - **Torque.** The inverse dynamics of `y_d` on the simulated arm
//!   (payload and friction included),
//!   `τ_d(t) = M(q_d)q̈_d + C(q_d, q̇_d)q̇_d + g(q_d) + τ_f(q̇_d)`, is the torque a perfect controller would
//!   command; where `|τ_d,j(t)|` exceeds joint `j`'s limit no law can track
//!   the path (an error), above [`TORQUE_WARNING_FRACTION`] of it the motors
//!   have no room left for feedback (a warning). The same for the
//!   estimate's feedforward `τ̂_d(t)`, the torque the controller commands
//!   before learning (a warning: the learned input can correct it).
//! - **Speed.** Where COILC stops on velocity limits
//!   (`limits.coilc_stops_on_velocity`), the desired speed must stay below
//!   [`SPEED_MARGIN_FRACTION`] of each limit — the velocity margin COILC
//!   needs, as paper eq. 13 keeps `y_d` more than `μ` inside the position
//!   bounds: a desired speed closer to the limit leaves the feedback no
//!   room, trials stop at the limit with a small error and the stop time
//!   stalls. Position accuracy `μ` bounds no velocity error, so the margin
//!   is a stated fraction, not derived from `μ`; a plan refuses COILC
//!   (dropped with a warning when other methods run) above it.
//! - **Start pose.** Under computed torque on the estimate, the arm at rest
//!   at `q_d(0)` settles where `K_p e = M̂⁻¹(q)(g(q) − ĝ(q))`: the
//!   unmodelled load's sag. Above `μ` trial 0 starts with that error.

use crate::data::Data;
use crate::model::Model;
use crate::signal::Reference;

/// Fraction of a torque limit above which a path's torque is warned of.
pub const TORQUE_WARNING_FRACTION: f64 = 0.9;
/// Largest fraction of a velocity limit COILC admits as a desired speed
/// when it stops on velocity limits (the velocity margin; see the module
/// docs).
pub const SPEED_MARGIN_FRACTION: f64 = 0.9;

/// The largest `|τ_j(t)| / limit_j` along a trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorquePeak {
    /// Joint index (from 0).
    pub joint: usize,
    /// Time of the peak, s.
    pub time: f64,
    /// The torque needed there, N·m (signed).
    pub needed: f64,
    /// The joint's limit, N·m.
    pub allowed: f64,
}

impl TorquePeak {
    /// `|needed| / allowed`.
    pub fn fraction(&self) -> f64 {
        self.needed.abs() / self.allowed
    }
}

/// The sample of `reference` where `model`'s inverse dynamics comes
/// closest to (or furthest past) a torque limit; `None` when no joint has
/// a limit or the model cannot be evaluated (a non-finite sample: the
/// plan's other checks name it).
pub fn torque_peak(
    model: &Model,
    reference: &Reference,
    limits: &[Option<f64>],
) -> Option<TorquePeak> {
    let mut data = Data::new(model);
    let grid = reference.grid();
    let mut best: Option<TorquePeak> = None;
    for k in 0..grid.samples() {
        let tau = crate::rnea(
            model,
            &mut data,
            reference.q().sample(k),
            reference.qd().sample(k),
            reference.qdd().sample(k),
        )
        .ok()?;
        for (j, (&t, lim)) in tau.iter().zip(limits).enumerate() {
            let Some(l) = *lim else { continue };
            let peak = TorquePeak {
                joint: j,
                time: grid.time(k),
                needed: t,
                allowed: l,
            };
            if best.is_none_or(|b| peak.fraction() > b.fraction()) {
                best = Some(peak);
            }
        }
    }
    best
}

/// The largest desired speed as a fraction of its limit: (joint, time s,
/// speed rad/s, limit rad/s).
pub fn speed_peak(reference: &Reference, limits: &[f64]) -> Option<(usize, f64, f64, f64)> {
    let grid = reference.grid();
    let mut best: Option<(usize, f64, f64, f64)> = None;
    for k in 0..grid.samples() {
        for (j, (&v, &l)) in reference.qd().sample(k).iter().zip(limits).enumerate() {
            if l > 0.0 && best.is_none_or(|b| v.abs() / l > b.2.abs() / b.3) {
                best = Some((j, grid.time(k), v, l));
            }
        }
    }
    best
}

/// The static error at which computed torque on `estimate` with
/// proportional gains `kp` (1/s²) holds `truth` at rest near `q`:
/// `e = M̂⁻¹(q)(g(q) − ĝ(q)) / K_p` per joint, rad (the first-order sag,
/// `e = y_d − y`). `None` when a gain is zero or a model cannot be
/// evaluated.
pub fn start_sag(truth: &Model, estimate: &Model, kp: &[f64], q: &[f64]) -> Option<Vec<f64>> {
    let g = truth.gravity_torque(q).ok()?;
    let g_hat = estimate.gravity_torque(q).ok()?;
    let m_hat = estimate.mass_matrix(q).ok()?;
    let dg = nalgebra::DVector::from_iterator(g.len(), g.iter().zip(&g_hat).map(|(a, b)| a - b));
    let acc = m_hat.lu().solve(&dg)?;
    acc.iter()
        .zip(kp)
        .map(|(a, &k)| (k > 0.0).then(|| a / k))
        .collect()
}
