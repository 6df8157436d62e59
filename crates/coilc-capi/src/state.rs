//! Adapter for the library's learning state.
//!
//! The C ABI persists the learned input through `LearningState` (trial
//! index, grid, law, input, stop history; versioned JSON). Until the library
//! provides that type with serialisation, this module implements the same
//! API (`new`, `trial`, `grid`, `input`, `record_trial`, `history`,
//! `check_compatible`, `to_json`, `from_json`) so that switching to the
//! library's type is one `use` line in `session.rs`.

use coilc::ilc::{LearningLaw, LearningSignal, StopReason, Weighting};
use coilc::{Error, Result, Signal, TimeGrid};
use serde::{Deserialize, Serialize};

const FORMAT: &str = "coilc-learning-state";
const VERSION: u32 = 1;

/// One trial of the history: stop time (s), reason, `sup ‖e‖₂` (rad).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct TrialStop {
    stop_time_s: f64,
    stop_reason: String,
    max_error_rad: f64,
}

impl TrialStop {
    pub(crate) fn stop_time_s(&self) -> f64 {
        self.stop_time_s
    }
    pub(crate) fn stop_reason(&self) -> StopReason {
        parse_reason(&self.stop_reason).unwrap_or(StopReason::Completed)
    }
    pub(crate) fn max_error_rad(&self) -> f64 {
        self.max_error_rad
    }
}

fn parse_reason(s: &str) -> Option<StopReason> {
    let joint = |t: &str| t.parse::<usize>().ok().filter(|j| *j >= 1).map(|j| j - 1);
    Some(match s.split_once(':') {
        None if s == "completed" => StopReason::Completed,
        None if s == "error_bound" => StopReason::ErrorBound,
        Some(("position_min", j)) => StopReason::PositionMin(joint(j)?),
        Some(("position_max", j)) => StopReason::PositionMax(joint(j)?),
        Some(("velocity_min", j)) => StopReason::VelocityMin(joint(j)?),
        Some(("velocity_max", j)) => StopReason::VelocityMax(joint(j)?),
        Some(("braking", j)) => StopReason::Braking(joint(j)?),
        _ => return None,
    })
}

/// The law's settings as plain data.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct LawDesc {
    signal: String,
    gains: Vec<Vec<f64>>,
    weighting: String,
    gamma: f64,
    lead: usize,
    q_filter_hz: Option<f64>,
    torque_limit: Option<Vec<f64>>,
}

impl LawDesc {
    fn of(law: &LearningLaw) -> Self {
        let gains = match &law.signal {
            LearningSignal::D { gd } => vec![gd.clone()],
            LearningSignal::Pd { gp, gd } => vec![gp.clone(), gd.clone()],
            LearningSignal::Acceleration { ga } => vec![ga.clone()],
        };
        Self {
            signal: law.signal.name().into(),
            gains,
            weighting: match law.weighting {
                Weighting::Constant => "constant".into(),
                Weighting::ModelBased => "model_based".into(),
            },
            gamma: law.gamma,
            lead: law.lead,
            q_filter_hz: law.q_filter.map(|f| f.cutoff_hz),
            torque_limit: law.torque_limit.clone(),
        }
    }

    /// The first field that differs: (name, saved, now).
    fn difference(&self, now: &Self) -> Option<(&'static str, String, String)> {
        let d = |name, a: &dyn std::fmt::Debug, b: &dyn std::fmt::Debug| {
            Some((name, format!("{a:?}"), format!("{b:?}")))
        };
        if self.signal != now.signal {
            return d("signal", &self.signal, &now.signal);
        }
        if self.gains != now.gains {
            return d("gains", &self.gains, &now.gains);
        }
        if self.weighting != now.weighting {
            return d("weighting", &self.weighting, &now.weighting);
        }
        if self.gamma != now.gamma {
            return d("gamma", &self.gamma, &now.gamma);
        }
        if self.lead != now.lead {
            return d("lead", &self.lead, &now.lead);
        }
        if self.q_filter_hz != now.q_filter_hz {
            return d("q_filter", &self.q_filter_hz, &now.q_filter_hz);
        }
        if self.torque_limit != now.torque_limit {
            return d("torque_limit", &self.torque_limit, &now.torque_limit);
        }
        None
    }
}

