//! What a world is made of: the robot, how it is articulated, a table, objects and their
//! randomised placement, and the physics parameters. Backend-neutral data; backends build from it.

use crate::model::RobotModel;
use crate::object::ObjectSpec;
use serde::{Deserialize, Serialize};

/// Backend-neutral physics parameters: what any simulator of the scene honours. Each backend's
/// own solver settings live in its own config (rapier's: [`crate::RapierConfig`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PhysicsConfig {
    /// Time step (s) (default: 0.002, MuJoCo Adroit's `timestep`).
    pub dt: f32,
    /// Gravity, world frame (m/s²) (default: [0, 0, −9.81]).
    pub gravity: [f32; 3],
    /// Compensate gravity on the arm and the robot's own links (default: true), as a
    /// position-controlled arm's controller does; payload weight is not compensated.
    pub gravity_compensation: bool,
}

impl Default for PhysicsConfig {
    fn default() -> Self {
        Self {
            dt: 0.002,
            gravity: [0.0, 0.0, -9.81],
            gravity_compensation: true,
        }
    }
}

/// The settings of the old, single physics table that belong to the rapier backend
/// ([`crate::RapierConfig`]): a config written before the split names them under `physics`.
pub const RAPIER_ONLY_PHYSICS_KEYS: [&str; 9] = [
    "solver_iterations",
    "pgs_iterations",
    "stabilization_iterations",
    "contact_natural_frequency",
    "contact_damping_ratio",
    "length_unit",
    "driver_share",
    "explicit_coriolis",
    "ccd_substeps",
];

/// A fixed box table; its top face is the plane z = `top_z`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TableSpec {
    /// Height of the top face (m) (default: 0.0).
    pub top_z: f64,
    /// Centre of the top face in x, y (m) (default: [0, 0]).
    pub center_xy: [f64; 2],
    /// Full extents x, y, z (m) (default: [0.9, 0.9, 0.05], Adroit's table).
    pub size: [f64; 3],
    /// Friction coefficient (default: 1.0).
    pub friction: f64,
}

impl Default for TableSpec {
    fn default() -> Self {
        Self {
            top_z: 0.0,
            center_xy: [0.0, 0.0],
            size: [0.9, 0.9, 0.05],
            friction: 1.0,
        }
    }
}

/// Where an object starts: resting on the table at a nominal x, y, yaw, plus uniform noise
/// drawn at each reset from the reset seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Placement {
    /// Nominal x, y of the object frame (m) (default: [0, 0]).
    pub xy: [f64; 2],
    /// Nominal yaw about world z (rad) (default: 0).
    pub yaw: f64,
    /// Half-width of the uniform noise on x and y (m) (default: 0.02; docs/design.md §5).
    pub xy_noise: f64,
    /// Half-width of the uniform noise on yaw (rad) (default: 15° = 0.2618; docs/design.md §5).
    pub yaw_noise: f64,
    /// Extra height above the table (m) at which the object is released (default: 0.0005, so
    /// it settles without an initial overlap).
    pub drop_height: f64,
}

impl Default for Placement {
    fn default() -> Self {
        Self {
            xy: [0.0, 0.0],
            yaw: 0.0,
            xy_noise: 0.02,
            yaw_noise: 15f64.to_radians(),
            drop_height: 0.0005,
        }
    }
}

/// How the robot tree is split for simulation (see ARCHITECTURE.md "Simulation").
///
/// The joints from the root to `base_link` form the *carrier chain* (an arm and wrist), whose
/// dynamics the backend integrates in reduced coordinates; every subtree hanging from
/// `base_link` (a finger) becomes its own articulation, carried by the base link.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ArticulationSpec {
    /// The link where the tree is split (default: `None` = the first link, from the root, that
    /// has more than one child joint, i.e. where a hand's fingers branch; the last link of the
    /// chain if the robot never branches).
    pub base_link: Option<String>,
}

/// Everything a backend needs to build a world.
#[derive(Debug, Clone)]
pub struct SceneSpec {
    /// The robot; its root link is fixed at the world origin.
    pub robot: RobotModel,
    /// How the robot is split for simulation.
    pub articulation: ArticulationSpec,
    /// Joint positions at reset (rad or m), one per DoF; `None` = zero clamped into the limits.
    pub initial_joint_positions: Option<Vec<f64>>,
    /// The table, if any.
    pub table: Option<TableSpec>,
    /// Free objects with their placement.
    pub objects: Vec<(ObjectSpec, Placement)>,
    /// Physics parameters.
    pub physics: PhysicsConfig,
}

impl SceneSpec {
    /// A scene with just the robot: default physics, no table, no objects.
    pub fn new(robot: RobotModel) -> Self {
        Self {
            robot,
            articulation: ArticulationSpec::default(),
            initial_joint_positions: None,
            table: None,
            objects: Vec::new(),
            physics: PhysicsConfig::default(),
        }
    }

    /// Adds a table.
    pub fn with_table(mut self, table: TableSpec) -> Self {
        self.table = Some(table);
        self
    }

    /// Adds an object.
    pub fn with_object(mut self, object: ObjectSpec, placement: Placement) -> Self {
        self.objects.push((object, placement));
        self
    }
}
