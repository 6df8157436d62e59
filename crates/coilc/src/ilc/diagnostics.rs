//! Convergence diagnostics: which learning gains converge, and which
//! converge without transient growth.
//!
//! - Acceleration signal: paper eq. (3) with `L g_x B = W Γ_a M⁻¹`,
//!   `ρ = max_t ‖(1 − γ)I − W(q_d) Γ_a M⁻¹(q_d)‖₂`, `W = M̂` (model-based) or
//!   `I` (constant), from the estimate and the true model.
//! - D/PD signals on joint angles: eq. (3) is vacuous (relative degree
//!   two); instead the linearised closed loop per joint under
//!   computed-torque PD feedback with zero-order hold ([`discrete_error_model`]),
//!   for any lead: exact spectral radius for lead 0 and 1 (the lifted
//!   matrix is triangular), two-sided bounds for lead ≥ 2.
//!
//! A diagnostic is advice: it never makes a run fail. Divergence and
//! non-monotone convergence are reported through the flags and
//! [`Diagnostic::warning`].

use nalgebra::{Complex, DMatrix};

use crate::error::{check_vec, Error, Result};
use crate::ilc::convergence::{ConvergenceVerdict, VerdictKind};
use crate::ilc::law::{LearningLaw, LearningSignal, Weighting};
use crate::signal::Reference;
use crate::{crba, Data, Model};

/// Which diagnostic a [`Diagnostic`] holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiagnosticKind {
    /// Paper eq. (3) for the acceleration-error signal.
    Acceleration,
    /// Linearised computed-torque loop per joint, for D/PD signals.
    LinearisedLoop,
}

impl DiagnosticKind {
    /// `"acceleration_rho"` or `"linearised_loop"`.
    pub fn as_str(&self) -> &'static str {
        match self {
            DiagnosticKind::Acceleration => "acceleration_rho",
            DiagnosticKind::LinearisedLoop => "linearised_loop",
        }
    }
}

/// Per-joint numbers of the linearised-loop diagnostic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointFactor {
    /// 0-based joint index.
    pub joint: usize,
    /// Spectral radius of the lifted learning matrix: `|1 − γ + C_L B_d|`
    /// for lead 1, `|1 − γ|` for lead 0 (lower-triangular Toeplitz, every
    /// eigenvalue on the diagonal; see [`discrete_error_model`]). `None`
    /// for lead ≥ 2, where the lifted matrix is not triangular.
    pub asymptotic: Option<f64>,
    /// `(lower, upper)` bounds on the lifted matrix's spectral radius, for
    /// any lead and trial length: both equal `asymptotic` for lead 0 and 1.
    /// For lead `L ≥ 2` the lifted matrix is Toeplitz with `L − 1`
    /// super-diagonals; `lower = |1 − γ + C_L A_d^{L−1} B_d|`, its diagonal
    /// (`ρ ≥ |trace|/N`), and `upper = min_s sup_ω |1 − γ + z^L C_L (zI −
    /// A_d)⁻¹ B_d|` at `z = s·e^{jωh}`, `s > ρ(A_d)`: the norm of the
    /// lifted matrix after the similarity `diag(s^{−k})`, which leaves the
    /// eigenvalues alone (up to the tail beyond `N` samples, which decays
    /// like `(ρ(A_d)/s)^N`).
    pub spectral_radius_bounds: (f64, f64),
    /// `sup_ω |1 − γ + e^{jωh·lead} P(e^{jωh})|` over the sweep of
    /// `(0, π/h]`, the discrete loop's monotone-convergence factor (bounds
    /// the lifted matrix's 2-norm for every `N`).
    pub monotone_factor: f64,
    /// Where `monotone_factor` is attained, rad/s.
    pub monotone_omega: f64,
    /// Continuous-time cross-check, `sup_ω |1 − γ − (Γ_p + jωΓ_d)/(K_p − ω²
    /// + jωK_d)|` over the same sweep.
    pub continuous_factor: f64,
    /// Where `continuous_factor` is attained, rad/s.
    pub continuous_omega: f64,
}

