//! The session's error type: the per-sample variants carry only `Copy`
//! data, so building and printing them allocates nothing.

use std::fmt;

use crate::ilc::StopReason;

/// Broad class of a [`SessionError`] (the C ABI maps it to a status code).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// The call is not allowed now (order of the trial's calls).
    State,
    /// A length or sample index is wrong.
    Length,
    /// A value is NaN or infinite.
    NonFinite,
    /// A parameter is out of range.
    Invalid,
    /// Reading or writing a file failed.
    Io,
    /// A state file belongs to another session setup (or is not one).
    Incompatible,
}

/// What went wrong in a [`super::Session`] call. Every variant names the
/// call, argument, sample or joint (1-based in the text).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum SessionError {
    /// The call is not allowed in the session's phase.
    State {
        /// The call (`"push"`, `"update"`, …).
        call: &'static str,
        /// Why, and what to call instead.
        why: &'static str,
        /// The trial index at the time.
        trial: usize,
    },
    /// `push` after the trial's latched stop.
    Stopped {
        /// The stop's sample.
        sample: usize,
        /// Its reason.
        reason: StopReason,
    },
    /// `push(k)` without a `check(k)` that continued.
    Unchecked {
        /// The sample.
        k: usize,
    },
    /// A sample index out of order or past the end.
    Sample {
        /// The given index.
        k: usize,
        /// The next sample to push.
        next: usize,
        /// The last sample `N`.
        last: usize,
    },
    /// `finish_at` with an end sample other than the trial's.
    EndMismatch {
        /// The driver's.
        given: usize,
        /// The session's (`None`: nothing pushed).
        expected: Option<usize>,
    },
    /// A time not on the sample grid.
    OffGrid {
        /// The time, s.
        t: f64,
        /// The step, s.
        h: f64,
        /// `T`, s.
        duration: f64,
    },
    /// An argument's length differs from the session's.
    Length {
        /// The argument.
        argument: &'static str,
        /// The length required.
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// A non-finite value.
    NonFinite {
        /// The argument.
        argument: &'static str,
        /// 0-based sample.
        sample: usize,
        /// 0-based joint.
        joint: usize,
        /// The value.
        value: f64,
    },
    /// A setup parameter is refused.
    Invalid(String),
    /// A file could not be read or written.
    Io(String),
    /// A state file does not belong to this session.
    Incompatible(String),
    /// A library error from a setup call.
    Library(crate::Error),
}

impl SessionError {
    /// The error's class.
    pub fn kind(&self) -> ErrorKind {
        match self {
            SessionError::State { .. }
            | SessionError::Stopped { .. }
            | SessionError::Unchecked { .. }
            | SessionError::EndMismatch { .. } => ErrorKind::State,
            // Out of order is a call-order error; past the end a length one.
            SessionError::Sample { k, last, .. } if k <= last => ErrorKind::State,
            SessionError::Sample { .. } | SessionError::Length { .. } => ErrorKind::Length,
            SessionError::NonFinite { .. } => ErrorKind::NonFinite,
            SessionError::OffGrid { .. } | SessionError::Invalid(_) => ErrorKind::Invalid,
            SessionError::Io(_) => ErrorKind::Io,
            SessionError::Incompatible(_) => ErrorKind::Incompatible,
            SessionError::Library(e) => match e {
                crate::Error::DimensionMismatch { .. } => ErrorKind::Length,
                crate::Error::NonFinite { .. }
                | crate::Error::NonFiniteSample { .. }
                | crate::Error::NonFiniteState { .. } => ErrorKind::NonFinite,
                crate::Error::InvalidRow { .. } => ErrorKind::State,
                _ => ErrorKind::Invalid,
            },
        }
    }
}

impl From<crate::Error> for SessionError {
    fn from(e: crate::Error) -> Self {
        SessionError::Library(e)
    }
}

impl fmt::Display for SessionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SessionError::State { call, why, trial } => {
                write!(f, "{why} ({call} refused in trial {trial})")
            }
            SessionError::Stopped { sample, reason } => write!(
                f,
                "the trial stopped at sample {sample} ({reason}); push refused: \
                 call finish and update"
            ),
            SessionError::Unchecked { k } => write!(
                f,
                "push refused: sample {k} was not checked (call check({k}, q, qd) first; \
                 a sample is learned only after its check said continue)"
            ),
            SessionError::Sample { k, next, last } if k > last => {
                write!(
                    f,
                    "sample {k} is past the last sample {last} (next: {next})"
                )
            }
            SessionError::Sample { k, next, .. } => {
                write!(f, "sample {k} is out of order: the next sample is {next}")
            }
            SessionError::EndMismatch { given, expected } => match expected {
                Some(e) => write!(
                    f,
                    "finish at sample {given} refused: the trial ends at sample {e}"
                ),
                None => write!(
                    f,
                    "finish at sample {given} refused: no sample was pushed (abort the trial)"
                ),
            },
            SessionError::OffGrid { t, h, duration } => write!(
                f,
                "time {t} s is not a sample time k·h of the grid (h = {h} s, 0 ≤ t ≤ {duration} s)"
            ),
            SessionError::Length {
                argument,
                expected,
                found,
            } => write!(
                f,
                "{argument} has {found} values, the session has {expected} joints"
            ),
            SessionError::NonFinite {
                argument,
                sample,
                joint,
                value,
            } => write!(
                f,
                "{argument} is not finite at sample {sample} joint {}: {value}",
                joint + 1
            ),
            SessionError::Invalid(s) | SessionError::Io(s) | SessionError::Incompatible(s) => {
                f.write_str(s)
            }
            SessionError::Library(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for SessionError {}
