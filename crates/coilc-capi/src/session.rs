//! The safe core behind the C ABI: one robot-side learning session.
//!
//! A [`Session`] owns the desired trajectory, the stop monitor, the trial
//! record, the law and its workspace, the learned input and the stop
//! history. Its per-sample methods ([`Session::check`], [`Session::push`],
//! [`Session::input_at`]) allocate nothing, also when they fail: their
//! error messages go to a fixed thread-local buffer.

use std::os::raw::c_int;
use std::path::Path;

use coilc::ilc::{
    ConstraintBox, LawWorkspace, LearningLaw, LearningSignal, LearningState, Method, StopMonitor,
    StopReason, StopRule, TrialRecord, Verdict, Weighting,
};
use coilc::{Reference, Signal, TimeGrid};

use crate::status::{
    fail, from_error, Fail, COILC_ERR_INCOMPATIBLE, COILC_ERR_INVALID, COILC_ERR_IO,
    COILC_ERR_LENGTH, COILC_ERR_NON_FINITE, COILC_ERR_STATE,
};

/// Largest trajectory accepted, values (`(N + 1)·dof`): 10 M values, i.e.
/// about 45 min at 1 kHz on 6 joints. The record and signals take about
/// 11 × 8 bytes per value (880 MB at the limit), so a wrong count cannot ask
/// for unbounded memory.
pub const MAX_VALUES: usize = 10_000_000;

/// Largest state file read, bytes, beyond 64 bytes per input value.
const STATE_FILE_SLACK: u64 = 16 << 20;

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

/// `(reason code, joint)` of a stop reason; the joint is 1-based, 0 when
/// the reason has none.
pub fn reason_code(r: StopReason) -> (c_int, c_int) {
    let j = r.joint().map_or(0, |j| j as c_int + 1);
    let code = match r {
        StopReason::Completed => COILC_REASON_COMPLETED,
        StopReason::ErrorBound => COILC_REASON_ERROR_BOUND,
        StopReason::PositionMin(_) => COILC_REASON_POSITION_MIN,
        StopReason::PositionMax(_) => COILC_REASON_POSITION_MAX,
        StopReason::VelocityMin(_) => COILC_REASON_VELOCITY_MIN,
        StopReason::VelocityMax(_) => COILC_REASON_VELOCITY_MAX,
        StopReason::Braking(_) => COILC_REASON_BRAKING,
    };
    (code, j)
}

/// What the history keeps of one learned trial.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrialSummary {
    /// `S_l`, s.
    pub stop_time_s: f64,
    /// Why the trial ended.
    pub reason: StopReason,
    /// `sup_k ‖e_k‖₂` over the recorded samples, rad.
    pub max_error_rad: f64,
}

/// One learning session (see the module docs).
#[derive(Debug)]
pub struct Session {
    dof: usize,
    reference: Reference,
    monitor: Option<StopMonitor>,
    law: Option<(LearningLaw, LawWorkspace)>,
    u0: Signal,
    u: Signal,
    u_backup: Signal,
    record: TrialRecord,
    e: Vec<f64>,
    zeros: Vec<f64>,
    trial: usize,
    in_trial: bool,
    stop: Option<(usize, StopReason)>,
    history: Vec<TrialSummary>,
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

impl Session {
    /// A session for the desired trajectory `q_d`, `q̇_d`, `q̈_d` (rad,
    /// rad/s, rad/s²), each `(intervals + 1)·dof` values, sample-major
    /// (`x[k·dof + j]`), on the grid `t_k = k·h` (s). The learned input
    /// starts at zero (`u₀ = 0`), at trial 0.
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
        let u0 = Signal::zeros(intervals, dof);
        Ok(Self {
            dof,
            record: TrialRecord::new(grid, dof).map_err(|e| from_error(&e))?,
            reference,
            monitor: None,
            law: None,
            u: u0.clone(),
            u_backup: u0.clone(),
            u0,
            e: vec![0.0; dof],
            zeros: vec![0.0; dof],
            trial: 0,
            in_trial: false,
            stop: None,
            history: Vec::new(),
        })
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

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// Number of sample intervals `N`.
    pub fn intervals(&self) -> usize {
        self.reference.grid().intervals()
    }