/// The result of a convergence diagnostic.
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnostic {
    /// Which diagnostic this is.
    pub kind: DiagnosticKind,
    /// Headline number: `ρ` (acceleration), or, for the linearised loop,
    /// the largest per-joint upper spectral-radius bound (the largest lower
    /// bound when divergence is predicted); for lead 0 and 1 both are the
    /// exact asymptotic factor.
    pub value: f64,
    /// Acceleration: time of the worst sample, s.
    pub worst_time: Option<f64>,
    /// Linearised loop: one entry per joint (empty for acceleration).
    pub joints: Vec<JointFactor>,
    /// The learning is predicted to diverge: `ρ ≥ 1` with lead 0
    /// (acceleration), or a lower spectral-radius bound `> 1` (linearised
    /// loop).
    pub predicts_divergence: bool,
    /// The learning is predicted to converge: `ρ < 1` with lead 0
    /// (acceleration), or every joint's upper spectral-radius bound `< 1`
    /// (linearised loop). Neither prediction holds when the bounds
    /// straddle 1.
    pub predicts_convergence: bool,
    /// Why the diagnostic's assumptions do not hold for this law, if so
    /// (e.g. eq. 3 with a lead other than 0); no prediction is made then.
    pub caveat: Option<String>,
    /// The contraction holds in the diagnostic's norm: `ρ < 1`
    /// (acceleration, the λ-norm of Theorem 1), or every joint's factor is
    /// below 1 at every frequency of the sweep (linearised loop). A
    /// convergent but non-monotone law shows transient growth.
    pub monotone: bool,
    /// The convergence verdict on the coupled linearisation of the
    /// simulated arm under the estimate's controller
    /// ([`crate::ilc::convergence`]), when it was computed (an experiment
    /// plan computes it for every part; [`Diagnostic::with_verdict`]). It
    /// overrides the flags above and [`Diagnostic::warning`]: the
    /// per-joint closed forms assume a perfect estimate.
    pub verdict: Option<ConvergenceVerdict>,
}

impl Diagnostic {
    /// This diagnostic with `verdict`: `monotone`, `predicts_divergence` and
    /// `predicts_convergence` then say what the verdict says (a
    /// transient growth converges as far as the verdict can tell).
    pub fn with_verdict(mut self, verdict: ConvergenceVerdict) -> Self {
        self.monotone = verdict.kind == VerdictKind::Monotone;
        self.predicts_divergence = verdict.kind == VerdictKind::Diverges;
        self.predicts_convergence = verdict.kind != VerdictKind::Diverges;
        self.verdict = Some(verdict);
        self
    }

    /// A warning line for a report, or `None` when the diagnostic predicts
    /// monotone convergence.
    pub fn warning(&self) -> Option<String> {
        if let Some(v) = &self.verdict {
            return match v.kind {
                VerdictKind::Monotone if v.saturation.is_none() => None,
                VerdictKind::Monotone => Some(format!("convergence verdict: {}", v.text())),
                VerdictKind::TransientGrowth | VerdictKind::Diverges => {
                    Some(format!("convergence verdict: {}", v.text()))
                }
            };
        }
        if let Some(c) = &self.caveat {
            return Some(format!("{}: {c}", self.kind.as_str()));
        }
        if self.predicts_divergence {
            Some(format!(
                "{}: the learning is predicted to diverge (factor {:.4} > 1)",
                self.kind.as_str(),
                self.value
            ))
        } else if !self.predicts_convergence {
            let worst = self.joints.iter().rev().max_by(|a, b| {
                a.spectral_radius_bounds
                    .1
                    .total_cmp(&b.spectral_radius_bounds.1)
            });
            Some(match worst {
                Some(j) => format!(
                    "{}: convergence is not guaranteed: joint {}'s lifted learning matrix has a \
                     spectral radius between {:.4} and {:.4}",
                    self.kind.as_str(),
                    j.joint + 1,
                    j.spectral_radius_bounds.0,
                    j.spectral_radius_bounds.1
                ),
                None => format!(
                    "{}: convergence is not guaranteed (factor {:.4})",
                    self.kind.as_str(),
                    self.value
                ),
            })
        } else if !self.monotone {
            let worst = self
                .joints
                .iter()
                .rev()
                .max_by(|a, b| a.monotone_factor.total_cmp(&b.monotone_factor));
            Some(match worst {
                Some(j) => format!(
                    "{}: converges, but not monotonically: joint {} has factor {:.4} > 1 at \
                     {:.3} rad/s, expect transient growth of the error",
                    self.kind.as_str(),
                    j.joint + 1,
                    j.monotone_factor,
                    j.monotone_omega
                ),
                None => format!(
                    "{}: no contraction guaranteed (factor {:.4})",
                    self.kind.as_str(),
                    self.value
                ),
            })
        } else {
            None
        }
    }
}

