//! The session's state file: the learning state (input, trial index, law,
//! grid, history) under a compatibility key that also covers the stop
//! rule and its workspace constraints, the predictive option, the
//! trajectory and the weighting model.
//!
//! ```json
//! {"format": "coilc-session-state", "version": 1,
//!  "key": {"dof", "h", "intervals", "rule", "workspace", "predictive",
//!          "trajectory_sha256", "weighting_model"},
//!  "state": { …a coilc-learning-state object… }}
//! ```

use std::path::Path;

use sha2::{Digest, Sha256};

use super::{Session, SessionError, SessionResult, TrialSummary, MAX_TRIAL};
use crate::ilc::{LearningLaw, LearningState, StopReason, StopRule, Workspace};
use crate::{Model, Reference, Signal};

/// Version of the session state format.
pub const SESSION_STATE_VERSION: u32 = 1;

const FORMAT: &str = "coilc-session-state";

/// Bytes a state file may have beyond 64 per input value.
const FILE_SLACK: u64 = 16 << 20;

/// What a state file must share with the session that loads it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SessionKey {
    /// Joints.
    pub dof: usize,
    /// Grid step, s.
    pub h: f64,
    /// Grid intervals `N`.
    pub intervals: usize,
    /// The stop rule, every parameter but its workspace constraints (its
    /// `Debug` form: exact floats).
    pub rule: String,
    /// The rule's workspace constraints, every parameter (`Debug` form),
    /// and the model their frames were resolved on (name and SHA-256);
    /// empty (and absent from the file) when there are none, so files
    /// written before workspace constraints existed still load.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub workspace: String,
    /// Whether the COILC and braking rules stop one sample ahead.
    pub predictive: bool,
    /// SHA-256 of the trajectory (`h`, `N`, `q_d`, `q̇_d`, `q̈_d` bits).
    pub trajectory_sha256: String,
    /// `none`, or the weighting model's name and SHA-256.
    pub weighting_model: String,
}

#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct SessionFile {
    format: String,
    version: u32,
    key: SessionKey,
    state: serde_json::Value,
}

fn hex(d: &[u8]) -> String {
    use std::fmt::Write as _;
    d.iter().fold(String::new(), |mut s, b| {
        let _ = write!(s, "{b:02x}");
        s
    })
}

/// SHA-256 of a trajectory's grid and samples (bit patterns).
pub(super) fn trajectory_sha256(r: &Reference) -> String {
    let mut h = Sha256::new();
    h.update(r.grid().h().to_bits().to_le_bytes());
    h.update((r.grid().intervals() as u64).to_le_bytes());
    h.update((r.dof() as u64).to_le_bytes());
    for s in [r.q(), r.qd(), r.qdd()] {
        for v in s.as_slice() {
            h.update(v.to_bits().to_le_bytes());
        }
    }
    hex(&h.finalize())
}

/// `name sha256:…` of a model (its full parameter set, `Debug` form).
pub(super) fn model_key(m: &Model) -> String {
    let d = Sha256::digest(format!("{m:?}").as_bytes());
    format!("{} sha256:{}", m.name(), hex(&d))
}

/// The key's `rule` and `workspace` fields of `rule`: the rule without
/// its workspace (the `Debug` form keys had before workspace constraints
/// existed), and the constraints with the model they were resolved on —
/// not the model's whole `Debug` form, which would make the key (and a
/// refusal's message) kilobytes long.
fn rule_keys(rule: &StopRule) -> (String, String) {
    let ws = rule.workspace();
    let Some(model) = ws.model() else {
        return (format!("{rule:?}"), String::new());
    };
    let bare = rule
        .clone()
        .with_workspace(Workspace::none())
        .map_or_else(|_| format!("{rule:?}"), |r| format!("{r:?}"));
    let constraints: Vec<_> = ws.constraints().collect();
    (bare, format!("on {}: {constraints:?}", model_key(model)))
}

