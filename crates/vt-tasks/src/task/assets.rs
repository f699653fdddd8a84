//! Finding the project's data files (`assets/`): relative to the working directory first (a
//! user running from a checkout or with their own assets), then the source tree this crate was
//! built from (tests, `cargo run` from a subdirectory). And what an `--object` argument names
//! ([`resolve_object`]): a shipped object, an object TOML, a mesh or a URDF.

use crate::{write_atomic, Result, TaskError};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use vt_sim::{Decomposition, ObjectFile, ObjectSpec, PartSpec, Shape};

/// Resolves a path under `assets/` (e.g. `"urdf/adroit_arm_hand.urdf"`).
pub fn asset_path(relative: impl AsRef<Path>) -> PathBuf {
    let rel = Path::new("assets").join(relative.as_ref());
    if rel.exists() {
        return rel;
    }
    let built = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(&rel);
    if built.exists() {
        built
    } else {
        rel
    }
}

/// The shipped hand model.
pub fn default_urdf() -> PathBuf {
    asset_path("urdf/adroit_arm_hand.urdf")
}

/// The shipped hand model as configs record it: relative to the asset root
/// (`assets/urdf/adroit_arm_hand.urdf`), so that a run directory's `config.toml` names no path
/// of the machine it was made on; [`resolve_asset`] finds it.
pub const DEFAULT_URDF: &str = "assets/urdf/adroit_arm_hand.urdf";

/// A path from a config: itself if it exists, else a relative `assets/...` path through
/// [`asset_path`] (so runs made in one checkout load in another), else itself (the loader then
/// names it in its error).
pub fn resolve_asset(path: &Path) -> PathBuf {
    if path.exists() {
        return path.to_owned();
    }
    match path.strip_prefix("assets") {
        Ok(rest) if path.is_relative() => asset_path(rest),
        _ => path.to_owned(),
    }
}

/// The object file of a named object (`assets/objects/<name>.toml`), or the path itself if
/// `name_or_path` names an existing file.
pub fn object_path(name_or_path: &str) -> PathBuf {
    let p = Path::new(name_or_path);
    if p.extension().is_some_and(|e| e == "toml") && p.exists() {
        return p.to_owned();
    }
    asset_path(format!("objects/{name_or_path}.toml"))
}

/// The paper's eight objects, in the order of its Table 2.
pub const PAPER_OBJECTS: [&str; 8] = [
    "ball",
    "hammer",
    "elephant",
    "light_bulb",
    "watch",
    "flashlight",
    "rubber_duck",
    "water_bottle",
];

/// How to make an object of a bare mesh or of a URDF (the CLI's `--mass`, `--scale`,
/// `--friction`, `--decomposition`). An object TOML states all of this itself, so giving any of
/// them with one is an error rather than silently ignored.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MeshObjectOptions {
    /// Total mass (kg) (default: a URDF's `<inertial>` masses if they add up to more than 0,
    /// else the solid's volume × [`DEFAULT_DENSITY`]).
    pub mass: Option<f64>,
    /// Uniform scale of the file's coordinates (default: 1, i.e. the file is in metres; 0.001 for
    /// millimetres). For a URDF it scales everything: positions, primitive sizes and its own
    /// `<mesh scale>`.
    pub scale: Option<f64>,
    /// Coulomb friction (default: a URDF's `<contact><lateral_friction>`, else
    /// [`DEFAULT_FRICTION`]).
    pub friction: Option<f64>,
    /// How mesh parts become convex pieces for physics (default: `hull`).
    pub decomposition: Option<Decomposition>,
}

/// Density (kg/m³) that gives a bare mesh its mass when none is given: 500, half of water's,
/// between the hollow and the solid household objects of the paper (the ball is 1000 kg/m³, the
/// water bottle ~600, the light bulb ~300).
pub const DEFAULT_DENSITY: f64 = 500.0;

/// Friction of a bare mesh's object when none is given: 1.0, Adroit's geom friction and the
/// shipped objects' (`vt_sim::ObjectFile::friction`).
pub const DEFAULT_FRICTION: f64 = 1.0;

/// Largest extent (m) a bare mesh or URDF object may have: 1 m. The hand spans ~0.2 m; a mesh
/// larger than this is almost always in millimetres (say so with `--scale 0.001`).
pub const MAX_OBJECT_SIZE: f64 = 1.0;

