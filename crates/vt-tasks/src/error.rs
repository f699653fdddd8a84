//! The crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong in vt-tasks.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TaskError {
    /// An error from the simulator crate (model, objects, scene).
    #[error(transparent)]
    Sim(#[from] vt_sim::SimError),
    /// An error from the sensors crate.
    #[error(transparent)]
    Sensor(#[from] vt_sensors::SensorError),
    /// An error from the networks crate (shapes, checkpoints).
    #[error(transparent)]
    Net(#[from] vt_nets::NetError),
    /// An error from the learners crate (configs, checkpoints, env API).
    #[error(transparent)]
    Marl(#[from] vt_marl::MarlError),
    /// The robot model lacks a joint, link or frame the hand tasks need.
    #[error("{model:?} is not the vt-magic hand: it has no {what}")]
    NotTheHand {
        /// The model file.
        model: PathBuf,
        /// What is missing, e.g. "joint `FFJ3`".
        what: String,
    },
    /// A file could not be read or written.
    #[error("{path:?}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A run directory is being trained by another process ([`crate::RunLock`]).
    #[error(
        "{path:?}: the run is being trained by {holder}; if that process is gone, delete this file"
    )]
    Locked {
        /// The lock file.
        path: PathBuf,
        /// Who holds it: `pid <pid> host <host>`.
        holder: String,
    },
    /// A configuration or data file is invalid.
    #[error("{path:?}: {element}: {message}")]
    Config {
        /// The file (or `<inline>`).
        path: PathBuf,
        /// The element at fault (TOML key, object name, ...).
        element: String,
        /// What is wrong.
        message: String,
    },
    /// A grasping policy or a grasp learner failed a conformance check
    /// ([`crate::check_grasp_policy`], [`crate::train::check_grasp_learner`]).
    #[error("policy `{policy}` fails conformance check `{check}`: {message}")]
    Conformance {
        /// The policy's (or learner's) name.
        policy: String,
        /// The check.
        check: &'static str,
        /// What was observed.
        message: String,
    },
    /// A value given by the caller is invalid.
    #[error("{what}: {message}")]
    Invalid {
        /// What the value is.
        what: String,
        /// Why it is invalid.
        message: String,
    },
}

/// Shorthand for results in this crate.
pub type Result<T, E = TaskError> = std::result::Result<T, E>;