/// The postcondition of an update or a load: every input value finite
/// and within the law's torque clamp.
pub(super) fn check_input(u: &Signal, law: &LearningLaw) -> SessionResult<()> {
    let dof = u.dof();
    for (i, v) in u.as_slice().iter().enumerate() {
        let (k, j) = (i / dof, i % dof);
        if !v.is_finite() {
            return Err(SessionError::NonFinite {
                argument: "updated input",
                sample: k,
                joint: j,
                value: *v,
            });
        }
        if let Some(lim) = &law.torque_limit {
            if v.abs() > lim[j] {
                return Err(SessionError::Invalid(format!(
                    "the input at sample {k} joint {} is {v} N·m, outside the clamp ±{}",
                    j + 1,
                    lim[j]
                )));
            }
        }
    }
    Ok(())
}

impl Session {
    /// This session's compatibility key (`None` before the rule and the
    /// law are set).
    pub fn key(&self) -> Option<SessionKey> {
        let (rule, _) = self.rule.as_ref()?;
        let (_, _, model) = self.law.as_ref()?;
        let g = self.reference.grid();
        let (rule, workspace) = rule_keys(rule);
        Some(SessionKey {
            dof: self.dof(),
            h: g.h(),
            intervals: g.intervals(),
            rule,
            workspace,
            predictive: self.predictive,
            trajectory_sha256: self.trajectory_sha256.clone(),
            weighting_model: model.clone(),
        })
    }

    fn key_or(&self, call: &'static str) -> SessionResult<SessionKey> {
        self.key().ok_or(SessionError::State {
            call,
            why: "the stop rule and the law must be set first",
            trial: self.trial,
        })
    }

    /// The state as JSON text (see the module docs).
    pub fn to_json(&self) -> SessionResult<String> {
        let key = self.key_or("save")?;
        let Some((law, _, _)) = &self.law else {
            return Err(SessionError::Invalid("no law".into()));
        };
        let mut st = LearningState::new(self.trial, &self.u, law, self.reference.grid())?;
        for t in &self.history {
            st.record_trial(t.stop_time_s, t.reason, t.max_error_rad);
        }
        let state: serde_json::Value = serde_json::from_str(&st.to_json())
            .map_err(|e| SessionError::Invalid(format!("learning state: {e}")))?;
        let file = SessionFile {
            format: FORMAT.into(),
            version: SESSION_STATE_VERSION,
            key,
            state,
        };
        serde_json::to_string(&file).map_err(|e| SessionError::Invalid(e.to_string()))
    }

