//! The robot side: one learning session per arm, with one safety contract
//! that the Rust, C (`coilc-capi`) and Python (`coilc.Learner`) drivers
//! share (docs/robot-session.md).
//!
//! A [`Session`] owns the desired trajectory, the stop monitor, the trial
//! record, the law and its workspace, the learned input and the history of
//! learned trials, and enforces the order of the calls of a trial:
//!
//! ```text
//! begin_trial → { check(k) → input_at(k) → push(k) }* → finish → update
//! ```
//!
//! - `check(k)` latches the first stop; later checks repeat it. A
//!   non-finite value in any argument stops under every rule.
//! - `push(k)` is refused unless sample `k` was checked (and continued) and
//!   no stop is latched, so the law never learns an unchecked or post-stop
//!   sample. Samples are indices `k` (`t_k = k·h`), never times.
//! - `finish` ends the trial: at the latched sample's time, at `T` when
//!   every sample was pushed, or — a trial the driver cut short without a
//!   stop — at the last pushed sample ([`StopReason::EndedByDriver`], never
//!   accurate).
//! - `update` (once per finished trial) learns and checks the new input
//!   (finite, within the torque clamp); on any failure the old input stays.
//!
//! Every call either succeeds or leaves the session as it was. The
//! per-sample calls ([`Session::check`], [`Session::input_at`],
//! [`Session::push`]) allocate nothing, also when they fail, take no lock
//! and dispatch by `match` only.
//!
//! The COILC and braking rules stop *predictively* by default
//! ([`Session::set_predictive`]): a sampled loop sees a crossing one
//! sample late, so the session stops at sample `k` when the state
//! predicted one step ahead, `q + h·q̇ + ½h²·q̈`, would cross (`q̈` the last
//! pushed acceleration, or `(q̇_k − q̇_{k−1})/h` when none was given). The
//! simulator brackets and bisects the exact crossing instead and does not
//! use this.

mod error;
mod state;
mod workspace;

use crate::ilc::{
    LawWorkspace, LearningLaw, StopMonitor, StopReason, StopRule, TrialRecord, Verdict,
};
use crate::{Model, Reference, Signal};

pub use error::{ErrorKind, SessionError};
pub use state::{SessionKey, SESSION_STATE_VERSION};
pub use workspace::parse_workspace;

/// Result of a session call.
pub type SessionResult<T> = std::result::Result<T, SessionError>;

/// What a finished trial did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrialSummary {
    /// `S_l`, when the trial ended, s (`T` when it ran to the end).
    pub stop_time_s: f64,
    /// Why it ended.
    pub reason: StopReason,
    /// `sup_k ‖q_d[k] − q[k]‖₂` over the pushed samples, rad.
    pub max_error_rad: f64,
    /// Samples pushed (and learned from).
    pub samples: usize,
}

impl TrialSummary {
    /// Ran to `T` (every sample pushed, no stop) with `sup ‖e‖₂ ≤ mu`
    /// (rad). A stopped or cut-short trial is never accurate.
    pub fn accurate(&self, mu: f64) -> bool {
        self.reason.is_completed() && self.max_error_rad <= mu
    }
}

/// Where the session is in its trial cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    /// No trial yet, or the last one was aborted.
    Idle,
    /// Between `begin_trial` and `finish`.
    Running,
    /// Finished, not yet learned from.
    Finished,
    /// Learned from; the next call is `begin_trial`.
    Learned,
}

/// One robot-side learning session (see the module docs).
#[derive(Debug, Clone)]
pub struct Session {
    reference: Reference,
    trajectory_sha256: String,
    rule: Option<(StopRule, StopMonitor)>,
    predictive: bool,
    law: Option<(LearningLaw, LawWorkspace, String)>,
    u0: Signal,
    u: Signal,
    u_backup: Signal,
    record: TrialRecord,
    // per-sample scratch, len dof (ahead: 2·dof); the last pushed q̇ and
    // q̈ are read from the record, not copied
    e: Vec<f64>,
    zeros: Vec<f64>,
    qdd_last: Vec<f64>,
    qdd_given: bool,
    ahead: Vec<f64>,
    trial: usize,
    phase: Phase,
    /// The sample whose check said "continue" and that may be pushed next.
    checked: Option<usize>,
    stop: Option<(usize, StopReason)>,
    last: Option<TrialSummary>,
    history: Vec<TrialSummary>,
}

