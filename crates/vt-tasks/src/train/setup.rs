//! What a run builds from its config for one object: the scene, the reference grasp, the
//! evaluation protocol, and the worlds and grasp envs on the configured backend.

use super::TrainConfig;
use crate::envs::approach::Actor;
use crate::envs::grasp::GraspEnv;
use crate::eval::objects::{eval_config_for, grasp_path};
use crate::eval::EvalConfig;
use crate::grasp::ReferenceGrasp;
use crate::task::grasp_scene::GraspScene;
use crate::{Result, TaskError};
use vt_sim::Simulator;

/// The evaluation's placement seeds (docs/design.md §4): training never uses them.
pub const EVAL_SEEDS: std::ops::Range<u64> = 0..50;

/// Seed of training episode `k` of a run seeded `seed`: ≥ 2³², so never an evaluation seed.
pub fn train_seed(seed: u64, k: u64) -> u64 {
    (1u64 << 32) + (vt_marl::episode_seed(seed, k) >> 32)
}

/// The world type of the pipeline: the backend `[scene] backend` names.
pub type Sim = Box<dyn Simulator>;

/// Everything built from a config for one object: the scene, its reference grasp, the
/// evaluation protocol for it.
pub struct Setup {
    /// The scene.
    pub scene: GraspScene,
    /// The reference grasp.
    pub grasp: ReferenceGrasp,
    /// The evaluation protocol (centre of mass, surface points filled in).
    pub eval: EvalConfig,
}

impl Setup {
    /// Loads the scene and the reference grasp of `cfg.object` (a missing grasp file is a
    /// one-line error naming it and the command that makes it).
    pub fn new(cfg: &TrainConfig) -> Result<Self> {
        let object = crate::resolve_object(&cfg.object, &cfg.object_options)?;
        let scene = GraspScene::for_object(&cfg.scene, object, None)?;
        let path = grasp_path(&scene.object.name);
        if !path.exists() {
            return Err(TaskError::Config {
                path,
                element: format!("reference grasp of `{}`", scene.object.name),
                message: format!(
                    "missing; make it with `vt-magic grasps synth --object {}`",
                    cfg.object
                ),
            });
        }
        let grasp = ReferenceGrasp::load(&path)?;
        let eval = eval_config_for(&scene, &EvalConfig::default());
        Ok(Setup { scene, grasp, eval })
    }

    /// A world of the scene on the configured backend.
    pub fn sim(&self) -> Result<Sim> {
        self.scene.sim()
    }
}

/// A grasp env of the run (evaluation seeds refused) starting from the `approach` actor.
pub(crate) fn grasp_env(
    cfg: &TrainConfig,
    setup: &Setup,
    approach: Box<dyn Actor>,
) -> Result<GraspEnv<Sim>> {
    Ok(GraspEnv::new(
        setup.sim()?,
        &setup.scene.hand,
        &setup.grasp,
        setup.eval.probe(),
        cfg.approach.clone(),
        approach,
        cfg.grasp.clone(),
    )?
    .forbid_seeds(EVAL_SEEDS))
}
