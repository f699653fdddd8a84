//! [`RapierSim`]: the rapier3d backend of [`Simulator`].
//!
//! ## Design (ARCHITECTURE.md, "Simulation"; docs/design.md §3)
//! The robot tree is split at the *base link* (the palm):
//! - the joints from the root to the base link (arm + wrist) are the [`Carrier`], integrated by
//!   our own reduced-coordinate model;
//! - the base link is a *proxy* rigid body carrying the base link's colliders. At each step its
//!   velocity is set to drive it to the carrier's new pose, and its mass properties are the
//!   carrier's effective inertia at the base (lower bounds, refreshed every few steps), so that
//!   contacts on it are solved by rapier with the right inertia;
//! - every subtree hanging from the base link (a finger) is its own rapier multibody, whose root
//!   is an invisible *driver* body given a share (`1/n_branches`) of the proxy's inertia and
//!   driven like it;
//! - after rapier's step, the velocity changes of the proxy and the drivers are the impulses the
//!   hand received (contacts, finger servo reactions, finger weight); they are fed back into the
//!   carrier **in the same step**, through its implicit system
//!   ([`Carrier::apply_base_impulse`]).
//!
//! Why: rapier rebuilds and factorises each multibody's dense mass matrix at every substep
//! (cost ~ links × DoF²), so small per-finger multibodies are ~10× faster than one 30-DoF one.
//!
//! Robot–robot contacts are not simulated (collision groups), as in Adroit (`conaffinity 0`).
//! Every reset rebuilds the rapier world from cached shapes, so a seed fully determines a run.
//!
//! ## Modules, one job each
//! - `build`: the world from the scene — colliders, the split, branch bodies, objects;
//! - `coupling`: the carrier ↔ rapier coupling — the proxy's inertia, driving the proxy and
//!   the drivers, the impulses fed back;
//! - `servo`: the fingers' joints — PD servos and torque commands as equal and opposite
//!   torques, predictive limits;
//! - `query`: poses, twists and contacts read back;
//! - here: the types, and the [`Simulator`] implementation that puts one step together.

mod build;
mod config;
mod coupling;
mod query;
mod servo;

use build::{mass_props_principal, ColliderProto};
pub use config::RapierConfig;
use query::body_twist_at;

use crate::carrier::Carrier;
use crate::error::{check_id, check_len};
use crate::model::{JointId, JointKind, LinkId, RobotModel, Shape};
use crate::object::Decomposition;
use crate::scene::SceneSpec;
use crate::simulator::{Body, CommandMode, Contact, ObjectId, Simulator, Twist};
use crate::{Result, SimError};
use nalgebra::{Isometry3, Matrix3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rapier3d::prelude::*;

type V3 = rapier3d::math::Vector;
type Rot = rapier3d::math::Rotation;

const GROUP_ROBOT: Group = Group::GROUP_1;
const GROUP_OBJECT: Group = Group::GROUP_2;
const GROUP_TABLE: Group = Group::GROUP_3;

/// Collider user-data tags: kind in the high 64 bits, index in the low.
const TAG_LINK: u128 = 1 << 64;
const TAG_OBJECT: u128 = 2 << 64;
const TAG_TABLE: u128 = 3 << 64;

fn to_pose(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    let q = iso.rotation.into_inner();
    Pose::from_parts(
        V3::new(t.x as f32, t.y as f32, t.z as f32),
        Rot::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize(),
    )
}

fn to_iso(p: &Pose) -> Isometry3<f64> {
    let t = p.translation;
    let q = p.rotation;
    Isometry3::from_parts(
        Translation3::new(t.x as f64, t.y as f64, t.z as f64),
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            q.w as f64, q.x as f64, q.y as f64, q.z as f64,
        )),
    )
}

fn v3(v: &Vector3<f64>) -> V3 {
    V3::new(v.x as f32, v.y as f32, v.z as f32)
}