    /// Continues from a state written by [`Session::to_json`]: refused
    /// (nothing changes) when its key differs from this session's (the
    /// error names the field and both values), when its trial index is not
    /// the length of its history (or is `usize::MAX`), or when its input
    /// is not finite or outside the clamp. Not while a trial is open.
    pub fn load_json(&mut self, text: &str) -> SessionResult<()> {
        self.setup_allowed("load")?;
        let key = self.key_or("load")?;
        let bad = |s: String| SessionError::Incompatible(s);
        let file: SessionFile =
            serde_json::from_str(text).map_err(|e| bad(format!("not a {FORMAT} file: {e}")))?;
        if file.format != FORMAT {
            return Err(bad(format!(
                "`format` is {:?}, expected {FORMAT:?}",
                file.format
            )));
        }
        if file.version != SESSION_STATE_VERSION {
            return Err(bad(format!(
                "version {} is not supported (this library reads {SESSION_STATE_VERSION})",
                file.version
            )));
        }
        let k = &file.key;
        let differ = |what: &str, saved: &dyn std::fmt::Debug, now: &dyn std::fmt::Debug| {
            Err(bad(format!(
                "the saved state's {what} is {saved:?}, this session's is {now:?}; \
                 the state belongs to another setup"
            )))
        };
        if k.dof != key.dof {
            return differ("dof", &k.dof, &key.dof);
        }
        if k.h != key.h {
            return differ("grid step h (s)", &k.h, &key.h);
        }
        if k.intervals != key.intervals {
            return differ("grid intervals", &k.intervals, &key.intervals);
        }
        if k.rule != key.rule {
            return differ("stop rule", &k.rule, &key.rule);
        }
        if k.workspace != key.workspace {
            let show = |s: &str| {
                if s.is_empty() {
                    "none".to_string()
                } else {
                    s.to_string()
                }
            };
            return differ(
                "workspace constraints",
                &show(&k.workspace),
                &show(&key.workspace),
            );
        }
        if k.predictive != key.predictive {
            return differ("predictive stop", &k.predictive, &key.predictive);
        }
        if k.trajectory_sha256 != key.trajectory_sha256 {
            return differ(
                "trajectory (sha256)",
                &k.trajectory_sha256,
                &key.trajectory_sha256,
            );
        }
        if k.weighting_model != key.weighting_model {
            return differ("weighting model", &k.weighting_model, &key.weighting_model);
        }
        let st =
            LearningState::from_json(&file.state.to_string()).map_err(|e| bad(e.to_string()))?;
        let Some((law, _, _)) = &self.law else {
            return Err(SessionError::Invalid("no law".into()));
        };
        st.check_compatible(law, self.reference.grid(), self.dof())
            .map_err(|e| bad(e.to_string()))?;
        if st.trial() > MAX_TRIAL || st.trial() != st.history().len() {
            return Err(bad(format!(
                "the trial index {} does not match the {} trials of its history",
                st.trial(),
                st.history().len()
            )));
        }
        let u = st.input().map_err(|e| bad(e.to_string()))?;
        check_input(&u, law).map_err(|e| bad(e.to_string()))?;
        let history = st
            .history()
            .iter()
            .map(|t| {
                // Samples pushed follow from the stop time: a stop at
                // `t_k` pushed `0 … k−1`; a full or cut-short trial also
                // pushed the sample at its end.
                let g = self.reference.grid();
                let k = (t.stop_time_s() / g.h()).round().max(0.0) as usize;
                let samples = match t.stop_reason() {
                    StopReason::Completed | StopReason::EndedByDriver => k + 1,
                    _ => k,
                };
                TrialSummary {
                    stop_time_s: t.stop_time_s(),
                    reason: t.stop_reason(),
                    max_error_rad: t.max_error_rad(),
                    samples,
                }
            })
            .collect();
        self.u.as_mut_slice().copy_from_slice(u.as_slice());
        self.trial = st.trial();
        self.history = history;
        self.last = None;
        Ok(())
    }

    /// Writes the state to `path` atomically
    /// ([`crate::persist::write_atomic`]).
    pub fn save(&self, path: &Path) -> SessionResult<()> {
        let text = self.to_json()?;
        crate::persist::write_atomic(path, text.as_bytes())
            .map_err(|e| SessionError::Io(format!("writing {}: {e}", path.display())))
    }

    /// Reads `path` (at most 16 MiB plus 64 bytes per input value) and
    /// [`Session::load_json`]s it; errors name the file.
    pub fn load(&mut self, path: &Path) -> SessionResult<()> {
        self.setup_allowed("load")?;
        let limit = FILE_SLACK + 64 * self.u.as_slice().len() as u64;
        // The library's one capped reader, with this session's tighter cap.
        let bytes = crate::persist::read_capped(path, limit.min(crate::persist::MAX_INPUT_BYTES))
            .map_err(|e| match e.kind() {
            std::io::ErrorKind::InvalidData => {
                SessionError::Incompatible(format!("{e}: too large for this session's state"))
            }
            _ => SessionError::Io(format!("{}: {e}", path.display())),
        })?;
        let text = String::from_utf8(bytes).map_err(|_| {
            SessionError::Incompatible(format!("{}: not a state file (not UTF-8)", path.display()))
        })?;
        self.load_json(&text).map_err(|e| match e {
            SessionError::Incompatible(s) => {
                SessionError::Incompatible(format!("{}: {s}", path.display()))
            }
            other => other,
        })
    }
}
