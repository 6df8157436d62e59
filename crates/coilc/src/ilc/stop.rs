//! Stop rules: when a trial ends (docs/discrete-time.md: the rules, braking, stop reasons).
//!
//! The three methods share one update law and differ only here:
//! standard ILC never stops early, BEA stops when `‖y − y_d‖₂ = ε` (paper
//! eq. 7), COILC stops when an output reaches its bound (paper eq. 10/14).
//! [`StopRule::margin`] is the continuous function of the state whose first
//! zero is the stop time; a simulator brackets and bisects it, a robot
//! driver asks a [`StopMonitor`] once per sample.

use std::fmt;
use std::str::FromStr;

use crate::error::{check_vec, Error, Result};
use crate::ilc::record::StopReason;
use crate::ilc::workspace::Workspace;
use crate::signal::{Reference, Signal};

/// The output box of paper eq. (10), `Y_j^min ≤ y_j ≤ Y_j^max` (rad), with
/// optional joint-velocity bounds (rad/s).
///
/// Velocity bounds are a stop condition for COILC only; for the other
/// methods they are a reported check. All vectors have one entry per
/// joint, 0-based. The fields are private: every box is a checked one
/// ([`ConstraintBox::new`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ConstraintBox {
    q_min: Vec<f64>,
    q_max: Vec<f64>,
    qd_min: Option<Vec<f64>>,
    qd_max: Option<Vec<f64>>,
}

impl ConstraintBox {
    /// Lower position bounds `Y^min`, rad (len `dof`).
    pub fn q_min(&self) -> &[f64] {
        &self.q_min
    }

    /// Upper position bounds `Y^max`, rad (len `dof`).
    pub fn q_max(&self) -> &[f64] {
        &self.q_max
    }

    /// Lower velocity bounds, rad/s (len `dof`), if any.
    pub fn qd_min(&self) -> Option<&[f64]> {
        self.qd_min.as_deref()
    }

    /// Upper velocity bounds, rad/s (len `dof`), if any.
    pub fn qd_max(&self) -> Option<&[f64]> {
        self.qd_max.as_deref()
    }

    /// The same position bounds without velocity bounds.
    pub fn without_velocity_bounds(&self) -> Self {
        Self {
            q_min: self.q_min.clone(),
            q_max: self.q_max.clone(),
            qd_min: None,
            qd_max: None,
        }
    }

    /// A validated box: equal lengths (≥ 1), finite entries, `min < max` per
    /// joint; velocity bounds must come as a pair.
    pub fn new(
        q_min: Vec<f64>,
        q_max: Vec<f64>,
        qd_min: Option<Vec<f64>>,
        qd_max: Option<Vec<f64>>,
    ) -> Result<Self> {
        let b = Self {
            q_min,
            q_max,
            qd_min,
            qd_max,
        };
        b.validate()?;
        Ok(b)
    }

    /// A position-only box (`qd_min = qd_max = None`).
    pub fn positions(q_min: Vec<f64>, q_max: Vec<f64>) -> Result<Self> {
        Self::new(q_min, q_max, None, None)
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.q_min.len()
    }

    /// `true` when the box carries velocity bounds.
    pub fn has_velocity_bounds(&self) -> bool {
        self.qd_min.is_some()
    }

    /// Checks the invariants of [`ConstraintBox::new`] (always `Ok` for a
    /// built box; kept for callers that validate everything they get).
    pub fn validate(&self) -> Result<()> {
        let n = self.q_min.len();
        if n == 0 {
            return Err(Error::InvalidParameter {
                name: "q_min".into(),
                reason: "the constraint box needs at least one joint".into(),
            });
        }
        check_vec("q_min", &self.q_min, n)?;
        check_vec("q_max", &self.q_max, n)?;
        check_pair("q_min", "q_max", &self.q_min, &self.q_max)?;
        match (&self.qd_min, &self.qd_max) {
            (None, None) => Ok(()),
            (Some(lo), Some(hi)) => {
                check_vec("qd_min", lo, n)?;
                check_vec("qd_max", hi, n)?;
                check_pair("qd_min", "qd_max", lo, hi)
            }
            (Some(_), None) | (None, Some(_)) => Err(Error::InvalidParameter {
                name: if self.qd_min.is_some() {
                    "qd_max".into()
                } else {
                    "qd_min".into()
                },
                reason: "velocity bounds come as a pair (qd_min and qd_max)".into(),
            }),
        }
    }

