//! Loading a [`RobotModel`] from URDF.
//!
//! `urdf-rs` does the parsing. Its errors do not say *where* a problem is ("invalid float
//! literal"), so a lint pass over the XML (roxmltree) runs first and reports the element and
//! line of every malformed number, missing attribute or unknown joint type; after the parse, the
//! model is validated as a whole (links exist, the joints form a tree, limits are ordered, masses
//! are not negative, nothing is NaN, mesh files exist). Every error is one line naming the file,
//! the element and its line.
//!
//! ## URDFs as ROS and PyBullet users write them
//! - **Meshes.** `package://NAME/rest` is looked for, first file found wins, in: each of the
//!   URDF's folder and its ancestors that is itself called `NAME` (`D/rest`) or holds a folder
//!   `NAME` (`D/NAME/rest`: sibling packages, as in a ROS workspace or a cloned
//!   `*_description` repository); then each folder of the environment variable
//!   `ROS_PACKAGE_PATH` (ROS 1; the folder itself if called `NAME`, else `F/NAME/rest`); then
//!   `P/share/NAME/rest` for each prefix `P` of `AMENT_PREFIX_PATH` (ROS 2); last, `rest`
//!   beside the URDF (PyBullet's habit of shipping meshes with the file). `package://rest`
//!   and `package:///rest` (no package name) and plain relative names are relative to the
//!   URDF's folder; `file://` is stripped. Resolved mesh paths are absolute, so a model is the
//!   same whatever the working directory. Mesh formats: OBJ and STL.
//! - **Masses.** A link without `<inertial>`, or with `<mass value="0">`, is massless: a frame
//!   (a tool point, a camera mount) when fixed to its parent, folded into it; the root link is
//!   fixed to the world (a fixed base), so its mass never matters (PyBullet's "mass 0 = static"
//!   is what every root here is); between two joints it is a stacked joint (Adroit's arm). A
//!   movable joint that moves no mass at all (the link and all beyond it massless) is accepted
//!   with a warning ([`RobotModel::warnings`]): simulators give it a stand-in mass. A negative
//!   or non-finite mass is an error.
//! - **Limits.** As the URDF spec: `lower`/`upper` default to 0 (a revolute or prismatic joint
//!   whose range is then empty gets a warning), `effort` and `velocity` are required; from URDF
//!   1.2 (`<robot version="1.2">`) omitted limits mean none (±∞), as urdf-rs reads them.
//! - **XML.** Comments anywhere XML allows them; an XML declaration that follows a comment,
//!   blank lines or a byte-order mark (accepted by tinyxml, ROS's and PyBullet's parser, though
//!   not by the XML spec) is ignored rather than rejected.
//! - **PyBullet's `<contact>`**: `<lateral_friction value>` is kept as
//!   [`Link::contact_friction`] (used when a URDF describes an object).
//! - Still rejected, each with its line: xacro leftovers (`xacro:` elements, `${…}` or `$(…)`
//!   in attributes: run `xacro` first), joint types other than revolute, continuous, prismatic
//!   and fixed (`floating`, `planar`; `spherical` is not URDF), numbers of the wrong arity (a
//!   4-number `rpy`), revolute/prismatic joints without `<limit>`.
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
use crate::mesh::load_mesh;
use crate::model::*;
use crate::{Result, SimError};
use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};
use std::borrow::Cow;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

/// Loads and validates a URDF file. Beyond the strict spec it reads URDFs as ROS and PyBullet
/// users write them: `package://` meshes found in the URDF's folder, its ancestors, sibling
/// packages, `ROS_PACKAGE_PATH` and `AMENT_PREFIX_PATH`; mass 0 as a massless link; `<limit>`
/// defaults of the spec; a misplaced XML declaration (the rules: `crates/vt-sim/src/urdf.rs`).
/// What it accepts but doubts is in [`RobotModel::warnings`], for the caller to print.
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
    let xml = normalise_prolog(xml);
    let xml = xml.as_ref();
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

