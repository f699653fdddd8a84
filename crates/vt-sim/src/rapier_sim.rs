//! [`RapierSim`]: the rapier3d backend of [`Simulator`].
//!
//! ## Design (ARCHITECTURE.md, "Simulation"; DESIGN.md §3)
//! The robot tree is split at the *base link* (the palm):
//! - the joints from the root to the base link (arm + wrist) are the [`Carrier`], integrated by
//!   our own reduced-coordinate model;
//! - the base link is a *proxy* rigid body carrying the base link's colliders. At each step its
//!   velocity is set to drive it to the carrier's new pose, and its mass properties are the
//!   carrier's effective inertia at the base, so that contacts on it are solved by rapier with
//!   the right inertia; the impulse they apply is fed back into the carrier (`M⁻¹ Jᵀ p`);
//! - every subtree hanging from the base link (a finger) is its own rapier multibody, whose root
//!   is a heavy invisible *driver* body overwritten every step to follow the base link; the
//!   driver's change of velocity during a step measures the wrench the finger exerts on the
//!   base link, which the carrier feels at the next step.
//!
//! Why: rapier rebuilds and factorises each multibody's dense mass matrix at every substep
//! (cost ~ links × DoF²), so small per-finger multibodies are ~10× faster than one 30-DoF one.
//!
//! Robot–robot contacts are not simulated (collision groups), as in Adroit (`conaffinity 0`).
//! Every reset rebuilds the rapier world from cached shapes, so a seed fully determines a run.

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

/// Mass properties (kg, COM in body frame, inertia about COM in body frame) as rapier wants them.
fn mass_props(mass: f64, com: &Vector3<f64>, inertia: &Matrix3<f64>) -> MassProperties {
    let eig = nalgebra::SymmetricEigen::new(*inertia);
    let mut frame = eig.eigenvectors;
    if frame.determinant() < 0.0 {
        let c = -frame.column(2);
        frame.set_column(2, &c);
    }
    let rot = UnitQuaternion::from_matrix(&frame);
    let q = rot.into_inner();
    let principal = eig.eigenvalues.map(|v| v.max(1e-10));
    MassProperties::with_principal_inertia_frame(
        v3(com),
        mass as f32,
        v3(&principal),
        Rot::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize(),
    )
}

/// A collider ready to be cloned into a fresh world: its shape and pose in the body frame.
#[derive(Clone)]
struct ColliderProto {
    shape: SharedShape,
    pose: Pose,
    friction: f32,
    restitution: f32,
}

/// Sides of the prism that stands for a cylinder (see `shape_protos`).
const CYLINDER_SIDES: usize = 32;

/// Most points a mesh's convex hull is built from (see `hull_points`).
const HULL_POINTS: usize = 256;

/// The points whose convex hull stands for a mesh: all its vertices when there are at most
/// [`HULL_POINTS`], else its support points in that many evenly spread (Fibonacci) directions.
/// Why: rapier's convex polyhedra find support points and bounding boxes by scanning every
/// vertex, each contact every step; the hull of a 5,120-triangle scan (2,562 vertices) made the
/// grasp search's physics check several times slower than a ball's. The sampled hull lies inside
/// the true one, within r·(1 − cos θ/2) of it (r the mesh's radius, θ ≈ 0.22 rad the directions'
/// spacing: 0.2 mm for a 7 cm stone).
fn hull_points(vertices: &[Point3<f64>]) -> Vec<V3> {
    let all = || {
        vertices
            .iter()
            .map(|p| V3::new(p.x as f32, p.y as f32, p.z as f32))
    };
    if vertices.len() <= HULL_POINTS {
        return all().collect();
    }
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let mut picked: Vec<usize> = (0..HULL_POINTS)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / HULL_POINTS as f64;
            let r = (1.0 - z * z).sqrt();
            let d = Vector3::new(
                r * (golden * i as f64).cos(),
                r * (golden * i as f64).sin(),
                z,
            );
            (0..vertices.len())
                .max_by(|&a, &b| {
                    vertices[a]
                        .coords
                        .dot(&d)
                        .total_cmp(&vertices[b].coords.dot(&d))
                })
                .unwrap_or(0)
        })
        .collect();
    picked.sort_unstable();
    picked.dedup();
    let pts: Vec<V3> = all().collect();
    picked.into_iter().map(|i| pts[i]).collect()
}

