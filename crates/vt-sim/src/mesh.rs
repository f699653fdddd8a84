//! Triangle meshes from OBJ (tobj) and STL (stl_io) files, and their point queries (parry).

use crate::model::Shape;
use nalgebra::{Matrix3, Point3, Vector3};
use parry3d_f64::mass_properties::details::{
    tetrahedron_unit_inertia_tensor_wrt_point, trimesh_signed_volume_and_center_of_mass,
};
use parry3d_f64::math::Vector as PVector;
use parry3d_f64::query::{PointQuery, Ray, RayCast};
use parry3d_f64::shape::{Tetrahedron, TriMesh, TriMeshFlags};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The point queries of a [`Shape::Mesh`]: parry's triangle mesh (a BVH over the triangles, and
/// the pseudo-normals of its faces, edges and vertices), built once when the mesh is made and
/// shared by its clones.
///
/// The signed distance of a point is the distance to its projection on the mesh, found through
/// the BVH in O(log n) instead of a loop over every triangle (a 576-triangle mug took more than
/// 30 CPU-minutes of grasp synthesis that way). It is negative when the point lies behind the
/// pseudo-normal of the feature it projects onto (Bærentzen & Aanæs, 2005): for a closed,
/// consistently oriented mesh the same answer as the parity of a ray cast, without grazing
/// edges. Orientation: parry's half-edge topology checks that neighbouring triangles agree, and
/// the mesh is turned outward if its signed volume is negative (STL and OBJ writers differ). A
/// mesh whose triangles disagree (or share an edge three times) has no pseudo-normals to trust;
/// its inside test is the parity of a ray cast, through the same BVH.
///
/// Why f64 (`parry3d-f64`, not rapier's f32 `parry3d`): the rest of [`crate::shapes`] is f64,
/// and grasp synthesis projects points onto the surface to 1e-7 m and differentiates the
/// distance over 1e-5 m, below f32's resolution at 0.2 m (1.5e-8 m, i.e. 1e-3 of the step).
#[derive(Clone)]
pub struct MeshIndex(Arc<Index>);

struct Index {
    mesh: TriMesh,
    /// Consistently oriented (outward): the pseudo-normals decide inside.
    oriented: bool,
    /// Oriented and closed (every edge has a twin): outside its bounding box, a point is
    /// outside the solid.
    closed: bool,
    /// Centre of the enclosed volume (m, mesh frame).
    centroid: Point3<f64>,
    /// Inertia per kg about `centroid` (m², mesh frame) of the uniform solid.
    unit_inertia: Matrix3<f64>,
}

/// The parity ray's direction: fixed and irrational-ish, so that it rarely grazes an edge.
const PARITY_RAY: [f64; 3] = [0.5773, 0.5774, 0.5774];