    /// Refuses a call that changes the setup while a trial runs.
    fn not_in_trial(&self, what: &str) -> Result<(), Fail> {
        if self.in_trial {
            bail!(
                COILC_ERR_STATE,
                "cannot {what} while trial {} is running; call coilc_session_update or \
                 coilc_session_abort_trial first",
                self.trial
            );
        }
        Ok(())
    }

    fn check_len(&self, name: &str, x: &[f64]) -> Result<(), Fail> {
        if x.len() != self.dof {
            bail!(
                COILC_ERR_LENGTH,
                "{name} has {} values, the session has {} joints",
                x.len(),
                self.dof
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
        self.not_in_trial("change the stop rule")?;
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
        let bounds = if method == Method::Coilc {
            let (Some(lo), Some(hi)) = (q_min, q_max) else {
                bail!(
                    crate::status::COILC_ERR_NULL,
                    "COILC needs the position box: q_min and q_max must not be NULL"
                );
            };
            for (name, x) in [("q_min", Some(lo)), ("q_max", Some(hi)), ("qd_min", qd_min)] {
                if let Some(x) = x {
                    self.check_len(name, x)?;
                }
            }
            if let Some(x) = qd_max {
                self.check_len("qd_max", x)?;
            }
            ConstraintBox::new(
                lo.to_vec(),
                hi.to_vec(),
                qd_min.map(<[f64]>::to_vec),
                qd_max.map(<[f64]>::to_vec),
            )
            .map_err(|e| from_error(&e))?
        } else {
            // Only COILC stops on the box; the rule for the others ignores it.
            ConstraintBox::positions(vec![-1.0; self.dof], vec![1.0; self.dof])
                .map_err(|e| from_error(&e))?
        };
        if method == Method::Bea && !(eps.is_finite() && eps > 0.0) {
            bail!(COILC_ERR_INVALID, "BEA needs eps > 0 (rad), got {eps}");
        }
        let rule = method.stop_rule(&bounds, eps).map_err(|e| from_error(&e))?;
        let monitor = StopMonitor::new(&rule, &self.reference).map_err(|e| from_error(&e))?;
        self.monitor = Some(monitor);
        Ok(())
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
        self.not_in_trial("change the stop rule")?;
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
            bounds,
            a_max: a_max.to_vec(),
            margin,
        };
        rule.validate(self.dof).map_err(|e| from_error(&e))?;
        let monitor = StopMonitor::new(&rule, &self.reference).map_err(|e| from_error(&e))?;
        self.monitor = Some(monitor);
        Ok(())
    }

    /// Sets the learning law (paper eqs. 2, 8, 14):
    /// `u_{l+1}[k] = (1 − γ) u_l[k] + W · s[k + lead]`, `s` from `signal`
    /// (`COILC_SIGNAL_D`: `gd` in 1/s; `COILC_SIGNAL_PD`: also `gp` in
    /// 1/s²), `W = I` when `model` is `None`, else `W = M̂(q)` of the named
    /// built-in model (`coilc::models::NAMES`). `torque_limit` (N·m, > 0)
    /// clamps the learned input. The learned input so far is kept.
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
        self.not_in_trial("change the law")?;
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
        law.validate(self.dof).map_err(|e| from_error(&e))?;
        let ws = match model {
            None => LawWorkspace::new(&law, &self.reference),
            Some(name) => {
                let Some(m) = coilc::models::by_name(name) else {
                    bail!(
                        COILC_ERR_INVALID,
                        "`{name}` is not a built-in model (one of {})",
                        coilc::models::NAMES.join(", ")
                    );
                };
                law.weighting = Weighting::ModelBased;
                LawWorkspace::with_estimate(&law, &self.reference, &m)
            }
        }
        .map_err(|e| from_error(&e))?;
        self.law = Some((law, ws));
        Ok(())
    }

