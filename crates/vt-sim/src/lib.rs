//! vt-sim: the robot model, the [`Simulator`] trait and its rapier3d backend.
//!
//! - [`RobotModel`] is a backend-neutral tree of links and joints read from URDF
//!   ([`load_urdf`]), validated so that bad input gives a one-line [`SimError`] naming the file
//!   and the element.
//! - [`Simulator`] is what tasks program against; callers hold our ids ([`LinkId`],
//!   [`JointId`], [`ObjectId`]), never backend handles.
//! - [`RapierSim`] is the rapier3d backend (design: ARCHITECTURE.md, "Simulation");
//!   [`ScriptedSim`] is a physics-free dummy for tests of other crates; [`check_simulator`] is
//!   the conformance check every backend passes.
//! - Objects and scenes are data: [`ObjectSpec`] (TOML), [`SceneSpec`].
//!
//! Nothing in this crate knows which robot it simulates, or anything about learning.
#![warn(missing_docs)]

mod carrier;
mod conformance;
mod dummy;
mod error;
mod ik;
mod mesh;
mod model;
mod object;
mod rapier_sim;
pub mod render;
mod scene;
pub mod shapes;
mod simulator;
mod urdf;

pub use carrier::Carrier;
pub use conformance::check_simulator;
pub use dummy::ScriptedSim;
pub use error::{Result, SimError};
pub use ik::{solve_ik, IkOptions, IkSolution};
pub use mesh::MeshIndex;
pub use model::{
    joint_motion, Collision, Frame, Inertial, Joint, JointId, JointKind, Limits, Link, LinkId,
    RobotModel, Servo, Shape,
};
pub use object::{Decomposition, ObjectFile, ObjectPart, ObjectSpec, PartSpec};
pub use rapier_sim::{RapierConfig, RapierSim};
pub use scene::{
    ArticulationSpec, PhysicsConfig, Placement, SceneSpec, TableSpec, RAPIER_ONLY_PHYSICS_KEYS,
};
pub use simulator::{Body, CommandMode, Contact, ObjectId, Simulator, Twist};
pub use urdf::{load_urdf, parse_urdf};