/// Text that both roxmltree and urdf-rs read: a byte-order mark, and an XML declaration that
/// does not open the file (it follows a comment or blank lines: tinyxml, and so ROS and
/// PyBullet, accept that), are blanked out with spaces, every line kept where it was so that
/// errors still name the right line. The declaration only says "XML 1.0" and an encoding, and
/// the text is UTF-8 already.
fn normalise_prolog(xml: &str) -> Cow<'_, str> {
    let body = xml.strip_prefix('\u{feff}').unwrap_or(xml);
    let bom = xml.len() - body.len();
    let mut i = 0;
    let mut declaration = None;
    loop {
        let rest = &body[i..];
        let trimmed = rest.trim_start();
        i += rest.len() - trimmed.len();
        let end_of = |open: &str, close: &str| {
            trimmed
                .strip_prefix(open)
                .and_then(|t| t.find(close).map(|e| open.len() + e + close.len()))
        };
        if let Some(e) = end_of("<!--", "-->") {
            i += e;
        } else if let Some(e) = end_of("<?xml", "?>")
            .filter(|_| trimmed[5..].starts_with(|c: char| c.is_whitespace() || c == '?'))
        {
            declaration = Some((i, i + e));
            i += e;
        } else if let Some(e) = end_of("<?", "?>") {
            i += e;
        } else {
            break;
        }
    }
    match declaration {
        Some((0, _)) | None if bom == 0 => Cow::Borrowed(xml),
        Some((a, b)) if a > 0 => {
            let blank: String = body[a..b]
                .chars()
                .map(|c| if c == '\n' { '\n' } else { ' ' })
                .collect();
            Cow::Owned(format!("{}{blank}{}", &body[..a], &body[b..]))
        }
        _ => Cow::Borrowed(body),
    }
}

