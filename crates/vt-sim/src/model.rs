//! The backend-neutral robot model: links, joints, inertials, collision shapes and named frames,
//! as read from a URDF (see [`crate::urdf`]). Nothing here knows which robot it describes.
//!
//! Conventions: SI units (m, kg, rad, N, N·m); every pose is "child in parent" (`parent_T_child`),
//! as URDF's `<origin>`; a joint's axis is expressed in the joint (= child link) frame.

use crate::mesh::MeshIndex;
use nalgebra::{Isometry3, Matrix3, Point3, Unit, Vector3};
use std::path::PathBuf;

/// Index of a link in [`RobotModel::links`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct LinkId(pub usize);

/// Index of a *movable* joint (a degree of freedom) in [`RobotModel::dofs`]; fixed joints
/// have no `JointId`. Joint commands, positions and velocities are slices in this order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct JointId(pub usize);

/// The kind of a joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis, with limits (rad).
    Revolute,
    /// Rotation about the axis without limits.
    Continuous,
    /// Translation along the axis, with limits (m).
    Prismatic,
    /// No motion: the child is rigidly attached (used for named frames such as fingertips).
    Fixed,
}

impl JointKind {
    /// Whether the joint has a degree of freedom.
    pub fn is_movable(self) -> bool {
        !matches!(self, JointKind::Fixed)
    }
}

/// Mass properties of a link.
#[derive(Debug, Clone, PartialEq)]
pub struct Inertial {
    /// Mass in kg (> 0).
    pub mass: f64,
    /// Centre of mass and principal-axes frame in the link frame.
    pub origin: Isometry3<f64>,
    /// Inertia tensor about the centre of mass, in the `origin` frame (kg·m²).
    pub inertia: Matrix3<f64>,
}

/// A collision primitive, in its own frame (see [`Collision::origin`]).
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Axis-aligned box with full side lengths (m), as URDF's `size`.
    Box {
        /// Full extents along x, y, z (m).
        size: Vector3<f64>,
    },
    /// Sphere.
    Sphere {
        /// Radius (m).
        radius: f64,
    },
    /// Cylinder along the local z axis, as in URDF.
    Cylinder {
        /// Radius (m).
        radius: f64,
        /// Full length along z (m).
        length: f64,
    },
    /// Capsule along the local z axis: a cylinder of `length` capped by two hemispheres.
    Capsule {
        /// Radius (m).
        radius: f64,
        /// Length of the cylindrical part along z (m), excluding the caps.
        length: f64,
    },
    /// A triangle mesh loaded from OBJ or STL; backends use its convex hull or a convex
    /// decomposition. Build one with [`Shape::mesh`] (or load it, [`crate::ObjectSpec`],
    /// [`crate::load_urdf`]).
    Mesh {
        /// Resolved path of the mesh file.
        path: PathBuf,
        /// Scale applied to the file's coordinates (per axis), as URDF's `<mesh scale>`.
        scale: Vector3<f64>,
        /// Vertices (m): the file's coordinates times `scale`.
        vertices: Vec<Point3<f64>>,
        /// Triangles (indices into `vertices`).
        triangles: Vec<[u32; 3]>,
        /// Point queries (signed distance, inside) through a BVH; see [`MeshIndex`].
        index: MeshIndex,
    },
}

impl Shape {
    /// A mesh shape from vertices (m, shape frame; scale 1) and triangles, with its
    /// [`MeshIndex`]; `path` names it (the file it came from). Errors when it has no triangles,
    /// a vertex is not finite or an index is out of range.
    pub fn mesh(
        path: PathBuf,
        vertices: Vec<Point3<f64>>,
        triangles: Vec<[u32; 3]>,
    ) -> crate::Result<Shape> {
        crate::mesh::mesh_shape(path.clone(), Vector3::repeat(1.0), vertices, triangles).map_err(
            |message| crate::SimError::BadMesh {
                path: path.clone(),
                element: "Shape::mesh".into(),
                mesh: path,
                message,
            },
        )
    }