/// `‖(1 − γ)I − W Γ_a M⁻¹‖₂` for one configuration: `m_hat` = `M̂(q)` and
/// `m` = `M(q)` (kg·m², `dof × dof`), `ga` = `Γ_a` (len `dof`), `W = M̂`
/// when `weighting` is model-based, else `I`. Errors when `M` is singular.
pub fn acceleration_factor(
    m_hat: &DMatrix<f64>,
    m: &DMatrix<f64>,
    ga: &[f64],
    gamma: f64,
    weighting: Weighting,
) -> Result<f64> {
    let n = m.nrows();
    for (name, x) in [("m_hat", m_hat), ("m", m)] {
        if x.nrows() != n || x.ncols() != n {
            return Err(Error::DimensionMismatch {
                argument: name,
                expected: n,
                found: x.ncols(),
            });
        }
    }
    check_vec("ga", ga, n)?;
    let m_inv = m
        .clone()
        .try_inverse()
        .ok_or_else(|| Error::InvalidParameter {
            name: "m".into(),
            reason: "the mass matrix is singular".into(),
        })?;
    let g = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(ga));
    let w = match weighting {
        Weighting::ModelBased => m_hat.clone(),
        Weighting::Constant => DMatrix::identity(n, n),
    };
    let x = DMatrix::identity(n, n) * (1.0 - gamma) - w * g * m_inv;
    Ok(x.singular_values().max())
}

/// The acceleration diagnostic: `ρ = max_k ‖(1 − γ)I − W Γ_a M⁻¹‖₂` along
/// `q_d(t_k)` of `reference`, with `M̂` from `estimate` and `M` from `truth`
/// (both via [`crba`]). The law's signal must be
/// [`LearningSignal::Acceleration`].
pub fn acceleration_diagnostic(
    law: &LearningLaw,
    estimate: &Model,
    truth: &Model,
    reference: &Reference,
) -> Result<Diagnostic> {
    let dof = reference.dof();
    law.validate(dof)?;
    let ga = match &law.signal {
        LearningSignal::Acceleration { ga } => ga,
        other => {
            return Err(Error::InvalidParameter {
                name: "signal".into(),
                reason: format!(
                    "the acceleration diagnostic fits the acceleration signal, not `{}` \
                     (use linearised_loop_diagnostic)",
                    other.name()
                ),
            })
        }
    };
    for (name, m) in [("estimate model", estimate), ("true model", truth)] {
        if m.dof() != dof {
            return Err(Error::DimensionMismatch {
                argument: name,
                expected: dof,
                found: m.dof(),
            });
        }
    }
    let (mut de, mut dt) = (Data::new(estimate), Data::new(truth));
    let (mut rho, mut worst) = (f64::NEG_INFINITY, 0);
    // Eq. 3 relates u[k] to the acceleration it drives at t_k⁺ (lead 0);
    // with another lead the learning reads an acceleration that u[k] does
    // not drive directly, and eq. 3 says nothing.
    let caveat = (law.lead != 0).then(|| {
        format!(
            "paper eq. 3 assumes lead 0 (u[k] drives q̈(t_k⁺)); with lead {} it does not \
             apply and no contraction is guaranteed",
            law.lead
        )
    });
    for k in 0..reference.grid().samples() {
        let q = reference.q().sample(k);
        let m_hat = crba(estimate, &mut de, q)?.clone();
        let m = crba(truth, &mut dt, q)?;
        let r = acceleration_factor(&m_hat, m, ga, law.gamma, law.weighting)?;
        if r > rho {
            rho = r;
            worst = k;
        }
    }
    Ok(Diagnostic {
        kind: DiagnosticKind::Acceleration,
        value: rho,
        worst_time: Some(reference.grid().time(worst)),
        joints: Vec::new(),
        predicts_divergence: caveat.is_none() && rho >= 1.0,
        predicts_convergence: caveat.is_none() && rho < 1.0,
        monotone: caveat.is_none() && rho < 1.0,
        caveat,
        verdict: None,
    })
}

