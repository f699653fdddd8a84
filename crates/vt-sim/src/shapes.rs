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
/// points per face/ring). Meshes return their vertices and triangle centroids.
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
            out.extend(vertices.iter().copied());
            for t in triangles {
                let c = t
                    .iter()
                    .map(|&i| vertices[i as usize].coords)
                    .sum::<Vector3<f64>>()
                    / 3.0;
                out.push(Point3::from(c));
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
/// Meshes: exact distance to the nearest triangle, signed by the parity of a ray cast (the mesh
/// should be closed; O(triangles) per query).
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
        Shape::Mesh {
            vertices,
            triangles,
            ..
        } => mesh_sd(vertices, triangles, p),
    }
}

fn mesh_sd(vertices: &[Point3<f64>], triangles: &[[u32; 3]], p: &Point3<f64>) -> f64 {
    let mut best = f64::INFINITY;
    let mut crossings = 0usize;
    // Ray along a fixed irrational direction, so that it rarely grazes an edge exactly.
    let dir = Vector3::new(0.5773, 0.5774, 0.5774).normalize();
    for t in triangles {
        let [a, b, c] = t.map(|i| vertices[i as usize]);
        best = best.min((closest_on_triangle(p, &a, &b, &c) - p).norm());
        if ray_hits_triangle(p, &dir, &a, &b, &c) {
            crossings += 1;
        }
    }
    if crossings % 2 == 1 {
        -best
    } else {
        best
    }
}

/// Closest point on triangle abc to p (Ericson, Real-Time Collision Detection, 5.1.5).
fn closest_on_triangle(
    p: &Point3<f64>,
    a: &Point3<f64>,
    b: &Point3<f64>,
    c: &Point3<f64>,
) -> Point3<f64> {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(&ap);
    let d2 = ac.dot(&ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return *a;
    }
    let bp = p - b;
    let d3 = ab.dot(&bp);
    let d4 = ac.dot(&bp);
    if d3 >= 0.0 && d4 <= d3 {
        return *b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let d5 = ab.dot(&cp);
    let d6 = ac.dot(&cp);
    if d6 >= 0.0 && d5 <= d6 {
        return *c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

/// Möller–Trumbore ray/triangle test (ray from `o` along `d`, t > 0).
fn ray_hits_triangle(
    o: &Point3<f64>,
    d: &Vector3<f64>,
    a: &Point3<f64>,
    b: &Point3<f64>,
    c: &Point3<f64>,
) -> bool {
    let e1 = b - a;
    let e2 = c - a;
    let h = d.cross(&e2);
    let det = e1.dot(&h);
    if det.abs() < 1e-14 {
        return false;
    }
    let inv = 1.0 / det;
    let s = o - a;
    let u = inv * s.dot(&h);
    if !(0.0..=1.0).contains(&u) {
        return false;
    }
    let q = s.cross(&e1);
    let v = inv * d.dot(&q);
    if v < 0.0 || u + v > 1.0 {
        return false;
    }
    inv * e2.dot(&q) > 1e-12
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
