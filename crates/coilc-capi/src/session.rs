//! The C ABI's session: a thin wrapper of [`coilc::robot::Session`] (the
//! one trial state machine every driver shares) that translates the C
//! codes (methods, signals, reasons) and turns errors into status codes
//! with the message in the thread-local buffer. The per-sample methods
//! ([`Session::check`], [`Session::push`], [`Session::input_at`]) allocate
//! nothing, also when they fail: the library's per-sample errors carry
//! only `Copy` data and are printed straight into the fixed buffer.

use std::os::raw::c_int;
use std::path::Path;

use coilc::ilc::{
    ConstraintBox, LearningLaw, LearningSignal, Method, StopReason, StopRule, Verdict, Weighting,
};
use coilc::robot::{self, ErrorKind, SessionError};
use coilc::{Model, Reference, Signal, TimeGrid};

use crate::status::{
    fail, from_error, Fail, COILC_ERR_INCOMPATIBLE, COILC_ERR_INVALID, COILC_ERR_IO,
    COILC_ERR_LENGTH, COILC_ERR_NON_FINITE, COILC_ERR_STATE,
};

/// Largest trajectory accepted, values (`(N + 1)·dof`): 10 M values, i.e.
/// about 45 min at 1 kHz on 6 joints. The record and signals take about
/// 11 × 8 bytes per value (880 MB at the limit), so a wrong count cannot ask
/// for unbounded memory.
pub const MAX_VALUES: usize = 10_000_000;

/// Method code: standard ILC, never stops early.
pub const COILC_METHOD_STANDARD: c_int = 0;
/// Method code: BEA, stops when `‖q − q_d‖₂ ≥ ε`.
pub const COILC_METHOD_BEA: c_int = 1;
/// Method code: COILC, stops when a joint reaches the box.
pub const COILC_METHOD_COILC: c_int = 2;

/// Learning-signal code: D-type, `s = Γ_d ⊙ (q̇_d − q̇)`.
pub const COILC_SIGNAL_D: c_int = 0;
/// Learning-signal code: PD-type, `s = Γ_p ⊙ (q_d − q) + Γ_d ⊙ (q̇_d − q̇)`.
pub const COILC_SIGNAL_PD: c_int = 1;

/// Reason code: no stop (the trial goes on).
pub const COILC_REASON_NONE: c_int = 0;
/// Reason code: the trial ran to `T`.
pub const COILC_REASON_COMPLETED: c_int = 1;
/// Reason code: BEA's `‖e‖₂ ≥ ε`.
pub const COILC_REASON_ERROR_BOUND: c_int = 2;
/// Reason code: a joint reached its lower position bound.
pub const COILC_REASON_POSITION_MIN: c_int = 3;
/// Reason code: a joint reached its upper position bound.
pub const COILC_REASON_POSITION_MAX: c_int = 4;
/// Reason code: a joint reached its lower velocity bound.
pub const COILC_REASON_VELOCITY_MIN: c_int = 5;
/// Reason code: a joint reached its upper velocity bound.
pub const COILC_REASON_VELOCITY_MAX: c_int = 6;
/// Reason code: a joint came within braking distance of a bound.
pub const COILC_REASON_BRAKING: c_int = 7;
/// Reason code: a joint's measured position or velocity was not finite.
pub const COILC_REASON_NON_FINITE: c_int = 8;
/// Reason code: the driver ended the trial before `T` without a stop.
pub const COILC_REASON_ENDED_BY_DRIVER: c_int = 9;
/// Reason code: a constrained point reached its workspace region's
/// boundary; the joint field is the constraint's 1-based index.
pub const COILC_REASON_WORKSPACE: c_int = 10;

/// `(reason code, joint)` of a stop reason under `rule`; the joint is
/// 1-based, 0 when the reason has none; for a workspace stop it is the
/// constraint's 1-based index among `rule.workspace().constraints()`.
pub fn reason_code(r: StopReason, rule: &StopRule) -> (c_int, c_int) {
    if let StopReason::Workspace(tag) = r {
        let i = rule
            .workspace()
            .constraints()
            .position(|c| c.tag() == tag)
            .map_or(0, |i| i as c_int + 1);
        return (COILC_REASON_WORKSPACE, i);
    }
    let j = r.joint().map_or(0, |j| j as c_int + 1);
    let code = match r {
        StopReason::Completed => COILC_REASON_COMPLETED,
        StopReason::ErrorBound => COILC_REASON_ERROR_BOUND,
        StopReason::PositionMin(_) => COILC_REASON_POSITION_MIN,
        StopReason::PositionMax(_) => COILC_REASON_POSITION_MAX,
        StopReason::VelocityMin(_) => COILC_REASON_VELOCITY_MIN,
        StopReason::VelocityMax(_) => COILC_REASON_VELOCITY_MAX,
        StopReason::Braking(_) => COILC_REASON_BRAKING,
        StopReason::NonFinite(_) => COILC_REASON_NON_FINITE,
        StopReason::EndedByDriver => COILC_REASON_ENDED_BY_DRIVER,
        StopReason::Workspace(_) => COILC_REASON_WORKSPACE,
    };
    (code, j)
}