fn shape_protos(
    shape: &Shape,
    origin: &Isometry3<f64>,
    decomposition: Decomposition,
) -> Vec<(SharedShape, Pose)> {
    let pose = to_pose(origin);
    match shape {
        Shape::Box { size } => vec![(
            SharedShape::cuboid(
                size.x as f32 * 0.5,
                size.y as f32 * 0.5,
                size.z as f32 * 0.5,
            ),
            pose,
        )],
        Shape::Sphere { radius } => vec![(SharedShape::ball(*radius as f32), pose)],
        Shape::Capsule { radius, length } => vec![(
            SharedShape::capsule_z(*length as f32 * 0.5, *radius as f32),
            pose,
        )],
        Shape::Cylinder { radius, length } => {
            // A 32-sided prism (convex hull) rather than parry's exact cylinder: in rapier 0.36 an
            // exact cylinder lying on a box gains energy and rolls away on its own (a water
            // bottle left on the table rolled 40 cm in 5 s); a prism rests on a facet.
            let (r, h) = (*radius as f32, *length as f32 * 0.5);
            let pts: Vec<V3> = (0..CYLINDER_SIDES)
                .flat_map(|k| {
                    let a = std::f32::consts::TAU * (k as f32 + 0.5) / CYLINDER_SIDES as f32;
                    [
                        V3::new(r * a.cos(), r * a.sin(), -h),
                        V3::new(r * a.cos(), r * a.sin(), h),
                    ]
                })
                .collect();
            SharedShape::convex_hull(&pts)
                .map(|s| vec![(s, pose)])
                .unwrap_or_default()
        }
        Shape::Mesh {
            vertices,
            triangles,
            ..
        } => {
            let shape = match decomposition {
                Decomposition::Hull => SharedShape::convex_hull(&hull_points(vertices)),
                Decomposition::Vhacd => {
                    let pts: Vec<V3> = vertices
                        .iter()
                        .map(|p| V3::new(p.x as f32, p.y as f32, p.z as f32))
                        .collect();
                    Some(SharedShape::convex_decomposition(&pts, triangles))
                }
            };
            shape.map(|s| vec![(s, pose)]).unwrap_or_default()
        }
    }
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
    /// Builds the backend for a scene and resets it with seed 0.
    pub fn new(spec: SceneSpec) -> Result<Self> {
        let model = &spec.robot;
        let p = &spec.physics;
        if !(p.dt > 0.0 && p.dt.is_finite()) {
            return Err(SimError::InvalidValue {
                what: "physics.dt".into(),
                value: p.dt as f64,
                message: "must be a positive time step (s)".into(),
            });
        }
        let base_link = match &spec.articulation.base_link {
            Some(name) => model.link_id(name)?,
            None => default_base_link(model),
        };
        let g = Vector3::from(p.gravity.map(|v| v as f64));
        let mut carrier = Carrier::new(model, base_link, g, p.gravity_compensation)?;
        let carrier_to_dof: Vec<usize> = (0..carrier.len()).map(|i| carrier.dof(i).0).collect();

        // Locate every link.
        let mut link_loc = vec![LinkLoc::World(Isometry3::identity()); model.links.len()];
        let mut dof_loc = vec![DofLoc::Carrier(0); model.num_dofs()];
        for (i, &d) in carrier_to_dof.iter().enumerate() {
            dof_loc[d] = DofLoc::Carrier(i);
        }
        let robot_collider = |c: &crate::model::Collision, at: &Isometry3<f64>| {
            shape_protos(&c.shape, &(at * c.origin), Decomposition::Hull)
                .into_iter()
                .map(|(shape, pose)| ColliderProto {
                    shape,
                    pose,
                    friction: 1.0,
                    restitution: 0.0,
                })
                .collect::<Vec<_>>()
        };
        let mut base_colliders = Vec::new();
        let mut branch_protos: Vec<BranchBodyProto> = Vec::new();
        let mut num_branches = 0;
        let mut carried = Vec::new();
        // DFS from the root.
        let mut carrier_colliders: Vec<Vec<(ColliderProto, LinkId)>> =
            vec![Vec::new(); carrier.len()];
        let mut world_colliders: Vec<(ColliderProto, LinkId)> = Vec::new();
        let root_loc = if model.root == base_link {
            LinkLoc::Base(Isometry3::identity())
        } else {
            LinkLoc::World(Isometry3::identity())
        };
        let mut stack: Vec<(LinkId, LinkLoc)> = vec![(model.root, root_loc)];
        let mut stage_of_dof = std::collections::HashMap::new();
        for (i, &d) in carrier_to_dof.iter().enumerate() {
            stage_of_dof.insert(d, i);
        }
        while let Some((l, loc)) = stack.pop() {
            link_loc[l.0] = loc;
            let link = &model.links[l.0];
            for c in &link.collisions {
                let (list, at) = match loc {
                    LinkLoc::Base(o) => (&mut base_colliders, o),
                    LinkLoc::Branch(b, o) => (&mut branch_protos[b].colliders, o),
                    LinkLoc::Carrier(st, o) => (&mut carrier_colliders[st], o),
                    LinkLoc::World(o) => (&mut world_colliders, o),
                };
                list.extend(robot_collider(c, &at).into_iter().map(|c| (c, l)));
            }
            for &j in &link.child_joints {
                let joint = &model.joints[j];
                let child = joint.child;
                let child_loc = match loc {
                    LinkLoc::World(o) | LinkLoc::Carrier(_, o) if !joint.kind.is_movable() => {
                        if child == base_link {
                            LinkLoc::Base(Isometry3::identity())
                        } else {
                            match loc {
                                LinkLoc::Carrier(s, _) => LinkLoc::Carrier(s, o * joint.origin),
                                _ => LinkLoc::World(o * joint.origin),
                            }
                        }
                    }
                    LinkLoc::World(_) | LinkLoc::Carrier(..) => {
                        let d = joint.dof.expect("movable joints have a dof").0;
                        let Some(&s) = stage_of_dof.get(&d) else {
                            return Err(SimError::BadScene {
                                message: format!(
                                    "movable joint `{}` branches off the chain from the root to the base link `{}`; choose a base link where all branches start",
                                    joint.name, model.links[base_link.0].name
                                ),
                            });
                        };
                        if child == base_link {
                            LinkLoc::Base(Isometry3::identity())
                        } else {
                            LinkLoc::Carrier(s, Isometry3::identity())
                        }
                    }
                    LinkLoc::Base(o) | LinkLoc::Branch(_, o) if !joint.kind.is_movable() => {
                        match loc {
                            LinkLoc::Branch(b, _) => LinkLoc::Branch(b, o * joint.origin),
                            _ => LinkLoc::Base(o * joint.origin),
                        }
                    }
                    LinkLoc::Base(o) | LinkLoc::Branch(_, o) => {
                        let parent = match loc {
                            LinkLoc::Branch(b, _) => Some(b),
                            _ => None,
                        };
                        let branch = match parent {
                            Some(pb) => branch_protos[pb].branch,
                            None => {
                                num_branches += 1;
                                num_branches - 1
                            }
                        };
                        let (mass, com, inertia) = branch_mass(model, child);
                        let idx = branch_protos.len();
                        branch_protos.push(BranchBodyProto {
                            branch,
                            link: child,
                            parent,
                            joint: j,
                            frame_in_parent: o * joint.origin,
                            mass: mass_props(mass, &com, &inertia),
                            colliders: Vec::new(),
                        });
                        dof_loc[joint.dof.expect("movable joints have a dof").0] = DofLoc::Branch {
                            body: idx,
                            parent,
                            branch,
                            kind: joint.kind,
                            axis: joint.axis.into_inner(),
                        };
                        carried.push((mass, child, com));
                        LinkLoc::Branch(idx, Isometry3::identity())
                    }
                };
                stack.push((child, child_loc));
            }
        }
        // Gravity compensation also holds the branches' own weight (COM at zero joint position,
        // base frame): a documented approximation (fingers are ~4 % of the arm's mass).
        let q0 = vec![0.0; model.num_dofs()];
        let fk = model.forward_kinematics(&q0);
        let base0 = fk[base_link.0];
        carrier.set_carried_masses(
            carried
                .iter()
                .map(|(m, l, com)| {
                    let p = base0.inverse() * (fk[l.0] * Point3::from(*com));
                    (*m, p.coords)
                })
                .collect(),
        );
        let object_protos = spec
            .objects
            .iter()
            .map(|(o, _)| {
                let mut cs = Vec::new();
                for part in &o.parts {
                    for (shape, pose) in shape_protos(&part.shape, &part.origin, part.decomposition)
                    {
                        cs.push(ColliderProto {
                            shape,
                            pose,
                            friction: o.friction as f32,
                            restitution: o.restitution as f32,
                        });
                    }
                }
                let mp = mass_props(o.mass(), &o.center_of_mass().coords, &o.inertia());
                (cs, mp, o.min_z())
            })
            .collect();
        let branch_dofs = dof_loc
            .iter()
            .enumerate()
            .filter_map(|(d, loc)| match *loc {
                DofLoc::Branch {
                    body,
                    parent,
                    branch,
                    kind,
                    axis,
                } => {
                    let j = model.dof(JointId(d));
                    let lim = j.limits.expect("movable joints have limits");
                    Some(BranchDof {
                        dof: d,
                        body,
                        parent,
                        branch,
                        kind,
                        axis,
                        kp: j.servo.kp as f32,
                        kd: j.servo.kd as f32,
                        effort: lim.effort.min(f32::MAX as f64) as f32,
                        lower: lim.lower.max(f32::MIN as f64) as f32,
                        upper: lim.upper.min(f32::MAX as f64) as f32,
                        limited: j.kind != JointKind::Continuous,
                    })
                }
                _ => None,
            })
            .collect();
        let n = model.num_dofs();
        let world = World {
            phys: PhysicsWorld::new(),
            base: RigidBodyHandle::invalid(),
            stage_bodies: Vec::new(),
            drivers: Vec::new(),
            bodies: Vec::new(),
            joints: Vec::new(),
            objects: Vec::new(),
            driver_cmd: Vec::new(),
            base_cmd: (V3::ZERO, V3::ZERO),
        };
        let mut sim = RapierSim {
            base_link,
            carrier,
            carrier_to_dof,
            link_loc,
            dof_loc,
            base_colliders,
            carrier_colliders,
            world_colliders,
            branch_protos,
            branch_dofs,
            num_branches,
            object_protos,
            modes: vec![CommandMode::Position; n],
            commands: vec![0.0; n],
            link_forces: Vec::new(),
            branch_wrench: (Vector3::zeros(), Vector3::zeros()),
            time: 0.0,
            world,
            proxy: ProxyInertia {
                mass: 1.0,
                driver_share: 1.0,
                inertia_local: Matrix3::from_diagonal_element(0.01),
                age: 0,
            },
            spec,
        };
        sim.reset(0)?;
        Ok(sim)
    }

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

    fn initial_q(&self) -> Vec<f64> {
        let model = &self.spec.robot;
        let lim = model.dof_limits();
        match &self.spec.initial_joint_positions {
            Some(q) => q
                .iter()
                .zip(&lim)
                .map(|(v, (lo, hi))| v.clamp(*lo, *hi))
                .collect(),
            None => lim.iter().map(|(lo, hi)| 0.0f64.clamp(*lo, *hi)).collect(),
        }
    }

    fn build_world(&mut self, seed: u64) -> Result<()> {
        let p = &self.spec.physics;
        let mut phys = PhysicsWorld::new();
        phys.gravity = V3::new(p.gravity[0], p.gravity[1], p.gravity[2]);
        let ip = &mut phys.integration_parameters;
        ip.dt = p.dt;
        ip.num_solver_iterations = p.solver_iterations.max(1);
        ip.num_internal_pgs_iterations = p.pgs_iterations.max(1);
        ip.num_internal_stabilization_iterations = p.stabilization_iterations;
        ip.contact_softness =
            SpringCoefficients::new(p.contact_natural_frequency, p.contact_damping_ratio);
        ip.static_contact_softness =
            SpringCoefficients::new(2.0 * p.contact_natural_frequency, p.contact_damping_ratio);
        ip.length_unit = p.length_unit;

        let q0 = self.initial_q();
        let model = &self.spec.robot;
        let carrier_q: Vec<f64> = self.carrier_to_dof.iter().map(|&d| q0[d]).collect();
        self.carrier.set_state(&carrier_q);
        self.carrier.clear_external_forces();
        for (i, &d) in self.carrier_to_dof.iter().enumerate() {
            self.carrier.set_command(i, CommandMode::Position, q0[d]);
        }
        let base_pose = self.carrier.base_pose();

        let robot_groups = InteractionGroups::new(
            GROUP_ROBOT,
            GROUP_OBJECT | GROUP_TABLE,
            InteractionTestMode::And,
        );
        let insert_colliders =
            |phys: &mut PhysicsWorld, body: RigidBodyHandle, cs: &[(ColliderProto, LinkId)]| {
                for (c, l) in cs {
                    let col = ColliderBuilder::new(c.shape.clone())
                        .position(c.pose)
                        .density(0.0)
                        .friction(c.friction)
                        .restitution(c.restitution)
                        .collision_groups(robot_groups)
                        .user_data(TAG_LINK | l.0 as u128)
                        .build();
                    phys.colliders
                        .insert_with_parent(col, body, &mut phys.bodies);
                }
            };

        // Table.
        if let Some(t) = &self.spec.table {
            let col = ColliderBuilder::cuboid(
                t.size[0] as f32 * 0.5,
                t.size[1] as f32 * 0.5,
                t.size[2] as f32 * 0.5,
            )
            .translation(V3::new(
                t.center_xy[0] as f32,
                t.center_xy[1] as f32,
                (t.top_z - 0.5 * t.size[2]) as f32,
            ))
            .friction(t.friction as f32)
            .collision_groups(InteractionGroups::new(
                GROUP_TABLE,
                GROUP_ROBOT | GROUP_OBJECT,
                InteractionTestMode::And,
            ))
            .user_data(TAG_TABLE)
            .build();
            // On a fixed body: parentless colliders behave differently in rapier's solver (a
            // lying cylinder slowly rolled away on one).
            let table = phys.bodies.insert(RigidBodyBuilder::fixed().build());
            phys.colliders
                .insert_with_parent(col, table, &mut phys.bodies);
        }

        // Base proxy.
        let base_builder = if self.carrier.is_empty() {
            RigidBodyBuilder::fixed()
        } else {
            RigidBodyBuilder::dynamic()
        };
        let base = phys.bodies.insert(
            base_builder
                .pose(to_pose(&base_pose))
                .gravity_scale(0.0)
                .can_sleep(false)
                .linear_damping(0.0)
                .angular_damping(0.0)
                .additional_mass_properties(MassProperties::new(V3::ZERO, 1.0, V3::splat(0.01)))
                .build(),
        );
        insert_colliders(&mut phys, base, &self.base_colliders);
        if !self.world_colliders.is_empty() {
            let fixed = phys.bodies.insert(RigidBodyBuilder::fixed().build());
            insert_colliders(&mut phys, fixed, &self.world_colliders);
        }
        let mut stage_bodies = Vec::new();
        for (st, cs) in self.carrier_colliders.iter().enumerate() {
            if cs.is_empty() {
                continue;
            }
            let h = phys.bodies.insert(
                RigidBodyBuilder::kinematic_position_based()
                    .pose(to_pose(&self.carrier.stage_pose(st)))
                    .build(),
            );
            insert_colliders(&mut phys, h, cs);
            stage_bodies.push((st, h));
        }

        // Branches: a driver per branch, a body per movable joint.
        let mut drivers = Vec::with_capacity(self.num_branches);
        for _ in 0..self.num_branches {
            drivers.push(
                phys.bodies.insert(
                    RigidBodyBuilder::dynamic()
                        .pose(to_pose(&base_pose))
                        .gravity_scale(0.0)
                        .can_sleep(false)
                        // Placeholder: refresh_proxy_inertia sets the share before the first step.
                        .additional_mass_properties(MassProperties::new(
                            V3::ZERO,
                            1.0,
                            V3::splat(0.01),
                        ))
                        .build(),
                ),
            );
        }
        // World poses of bodies at q0, from the model's kinematics.
        let mut fk = model.forward_kinematics(&q0);
        let fk_base = fk[self.base_link.0];
        let correction = base_pose * fk_base.inverse();
        for pose in fk.iter_mut() {
            *pose = correction * *pose;
        }
        let mut bodies = Vec::with_capacity(self.branch_protos.len());
        let mut joints = Vec::with_capacity(self.branch_protos.len());
        for bp in &self.branch_protos {
            let h = phys.bodies.insert(
                RigidBodyBuilder::dynamic()
                    .pose(to_pose(&fk[bp.link.0]))
                    .can_sleep(false)
                    .additional_mass_properties(bp.mass)
                    .build(),
            );
            insert_colliders(&mut phys, h, &bp.colliders);
            bodies.push(h);
        }
        for (i, bp) in self.branch_protos.iter().enumerate() {
            let joint = &model.joints[bp.joint];
            let parent_h = bp.parent.map_or(drivers[bp.branch], |pb| bodies[pb]);
            let axis = joint.axis.into_inner();
            // Joint frames: x along the joint axis, on both sides.
            let align =
                UnitQuaternion::rotation_between(&Vector3::x(), &axis).unwrap_or_else(|| {
                    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
                });
            let f1 = bp.frame_in_parent * Isometry3::from_parts(Default::default(), align);
            let f2 = Isometry3::from_parts(Default::default(), align);
            let (locked, ax) = match joint.kind {
                JointKind::Prismatic => (JointAxesMask::LOCKED_PRISMATIC_AXES, JointAxis::LinX),
                _ => (JointAxesMask::LOCKED_REVOLUTE_AXES, JointAxis::AngX),
            };
            let lim = joint.limits.expect("movable");
            let mut b = GenericJointBuilder::new(locked)
                .local_frame1(to_pose(&f1))
                .local_frame2(to_pose(&f2))
                .contacts_enabled(false);
            if joint.kind != JointKind::Continuous {
                b = b.limits(ax, [lim.lower as f32, lim.upper as f32]);
            }
            let jh = phys
                .multibody_joints
                .insert(parent_h, bodies[i], b.build(), true)
                .ok_or_else(|| SimError::BadScene {
                    message: format!("rapier refused the multibody joint `{}`", joint.name),
                })?;
            joints.push(jh);
        }
        // Per-DoF damping/armature, initial joint coordinates.
        for (bi, jh) in joints.iter().enumerate() {
            let joint = &model.joints[self.branch_protos[bi].joint];
            let d = joint.dof.expect("movable").0;
            if let Some((mb, link_id)) = phys.multibody_joints.get_mut(*jh) {
                let dof0 = mb.link(link_id).map(|l| l.assembly_id()).unwrap_or(0);
                let ndofs = mb.ndofs();
                if mb.damping().len() == ndofs {
                    mb.damping_mut()[dof0] = joint.damping as f32;
                }
                if mb.armature().len() == ndofs {
                    mb.armature_mut()[dof0] = joint.servo.armature as f32;
                }
                let _ = d;
            }
        }
        // Zero the driver DoFs' default damping and set initial finger positions.
        for &dh in &drivers {
            if let Some(&lid) = phys.multibody_joints.rigid_body_link(dh) {
                if let Some(mb) = phys.multibody_joints.get_multibody_mut(lid.multibody) {
                    let n = mb.ndofs();
                    for k in 0..6.min(mb.damping().len()) {
                        mb.damping_mut()[k] = 0.0;
                    }
                    let mut disp = vec![0.0f32; n];
                    for link in mb.links() {
                        if link.is_root() {
                            continue;
                        }
                        let rb = link.rigid_body_handle();
                        if let Some(bi) = bodies.iter().position(|&h| h == rb) {
                            let d = model.joints[self.branch_protos[bi].joint]
                                .dof
                                .expect("movable")
                                .0;
                            disp[link.assembly_id()] = q0[d] as f32;
                        }
                    }
                    mb.apply_displacements(&disp);
                    mb.forward_kinematics(&phys.bodies, true);
                    mb.update_rigid_bodies(&mut phys.bodies, true);
                }
            }
        }

        // Objects.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut objects = Vec::with_capacity(self.object_protos.len());
        let table_top = self.spec.table.as_ref().map_or(0.0, |t| t.top_z);
        for (oi, ((cs, mp, min_z), (_, place))) in self
            .object_protos
            .iter()
            .zip(&self.spec.objects)
            .enumerate()
        {
            let dx = if place.xy_noise > 0.0 {
                rng.gen_range(-place.xy_noise..=place.xy_noise)
            } else {
                0.0
            };
            let dy = if place.xy_noise > 0.0 {
                rng.gen_range(-place.xy_noise..=place.xy_noise)
            } else {
                0.0
            };
            let dyaw = if place.yaw_noise > 0.0 {
                rng.gen_range(-place.yaw_noise..=place.yaw_noise)
            } else {
                0.0
            };
            let pose = Isometry3::from_parts(
                Translation3::new(
                    place.xy[0] + dx,
                    place.xy[1] + dy,
                    table_top - min_z + place.drop_height,
                ),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), place.yaw + dyaw),
            );
            let h = phys.bodies.insert(
                RigidBodyBuilder::dynamic()
                    .pose(to_pose(&pose))
                    .can_sleep(false)
                    .additional_mass_properties(*mp)
                    .build(),
            );
            for c in cs {
                let col = ColliderBuilder::new(c.shape.clone())
                    .position(c.pose)
                    .density(0.0)
                    .friction(c.friction)
                    .restitution(c.restitution)
                    .collision_groups(InteractionGroups::new(
                        GROUP_OBJECT,
                        Group::ALL,
                        InteractionTestMode::And,
                    ))
                    .user_data(TAG_OBJECT | oi as u128)
                    .build();
                phys.colliders.insert_with_parent(col, h, &mut phys.bodies);
            }
            objects.push(h);
        }
        let nd = drivers.len();
        self.world = World {
            phys,
            base,
            stage_bodies,
            drivers,
            bodies,
            joints,
            objects,
            driver_cmd: vec![(V3::ZERO, V3::ZERO); nd],
            base_cmd: (V3::ZERO, V3::ZERO),
        };
        Ok(())
    }

    /// Sets the base proxy's mass properties from the carrier's effective inverse inertia
    /// `A = J M⁻¹ Jᵀ`: mass `1/λ_max(A_lin)` and inertia `A_rot⁻¹`. Both are lower bounds of the
    /// true effective inertia (`A_rot⁻¹` ≤ the Schur complement), so a contact impulse computed
    /// on the proxy changes the carrier's base velocity by at most what rapier assumed.
    fn refresh_proxy_inertia(&mut self) {
        let inv = self.carrier.base_inverse_inertia();
        let lin_block = inv.fixed_view::<3, 3>(0, 0).into_owned();
        let rot_block = inv.fixed_view::<3, 3>(3, 3).into_owned();
        let lin_max = nalgebra::SymmetricEigen::new(lin_block)
            .eigenvalues
            .max()
            .max(1e-6);
        let mass = (1.0 / lin_max).min(1e4);
        let rot_eig = nalgebra::SymmetricEigen::new(rot_block);
        let inertia_world = rot_eig.eigenvectors
            * Matrix3::from_diagonal(&rot_eig.eigenvalues.map(|v| 1.0 / v.max(1e-4)))
            * rot_eig.eigenvectors.transpose();
        let w = &mut self.world;
        if let Some(rb) = w.phys.bodies.get_mut(w.base) {
            let r = to_iso(rb.position()).rotation.to_rotation_matrix();
            let local = r.matrix().transpose() * inertia_world * r.matrix();
            rb.set_additional_mass_properties(mass_props(mass, &Vector3::zeros(), &local), false);
            self.proxy.mass = mass;
            self.proxy.inertia_local = local;
        }
        let share = match self.spec.physics.driver_share {
            Some(s) => s as f64,
            None => 1.0 / w.drivers.len().max(1) as f64,
        };
        self.proxy.driver_share = share;
        let props = mass_props(
            mass * share,
            &Vector3::zeros(),
            &(self.proxy.inertia_local * share),
        );
        for &dh in &w.drivers {
            if let Some(rb) = w.phys.bodies.get_mut(dh) {
                rb.set_additional_mass_properties(props, false);
            }
        }
    }

    /// Joint coordinate and velocity of a branch DoF.
    /// The rapier body of a free object.
    fn object_body(&self, object: ObjectId) -> Result<&RigidBody> {
        self.world
            .objects
            .get(object.0)
            .and_then(|h| self.world.phys.bodies.get(*h))
            .ok_or(SimError::UnknownId {
                kind: "object",
                id: object.0,
                count: self.world.objects.len(),
            })
    }

    fn branch_joint_state(&self, jh: MultibodyJointHandle, kind: JointKind) -> (f32, f32) {
        match self.world.phys.multibody_joints.get(jh) {
            Some((mb, link_id)) => match mb.link(link_id) {
                Some(link) => {
                    let c = link.joint().coords();
                    let q = match kind {
                        JointKind::Prismatic => c[0],
                        _ => c[3],
                    };
                    let v = mb.joint_velocity(link);
                    (q, if v.is_empty() { 0.0 } else { v[0] })
                }
                None => (0.0, 0.0),
            },
            None => (0.0, 0.0),
        }
    }
}

