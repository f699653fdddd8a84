//! The backend-neutral [`Simulator`] trait and the values that cross it.
//!
//! A simulator owns one world: one robot (a [`RobotModel`]), an optional table and zero or more
//! free objects. Callers refer to things by *our* ids ([`LinkId`], [`JointId`], [`ObjectId`]),
//! never by backend handles, so a task written against this trait runs on any backend.
//!
//! Frames: poses are `world_T_thing` in metres; velocities are in the world frame; the world's
//! z axis points up (gravity −z by default).

use crate::model::{JointId, LinkId, RobotModel};
use crate::Result;
use nalgebra::{Isometry3, Point3, Vector3};

/// Index of a free object in the scene, in the order the scene lists them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ObjectId(pub usize);

/// How a joint command is interpreted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CommandMode {
    /// The command is a target position (rad or m) tracked by the joint's PD servo
    /// (`kp`, `kd` from the model), with its effort limit.
    #[default]
    Position,
    /// The command is a joint torque (N·m) or force (N), clamped to the effort limit.
    Torque,
}

/// What a robot link touches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Body {
    /// A link of the robot.
    Link(LinkId),
    /// A free object.
    Object(ObjectId),
    /// The table.
    Table,
}

/// One contact between a robot link and something else, summed over the contact points of the
/// pair during the last physics step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// The robot link.
    pub link: LinkId,
    /// What it touches.
    pub other: Body,
    /// Normal force magnitude (N): normal impulse of the last step divided by `dt`.
    pub normal_force: f32,
    /// A representative contact point (the normal-impulse-weighted mean), world frame (m).
    pub point: Point3<f32>,
    /// Contact normal pointing from the link into the other body, world frame (unit).
    pub normal: Vector3<f32>,
    /// Deepest penetration among the points (m, ≥ 0).
    pub penetration: f32,
}

/// Linear and angular velocity of a body, world frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Twist {
    /// Linear velocity of the body's frame origin (m/s).
    pub linear: Vector3<f32>,
    /// Angular velocity (rad/s).
    pub angular: Vector3<f32>,
}

/// A physics world with one robot. See the module docs for frames and units.
///
/// Lifecycle: build (backend-specific) → [`reset`](Simulator::reset) → repeat
/// { [`set_joint_commands`](Simulator::set_joint_commands) → [`step`](Simulator::step) → read }.
/// Commands and external forces persist across steps until changed or cleared.
pub trait Simulator: Send {
    /// A short name for logs ("rapier", "scripted", ...).
    fn name(&self) -> &str;

    /// The robot.
    fn model(&self) -> &RobotModel;

    /// Physics time step (s).
    fn dt(&self) -> f32;

    /// Simulated time since the last reset (s).
    fn time(&self) -> f64;

    /// Number of free objects.
    fn num_objects(&self) -> usize;

    /// Restores the initial state, sampling the randomised parts of the scene (object placement)
    /// from `seed`. The same seed gives the same initial state, bit for bit.
    fn reset(&mut self, seed: u64) -> Result<()>;

    /// Sets every joint's command (one value per DoF, in [`RobotModel::dofs`] order) and mode.
    fn set_joint_commands(&mut self, mode: CommandMode, values: &[f32]) -> Result<()>;

    /// Sets one joint's command and mode.
    fn set_joint_command(&mut self, joint: JointId, mode: CommandMode, value: f32) -> Result<()>;

    /// Advances the world by one time step.
    fn step(&mut self);

    /// Joint positions (rad or m), one per DoF, written into `out`.
    ///
    /// Errors: [`SimError::WrongLength`](crate::SimError::WrongLength) unless `out` has one
    /// value per DoF (nothing is written then: a short buffer is not silently truncated).
    fn joint_positions(&self, out: &mut [f32]) -> Result<()>;

    /// Joint velocities (rad/s or m/s), one per DoF, written into `out`.
    ///
    /// Errors: as [`joint_positions`](Simulator::joint_positions).
    fn joint_velocities(&self, out: &mut [f32]) -> Result<()>;