    /// Signed distance of `y_j` to its nearer position bound,
    /// `min(y_j − Y_j^min, Y_j^max − y_j)` (rad; negative outside), and
    /// whether the nearer bound is the upper one. `j < dof` (panics
    /// otherwise, like slice indexing).
    #[inline]
    pub fn position_distance(&self, j: usize, y: f64) -> (f64, bool) {
        let lo = y - self.q_min[j];
        let hi = self.q_max[j] - y;
        if hi < lo {
            (hi, true)
        } else {
            (lo, false)
        }
    }
}

fn check_pair(lo_name: &str, hi_name: &str, lo: &[f64], hi: &[f64]) -> Result<()> {
    for (j, (a, b)) in lo.iter().zip(hi).enumerate() {
        if a >= b {
            return Err(Error::InvalidParameter {
                name: format!("{lo_name}/{hi_name}"),
                reason: format!(
                    "joint {}: lower bound {a} is not below upper bound {b}",
                    j + 1
                ),
            });
        }
    }
    Ok(())
}

/// When a trial is stopped (docs/discrete-time.md). A stop is a normal outcome.
#[derive(Debug, Clone, PartialEq)]
pub enum StopRule {
    /// Standard ILC (paper eq. 2): the trial always runs to `T`. Only a
    /// simulation may do this.
    Never,
    /// BEA (paper eq. 7): stop when `‖y − y_d‖₂ = ε`; `eps` in rad, > 0.
    ErrorBound {
        /// Tube radius `ε`, rad.
        eps: f64,
    },
    /// COILC (paper eqs. 10, 14): stop when some `y_j` reaches `Y_j^min` or
    /// `Y_j^max`, or, if the box has velocity bounds, some `ẏ_j` reaches
    /// its velocity bound, or a constrained point of the arm reaches the
    /// boundary of its workspace region (docs/workspace.md).
    OutputConstraint {
        /// The output box.
        bounds: ConstraintBox,
        /// Workspace constraints ([`Workspace::none`] for the paper's rule).
        workspace: Workspace,
    },
    /// Hardware-safe COILC: stop when the distance `d` to a
    /// position bound satisfies `d ≤ v²/(2·a_max,j) + margin`, `v` the
    /// velocity component *toward* that bound (`max(ẏ_j, 0)` for the upper
    /// bound, `max(−ẏ_j, 0)` for the lower one; moving away contributes no
    /// braking distance, so only the static `margin` remains). Velocity
    /// bounds of the box, if any, also stop the trial as in
    /// [`StopRule::OutputConstraint`]. A workspace constraint stops when its
    /// clearance is at most `Σ_j R_j·(v_j²/(2 a_max,j) + margin)` (m): each
    /// joint's braking distance in the worst direction, mapped by the
    /// constraint's reach ([`Workspace::reach`]).
    Braking {
        /// The output box.
        bounds: ConstraintBox,
        /// Workspace constraints ([`Workspace::none`] for joint bounds only).
        workspace: Workspace,
        /// Deceleration each joint can produce, rad/s² (len `dof`, > 0).
        a_max: Vec<f64>,
        /// Extra distance kept from every bound, rad (≥ 0).
        margin: f64,
    },
}