fn na3(v: V3) -> Vector3<f64> {
    Vector3::new(v.x as f64, v.y as f64, v.z as f64)
}

/// Where a model link's pose comes from.
#[derive(Debug, Clone, Copy)]
enum LinkLoc {
    /// Fixed to the world (root and links fixed to it).
    World(Isometry3<f64>),
    /// On carrier stage `i`.
    Carrier(usize, Isometry3<f64>),
    /// On the base proxy.
    Base(Isometry3<f64>),
    /// On branch body `i`.
    Branch(usize, Isometry3<f64>),
}

/// Where a model DoF lives.
#[derive(Debug, Clone, Copy)]
enum DofLoc {
    Carrier(usize),
    Branch {
        /// Index into `branch_bodies` of the child body.
        body: usize,
        /// Index into `branch_bodies` of the parent body, or `None` for the branch's driver.
        parent: Option<usize>,
        /// Which branch.
        branch: usize,
        kind: JointKind,
        /// Axis in the child body frame.
        axis: Vector3<f64>,
    },
}

/// A movable joint of a branch, with its servo (f32, ready for the step loop).
#[derive(Debug, Clone)]
struct BranchDof {
    dof: usize,
    body: usize,
    parent: Option<usize>,
    branch: usize,
    kind: JointKind,
    /// Axis in the child body frame.
    axis: Vector3<f64>,
    kp: f32,
    kd: f32,
    effort: f32,
    lower: f32,
    upper: f32,
    /// Whether the joint has finite limits (not continuous).
    limited: bool,
}

/// A rigid body of a branch (a finger link plus links fixed to it).
#[derive(Clone)]
struct BranchBodyProto {
    branch: usize,
    /// The model link that defines the body frame.
    link: LinkId,
    /// Parent body (None = the branch's driver).
    parent: Option<usize>,
    /// The movable joint from the parent (model joint index).
    joint: usize,
    /// Joint frame in the parent body frame.
    frame_in_parent: Isometry3<f64>,
    mass: MassProperties,
    colliders: Vec<(ColliderProto, LinkId)>,
}

/// The live rapier world (rebuilt at each reset).
struct World {
    phys: PhysicsWorld,
    base: RigidBodyHandle,
    /// Kinematic bodies of the carrier stages that have colliders: (stage, body).
    stage_bodies: Vec<(usize, RigidBodyHandle)>,
    drivers: Vec<RigidBodyHandle>,
    /// Multibody index of each branch (found through its driver).
    bodies: Vec<RigidBodyHandle>,
    /// The multibody joint of each branch body (joint from its parent).
    joints: Vec<MultibodyJointHandle>,
    objects: Vec<RigidBodyHandle>,
    /// Driver velocity (linear, angular) commanded at the start of the last step.
    driver_cmd: Vec<(V3, V3)>,
    base_cmd: (V3, V3),
}

/// The rapier3d backend. Build with [`RapierSim::new`]; see the module docs for the design.
pub struct RapierSim {
    spec: SceneSpec,
    rapier: RapierConfig,
    base_link: LinkId,
    carrier: Carrier,
    carrier_to_dof: Vec<usize>,
    link_loc: Vec<LinkLoc>,
    dof_loc: Vec<DofLoc>,
    base_colliders: Vec<(ColliderProto, LinkId)>,
    /// Colliders on each carrier stage (moved kinematically: contacts on them do not feed back
    /// into the carrier, a documented limitation — the arm rarely touches anything).
    carrier_colliders: Vec<Vec<(ColliderProto, LinkId)>>,
    /// Colliders of links fixed to the world.
    world_colliders: Vec<(ColliderProto, LinkId)>,
    branch_protos: Vec<BranchBodyProto>,
    branch_dofs: Vec<BranchDof>,
    num_branches: usize,
    object_protos: Vec<(Vec<ColliderProto>, MassProperties, f64)>,
    modes: Vec<CommandMode>,
    commands: Vec<f32>,
    /// User forces on branch bodies / objects: (body index or object, force, point), world.
    link_forces: Vec<(LinkId, Vector3<f32>, Point3<f32>)>,
    /// Wrench (force, torque about the base origin) the branches exerted on the base in the
    /// last step.
    branch_wrench: (Vector3<f64>, Vector3<f64>),
    time: f64,
    world: World,
    proxy: ProxyInertia,
}

