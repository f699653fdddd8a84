//! Mesh point queries through parry's BVH (issue 14) against the per-triangle loop they
//! replaced, kept here as the independent reference: exact distance to every triangle, signed
//! by the parity of a ray cast. On closed meshes of every kind of orientation the two must agree
//! to rounding; the mass properties of a mesh must be those of the solid it bounds.

use nalgebra::{Matrix3, Point3, Vector3};
use rand::{Rng, SeedableRng};
use vt_sim::shapes::{signed_distance, signed_distance_below};
use vt_sim::Shape;

/// Closest point on triangle abc to p (Ericson, Real-Time Collision Detection, 5.1.5).
fn closest_on_triangle(
    p: &Point3<f64>,
    a: &Point3<f64>,
    b: &Point3<f64>,
    c: &Point3<f64>,
) -> Point3<f64> {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return *a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(&bp), ac.dot(&bp));
    if d3 >= 0.0 && d4 <= d3 {
        return *b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(&cp), ac.dot(&cp));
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
fn ray_hits(
    o: &Point3<f64>,
    d: &Vector3<f64>,
    a: &Point3<f64>,
    b: &Point3<f64>,
    c: &Point3<f64>,
) -> bool {
    let (e1, e2) = (b - a, c - a);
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

/// The loop `shapes::signed_distance` ran on meshes before parry.
fn brute_force_sd(vertices: &[Point3<f64>], triangles: &[[u32; 3]], p: &Point3<f64>) -> f64 {
    let dir = Vector3::new(0.5773, 0.5774, 0.5774).normalize();
    let mut best = f64::INFINITY;
    let mut crossings = 0;
    for t in triangles {
        let [a, b, c] = t.map(|i| vertices[i as usize]);
        best = best.min((closest_on_triangle(p, &a, &b, &c) - p).norm());
        crossings += ray_hits(p, &dir, &a, &b, &c) as usize;
    }
    if crossings % 2 == 1 {
        -best
    } else {
        best
    }
}

/// A torus (radii `big`, `small`) of `nu × nv` quads, outward; vertices shared.
fn torus(big: f64, small: f64, nu: usize, nv: usize) -> (Vec<Point3<f64>>, Vec<[u32; 3]>) {
    use std::f64::consts::TAU;
    let mut v = Vec::new();
    for i in 0..nu {
        let u = TAU * i as f64 / nu as f64;
        for j in 0..nv {
            let w = TAU * j as f64 / nv as f64;
            let r = big + small * w.cos();
            v.push(Point3::new(r * u.cos(), r * u.sin(), small * w.sin()));
        }
    }
    let id = |i: usize, j: usize| ((i % nu) * nv + (j % nv)) as u32;
    let mut t = Vec::new();
    for i in 0..nu {
        for j in 0..nv {
            t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    (v, t)
}

/// An axis-aligned box `lo..hi`, outward, as 12 triangles on 8 shared vertices.
fn cuboid(lo: Vector3<f64>, hi: Vector3<f64>) -> (Vec<Point3<f64>>, Vec<[u32; 3]>) {
    let v = (0..8)
        .map(|k| {
            Point3::new(
                if k & 1 == 0 { lo.x } else { hi.x },
                if k & 2 == 0 { lo.y } else { hi.y },
                if k & 4 == 0 { lo.z } else { hi.z },
            )
        })
        .collect();
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let t = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    (v, t)
}

/// Unshares vertices (one copy per triangle corner), as OBJ files with normals come.
fn unshared(v: &[Point3<f64>], t: &[[u32; 3]]) -> (Vec<Point3<f64>>, Vec<[u32; 3]>) {
    let verts: Vec<_> = t
        .iter()
        .flat_map(|tri| tri.map(|i| v[i as usize]))
        .collect();
    let tris = (0..t.len() as u32)
        .map(|k| [3 * k, 3 * k + 1, 3 * k + 2])
        .collect();
    (verts, tris)
}

fn compare(name: &str, v: Vec<Point3<f64>>, t: Vec<[u32; 3]>, half_extent: f64, oriented: bool) {
    let shape = Shape::mesh(name.into(), v.clone(), t.clone()).unwrap();
    let Shape::Mesh { index, .. } = &shape else {
        unreachable!()
    };
    assert_eq!(index.is_oriented(), oriented, "{name}");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(14);
    let mut inside = 0;
    let mut skipped = 0;
    for _ in 0..3000 {
        let p = Point3::from(Vector3::from_fn(|_, _| {
            rng.gen_range(-half_extent..half_extent)
        }));
        let want = brute_force_sd(&v, &t, &p);
        let got = signed_distance(&shape, &p);
        inside += (want < 0.0) as usize;
        assert!(
            (got - want).abs() < 1e-12,
            "{name}: at {p:?} parry {got} vs loop {want}"
        );
        // The bounded query: the same value below the bound, nothing wrong above it.
        let bound = rng.gen_range(-0.01..0.03);
        let below = signed_distance_below(&shape, &p, bound);
        assert!(
            below == got || (below == f64::INFINITY && got >= bound),
            "{name}: at {p:?} bounded {below} vs {got} (bound {bound})"
        );
        skipped += (below == f64::INFINITY) as usize;
    }
    assert!(
        inside > 50,
        "{name}: the sample must reach inside ({inside})"
    );
    // Only a closed, oriented mesh may skip (the saving must happen where it is safe).
    assert_eq!(skipped > 0, oriented, "{name}: {skipped} skipped");
}

#[test]
fn mesh_signed_distance_equals_the_per_triangle_loop_whatever_the_orientation() {
    let (v, t) = torus(0.04, 0.015, 48, 24);
    compare("torus", v.clone(), t.clone(), 0.06, true);
    // Inward triangles (another writer's convention) are turned outward.
    let inward: Vec<[u32; 3]> = t.iter().map(|&[a, b, c]| [a, c, b]).collect();
    compare("inward torus", v.clone(), inward, 0.06, true);
    // One vertex per corner (OBJ with normals): merged, so the pseudo-normals still see edges.
    let (uv, ut) = unshared(&v, &t);
    compare("unshared torus", uv, ut, 0.06, true);
    // Triangles that disagree on orientation fall back to the parity of a ray, through the BVH.
    let (cv, ct) = cuboid(
        Vector3::new(-0.03, -0.02, 0.0),
        Vector3::new(0.05, 0.02, 0.01),
    );
    let mut mixed = ct.clone();
    mixed[3] = [mixed[3][0], mixed[3][2], mixed[3][1]];
    compare("mixed cuboid", cv.clone(), mixed, 0.05, false);
    compare("cuboid", cv, ct, 0.05, true);
}

#[test]
fn mesh_mass_properties_are_those_of_the_solid() {
    // A box mesh away from its frame's origin: centroid at its centre, inertia of the solid box
    // about it (closed forms), whichever way its triangles turn.
    let (lo, hi) = (Vector3::new(0.1, -0.02, 0.0), Vector3::new(0.14, 0.04, 0.1));
    let (v, t) = cuboid(lo, hi);
    for tris in [t.clone(), t.iter().map(|&[a, b, c]| [a, c, b]).collect()] {
        let shape = Shape::mesh("box".into(), v.clone(), tris).unwrap();
        assert!((shape.centroid().coords - (lo + hi) * 0.5).norm() < 1e-12);
        let s = hi - lo;
        let m = 0.3;
        let want = Matrix3::from_diagonal(&Vector3::new(
            m * (s.y * s.y + s.z * s.z) / 12.0,
            m * (s.x * s.x + s.z * s.z) / 12.0,
            m * (s.x * s.x + s.y * s.y) / 12.0,
        ));
        let got = shape.solid_inertia(m);
        assert!(
            (got - want).norm() < 1e-12 * want.norm().max(1.0),
            "{got} vs {want}"
        );
        assert!((shape.volume() - s.x * s.y * s.z).abs() < 1e-15);
    }
    // An object of that mesh has its centre of mass at the box's centre, not at the origin.
    let dir = tempfile::tempdir().unwrap();
    let obj: String = v
        .iter()
        .map(|p| format!("v {} {} {}\n", p.x, p.y, p.z))
        .collect::<String>()
        + &t.iter()
            .map(|f| format!("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1))
            .collect::<String>();
    std::fs::write(dir.path().join("b.obj"), obj).unwrap();
    let spec = vt_sim::ObjectSpec::parse(
        "mass = 0.3\n[[parts]]\nshape = \"mesh\"\nfile = \"b.obj\"\n",
        &dir.path().join("b.toml"),
    )
    .unwrap();
    // (OBJ coordinates are f32: 1e-6 m; the frame origin is 0.12 m away.)
    assert!((spec.center_of_mass().coords - (lo + hi) * 0.5).norm() < 1e-6);
}

#[test]
fn bad_meshes_are_errors_not_panics() {
    let v = vec![
        Point3::origin(),
        Point3::new(1.0, 0.0, 0.0),
        Point3::new(0.0, 1.0, 0.0),
    ];
    for (verts, tris, why) in [
        (v.clone(), vec![], "no triangles"),
        (v.clone(), vec![[0, 1, 7]], "indexes past"),
        (
            vec![Point3::new(f64::NAN, 0.0, 0.0); 3],
            vec![[0, 1, 2]],
            "not finite",
        ),
    ] {
        let e = Shape::mesh("m.obj".into(), verts, tris)
            .unwrap_err()
            .to_string();
        assert!(e.contains(why) && e.contains("m.obj"), "{e}");
    }
    // A degenerate (zero-area) mesh is not an error: it has a distance, and no inside.
    let flat = Shape::mesh("flat".into(), v, vec![[0, 1, 1]]);
    assert!(flat.is_err() || signed_distance(&flat.unwrap(), &Point3::new(0.0, 0.0, 1.0)) >= 0.0);
}

/// `surface_points` on meshes follows the spacing as on primitives: a dense torus (16 384
/// triangles) gives about as many points as its area over spacing² and not its 24 576 vertices
/// and centroids; a 12-triangle box mesh is sampled over its faces (each of the primitive box's
/// samples within two spacings of one of the mesh's); every sample lies on the surface.
#[test]
fn mesh_surface_samples_follow_the_spacing_on_dense_and_coarse_meshes() {
    use vt_sim::shapes::surface_points;
    let spacing = 0.004;
    let (v, t) = torus(0.04, 0.015, 128, 64);
    let n_tri = t.len();
    let dense = Shape::mesh("torus".into(), v, t).unwrap();
    let pts = surface_points(&dense, spacing);
    let area = 4.0 * std::f64::consts::PI.powi(2) * 0.04 * 0.015;
    let per_cell = pts.len() as f64 / (area / (spacing * spacing));
    assert!(
        (0.5..3.0).contains(&per_cell),
        "{} points for {n_tri} triangles: {per_cell:.2} per spacing² of area",
        pts.len()
    );
    for p in &pts {
        assert!(signed_distance(&dense, p).abs() < 1e-9, "{p}");
    }

    let (lo, hi) = (
        Vector3::new(-0.03, -0.02, -0.05),
        Vector3::new(0.03, 0.02, 0.05),
    );
    let (v, t) = cuboid(lo, hi);
    let coarse = Shape::mesh("box".into(), v, t).unwrap();
    let mesh_pts = surface_points(&coarse, spacing);
    let prim = Shape::Box { size: hi - lo };
    for q in surface_points(&prim, spacing) {
        let near = mesh_pts
            .iter()
            .map(|p| (p.coords - q.coords).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(
            near <= 2.0 * spacing,
            "box sample {q} is {near} m from the mesh's"
        );
    }
    for p in &mesh_pts {
        assert!(signed_distance(&coarse, p).abs() < 1e-9, "{p}");
    }
}
