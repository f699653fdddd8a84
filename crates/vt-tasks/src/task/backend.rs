//! The simulator backends the pipeline can run on, as data: one [`BackendEntry`] per backend,
//! chosen by name from the scene config (`[scene] backend = "rapier"`). Training, evaluation,
//! rendering, the benches and sweeps build their worlds through [`build_sim`] and hold them as
//! `Box<dyn vt_sim::Simulator>`, so a new backend is one file implementing
//! [`vt_sim::Simulator`] (passing [`vt_sim::check_simulator`]) plus one entry in [`BACKENDS`]
//! (and, if it has settings of its own, a section of [`crate::SceneConfig`] as `rapier` has).

use crate::task::grasp_scene::SceneConfig;
use crate::{Result, TaskError};
use vt_sim::{RapierSim, SceneSpec, ScriptedSim, Simulator};

/// One simulator backend.
pub struct BackendEntry {
    /// Its name in `[scene] backend`.
    pub name: &'static str,
    /// One line: what it is.
    pub about: &'static str,
    /// Builds a world of `spec` with the backend's settings from `cfg`.
    pub build: fn(spec: &SceneSpec, cfg: &SceneConfig) -> Result<Box<dyn Simulator>>,
}

/// Every backend. The first is the default.
pub const BACKENDS: &[BackendEntry] = &[
    BackendEntry {
        name: "rapier",
        about: "rapier3d with the fingers as multibodies on a carrier (the project's physics; settings in [scene.rapier])",
        build: |spec, cfg| Ok(Box::new(RapierSim::with_config(spec.clone(), cfg.rapier.clone())?)),
    },
    BackendEntry {
        name: "scripted",
        about: "vt-sim's physics-free dummy (joints follow their commands, objects stay put): for tests of the pipeline",
        build: |spec, _| Ok(Box::new(ScriptedSim::from_scene(spec)?)),
    },
];

/// The default backend's name: the first entry's.
pub const DEFAULT_BACKEND: &str = BACKENDS[0].name;

/// The entry named `name` (a one-line error listing the known ones).
pub fn backend(name: &str) -> Result<&'static BackendEntry> {
    BACKENDS
        .iter()
        .find(|b| b.name == name)
        .ok_or_else(|| TaskError::Invalid {
            what: format!("scene.backend `{name}`"),
            message: format!(
                "unknown; known: {}",
                BACKENDS
                    .iter()
                    .map(|b| b.name)
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        })
}

/// A world of `spec` on the backend `cfg` names.
pub fn build_sim(spec: &SceneSpec, cfg: &SceneConfig) -> Result<Box<dyn Simulator>> {
    (backend(&cfg.backend)?.build)(spec, cfg)
}