    /// Starts the next trial: forgets the previous record. Needs the stop
    /// rule and the law.
    pub fn begin_trial(&mut self) -> Result<(), Fail> {
        self.not_in_trial("begin a trial")?;
        if self.monitor.is_none() {
            bail!(
                COILC_ERR_STATE,
                "no stop rule: call coilc_session_set_monitor first"
            );
        }
        if self.law.is_none() {
            bail!(COILC_ERR_STATE, "no law: call coilc_session_set_law first");
        }
        self.record.clear();
        self.stop = None;
        self.in_trial = true;
        Ok(())
    }

    /// Continue or stop at sample `k` with measured `q` (rad), `q̇` (rad/s),
    /// both len `dof`; `k` must be the next sample to push. The first stop
    /// is latched: it ends the trial at `t_k`, later checks repeat it and
    /// pushes are refused. A NaN state stops. Allocation-free.
    #[inline]
    pub fn check(&mut self, k: usize, q: &[f64], qd: &[f64]) -> Result<Verdict, Fail> {
        if !self.in_trial {
            bail!(
                COILC_ERR_STATE,
                "no trial is running: call coilc_session_begin_trial first"
            );
        }
        if let Some((_, why)) = self.stop {
            return Ok(Verdict::Stop(why));
        }
        self.check_len("q", q)?;
        self.check_len("qd", qd)?;
        let n = self.intervals();
        if k > n {
            bail!(COILC_ERR_LENGTH, "sample {k} is past the last sample {n}");
        }
        if k != self.record.len() {
            bail!(
                COILC_ERR_STATE,
                "sample {k} is out of order: the next sample is {}",
                self.record.len()
            );
        }
        let Some(monitor) = &self.monitor else {
            bail!(COILC_ERR_STATE, "no stop rule");
        };
        let v = match monitor.check(k, q, qd) {
            Ok(v) => v,
            Err(_) => bail!(COILC_ERR_LENGTH, "sample {k} does not fit the monitor"),
        };
        if let Verdict::Stop(why) = v {
            self.stop = Some((k, why));
        }
        Ok(v)
    }

    /// Appends sample `k` (the next one, `k ≤ N`): measured `q` (rad), `q̇`
    /// (rad/s), `q̈` (rad/s², zeros when `None`), applied `τ` (N·m), all
    /// finite and len `dof`. The error `e = q_d[k] − q` and the input in
    /// force `u[min(k, N−1)]` are filled in. Allocation-free.
    #[inline]
    pub fn push(
        &mut self,
        k: usize,
        q: &[f64],
        qd: &[f64],
        qdd: Option<&[f64]>,
        tau: &[f64],
    ) -> Result<(), Fail> {
        if !self.in_trial {
            bail!(
                COILC_ERR_STATE,
                "no trial is running: call coilc_session_begin_trial first"
            );
        }
        if let Some((ks, why)) = self.stop {
            bail!(
                COILC_ERR_STATE,
                "the trial stopped at sample {ks} ({why}); call coilc_session_update"
            );
        }
        self.check_len("q", q)?;
        self.check_len("qd", qd)?;
        self.check_len("tau", tau)?;
        if let Some(a) = qdd {
            self.check_len("qdd", a)?;
        }
        let n = self.intervals();
        if k > n {
            bail!(COILC_ERR_LENGTH, "sample {k} is past the last sample {n}");
        }
        if k != self.record.len() {
            bail!(
                COILC_ERR_STATE,
                "sample {k} is out of order: the next sample is {}",
                self.record.len()
            );
        }
        let qdd = qdd.unwrap_or(&self.zeros);
        for ((e, yd), y) in self.e.iter_mut().zip(self.reference.q().sample(k)).zip(q) {
            *e = yd - y;
        }
        let uk = self.u.sample(k.min(n - 1));
        let t = self.reference.grid().time(k);
        // The record checks finiteness (and the row's time) itself, without
        // allocating; its error is turned into this call's message.
        match self.record.push(t, true, q, qd, qdd, tau, uk, &self.e) {
            Ok(()) => Ok(()),
            Err(coilc::Error::NonFiniteSample {
                argument,
                sample,
                joint,
            }) => {
                let value = match argument {
                    "q" => q.get(joint),
                    "qd" => qd.get(joint),
                    "qdd" => qdd.get(joint),
                    "tau" => tau.get(joint),
                    "e" => self.e.get(joint),
                    _ => None,
                };
                bail!(
                    COILC_ERR_NON_FINITE,
                    "{argument} is not finite at sample {sample} joint {}: {}",
                    joint + 1,
                    value.copied().unwrap_or(f64::NAN)
                )
            }
            Err(coilc::Error::InvalidRow { row, reason, .. }) => {
                bail!(COILC_ERR_STATE, "sample {row}: {reason}")
            }
            Err(_) => bail!(COILC_ERR_STATE, "sample {k} does not fit the record"),
        }
    }