impl MeshIndex {
    /// Builds the queries of a triangle mesh (indices already checked against `vertices`).
    fn new(vertices: &[Point3<f64>], triangles: &[[u32; 3]]) -> Result<Self, String> {
        let points: Vec<PVector> = vertices
            .iter()
            .map(|p| PVector::new(p.x, p.y, p.z))
            .collect();
        // OBJ files repeat a vertex per normal or texture coordinate; merged, neighbouring
        // triangles share their edges, which the topology and the pseudo-normals need.
        let flags = TriMeshFlags::MERGE_DUPLICATE_VERTICES
            | TriMeshFlags::DELETE_DEGENERATE_TRIANGLES
            | TriMeshFlags::HALF_EDGE_TOPOLOGY;
        let mut mesh =
            TriMesh::with_flags(points, triangles.to_vec(), flags).map_err(|e| format!("{e:?}"))?;
        let oriented = mesh.topology().is_some();
        let closed = mesh
            .topology()
            .is_some_and(|t| t.half_edges.iter().all(|h| h.twin != u32::MAX));
        if oriented {
            let volume: f64 = mesh
                .indices()
                .iter()
                .map(|t| {
                    let [a, b, c] = t.map(|i| mesh.vertices()[i as usize]);
                    a.dot(b.cross(c))
                })
                .sum();
            if volume < 0.0 {
                mesh.reverse();
            }
            mesh.set_flags(flags | TriMeshFlags::ORIENTED)
                .map_err(|e| format!("{e:?}"))?;
        }
        // The uniform solid's mass properties, from parry's tetrahedron decomposition (exact
        // for a closed mesh). Not through `MassProperties::from_trimesh`: its round trip through
        // principal axes swapped the x and z inertia of a box in parry 0.31 (tests/mesh_queries.rs).
        // An open or disoriented mesh encloses no volume to speak of: its bounding box stands in.
        let (volume, com) =
            trimesh_signed_volume_and_center_of_mass(mesh.vertices(), mesh.indices());
        let (centroid, unit_inertia) = if oriented && volume > 0.0 && volume.is_finite() {
            let mut sum = Matrix3::zeros();
            for t in mesh.indices() {
                let [a, b, c] = t.map(|i| mesh.vertices()[i as usize]);
                let vol = Tetrahedron::new(com, a, b, c).signed_volume();
                let i = tetrahedron_unit_inertia_tensor_wrt_point(com, com, a, b, c);
                let cols = [i.x_axis, i.y_axis, i.z_axis];
                sum += Matrix3::from_fn(|r, k| cols[k][r]) * vol;
            }
            (Point3::new(com.x, com.y, com.z), sum / volume)
        } else {
            let (lo, hi) = crate::model::bounds(vertices);
            (
                Point3::from((lo + hi) * 0.5),
                crate::model::box_inertia(1.0, &(hi - lo)),
            )
        };
        Ok(MeshIndex(Arc::new(Index {
            mesh,
            oriented,
            closed,
            centroid,
            unit_inertia,
        })))
    }

    /// Centre of the solid's volume (m, mesh frame): where a uniform mesh part's mass sits.
    pub fn centroid(&self) -> Point3<f64> {
        self.0.centroid
    }

    /// Inertia tensor (kg·m²) of the uniform solid of `mass` kg about [`Self::centroid`], mesh
    /// frame.
    pub fn solid_inertia(&self, mass: f64) -> Matrix3<f64> {
        self.0.unit_inertia * mass
    }

    /// Signed distance (m) from `p` (mesh frame) to the surface: negative inside.
    pub fn signed_distance(&self, p: &Point3<f64>) -> f64 {
        let q = PVector::new(p.x, p.y, p.z);
        let Index { mesh, oriented, .. } = &*self.0;
        let proj = mesh.project_local_point(q, false);
        let d = (proj.point - q).length();
        let inside = if *oriented {
            proj.is_inside
        } else {
            let ray = Ray::new(q, PVector::from(PARITY_RAY).normalize());
            let crossings = mesh
                .bvh()
                .leaves(|node| node.aabb().intersects_local_ray(&ray, f64::MAX))
                .filter(|&t| mesh.triangle(t).intersects_local_ray(&ray, f64::MAX))
                .count();
            crossings % 2 == 1
        };
        if inside {
            -d
        } else {
            d
        }
    }

    /// The signed distance (m) of `p` if it may be below `bound`, else `None`, when it is
    /// certainly not: `p` is outside the bounding box of a closed mesh (so outside the solid)
    /// and no triangle is within `bound` — a BVH search that stops at `bound`, far cheaper than
    /// a full one. The value, when given, is [`Self::signed_distance`]'s.
    pub fn signed_distance_below(&self, p: &Point3<f64>, bound: f64) -> Option<f64> {
        let q = PVector::new(p.x, p.y, p.z);
        let Index { mesh, closed, .. } = &*self.0;
        if !*closed || mesh.local_aabb().contains_local_point(q) {
            return Some(self.signed_distance(p));
        }
        if bound <= 0.0 {
            return None;
        }
        mesh.project_local_point_with_max_dist(q, false, bound)
            .map(|proj| (proj.point - q).length())
    }

    /// Whether the pseudo-normals decide inside (the triangles agree on their orientation);
    /// else a ray's parity does.
    pub fn is_oriented(&self) -> bool {
        self.0.oriented
    }
}