/// Largest trial index a session reaches; `usize::MAX` is refused in
/// state files (it would wrap on the next update).
const MAX_TRIAL: usize = usize::MAX - 1;

impl Session {
    /// A session along `reference` (`q_d`, `q̇_d`, `q̈_d` on the grid
    /// `t_k = k·h`, `k = 0 … N`), learned input `u₀ = 0`, trial 0,
    /// predictive stops on. Set the rule and the law before the first
    /// trial.
    pub fn new(reference: Reference) -> SessionResult<Self> {
        let grid = reference.grid();
        let dof = reference.dof();
        let record = TrialRecord::new(grid, dof)?;
        let u0 = Signal::zeros(grid.intervals(), dof);
        Ok(Self {
            trajectory_sha256: state::trajectory_sha256(&reference),
            reference,
            rule: None,
            predictive: true,
            law: None,
            u: u0.clone(),
            u_backup: u0.clone(),
            u0,
            record,
            e: vec![0.0; dof],
            zeros: vec![0.0; dof],
            qdd_last: vec![0.0; dof],
            qdd_given: false,
            ahead: vec![0.0; 2 * dof],
            trial: 0,
            phase: Phase::Idle,
            checked: None,
            stop: None,
            last: None,
            history: Vec::new(),
        })
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.reference.dof()
    }

    /// The desired trajectory.
    pub fn reference(&self) -> &Reference {
        &self.reference
    }

    /// The stop rule, if set.
    pub fn rule(&self) -> Option<&StopRule> {
        self.rule.as_ref().map(|(r, _)| r)
    }

    /// The law, if set.
    pub fn law(&self) -> Option<&LearningLaw> {
        self.law.as_ref().map(|(l, _, _)| l)
    }

    /// Whether the COILC and braking rules stop one sample ahead.
    pub fn predictive(&self) -> bool {
        self.predictive
    }

    /// The trial the current input is for (0-based).
    pub fn trial(&self) -> usize {
        self.trial
    }

    /// Every learned trial, trial 0 first (`history().len() == trial()`).
    pub fn history(&self) -> &[TrialSummary] {
        &self.history
    }

    /// The last finished trial (learned or not), until the next
    /// `begin_trial`.
    pub fn last_trial(&self) -> Option<&TrialSummary> {
        self.last.as_ref()
    }

    /// The learned input `u` (`N × dof`, N·m with model-based weighting).
    pub fn input(&self) -> &Signal {
        &self.u
    }

    /// `true` between `begin_trial` and `finish`.
    pub fn running(&self) -> bool {
        self.phase == Phase::Running
    }

    /// The latched stop `(sample, reason)` of the running trial.
    pub fn latched_stop(&self) -> Option<(usize, StopReason)> {
        self.stop
    }

    fn setup_allowed(&self, what: &'static str) -> SessionResult<()> {
        match self.phase {
            Phase::Running | Phase::Finished => Err(SessionError::State {
                call: what,
                why: "a trial is open: update or abort it first",
                trial: self.trial,
            }),
            Phase::Idle | Phase::Learned => Ok(()),
        }
    }

    /// Sets the stop rule (validated for the session's `dof`).
    pub fn set_rule(&mut self, rule: StopRule) -> SessionResult<()> {
        self.setup_allowed("set_rule")?;
        let monitor = StopMonitor::new(&rule, &self.reference)?;
        self.rule = Some((rule, monitor));
        Ok(())
    }

    /// Turns the one-sample-ahead stop of the COILC and braking rules on
    /// or off (on by default; turn it off to reproduce the simulator's
    /// sample-level decisions).
    pub fn set_predictive(&mut self, on: bool) -> SessionResult<()> {
        self.setup_allowed("set_predictive")?;
        self.predictive = on;
        Ok(())
    }

    /// Sets the learning law; `estimate` is the controller's model for
    /// model-based weighting (`W = M̂(q)`, required then, ignored with
    /// constant weighting). The learned input so far is kept.
    pub fn set_law(&mut self, law: LearningLaw, estimate: Option<&Model>) -> SessionResult<()> {
        self.setup_allowed("set_law")?;
        let (ws, key) = match (law.weighting, estimate) {
            (crate::ilc::Weighting::ModelBased, Some(m)) => (
                LawWorkspace::with_estimate(&law, &self.reference, m)?,
                state::model_key(m),
            ),
            (crate::ilc::Weighting::ModelBased, None) => {
                return Err(SessionError::Invalid(
                    "model-based weighting needs the controller's estimate model".into(),
                ))
            }
            (crate::ilc::Weighting::Constant, _) => {
                (LawWorkspace::new(&law, &self.reference)?, "none".into())
            }
        };
        self.law = Some((law, ws, key));
        Ok(())
    }