/// The per-joint error dynamics under computed-torque PD feedback with a
/// good estimate and zero-order hold at step `h` (s):
///
/// ```text
/// ë(t) = −K_p e_k − K_d ė_k − v_k   on [t_k, t_{k+1})   (e = q_d − q)
/// x_{k+1} = A_d x_k + B_d v_k,   x = (e, ė),
/// A_d = [[1 − K_p h²/2, h − K_d h²/2], [−K_p h, 1 − K_d h]],
/// B_d = −(h²/2, h)
/// ```
///
/// (exact: the acceleration is constant over each step), `v` the learned
/// acceleration `M̂⁻¹u*`. `q̈_d(t) − q̈_d(t_k)` is a repeating disturbance
/// and drops out of the learning dynamics. With the signal `C_L x`,
/// `C_L = (Γ_p, Γ_d)`, and lead `L`, the lifted learning matrix is
/// `(1 − γ)I + G`, `G[k][i] = C_L A_d^{k+L−1−i} B_d` (`i ≤ k + L − 1`); for
/// `L = 1` it is lower-triangular Toeplitz with diagonal
/// `1 − γ + C_L B_d = 1 − γ − Γ_d h − Γ_p h²/2`. Returns `(A_d, B_d)`.
pub fn discrete_error_model(kp: f64, kd: f64, h: f64) -> ([[f64; 2]; 2], [f64; 2]) {
    let h2 = 0.5 * h * h;
    (
        [[1.0 - kp * h2, h - kd * h2], [-kp * h, 1.0 - kd * h]],
        [-h2, -h],
    )
}

/// Frequencies of the sweep over `(0, π/h]`, rad/s: log-spaced from
/// `10⁻⁶ π/h`, plus a linear grid.
fn sweep(h: f64) -> impl Iterator<Item = f64> {
    let top = std::f64::consts::PI / h;
    let n = 4000;
    let log = (0..=n).map(move |i| top * 10f64.powf(-6.0 + 6.0 * i as f64 / n as f64));
    let lin = (1..=n).map(move |i| top * i as f64 / n as f64);
    log.chain(lin)
}

/// The discrete factor `|1 − γ + z^lead C_L (zI − A_d)⁻¹ B_d|` at
/// `z = e^{jωh}`.
fn discrete_factor(
    a: &[[f64; 2]; 2],
    b: &[f64; 2],
    c: [f64; 2],
    gamma: f64,
    lead: usize,
    w: f64,
    h: f64,
) -> f64 {
    symbol(a, b, c, gamma, lead, Complex::new(0.0, w * h).exp())
}

/// `|1 − γ + z^lead C_L (zI − A_d)⁻¹ B_d|` at a complex `z`.
fn symbol(
    a: &[[f64; 2]; 2],
    b: &[f64; 2],
    c: [f64; 2],
    gamma: f64,
    lead: usize,
    z: Complex<f64>,
) -> f64 {
    let det = (z - a[0][0]) * (z - a[1][1]) - a[0][1] * a[1][0];
    // adj(zI − A) B
    let x0 = (z - a[1][1]) * b[0] + a[0][1] * b[1];
    let x1 = a[1][0] * b[0] + (z - a[0][0]) * b[1];
    let p = (x0 * c[0] + x1 * c[1]) / det;
    (Complex::new(1.0 - gamma, 0.0) + z.powu(lead as u32) * p).norm()
}

/// Spectral radius of the 2×2 matrix `a`.
fn spectral_radius_2x2(a: &[[f64; 2]; 2]) -> f64 {
    let tr = a[0][0] + a[1][1];
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    let disc = Complex::new(tr * tr - 4.0 * det, 0.0).sqrt();
    let l1 = (Complex::new(tr, 0.0) + disc) * 0.5;
    let l2 = (Complex::new(tr, 0.0) - disc) * 0.5;
    l1.norm().max(l2.norm())
}