/// What the history keeps of one learned trial.
pub type TrialSummary = robot::TrialSummary;

/// The status code of a session error (its message goes to the
/// thread-local buffer, without allocating for the per-sample errors).
#[inline]
pub(crate) fn session_fail(e: &SessionError) -> Fail {
    let code = match e.kind() {
        ErrorKind::State => COILC_ERR_STATE,
        ErrorKind::Length => COILC_ERR_LENGTH,
        ErrorKind::NonFinite => COILC_ERR_NON_FINITE,
        ErrorKind::Invalid => COILC_ERR_INVALID,
        ErrorKind::Io => COILC_ERR_IO,
        ErrorKind::Incompatible => COILC_ERR_INCOMPATIBLE,
    };
    fail(code, format_args!("{e}"))
}

macro_rules! bail {
    ($code:expr, $($arg:tt)*) => {
        return Err(fail($code, format_args!($($arg)*)))
    };
}

fn finite_all(name: &str, x: &[f64], dof: usize) -> Result<(), Fail> {
    match x.iter().position(|v| !v.is_finite()) {
        Some(i) => bail!(
            COILC_ERR_NON_FINITE,
            "{name} is not finite at sample {} joint {}: {}",
            i / dof,
            i % dof + 1,
            x[i]
        ),
        None => Ok(()),
    }
}

/// Largest arm-table file read for model-based weighting, bytes.
const TABLE_FILE_CAP: u64 = 16 << 20;

/// The weighting model named by `spec`: a built-in model's name, a URDF
/// file (`*.urdf`) or an arm table file in the experiment's
/// `[arm.table]` format (`*.toml` or `*.json`).
pub fn weighting_model(spec: &str) -> Result<Model, Fail> {
    if let Some(m) = coilc::models::by_name(spec) {
        return Ok(m);
    }
    let path = Path::new(spec);
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let read = || -> Result<String, Fail> {
        // The library's one capped reader, with an arm table's cap.
        let bytes =
            coilc::persist::read_capped(path, TABLE_FILE_CAP).map_err(|e| match e.kind() {
                std::io::ErrorKind::InvalidData => fail(COILC_ERR_INVALID, format_args!("{e}")),
                _ => fail(COILC_ERR_IO, format_args!("{spec}: {e}")),
            })?;
        String::from_utf8(bytes)
            .map_err(|_| fail(COILC_ERR_INVALID, format_args!("{spec}: not UTF-8 text")))
    };
    let table = |r: Result<coilc::arm::ArmTable, String>| -> Result<Model, Fail> {
        let t = r.map_err(|e| fail(COILC_ERR_INVALID, format_args!("{spec}: {e}")))?;
        t.to_model()
            .map_err(|e| fail(COILC_ERR_INVALID, format_args!("{spec}: {e}")))
    };
    match ext.as_deref() {
        Some("urdf") => coilc::urdf::load_file(path, &coilc::urdf::UrdfOptions::default())
            .map_err(|e| from_error(&e)),
        Some("toml") => table(toml::from_str(&read()?).map_err(|e| e.to_string())),
        Some("json") => table(serde_json::from_str(&read()?).map_err(|e| e.to_string())),
        _ => bail!(
            COILC_ERR_INVALID,
            "`{spec}` is not a built-in model (one of {}), a URDF file (*.urdf) or an arm \
             table file (*.toml, *.json)",
            coilc::models::NAMES.join(", ")
        ),
    }
}

/// One learning session (see the module docs).
#[derive(Debug)]
pub struct Session {
    pub(crate) inner: robot::Session,
    /// The model `set_law` named (model-based weighting): the frames of
    /// workspace constraints are resolved on it (`crate::workspace`).
    pub(crate) model: Option<Model>,
}

