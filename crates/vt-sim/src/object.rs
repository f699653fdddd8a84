//! Objects as data: `assets/objects/<name>.toml` describes a rigid object as a compound of
//! primitives and/or meshes, with mass and friction, so that a user adds an object without code.
//!
//! ```toml
//! name = "hammer"
//! description = "Claw hammer lying on its side: wooden handle, steel head."
//! friction = 1.0            # Coulomb coefficient (default: 1.0, Adroit's geom friction)
//! restitution = 0.0         # (default: 0.0)
//! # Either a total `mass` (kg) shared by volume, or a `mass` on every part.
//! [[parts]]
//! shape = "cylinder"        # box | sphere | cylinder | capsule | mesh
//! radius = 0.014            # m
//! length = 0.24             # m, along the part's z axis (cylinder/capsule: see vt_sim::Shape)
//! pos = [0.0, 0.0, 0.014]   # part frame in the object frame (m)        (default: origin)
//! rpy = [0.0, 1.5708, 0.0]  # roll-pitch-yaw (rad), URDF convention     (default: 0)
//! mass = 0.12               # kg
//! [[parts]]
//! shape = "mesh"
//! file = "meshes/duck.obj"  # relative to the TOML file; .obj or .stl
//! scale = [0.001, 0.001, 0.001]
//! decomposition = "hull"    # hull (one convex hull, default) | vhacd (convex decomposition)
//! ```
//!
//! The object frame is free; at reset the object is placed so that its lowest point rests on
//! the table (see [`crate::Placement`]).

use crate::mesh::load_mesh;
use crate::model::Shape;
use crate::{Result, SimError};
use nalgebra::{Isometry3, Matrix3, Point3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// How a mesh part becomes convex pieces for collision.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Decomposition {
    /// One convex hull of all vertices (fast; right for convex-ish meshes). Of a mesh with more
    /// than 256 vertices, the hull of its support points in 256 evenly spread directions
    /// (within 0.2 mm of the true hull for a 7 cm object; see `rapier_sim.rs::hull_points`).
    #[default]
    Hull,
    /// Approximate convex decomposition (parry's VHACD) for concave meshes.
    Vhacd,
}

/// One part of an object, as written in the TOML file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PartSpec {
    /// `box`, `sphere`, `cylinder`, `capsule` or `mesh`.
    pub shape: String,
    /// Box full extents (m).
    #[serde(default)]
    pub size: Option<[f64; 3]>,
    /// Sphere/cylinder/capsule radius (m).
    #[serde(default)]
    pub radius: Option<f64>,
    /// Cylinder length / capsule cylindrical length along z (m).
    #[serde(default)]
    pub length: Option<f64>,
    /// Mesh file, relative to the TOML file.
    #[serde(default)]
    pub file: Option<PathBuf>,
    /// Mesh scale per axis (default: 1).
    #[serde(default)]
    pub scale: Option<[f64; 3]>,
    /// Mesh decomposition (default: hull).
    #[serde(default)]
    pub decomposition: Decomposition,
    /// Position in the object frame (m).
    #[serde(default)]
    pub pos: [f64; 3],
    /// Orientation, roll-pitch-yaw (rad).
    #[serde(default)]
    pub rpy: [f64; 3],
    /// Mass of this part (kg); if given on every part, the object's `mass` is their sum.
    #[serde(default)]
    pub mass: Option<f64>,
}

/// The TOML file's top level.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectFile {
    /// Name (defaults to the file stem).
    #[serde(default)]
    pub name: Option<String>,
    /// Free text: what the object is, where its numbers come from.
    #[serde(default)]
    pub description: String,
    /// Total mass (kg), shared by the parts in proportion to volume.
    #[serde(default)]
    pub mass: Option<f64>,
    /// Coulomb friction coefficient (default: 1.0).
    #[serde(default = "one")]
    pub friction: f64,
    /// Restitution (default: 0.0).
    #[serde(default)]
    pub restitution: f64,
    /// The parts.
    pub parts: Vec<PartSpec>,
}

fn one() -> f64 {
    1.0
}

/// A validated object part.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectPart {
    /// Pose in the object frame.
    pub origin: Isometry3<f64>,
    /// Geometry.
    pub shape: Shape,
    /// Mass (kg).
    pub mass: f64,
    /// For meshes: how to make them convex.
    pub decomposition: Decomposition,
}