    /// The learned input in force on `[t_k, t_{k+1})` into `out` (len
    /// `dof`, N·m with model-based weighting); `k = N` gives `u[N−1]`, which
    /// stays in force at `T`. Allocation-free.
    #[inline]
    pub fn input_at(&self, k: usize, out: &mut [f64]) -> Result<(), Fail> {
        if out.len() != self.dof {
            bail!(
                COILC_ERR_LENGTH,
                "u_out has {} values, the session has {} joints",
                out.len(),
                self.dof
            );
        }
        let n = self.intervals();
        if k > n {
            bail!(COILC_ERR_LENGTH, "sample {k} is past the last sample {n}");
        }
        out.copy_from_slice(self.u.sample(k.min(n - 1)));
        Ok(())
    }

    /// The whole learned input, `N·dof` values sample-major, into `out`.
    pub fn input(&self, out: &mut [f64]) -> Result<(), Fail> {
        let s = self.u.as_slice();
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

    /// Ends the running trial and learns from it: the trial ended at the
    /// latched stop, or completed if every sample `0 … N` was pushed. On
    /// success the input becomes the next trial's and the trial index
    /// advances; on error nothing changes (the trial stays open).
    pub fn update(&mut self) -> Result<(), Fail> {
        if !self.in_trial {
            bail!(
                COILC_ERR_STATE,
                "no trial to learn from: call coilc_session_begin_trial and push its samples"
            );
        }
        let grid = self.reference.grid();
        let rows = self.record.len();
        let (stop_time, reason) = match self.stop {
            Some((ks, why)) => (grid.time(ks), why),
            None if rows == grid.samples() => (grid.duration(), StopReason::Completed),
            None => bail!(
                COILC_ERR_STATE,
                "trial {} has {rows} of {} samples and no stop verdict: push every sample, \
                 or call coilc_session_abort_trial",
                self.trial,
                grid.samples()
            ),
        };
        if rows == 0 {
            bail!(
                COILC_ERR_STATE,
                "trial {} stopped at its first sample ({reason}): nothing to learn; \
                 the start state is outside the stop rule's region (abort the trial)",
                self.trial
            );
        }
        let Some((law, ws)) = self.law.as_mut() else {
            bail!(COILC_ERR_STATE, "no law");
        };
        self.record
            .finish(stop_time, reason)
            .map_err(|e| from_error(&e))?;
        self.u_backup
            .as_mut_slice()
            .copy_from_slice(self.u.as_slice());
        if let Err(e) = law.update(&self.record, &self.reference, &self.u0, &mut self.u, ws) {
            self.u
                .as_mut_slice()
                .copy_from_slice(self.u_backup.as_slice());
            return Err(from_error(&e));
        }
        self.history.push(TrialSummary {
            stop_time_s: stop_time,
            reason,
            max_error_rad: self.record.max_error_norm(),
        });
        self.trial += 1;
        self.in_trial = false;
        self.stop = None;
        Ok(())
    }

    /// Drops the running trial without learning (an operator stop, a fault):
    /// the input and trial index stay.
    pub fn abort_trial(&mut self) -> Result<(), Fail> {
        if !self.in_trial {
            bail!(COILC_ERR_STATE, "no trial is running");
        }
        self.in_trial = false;
        self.stop = None;
        self.record.clear();
        Ok(())
    }

    /// The trial the current input is for (0-based).
    pub fn trial(&self) -> usize {
        self.trial
    }

    /// The history entry of learned trial `l < trial()`.
    pub fn trial_info(&self, l: usize) -> Result<TrialSummary, Fail> {
        match self.history.get(l) {
            Some(t) => Ok(*t),
            None => bail!(
                COILC_ERR_LENGTH,
                "trial {l} has no record: {} trials learned so far",
                self.history.len()
            ),
        }
    }

    fn law(&self) -> Result<&LearningLaw, Fail> {
        match &self.law {
            Some((law, _)) => Ok(law),
            None => bail!(COILC_ERR_STATE, "no law: call coilc_session_set_law first"),
        }
    }

    /// Writes the learning state (trial index, grid, law, input, history)
    /// to `path` atomically: a temporary file in the same directory,
    /// flushed to disk, then renamed over `path`.
    pub fn save(&self, path: &Path) -> Result<(), Fail> {
        let law = self.law()?;
        let mut st = LearningState::new(self.trial, &self.u, law, self.reference.grid())
            .map_err(|e| from_error(&e))?;
        for t in &self.history {
            st.record_trial(t.stop_time_s, t.reason, t.max_error_rad);
        }
        atomic_write(path, st.to_json().as_bytes())
    }

    /// Reads a state written by [`Session::save`] and continues from it:
    /// refuses a state of another arm size, grid or law
    /// (`COILC_ERR_INCOMPATIBLE`, naming the difference).
    pub fn load(&mut self, path: &Path) -> Result<(), Fail> {
        self.not_in_trial("load a learning state")?;
        let law = self.law()?;
        let limit = STATE_FILE_SLACK + 64 * self.u.as_slice().len() as u64;
        let io = |e: std::io::Error| fail(COILC_ERR_IO, format_args!("{}: {e}", path.display()));
        // The library's one capped reader, with this session's tighter cap.
        let bytes =
            match coilc::persist::read_capped(path, limit.min(coilc::persist::MAX_INPUT_BYTES)) {
                Ok(b) => b,
                Err(e) if e.kind() == std::io::ErrorKind::InvalidData => bail!(
                    COILC_ERR_INCOMPATIBLE,
                    "{e}: too large for this session's state"
                ),
                Err(e) => return Err(io(e)),
            };
        let incompatible = |e: coilc::Error| {
            fail(
                COILC_ERR_INCOMPATIBLE,
                format_args!("{}: {e}", path.display()),
            )
        };
        let Ok(text) = String::from_utf8(bytes) else {
            bail!(
                COILC_ERR_INCOMPATIBLE,
                "{}: not a learning state (not UTF-8 text)",
                path.display()
            );
        };
        let st = LearningState::from_json(&text).map_err(incompatible)?;
        st.check_compatible(law, self.reference.grid(), self.dof)
            .map_err(incompatible)?;
        let u = st.input().map_err(incompatible)?;
        let history = st
            .history()
            .iter()
            .map(|t| TrialSummary {
                stop_time_s: t.stop_time_s(),
                reason: t.stop_reason(),
                max_error_rad: t.max_error_rad(),
            })
            .collect();
        self.u.as_mut_slice().copy_from_slice(u.as_slice());
        self.trial = st.trial();
        self.history = history;
        Ok(())
    }
}

/// Writes `bytes` to `path` atomically ([`coilc::persist::write_atomic`]:
/// a uniquely named temporary file in the same folder, fsync, rename, fsync
/// the folder) — a reader sees the old file or the new one, never a part.
fn atomic_write(path: &Path, bytes: &[u8]) -> Result<(), Fail> {
    coilc::persist::write_atomic(path, bytes).map_err(|e| {
        fail(
            COILC_ERR_IO,
            format_args!("writing {}: {e}", path.display()),
        )
    })
}