impl StopRule {
    /// Short name for reports: `never`, `error_bound`, `output_constraint`,
    /// `braking`.
    pub fn name(&self) -> &'static str {
        match self {
            StopRule::Never => "never",
            StopRule::ErrorBound { .. } => "error_bound",
            StopRule::OutputConstraint { .. } => "output_constraint",
            StopRule::Braking { .. } => "braking",
        }
    }

    /// Checks the rule's parameters for a system with `dof` outputs; the
    /// error names the bad field (`eps`, `q_min`, `a_max`, `margin`, …).
    pub fn validate(&self, dof: usize) -> Result<()> {
        match self {
            StopRule::Never => Ok(()),
            StopRule::ErrorBound { eps } => {
                if eps.is_finite() && *eps > 0.0 {
                    Ok(())
                } else {
                    Err(Error::InvalidParameter {
                        name: "eps".into(),
                        reason: format!("the error bound must be positive and finite, got {eps}"),
                    })
                }
            }
            StopRule::OutputConstraint { bounds, workspace } => {
                check_box(bounds, dof)?;
                check_workspace(workspace, dof)
            }
            StopRule::Braking {
                bounds,
                workspace,
                a_max,
                margin,
            } => {
                check_box(bounds, dof)?;
                check_workspace(workspace, dof)?;
                check_vec("a_max", a_max, dof)?;
                if let Some(j) = a_max.iter().position(|a| *a <= 0.0) {
                    return Err(Error::InvalidParameter {
                        name: "a_max".into(),
                        reason: format!(
                            "joint {}: the deceleration must be positive, got {}",
                            j + 1,
                            a_max[j]
                        ),
                    });
                }
                if !(margin.is_finite() && *margin >= 0.0) {
                    return Err(Error::InvalidParameter {
                        name: "margin".into(),
                        reason: format!("the braking margin must be ≥ 0 and finite, got {margin}"),
                    });
                }
                Ok(())
            }
        }
    }

    /// The smallest signed stop margin at one instant and the constraint
    /// that attains it.
    ///
    /// `y` (rad), `yd` = `y_d` (rad) and `ydot` = `ẏ` (rad/s) have one entry
    /// per output. The margin is `> 0` while the trial may go on and `≤ 0`
    /// when the rule fires:
    /// - `Never`: `+∞`, [`StopReason::Completed`];
    /// - `ErrorBound`: `ε − ‖y − y_d‖₂` (rad), [`StopReason::ErrorBound`];
    /// - `OutputConstraint`: `min_j min(y_j − Y_j^min, Y_j^max − y_j)` (rad)
    ///   and, with velocity bounds, `ẏ_j − V_j^min`, `V_j^max − ẏ_j` (rad/s);
    /// - `Braking`: `d_j − v_j²/(2 a_max,j) − margin` per bound (rad), plus
    ///   the velocity bounds;
    /// - both: each workspace constraint's clearance (m; for `Braking`
    ///   less its mapped braking distance), [`StopReason::Workspace`].
    ///
    /// Every term is continuous in `(y, ẏ)`, so the minimum is too and a
    /// bisection on it finds the first crossing. Mixed units (rad against
    /// rad/s) only matter for which term is smallest, not for the sign.
    /// Ties go to the first joint, lower bound before upper. Allocation-free.
    /// The slices must have the rule's `dof` entries ([`StopRule::validate`]);
    /// extra entries are ignored.
    #[inline]
    pub fn margin(&self, y: &[f64], yd: &[f64], ydot: &[f64]) -> (f64, StopReason) {
        match self {
            StopRule::Never => (f64::INFINITY, StopReason::Completed),
            StopRule::ErrorBound { eps } => {
                let mut s = 0.0;
                for (a, b) in y.iter().zip(yd) {
                    let d = a - b;
                    s += d * d;
                }
                (eps - s.sqrt(), StopReason::ErrorBound)
            }
            StopRule::OutputConstraint { bounds, workspace } => {
                let mut best = (f64::INFINITY, StopReason::Completed);
                for (j, &yj) in y.iter().enumerate().take(bounds.dof()) {
                    take_min(&mut best, yj - bounds.q_min[j], StopReason::PositionMin(j));
                    take_min(&mut best, bounds.q_max[j] - yj, StopReason::PositionMax(j));
                }
                velocity_terms(bounds, ydot, &mut best);
                workspace.fold_margin(y, ydot, None, &mut best);
                best
            }
            StopRule::Braking {
                bounds,
                workspace,
                a_max,
                margin,
            } => {
                let mut best = (f64::INFINITY, StopReason::Completed);
                for (((j, &yj), &vj), &aj) in
                    y.iter().enumerate().zip(ydot).zip(a_max).take(bounds.dof())
                {
                    let two_a = 2.0 * aj;
                    let up = vj.max(0.0);
                    let down = (-vj).max(0.0);
                    take_min(
                        &mut best,
                        yj - bounds.q_min[j] - down * down / two_a - margin,
                        StopReason::Braking(j),
                    );
                    take_min(
                        &mut best,
                        bounds.q_max[j] - yj - up * up / two_a - margin,
                        StopReason::Braking(j),
                    );
                }
                velocity_terms(bounds, ydot, &mut best);
                workspace.fold_margin(y, ydot, Some((a_max, *margin)), &mut best);
                best
            }
        }
    }
}

