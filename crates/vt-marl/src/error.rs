//! The crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong in vt-marl. Variants carry the offending values.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MarlError {
    /// A config field is out of its valid range.
    #[error("config `{config}`: field `{field}` = {value}: {reason}")]
    BadConfig {
        /// Config type name.
        config: &'static str,
        /// Field name.
        field: &'static str,
        /// The offending value, printed.
        value: String,
        /// What is required.
        reason: &'static str,
    },
    /// A slice had the wrong length.
    #[error("{what}: expected length {expected}, got {got}")]
    Shape {
        /// What was passed.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// An action contained NaN or infinity.
    #[error("env `{env}`: action element {index} is not finite ({value})")]
    NonFiniteAction {
        /// Environment name.
        env: String,
        /// Index of the bad element.
        index: usize,
        /// The value.
        value: f32,
    },
    /// `step` was called before `reset` or after the episode ended.
    #[error("env `{env}`: step() called {when}; call reset() first")]
    NeedsReset {
        /// Environment name.
        env: String,
        /// "before the first reset" or "after the episode ended".
        when: &'static str,
    },
    /// An environment failed for a reason of its own (e.g. its simulator refused a reset).
    #[error("env `{env}`: {message}")]
    Env {
        /// Environment name.
        env: String,
        /// What went wrong, in one line.
        message: String,
    },
    /// The API conformance checker found a violation.
    #[error("env `{env}` fails the API check: {problem}")]
    Conformance {
        /// Environment (or agent) name.
        env: String,
        /// What is wrong.
        problem: String,
    },
    /// An algorithm was asked to run on a task it does not handle.
    #[error("algorithm `{algo}` cannot run on `{task}`: {reason}")]
    UnsupportedTask {
        /// Algorithm name.
        algo: &'static str,
        /// Task name.
        task: &'static str,
        /// Why.
        reason: &'static str,
    },
    /// Reading or writing a file failed.
    #[error("{path:?}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A checkpoint is malformed or does not match the learner.
    #[error("checkpoint {path:?}: element `{element}`: {problem}")]
    Checkpoint {
        /// The file.
        path: PathBuf,
        /// The tensor or metadata key at fault.
        element: String,
        /// What is wrong.
        problem: String,
    },
    /// A vt-nets network reported an error (shape, layout, unsupported operation, I/O).
    #[error(transparent)]
    Nets(#[from] vt_nets::NetError),
    /// A numerical failure (NaN loss, non-finite gradient) during an update.
    #[error("{algo}: non-finite {what} at update {update}")]
    NonFinite {
        /// Algorithm name.
        algo: &'static str,
        /// Which quantity.
        what: &'static str,
        /// Update index.
        update: u64,
    },
}

/// Shorthand used throughout the crate.
pub type Result<T, E = MarlError> = std::result::Result<T, E>;

pub(crate) fn bad_config(
    config: &'static str,
    field: &'static str,
    value: impl std::fmt::Display,
    reason: &'static str,
) -> MarlError {
    MarlError::BadConfig {
        config,
        field,
        value: value.to_string(),
        reason,
    }
}