/// Steps between refreshes of the base proxy's mass properties.
const PROXY_REFRESH_STEPS: u32 = 8;

/// The base proxy's current mass properties: a rigid-body approximation of the carrier's
/// effective inertia at the base, on the light side in every direction (so that the impulse
/// fed back never over-corrects the carrier: see `refresh_proxy_inertia`).
#[derive(Debug, Clone, Copy)]
struct ProxyInertia {
    mass: f64,
    /// Fraction of the proxy's mass properties each branch driver gets.
    driver_share: f64,
    /// Inertia about the base origin in the base frame (kg·m²).
    inertia_local: Matrix3<f64>,
    age: u32,
}

impl RapierSim {
    /// The link where the robot is split (the base proxy's link).
    pub fn base_link(&self) -> LinkId {
        self.base_link
    }

    /// The mean wrench (force N, torque N·m about the base origin, world frame) the hand
    /// (base proxy and branches) received during the last step and passed to the carrier.
    pub fn branch_wrench(&self) -> (Vector3<f64>, Vector3<f64>) {
        self.branch_wrench
    }

    /// Debug: every active contact pair as (user data 1, user data 2, total normal impulse).
    #[doc(hidden)]
    pub fn debug_pairs(&self) -> Vec<(u128, u128, f32)> {
        let w = &self.world.phys;
        w.narrow_phase
            .contact_pairs()
            .filter(|p| p.has_any_active_contact())
            .map(|p| {
                let u = |h| w.colliders.get(h).map_or(u128::MAX, |c| c.user_data);
                (u(p.collider1), u(p.collider2), p.total_impulse_magnitude())
            })
            .collect()
    }

    /// The scene this world was built from.
    pub fn spec(&self) -> &SceneSpec {
        &self.spec
    }

    /// The rapier settings it was built with.
    pub fn rapier_config(&self) -> &RapierConfig {
        &self.rapier
    }
}

impl Simulator for RapierSim {
    fn name(&self) -> &str {
        "rapier"
    }

    fn model(&self) -> &RobotModel {
        &self.spec.robot
    }

    fn dt(&self) -> f32 {
        self.spec.physics.dt
    }

    fn time(&self) -> f64 {
        self.time
    }

    fn num_objects(&self) -> usize {
        self.spec.objects.len()
    }

    fn reset(&mut self, seed: u64) -> Result<()> {
        self.time = 0.0;
        self.link_forces.clear();
        self.branch_wrench = (Vector3::zeros(), Vector3::zeros());
        self.build_world(seed)?;
        self.proxy.age = 0;
        let q0 = self.initial_q();
        for (d, q) in q0.iter().enumerate() {
            self.modes[d] = CommandMode::Position;
            self.commands[d] = *q as f32;
        }
        Ok(())
    }

    fn set_joint_commands(&mut self, mode: CommandMode, values: &[f32]) -> Result<()> {
        check_len("joint commands", self.spec.robot.num_dofs(), values.len())?;
        if let Some((i, v)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(SimError::InvalidValue {
                what: format!(
                    "command of joint `{}`",
                    self.spec.robot.dof(JointId(i)).name
                ),
                value: *v as f64,
                message: "must be finite".into(),
            });
        }
        for (d, v) in values.iter().enumerate() {
            self.set_joint_command(JointId(d), mode, *v)?;
        }
        Ok(())
    }