    /// Starts the next trial. Needs the rule and the law, and refused
    /// while a trial is open (running, or finished and not learned).
    pub fn begin_trial(&mut self) -> SessionResult<()> {
        self.setup_allowed("begin_trial")?;
        if self.rule.is_none() {
            return Err(SessionError::State {
                call: "begin_trial",
                why: "no stop rule: set it first",
                trial: self.trial,
            });
        }
        if self.law.is_none() {
            return Err(SessionError::State {
                call: "begin_trial",
                why: "no law: set it first",
                trial: self.trial,
            });
        }
        self.record.clear();
        self.stop = None;
        self.checked = None;
        self.last = None;
        self.qdd_given = false;
        self.qdd_last.fill(0.0);
        self.phase = Phase::Running;
        Ok(())
    }

    fn running_or(&self, call: &'static str) -> SessionResult<()> {
        if self.phase != Phase::Running {
            return Err(SessionError::State {
                call,
                why: match self.phase {
                    Phase::Finished => "the trial is finished: call update (or abort_trial)",
                    _ => "no trial is running: call begin_trial first",
                },
                trial: self.trial,
            });
        }
        Ok(())
    }

    fn len_ok(&self, argument: &'static str, x: &[f64]) -> SessionResult<()> {
        if x.len() != self.dof() {
            return Err(SessionError::Length {
                argument,
                expected: self.dof(),
                found: x.len(),
            });
        }
        Ok(())
    }

    /// The sample `k` must be the next one to push.
    fn next_sample(&self, k: usize) -> SessionResult<()> {
        let last = self.reference.grid().intervals();
        let next = self.record.len();
        if k > last || k != next {
            return Err(SessionError::Sample { k, next, last });
        }
        Ok(())
    }

    /// Continue or stop at sample `k` (the next one to push, `k ≤ N`)
    /// with measured `q` (rad) and `q̇` (rad/s), len `dof`. The first stop
    /// is latched: later checks repeat it and pushes are refused. Any
    /// non-finite value stops ([`StopReason::NonFinite`]).
    /// Allocation-free.
    #[inline]
    pub fn check(&mut self, k: usize, q: &[f64], qd: &[f64]) -> SessionResult<Verdict> {
        self.running_or("check")?;
        if let Some((_, why)) = self.stop {
            return Ok(Verdict::Stop(why));
        }
        self.len_ok("q", q)?;
        self.len_ok("qd", qd)?;
        self.next_sample(k)?;
        let Some((_, monitor)) = &self.rule else {
            return Err(SessionError::State {
                call: "check",
                why: "no stop rule",
                trial: self.trial,
            });
        };
        let v = if self.predictive {
            let h = self.reference.grid().h();
            // `k` is the next row (`next_sample`), so row `k − 1` is the
            // last pushed sample.
            let qdd_prev: &[f64] = match k.checked_sub(1) {
                None => &self.zeros,
                Some(p) if self.qdd_given => self.record.qdd().sample(p),
                Some(p) => {
                    // No measured q̈: the backward difference of the velocity.
                    let qd_prev = self.record.qd().sample(p);
                    for ((a, v), v0) in self.qdd_last.iter_mut().zip(qd).zip(qd_prev) {
                        *a = (v - v0) / h;
                    }
                    &self.qdd_last
                }
            };
            monitor.check_ahead(k, q, qd, qdd_prev, h, &mut self.ahead)?
        } else {
            monitor.check(k, q, qd)?
        };
        match v {
            Verdict::Stop(why) => {
                self.stop = Some((k, why));
                self.checked = None;
            }
            Verdict::Continue => self.checked = Some(k),
        }
        Ok(v)
    }

    /// The learned input in force on `[t_k, t_{k+1})` into `out` (len
    /// `dof`); `k = N` gives `u[N−1]`, which stays in force at `T`.
    /// Allocation-free.
    #[inline]
    pub fn input_at(&self, k: usize, out: &mut [f64]) -> SessionResult<()> {
        if out.len() != self.dof() {
            return Err(SessionError::Length {
                argument: "u_out",
                expected: self.dof(),
                found: out.len(),
            });
        }
        let n = self.reference.grid().intervals();
        if k > n {
            return Err(SessionError::Sample {
                k,
                next: k,
                last: n,
            });
        }
        out.copy_from_slice(self.u.sample(k.min(n - 1)));
        Ok(())
    }