/// What the lint pass learns that urdf-rs does not keep.
struct Lint {
    /// Links that have an `<inertial>` element with a non-zero mass.
    has_inertial: HashSet<String>,
    /// `<servo>` gains per joint.
    servos: HashMap<String, Servo>,
    /// Loaded meshes per (link, collision index).
    meshes: HashMap<(String, usize), Shape>,
    /// Line of each link's and each joint's element, for warnings.
    lines: HashMap<(&'static str, String), u32>,
    /// Joints whose `<limit>` omits both `lower` and `upper`.
    default_range: HashSet<String>,
    /// PyBullet's `<contact><lateral_friction value>` per link.
    friction: HashMap<String, f64>,
}

/// URDF version of `<robot version>` as urdf-rs reads it: missing or malformed = 1.0.
fn urdf_version(robot: roxmltree::Node) -> (u32, u32) {
    robot
        .attribute("version")
        .and_then(|v| {
            let (a, b) = v.trim().split_once('.')?;
            Some((a.parse().ok()?, b.parse().ok()?))
        })
        .unwrap_or((1, 0))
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
        | ("servo", "kp" | "kd" | "armature")
        | ("lateral_friction", "value") => 1,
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
    let urdf_1_2 = urdf_version(root) >= (1, 2);
    let mut lint = Lint {
        has_inertial: Default::default(),
        servos: HashMap::new(),
        meshes: HashMap::new(),
        lines: HashMap::new(),
        default_range: HashSet::new(),
        friction: HashMap::new(),
    };
    let xacro = "a xacro leftover: expand the file with `xacro` first (`xacro robot.urdf.xacro > robot.urdf`)";
    // First, xacro leftovers anywhere (before a `$(find pkg)` mesh name is looked for).
    for node in root.descendants().filter(|n| n.is_element()) {
        let tag = node.tag_name().name();
        if node
            .tag_name()
            .namespace()
            .is_some_and(|n| n.contains("xacro"))
        {
            return Err(err(node, format!("<xacro:{tag}> is {xacro}")));
        }
        for attr in node.attributes() {
            if attr.value().contains("${") || attr.value().contains("$(") {
                return Err(err(
                    node,
                    format!("`{}` = {:?} is {xacro}", attr.name(), attr.value()),
                ));
            }
        }
    }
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
                lint.lines.insert(
                    ("link", name.to_owned()),
                    doc.text_pos_at(node.range().start).row,
                );
                if let Some(inertial) = node.children().find(|c| c.has_tag_name("inertial")) {
                    for req in ["mass", "inertia"] {
                        if !inertial.children().any(|c| c.has_tag_name(req)) {
                            return Err(err(inertial, format!("missing <{req}>")));
                        }
                    }
                    // Mass 0 is the usual way to write a massless frame or a static base.
                    let zero = inertial
                        .children()
                        .find(|c| c.has_tag_name("mass"))
                        .and_then(|m| m.attribute("value"))
                        .and_then(|v| v.trim().parse::<f64>().ok())
                        == Some(0.0);
                    if !zero {
                        lint.has_inertial.insert(name.to_owned());
                    }
                }
                if let Some(v) = node
                    .children()
                    .filter(|c| c.has_tag_name("contact"))
                    .flat_map(|c| c.children())
                    .find(|c| c.has_tag_name("lateral_friction"))
                    .and_then(|f| f.attribute("value"))
                    .and_then(|v| v.trim().parse::<f64>().ok())
                {
                    if v < 0.0 {
                        return Err(err(node, format!("lateral friction {v} is negative")));
                    }
                    lint.friction.insert(name.to_owned(), v);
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
                        let bad_mesh = |mesh: PathBuf, message| SimError::BadMesh {
                            path: path.clone(),
                            element: describe(shape, &doc),
                            mesh,
                            message,
                        };
                        let mesh_path = resolve_mesh(source, file)
                            .map_err(|message| bad_mesh(PathBuf::from(file), message))?;
                        let m = load_mesh(&mesh_path, scale)
                            .map_err(|message| bad_mesh(mesh_path.clone(), message))?;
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
                lint.lines.insert(
                    ("joint", name.to_owned()),
                    doc.text_pos_at(node.range().start).row,
                );
                match ty {
                    "revolute" | "continuous" | "prismatic" | "fixed" => {}
                    "floating" | "planar" => {
                        return Err(err(node, format!("joint type `{ty}` is not supported")))
                    }
                    "spherical" => {
                        return Err(err(
                            node,
                            "joint type `spherical` is not URDF (SDF has ball joints; URDF has revolute, continuous, prismatic, fixed, floating and planar)".into(),
                        ))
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
                let limit = node.children().find(|c| c.has_tag_name("limit"));
                if matches!(ty, "revolute" | "prismatic") && limit.is_none() {
                    return Err(err(node, format!("a {ty} joint needs <limit>")));
                }
                if let Some(limit) = limit.filter(|_| !urdf_1_2) {
                    // The URDF spec (before 1.2): `effort` and `velocity` are required,
                    // `lower` and `upper` default to 0.
                    for a in ["effort", "velocity"] {
                        if limit.attribute(a).is_none() {
                            return Err(err(
                                limit,
                                format!("missing attribute `{a}` (required by the URDF spec before version 1.2)"),
                            ));
                        }
                    }
                    let ranged = matches!(ty, "revolute" | "prismatic");
                    if ranged
                        && limit.attribute("lower").is_none()
                        && limit.attribute("upper").is_none()
                    {
                        lint.default_range.insert(name.to_owned());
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

/// The absolute path of a mesh named in `source` (see the module doc for the search order).
/// A `package://` file found nowhere is an error that says where it was looked for.
fn resolve_mesh(source: &Path, filename: &str) -> Result<PathBuf, String> {
    let source = crate::mesh::full_path(source);
    let base = source.parent().unwrap_or(Path::new("/"));
    let Some(rest) = filename.strip_prefix("package://") else {
        let p = Path::new(filename.strip_prefix("file://").unwrap_or(filename));
        return Ok(crate::mesh::full_path(&base.join(p)));
    };
    let (package, relative) = match rest.split_once('/') {
        Some((pkg, rel)) if !pkg.is_empty() => (pkg, rel),
        // `package:///rest` or `package://file`: no package name.
        _ => {
            return Ok(crate::mesh::full_path(
                &base.join(rest.trim_start_matches('/')),
            ))
        }
    };
    let mut candidates = Vec::new();
    for dir in base.ancestors() {
        if dir.file_name().is_some_and(|n| n == package) {
            candidates.push(dir.join(relative));
        }
        candidates.push(dir.join(package).join(relative));
    }
    let env_dirs = |var: &str| {
        std::env::var_os(var)
            .map(|v| std::env::split_paths(&v).collect::<Vec<_>>())
            .unwrap_or_default()
    };
    for dir in env_dirs("ROS_PACKAGE_PATH") {
        if dir.file_name().is_some_and(|n| n == package) {
            candidates.push(dir.join(relative));
        }
        candidates.push(dir.join(package).join(relative));
    }
    for prefix in env_dirs("AMENT_PREFIX_PATH") {
        candidates.push(prefix.join("share").join(package).join(relative));
    }
    candidates.push(base.join(relative));
    candidates
        .into_iter()
        .find(|c| c.is_file())
        .map(|c| crate::mesh::full_path(&c))
        .ok_or_else(|| {
        format!(
            "package `{package}` not found: no `{package}/{relative}` in the URDF's folder or its ancestors, in ROS_PACKAGE_PATH or AMENT_PREFIX_PATH, and no `{relative}` beside the URDF (set ROS_PACKAGE_PATH to the folder holding `{package}/`)"
        )
    })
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
            contact_friction: lint.friction.get(&l.name).copied(),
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
    let mut model = RobotModel {
        name: robot.name,
        source: source.to_owned(),
        links,
        joints,
        dofs,
        root: LinkId(root),
        warnings: Vec::new(),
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
    model.warnings = warnings(&model, &lint);
    Ok(model)
}

/// What is accepted but may not be what the author meant, one line each naming the file, the
/// element and its line: joints that move no mass at all, joints whose range defaulted to
/// empty.
fn warnings(model: &RobotModel, lint: &Lint) -> Vec<String> {
    let line = |kind: &'static str, name: &str| {
        lint.lines
            .get(&(kind, name.to_owned()))
            .map_or(String::new(), |l| format!(" (line {l})"))
    };
    let mut out = Vec::new();
    for (i, link) in model.links.iter().enumerate() {
        let Some(j) = link.parent_joint.map(|j| &model.joints[j]) else {
            continue;
        };
        if !j.kind.is_movable() {
            continue;
        }
        // What this joint moves: the link and every link beyond it. A massless link between
        // two joints is fine (stacked joints, as Adroit's arm); a joint that moves no mass at
        // all has no inertia to accelerate.
        let mut massless = true;
        let mut stack = vec![LinkId(i)];
        while let Some(l) = stack.pop() {
            massless &= model.links[l.0].inertial.is_none();
            for &c in &model.links[l.0].child_joints {
                stack.push(model.joints[c].child);
            }
        }
        if massless {
            out.push(format!(
                "{:?}: link `{}`{}: moves on joint `{}` but nothing it moves has mass (no <inertial>, or mass 0, on it and every link beyond it); a simulator gives it a stand-in mass (RapierSim: its collision volume at 1000 kg/m³, or 1 g)",
                model.source,
                link.name,
                line("link", &link.name),
                j.name
            ));
        }
    }
    for j in &model.joints {
        if lint.default_range.contains(&j.name) {
            out.push(format!(
                "{:?}: joint `{}`{} <limit>: no `lower` or `upper`, so both are 0 (URDF spec) and the joint cannot move",
                model.source,
                j.name,
                line("joint", &j.name)
            ));
        }
    }
    out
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