/// The object an `--object` argument names, the one function every command resolves objects
/// with:
/// - a shipped object's name (`assets/objects/<name>.toml`) or an object TOML's path;
/// - a mesh (`.obj`, `.stl`): one mesh part, with `options` (mass, scale, friction,
///   decomposition) and their documented defaults;
/// - a URDF of one rigid body (fixed joints only), as PyBullet's object files are: its
///   collision geometry (meshes found as [`vt_sim::load_urdf`] finds them, primitives), its
///   `<inertial>` masses and `<contact><lateral_friction>`, `options` overriding them. Its
///   inertia tensor is not used: every part is a uniform solid, as in object TOMLs.
///
/// A mesh or URDF object's [`ObjectSpec::file`] is the generated object file (mesh paths
/// absolute); [`write_generated_object`] writes it beside a command's output. Its name is the
/// file's stem, so its grasp is `assets/grasps/<stem>.toml`.
pub fn resolve_object(name_or_path: &str, options: &MeshObjectOptions) -> Result<ObjectSpec> {
    let path = Path::new(name_or_path);
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    match ext.as_deref() {
        Some("obj" | "stl") => mesh_object(path, options),
        Some("urdf") => urdf_object(path, options),
        Some("toml") | None => {
            if *options != MeshObjectOptions::default() {
                return Err(TaskError::Invalid {
                    what: format!("object `{name_or_path}`"),
                    message: "--mass, --scale, --friction and --decomposition apply to mesh (.obj, .stl) and URDF objects; an object TOML states its own".into(),
                });
            }
            Ok(ObjectSpec::load(object_path(name_or_path))?)
        }
        Some(other) => Err(TaskError::Invalid {
            what: format!("object `{name_or_path}`"),
            message: format!(
                "unknown kind of object file `.{other}`: give an object name, an object TOML, a mesh (.obj, .stl) or a URDF"
            ),
        }),
    }
}

/// Writes a generated object's file (`<dir>/<name>.object.toml`, atomically) so that a run or
/// an output records the object it used, defaults included, and can be re-run on it with
/// `--object` that file; `None` (nothing written) for an object read from a TOML.
pub fn write_generated_object(spec: &ObjectSpec, dir: &Path) -> Result<Option<PathBuf>> {
    if spec.source.extension().is_some_and(|e| e == "toml") {
        return Ok(None);
    }
    let path = dir.join(format!("{}.object.toml", spec.name));
    let header = format!(
        "# Object generated by vt-magic from {}; edit it and pass it as --object.\n",
        spec.source.display()
    );
    write_atomic(&path, (header + &spec.to_toml()?).as_bytes())?;
    Ok(Some(path))
}

fn invalid(path: &Path, message: String) -> TaskError {
    TaskError::Config {
        path: path.to_owned(),
        element: "--object".into(),
        message,
    }
}

/// `options.scale`, checked.
fn scale_of(path: &Path, options: &MeshObjectOptions) -> Result<f64> {
    let s = options.scale.unwrap_or(1.0);
    if s.is_finite() && s > 0.0 {
        Ok(s)
    } else {
        Err(invalid(path, format!("--scale {s} must be positive")))
    }
}

/// A mesh part of an object file: the mesh at `file` (absolute), scaled, posed.
fn mesh_part(
    file: &Path,
    scale: [f64; 3],
    pose: ([f64; 3], [f64; 3]),
    options: &MeshObjectOptions,
) -> PartSpec {
    PartSpec {
        shape: "mesh".into(),
        size: None,
        radius: None,
        length: None,
        file: Some(file.to_owned()),
        scale: Some(scale),
        decomposition: options.decomposition.unwrap_or_default(),
        pos: pose.0,
        rpy: pose.1,
        mass: None,
    }
}

fn mesh_object(path: &Path, options: &MeshObjectOptions) -> Result<ObjectSpec> {
    if !path.is_file() {
        return Err(invalid(path, "no such mesh file".into()));
    }
    let s = scale_of(path, options)?;
    let file = std::path::absolute(path).unwrap_or_else(|_| path.to_owned());
    let part = mesh_part(&file, [s; 3], ([0.0; 3], [0.0; 3]), options);
    finish_object(path, vec![part], None, None, options)
}