/// The default split: the first link from the root with more than one movable child subtree.
fn default_base_link(model: &RobotModel) -> LinkId {
    let mut cur = model.root;
    loop {
        let movable: Vec<usize> = model.links[cur.0]
            .child_joints
            .iter()
            .copied()
            .filter(|&j| {
                subtree_has_dof(model, model.joints[j].child) || model.joints[j].kind.is_movable()
            })
            .collect();
        match movable.as_slice() {
            [only] => cur = model.joints[*only].child,
            _ => return cur,
        }
    }
}

fn subtree_has_dof(model: &RobotModel, link: LinkId) -> bool {
    model.links[link.0].child_joints.iter().any(|&j| {
        model.joints[j].kind.is_movable() || subtree_has_dof(model, model.joints[j].child)
    })
}

/// Mass properties of a branch body: the link and everything fixed to it. Links without an
/// `<inertial>` get the mass of their collision volume at 1000 kg/m³ (water), or 1 g.
fn branch_mass(model: &RobotModel, link: LinkId) -> (f64, Vector3<f64>, Matrix3<f64>) {
    let mut parts: Vec<(f64, Vector3<f64>, Matrix3<f64>)> = Vec::new();
    let mut stack = vec![(link, Isometry3::identity())];
    while let Some((l, t)) = stack.pop() {
        let lk = &model.links[l.0];
        if let Some(i) = &lk.inertial {
            let pose = t * i.origin;
            let r = pose.rotation.to_rotation_matrix();
            parts.push((
                i.mass,
                pose.translation.vector,
                r.matrix() * i.inertia * r.matrix().transpose(),
            ));
        } else {
            for c in &lk.collisions {
                let m = c.shape.volume() * 1000.0;
                if m > 0.0 {
                    let pose = t * c.origin;
                    let r = pose.rotation.to_rotation_matrix();
                    let inr = c.shape.solid_inertia(m);
                    parts.push((
                        m,
                        pose.translation.vector,
                        r.matrix() * inr * r.matrix().transpose(),
                    ));
                }
            }
        }
        for &j in &lk.child_joints {
            if !model.joints[j].kind.is_movable() {
                stack.push((model.joints[j].child, t * model.joints[j].origin));
            }
        }
    }
    let m: f64 = parts.iter().map(|p| p.0).sum();
    if m <= 0.0 {
        return (1e-3, Vector3::zeros(), Matrix3::from_diagonal_element(1e-8));
    }
    let c = parts.iter().map(|p| p.1 * p.0).sum::<Vector3<f64>>() / m;
    let mut i = Matrix3::zeros();
    for (pm, pc, pi) in &parts {
        let d = pc - c;
        i += pi + (Matrix3::identity() * d.dot(&d) - d * d.transpose()) * *pm;
    }
    (m, c, i)
}

