//! Shapes → triangles with per-vertex normals, in the shape's own frame. Winding is not
//! relied upon: the rasteriser turns every normal towards the viewer.

use crate::model::Shape;
use nalgebra::{Point3, Vector3};
use std::f32::consts::PI;

/// A triangle soup with per-vertex normals (shape frame, m).
#[derive(Debug, Default, Clone)]
pub(crate) struct TriMesh {
    pub positions: Vec<Point3<f32>>,
    pub normals: Vec<Vector3<f32>>,
    pub triangles: Vec<[u32; 3]>,
}

impl TriMesh {
    fn push_vertex(&mut self, p: Point3<f32>, n: Vector3<f32>) -> u32 {
        self.positions.push(p);
        self.normals.push(n);
        (self.positions.len() - 1) as u32
    }

    /// Revolves a profile of (radius, z, normal radial component, normal z component) points
    /// about the z axis with `segments` steps; consecutive profile points form bands.
    fn lathe(&mut self, profile: &[(f32, f32, f32, f32)], segments: u32) {
        let seg = segments.max(3);
        let base = self.positions.len() as u32;
        for &(r, z, nr, nz) in profile {
            for k in 0..seg {
                let t = 2.0 * PI * k as f32 / seg as f32;
                let (s, c) = t.sin_cos();
                self.push_vertex(
                    Point3::new(r * c, r * s, z),
                    Vector3::new(nr * c, nr * s, nz),
                );
            }
        }
        for i in 0..profile.len().saturating_sub(1) as u32 {
            for k in 0..seg {
                let k1 = (k + 1) % seg;
                let (a, b) = (base + i * seg + k, base + i * seg + k1);
                let (c, d) = (base + (i + 1) * seg + k, base + (i + 1) * seg + k1);
                // Zero-radius rings give degenerate triangles; the rasteriser skips them.
                self.triangles.push([a, b, d]);
                self.triangles.push([a, d, c]);
            }
        }
    }
}

/// Profile of a hemisphere-capped band: `rings` steps of angle from `a0` to `a1` (rad,
/// measured from the equator) on a sphere of `radius` centred at height `zc`.
fn arc(radius: f32, zc: f32, a0: f32, a1: f32, rings: u32, out: &mut Vec<(f32, f32, f32, f32)>) {
    for i in 0..=rings {
        let a = a0 + (a1 - a0) * i as f32 / rings as f32;
        let (s, c) = a.sin_cos();
        out.push((radius * c, zc + radius * s, c, s));
    }
}

/// Tessellates `shape` with `segments` steps around round shapes.
pub(crate) fn tessellate(shape: &Shape, segments: u32) -> TriMesh {
    let seg = segments.clamp(3, 256);
    let rings = (seg / 2).max(2);
    let mut m = TriMesh::default();
    match shape {
        Shape::Box { size } => {
            let h = size.cast::<f32>() * 0.5;
            for axis in 0..3 {
                let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
                for sign in [-1.0f32, 1.0] {
                    let mut n = Vector3::zeros();
                    n[axis] = sign;
                    let base = m.positions.len() as u32;
                    for (su, sv) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                        let mut p = Vector3::zeros();
                        p[axis] = sign * h[axis];
                        p[u] = su * h[u];
                        p[v] = sv * h[v];
                        m.push_vertex(Point3::from(p), n);
                    }
                    m.triangles.push([base, base + 1, base + 2]);
                    m.triangles.push([base, base + 2, base + 3]);
                }
            }
        }
        Shape::Sphere { radius } => {
            let mut prof = Vec::new();
            arc(*radius as f32, 0.0, -PI / 2.0, PI / 2.0, rings, &mut prof);
            m.lathe(&prof, seg);
        }
        Shape::Capsule { radius, length } => {
            let (r, h) = (*radius as f32, 0.5 * *length as f32);
            let mut prof = Vec::new();
            arc(r, -h, -PI / 2.0, 0.0, rings / 2 + 1, &mut prof);
            arc(r, h, 0.0, PI / 2.0, rings / 2 + 1, &mut prof);
            m.lathe(&prof, seg);
        }
        Shape::Cylinder { radius, length } => {
            let (r, h) = (*radius as f32, 0.5 * *length as f32);
            // Duplicated rim rings give the caps flat normals and the side radial ones.
            let prof = [
                (0.0, -h, 0.0, -1.0),
                (r, -h, 0.0, -1.0),
                (r, -h, 1.0, 0.0),
                (r, h, 1.0, 0.0),
                (r, h, 0.0, 1.0),
                (0.0, h, 0.0, 1.0),
            ];
            // Bands 0–1 and 4–5 are the caps, 2–3 the side; 1–2 and 3–4 have zero area.
            m.lathe(&prof, seg);
        }
        Shape::Mesh {
            vertices,
            triangles,
            ..
        } => {
            // Flat shading: one normal per face (meshes have creases we should not smooth).
            for t in triangles {
                let Some(p) = t
                    .iter()
                    .map(|&i| vertices.get(i as usize).map(|v| v.cast::<f32>()))
                    .collect::<Option<Vec<_>>>()
                else {
                    continue;
                };
                let n = (p[1] - p[0])
                    .cross(&(p[2] - p[0]))
                    .try_normalize(1e-20)
                    .unwrap_or(Vector3::z());
                let a = m.push_vertex(p[0], n);
                let b = m.push_vertex(p[1], n);
                let c = m.push_vertex(p[2], n);
                m.triangles.push([a, b, c]);
            }
        }
    }
    m
}

/// Radius (m) of a sphere about the shape frame's origin containing the shape.
pub(crate) fn bounding_radius(shape: &Shape) -> f32 {
    (match shape {
        Shape::Box { size } => 0.5 * size.norm(),
        Shape::Sphere { radius } => *radius,
        Shape::Capsule { radius, length } => radius + 0.5 * length,
        Shape::Cylinder { radius, length } => (radius * radius + 0.25 * length * length).sqrt(),
        Shape::Mesh { vertices, .. } => {
            vertices.iter().map(|v| v.coords.norm()).fold(0.0, f64::max)
        }
    }) as f32
}
