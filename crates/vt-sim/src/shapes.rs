//! Geometry helpers on [`Shape`]s that do not need a physics backend: support heights, surface
//! sampling and signed distances. Used to place objects, by grasp synthesis and by rendering.

use crate::model::Shape;
use nalgebra::{Isometry3, Point3, Vector3};
use std::f64::consts::PI;

/// Lowest z (m) of `shape` placed at `origin` (a pose in some frame), in that frame.
pub fn min_z(shape: &Shape, origin: &Isometry3<f64>) -> f64 {
    let c = origin.translation.vector.z;
    let r = origin.rotation.to_rotation_matrix();
    // Local z axis in the outer frame; its z component decides cylinder/capsule extents.
    let az = r.matrix()[(2, 2)];
    match shape {
        Shape::Box { size } => {
            let row = r.matrix().row(2);
            c - 0.5 * (row[0].abs() * size.x + row[1].abs() * size.y + row[2].abs() * size.z)
        }
        Shape::Sphere { radius } => c - radius,
        Shape::Capsule { radius, length } => c - 0.5 * length * az.abs() - radius,
        Shape::Cylinder { radius, length } => {
            c - 0.5 * length * az.abs() - radius * (1.0 - az * az).max(0.0).sqrt()
        }
        Shape::Mesh { vertices, .. } => vertices
            .iter()
            .map(|v| (origin * v).z)
            .fold(f64::INFINITY, f64::min),
    }
}

/// Points on the surface of `shape` in its own frame, about `spacing` m apart (at least a few
/// points per face/ring). Meshes: their vertices, then points on each triangle on a barycentric
/// grid `spacing` apart (its centroid when it is smaller), one point kept per cube of a
/// `spacing` grid, vertices first; so a dense scan gives about as many points as a primitive of
/// its size (a 5 120-triangle sphere gave 7 682 vertices and centroids at any spacing, 8× the
/// primitive sphere's points at 4 mm, and the grasp search and the harness's off-table check
/// cost grew with them), and a coarse mesh's large faces are sampled too. The extreme points of
/// a mesh are within √3·`spacing` of a sample.
pub fn surface_points(shape: &Shape, spacing: f64) -> Vec<Point3<f64>> {
    let spacing = spacing.max(1e-4);
    let n_of = |len: f64| ((len / spacing).ceil() as usize).clamp(2, 200);
    let mut out = Vec::new();
    match shape {
        Shape::Box { size } => {
            let h = size * 0.5;
            for axis in 0..3 {
                let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
                let (nu, nv) = (n_of(size[u]), n_of(size[v]));
                for sign in [-1.0, 1.0] {
                    for i in 0..=nu {
                        for j in 0..=nv {
                            let mut p = Vector3::zeros();
                            p[axis] = sign * h[axis];
                            p[u] = -h[u] + size[u] * i as f64 / nu as f64;
                            p[v] = -h[v] + size[v] * j as f64 / nv as f64;
                            out.push(Point3::from(p));
                        }
                    }
                }
            }
        }
        Shape::Sphere { radius } => {
            sphere_points(*radius, Vector3::zeros(), spacing, 1.0, &mut out)
        }
        Shape::Capsule { radius, length } => {
            ring_points(*radius, *length, spacing, &mut out);
            sphere_points(
                *radius,
                Vector3::z() * (length * 0.5),
                spacing,
                1.0,
                &mut out,
            );
            sphere_points(
                *radius,
                -Vector3::z() * (length * 0.5),
                spacing,
                -1.0,
                &mut out,
            );
        }
        Shape::Cylinder { radius, length } => {
            ring_points(*radius, *length, spacing, &mut out);
            let nr = n_of(*radius);
            for s in [-0.5, 0.5] {
                for i in 0..=nr {
                    let rr = radius * i as f64 / nr as f64;
                    let nt = ((2.0 * PI * rr / spacing).ceil() as usize).clamp(1, 400);
                    for k in 0..nt {
                        let t = 2.0 * PI * k as f64 / nt as f64;
                        out.push(Point3::new(rr * t.cos(), rr * t.sin(), s * length));
                    }
                }
            }
        }
        Shape::Mesh {
            vertices,
            triangles,
            ..
        } => {
            let mut cells = std::collections::HashSet::new();
            let mut keep = |p: Point3<f64>| {
                let c = (p.coords / spacing).map(|x| x.floor() as i64);
                if cells.insert((c.x, c.y, c.z)) {
                    out.push(p);
                }
            };
            vertices.iter().copied().for_each(&mut keep);
            for t in triangles {
                let [a, b, c] = t.map(|i| vertices[i as usize].coords);
                let longest = (b - a).norm().max((c - b).norm()).max((a - c).norm());
                let n = ((longest / spacing).ceil() as usize).clamp(1, 200);
                if n == 1 {
                    keep(Point3::from((a + b + c) / 3.0));
                    continue;
                }
                for i in 0..=n {
                    for j in 0..=n - i {
                        let k = n - i - j;
                        keep(Point3::from(
                            (a * i as f64 + b * j as f64 + c * k as f64) / n as f64,
                        ));
                    }
                }
            }
        }
    }
    out
}