/// A validated rigid object.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectSpec {
    /// Name.
    pub name: String,
    /// Description from the file.
    pub description: String,
    /// Parts with their masses.
    pub parts: Vec<ObjectPart>,
    /// Friction coefficient.
    pub friction: f64,
    /// Restitution.
    pub restitution: f64,
    /// Where it was read from.
    pub source: PathBuf,
    /// The document it was built from, name filled in and mesh paths made absolute: what
    /// [`ObjectSpec::to_toml`] writes, so that a run or a generated object records the object
    /// it used and reads back as the same object from anywhere.
    pub file: ObjectFile,
}

impl ObjectSpec {
    /// Reads `assets/objects/<name>.toml`-style files.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parses TOML text; `source` names the file in errors and is the base for mesh paths.
    pub fn parse(text: &str, source: &Path) -> Result<Self> {
        let file: ObjectFile = toml::from_str(text).map_err(|e| SimError::BadSpec {
            path: source.to_owned(),
            element: e.span().map_or("<toml>".into(), |s| {
                format!(
                    "line {}",
                    text[..s.start.min(text.len())].lines().count().max(1)
                )
            }),
            message: e.message().to_owned(),
        })?;
        Self::from_file(file, source)
    }

    /// The object file as TOML (see [`ObjectSpec::file`]); [`ObjectSpec::parse`] reads it back
    /// as this object.
    pub fn to_toml(&self) -> Result<String> {
        toml::to_string_pretty(&self.file).map_err(|e| SimError::BadSpec {
            path: self.source.clone(),
            element: "<toml>".into(),
            message: e.to_string(),
        })
    }

