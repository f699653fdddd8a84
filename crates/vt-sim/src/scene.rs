//! What a world is made of: the robot, how it is articulated, a table, objects and their
//! randomised placement, and the physics parameters. Backend-neutral data; backends build from it.

use crate::model::RobotModel;
use crate::object::ObjectSpec;
use serde::{Deserialize, Serialize};

/// Physics parameters (defaults chosen on the grasp scene; see ARCHITECTURE.md "Simulation").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PhysicsConfig {
    /// Time step (s) (default: 0.002, MuJoCo Adroit's `timestep`).
    pub dt: f32,
    /// Gravity, world frame (m/s²) (default: [0, 0, −9.81]).
    pub gravity: [f32; 3],
    /// Solver iterations (substeps) per step (default: 1; DESIGN.md §3: one substep is the
    /// main speed lever and kept grasps stable).
    pub solver_iterations: usize,
    /// PGS iterations inside each solver iteration (default: 4).
    pub pgs_iterations: usize,
    /// Stabilisation (position-correction) iterations per solver iteration (default: 1).
    pub stabilization_iterations: usize,
    /// Contact spring natural frequency (Hz) (default: 400; DESIGN.md §3: rapier's default
    /// 30 Hz lets a ball sink 6.6 mm into the fingers).
    pub contact_natural_frequency: f32,
    /// Contact spring damping ratio (default: 1.0).
    pub contact_damping_ratio: f32,
    /// Length unit hint for the solver's tolerances (m) (default: 0.1: the hand's scale).
    pub length_unit: f32,
    /// Fraction of the base's effective inertia given to each invisible *driver* body that
    /// carries a branch (a finger) (default: `None` = 1 / number of branches). The drivers and
    /// the base proxy together stand for the arm at the base: a contact stopping one of them is
    /// resisted with a realistic inertia, so its impulse fed back to the arm is realistic. (The
    /// 100 kg drivers of DESIGN.md §3 track the palm exactly but turn any stiff finger contact,
    /// e.g. a fingertip on the table, into a 100 kg impulse on a 5 kg arm.)
    pub driver_share: Option<f32>,
    /// Compensate gravity on the carrier chain and the robot's own links (default: true), as a
    /// position-controlled arm's controller does; payload weight is not compensated.
    pub gravity_compensation: bool,
    /// Treat the fingers' Coriolis and gyroscopic forces explicitly, as MuJoCo's `Euler` and
    /// `implicitfast` integrators do (default: true): each finger multibody then assembles and
    /// factorises one mass matrix per step instead of two (rapier's semi-implicit Coriolis
    /// matrix; vendor/rapier3d/PATCHES.md). The fingers' angular velocities (a few rad/s) are
    /// far below `1/dt`; `false` restores rapier's default.
    pub explicit_coriolis: bool,
    /// Continuous-collision-detection substeps for fast bodies (rapier's `max_ccd_substeps`)
    /// (default: 1, rapier's). 0 turns it off, as MuJoCo has none: rapier's fast-body test on
    /// every body after every step is then saved (2.4 % of a grasp-scene step, measured
    /// 2026-12-24). It does fire in the grasp scene for the thin watch (its scripted success
    /// over 600 placements: 91.2 % off, 92.7 % on; the other objects' shake figures over 8 trials
    /// each were bit for bit the same).
    pub ccd_substeps: usize,
}

impl Default for PhysicsConfig {
    fn default() -> Self {
        Self {
            dt: 0.002,
            gravity: [0.0, 0.0, -9.81],
            solver_iterations: 1,
            pgs_iterations: 4,
            stabilization_iterations: 1,
            contact_natural_frequency: 400.0,
            contact_damping_ratio: 1.0,
            length_unit: 0.1,
            driver_share: None,
            gravity_compensation: true,
            explicit_coriolis: true,
            ccd_substeps: 1,
        }
    }
}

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
    /// Half-width of the uniform noise on x and y (m) (default: 0.02; DESIGN.md §5).
    pub xy_noise: f64,
    /// Half-width of the uniform noise on yaw (rad) (default: 15° = 0.2618; DESIGN.md §5).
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
