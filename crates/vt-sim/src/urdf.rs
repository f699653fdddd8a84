//! Loading a [`RobotModel`] from URDF.
//!
//! `urdf-rs` does the parsing. Its errors do not say *where* a problem is ("invalid float
//! literal"), so a lint pass over the XML (roxmltree) runs first and reports the element and
//! line of every malformed number, missing attribute or unknown joint type; after the parse, the
//! model is validated as a whole (links exist, the joints form a tree, limits are ordered, masses
//! are positive, nothing is NaN, mesh files exist).
//!
//! ## Extension: `<servo>`
//! URDF has no place for actuator gains, so a joint may carry one extra child element, ignored
//! by other URDF tools:
//! ```xml
//! <joint name="FFJ3" type="revolute"> ... <servo kp="1.0" kd="0.0" armature="0.001"/> </joint>
//! ```
//! `kp` (N·m/rad or N/m), `kd` (N·m·s/rad or N·s/m), `armature` (kg·m² or kg); each optional,
//! defaults in [`Servo::DEFAULT`].
//!
//! Mesh filenames are resolved relative to the URDF's directory (`package://pkg/` and
//! `file://` prefixes are stripped).

use crate::mesh::load_mesh;
use crate::model::*;
use crate::{Result, SimError};
use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Loads and validates a URDF file.
pub fn load_urdf(path: impl AsRef<Path>) -> Result<RobotModel> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
        path: path.to_owned(),
        source,
    })?;
    parse_urdf(&text, path)
}

/// Parses and validates URDF text. `source` names the file in errors and is the base for
/// relative mesh paths.
pub fn parse_urdf(xml: &str, source: &Path) -> Result<RobotModel> {
    let lint = lint(xml, source)?;
    // urdf-rs is third-party code fed user input: contain any panic as an error.
    let parsed = std::panic::catch_unwind(|| urdf_rs::read_from_string(xml));
    let robot = match parsed {
        Ok(Ok(r)) => r,
        Ok(Err(e)) => {
            return Err(SimError::Urdf {
                path: source.to_owned(),
                element: "<robot>".into(),
                message: e.to_string(),
            })
        }
        Err(_) => {
            return Err(SimError::Urdf {
                path: source.to_owned(),
                element: "<robot>".into(),
                message: "the URDF parser failed on this file".into(),
            })
        }
    };
    build(robot, lint, source)
}

/// What the lint pass learns that urdf-rs does not keep.
struct Lint {
    /// Links that have an `<inertial>` element.
    has_inertial: std::collections::HashSet<String>,
    /// `<servo>` gains per joint.
    servos: HashMap<String, Servo>,
    /// Loaded meshes per (link, collision index).
    meshes: HashMap<(String, usize), Shape>,
}

/// Attributes that must be numbers, with how many values each holds.
fn numeric_arity(element: &str, attribute: &str) -> Option<usize> {
    Some(match (element, attribute) {
        ("origin", "xyz" | "rpy") | ("axis", "xyz") | ("box", "size") | ("mesh", "scale") => 3,
        ("mass", "value")
        | ("inertia", "ixx" | "ixy" | "ixz" | "iyy" | "iyz" | "izz")
        | ("limit", "lower" | "upper" | "effort" | "velocity")
        | ("dynamics", "damping" | "friction")
        | ("sphere" | "cylinder" | "capsule", "radius")
        | ("cylinder" | "capsule", "length")
        | ("servo", "kp" | "kd" | "armature") => 1,
        _ => return None,
    })
}

fn describe(node: roxmltree::Node, doc: &roxmltree::Document) -> String {
    let pos = doc.text_pos_at(node.range().start);
    // Walk up to the nearest named <link>/<joint> for context.
    let mut owner = None;
    for a in node.ancestors() {
        if matches!(a.tag_name().name(), "link" | "joint") {
            owner = Some(format!(
                "{} `{}`",
                a.tag_name().name(),
                a.attribute("name").unwrap_or("?")
            ));
            break;
        }
    }
    let tag = node.tag_name().name();
    match owner {
        Some(o) if !matches!(tag, "link" | "joint") => format!("{o} <{tag}> (line {})", pos.row),
        Some(o) => format!("{o} (line {})", pos.row),
        None => format!("<{tag}> (line {})", pos.row),
    }
}

