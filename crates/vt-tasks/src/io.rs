//! Writing files atomically: a reader never sees a half-written report or grasp.

use crate::{Result, TaskError};
use std::path::Path;

/// [`vt_nets::write_atomic`] (temporary file beside `path`, sync, rename) with the I/O error
/// as a [`TaskError::Io`] naming the file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    vt_nets::write_atomic(path, bytes).map_err(|source| TaskError::Io {
        path: path.to_owned(),
        source,
    })
}