    /// Validates an object document; `source` names it in errors and its folder is the base for
    /// relative mesh paths.
    pub fn from_file(mut file: ObjectFile, source: &Path) -> Result<Self> {
        let bad = |element: String, message: String| SimError::BadSpec {
            path: source.to_owned(),
            element,
            message,
        };
        let name = file.name.clone().unwrap_or_else(|| {
            source
                .file_stem()
                .map_or("object".into(), |s| s.to_string_lossy().into_owned())
        });
        if file.parts.is_empty() {
            return Err(bad(
                "parts".into(),
                "an object needs at least one part".into(),
            ));
        }
        for (what, v) in [
            ("friction", file.friction),
            ("restitution", file.restitution),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(what.into(), format!("{v} must be finite and ≥ 0")));
            }
        }
        let base = source.parent().unwrap_or(Path::new("."));
        let mut parts = Vec::with_capacity(file.parts.len());
        for (i, p) in file.parts.iter().enumerate() {
            let el = |k: &str| format!("parts[{i}].{k}");
            let pos_dim = |k: &str, v: Option<f64>| -> Result<f64> {
                let v = v.ok_or_else(|| bad(el(k), format!("a {} needs `{k}`", p.shape)))?;
                if v.is_finite() && v > 0.0 {
                    Ok(v)
                } else {
                    Err(bad(el(k), format!("{v} must be a positive length (m)")))
                }
            };
            let shape = match p.shape.as_str() {
                "box" => {
                    let s = p
                        .size
                        .ok_or_else(|| bad(el("size"), "a box needs `size`".into()))?;
                    if !s.iter().all(|x| x.is_finite() && *x > 0.0) {
                        return Err(bad(
                            el("size"),
                            format!("{s:?} must be positive lengths (m)"),
                        ));
                    }
                    Shape::Box {
                        size: Vector3::from(s),
                    }
                }
                "sphere" => Shape::Sphere {
                    radius: pos_dim("radius", p.radius)?,
                },
                "cylinder" => Shape::Cylinder {
                    radius: pos_dim("radius", p.radius)?,
                    length: pos_dim("length", p.length)?,
                },
                "capsule" => Shape::Capsule {
                    radius: pos_dim("radius", p.radius)?,
                    length: pos_dim("length", p.length)?,
                },
                "mesh" => {
                    let f = p
                        .file
                        .as_ref()
                        .ok_or_else(|| bad(el("file"), "a mesh needs `file`".into()))?;
                    let scale = Vector3::from(p.scale.unwrap_or([1.0; 3]));
                    let mesh_path = crate::mesh::full_path(&base.join(f));
                    load_mesh(&mesh_path, scale).map_err(|message| SimError::BadMesh {
                        path: source.to_owned(),
                        element: el("file"),
                        mesh: mesh_path.clone(),
                        message,
                    })?
                }
                other => {
                    return Err(bad(
                        el("shape"),
                        format!("unknown shape `{other}` (box, sphere, cylinder, capsule, mesh)"),
                    ))
                }
            };
            if !p.pos.iter().chain(&p.rpy).all(|x| x.is_finite()) {
                return Err(bad(el("pos"), "pos/rpy must be finite".into()));
            }
            if let Some(m) = p.mass {
                if !(m.is_finite() && m > 0.0) {
                    return Err(bad(el("mass"), format!("{m} kg must be positive")));
                }
            }
            parts.push(ObjectPart {
                origin: Isometry3::from_parts(
                    Translation3::from(Vector3::from(p.pos)),
                    UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]),
                ),
                mass: p.mass.unwrap_or(0.0),
                shape,
                decomposition: p.decomposition,
            });
        }
        let all_have_mass = file.parts.iter().all(|p| p.mass.is_some());
        match (file.mass, all_have_mass) {
            (_, true) => {}
            (Some(m), false) if m.is_finite() && m > 0.0 => {
                if file.parts.iter().any(|p| p.mass.is_some()) {
                    return Err(bad(
                        "mass".into(),
                        "give either a total `mass` or a `mass` on every part, not both".into(),
                    ));
                }
                let vols: Vec<f64> = parts.iter().map(|p| p.shape.volume()).collect();
                let total: f64 = vols.iter().sum();
                if total.is_nan() || total <= 0.0 {
                    return Err(bad("parts".into(), "the parts have no volume".into()));
                }
                for (p, v) in parts.iter_mut().zip(vols) {
                    p.mass = m * v / total;
                }
            }
            (Some(m), false) => return Err(bad("mass".into(), format!("{m} kg must be positive"))),
            (None, false) => {
                return Err(bad(
                    "mass".into(),
                    "give a total `mass` or a `mass` on every part".into(),
                ))
            }
        }
        // Finite inputs can still overflow: sizes of 1e308 have an infinite volume (a NaN
        // share of the total mass), part masses of 1e308 an infinite sum.
        let total: f64 = parts.iter().map(|p| p.mass).sum();
        if !(total.is_finite() && total > 0.0) || parts.iter().any(|p| !p.mass.is_finite()) {
            return Err(bad(
                "mass".into(),
                format!("the parts' masses sum to {total} kg: must be finite and positive"),
            ));
        }
        for (spec, part) in file.parts.iter_mut().zip(&parts) {
            if let Shape::Mesh { path, .. } = &part.shape {
                spec.file = Some(path.clone());
            }
        }
        file.name = Some(name.clone());
        Ok(ObjectSpec {
            name,
            description: file.description.clone(),
            parts,
            friction: file.friction,
            restitution: file.restitution,
            source: source.to_owned(),
            file,
        })
    }

    /// Total mass (kg).
    pub fn mass(&self) -> f64 {
        self.parts.iter().map(|p| p.mass).sum()
    }

    /// Centre of mass in the object frame (m), each part a uniform solid.
    pub fn center_of_mass(&self) -> Point3<f64> {
        let m = self.mass();
        let c = self
            .parts
            .iter()
            .map(|p| part_centroid(p) * p.mass)
            .sum::<Vector3<f64>>();
        Point3::from(c / m)
    }

    /// Inertia tensor about the centre of mass, object frame (kg·m²), each part a uniform solid.
    pub fn inertia(&self) -> Matrix3<f64> {
        let com = self.center_of_mass().coords;
        let mut total = Matrix3::zeros();
        for p in &self.parts {
            let r = p.origin.rotation.to_rotation_matrix();
            let local = p.shape.solid_inertia(p.mass);
            let d = part_centroid(p) - com;
            let shift = (Matrix3::identity() * d.dot(&d) - d * d.transpose()) * p.mass;
            total += r.matrix() * local * r.matrix().transpose() + shift;
        }
        total
    }

    /// Sample points on the surface of every part, object frame (m), roughly `spacing` apart.
    /// Used to find the rest height and by grasp synthesis and rendering.
    pub fn surface_points(&self, spacing: f64) -> Vec<Point3<f64>> {
        let mut out = Vec::new();
        for p in &self.parts {
            for q in crate::shapes::surface_points(&p.shape, spacing) {
                out.push(p.origin * q);
            }
        }
        out
    }

    /// Lowest z of the object in its own frame (m): the object rests with this point on the table.
    pub fn min_z(&self) -> f64 {
        self.parts
            .iter()
            .map(|p| crate::shapes::min_z(&p.shape, &p.origin))
            .fold(f64::INFINITY, f64::min)
    }
}

/// A part's centre of volume in the object frame (m): its origin for a primitive.
fn part_centroid(p: &ObjectPart) -> Vector3<f64> {
    match &p.shape {
        Shape::Mesh { .. } => (p.origin * p.shape.centroid()).coords,
        _ => p.origin.translation.vector,
    }
}