    /// Volume in m³ (meshes: volume of the closed triangle mesh, by the divergence theorem).
    pub fn volume(&self) -> f64 {
        use std::f64::consts::PI;
        match self {
            Shape::Box { size } => size.x * size.y * size.z,
            Shape::Sphere { radius } => 4.0 / 3.0 * PI * radius.powi(3),
            Shape::Cylinder { radius, length } => PI * radius * radius * length,
            Shape::Capsule { radius, length } => {
                PI * radius * radius * length + 4.0 / 3.0 * PI * radius.powi(3)
            }
            Shape::Mesh {
                vertices,
                triangles,
                ..
            } => triangles
                .iter()
                .map(|t| {
                    let [a, b, c] = t.map(|i| vertices[i as usize].coords);
                    a.dot(&b.cross(&c)) / 6.0
                })
                .sum::<f64>()
                .abs(),
        }
    }

    /// Centre of the shape's volume in its frame (m): the origin for primitives, the volume
    /// centroid for a mesh (a mesh's frame is wherever its author put it).
    pub fn centroid(&self) -> Point3<f64> {
        match self {
            Shape::Mesh { index, .. } => index.centroid(),
            _ => Point3::origin(),
        }
    }

    /// Inertia tensor (kg·m²) about [`Shape::centroid`] for a uniform solid of `mass` kg, in the
    /// shape frame. Meshes: exact for a closed, consistently oriented mesh (parry's mass
    /// properties), else the inertia of the bounding box.
    pub fn solid_inertia(&self, mass: f64) -> Matrix3<f64> {
        match self {
            Shape::Box { size } => box_inertia(mass, size),
            Shape::Sphere { radius } => {
                Matrix3::from_diagonal_element(0.4 * mass * radius * radius)
            }
            Shape::Cylinder { radius, length } => {
                let ixx = mass * (3.0 * radius * radius + length * length) / 12.0;
                Matrix3::from_diagonal(&Vector3::new(ixx, ixx, 0.5 * mass * radius * radius))
            }
            Shape::Capsule { radius, length } => capsule_inertia(mass, *radius, *length),
            Shape::Mesh { index, .. } => index.solid_inertia(mass),
        }
    }
}

pub(crate) fn box_inertia(mass: f64, size: &Vector3<f64>) -> Matrix3<f64> {
    let (x2, y2, z2) = (size.x * size.x, size.y * size.y, size.z * size.z);
    Matrix3::from_diagonal(&Vector3::new(
        mass * (y2 + z2) / 12.0,
        mass * (x2 + z2) / 12.0,
        mass * (x2 + y2) / 12.0,
    ))
}

/// Solid capsule inertia about its centre (cylinder + two hemispherical caps, parallel-axis
/// theorem for the caps), axis z.
fn capsule_inertia(mass: f64, r: f64, len: f64) -> Matrix3<f64> {
    use std::f64::consts::PI;
    let v_cyl = PI * r * r * len;
    let v_sph = 4.0 / 3.0 * PI * r.powi(3);
    let rho = mass / (v_cyl + v_sph);
    let (mc, ms) = (rho * v_cyl, rho * v_sph);
    let izz = 0.5 * mc * r * r + 0.4 * ms * r * r;
    let h = 0.5 * len;
    // Each hemisphere: I about its own centroid ~ 0.4*m r² - m(3r/8)²; shift by (h + 3r/8).
    let ixx_caps = ms * (0.4 * r * r + h * h + 0.75 * h * r);
    let ixx = mc * (3.0 * r * r + len * len) / 12.0 + ixx_caps;
    Matrix3::from_diagonal(&Vector3::new(ixx, ixx, izz))
}

/// Axis-aligned bounds of a point set (zero box for an empty set).
pub(crate) fn bounds(vertices: &[Point3<f64>]) -> (Vector3<f64>, Vector3<f64>) {
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for v in vertices {
        lo = lo.inf(&v.coords);
        hi = hi.sup(&v.coords);
    }
    if vertices.is_empty() {
        (Vector3::zeros(), Vector3::zeros())
    } else {
        (lo, hi)
    }
}

/// A collision element of a link.
#[derive(Debug, Clone, PartialEq)]
pub struct Collision {
    /// Optional name (URDF `<collision name=..>`).
    pub name: Option<String>,
    /// Pose of the shape in the link frame.
    pub origin: Isometry3<f64>,
    /// The primitive.
    pub shape: Shape,
}