    /// Records sample `k`: measured `q` (rad), `q̇` (rad/s), `q̈` (rad/s²;
    /// `None` when not measured — the record keeps zeros and the
    /// predictive stop estimates it), applied `τ` (N·m), all finite, len
    /// `dof`. Refused unless `check(k)` continued and no stop is latched.
    /// Allocation-free.
    #[inline]
    pub fn push(
        &mut self,
        k: usize,
        q: &[f64],
        qd: &[f64],
        qdd: Option<&[f64]>,
        tau: &[f64],
    ) -> SessionResult<()> {
        self.running_or("push")?;
        if let Some((ks, why)) = self.stop {
            return Err(SessionError::Stopped {
                sample: ks,
                reason: why,
            });
        }
        self.len_ok("q", q)?;
        self.len_ok("qd", qd)?;
        self.len_ok("tau", tau)?;
        if let Some(a) = qdd {
            self.len_ok("qdd", a)?;
        }
        self.next_sample(k)?;
        if self.checked != Some(k) {
            return Err(SessionError::Unchecked { k });
        }
        let n = self.reference.grid().intervals();
        let qdd_row = qdd.unwrap_or(&self.zeros);
        for ((e, yd), y) in self.e.iter_mut().zip(self.reference.q().sample(k)).zip(q) {
            *e = yd - y;
        }
        let uk = self.u.sample(k.min(n - 1));
        let t = self.reference.grid().time(k);
        match self.record.push(t, true, q, qd, qdd_row, tau, uk, &self.e) {
            Ok(()) => {}
            Err(crate::Error::NonFiniteSample {
                argument, joint, ..
            }) => {
                let value = match argument {
                    "q" => q.get(joint),
                    "qd" => qd.get(joint),
                    "qdd" => qdd_row.get(joint),
                    "tau" => tau.get(joint),
                    "u" => uk.get(joint),
                    _ => self.e.get(joint),
                };
                return Err(SessionError::NonFinite {
                    argument,
                    sample: k,
                    joint,
                    value: value.copied().unwrap_or(f64::NAN),
                });
            }
            Err(e) => return Err(e.into()),
        }
        self.checked = None;
        self.qdd_given = qdd.is_some();
        Ok(())
    }

    /// The sample the running trial ends at if finished now: the latched
    /// stop's, `N` when every sample was pushed, else the last pushed one
    /// (`None` before the first push without a stop).
    pub fn end_sample(&self) -> Option<usize> {
        match self.stop {
            Some((ks, _)) => Some(ks),
            None => self.record.len().checked_sub(1),
        }
    }

    /// Ends the running trial (see the module docs) and returns what it
    /// did. Refused when nothing was pushed (abort such a trial).
    pub fn finish(&mut self) -> SessionResult<TrialSummary> {
        self.running_or("finish")?;
        let grid = self.reference.grid();
        let rows = self.record.len();
        if rows == 0 {
            return Err(SessionError::State {
                call: "finish",
                why: "no sample was pushed: nothing to learn (the start state is outside \
                      the rule's region, or the trial never ran); call abort_trial",
                trial: self.trial,
            });
        }
        let (stop_time, reason) = match self.stop {
            Some((ks, why)) => (grid.time(ks), why),
            None if rows == grid.samples() => (grid.duration(), StopReason::Completed),
            None => (grid.time(rows - 1), StopReason::EndedByDriver),
        };
        self.record.finish(stop_time, reason)?;
        let summary = TrialSummary {
            stop_time_s: stop_time,
            reason,
            max_error_rad: self.record.max_error_norm(),
            samples: rows,
        };
        self.last = Some(summary);
        self.phase = Phase::Finished;
        Ok(summary)
    }

    /// [`Session::finish`], checked against the driver's idea of the last
    /// sample `k_end` (the stop sample, or `N` for a full trial): refused,
    /// changing nothing, when they differ.
    pub fn finish_at(&mut self, k_end: usize) -> SessionResult<TrialSummary> {
        self.running_or("finish")?;
        let expected = self.end_sample();
        if expected != Some(k_end) {
            return Err(SessionError::EndMismatch {
                given: k_end,
                expected,
            });
        }
        self.finish()
    }