fn parse_numbers(s: &str) -> Option<Vec<f64>> {
    s.split_whitespace()
        .map(|t| t.parse::<f64>().ok())
        .collect()
}

fn lint(xml: &str, source: &Path) -> Result<Lint> {
    let doc = roxmltree::Document::parse(xml).map_err(|e| SimError::Xml {
        path: source.to_owned(),
        message: e.to_string(),
    })?;
    let path = source.to_owned();
    let err = |node: roxmltree::Node, message: String| SimError::Urdf {
        path: path.clone(),
        element: describe(node, &doc),
        message,
    };
    let root = doc.root_element();
    if root.tag_name().name() != "robot" {
        return Err(err(root, "the root element must be <robot>".into()));
    }
    let mut lint = Lint {
        has_inertial: Default::default(),
        servos: HashMap::new(),
        meshes: HashMap::new(),
    };
    for node in root.descendants().filter(|n| n.is_element()) {
        let tag = node.tag_name().name();
        for attr in node.attributes() {
            if let Some(n) = numeric_arity(tag, attr.name()) {
                let values = parse_numbers(attr.value()).ok_or_else(|| {
                    err(
                        node,
                        format!("`{}` = {:?} is not a number", attr.name(), attr.value()),
                    )
                })?;
                if values.len() != n {
                    return Err(err(
                        node,
                        format!(
                            "`{}` = {:?} must hold {n} number(s)",
                            attr.name(),
                            attr.value()
                        ),
                    ));
                }
                if let Some(v) = values.iter().find(|v| !v.is_finite()) {
                    return Err(SimError::NotFinite {
                        path: path.clone(),
                        element: describe(node, &doc),
                        attribute: attr.name().to_owned(),
                        value: *v,
                    });
                }
            }
        }
        let require = |name: &str| {
            node.attribute(name)
                .ok_or_else(|| err(node, format!("missing attribute `{name}`")))
        };
        match tag {
            "link" if node.parent() == Some(root) => {
                let name = require("name")?;
                if let Some(inertial) = node.children().find(|c| c.has_tag_name("inertial")) {
                    for req in ["mass", "inertia"] {
                        if !inertial.children().any(|c| c.has_tag_name(req)) {
                            return Err(err(inertial, format!("missing <{req}>")));
                        }
                    }
                    lint.has_inertial.insert(name.to_owned());
                }
                for (i, col) in node
                    .children()
                    .filter(|c| c.has_tag_name("collision"))
                    .enumerate()
                {
                    let geom = col
                        .children()
                        .find(|c| c.has_tag_name("geometry"))
                        .ok_or_else(|| err(col, "missing <geometry>".into()))?;
                    let shape = geom
                        .children()
                        .find(|c| c.is_element())
                        .ok_or_else(|| err(geom, "empty <geometry>".into()))?;
                    let need: &[&str] = match shape.tag_name().name() {
                        "box" => &["size"],
                        "sphere" => &["radius"],
                        "cylinder" | "capsule" => &["radius", "length"],
                        "mesh" => &["filename"],
                        other => {
                            return Err(err(shape, format!("unknown geometry <{other}>")));
                        }
                    };
                    for a in need {
                        if shape.attribute(*a).is_none() {
                            return Err(err(shape, format!("missing attribute `{a}`")));
                        }
                    }
                    if shape.has_tag_name("mesh") {
                        let file = shape.attribute("filename").unwrap_or_default();
                        let scale = shape
                            .attribute("scale")
                            .and_then(parse_numbers)
                            .map_or(Vector3::repeat(1.0), |v| Vector3::new(v[0], v[1], v[2]));
                        let mesh_path = resolve_mesh(source, file);
                        let m =
                            load_mesh(&mesh_path, scale).map_err(|message| SimError::BadMesh {
                                path: path.clone(),
                                element: describe(shape, &doc),
                                mesh: mesh_path.clone(),
                                message,
                            })?;
                        lint.meshes.insert((name.to_owned(), i), m);
                    }
                    for dim in ["radius", "length"] {
                        if let Some(v) = shape
                            .attribute(dim)
                            .and_then(|s| s.trim().parse::<f64>().ok())
                        {
                            if v <= 0.0 {
                                return Err(err(shape, format!("`{dim}` = {v} must be positive")));
                            }
                        }
                    }
                    if let Some(v) = shape.attribute("size").and_then(parse_numbers) {
                        if v.iter().any(|x| *x <= 0.0) {
                            return Err(err(shape, format!("`size` = {v:?} must be positive")));
                        }
                    }
                }
            }
            "joint" if node.parent() == Some(root) => {
                let name = require("name")?;
                let ty = require("type")?;
                match ty {
                    "revolute" | "continuous" | "prismatic" | "fixed" => {}
                    "floating" | "planar" | "spherical" => {
                        return Err(err(node, format!("joint type `{ty}` is not supported")))
                    }
                    other => return Err(err(node, format!("unknown joint type `{other}`"))),
                }
                for role in ["parent", "child"] {
                    let el = node
                        .children()
                        .find(|c| c.has_tag_name(role))
                        .ok_or_else(|| err(node, format!("missing <{role}>")))?;
                    if el.attribute("link").is_none() {
                        return Err(err(el, "missing attribute `link`".into()));
                    }
                }
                if matches!(ty, "revolute" | "prismatic") {
                    let limit = node
                        .children()
                        .find(|c| c.has_tag_name("limit"))
                        .ok_or_else(|| err(node, format!("a {ty} joint needs <limit>")))?;
                    for a in ["lower", "upper"] {
                        if limit.attribute(a).is_none() {
                            return Err(err(limit, format!("missing attribute `{a}`")));
                        }
                    }
                }
                if let Some(axis) = node.children().find(|c| c.has_tag_name("axis")) {
                    if let Some(v) = axis.attribute("xyz").and_then(parse_numbers) {
                        if v.iter().map(|x| x * x).sum::<f64>() < 1e-12 {
                            return Err(err(axis, "the axis has zero length".into()));
                        }
                    }
                }
                if let Some(s) = node.children().find(|c| c.has_tag_name("servo")) {
                    let get = |a: &str, d: f64| {
                        s.attribute(a)
                            .and_then(|v| v.trim().parse::<f64>().ok())
                            .unwrap_or(d)
                    };
                    let servo = Servo {
                        kp: get("kp", Servo::DEFAULT.kp),
                        kd: get("kd", Servo::DEFAULT.kd),
                        armature: get("armature", Servo::DEFAULT.armature),
                    };
                    if servo.kp < 0.0 || servo.kd < 0.0 || servo.armature < 0.0 {
                        return Err(err(s, format!("gains must be non-negative: {servo:?}")));
                    }
                    lint.servos.insert(name.to_owned(), servo);
                }
            }
            _ => {}
        }
    }
    Ok(lint)
}

