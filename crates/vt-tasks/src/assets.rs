//! Finding the project's data files (`assets/`): relative to the working directory first (a
//! user running from a checkout or with their own assets), then the source tree this crate was
//! built from (tests, `cargo run` from a subdirectory).

use std::path::{Path, PathBuf};

/// Resolves a path under `assets/` (e.g. `"urdf/adroit_arm_hand.urdf"`).
pub fn asset_path(relative: impl AsRef<Path>) -> PathBuf {
    let rel = Path::new("assets").join(relative.as_ref());
    if rel.exists() {
        return rel;
    }
    let built = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(&rel);
    if built.exists() {
        built
    } else {
        rel
    }
}

/// The shipped hand model.
pub fn default_urdf() -> PathBuf {
    asset_path("urdf/adroit_arm_hand.urdf")
}

/// The object file of a named object (`assets/objects/<name>.toml`), or the path itself if
/// `name_or_path` names an existing file.
pub fn object_path(name_or_path: &str) -> PathBuf {
    let p = Path::new(name_or_path);
    if p.extension().is_some_and(|e| e == "toml") && p.exists() {
        return p.to_owned();
    }
    asset_path(format!("objects/{name_or_path}.toml"))
}

/// The paper's eight objects, in the order of its Table 2.
pub const PAPER_OBJECTS: [&str; 8] = [
    "ball",
    "hammer",
    "elephant",
    "light_bulb",
    "watch",
    "flashlight",
    "rubber_duck",
    "water_bottle",
];
