//! The crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong in vt-sim. Variants carry the offending values and, for
/// file input, the file and the element, so that a user sees one line that says where to look.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A file could not be read.
    #[error("{path:?}: cannot read: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A file could not be written (e.g. a picture by [`crate::render::Image::write_png`]).
    #[error("{path:?}: cannot write: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The XML of a URDF is malformed (reported with its line and column).
    #[error("{path:?}: malformed XML: {message}")]
    Xml {
        /// The file.
        path: PathBuf,
        /// What the XML parser said, including the position.
        message: String,
    },
    /// A URDF element is invalid: bad number, missing attribute, unknown joint type, ...
    #[error("{path:?}: {element}: {message}")]
    Urdf {
        /// The file.
        path: PathBuf,
        /// The element at fault, e.g. "joint `FFJ3` <limit>" (with its line where known).
        element: String,
        /// What is wrong with it.
        message: String,
    },
    /// A joint names a parent or child link that does not exist.
    #[error("{path:?}: joint `{joint}`: {role} link `{link}` does not exist")]
    MissingLink {
        /// The file.
        path: PathBuf,
        /// The joint.
        joint: String,
        /// "parent" or "child".
        role: &'static str,
        /// The missing link's name.
        link: String,
    },
    /// The joints do not form a tree (a cycle, a link with two parents, or several roots).
    #[error("{path:?}: link `{link}`: {message}")]
    NotATree {
        /// The file.
        path: PathBuf,
        /// A link on the offending structure.
        link: String,
        /// What is wrong.
        message: String,
    },
    /// A joint's lower limit exceeds its upper limit.
    #[error("{path:?}: joint `{joint}` <limit>: lower limit {lower} > upper limit {upper}")]
    BadLimits {
        /// The file.
        path: PathBuf,
        /// The joint.
        joint: String,
        /// Lower limit (rad or m).
        lower: f64,
        /// Upper limit (rad or m).
        upper: f64,
    },
    /// A link's mass is negative or not finite (0 is a massless link, see [`crate::load_urdf`]).
    #[error("{path:?}: link `{link}` <inertial><mass>: mass {mass} kg is negative or not finite")]
    BadMass {
        /// The file.
        path: PathBuf,
        /// The link.
        link: String,
        /// The mass in kg.
        mass: f64,
    },
    /// A number is NaN or infinite.
    #[error("{path:?}: {element}: `{attribute}` is not finite ({value})")]
    NotFinite {
        /// The file.
        path: PathBuf,
        /// The element, e.g. "link `palm` <collision> <box>".
        element: String,
        /// The attribute, e.g. "size".
        attribute: String,
        /// The value.
        value: f64,
    },
    /// A mesh file referenced by a URDF or an object file does not exist or cannot be parsed.
    #[error("{path:?}: {element}: mesh {mesh:?}: {message}")]
    BadMesh {
        /// The file that references the mesh.
        path: PathBuf,
        /// The element referencing it.
        element: String,
        /// The mesh path as resolved.
        mesh: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// An object or scene description (TOML) is invalid.
    #[error("{path:?}: {element}: {message}")]
    BadSpec {
        /// The file (or `<inline>`).
        path: PathBuf,
        /// The element (TOML key path), e.g. "parts[2].radius".
        element: String,
        /// What is wrong.
        message: String,
    },
    /// A name given by the caller (link, joint, frame) is not in the model.
    #[error("unknown {kind} `{name}`")]
    UnknownName {
        /// "link", "joint", "frame", ...
        kind: &'static str,
        /// The name asked for.
        name: String,
    },
    /// An id given by the caller (link, joint, object) is not in the world.
    #[error("unknown {kind} #{id} (the world has {count})")]
    UnknownId {
        /// "link", "joint", "object".
        kind: &'static str,
        /// The id asked for.
        id: usize,
        /// How many there are (valid ids are `0..count`).
        count: usize,
    },
    /// A slice given by the caller has the wrong length.
    #[error("{what}: expected {expected} values, got {got}")]
    WrongLength {
        /// What the slice is (e.g. "joint commands").
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Given length.
        got: usize,
    },
    /// A value given by the caller is out of its valid range or not finite.
    #[error("{what}: invalid value {value}: {message}")]
    InvalidValue {
        /// What the value is.
        what: String,
        /// The value.
        value: f64,
        /// Why it is invalid.
        message: String,
    },
    /// A simulator failed a conformance check ([`crate::check_simulator`]).
    #[error("simulator `{backend}` fails conformance check `{check}`: {message}")]
    Conformance {
        /// The backend's name.
        backend: String,
        /// The check.
        check: &'static str,
        /// What was observed.
        message: String,
    },
    /// The robot cannot be split into a carrier chain and branches as requested.
    #[error("cannot build scene: {message}")]
    BadScene {
        /// What is wrong.
        message: String,
    },
}

/// Shorthand for results in this crate.
pub type Result<T, E = SimError> = std::result::Result<T, E>;

/// [`SimError::UnknownId`] unless `id < count`.
pub(crate) fn check_id(kind: &'static str, id: usize, count: usize) -> Result<()> {
    if id < count {
        Ok(())
    } else {
        Err(SimError::UnknownId { kind, id, count })
    }
}

/// [`SimError::WrongLength`] unless a caller's slice has `expected` values.
pub(crate) fn check_len(what: &'static str, expected: usize, got: usize) -> Result<()> {
    if expected == got {
        Ok(())
    } else {
        Err(SimError::WrongLength {
            what,
            expected,
            got,
        })
    }
}
