//! The library's one error type.
//!
//! Every variant names what was wrong (the link, argument, output, sample) so
//! that a caller can print it as it is. A stop rule firing is *not* an error:
//! it is a normal outcome of a trial (see [`crate::ilc::StopReason`]).

use std::fmt;

/// Result alias used throughout the crate.
pub type Result<T> = std::result::Result<T, Error>;

/// Everything that can go wrong in `coilc`.
///
/// Joint and link numbers in the `Display` output count from 1 (as a person
/// reads them); the fields hold 0-based indices (as code uses them).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Error {
    /// A model description is wrong: a negative mass, a non-symmetric
    /// inertia, mismatched table lengths, …
    InvalidModel {
        /// 0-based link index, when the problem belongs to one link.
        link: Option<usize>,
        /// What is wrong, in words.
        what: String,
    },
    /// An argument has the wrong length.
    DimensionMismatch {
        /// Name of the argument (`"q"`, `"qd"`, `"tau"`, …).
        argument: &'static str,
        /// Length required.
        expected: usize,
        /// Length given.
        found: usize,
    },
    /// An argument holds NaN or ±∞.
    NonFinite {
        /// Name of the argument.
        argument: &'static str,
        /// 0-based index of the first offending entry.
        index: usize,
    },
    /// A parameter (gain, bound, step, …) is out of its admissible range.
    InvalidParameter {
        /// The parameter's name, as the user wrote it (a config key or field).
        name: String,
        /// Why it is refused.
        reason: String,
    },
    /// A desired trajectory breaks the admissibility rule of the chosen
    /// method (paper eq. 11 for BEA, eq. 13 for COILC).
    InadmissibleTrajectory {
        /// The method whose rule is broken (`"bea"`, `"coilc"`).
        method: &'static str,
        /// 0-based output (joint) index.
        output: usize,
        /// Time of the worst sample, s.
        time: f64,
        /// Distance of `y_d` to the nearer bound at that time (negative when
        /// outside the box), in the output's unit.
        margin: f64,
        /// Margin the rule requires.
        required: f64,
    },
    /// A URDF file is malformed or describes something coilc cannot model.
    Urdf {
        /// The file, as given (a path or a label).
        file: String,
        /// The element the problem is in, with its line
        /// (`<joint name="elbow"> (line 40) <limit> (line 44)`).
        element: String,
        /// What is wrong and what was expected.
        what: String,
    },
    /// A sample holds NaN or ±∞: the argument, the 0-based sample (row)
    /// and joint. Built without allocating (per-sample calls return it).
    NonFiniteSample {
        /// Name of the argument (`"q"`, `"qd"`, …).
        argument: &'static str,
        /// 0-based sample (row) index.
        sample: usize,
        /// 0-based joint index.
        joint: usize,
    },
    /// A trial-record row does not fit the record (time off the grid, no
    /// room left, a row after the stop row). Built without allocating.
    InvalidRow {
        /// 0-based index the row would have had.
        row: usize,
        /// The row's time, s.
        t: f64,
        /// What is wrong.
        reason: &'static str,
    },
    /// A caller's hook (e.g. saving the learning state after an update)
    /// reported a failure; the run ended there.
    Hook {
        /// Which hook (`"on_update"`).
        hook: &'static str,
        /// 0-based trial whose update the hook received.
        trial: usize,
        /// The hook's message.
        message: String,
    },
    /// The simulated state became NaN or infinite.
    NonFiniteState {
        /// 0-based trial index.
        trial: usize,
        /// Simulation time, s.
        time: f64,
    },
    /// A run was stopped from outside (Ctrl-C) before every job ran.
    Cancelled {
        /// Jobs that finished.
        finished: usize,
        /// Jobs in the run.
        total: usize,
    },
    /// An error inside one job of an experiment (which part, which method).
    Job {
        /// The part's key.
        part: String,
        /// The method's name.
        method: &'static str,
        /// What went wrong.
        source: Box<Error>,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::InvalidModel {
                link: Some(i),
                what,
            } => write!(f, "invalid model: link {}: {what}", i + 1),
            Error::InvalidModel { link: None, what } => write!(f, "invalid model: {what}"),
            Error::DimensionMismatch {
                argument,
                expected,
                found,
            } => write!(
                f,
                "argument `{argument}` has {found} entries, expected {expected}"
            ),
            Error::NonFinite { argument, index } => write!(
                f,
                "argument `{argument}` is not finite at entry {} (joint {})",
                index + 1,
                index + 1
            ),
            Error::InvalidParameter { name, reason } => write!(f, "invalid `{name}`: {reason}"),
            Error::InadmissibleTrajectory {
                method,
                output,
                time,
                margin,
                required,
            } => write!(
                f,
                "desired trajectory is not admissible for {method}: joint {} at t = {time:.4} s \
                 is {margin:.4} from its nearer bound; {method} requires {required:.4}",
                output + 1
            ),
            Error::Urdf {
                file,
                element,
                what,
            } => write!(f, "{file}: {element}: {what}"),
            Error::NonFiniteSample {
                argument,
                sample,
                joint,
            } => write!(
                f,
                "argument `{argument}` is not finite at sample {sample} joint {}",
                joint + 1
            ),
            Error::InvalidRow { row, t, reason } => {
                write!(f, "trial record row {row} at t = {t} s: {reason}")
            }
            Error::Hook {
                hook,
                trial,
                message,
            } => write!(f, "trial {trial}: the {hook} hook failed: {message}"),
            Error::NonFiniteState { trial, time } => write!(
                f,
                "trial {trial}: the simulated state became non-finite at t = {time:.6} s"
            ),
            Error::Cancelled { finished, total } => {
                write!(f, "interrupted after {finished} of {total} runs")
            }
            Error::Job {
                part,
                method,
                source,
            } => write!(f, "part `{part}`, {method}: {source}"),
        }
    }
}

impl std::error::Error for Error {}

/// Checks that `x` has `n` entries, all finite.
pub(crate) fn check_vec(argument: &'static str, x: &[f64], n: usize) -> Result<()> {
    if x.len() != n {
        return Err(Error::DimensionMismatch {
            argument,
            expected: n,
            found: x.len(),
        });
    }
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(Error::NonFinite { argument, index }),
        None => Ok(()),
    }
}