impl fmt::Display for StopRule {
    /// The rule as a report line, e.g. `error_bound (eps = 0.1 rad)`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StopRule::Never => f.write_str("never"),
            StopRule::ErrorBound { eps } => write!(f, "error_bound (eps = {eps} rad)"),
            StopRule::OutputConstraint { bounds, workspace } => {
                write!(
                    f,
                    "output_constraint ({} joints, velocity bounds: {}",
                    bounds.dof(),
                    if bounds.has_velocity_bounds() {
                        "yes"
                    } else {
                        "no"
                    }
                )?;
                write_workspace(f, workspace)?;
                f.write_str(")")
            }
            StopRule::Braking {
                a_max,
                margin,
                workspace,
                ..
            } => {
                write!(
                    f,
                    "braking (a_max = {a_max:?} rad/s^2, margin = {margin} rad"
                )?;
                write_workspace(f, workspace)?;
                f.write_str(")")
            }
        }
    }
}

fn write_workspace(f: &mut fmt::Formatter<'_>, workspace: &Workspace) -> fmt::Result {
    for (i, c) in workspace.constraints().enumerate() {
        f.write_str(if i == 0 { ", workspace: " } else { ", " })?;
        write!(f, "{}", c.tag())?;
    }
    Ok(())
}

fn check_workspace(workspace: &Workspace, dof: usize) -> Result<()> {
    if workspace.is_empty() || workspace.dof() == dof {
        Ok(())
    } else {
        Err(Error::DimensionMismatch {
            argument: "workspace joints",
            expected: dof,
            found: workspace.dof(),
        })
    }
}

fn check_box(bounds: &ConstraintBox, dof: usize) -> Result<()> {
    bounds.validate()?;
    if bounds.dof() != dof {
        return Err(Error::DimensionMismatch {
            argument: "q_min",
            expected: dof,
            found: bounds.dof(),
        });
    }
    Ok(())
}

#[inline]
pub(crate) fn take_min(best: &mut (f64, StopReason), m: f64, reason: StopReason) {
    // `!(m >= best)` also lets a NaN margin through, so a NaN state stops.
    if m < best.0 || (m.is_nan() && !best.0.is_nan()) {
        *best = (m, reason);
    }
}

#[inline]
fn velocity_terms(bounds: &ConstraintBox, ydot: &[f64], best: &mut (f64, StopReason)) {
    if let (Some(lo), Some(hi)) = (&bounds.qd_min, &bounds.qd_max) {
        for (j, &vj) in ydot.iter().enumerate().take(bounds.dof()) {
            take_min(best, vj - lo[j], StopReason::VelocityMin(j));
            take_min(best, hi[j] - vj, StopReason::VelocityMax(j));
        }
    }
}

/// The answer of a [`StopMonitor`] for one sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// The trial may go on.
    Continue,
    /// Stop the trial now, for this reason.
    Stop(StopReason),
}

/// Per-sample stop check for a robot's control loop.
///
/// Owns its rule and a copy of the desired positions, so `check` touches no
/// shared state, allocates nothing and dispatches by `match` only.
#[derive(Debug, Clone)]
pub struct StopMonitor {
    rule: StopRule,
    yd: Signal,
}

impl StopMonitor {
    /// A monitor for `rule` along `reference` (only `reference.q` is used,
    /// by the BEA rule). Validates the rule for the reference's `dof`.
    pub fn new(rule: &StopRule, reference: &Reference) -> Result<Self> {
        rule.validate(reference.dof())?;
        Ok(Self {
            rule: rule.clone(),
            yd: reference.q().clone(),
        })
    }

    /// The rule this monitor applies.
    pub fn rule(&self) -> &StopRule {
        &self.rule
    }

    /// Number of outputs.
    pub fn dof(&self) -> usize {
        self.yd.dof()
    }

    /// The stop margin at grid sample `k` ([`StopRule::margin`] with
    /// `y_d = reference.q[k]`). `y` (rad) and `ydot` (rad/s) have len `dof`,
    /// `k ≤ N`. Errors are [`Error::DimensionMismatch`] (argument `y`,
    /// `ydot`, or `k` with `expected` = number of samples), which allocate
    /// nothing.
    #[inline]
    pub fn margin(&self, k: usize, y: &[f64], ydot: &[f64]) -> Result<(f64, StopReason)> {
        let n = self.yd.dof();
        if y.len() != n {
            return Err(Error::DimensionMismatch {
                argument: "y",
                expected: n,
                found: y.len(),
            });
        }
        if ydot.len() != n {
            return Err(Error::DimensionMismatch {
                argument: "ydot",
                expected: n,
                found: ydot.len(),
            });
        }
        if k >= self.yd.samples() {
            return Err(Error::DimensionMismatch {
                argument: "k",
                expected: self.yd.samples(),
                found: k,
            });
        }
        Ok(self.rule.margin(y, self.yd.sample(k), ydot))
    }

