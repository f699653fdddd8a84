//! The crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong in vt-nets. Variants carry the offending values.
///
/// Shape mismatches on the *runtime* tensors are reported here rather than by panicking, because
/// the sizes come from user configs (the grasp task builds networks from TOML).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum NetError {
    /// A config field has an invalid value.
    #[error("invalid config `{field}`: {reason}")]
    BadConfig {
        /// The offending field (dotted path, e.g. `fusion.heads`).
        field: String,
        /// Why it is invalid, with the value.
        reason: String,
    },
    /// An input or output buffer/tensor has the wrong shape.
    #[error("{what}: expected shape {expected:?}, got {got:?}")]
    Shape {
        /// Which argument (e.g. `Mlp::forward input`).
        what: String,
        /// The shape the network needs.
        expected: Vec<usize>,
        /// The shape it was given.
        got: Vec<usize>,
    },
    /// Two parameter sets do not have the same layout (soft update, set_params, load).
    #[error("parameter layout mismatch: {reason}")]
    LayoutMismatch {
        /// What differs (tensor name, shape or count).
        reason: String,
    },
    /// A checkpoint file cannot be read, is corrupt or does not match the network.
    #[error("checkpoint {path:?}: {reason}")]
    Checkpoint {
        /// The file.
        path: PathBuf,
        /// What is wrong, naming the tensor when there is one.
        reason: String,
    },
    /// An operation this network does not provide (e.g. a Jacobian-vector product).
    #[error("`{op}` is not supported by {network}")]
    Unsupported {
        /// The operation.
        op: &'static str,
        /// The network kind.
        network: &'static str,
    },
    /// `backward` was called without a matching `forward_train` (none yet, or another batch).
    #[error("{network}: backward without a matching forward_train ({reason})")]
    NoForward {
        /// The network kind.
        network: &'static str,
        /// What is missing or different.
        reason: String,
    },
    /// An error from the dfdx CPU device (allocation failure).
    #[error("dfdx device error: {0:?}")]
    Device(dfdx::tensor::CpuError),
}

impl From<dfdx::tensor::CpuError> for NetError {
    fn from(e: dfdx::tensor::CpuError) -> Self {
        NetError::Device(e)
    }
}

/// Result alias of this crate.
pub type Result<T, E = NetError> = std::result::Result<T, E>;

/// Shorthand for a [`NetError::Shape`].
pub(crate) fn shape_err(what: &str, expected: &[usize], got: &[usize]) -> NetError {
    NetError::Shape {
        what: what.to_string(),
        expected: expected.to_vec(),
        got: got.to_vec(),
    }
}

/// Shorthand for a [`NetError::BadConfig`].
pub(crate) fn config_err(field: &str, reason: impl Into<String>) -> NetError {
    NetError::BadConfig {
        field: field.to_string(),
        reason: reason.into(),
    }
}