/// `(lower, upper)` bounds on the spectral radius of the lifted learning
/// matrix for lead `lead` (see [`JointFactor::spectral_radius_bounds`]).
fn lifted_spectral_bounds(
    a: &[[f64; 2]; 2],
    b: &[f64; 2],
    c: [f64; 2],
    gamma: f64,
    lead: usize,
) -> (f64, f64) {
    // Markov parameter C_L A^m B.
    let markov = |m: usize| {
        let mut x = *b;
        for _ in 0..m {
            x = [
                a[0][0] * x[0] + a[0][1] * x[1],
                a[1][0] * x[0] + a[1][1] * x[1],
            ];
        }
        c[0] * x[0] + c[1] * x[1]
    };
    match lead {
        0 => ((1.0 - gamma).abs(), (1.0 - gamma).abs()),
        1 => {
            let d = (1.0 - gamma + markov(0)).abs();
            (d, d)
        }
        _ => {
            let lower = (1.0 - gamma + markov(lead - 1)).abs();
            // s ranges over (ρ(A), 10⁴·max(ρ(A), 1)], log-spaced: close to
            // ρ(A) the poles dominate, far out the super-diagonals (∝ s^{L−1}).
            let rho_a = spectral_radius_2x2(a).max(1e-12);
            let (s_lo, s_hi) = (rho_a * (1.0 + 1e-6), 1e4 * rho_a.max(1.0));
            let mut upper = f64::INFINITY;
            let n_s = 120;
            let n_w = 1500;
            for i in 0..=n_s {
                let s = s_lo * (s_hi / s_lo).powf(i as f64 / n_s as f64);
                let mut sup = 0.0f64;
                for k in 0..=n_w {
                    let theta = std::f64::consts::PI * k as f64 / n_w as f64;
                    let z = Complex::from_polar(s, theta);
                    sup = sup.max(symbol(a, b, c, gamma, lead, z));
                    if sup >= upper {
                        break;
                    }
                }
                upper = upper.min(sup);
            }
            (lower, upper.max(lower))
        }
    }
}

/// The continuous factor `|1 − γ − (Γ_p + jωΓ_d)/(K_p − ω² + jωK_d)|`.
fn continuous_factor(gp: f64, gd: f64, kp: f64, kd: f64, gamma: f64, w: f64) -> f64 {
    let num = Complex::new(gp, w * gd);
    let den = Complex::new(kp - w * w, w * kd);
    (Complex::new(1.0 - gamma, 0.0) - num / den).norm()
}

/// Per-joint factors of the linearised loop ([`discrete_error_model`]) for
/// gains `gp` (1/s²), `gd` (1/s), feedback `kp` (1/s²), `kd` (1/s), all
/// finite and `kp, kd ≥ 0`, `gamma ∈ [0, 1)`, step `h > 0` (s).
pub fn joint_loop_factor(
    joint: usize,
    gp: f64,
    gd: f64,
    kp: f64,
    kd: f64,
    gamma: f64,
    lead: usize,
    h: f64,
) -> Result<JointFactor> {
    for (name, v) in [("gp", gp), ("gd", gd), ("kp", kp), ("kd", kd)] {
        if !v.is_finite() || ((name == "kp" || name == "kd") && v < 0.0) {
            return Err(Error::InvalidParameter {
                name: name.into(),
                reason: format!("joint {}: {v} is not admissible", joint + 1),
            });
        }
    }
    if !(h.is_finite() && h > 0.0) {
        return Err(Error::InvalidParameter {
            name: "h".into(),
            reason: format!("the step must be positive, got {h}"),
        });
    }
    let (a, b) = discrete_error_model(kp, kd, h);
    let c = [gp, gd];
    let cb = c[0] * b[0] + c[1] * b[1];
    let asymptotic = match lead {
        0 => Some((1.0 - gamma).abs()),
        1 => Some((1.0 - gamma + cb).abs()),
        _ => None,
    };
    let mut spectral_radius_bounds = lifted_spectral_bounds(&a, &b, c, gamma, lead);
    let (mut md, mut wd, mut mc, mut wc) = (0.0f64, 0.0, 0.0f64, 0.0);
    for w in sweep(h) {
        let f = discrete_factor(&a, &b, c, gamma, lead, w, h);
        if f > md {
            (md, wd) = (f, w);
        }
        let f = continuous_factor(gp, gd, kp, kd, gamma, w);
        if f > mc {
            (mc, wc) = (f, w);
        }
    }
    // With a stable loop, s = 1 is one of the admissible scalings: the
    // finer unit-circle sweep's factor bounds the spectral radius too.
    if lead >= 2 && spectral_radius_2x2(&a) < 1.0 {
        let (lo, hi) = spectral_radius_bounds;
        spectral_radius_bounds = (lo, hi.min(md).max(lo));
    }
    Ok(JointFactor {
        joint,
        asymptotic,
        spectral_radius_bounds,
        monotone_factor: md,
        monotone_omega: wd,
        continuous_factor: mc,
        continuous_omega: wc,
    })
}