    /// Continue or stop at grid sample `k`, given the measured output `y`
    /// (rad) and its velocity `ydot` (rad/s), both len `dof`: stop when the
    /// margin is `≤ 0` (or NaN). A non-finite entry of `y` or `ydot` stops
    /// under every rule ([`StopReason::NonFinite`] naming the joint): a
    /// state the monitor cannot judge never lets the arm go on (BEA's norm,
    /// a position-only box or a braking distance would otherwise ignore a
    /// NaN velocity). Allocation-free.
    #[inline]
    pub fn check(&self, k: usize, y: &[f64], ydot: &[f64]) -> Result<Verdict> {
        let (m, reason) = self.margin(k, y, ydot)?;
        if let Some(j) = first_non_finite(y, ydot) {
            return Ok(Verdict::Stop(StopReason::NonFinite(j)));
        }
        Ok(if m > 0.0 {
            Verdict::Continue
        } else {
            Verdict::Stop(reason)
        })
    }

    /// [`StopMonitor::check`] for a sampled loop that must stop *before* a
    /// measured sample leaves the box: for the COILC and braking rules it
    /// also stops when the state predicted one step `h` (s) ahead,
    /// `y + h·ẏ + ½h²·ÿ` and `ẏ + h·ÿ`, would reach the rule's boundary
    /// (the reason is the predicted crossing's). `yddot` (rad/s², len
    /// `dof`) is the last measured or estimated acceleration; `ahead`
    /// (len `2·dof`) is scratch. Standard ILC and BEA ignore the
    /// prediction. A non-finite `yddot` (or prediction) stops.
    /// Allocation-free.
    #[inline]
    pub fn check_ahead(
        &self,
        k: usize,
        y: &[f64],
        ydot: &[f64],
        yddot: &[f64],
        h: f64,
        ahead: &mut [f64],
    ) -> Result<Verdict> {
        let now = self.check(k, y, ydot)?;
        let n = self.dof();
        if now != Verdict::Continue
            || !matches!(
                self.rule,
                StopRule::OutputConstraint { .. } | StopRule::Braking { .. }
            )
        {
            return Ok(now);
        }
        if yddot.len() != n {
            return Err(Error::DimensionMismatch {
                argument: "yddot",
                expected: n,
                found: yddot.len(),
            });
        }
        if ahead.len() != 2 * n {
            return Err(Error::DimensionMismatch {
                argument: "ahead",
                expected: 2 * n,
                found: ahead.len(),
            });
        }
        let (py, pv) = ahead.split_at_mut(n);
        for j in 0..n {
            py[j] = y[j] + h * ydot[j] + 0.5 * h * h * yddot[j];
            pv[j] = ydot[j] + h * yddot[j];
        }
        let (py, pv) = (&*py, &*pv);
        if let Some(j) = first_non_finite(py, pv) {
            return Ok(Verdict::Stop(StopReason::NonFinite(j)));
        }
        let (m, reason) = self.margin(k, py, pv)?;
        Ok(if m > 0.0 {
            Verdict::Continue
        } else {
            Verdict::Stop(reason)
        })
    }
}

/// The first joint whose `y` or `ẏ` is NaN or infinite.
#[inline]
fn first_non_finite(y: &[f64], ydot: &[f64]) -> Option<usize> {
    y.iter()
        .zip(ydot)
        .position(|(a, b)| !(a.is_finite() && b.is_finite()))
}

/// The learning methods: the paper's three and the braking-safe form of
/// COILC. A method *is* a stop rule ([`StopRule::method`]); the update law
/// is the same for all of them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Method {
    /// Standard ILC, paper eq. 2: never stops early ([`StopRule::Never`]).
    Standard,
    /// Bounded-Error Algorithm, paper §2.2: stops at `‖e‖₂ = ε`
    /// ([`StopRule::ErrorBound`]).
    Bea,
    /// Constrained Output ILC, paper §3: stops at the output box
    /// ([`StopRule::OutputConstraint`]).
    Coilc,
    /// COILC for hardware: stops while the arm can still brake to rest
    /// inside the box ([`StopRule::Braking`]).
    CoilcBraking,
}