/// How close (rad or m) to a limit a branch joint must be for its limit constraint to be
/// enabled: 0.02 plus three steps of travel. Far from its limits a joint has no constraint,
/// which saves an `M⁻¹ Jᵀ` solve per joint and step (rapier builds limit rows even when inactive).
fn limit_margin(qd: f32, dt: f32) -> f32 {
    0.02 + 3.0 * qd.abs() * dt
}

/// The limits to give rapier for a joint at `q` predicted to reach `next` this step: the true
/// limits, except that a limit about to be crossed (and not yet violated) moves to `q` itself,
/// so the limit row engages now and the joint stops short instead of overshooting.
fn predictive_limits(q: f32, next: f32, lower: f32, upper: f32) -> (f32, f32) {
    let hi = if next > upper && q <= upper {
        q.max(lower) - 1e-6
    } else {
        upper
    };
    let lo = if next < lower && q >= lower {
        q.min(upper) + 1e-6
    } else {
        lower
    };
    (lo.min(hi), hi.max(lo))
}

/// Twist that moves `from` onto `to` in `dt`: (linear, angular), world frame.
fn drive_twist(from: &Pose, to: &Pose, dt: f32) -> (V3, V3) {
    let lin = (to.translation - from.translation) / dt;
    let dq = to.rotation * from.rotation.inverse();
    // Shortest rotation.
    let dq = if dq.w < 0.0 { -dq } else { dq };
    (lin, dq.to_scaled_axis() / dt)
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
        let dt = self.spec.physics.dt;
        let dtd = dt as f64;
        // 1. Carrier: integrate its own dynamics (what the hand does to it arrives in step 6).
        let zero = Vector3::zeros();
        self.carrier.step(dtd, &zero, &zero);
        let target = to_pose(&self.carrier.base_pose());

        // 2. Base proxy: effective inertia (refreshed every few steps: it changes with the arm's
        //    configuration, slowly) and the velocity that reaches the target.
        if self.proxy.age == 0 {
            self.refresh_proxy_inertia();
        }
        self.proxy.age = (self.proxy.age + 1) % PROXY_REFRESH_STEPS;
        let w = &mut self.world;
        let (base_mass, inertia_local) = (self.proxy.mass, self.proxy.inertia_local);
        if let Some(rb) = w.phys.bodies.get_mut(w.base) {
            let (lin, ang) = drive_twist(rb.position(), &target, dt);
            rb.set_linvel(lin, false);
            rb.set_angvel(ang, false);
            w.base_cmd = (lin, ang);
            rb.reset_forces(false);
            rb.reset_torques(false);
        }
        for &(st, h) in &w.stage_bodies {
            if let Some(rb) = w.phys.bodies.get_mut(h) {
                rb.set_next_kinematic_position(to_pose(&self.carrier.stage_pose(st)));
            }
        }
        // 3. Drivers follow the target.
        for (k, &dh) in w.drivers.iter().enumerate() {
            let cur = w
                .phys
                .bodies
                .get(dh)
                .map(|b| *b.position())
                .unwrap_or(target);
            let (lin, ang) = drive_twist(&cur, &target, dt);
            w.driver_cmd[k] = (lin, ang);
            if let Some(&lid) = w.phys.multibody_joints.rigid_body_link(dh) {
                if let Some(mb) = w.phys.multibody_joints.get_multibody_mut(lid.multibody) {
                    let mut gv = mb.generalized_velocity_mut();
                    gv[0] = lin.x;
                    gv[1] = lin.y;
                    gv[2] = lin.z;
                    gv[3] = ang.x;
                    gv[4] = ang.y;
                    gv[5] = ang.z;
                }
            }
        }
        // 4. Forces on branch bodies: torque commands and user forces.
        for &h in w.bodies.iter().chain(&w.objects).chain(&w.drivers) {
            if let Some(rb) = w.phys.bodies.get_mut(h) {
                rb.reset_forces(false);
                rb.reset_torques(false);
            }
        }
        // Branch joints: explicit PD servo or torque command, applied as equal and opposite
        // torques on the joint's two bodies (so the reaction reaches the driver and the base);
        // limit constraints only where a joint is near a limit (see `limit_margin`).
        for bd in &self.branch_dofs {
            let jh = w.joints[bd.body];
            let Some((mb, link_id)) = w.phys.multibody_joints.get_mut(jh) else {
                continue;
            };
            let Some(link) = mb.link(link_id) else {
                continue;
            };
            let c = link.joint().coords();
            let q = match bd.kind {
                JointKind::Prismatic => c[0],
                _ => c[3],
            };
            let v = mb.joint_velocity(link);
            let qd = if v.is_empty() { 0.0 } else { v[0] };
            let tau = match self.modes[bd.dof] {
                CommandMode::Position => {
                    let target = self.commands[bd.dof].clamp(bd.lower, bd.upper);
                    bd.kp * (target - q) - bd.kd * qd
                }
                CommandMode::Torque => self.commands[bd.dof],
            }
            .clamp(-bd.effort, bd.effort);
            if bd.limited {
                let m = limit_margin(qd, dt);
                let near = q < bd.lower + m || q > bd.upper - m;
                if let Some(link) = mb.link_mut(link_id) {
                    let (bit, ax) = match bd.kind {
                        JointKind::Prismatic => (JointAxesMask::LIN_X, 0),
                        _ => (JointAxesMask::ANG_X, 3),
                    };
                    let data = &mut link.joint.data;
                    data.limit_axes.set(bit, near);
                    if near {
                        // rapier's multibody limits act only once violated, so a fast joint
                        // would overshoot by up to q̇·dt. Predict: if this step would cross a
                        // limit, stop at the current position instead.
                        let next = q + qd * dt;
                        let (lo, hi) = predictive_limits(q, next, bd.lower, bd.upper);
                        data.limits[ax].min = lo;
                        data.limits[ax].max = hi;
                    }
                }
            }
            if tau == 0.0 {
                continue;
            }
            let child_h = w.bodies[bd.body];
            let parent_h = bd.parent.map_or(w.drivers[bd.branch], |p| w.bodies[p]);
            let Some(child) = w.phys.bodies.get(child_h) else {
                continue;
            };
            let axis_w = child.position().rotation * v3(&bd.axis);
            let anchor = child.position().translation;
            match bd.kind {
                JointKind::Prismatic => {
                    if let Some(c) = w.phys.bodies.get_mut(child_h) {
                        c.add_force_at_point(axis_w * tau, anchor, false);
                    }
                    if let Some(p) = w.phys.bodies.get_mut(parent_h) {
                        p.add_force_at_point(-axis_w * tau, anchor, false);
                    }
                }
                _ => {
                    if let Some(c) = w.phys.bodies.get_mut(child_h) {
                        c.add_torque(axis_w * tau, false);
                    }
                    if let Some(p) = w.phys.bodies.get_mut(parent_h) {
                        p.add_torque(-axis_w * tau, false);
                    }
                }
            }
        }
        for (link, f, p) in &self.link_forces {
            let h = match self.link_loc[link.0] {
                LinkLoc::Branch(b, _) => w.bodies[b],
                LinkLoc::Base(_) => w.base,
                _ => continue,
            };
            if let Some(rb) = w.phys.bodies.get_mut(h) {
                rb.add_force_at_point(V3::new(f.x, f.y, f.z), V3::new(p.x, p.y, p.z), false);
            }
        }

        // 5. Physics.
        w.phys.step();

        // 6. Feedback: the impulses that contacts, gravity and the branches' joints gave the
        //    base proxy and the drivers during this step, into the carrier (same step,
        //    semi-implicit; see `Carrier::apply_base_impulse`).
        let base_origin = self.carrier.base_pose().translation.vector;
        let mut p_lin = Vector3::zeros();
        let mut p_ang = Vector3::zeros();
        if let Some(rb) = w.phys.bodies.get(w.base) {
            let dv = na3(rb.linvel() - w.base_cmd.0);
            let dw = na3(rb.angvel() - w.base_cmd.1);
            let r = to_iso(rb.position()).rotation.to_rotation_matrix();
            p_lin += dv * base_mass;
            p_ang += r.matrix() * (inertia_local * (r.matrix().transpose() * dw));
        }
        let share = self.proxy.driver_share;
        for (k, &dh) in w.drivers.iter().enumerate() {
            let Some(&lid) = w.phys.multibody_joints.rigid_body_link(dh) else {
                continue;
            };
            let Some(mb) = w.phys.multibody_joints.get_multibody(lid.multibody) else {
                continue;
            };
            let gv = mb.generalized_velocity();
            let dv = na3(V3::new(gv[0], gv[1], gv[2]) - w.driver_cmd[k].0);
            let dw = na3(V3::new(gv[3], gv[4], gv[5]) - w.driver_cmd[k].1);
            let Some(rb) = w.phys.bodies.get(dh) else {
                continue;
            };
            let r = to_iso(rb.position()).rotation.to_rotation_matrix();
            let f = dv * (base_mass * share);
            let t = r.matrix() * (inertia_local * (r.matrix().transpose() * dw)) * share;
            let o = na3(rb.position().translation);
            p_lin += f;
            p_ang += t + (o - base_origin).cross(&f);
        }
        self.branch_wrench = (p_lin / dtd, p_ang / dtd);
        self.carrier.apply_base_impulse(&p_lin, &p_ang, dtd);
        self.time += dtd;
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
        let unknown = || SimError::UnknownId {
            kind: "link",
            id: link.0,
            count: self.link_loc.len(),
        };
        let iso = match self.link_loc.get(link.0).ok_or_else(unknown)? {
            LinkLoc::World(o) => *o,
            LinkLoc::Carrier(s, o) => self.carrier.stage_pose(*s) * o,
            LinkLoc::Base(o) => {
                self.world
                    .phys
                    .bodies
                    .get(self.world.base)
                    .map_or(self.carrier.base_pose(), |b| to_iso(b.position()))
                    * o
            }
            LinkLoc::Branch(b, o) => {
                let rb = self
                    .world
                    .bodies
                    .get(*b)
                    .and_then(|h| self.world.phys.bodies.get(*h))
                    .ok_or_else(unknown)?;
                to_iso(rb.position()) * o
            }
        };
        Ok(iso.cast::<f32>())
    }

    fn link_twist(&self, link: LinkId) -> Result<Twist> {
        let origin = self.link_pose(link)?.translation.vector;
        let (h, stage) = match self.link_loc.get(link.0) {
            Some(LinkLoc::Carrier(s, _)) => (None, Some(*s)),
            Some(LinkLoc::Base(_)) => (Some(self.world.base), None),
            Some(LinkLoc::Branch(b, _)) => (Some(self.world.bodies[*b]), None),
            _ => (None, None),
        };
        if let Some(s) = stage {
            let (v, w) = self
                .carrier
                .stage_twist(s, &Point3::from(origin.cast::<f64>()));
            return Ok(Twist {
                linear: v.cast(),
                angular: w.cast(),
            });
        }
        // A link fixed to the world does not move.
        Ok(match h.and_then(|h| self.world.phys.bodies.get(h)) {
            Some(rb) => body_twist_at(rb, origin),
            None => Twist::default(),
        })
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
        out.clear();
        let w = &self.world.phys;
        let dt = self.spec.physics.dt;
        for pair in w.narrow_phase.contact_pairs() {
            if !pair.has_any_active_contact() {
                continue;
            }
            let (Some(c1), Some(c2)) = (
                w.colliders.get(pair.collider1),
                w.colliders.get(pair.collider2),
            ) else {
                continue;
            };
            let classify = |u: u128| -> Option<Body> {
                let idx = (u & u64::MAX as u128) as usize;
                match u & !(u64::MAX as u128) {
                    TAG_LINK => Some(Body::Link(LinkId(idx))),
                    TAG_OBJECT => Some(Body::Object(ObjectId(idx))),
                    TAG_TABLE => Some(Body::Table),
                    _ => None,
                }
            };
            let (Some(b1), Some(b2)) = (classify(c1.user_data), classify(c2.user_data)) else {
                continue;
            };
            let (link, other, flip) = match (b1, b2) {
                (Body::Link(l), o) => (l, o, false),
                (o, Body::Link(l)) => (l, o, true),
                _ => continue,
            };
            let mut impulse = 0.0f32;
            let mut point = V3::ZERO;
            let mut normal = V3::ZERO;
            let mut depth = 0.0f32;
            let pos1 = c1.position();
            for m in pair.solver_manifolds() {
                for pt in &m.points {
                    let imp = pt.data.impulse.max(0.0);
                    impulse += imp;
                    point += pos1.transform_point(pt.local_p1) * imp.max(1e-12);
                    depth = depth.max(-pt.dist);
                }
                normal += m.data.normal
                    * m.points
                        .iter()
                        .map(|p| p.data.impulse)
                        .sum::<f32>()
                        .max(1e-12);
            }
            let wsum: f32 = pair
                .solver_manifolds()
                .iter()
                .flat_map(|m| m.points.iter())
                .map(|pt| pt.data.impulse.max(0.0).max(1e-12))
                .sum();
            if wsum <= 0.0 {
                continue;
            }
            let point = point / wsum;
            let mut n = normal.normalize_or_zero();
            if flip {
                n = -n;
            }
            out.push(Contact {
                link,
                other,
                normal_force: impulse / dt,
                point: Point3::new(point.x, point.y, point.z),
                normal: Vector3::new(n.x, n.y, n.z),
                penetration: depth.max(0.0),
            });
        }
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

fn body_twist_at(rb: &RigidBody, origin: Vector3<f32>) -> Twist {
    let com = rb.center_of_mass();
    let w = rb.angvel();
    let v = rb.linvel() + w.cross(V3::new(origin.x, origin.y, origin.z) - com);
    Twist {
        linear: Vector3::new(v.x, v.y, v.z),
        angular: Vector3::new(w.x, w.y, w.z),
    }
}