/// A rigid link.
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    /// Unique name.
    pub name: String,
    /// Mass properties; `None` for a massless link (no `<inertial>`, or mass 0): a frame such as
    /// a fingertip site, or a static root.
    pub inertial: Option<Inertial>,
    /// Collision elements.
    pub collisions: Vec<Collision>,
    /// Coulomb friction of the link's surfaces from PyBullet's URDF extension
    /// `<contact><lateral_friction value=".."/></contact>` (`None` when absent). Used when a
    /// URDF describes an object; robots take their friction from the scene.
    pub contact_friction: Option<f64>,
    /// Index into [`RobotModel::joints`] of the joint whose child this link is (`None` for the root).
    pub parent_joint: Option<usize>,
    /// Indices into [`RobotModel::joints`] of the joints whose parent this link is.
    pub child_joints: Vec<usize>,
}

/// Joint limits. For continuous joints `lower`/`upper` are ±∞.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Lower position limit (rad or m).
    pub lower: f64,
    /// Upper position limit (rad or m).
    pub upper: f64,
    /// Maximal actuator effort (N·m or N); `f64::INFINITY` if unlimited.
    pub effort: f64,
    /// Maximal speed (rad/s or m/s); `f64::INFINITY` if unlimited.
    pub velocity: f64,
}

/// Position-servo gains and rotor inertia of a joint, from the `<servo>` extension element
/// (see [`crate::urdf`]); defaults when absent: [`Servo::DEFAULT`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Servo {
    /// Proportional gain (N·m/rad or N/m).
    pub kp: f64,
    /// Derivative gain (N·m·s/rad or N·s/m), in addition to the joint's passive damping.
    pub kd: f64,
    /// Armature: reflected rotor inertia added to the joint (kg·m² or kg), like MuJoCo's
    /// `armature`. It keeps light links (10 g finger segments) well conditioned.
    pub armature: f64,
}

impl Servo {
    /// Gains used when a joint has no `<servo>` element: kp 10, kd 1, armature 0.
    pub const DEFAULT: Servo = Servo {
        kp: 10.0,
        kd: 1.0,
        armature: 0.0,
    };
}

/// A joint between two links.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// Unique name.
    pub name: String,
    /// Kind.
    pub kind: JointKind,
    /// Parent link.
    pub parent: LinkId,
    /// Child link.
    pub child: LinkId,
    /// Pose of the joint (= child) frame in the parent link frame at zero position.
    pub origin: Isometry3<f64>,
    /// Unit axis in the joint frame (ignored for fixed joints).
    pub axis: Unit<Vector3<f64>>,
    /// Limits (`None` for fixed joints).
    pub limits: Option<Limits>,
    /// Passive viscous damping (N·m·s/rad or N·s/m), URDF `<dynamics damping>`.
    pub damping: f64,
    /// Dry friction (N·m or N), URDF `<dynamics friction>`.
    pub friction: f64,
    /// Servo gains and armature.
    pub servo: Servo,
    /// Index in [`RobotModel::dofs`] if movable.
    pub dof: Option<JointId>,
}

/// A named frame: a link's pose offset, used for sites such as fingertips or a grasp point.
/// Every link is a frame; links reached from their parent by a fixed joint and carrying neither
/// mass nor collision are *only* frames (they add no body to a simulation).
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// The frame's name (the URDF link name).
    pub name: String,
    /// The nearest ancestor link (or the link itself) that carries a body in simulation:
    /// the first link up the tree reached by a movable joint, or the root.
    pub body: LinkId,
    /// The frame's pose in `body`'s frame.
    pub offset: Isometry3<f64>,
}

/// A robot read from a URDF: a tree of links joined by joints.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotModel {
    /// The robot's name (`<robot name>`).
    pub name: String,
    /// The file it came from (or `<string>`).
    pub source: PathBuf,
    /// Links in file order.
    pub links: Vec<Link>,
    /// Joints in file order (fixed joints included).
    pub joints: Vec<Joint>,
    /// Movable joints in file order: `dofs[JointId.0]` is an index into `joints`.
    pub dofs: Vec<usize>,
    /// The root link (no parent joint). It is fixed to the world (a fixed base).
    pub root: LinkId,
    /// What the loader accepted but the author may not have meant, one line each naming the
    /// file, the element and its line (a joint that moves no mass, a joint whose range
    /// defaulted to empty). Callers print them; see [`crate::load_urdf`].
    pub warnings: Vec<String>,
}

impl RobotModel {
    /// Number of movable joints (degrees of freedom).
    pub fn num_dofs(&self) -> usize {
        self.dofs.len()
    }

    /// The movable joint with this id.
    pub fn dof(&self, id: JointId) -> &Joint {
        &self.joints[self.dofs[id.0]]
    }