    /// World pose of a link's frame. Works for every link of the model, pure frames (e.g. a
    /// fingertip site attached by a fixed joint) included.
    ///
    /// Errors: [`SimError::UnknownId`](crate::SimError::UnknownId) for a link not in the model
    /// (never a plausible default such as the identity pose, which would hide the bug).
    fn link_pose(&self, link: LinkId) -> Result<Isometry3<f32>>;

    /// World twist of a link's frame origin. Errors: as [`link_pose`](Simulator::link_pose).
    fn link_twist(&self, link: LinkId) -> Result<Twist>;

    /// World pose of an object's frame.
    ///
    /// Errors: [`SimError::UnknownId`](crate::SimError::UnknownId) for an object not in the
    /// scene.
    fn object_pose(&self, object: ObjectId) -> Result<Isometry3<f32>>;

    /// World twist of an object's frame origin. Errors: as [`object_pose`](Simulator::object_pose).
    fn object_twist(&self, object: ObjectId) -> Result<Twist>;

    /// Contacts of robot links with anything else during the last step, appended to `out`
    /// after clearing it (robot–robot contacts are not simulated and never reported).
    fn contacts(&self, out: &mut Vec<Contact>);

    /// Applies a force (N, world frame) at a point (m, world frame) of a link, in addition to
    /// gravity and contacts, from the next step on until [`clear_external_forces`](Simulator::clear_external_forces).
    /// Forces on the same link add up.
    fn apply_link_force(
        &mut self,
        link: LinkId,
        force: Vector3<f32>,
        point: Point3<f32>,
    ) -> Result<()>;

    /// Removes every force set by [`apply_link_force`](Simulator::apply_link_force).
    fn clear_external_forces(&mut self);
}

/// A boxed simulator is a simulator: the pipeline holds the backend the config names as a
/// `Box<dyn Simulator>` (one dynamic call per method; the physics step behind it is ~10⁴ times
/// longer).
impl<S: Simulator + ?Sized> Simulator for Box<S> {
    fn name(&self) -> &str {
        (**self).name()
    }
    fn model(&self) -> &RobotModel {
        (**self).model()
    }
    fn dt(&self) -> f32 {
        (**self).dt()
    }
    fn time(&self) -> f64 {
        (**self).time()
    }
    fn num_objects(&self) -> usize {
        (**self).num_objects()
    }
    fn reset(&mut self, seed: u64) -> Result<()> {
        (**self).reset(seed)
    }
    fn set_joint_commands(&mut self, mode: CommandMode, values: &[f32]) -> Result<()> {
        (**self).set_joint_commands(mode, values)
    }
    fn set_joint_command(&mut self, joint: JointId, mode: CommandMode, value: f32) -> Result<()> {
        (**self).set_joint_command(joint, mode, value)
    }
    fn step(&mut self) {
        (**self).step()
    }
    fn joint_positions(&self, out: &mut [f32]) -> Result<()> {
        (**self).joint_positions(out)
    }
    fn joint_velocities(&self, out: &mut [f32]) -> Result<()> {
        (**self).joint_velocities(out)
    }
    fn link_pose(&self, link: LinkId) -> Result<Isometry3<f32>> {
        (**self).link_pose(link)
    }
    fn link_twist(&self, link: LinkId) -> Result<Twist> {
        (**self).link_twist(link)
    }
    fn object_pose(&self, object: ObjectId) -> Result<Isometry3<f32>> {
        (**self).object_pose(object)
    }
    fn object_twist(&self, object: ObjectId) -> Result<Twist> {
        (**self).object_twist(object)
    }
    fn contacts(&self, out: &mut Vec<Contact>) {
        (**self).contacts(out)
    }
    fn apply_link_force(
        &mut self,
        link: LinkId,
        force: Vector3<f32>,
        point: Point3<f32>,
    ) -> Result<()> {
        (**self).apply_link_force(link, force, point)
    }
    fn clear_external_forces(&mut self) {
        (**self).clear_external_forces()
    }
}