impl Session {
    /// A session for the desired trajectory `q_d`, `q̇_d`, `q̈_d` (rad,
    /// rad/s, rad/s²), each `(intervals + 1)·dof` values, sample-major
    /// (`x[k·dof + j]`), on the grid `t_k = k·h` (s). The learned input
    /// starts at zero (`u₀ = 0`), at trial 0; predictive stops on.
    pub fn new(
        dof: usize,
        intervals: usize,
        h: f64,
        q_d: &[f64],
        qd_d: &[f64],
        qdd_d: &[f64],
    ) -> Result<Self, Fail> {
        let values = Self::trajectory_len(dof, intervals)?;
        for (name, x) in [("q_d", q_d), ("qd_d", qd_d), ("qdd_d", qdd_d)] {
            if x.len() != values {
                bail!(
                    COILC_ERR_LENGTH,
                    "{name} has {} values, expected (intervals + 1)·dof = {values}",
                    x.len()
                );
            }
            finite_all(name, x, dof)?;
        }
        let grid = TimeGrid::new(h, intervals).map_err(|e| from_error(&e))?;
        if !(grid.duration().is_finite() && grid.h() * (intervals as f64) > 0.0) {
            bail!(
                COILC_ERR_INVALID,
                "h·intervals = T is not a finite duration"
            );
        }
        let sig = |x: &[f64]| Signal::from_vec(dof, x.to_vec()).map_err(|e| from_error(&e));
        let reference =
            Reference::new(grid, sig(q_d)?, sig(qd_d)?, sig(qdd_d)?).map_err(|e| from_error(&e))?;
        let inner = robot::Session::new(reference).map_err(|e| session_fail(&e))?;
        Ok(Self { inner, model: None })
    }

    /// `(intervals + 1)·dof`, refused when zero, overflowing or above
    /// [`MAX_VALUES`].
    pub fn trajectory_len(dof: usize, intervals: usize) -> Result<usize, Fail> {
        if dof == 0 {
            bail!(COILC_ERR_LENGTH, "dof must be at least 1");
        }
        if intervals == 0 {
            bail!(COILC_ERR_LENGTH, "intervals must be at least 1");
        }
        match intervals
            .checked_add(1)
            .and_then(|s| s.checked_mul(dof))
            .filter(|v| *v <= MAX_VALUES)
        {
            Some(v) => Ok(v),
            None => bail!(
                COILC_ERR_LENGTH,
                "(intervals + 1)·dof = ({intervals} + 1)·{dof} is more than the \
                 {MAX_VALUES} values allowed"
            ),
        }
    }

    /// The library session this wraps.
    pub fn inner(&self) -> &robot::Session {
        &self.inner
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.inner.dof()
    }

    /// Number of sample intervals `N`.
    pub fn intervals(&self) -> usize {
        self.inner.reference().grid().intervals()
    }

    fn check_len(&self, name: &str, x: &[f64]) -> Result<(), Fail> {
        if x.len() != self.dof() {
            bail!(
                COILC_ERR_LENGTH,
                "{name} has {} values, the session has {} joints",
                x.len(),
                self.dof()
            );
        }
        Ok(())
    }

    /// Sets the stop rule: `method` is one of the `COILC_METHOD_*` codes;
    /// COILC needs the box `q_min < q_max` (rad), optionally with velocity
    /// bounds `qd_min < qd_max` (rad/s, both or neither); BEA needs
    /// `eps > 0` (rad); standard ILC needs neither. Unused inputs are
    /// ignored.
    pub fn set_monitor(
        &mut self,
        method: c_int,
        q_min: Option<&[f64]>,
        q_max: Option<&[f64]>,
        qd_min: Option<&[f64]>,
        qd_max: Option<&[f64]>,
        eps: f64,
    ) -> Result<(), Fail> {
        let method = match method {
            COILC_METHOD_STANDARD => Method::Standard,
            COILC_METHOD_BEA => Method::Bea,
            COILC_METHOD_COILC => Method::Coilc,
            m => bail!(
                COILC_ERR_INVALID,
                "method {m} is not COILC_METHOD_STANDARD (0), _BEA (1) or _COILC (2) \
                 (braking-safe COILC: coilc_session_set_braking)"
            ),
        };
        let rule = match method {
            Method::Coilc => {
                let (Some(lo), Some(hi)) = (q_min, q_max) else {
                    bail!(
                        crate::status::COILC_ERR_NULL,
                        "COILC needs the position box: q_min and q_max must not be NULL"
                    );
                };
                for (name, x) in [
                    ("q_min", Some(lo)),
                    ("q_max", Some(hi)),
                    ("qd_min", qd_min),
                    ("qd_max", qd_max),
                ] {
                    if let Some(x) = x {
                        self.check_len(name, x)?;
                    }
                }
                let bounds = ConstraintBox::new(
                    lo.to_vec(),
                    hi.to_vec(),
                    qd_min.map(<[f64]>::to_vec),
                    qd_max.map(<[f64]>::to_vec),
                )
                .map_err(|e| from_error(&e))?;
                StopRule::OutputConstraint {
                    bounds,
                    workspace: coilc::ilc::Workspace::none(),
                }
            }
            Method::Bea => {
                if !(eps.is_finite() && eps > 0.0) {
                    bail!(COILC_ERR_INVALID, "BEA needs eps > 0 (rad), got {eps}");
                }
                StopRule::ErrorBound { eps }
            }
            _ => StopRule::Never,
        };
        self.inner.set_rule(rule).map_err(|e| session_fail(&e))
    }