    /// Names of the movable joints, in command order.
    pub fn dof_names(&self) -> Vec<&str> {
        self.dofs
            .iter()
            .map(|&j| self.joints[j].name.as_str())
            .collect()
    }

    /// Finds a link by name.
    pub fn link_id(&self, name: &str) -> crate::Result<LinkId> {
        self.links
            .iter()
            .position(|l| l.name == name)
            .map(LinkId)
            .ok_or_else(|| crate::SimError::UnknownName {
                kind: "link",
                name: name.to_owned(),
            })
    }

    /// Finds a movable joint by name.
    pub fn joint_id(&self, name: &str) -> crate::Result<JointId> {
        self.dofs
            .iter()
            .position(|&j| self.joints[j].name == name)
            .map(JointId)
            .ok_or_else(|| crate::SimError::UnknownName {
                kind: "joint",
                name: name.to_owned(),
            })
    }

    /// The link with this id.
    pub fn link(&self, id: LinkId) -> &Link {
        &self.links[id.0]
    }

    /// Whether a link only serves as a frame: attached by a fixed joint, massless, no collision.
    pub fn is_pure_frame(&self, id: LinkId) -> bool {
        let link = &self.links[id.0];
        let fixed = link
            .parent_joint
            .is_some_and(|j| self.joints[j].kind == JointKind::Fixed);
        fixed && link.inertial.is_none() && link.collisions.is_empty()
    }

    /// The frame of a link: the nearest ancestor reached by a movable joint (or the root) and the
    /// pose of the link in it. Fixed joints are folded, so `body` is what a backend simulates.
    pub fn frame(&self, id: LinkId) -> Frame {
        let mut offset = Isometry3::identity();
        let mut cur = id;
        while let Some(j) = self.links[cur.0].parent_joint {
            let joint = &self.joints[j];
            if joint.kind.is_movable() {
                break;
            }
            offset = joint.origin * offset;
            cur = joint.parent;
        }
        Frame {
            name: self.links[id.0].name.clone(),
            body: cur,
            offset,
        }
    }

    /// Finds a frame (any link, pure frame or not) by name.
    pub fn frame_by_name(&self, name: &str) -> crate::Result<Frame> {
        self.link_id(name)
            .map(|id| self.frame(id))
            .map_err(|_| crate::SimError::UnknownName {
                kind: "frame",
                name: name.to_owned(),
            })
    }

    /// Links in depth-first order from the root (parents before children).
    pub fn links_topological(&self) -> Vec<LinkId> {
        let mut order = Vec::with_capacity(self.links.len());
        let mut stack = vec![self.root];
        while let Some(l) = stack.pop() {
            order.push(l);
            for &j in self.links[l.0].child_joints.iter().rev() {
                stack.push(self.joints[j].child);
            }
        }
        order
    }

    /// Lower and upper limits of every DoF (rad or m), ±∞ for continuous joints.
    pub fn dof_limits(&self) -> Vec<(f64, f64)> {
        self.dofs
            .iter()
            .map(|&j| {
                self.joints[j]
                    .limits
                    .map_or((f64::NEG_INFINITY, f64::INFINITY), |l| (l.lower, l.upper))
            })
            .collect()
    }

    /// Forward kinematics at joint positions `q` (one per DoF): world pose of every link,
    /// indexed like [`RobotModel::links`]. The root is at the identity.
    pub fn forward_kinematics(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        let mut poses = vec![Isometry3::identity(); self.links.len()];
        for l in self.links_topological() {
            if let Some(j) = self.links[l.0].parent_joint {
                let joint = &self.joints[j];
                let qj = joint
                    .dof
                    .map_or(0.0, |d| q.get(d.0).copied().unwrap_or(0.0));
                poses[l.0] = poses[joint.parent.0] * joint.origin * joint_motion(joint, qj);
            }
        }
        poses
    }
}

/// The motion a joint at position `q` adds after its origin.
pub fn joint_motion(joint: &Joint, q: f64) -> Isometry3<f64> {
    match joint.kind {
        JointKind::Revolute | JointKind::Continuous => Isometry3::from_parts(
            Default::default(),
            nalgebra::UnitQuaternion::from_axis_angle(&joint.axis, q),
        ),
        JointKind::Prismatic => {
            Isometry3::translation(joint.axis.x * q, joint.axis.y * q, joint.axis.z * q)
        }
        JointKind::Fixed => Isometry3::identity(),
    }
}