fn ring_points(radius: f64, length: f64, spacing: f64, out: &mut Vec<Point3<f64>>) {
    let nz = ((length / spacing).ceil() as usize).clamp(1, 400);
    let nt = ((2.0 * PI * radius / spacing).ceil() as usize).clamp(6, 400);
    for i in 0..=nz {
        let z = -0.5 * length + length * i as f64 / nz as f64;
        for k in 0..nt {
            let t = 2.0 * PI * k as f64 / nt as f64;
            out.push(Point3::new(radius * t.cos(), radius * t.sin(), z));
        }
    }
}

/// Points on a sphere (or the hemisphere `z·hemi ≥ 0` when `hemi` is ±1 and called for caps).
fn sphere_points(
    radius: f64,
    c: Vector3<f64>,
    spacing: f64,
    hemi: f64,
    out: &mut Vec<Point3<f64>>,
) {
    let n = ((4.0 * PI * radius * radius / (spacing * spacing)).ceil() as usize).clamp(12, 4000);
    // Fibonacci sphere: evenly spread, deterministic.
    let golden = PI * (3.0 - 5f64.sqrt());
    for i in 0..n {
        let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
        let r = (1.0 - z * z).sqrt();
        let t = golden * i as f64;
        let p = Vector3::new(r * t.cos(), r * t.sin(), z);
        let full_sphere = c == Vector3::zeros();
        if full_sphere || p.z * hemi >= 0.0 {
            out.push(Point3::from(c + p * radius));
        }
    }
}

/// Signed distance (m) from a point in the shape's frame to its surface: negative inside.
/// Meshes: exact distance to the nearest triangle through the mesh's BVH, inside by its
/// pseudo-normals (see [`crate::MeshIndex`]; the mesh should be closed).
pub fn signed_distance(shape: &Shape, p: &Point3<f64>) -> f64 {
    match shape {
        Shape::Box { size } => box_sd(&(size * 0.5), &p.coords),
        Shape::Sphere { radius } => p.coords.norm() - radius,
        Shape::Capsule { radius, length } => {
            let z = p.z.clamp(-0.5 * length, 0.5 * length);
            (p.coords - Vector3::new(0.0, 0.0, z)).norm() - radius
        }
        Shape::Cylinder { radius, length } => {
            let d = Vector3::new(p.coords.xy().norm() - radius, p.z.abs() - 0.5 * length, 0.0);
            d.x.max(d.y).min(0.0) + Vector3::new(d.x.max(0.0), d.y.max(0.0), 0.0).norm()
        }
        Shape::Mesh { index, .. } => index.signed_distance(p),
    }
}

/// [`signed_distance`] where it is below `bound`; elsewhere possibly just `f64::INFINITY`
/// (some value ≥ `bound`). The minimum of distances over many points, the grasp search's
/// question, is the same for a fraction of the cost on meshes (see
/// [`crate::MeshIndex::signed_distance_below`]); primitives are exact anyway.
pub fn signed_distance_below(shape: &Shape, p: &Point3<f64>, bound: f64) -> f64 {
    match shape {
        Shape::Mesh { index, .. } => index
            .signed_distance_below(p, bound)
            .unwrap_or(f64::INFINITY),
        _ => signed_distance(shape, p),
    }
}

fn box_sd(h: &Vector3<f64>, p: &Vector3<f64>) -> f64 {
    let q = p.abs() - h;
    q.sup(&Vector3::zeros()).norm() + q.x.max(q.y).max(q.z).min(0.0)
}

/// Outward unit normal of the shape's surface nearest to `p` (central differences of the
/// signed distance; exact enough for grasp metrics and shading).
pub fn surface_normal(shape: &Shape, p: &Point3<f64>) -> Vector3<f64> {
    let h = 1e-5;
    let mut g = Vector3::zeros();
    for i in 0..3 {
        let mut e = Vector3::zeros();
        e[i] = h;
        g[i] = signed_distance(shape, &(p + e)) - signed_distance(shape, &(p - e));
    }
    g.try_normalize(1e-12).unwrap_or(Vector3::z())
}