impl Method {
    /// The paper's three, in its order.
    pub const ALL: [Method; 3] = [Method::Standard, Method::Bea, Method::Coilc];

    /// Every method, the paper's three first.
    pub const EVERY: [Method; 4] = [
        Method::Standard,
        Method::Bea,
        Method::Coilc,
        Method::CoilcBraking,
    ];

    /// `"standard"`, `"bea"`, `"coilc"` or `"coilc_braking"`: the name used
    /// in files, folders and JSON keys.
    pub fn as_str(&self) -> &'static str {
        match self {
            Method::Standard => "standard",
            Method::Bea => "bea",
            Method::Coilc => "coilc",
            Method::CoilcBraking => "coilc_braking",
        }
    }

    /// The method's stop rule: `Never`, `ErrorBound { eps }` (rad) or
    /// `OutputConstraint { bounds }` (velocity bounds included when the box
    /// has them). Validates what the method uses (`eps` for BEA, the box for
    /// COILC). The braking rule needs a deceleration bound per joint, so
    /// [`Method::CoilcBraking`] is refused here: build it with
    /// [`StopRule::braking_for`].
    pub fn stop_rule(&self, bounds: &ConstraintBox, eps: f64) -> Result<StopRule> {
        let rule = match self {
            Method::Standard => StopRule::Never,
            Method::Bea => StopRule::ErrorBound { eps },
            Method::Coilc => StopRule::OutputConstraint {
                bounds: bounds.clone(),
                workspace: Workspace::none(),
            },
            Method::CoilcBraking => {
                return Err(Error::InvalidParameter {
                    name: "method".into(),
                    reason: "coilc_braking needs a deceleration bound per joint; \
                             build StopRule::Braking { bounds, a_max, margin }"
                        .into(),
                })
            }
        };
        rule.validate(bounds.dof())?;
        Ok(rule)
    }
}

impl StopRule {
    /// The method this rule implements: `Never` → standard ILC,
    /// `ErrorBound` → BEA, `OutputConstraint` → COILC, `Braking` → COILC
    /// with braking.
    pub fn method(&self) -> Method {
        match self {
            StopRule::Never => Method::Standard,
            StopRule::ErrorBound { .. } => Method::Bea,
            StopRule::OutputConstraint { .. } => Method::Coilc,
            StopRule::Braking { .. } => Method::CoilcBraking,
        }
    }

    /// The output box the rule stops on, if it has one.
    pub fn bounds(&self) -> Option<&ConstraintBox> {
        match self {
            StopRule::Never | StopRule::ErrorBound { .. } => None,
            StopRule::OutputConstraint { bounds, .. } | StopRule::Braking { bounds, .. } => {
                Some(bounds)
            }
        }
    }

    /// The workspace constraints the rule stops on (empty for standard ILC,
    /// BEA and the joint-space COILC rules).
    pub fn workspace(&self) -> &Workspace {
        static NONE: Workspace = Workspace::none();
        match self {
            StopRule::Never | StopRule::ErrorBound { .. } => &NONE,
            StopRule::OutputConstraint { workspace, .. } | StopRule::Braking { workspace, .. } => {
                workspace
            }
        }
    }

