//! The grasp scene: the hand model on its arm, a table and one object, as a [`SceneSpec`].

use crate::task::assets::{resolve_asset, resolve_object, MeshObjectOptions, DEFAULT_URDF};
use crate::task::hand::HandLayout;
use crate::Result;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use vt_sim::{
    ObjectSpec, PhysicsConfig, Placement, RapierConfig, RobotModel, SceneSpec, TableSpec,
};

/// The grasp scene's configuration (every field has a documented default).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SceneConfig {
    /// The robot model (default: `assets/urdf/adroit_arm_hand.urdf`; a relative `assets/...`
    /// path is found through [`crate::asset_path`] when the working directory has no such file).
    pub urdf: PathBuf,
    /// Height of the table top (m) (default: 0.17). The Adroit arm's vertical slide ARTy only
    /// lifts (range 0–0.2 m from a palm height of 0.2 m), so with the paper's translation-only
    /// approach the table must sit just below the palm's lowest height: at 0.17 m every object
    /// is reachable. Grasps from above of tall objects (the rubber duck's) put the slide near its
    /// top, so the grasp phase lifts with the whole arm ([`crate::ActionMap::Reference`]'s
    /// `lift_ik`), as the scripted executor does.
    pub table_top_z: f64,
    /// Nominal object position on the table, x and y (m) (default: [0, −0.2]: under the palm
    /// with ARTz near the middle of its range).
    pub object_xy: [f64; 2],
    /// Uniform noise on the object's x and y at reset (m) (default: 0.02; docs/design.md §5).
    pub object_xy_noise: f64,
    /// Uniform noise on the object's yaw at reset (rad) (default: 15° = 0.2618; docs/design.md §5).
    pub object_yaw_noise: f64,
    /// The simulator backend, by its name in [`crate::BACKENDS`] (default: `rapier`).
    pub backend: String,
    /// Backend-neutral physics parameters (defaults: [`PhysicsConfig::default`]).
    pub physics: PhysicsConfig,
    /// The rapier backend's own settings (defaults: [`RapierConfig::default`]).
    pub rapier: RapierConfig,
}

impl Default for SceneConfig {
    fn default() -> Self {
        Self {
            urdf: PathBuf::from(DEFAULT_URDF),
            table_top_z: 0.17,
            object_xy: [0.0, -0.2],
            object_xy_noise: 0.02,
            object_yaw_noise: 15f64.to_radians(),
            backend: crate::DEFAULT_BACKEND.into(),
            physics: PhysicsConfig::default(),
            rapier: RapierConfig::default(),
        }
    }
}

/// A loaded grasp scene: the spec for a backend plus what the tasks need to know.
#[derive(Debug, Clone)]
pub struct GraspScene {
    /// The backend-neutral scene.
    pub spec: SceneSpec,
    /// The hand's layout in the model.
    pub hand: HandLayout,
    /// The object.
    pub object: ObjectSpec,
    /// The configuration it was built from (the backend and its settings).
    pub config: SceneConfig,
}

impl GraspScene {
    /// A world of this scene on the configured backend ([`crate::build_sim`]).
    pub fn sim(&self) -> Result<Box<dyn vt_sim::Simulator>> {
        crate::build_sim(&self.spec, &self.config)
    }

    /// Builds the scene for one object: a name from `assets/objects/`, or a path to an object
    /// TOML, a mesh or a URDF with the default options ([`resolve_object`]). `initial_q` are
    /// the joint positions at reset (one per DoF), `None` for
    /// [`GraspScene::default_initial_q`].
    pub fn new(cfg: &SceneConfig, object: &str, initial_q: Option<Vec<f64>>) -> Result<Self> {
        let object = resolve_object(object, &MeshObjectOptions::default())?;
        Self::for_object(cfg, object, initial_q)
    }

    /// Builds the scene for an already resolved object (the robot from `cfg.urdf`).
    pub fn for_object(
        cfg: &SceneConfig,
        object: ObjectSpec,
        initial_q: Option<Vec<f64>>,
    ) -> Result<Self> {
        let model = vt_sim::load_urdf(resolve_asset(&cfg.urdf))?;
        Self::from_parts(cfg, model, object, initial_q)
    }

    /// Builds the scene from an already loaded model and object.
    pub fn from_parts(
        cfg: &SceneConfig,
        model: RobotModel,
        object: ObjectSpec,
        initial_q: Option<Vec<f64>>,
    ) -> Result<Self> {
        let hand = HandLayout::new(&model)?;
        let q0 = initial_q.unwrap_or_else(|| Self::default_initial_q(&model, &hand));
        let mut spec = SceneSpec::new(model)
            .with_table(TableSpec {
                top_z: cfg.table_top_z,
                ..Default::default()
            })
            .with_object(
                object.clone(),
                Placement {
                    xy: cfg.object_xy,
                    xy_noise: cfg.object_xy_noise,
                    yaw_noise: cfg.object_yaw_noise,
                    ..Default::default()
                },
            );
        spec.articulation.base_link = Some(HandLayout::PALM.into());
        spec.physics = cfg.physics.clone();
        spec.initial_joint_positions = Some(q0);
        Ok(GraspScene {
            spec,
            hand,
            object,
            config: cfg.clone(),
        })
    }

    /// The default start: hand open, palm raised 12 cm above its lowest height (ARTy = 0.12 m),
    /// clear of every object.
    pub fn default_initial_q(model: &RobotModel, hand: &HandLayout) -> Vec<f64> {
        let mut q = vec![0.0; model.num_dofs()];
        q[hand.lift.0] = 0.12;
        q
    }
}