    /// The sample index of a time `t` (s) on the grid: `round(t/h)` when
    /// `t` lies within `h/4` of it (a driver's `t += h` drifts far less)
    /// and `0 ≤ k ≤ N`.
    pub fn sample_of(&self, t: f64) -> SessionResult<usize> {
        let g = self.reference.grid();
        let x = t / g.h();
        let k = x.round();
        if !(t.is_finite() && k >= 0.0 && k <= g.intervals() as f64 && (x - k).abs() <= 0.25) {
            return Err(SessionError::OffGrid {
                t,
                h: g.h(),
                duration: g.duration(),
            });
        }
        Ok(k as usize)
    }

    /// Learns from the finished trial: `u ← law(record, u)`, checked to be
    /// finite and within the law's torque clamp; the trial index advances.
    /// Refused without `finish` and a second time for the same trial; on
    /// any error the old input and index stay.
    pub fn update(&mut self) -> SessionResult<()> {
        match self.phase {
            Phase::Finished => {}
            Phase::Running => {
                return Err(SessionError::State {
                    call: "update",
                    why: "the trial is not finished: call finish first",
                    trial: self.trial,
                })
            }
            Phase::Learned => {
                return Err(SessionError::State {
                    call: "update",
                    why: "this trial was already learned from; begin the next one",
                    trial: self.trial,
                })
            }
            Phase::Idle => {
                return Err(SessionError::State {
                    call: "update",
                    why: "no finished trial to learn from",
                    trial: self.trial,
                })
            }
        }
        if self.trial >= MAX_TRIAL {
            return Err(SessionError::State {
                call: "update",
                why: "the trial index is at its maximum",
                trial: self.trial,
            });
        }
        let Some(summary) = self.last else {
            return Err(SessionError::State {
                call: "update",
                why: "no finished trial to learn from",
                trial: self.trial,
            });
        };
        let Some((law, ws, _)) = self.law.as_mut() else {
            return Err(SessionError::State {
                call: "update",
                why: "no law",
                trial: self.trial,
            });
        };
        self.u_backup
            .as_mut_slice()
            .copy_from_slice(self.u.as_slice());
        let result = law
            .update(&self.record, &self.reference, &self.u0, &mut self.u, ws)
            .map_err(SessionError::from)
            .and_then(|()| state::check_input(&self.u, law));
        if let Err(e) = result {
            self.u
                .as_mut_slice()
                .copy_from_slice(self.u_backup.as_slice());
            return Err(e);
        }
        self.history.push(summary);
        self.trial += 1;
        self.phase = Phase::Learned;
        Ok(())
    }

    /// [`Session::finish`] when the trial is still running, then
    /// [`Session::update`]; on error the session is as before the call (a
    /// trial this call finished is open again). The C ABI's
    /// `coilc_session_update`.
    pub fn finish_and_update(&mut self) -> SessionResult<TrialSummary> {
        let finished_here = self.phase == Phase::Running;
        let summary = if finished_here {
            self.finish()?
        } else {
            match (self.phase, self.last) {
                (Phase::Finished, Some(t)) => t,
                _ => {
                    // update() names the phase.
                    self.update()?;
                    return Err(SessionError::State {
                        call: "update",
                        why: "no finished trial",
                        trial: self.trial,
                    });
                }
            }
        };
        if let Err(e) = self.update() {
            if finished_here {
                // `finish` changed only the phase and the summary (the
                // record's stop time is rewritten by the next finish).
                self.phase = Phase::Running;
                self.last = None;
            }
            return Err(e);
        }
        Ok(summary)
    }

    /// Drops the open trial (running or finished, not learned) without
    /// learning: the input and trial index stay.
    pub fn abort_trial(&mut self) -> SessionResult<()> {
        match self.phase {
            Phase::Running | Phase::Finished => {}
            _ => {
                return Err(SessionError::State {
                    call: "abort_trial",
                    why: "no trial is open",
                    trial: self.trial,
                })
            }
        }
        self.phase = Phase::Idle;
        self.stop = None;
        self.checked = None;
        self.last = None;
        self.record.clear();
        Ok(())
    }

    /// The record of the open or last finished trial.
    pub fn record(&self) -> &TrialRecord {
        &self.record
    }
}