    fn set_joint_command(&mut self, joint: JointId, mode: CommandMode, value: f32) -> Result<()> {
        check_id("joint", joint.0, self.spec.robot.num_dofs())?;
        if !value.is_finite() {
            return Err(SimError::InvalidValue {
                what: format!("command of joint `{}`", self.spec.robot.dof(joint).name),
                value: value as f64,
                message: "must be finite".into(),
            });
        }
        self.modes[joint.0] = mode;
        self.commands[joint.0] = value;
        match self.dof_loc[joint.0] {
            DofLoc::Carrier(i) => self.carrier.set_command(i, mode, value as f64),
            // Branch joints read their command at every step (explicit servo).
            DofLoc::Branch { .. } => {}
        }
        Ok(())
    }

    fn step(&mut self) {
        // 1–3: the carrier integrates its own dynamics; the proxy and the drivers are driven
        // to its new base pose (coupling.rs).
        self.drive_to_carrier();
        // 4: finger servo torques and user forces (servo.rs).
        self.apply_branch_torques();
        // 5: rapier.
        self.world.phys.step();
        // 6: what the hand received during the step, into the carrier (coupling.rs).
        self.feed_back();
        self.time += self.spec.physics.dt as f64;
    }

    fn joint_positions(&self, out: &mut [f32]) -> Result<()> {
        check_len("joint positions", self.dof_loc.len(), out.len())?;
        for (o, loc) in out.iter_mut().zip(&self.dof_loc) {
            *o = match *loc {
                DofLoc::Carrier(i) => self.carrier.q[i] as f32,
                DofLoc::Branch { body, kind, .. } => {
                    self.branch_joint_state(self.world.joints[body], kind).0
                }
            };
        }
        Ok(())
    }

    fn joint_velocities(&self, out: &mut [f32]) -> Result<()> {
        check_len("joint velocities", self.dof_loc.len(), out.len())?;
        for (o, loc) in out.iter_mut().zip(&self.dof_loc) {
            *o = match *loc {
                DofLoc::Carrier(i) => self.carrier.qd[i] as f32,
                DofLoc::Branch { body, kind, .. } => {
                    self.branch_joint_state(self.world.joints[body], kind).1
                }
            };
        }
        Ok(())
    }

    fn link_pose(&self, link: LinkId) -> Result<Isometry3<f32>> {
        self.pose_of_link(link)
    }

    fn link_twist(&self, link: LinkId) -> Result<Twist> {
        self.twist_of_link(link)
    }

    fn object_pose(&self, object: ObjectId) -> Result<Isometry3<f32>> {
        Ok(to_iso(self.object_body(object)?.position()).cast())
    }

    fn object_twist(&self, object: ObjectId) -> Result<Twist> {
        let rb = self.object_body(object)?;
        let origin = to_iso(rb.position()).cast::<f32>().translation.vector;
        Ok(body_twist_at(rb, origin))
    }

    fn contacts(&self, out: &mut Vec<Contact>) {
        self.collect_contacts(out)
    }

    fn apply_link_force(
        &mut self,
        link: LinkId,
        force: Vector3<f32>,
        point: Point3<f32>,
    ) -> Result<()> {
        check_id("link", link.0, self.spec.robot.links.len())?;
        if !(force.iter().chain(point.iter()).all(|v| v.is_finite())) {
            return Err(SimError::InvalidValue {
                what: format!("force on link `{}`", self.spec.robot.links[link.0].name),
                value: f64::NAN,
                message: "force and point must be finite".into(),
            });
        }
        match self.link_loc[link.0] {
            LinkLoc::Carrier(s, _) => {
                self.carrier
                    .add_external_force(s, force.cast(), point.cast())
            }
            LinkLoc::World(_) => {}
            _ => self.link_forces.push((link, force, point)),
        }
        Ok(())
    }

    fn clear_external_forces(&mut self) {
        self.link_forces.clear();
        self.carrier.clear_external_forces();
    }
}