/// The state after some trials were learned from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct LearningState {
    format: String,
    version: u32,
    trial: usize,
    dof: usize,
    h: f64,
    intervals: usize,
    law: LawDesc,
    u: Vec<f64>,
    history: Vec<TrialStop>,
}

fn bad(reason: String) -> Error {
    Error::InvalidParameter {
        name: "learning state".into(),
        reason,
    }
}

fn check_finite(u: &[f64], dof: usize) -> Result<()> {
    match u.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(bad(format!(
            "u is not finite at sample {} joint {}",
            i / dof,
            i % dof + 1
        ))),
        None => Ok(()),
    }
}

impl LearningState {
    pub(crate) fn new(trial: usize, u: &Signal, law: &LearningLaw, grid: TimeGrid) -> Result<Self> {
        let dof = u.dof();
        law.validate(dof)?;
        if u.samples() != grid.intervals {
            return Err(Error::DimensionMismatch {
                argument: "learning state u",
                expected: grid.intervals,
                found: u.samples(),
            });
        }
        check_finite(u.as_slice(), dof)?;
        Ok(Self {
            format: FORMAT.into(),
            version: VERSION,
            trial,
            dof,
            h: grid.h,
            intervals: grid.intervals,
            law: LawDesc::of(law),
            u: u.as_slice().to_vec(),
            history: Vec::new(),
        })
    }

    pub(crate) fn trial(&self) -> usize {
        self.trial
    }

    pub(crate) fn input(&self) -> Result<Signal> {
        check_finite(&self.u, self.dof)?;
        Signal::from_vec(self.dof, self.u.clone())
    }

    pub(crate) fn record_trial(&mut self, stop_time_s: f64, reason: StopReason, max_error: f64) {
        self.history.push(TrialStop {
            stop_time_s,
            stop_reason: reason.to_string(),
            max_error_rad: max_error,
        });
    }

    pub(crate) fn history(&self) -> &[TrialStop] {
        &self.history
    }

    pub(crate) fn check_compatible(
        &self,
        law: &LearningLaw,
        grid: TimeGrid,
        dof: usize,
    ) -> Result<()> {
        let refuse = |what: &str, saved: String, now: String| {
            Err(bad(format!(
                "the saved state's {what} is {saved}, this run's is {now}; \
                 the state belongs to another arm, grid or law"
            )))
        };
        if self.dof != dof {
            return refuse("dof (joints)", self.dof.to_string(), dof.to_string());
        }
        if self.h != grid.h {
            return refuse(
                "grid step h",
                format!("{} s", self.h),
                format!("{} s", grid.h),
            );
        }
        if self.intervals != grid.intervals {
            return refuse(
                "grid intervals",
                self.intervals.to_string(),
                grid.intervals.to_string(),
            );
        }
        if let Some((field, saved, now)) = self.law.difference(&LawDesc::of(law)) {
            return refuse(&format!("law's {field}"), saved, now);
        }
        Ok(())
    }

    pub(crate) fn to_json(&self) -> String {
        // Plain data with string keys: serialisation cannot fail.
        serde_json::to_string(self).unwrap_or_default()
    }

    pub(crate) fn from_json(text: &str) -> Result<Self> {
        let s: Self = serde_json::from_str(text).map_err(|e| bad(e.to_string()))?;
        if s.format != FORMAT {
            return Err(bad(format!(
                "`format` is {:?}, expected {FORMAT:?}",
                s.format
            )));
        }
        if s.version != VERSION {
            return Err(bad(format!(
                "version {} is not supported (this library reads version {VERSION})",
                s.version
            )));
        }
        TimeGrid::new(s.h, s.intervals).map_err(|e| bad(e.to_string()))?;
        if s.dof == 0 || s.intervals.checked_mul(s.dof) != Some(s.u.len()) {
            return Err(bad(format!(
                "u has {} values, expected intervals·dof = {}·{}",
                s.u.len(),
                s.intervals,
                s.dof
            )));
        }
        check_finite(&s.u, s.dof)?;
        for (l, t) in s.history.iter().enumerate() {
            if !(t.stop_time_s.is_finite() && t.max_error_rad.is_finite())
                || parse_reason(&t.stop_reason).is_none()
            {
                return Err(bad(format!("history of trial {l} is not valid")));
            }
        }
        Ok(s)
    }
}