fn resolve_mesh(source: &Path, filename: &str) -> PathBuf {
    let base = source.parent().unwrap_or(Path::new("."));
    let stripped = if let Some(rest) = filename.strip_prefix("package://") {
        // package://<pkg>/<path>: without a ROS package index, look beside the URDF.
        rest.split_once('/').map_or(rest, |(_, p)| p)
    } else {
        filename.strip_prefix("file://").unwrap_or(filename)
    };
    let p = Path::new(stripped);
    if p.is_absolute() {
        p.to_owned()
    } else {
        base.join(p)
    }
}

fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = p.xyz.0;
    let [r, pi, yaw] = p.rpy.0;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, pi, yaw),
    )
}

fn build(robot: urdf_rs::Robot, mut lint: Lint, source: &Path) -> Result<RobotModel> {
    let path = source.to_owned();
    let mut index: HashMap<String, usize> = HashMap::new();
    let mut links = Vec::with_capacity(robot.links.len());
    for (li, l) in robot.links.iter().enumerate() {
        if index.insert(l.name.clone(), li).is_some() {
            return Err(SimError::NotATree {
                path,
                link: l.name.clone(),
                message: "two links have this name".into(),
            });
        }
        let inertial = if lint.has_inertial.contains(&l.name) {
            let m = l.inertial.mass.value;
            if !(m > 0.0 && m.is_finite()) {
                return Err(SimError::BadMass {
                    path,
                    link: l.name.clone(),
                    mass: m,
                });
            }
            let i = &l.inertial.inertia;
            let inertia = Matrix3::new(
                i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
            );
            Some(Inertial {
                mass: m,
                origin: pose(&l.inertial.origin),
                inertia,
            })
        } else {
            None
        };
        let mut collisions = Vec::with_capacity(l.collision.len());
        for (ci, c) in l.collision.iter().enumerate() {
            let shape = match &c.geometry {
                urdf_rs::Geometry::Box { size } => Shape::Box {
                    size: Vector3::from(size.0),
                },
                urdf_rs::Geometry::Sphere { radius } => Shape::Sphere { radius: *radius },
                urdf_rs::Geometry::Cylinder { radius, length } => Shape::Cylinder {
                    radius: *radius,
                    length: *length,
                },
                urdf_rs::Geometry::Capsule { radius, length } => Shape::Capsule {
                    radius: *radius,
                    length: *length,
                },
                urdf_rs::Geometry::Mesh { .. } => lint
                    .meshes
                    .remove(&(l.name.clone(), ci))
                    .ok_or_else(|| SimError::Urdf {
                        path: path.clone(),
                        element: format!("link `{}` <collision> <mesh>", l.name),
                        message: "mesh could not be loaded".into(),
                    })?,
            };
            collisions.push(Collision {
                name: c.name.clone(),
                origin: pose(&c.origin),
                shape,
            });
        }
        links.push(Link {
            name: l.name.clone(),
            inertial,
            collisions,
            parent_joint: None,
            child_joints: Vec::new(),
        });
    }
    if links.is_empty() {
        return Err(SimError::Urdf {
            path,
            element: "<robot>".into(),
            message: "the robot has no links".into(),
        });
    }

    let mut joints = Vec::with_capacity(robot.joints.len());
    let mut dofs = Vec::new();
    let mut joint_names = std::collections::HashSet::new();
    for j in &robot.joints {
        if !joint_names.insert(j.name.clone()) {
            return Err(SimError::Urdf {
                path,
                element: format!("joint `{}`", j.name),
                message: "two joints have this name".into(),
            });
        }
        let lookup = |role: &'static str, name: &str| {
            index
                .get(name)
                .copied()
                .ok_or_else(|| SimError::MissingLink {
                    path: path.clone(),
                    joint: j.name.clone(),
                    role,
                    link: name.to_owned(),
                })
        };
        let parent = lookup("parent", &j.parent.link)?;
        let child = lookup("child", &j.child.link)?;
        let kind = match j.joint_type {
            urdf_rs::JointType::Revolute => JointKind::Revolute,
            urdf_rs::JointType::Continuous => JointKind::Continuous,
            urdf_rs::JointType::Prismatic => JointKind::Prismatic,
            urdf_rs::JointType::Fixed => JointKind::Fixed,
            _ => {
                return Err(SimError::Urdf {
                    path,
                    element: format!("joint `{}`", j.name),
                    message: format!("joint type {:?} is not supported", j.joint_type),
                })
            }
        };
        let axis =
            Unit::try_new(Vector3::from(j.axis.xyz.0), 1e-9).ok_or_else(|| SimError::Urdf {
                path: path.clone(),
                element: format!("joint `{}` <axis>", j.name),
                message: "the axis has zero length".into(),
            })?;
        let unbounded = |v: f64| if v > 0.0 { v } else { f64::INFINITY };
        let limits = match kind {
            JointKind::Fixed => None,
            JointKind::Continuous => Some(Limits {
                lower: f64::NEG_INFINITY,
                upper: f64::INFINITY,
                effort: unbounded(j.limit.effort),
                velocity: unbounded(j.limit.velocity),
            }),
            _ => {
                let (lower, upper) = (j.limit.lower, j.limit.upper);
                if lower > upper {
                    return Err(SimError::BadLimits {
                        path,
                        joint: j.name.clone(),
                        lower,
                        upper,
                    });
                }
                Some(Limits {
                    lower,
                    upper,
                    effort: unbounded(j.limit.effort),
                    velocity: unbounded(j.limit.velocity),
                })
            }
        };
        let dof = kind.is_movable().then(|| {
            dofs.push(joints.len());
            JointId(dofs.len() - 1)
        });
        let (damping, friction) = j
            .dynamics
            .as_ref()
            .map_or((0.0, 0.0), |d| (d.damping, d.friction));
        if damping < 0.0 || friction < 0.0 {
            return Err(SimError::Urdf {
                path,
                element: format!("joint `{}` <dynamics>", j.name),
                message: format!("damping {damping} and friction {friction} must be non-negative"),
            });
        }
        joints.push(Joint {
            name: j.name.clone(),
            kind,
            parent: LinkId(parent),
            child: LinkId(child),
            origin: pose(&j.origin),
            axis,
            limits,
            damping,
            friction,
            servo: lint.servos.get(&j.name).copied().unwrap_or(Servo::DEFAULT),
            dof,
        });
    }

    // Tree structure: every link at most one parent, exactly one root, no cycles.
    for (ji, j) in joints.iter().enumerate() {
        let child = &mut links[j.child.0];
        if let Some(prev) = child.parent_joint {
            return Err(SimError::NotATree {
                path,
                link: child.name.clone(),
                message: format!(
                    "has two parent joints (`{}` and `{}`)",
                    joints[prev].name, j.name
                ),
            });
        }
        child.parent_joint = Some(ji);
        links[j.parent.0].child_joints.push(ji);
    }
    let roots: Vec<usize> = (0..links.len())
        .filter(|&i| links[i].parent_joint.is_none())
        .collect();
    let root = match roots.as_slice() {
        [r] => *r,
        [] => {
            return Err(SimError::NotATree {
                path,
                link: links[0].name.clone(),
                message: "the joints form a cycle (no link is without a parent)".into(),
            })
        }
        [a, b, ..] => {
            return Err(SimError::NotATree {
                path,
                link: links[*b].name.clone(),
                message: format!(
                    "is not connected to the root `{}` (several links have no parent)",
                    links[*a].name
                ),
            })
        }
    };
    // With one root and one parent per link, a cycle shows up as unreachable links.
    let model = RobotModel {
        name: robot.name,
        source: source.to_owned(),
        links,
        joints,
        dofs,
        root: LinkId(root),
    };
    let reached = model.links_topological();
    if reached.len() != model.links.len() {
        let mut seen = vec![false; model.links.len()];
        for l in &reached {
            seen[l.0] = true;
        }
        let bad = seen.iter().position(|s| !s).unwrap_or(0);
        return Err(SimError::NotATree {
            path,
            link: model.links[bad].name.clone(),
            message: "lies on a cycle of joints".into(),
        });
    }
    validate_finite(&model)?;
    Ok(model)
}

/// Belt and braces: the lint pass rejects non-finite attributes, but inertias combine several.
fn validate_finite(model: &RobotModel) -> Result<()> {
    for l in &model.links {
        if let Some(i) = &l.inertial {
            if let Some(v) = i.inertia.iter().find(|v| !v.is_finite()) {
                return Err(SimError::NotFinite {
                    path: model.source.clone(),
                    element: format!("link `{}` <inertial><inertia>", l.name),
                    attribute: "inertia".into(),
                    value: *v,
                });
            }
        }
    }
    Ok(())
}