/// The index is a function of the mesh's vertices and triangles, which [`Shape`]'s equality
/// compares already.
impl PartialEq for MeshIndex {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl std::fmt::Debug for MeshIndex {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MeshIndex")
            .field("triangles", &self.0.mesh.num_triangles())
            .field("oriented", &self.0.oriented)
            .finish()
    }
}

/// `path` made absolute, so that what refers to it means the same file from any working
/// directory: canonical (`..` and symlinks resolved) when the file exists, else joined to the
/// working directory.
pub(crate) fn full_path(path: &Path) -> PathBuf {
    path.canonicalize()
        .or_else(|_| std::path::absolute(path))
        .unwrap_or_else(|_| path.to_owned())
}

/// A mesh shape from its parts, checked: at least one triangle, finite vertices, indices in
/// range. Errors are plain messages; callers say which file and element.
pub(crate) fn mesh_shape(
    path: PathBuf,
    scale: Vector3<f64>,
    vertices: Vec<Point3<f64>>,
    triangles: Vec<[u32; 3]>,
) -> Result<Shape, String> {
    if triangles.is_empty() {
        return Err("the mesh has no triangles".into());
    }
    if let Some(v) = vertices.iter().find(|v| !v.iter().all(|c| c.is_finite())) {
        return Err(format!("vertex {:?} is not finite", v.coords.as_slice()));
    }
    if let Some(t) = triangles
        .iter()
        .find(|t| t.iter().any(|&i| i as usize >= vertices.len()))
    {
        return Err(format!(
            "triangle {t:?} indexes past the {} vertices",
            vertices.len()
        ));
    }
    let index = MeshIndex::new(&vertices, &triangles)?;
    Ok(Shape::Mesh {
        path,
        scale,
        vertices,
        triangles,
        index,
    })
}

/// Loads a mesh, scaling its vertices component-wise. Errors are plain messages; callers wrap
/// them with the referencing file and element.
pub(crate) fn load_mesh(path: &Path, scale: Vector3<f64>) -> Result<Shape, String> {
    if !path.exists() {
        return Err("file not found".into());
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    let (vertices, triangles) = match ext.as_str() {
        "obj" => load_obj(path)?,
        "stl" => load_stl(path)?,
        other => {
            return Err(format!(
                "unsupported mesh format `.{other}` (use .obj or .stl)"
            ))
        }
    };
    if let Some(v) = vertices.iter().find(|v| !v.iter().all(|c| c.is_finite())) {
        return Err(format!("vertex {v:?} is not finite"));
    }
    let vertices = vertices
        .into_iter()
        .map(|v| Point3::new(v[0] * scale.x, v[1] * scale.y, v[2] * scale.z))
        .collect();
    mesh_shape(path.to_owned(), scale, vertices, triangles)
}

type Raw = (Vec<[f64; 3]>, Vec<[u32; 3]>);

fn load_obj(path: &Path) -> Result<Raw, String> {
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    let (models, _materials) = tobj::load_obj(path, &opts).map_err(|e| e.to_string())?;
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    for m in models {
        let base = vertices.len() as u32;
        let pos = &m.mesh.positions;
        vertices.extend(
            pos.chunks_exact(3)
                .map(|c| [c[0] as f64, c[1] as f64, c[2] as f64]),
        );
        triangles.extend(
            m.mesh
                .indices
                .chunks_exact(3)
                .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
        );
    }
    Ok((vertices, triangles))
}

fn load_stl(path: &Path) -> Result<Raw, String> {
    let mut file = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let mesh = std::panic::catch_unwind(move || stl_io::read_stl(&mut file))
        .map_err(|_| "the STL reader failed on this file".to_string())?
        .map_err(|e| e.to_string())?;
    let vertices = mesh
        .vertices
        .iter()
        .map(|v| [v[0] as f64, v[1] as f64, v[2] as f64])
        .collect();
    let triangles = mesh
        .faces
        .iter()
        .map(|f| f.vertices.map(|i| i as u32))
        .collect();
    Ok((vertices, triangles))
}
