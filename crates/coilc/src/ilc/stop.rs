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
        self.margin_lengths(y, ydot)?;
        Ok(self.rule.margin(y, self.yd_at(k)?, ydot))
    }

    /// `y_d[k]`, or the `k` error; without the division `samples()` costs.
    #[inline]
    fn yd_at(&self, k: usize) -> Result<&[f64]> {
        let n = self.yd.dof();
        let row = k
            .checked_mul(n)
            .and_then(|a| self.yd.as_slice().get(a..a.checked_add(n)?));
        row.ok_or_else(|| Error::DimensionMismatch {
            argument: "k",
            expected: self.yd.samples(),
            found: k,
        })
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
        // The errors of `margin`, in its order.
        self.margin_lengths(y, ydot)?;
        let yd = self.yd_at(k)?;
        if let Some(j) = first_non_finite(y, ydot) {
            return Ok(Verdict::Stop(StopReason::NonFinite(j)));
        }
        Ok(self.decide(y, yd, ydot))
    }

    fn margin_lengths(&self, y: &[f64], ydot: &[f64]) -> Result<()> {
        let n = self.yd.dof();
        for (argument, x) in [("y", y), ("ydot", ydot)] {
            if x.len() != n {
                return Err(Error::DimensionMismatch {
                    argument,
                    expected: n,
                    found: x.len(),
                });
            }
        }
        Ok(())
    }

    /// Continue when the margin is `> 0`, else stop for its reason;
    /// lengths checked, values finite.
    #[inline]
    fn decide(&self, y: &[f64], yd: &[f64], ydot: &[f64]) -> Verdict {
        // The box test is exact, so the margin (and its reason) is only
        // needed to stop.
        if self.inside_box(y, ydot) == Some(true) {
            return Verdict::Continue;
        }
        let (m, reason) = self.rule.margin(y, yd, ydot);
        if m > 0.0 {
            Verdict::Continue
        } else {
            Verdict::Stop(reason)
        }
    }

    /// For [`StopRule::OutputConstraint`], whether `(y, ẏ)` lies strictly
    /// inside the box: exactly when its margin is `> 0`, since for floats
    /// `a − b > 0 ⟺ a > b` (subtraction rounds monotonically and is zero
    /// only for `a = b`), so every term `y_j − Y_j^min`, `Y_j^max − y_j`,
    /// `ẏ_j − V_j^min`, `V_j^max − ẏ_j` is positive exactly when its
    /// comparison holds (NaN fails both). One compare per term and no
    /// branch, where the margin keeps a running minimum and its reason.
    /// `None` for the other rules (the margin decides).
    #[inline]
    fn inside_box(&self, y: &[f64], ydot: &[f64]) -> Option<bool> {
        let bounds = self.plain_box()?;
        let mut inside = true;
        for ((v, lo), hi) in y.iter().zip(&bounds.q_min).zip(&bounds.q_max) {
            inside &= (*v > *lo) & (*v < *hi);
        }
        if let (Some(lo), Some(hi)) = (&bounds.qd_min, &bounds.qd_max) {
            for ((v, lo), hi) in ydot.iter().zip(lo).zip(hi) {
                inside &= (*v > *lo) & (*v < *hi);
            }
        }
        Some(inside)
    }

    /// The box of a rule that is nothing but the box
    /// ([`StopRule::OutputConstraint`] without workspace constraints), for
    /// the comparison shortcuts.
    #[inline]
    fn plain_box(&self) -> Option<&ConstraintBox> {
        match &self.rule {
            // No `..`: a new field of the rule (another constraint) must be
            // considered here, or the shortcuts must go
            // (`tests::box_test_agrees_with_the_margin` and
            // `tests::fast_predictive_check_agrees_with_the_full_one` check
            // them against the margin). Workspace constraints are not
            // comparisons of the joint state: the margin decides those.
            StopRule::OutputConstraint { bounds, workspace } if workspace.is_empty() => {
                Some(bounds)
            }
            _ => None,
        }
    }

    /// [`StopMonitor::check_ahead`] for the box rule in one pass over the
    /// joints, `true` when the arm goes on: every `y_j`, `ẏ_j` and their
    /// predictions finite and strictly inside the box (the comparisons
    /// fail for NaN and ±∞ where the box bounds the value; `finite_bits`
    /// catches a non-finite velocity the box does not bound). Exactly
    /// when the full check continues (the verdict is `Continue` there iff
    /// every value is finite and both margins are `> 0`); `false` means
    /// "ask the full check", which names the stop. Lengths checked by the
    /// caller.
    #[inline]
    fn box_ahead_continues(
        bounds: &ConstraintBox,
        y: &[f64],
        ydot: &[f64],
        yddot: &[f64],
        h: f64,
    ) -> bool {
        let half_h2 = 0.5 * h * h;
        let mut go = true;
        let rows = y.iter().zip(ydot).zip(yddot);
        for (((y, v), a), (lo, hi)) in rows.zip(bounds.q_min.iter().zip(&bounds.q_max)) {
            let p = y + h * v + half_h2 * a;
            go &= (*y > *lo) & (*y < *hi) & (p > *lo) & (p < *hi);
        }
        let speeds = ydot.iter().zip(yddot).map(|(v, a)| (*v, v + h * a));
        match (&bounds.qd_min, &bounds.qd_max) {
            (Some(vlo), Some(vhi)) => {
                for ((v, pv), (lo, hi)) in speeds.zip(vlo.iter().zip(vhi)) {
                    go &= (v > *lo) & (v < *hi) & (pv > *lo) & (pv < *hi);
                }
            }
            _ => {
                for (v, pv) in speeds {
                    go &= (finite_bits(v) | finite_bits(pv)) == 0;
                }
            }
        }
        go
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
        let n = self.dof();
        // The common case of a box rule, in one pass; anything else (a
        // stop, an error, another rule) takes the full path below.
        if let Some(bounds) = self.plain_box() {
            let lengths_ok = y.len() == n
                && ydot.len() == n
                && yddot.len() == n
                && ahead.len() == 2 * n
                && self.yd_at(k).is_ok();
            if lengths_ok && Self::box_ahead_continues(bounds, y, ydot, yddot, h) {
                return Ok(Verdict::Continue);
            }
        }
        let now = self.check(k, y, ydot)?;
        if now != Verdict::Continue
            || !matches!(
                self.rule,
                StopRule::OutputConstraint { .. } | StopRule::Braking { .. }
            )
        {
            return Ok(now);
        }
        // `check` validated `y`, `ydot` and `k`.
        let yd = self.yd_at(k)?;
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
        let half_h2 = 0.5 * h * h;
        // The prediction is checked for finiteness as it is made
        // (`finite_bits`).
        let mut bits = 0u64;
        for ((((p, v), y), yd1), a) in py.iter_mut().zip(pv.iter_mut()).zip(y).zip(ydot).zip(yddot)
        {
            *p = y + h * yd1 + half_h2 * a;
            *v = yd1 + h * a;
            bits |= finite_bits(*p) | finite_bits(*v);
        }
        let (py, pv) = (&*py, &*pv);
        if bits != 0 {
            if let Some(j) = first_non_finite(py, pv) {
                return Ok(Verdict::Stop(StopReason::NonFinite(j)));
            }
        }
        Ok(self.decide(py, yd, pv))
    }
}