    /// Sets the braking-safe COILC rule: stop when some joint's distance
    /// `d` (rad) to a position bound satisfies `d ≤ v²/(2·a_max,j) +
    /// margin`, `v` its speed toward that bound (rad/s), so that braking at
    /// `a_max` (rad/s², > 0 per joint) from the stop ends inside the box;
    /// velocity bounds, if given, also stop. `margin` ≥ 0 (rad).
    pub fn set_braking(
        &mut self,
        q_min: &[f64],
        q_max: &[f64],
        qd_min: Option<&[f64]>,
        qd_max: Option<&[f64]>,
        a_max: &[f64],
        margin: f64,
    ) -> Result<(), Fail> {
        for (name, x) in [("q_min", q_min), ("q_max", q_max), ("a_max", a_max)] {
            self.check_len(name, x)?;
        }
        for (name, x) in [("qd_min", qd_min), ("qd_max", qd_max)] {
            if let Some(x) = x {
                self.check_len(name, x)?;
            }
        }
        if !(margin.is_finite() && margin >= 0.0) {
            bail!(
                COILC_ERR_INVALID,
                "margin must be finite and >= 0 (rad), got {margin}"
            );
        }
        let bounds = ConstraintBox::new(
            q_min.to_vec(),
            q_max.to_vec(),
            qd_min.map(<[f64]>::to_vec),
            qd_max.map(<[f64]>::to_vec),
        )
        .map_err(|e| from_error(&e))?;
        let rule = StopRule::Braking {
            workspace: coilc::ilc::Workspace::none(),
            bounds,
            a_max: a_max.to_vec(),
            margin,
        };
        self.inner.set_rule(rule).map_err(|e| session_fail(&e))
    }

    /// Turns the one-sample-ahead stop of the COILC and braking rules on
    /// (the default) or off.
    pub fn set_predictive(&mut self, on: bool) -> Result<(), Fail> {
        self.inner.set_predictive(on).map_err(|e| session_fail(&e))
    }

    /// Sets the learning law (paper eqs. 2, 8, 14):
    /// `u_{l+1}[k] = (1 − γ) u_l[k] + W · s[k + lead]`, `s` from `signal`
    /// (`COILC_SIGNAL_D`: `gd` in 1/s; `COILC_SIGNAL_PD`: also `gp` in
    /// 1/s²), `W = I` when `model` is `None`, else `W = M̂(q)` of the model
    /// `model` names ([`weighting_model`]: a built-in name, a URDF file or
    /// an arm table file). `torque_limit` (N·m, > 0) clamps the learned
    /// input. The learned input so far is kept.
    #[allow(clippy::too_many_arguments)]
    pub fn set_law(
        &mut self,
        signal: c_int,
        gp: Option<&[f64]>,
        gd: &[f64],
        lead: usize,
        gamma: f64,
        model: Option<&str>,
        torque_limit: Option<&[f64]>,
    ) -> Result<(), Fail> {
        self.check_len("gd", gd)?;
        let signal = match (signal, gp) {
            (COILC_SIGNAL_D, _) => LearningSignal::D { gd: gd.to_vec() },
            (COILC_SIGNAL_PD, Some(gp)) => {
                self.check_len("gp", gp)?;
                LearningSignal::Pd {
                    gp: gp.to_vec(),
                    gd: gd.to_vec(),
                }
            }
            (COILC_SIGNAL_PD, None) => bail!(
                crate::status::COILC_ERR_NULL,
                "the PD signal needs gp; it is NULL"
            ),
            (s, _) => bail!(
                COILC_ERR_INVALID,
                "signal {s} is not COILC_SIGNAL_D (0) or COILC_SIGNAL_PD (1)"
            ),
        };
        if let Some(t) = torque_limit {
            self.check_len("torque_limit", t)?;
        }
        let mut law = LearningLaw::new(signal);
        law.lead = lead;
        law.gamma = gamma;
        law.torque_limit = torque_limit.map(<[f64]>::to_vec);
        law.validate(self.dof()).map_err(|e| from_error(&e))?;
        let estimate = match model {
            None => None,
            Some(spec) => {
                let m = weighting_model(spec)?;
                if m.dof() != self.dof() {
                    bail!(
                        COILC_ERR_LENGTH,
                        "model `{spec}` has {} joints, the session has {}",
                        m.dof(),
                        self.dof()
                    );
                }
                law.weighting = Weighting::ModelBased;
                Some(m)
            }
        };
        self.inner
            .set_law(law, estimate.as_ref())
            .map_err(|e| session_fail(&e))?;
        self.model = estimate;
        Ok(())
    }