fn urdf_object(path: &Path, options: &MeshObjectOptions) -> Result<ObjectSpec> {
    let model = vt_sim::load_urdf(path)?;
    if let Some(j) = model.joints.iter().find(|j| j.kind.is_movable()) {
        return Err(invalid(
            path,
            format!(
                "joint `{}` is {:?}: an object URDF is one rigid body (fixed joints only)",
                j.name, j.kind
            ),
        ));
    }
    let s = scale_of(path, options)?;
    // Every link's pose in the root's frame (all joints fixed).
    let poses = model.forward_kinematics(&[]);
    let mut parts = Vec::new();
    for (link, pose) in model.links.iter().zip(&poses) {
        for c in &link.collisions {
            let p = pose * c.origin;
            let (r, pi, y) = p.rotation.euler_angles();
            let at = ((p.translation.vector * s).into(), [r, pi, y]);
            let primitive = |shape: &str| PartSpec {
                shape: shape.into(),
                size: None,
                radius: None,
                length: None,
                file: None,
                scale: None,
                decomposition: Default::default(),
                pos: at.0,
                rpy: at.1,
                mass: None,
            };
            parts.push(match &c.shape {
                Shape::Box { size } => PartSpec {
                    size: Some((size * s).into()),
                    ..primitive("box")
                },
                Shape::Sphere { radius } => PartSpec {
                    radius: Some(radius * s),
                    ..primitive("sphere")
                },
                Shape::Cylinder { radius, length } => PartSpec {
                    radius: Some(radius * s),
                    length: Some(length * s),
                    ..primitive("cylinder")
                },
                Shape::Capsule { radius, length } => PartSpec {
                    radius: Some(radius * s),
                    length: Some(length * s),
                    ..primitive("capsule")
                },
                Shape::Mesh {
                    path: mesh, scale, ..
                } => mesh_part(mesh, (scale * s).into(), at, options),
            });
        }
    }
    if parts.is_empty() {
        return Err(invalid(
            path,
            "the URDF has no <collision> geometry to grasp".into(),
        ));
    }
    let mass: f64 = model
        .links
        .iter()
        .filter_map(|l| l.inertial.as_ref().map(|i| i.mass))
        .sum();
    let friction = model.links.iter().find_map(|l| l.contact_friction);
    finish_object(path, parts, (mass > 0.0).then_some(mass), friction, options)
}

/// The object file of generated parts, with mass and friction from the options, else the
/// file's own (`file_mass`, `file_friction`), else the defaults; validated as any object file.
fn finish_object(
    path: &Path,
    parts: Vec<PartSpec>,
    file_mass: Option<f64>,
    file_friction: Option<f64>,
    options: &MeshObjectOptions,
) -> Result<ObjectSpec> {
    let name = path
        .file_stem()
        .map_or("object".into(), |s| s.to_string_lossy().into_owned());
    let friction = options
        .friction
        .or(file_friction)
        .unwrap_or(DEFAULT_FRICTION);
    let mut file = ObjectFile {
        name: Some(name),
        description: String::new(),
        // Provisional when the mass comes from the volume (found once the meshes are read).
        mass: Some(options.mass.or(file_mass).unwrap_or(1.0)),
        friction,
        restitution: 0.0,
        parts,
    };
    let spec = ObjectSpec::from_file(file.clone(), path)?;
    let (lo, hi) = spec.surface_points(0.01).iter().fold(
        (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        ),
        |(lo, hi), p| (lo.inf(&p.coords), hi.sup(&p.coords)),
    );
    let size = (hi - lo).amax();
    if size > MAX_OBJECT_SIZE {
        return Err(invalid(
            path,
            format!("the object is {size:.3} m across, more than {MAX_OBJECT_SIZE} m: is the file in millimetres? (--scale 0.001)"),
        ));
    }
    let volume: f64 = spec.parts.iter().map(|p| p.shape.volume()).sum();
    let mass_note = match (options.mass, file_mass) {
        (Some(m), _) => format!("mass {m} kg (--mass)"),
        (None, Some(m)) => format!("mass {m} kg (the URDF's <inertial>)"),
        (None, None) => {
            let m = volume * DEFAULT_DENSITY;
            if !(m.is_finite() && m > 0.0) {
                return Err(invalid(
                    path,
                    format!("its volume ({volume:e} m³) gives it no mass: is the mesh closed? Give --mass"),
                ));
            }
            file.mass = Some(m);
            format!(
                "mass {m:.4} kg (its volume {volume:.3e} m³ × {DEFAULT_DENSITY} kg/m³, the default density; --mass sets it)"
            )
        }
    };
    let friction_note = match (options.friction, file_friction) {
        (Some(_), _) => "--friction",
        (None, Some(_)) => "the URDF's <contact><lateral_friction>",
        (None, None) => "the shipped objects' default; --friction sets it",
    };
    file.description = format!(
        "Generated by vt-magic from {}: {mass_note}, scale {}, friction {friction} ({friction_note}), {size:.3} m across.",
        std::path::absolute(path).unwrap_or_else(|_| path.to_owned()).display(),
        options.scale.unwrap_or(1.0),
    );
    Ok(ObjectSpec::from_file(file, path)?)
}