/// `0` for a finite `x`, non-zero for NaN and ±∞: `x − x` is `+0` for a
/// finite `x` and NaN otherwise. OR-ed over a row, one branch-free test of
/// a whole row (per-sample code: no early exit, so no branch per value).
#[inline(always)]
#[allow(clippy::eq_op)]
pub(crate) fn finite_bits(x: f64) -> u64 {
    (x - x).to_bits()
}

/// The first joint whose `y` or `ẏ` is NaN or infinite.
#[inline]
fn first_non_finite(y: &[f64], ydot: &[f64]) -> Option<usize> {
    // One branch-free pass (`finite_bits`), and the search only when it
    // finds something.
    let bits = y
        .iter()
        .chain(ydot)
        .fold(0u64, |acc, v| acc | finite_bits(*v));
    if bits == 0 {
        return None;
    }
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

    /// Values on, next to and between the bounds of `box2`, and far out.
    fn probe_values(lo: f64, hi: f64) -> Vec<f64> {
        let mut v = vec![
            0.0,
            -0.0,
            f64::MIN_POSITIVE / 4.0,
            -f64::MIN_POSITIVE / 4.0,
            1e300,
            -1e300,
            f64::MAX,
            f64::MIN,
            0.5 * (lo + hi),
        ];
        for b in [lo, hi] {
            v.extend([b, b.next_up(), b.next_down(), b + 1e-9, b - 1e-9]);
        }
        v
    }

    #[test]
    fn box_test_agrees_with_the_margin() {
        // The monitor decides the box rule by comparisons and asks the
        // margin only to stop: the two must agree on every finite state,
        // bounds, their neighbouring floats, ±0 and subnormals included.
        let grid = TimeGrid::new(0.1, 1).unwrap();
        let reference = Reference::new(
            grid,
            Signal::zeros(2, 2),
            Signal::zeros(2, 2),
            Signal::zeros(2, 2),
        )
        .unwrap();
        for bounds in [box2(), box2().without_velocity_bounds()] {
            let rule = StopRule::OutputConstraint {
                bounds: bounds.clone(),
                workspace: Workspace::none(),
            };
            let m = StopMonitor::new(&rule, &reference).unwrap();
            let (y0, y1) = (probe_values(-1.0, 1.0), probe_values(0.0, 2.0));
            let v = probe_values(-3.0, 3.0);
            let mut stops = 0;
            let mut states = Vec::new();
            for a in &y0 {
                for b in &y1 {
                    // Finite states only (a non-finite one stops first).
                    for c in v.iter().filter(|c| c.next_up().is_finite()) {
                        states.push(([*a, *b], [*c, -c.next_up()]));
                    }
                }
            }
            for (y, ydot) in states {
                let (margin, reason) = rule.margin(&y, &[0.0, 0.0], &ydot);
                assert_eq!(
                    m.inside_box(&y, &ydot),
                    Some(margin > 0.0),
                    "{y:?} {ydot:?}"
                );
                let expected = if margin > 0.0 {
                    Verdict::Continue
                } else {
                    stops += 1;
                    Verdict::Stop(reason)
                };
                assert_eq!(m.check(0, &y, &ydot).unwrap(), expected, "{y:?} {ydot:?}");
            }
            assert!(stops > 0, "the probes reach the bounds");
        }
        let braking = StopRule::Braking {
            bounds: box2(),
            workspace: Workspace::none(),
            a_max: vec![1.0, 1.0],
            margin: 0.0,
        };
        let m = StopMonitor::new(&braking, &reference).unwrap();
        assert_eq!(m.inside_box(&[0.0, 1.0], &[0.0, 0.0]), None);
    }

    #[test]
    fn fast_predictive_check_agrees_with_the_full_one() {
        // `check_ahead` answers the box rule's "go on" in one pass; the
        // reference is the check as specified: `check` now, then the
        // prediction's finiteness and margin. States on and next to the
        // bounds, accelerations that carry the prediction across them,
        // NaN and ±∞ anywhere.
        let grid = TimeGrid::new(0.1, 1).unwrap();
        let reference = Reference::new(
            grid,
            Signal::zeros(2, 2),
            Signal::zeros(2, 2),
            Signal::zeros(2, 2),
        )
        .unwrap();
        let h = 0.01;
        let mut odd = probe_values(-1.0, 1.0);
        odd.extend([f64::NAN, f64::INFINITY, f64::NEG_INFINITY]);
        let (y1, v) = (probe_values(0.0, 2.0), probe_values(-3.0, 3.0));
        let accelerations = [0.0, 50.0, -50.0, 1e308, f64::NAN, f64::INFINITY];
        for bounds in [box2(), box2().without_velocity_bounds()] {
            let rule = StopRule::OutputConstraint {
                bounds,
                workspace: Workspace::none(),
            };
            let m = StopMonitor::new(&rule, &reference).unwrap();
            let (mut go, mut stop) = (0, 0);
            let mut ahead = [0.0; 4];
            for a in &odd {
                for b in &y1 {
                    for c in v.iter().chain(&odd) {
                        for acc in accelerations {
                            let (y, ydot, yddot) = ([*a, *b], [-c, *c], [acc, -acc]);
                            let now = m.check(0, &y, &ydot).unwrap();
                            let expected = if now != Verdict::Continue {
                                now
                            } else {
                                let py: Vec<f64> = (0..2)
                                    .map(|j| y[j] + h * ydot[j] + 0.5 * h * h * yddot[j])
                                    .collect();
                                let pv: Vec<f64> = (0..2).map(|j| ydot[j] + h * yddot[j]).collect();
                                match (0..2).find(|&j| !(py[j].is_finite() && pv[j].is_finite())) {
                                    Some(j) => Verdict::Stop(StopReason::NonFinite(j)),
                                    None => match m.margin(0, &py, &pv).unwrap() {
                                        (mg, _) if mg > 0.0 => Verdict::Continue,
                                        (_, why) => Verdict::Stop(why),
                                    },
                                }
                            };
                            let got = m.check_ahead(0, &y, &ydot, &yddot, h, &mut ahead);
                            assert_eq!(got.unwrap(), expected, "{y:?} {ydot:?} {yddot:?}");
                            if expected == Verdict::Continue {
                                go += 1;
                            } else {
                                stop += 1;
                            }
                        }
                    }
                }
            }
            assert!(go > 0 && stop > 0, "{go} go, {stop} stop");
        }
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