    /// Starts the next trial. Needs the stop rule and the law.
    pub fn begin_trial(&mut self) -> Result<(), Fail> {
        self.inner.begin_trial().map_err(|e| session_fail(&e))
    }

    /// [`robot::Session::check`]. Allocation-free.
    #[inline]
    pub fn check(&mut self, k: usize, q: &[f64], qd: &[f64]) -> Result<Verdict, Fail> {
        self.inner.check(k, q, qd).map_err(|e| session_fail(&e))
    }

    /// [`robot::Session::push`]. Allocation-free.
    #[inline]
    pub fn push(
        &mut self,
        k: usize,
        q: &[f64],
        qd: &[f64],
        qdd: Option<&[f64]>,
        tau: &[f64],
    ) -> Result<(), Fail> {
        self.inner
            .push(k, q, qd, qdd, tau)
            .map_err(|e| session_fail(&e))
    }

    /// [`robot::Session::input_at`]. Allocation-free.
    #[inline]
    pub fn input_at(&self, k: usize, out: &mut [f64]) -> Result<(), Fail> {
        self.inner.input_at(k, out).map_err(|e| session_fail(&e))
    }

    /// The whole learned input, `N·dof` values sample-major, into `out`.
    pub fn input(&self, out: &mut [f64]) -> Result<(), Fail> {
        let s = self.inner.input().as_slice();
        if out.len() != s.len() {
            bail!(
                COILC_ERR_LENGTH,
                "u_out has {} values, expected intervals·dof = {}",
                out.len(),
                s.len()
            );
        }
        out.copy_from_slice(s);
        Ok(())
    }

    /// [`robot::Session::finish`]: ends the running trial (at the latched
    /// stop, at `T`, or at the last pushed sample).
    pub fn finish(&mut self) -> Result<TrialSummary, Fail> {
        self.inner.finish().map_err(|e| session_fail(&e))
    }

    /// Learns from the trial: finishes it first if it is still running
    /// (the C ABI's `coilc_session_update` always did), then
    /// [`robot::Session::update`]. On error nothing changes: a trial this
    /// call finished is reopened.
    pub fn update(&mut self) -> Result<(), Fail> {
        self.inner
            .finish_and_update()
            .map(|_| ())
            .map_err(|e| session_fail(&e))
    }

    /// Drops the open trial without learning: input and index stay.
    pub fn abort_trial(&mut self) -> Result<(), Fail> {
        self.inner.abort_trial().map_err(|e| session_fail(&e))
    }

    /// The trial the current input is for (0-based).
    pub fn trial(&self) -> usize {
        self.inner.trial()
    }

    /// The history entry of learned trial `l < trial()`.
    pub fn trial_info(&self, l: usize) -> Result<TrialSummary, Fail> {
        match self.inner.history().get(l) {
            Some(t) => Ok(*t),
            None => bail!(
                COILC_ERR_LENGTH,
                "trial {l} has no record: {} trials learned so far",
                self.inner.history().len()
            ),
        }
    }

    /// Writes the state (keyed: dof, grid, law, rule, trajectory,
    /// weighting model) to `path` atomically.
    pub fn save(&self, path: &Path) -> Result<(), Fail> {
        self.inner.save(path).map_err(|e| session_fail(&e))
    }

    /// Reads a state written by [`Session::save`] and continues from it;
    /// refuses another setup (`COILC_ERR_INCOMPATIBLE`, naming it).
    pub fn load(&mut self, path: &Path) -> Result<(), Fail> {
        self.inner.load(path).map_err(|e| session_fail(&e))
    }
}
