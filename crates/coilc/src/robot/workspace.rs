//! Workspace constraints on the robot side: the session's COILC or braking
//! rule also stops when a constrained point of the arm reaches its region
//! (docs/robot-session.md, docs/workspace.md). The constraints are the
//! experiment file's `[[workspace]]` tables, parsed by the one parser
//! ([`crate::experiment::WorkspaceSpec`]) and resolved on the controller's
//! model; the C ABI (`coilc_session_set_workspace`) and Python
//! (`Learner.set_workspace`) call [`Session::set_workspace_toml`].

use serde::Deserialize;

use super::{Session, SessionError, SessionResult};
use crate::experiment::WorkspaceSpec;
use crate::ilc::{Workspace, WorkspaceConstraint};
use crate::Model;

/// The text of one or more `[[workspace]]` tables and nothing else.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Tables {
    #[serde(default)]
    workspace: Vec<WorkspaceSpec>,
}

/// Parses the text of one or more `[[workspace]]` tables (the experiment
/// file's format: `name`, `frame`, `point_m`, `halfspace = [{ normal,
/// offset_m }, …]` or `box_min_m`/`box_max_m` with `keep`) into checked
/// constraints. Errors name the line (TOML syntax, unknown keys) or the
/// table (`workspace[2] ('table').keep: …`); a text without a
/// `[[workspace]]` table is an error, never an empty set.
pub fn parse_workspace(text: &str) -> SessionResult<Vec<WorkspaceConstraint>> {
    let tables: Tables = toml::from_str(text)
        .map_err(|e| SessionError::Invalid(format!("workspace tables: {e}")))?;
    if tables.workspace.is_empty() {
        return Err(SessionError::Invalid(
            "workspace tables: the text has no [[workspace]] table".into(),
        ));
    }
    tables
        .workspace
        .iter()
        .enumerate()
        .map(|(i, w)| w.to_constraint(i + 1).map_err(SessionError::from))
        .collect()
}

impl Session {
    /// Makes the session's COILC or braking rule also stop on
    /// `constraints`, their frames resolved on `model` (the controller's
    /// model, with the session's `dof`; the error names a missing frame and
    /// lists the model's frames). Replaces the rule's workspace
    /// constraints, keeps its joint box; setting the rule again clears
    /// them. Refused for standard ILC and BEA (they stop on no
    /// constraint), without a rule, and while a trial is open; on error
    /// nothing changes.
    pub fn set_workspace(
        &mut self,
        model: &Model,
        constraints: Vec<WorkspaceConstraint>,
    ) -> SessionResult<()> {
        self.setup_allowed("set_workspace")?;
        let Some((rule, _)) = &self.rule else {
            return Err(SessionError::State {
                call: "set_workspace",
                why: "no stop rule: set the COILC or braking rule first",
                trial: self.trial,
            });
        };
        if model.dof() != self.dof() {
            return Err(SessionError::Invalid(format!(
                "workspace: model '{}' has {} joints, the session has {}",
                model.name(),
                model.dof(),
                self.dof()
            )));
        }
        let workspace = Workspace::new(model, constraints)?;
        let rule = rule.clone().with_workspace(workspace)?;
        self.set_rule(rule)
    }

    /// [`parse_workspace`] then [`Session::set_workspace`].
    pub fn set_workspace_toml(&mut self, model: &Model, text: &str) -> SessionResult<()> {
        self.setup_allowed("set_workspace")?;
        let constraints = parse_workspace(text)?;
        self.set_workspace(model, constraints)
    }
}