/// The linearised-loop diagnostic for a D or PD law: per joint
/// [`joint_loop_factor`] with feedback gains `kp`, `kd` (len `dof`, the
/// computed-torque `K_p` in 1/s², `K_d` in 1/s) and step `h` (s). Assumes
/// the learned term acts as an acceleration (model-based weighting with a
/// good estimate; with constant weighting pass gains divided by the joint's
/// inertia).
pub fn linearised_loop_diagnostic(
    law: &LearningLaw,
    kp: &[f64],
    kd: &[f64],
    h: f64,
) -> Result<Diagnostic> {
    let dof = kp.len();
    law.validate(dof)?;
    check_vec("kd", kd, dof)?;
    let zeros = vec![0.0; dof];
    let (gp, gd) = match &law.signal {
        LearningSignal::D { gd } => (&zeros, gd),
        LearningSignal::Pd { gp, gd } => (gp, gd),
        LearningSignal::Acceleration { .. } => {
            return Err(Error::InvalidParameter {
                name: "signal".into(),
                reason: "the linearised-loop diagnostic fits D and PD signals; use \
                         acceleration_diagnostic for the acceleration signal"
                    .into(),
            })
        }
    };
    let joints = (0..dof)
        .map(|j| joint_loop_factor(j, gp[j], gd[j], kp[j], kd[j], law.gamma, law.lead, h))
        .collect::<Result<Vec<_>>>()?;
    let lower = joints
        .iter()
        .map(|j| j.spectral_radius_bounds.0)
        .fold(0.0, f64::max);
    let upper = joints
        .iter()
        .map(|j| j.spectral_radius_bounds.1)
        .fold(0.0, f64::max);
    let mono = joints.iter().map(|j| j.monotone_factor).fold(0.0, f64::max);
    let predicts_divergence = lower > 1.0 + 1e-12;
    Ok(Diagnostic {
        kind: DiagnosticKind::LinearisedLoop,
        value: if predicts_divergence { lower } else { upper },
        worst_time: None,
        predicts_divergence,
        predicts_convergence: upper < 1.0,
        monotone: mono < 1.0,
        caveat: None,
        joints,
        verdict: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn d_type_lead_one_diagonal_is_one_minus_gd_h() {
        let f = joint_loop_factor(0, 0.0, 50.0, 100.0, 20.0, 0.0, 1, 1e-3).unwrap();
        assert!((f.asymptotic.unwrap() - (1.0 - 50.0 * 1e-3)).abs() < 1e-15);
        let f = joint_loop_factor(0, 0.0, 50.0, 100.0, 20.0, 0.2, 0, 1e-3).unwrap();
        assert_eq!(
            f.asymptotic,
            Some(0.8),
            "without lead only the forgetting acts"
        );
    }

    #[test]
    fn acceleration_factor_closed_form() {
        // Exact estimate, model-based weighting: ‖(1−γ−Γ)I‖ = |1 − γ − Γ|.
        let m = DMatrix::from_row_slice(2, 2, &[2.0, 0.3, 0.3, 1.0]);
        let r = acceleration_factor(&m, &m, &[0.7, 0.7], 0.1, Weighting::ModelBased).unwrap();
        assert!((r - 0.2).abs() < 1e-12);
        // Constant weighting on a diagonal M: max |1 − Γ/m_jj|.
        let m = DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 0.0, 0.5]);
        let r = acceleration_factor(&m, &m, &[1.0, 1.0], 0.0, Weighting::Constant).unwrap();
        assert!((r - 1.0).abs() < 1e-12, "joint 2: |1 − 1/0.5| = 1");
        let singular = DMatrix::zeros(2, 2);
        assert!(acceleration_factor(&m, &singular, &[1.0; 2], 0.0, Weighting::Constant).is_err());
    }
}