    /// The same COILC or braking rule, stopping also on `workspace`
    /// (resolved on a model with the rule's `dof`). Standard ILC and BEA
    /// have no constraint to add it to: an error, so that a workspace
    /// constraint is never silently ignored.
    pub fn with_workspace(self, workspace: Workspace) -> Result<Self> {
        let rule = match self {
            StopRule::OutputConstraint { bounds, .. } => {
                StopRule::OutputConstraint { bounds, workspace }
            }
            StopRule::Braking {
                bounds,
                a_max,
                margin,
                ..
            } => StopRule::Braking {
                bounds,
                workspace,
                a_max,
                margin,
            },
            other => {
                return Err(Error::InvalidParameter {
                    name: "workspace".into(),
                    reason: format!(
                        "the {} rule does not stop on constraints; workspace constraints apply \
                         to coilc and coilc_braking",
                        other.method()
                    ),
                })
            }
        };
        if let Some(b) = rule.bounds() {
            check_workspace(rule.workspace(), b.dof())?;
        }
        Ok(rule)
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Method {
    type Err = Error;
    /// Parses `standard`, `bea`, `coilc` or `coilc_braking`
    /// (case-insensitive; `-` for `_` accepted).
    fn from_str(s: &str) -> Result<Self> {
        match s.to_ascii_lowercase().replace('-', "_").as_str() {
            "standard" => Ok(Method::Standard),
            "bea" => Ok(Method::Bea),
            "coilc" => Ok(Method::Coilc),
            "coilc_braking" => Ok(Method::CoilcBraking),
            _ => Err(Error::InvalidParameter {
                name: "method".into(),
                reason: format!("`{s}` is not one of standard, bea, coilc, coilc_braking"),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::signal::TimeGrid;

    fn box2() -> ConstraintBox {
        ConstraintBox::new(
            vec![-1.0, 0.0],
            vec![1.0, 2.0],
            Some(vec![-3.0, -3.0]),
            Some(vec![3.0, 3.0]),
        )
        .unwrap()
    }

    #[test]
    fn box_validation_names_the_field() {
        let e = ConstraintBox::positions(vec![0.0, 1.0], vec![1.0, 1.0]).unwrap_err();
        assert!(e.to_string().contains("joint 2"), "{e}");
        let e = ConstraintBox::positions(vec![0.0], vec![1.0, 2.0]).unwrap_err();
        assert!(matches!(
            e,
            Error::DimensionMismatch {
                argument: "q_max",
                ..
            }
        ));
        let e = ConstraintBox::new(vec![0.0], vec![1.0], Some(vec![-1.0]), None).unwrap_err();
        assert!(e.to_string().contains("qd_max"), "{e}");
        let e = ConstraintBox::positions(vec![f64::NAN], vec![1.0]).unwrap_err();
        assert!(matches!(
            e,
            Error::NonFinite {
                argument: "q_min",
                index: 0
            }
        ));
    }

    #[test]
    fn margins_have_the_right_sign_and_reason() {
        let b = box2();
        let r = StopRule::OutputConstraint {
            bounds: b.clone(),
            workspace: crate::ilc::Workspace::none(),
        };
        // Joint 2 is 0.25 from its upper bound; everything else farther.
        let (m, why) = r.margin(&[0.0, 1.75], &[0.0, 0.0], &[0.0, 0.0]);
        assert!((m - 0.25).abs() < 1e-15);
        assert_eq!(why, StopReason::PositionMax(1));
        // Joint 1 beyond its lower bound: negative margin.
        let (m, why) = r.margin(&[-1.1, 1.0], &[0.0, 0.0], &[0.0, 0.0]);
        assert!((m + 0.1).abs() < 1e-12);
        assert_eq!(why, StopReason::PositionMin(0));
        // Velocity bound of joint 1 is the closest.
        let (m, why) = r.margin(&[0.0, 1.0], &[0.0, 0.0], &[-2.9, 0.0]);
        assert!((m - 0.1).abs() < 1e-12);
        assert_eq!(why, StopReason::VelocityMin(0));
        let (_, why) = r.margin(&[0.0, 1.0], &[0.0, 0.0], &[0.0, 3.2]);
        assert_eq!(why, StopReason::VelocityMax(1));

        let bea = StopRule::ErrorBound { eps: 0.5 };
        let (m, why) = bea.margin(&[0.3, 0.4], &[0.0, 0.0], &[9.0, 9.0]);
        assert!(m.abs() < 1e-15, "3-4-5 triangle: ‖e‖ = 0.5 = ε");
        assert_eq!(why, StopReason::ErrorBound);

        let (m, why) = StopRule::Never.margin(&[1e9], &[0.0], &[1e9]);
        assert!(m > 0.0 && why == StopReason::Completed);
    }

    #[test]
    fn braking_distance_closed_form() {
        let b = ConstraintBox::positions(vec![-1.0], vec![1.0]).unwrap();
        let r = StopRule::Braking {
            workspace: crate::ilc::Workspace::none(),
            bounds: b,
            a_max: vec![2.0],
            margin: 0.05,
        };
        // Toward the upper bound at 1 rad/s: 0.5 − 1/(2·2) − 0.05 = 0.2.
        let (m, why) = r.margin(&[0.5], &[0.0], &[1.0]);
        assert!((m - 0.2).abs() < 1e-15);
        assert_eq!(why, StopReason::Braking(0));
        // Moving away from the upper bound: braking distance counts only
        // toward the lower bound, 1.5 − 0.25 − 0.05 = 1.2 > 0.45.
        let (m, _) = r.margin(&[0.5], &[0.0], &[-1.0]);
        assert!((m - 0.45).abs() < 1e-15);
        // Continuity across v = 0.
        let (a, _) = r.margin(&[0.5], &[0.0], &[1e-9]);
        let (c, _) = r.margin(&[0.5], &[0.0], &[-1e-9]);
        assert!((a - c).abs() < 1e-12);
    }

    #[test]
    fn braking_fires_before_the_bound_when_moving_toward_it() {
        let b = ConstraintBox::positions(vec![-1.0], vec![1.0]).unwrap();
        let coilc = StopRule::OutputConstraint {
            bounds: b.clone(),
            workspace: crate::ilc::Workspace::none(),
        };
        let brake = StopRule::Braking {
            workspace: crate::ilc::Workspace::none(),
            bounds: b,
            a_max: vec![4.0],
            margin: 0.0,
        };
        // Constant velocity 2 rad/s toward q_max = 1 from 0: COILC fires at
        // t = 0.5 s, braking when 1 − 2t = 4/8, i.e. t = 0.25 s.
        let first = |r: &StopRule| {
            (0..=1000)
                .map(|i| i as f64 * 1e-3)
                .find(|t| r.margin(&[2.0 * t], &[0.0], &[2.0]).0 <= 0.0)
                .unwrap()
        };
        let (tc, tb) = (first(&coilc), first(&brake));
        assert!((tc - 0.5).abs() < 1.5e-3, "{tc}");
        assert!((tb - 0.25).abs() < 1.5e-3, "{tb}");
        assert!(tb < tc);
    }

    #[test]
    fn monitor_checks_lengths_and_uses_sample_k() {
        let grid = TimeGrid::new(0.1, 2).unwrap();
        let q = Signal::from_vec(1, vec![0.0, 1.0, 2.0]).unwrap();
        let reference = Reference::new(grid, q, Signal::zeros(3, 1), Signal::zeros(3, 1)).unwrap();
        let m = StopMonitor::new(&StopRule::ErrorBound { eps: 0.5 }, &reference).unwrap();
        assert_eq!(m.check(1, &[1.2], &[0.0]).unwrap(), Verdict::Continue);
        assert_eq!(
            m.check(2, &[1.2], &[0.0]).unwrap(),
            Verdict::Stop(StopReason::ErrorBound)
        );
        assert!(matches!(
            m.check(3, &[1.2], &[0.0]),
            Err(Error::DimensionMismatch { argument: "k", .. })
        ));
        assert!(matches!(
            m.check(0, &[1.2, 0.0], &[0.0]),
            Err(Error::DimensionMismatch { argument: "y", .. })
        ));
        assert_eq!(
            m.check(0, &[f64::NAN], &[0.0]).unwrap(),
            Verdict::Stop(StopReason::NonFinite(0)),
            "a NaN state stops the arm"
        );
        let bad = StopRule::ErrorBound { eps: -1.0 };
        assert!(StopMonitor::new(&bad, &reference)
            .unwrap_err()
            .to_string()
            .contains("eps"));
    }

    #[test]
    fn methods_build_their_rules() {
        let b = box2();
        assert_eq!(
            Method::Standard.stop_rule(&b, 0.1).unwrap(),
            StopRule::Never
        );
        assert_eq!(
            Method::Bea.stop_rule(&b, 0.1).unwrap(),
            StopRule::ErrorBound { eps: 0.1 }
        );
        assert_eq!(
            Method::Coilc.stop_rule(&b, 0.1).unwrap().name(),
            "output_constraint"
        );
        assert!(Method::Bea.stop_rule(&b, 0.0).is_err());
        for m in Method::EVERY {
            assert_eq!(m.as_str().parse::<Method>().unwrap(), m);
        }
        assert!(Method::CoilcBraking.stop_rule(&b, 0.1).is_err());
        for m in Method::ALL {
            assert_eq!(m.stop_rule(&b, 0.1).unwrap().method(), m);
        }
        assert!("ilc".parse::<Method>().is_err());
    }
}
