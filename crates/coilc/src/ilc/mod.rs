//! Iterative learning control: one update law, three stop rules.
//!
//! Standard ILC, the Bounded-Error Algorithm (BEA) and Constrained Output
//! ILC (COILC) share the learning update law (paper eqs. 2, 8, 14) and
//! differ only in the [`StopRule`] that ends a trial. Nothing here calls the
//! simulator: a real robot's control loop fills a [`TrialRecord`] sample by
//! sample, asks a [`StopMonitor`] whether to go on, and hands the record to
//! [`LearningLaw::update`] between trials.

pub mod admissibility;
mod braking;
pub mod convergence;
pub mod diagnostics;
mod law;
pub mod metrics;
mod record;
mod stop;
pub mod workspace;

pub use braking::{deceleration_bound, ModelUncertainty, BURDEN_FACTOR};
pub use law::{
    AfterStop, LawWorkspace, LearningLaw, LearningSignal, LearningState, QFilter, TrialStop,
    Weighting, LEARNING_STATE_VERSION, MAX_LEAD, MAX_STATE_VALUES,
};
pub use record::{StopReason, TrialRecord};
pub use stop::{ConstraintBox, Method, StopMonitor, StopRule, Verdict};
pub use workspace::{Halfspace, Keep, Region, Workspace, WorkspaceConstraint, WorkspaceTag};
