//! Triangle meshes from OBJ (tobj) and STL (stl_io) files.

use crate::model::Shape;
use nalgebra::{Point3, Vector3};
use std::path::Path;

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
    if triangles.is_empty() {
        return Err("the mesh has no triangles".into());
    }
    if let Some(v) = vertices.iter().find(|v| !v.iter().all(|c| c.is_finite())) {
        return Err(format!("vertex {v:?} is not finite"));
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
    let vertices = vertices
        .into_iter()
        .map(|v| Point3::new(v[0] * scale.x, v[1] * scale.y, v[2] * scale.z))
        .collect();
    Ok(Shape::Mesh {
        path: path.to_owned(),
        vertices,
        triangles,
    })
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
