//! Grasp quality: force closure and the Ferrari–Canny ε metric of a set of contacts on an
//! object, with Coulomb friction and soft-finger (torsional) friction.
//!
//! # The model
//! Each contact is a point `p` on the object and the *inward* unit normal `n` (the direction in
//! which the finger pushes), object frame, metres. With unit normal force, a contact can apply
//! any wrench in the convex hull of its *primitive wrenches* (force, torque about the reference
//! point `c` divided by the characteristic length `L`):
//!
//! - `k` friction-cone edges `f = n + μ (cos θ t₁ + sin θ t₂)`, `θ = 2πj/k`, torque `(p − c) × f`;
//! - two torsional generators `f = n`, torque `(p − c) × n ± γ n` (soft finger, `γ` in m: the
//!   largest moment about the normal is `γ f_n`).
//!
//! This is the inner linearisation of the elliptic soft-finger limit surface
//! `|f_t|²/μ² + τ_n²/γ² ≤ f_n²` (Howe & Cutkosky 1996; Ciocarlie, Lackner & Allen 2007): it
//! under- rather than over-estimates what a contact can do. Without torsion (γ = 0, hard point
//! contacts) two antipodal contacts on a sphere cannot resist a torque about the line joining
//! them; with it they can, as a finger pad does.
//!
//! The *grasp wrench space* is the convex hull of the primitive wrenches of all contacts (the
//! sum of normal forces is at most 1: Ferrari & Canny 1992's "L1" metric, as in GraspIt!).
//! The grasp is *force closure* when the origin lies strictly inside it, and
//! **ε = the radius of the largest origin-centred ball inside it** (0 when not force closure):
//! the smallest wrench, in the worst direction, that the grasp resists per unit of total normal
//! force.
//!
//! # Units: why ε is dimensionless
//! Forces are per unit normal force (dimensionless); torques are divided by the object's
//! characteristic length `L`, by default its **largest distance from its centre of mass to its
//! surface** ([`TorqueScale::of_object`], GraspIt!'s `maxRadius` convention), so that torque and
//! force coordinates are commensurate and ε does not change with the unit of length. A sphere
//! of radius r has L = r; ε is then invariant to scaling the whole grasp (with γ/L fixed).
//!
//! # Exact computation
//! ε is the distance from the origin to the nearest facet of the 6-D hull, computed exactly by
//! a Quickhull (furthest-point insertion with simplicial facets) in [`wrench_space_quality`].
//! Why not a library: the `qhull` crate needs libclang at build time (bindgen), which the
//! project's machines lack, and `chull` cannot compute determinants above 4-D. The result is
//! *certified*: every wrench is checked to lie inside every facet, and the reported
//! [`QualityReport::weakest_direction`] `u` has support `max_i wᵢ·u = ε` (see [`support`]). If
//! a degenerate configuration trips the floating-point geometry, the wrenches are joggled by at
//! most 1e-7 of their size (deterministically) and the hull is rebuilt, as Qhull's `QJ` does.

use crate::{Result, TaskError};
use nalgebra::{Matrix5, Point3, Vector3};
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use vt_sim::ObjectSpec;

/// A wrench in the grasp wrench space: `[f_x, f_y, f_z, τ_x/L, τ_y/L, τ_z/L]`, object frame
/// (force per unit total normal force; torque about the reference point over `L`).
pub type Wrench = [f64; 6];

/// One contact on the object, object frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GraspContact {
    /// Contact point on the object's surface (m).
    pub point: Point3<f64>,
    /// Inward normal: the direction the finger pushes, into the object (any non-zero length;
    /// it is normalised).
    pub normal: Vector3<f64>,
}

impl GraspContact {
    /// A contact at `point` pushing along `normal` (inward).
    pub fn new(point: Point3<f64>, normal: Vector3<f64>) -> Self {
        Self { point, normal }
    }
}

/// The reference point for torques and the characteristic length that makes them commensurate
/// with forces (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TorqueScale {
    /// Point about which torques are taken, object frame (m); usually the centre of mass.
    pub center: Point3<f64>,
    /// Characteristic length L (m, > 0): torques are divided by it.
    pub length: f64,
}

impl TorqueScale {
    /// The object's centre of mass and its largest distance to the object's surface (sampled
    /// every 2 mm; exact for spheres and boxes, whose extreme points are samples, within 3.5 mm
    /// for meshes).
    pub fn of_object(object: &ObjectSpec) -> Result<Self> {
        let center = object.center_of_mass();
        let length = object
            .surface_points(0.002)
            .iter()
            .map(|p| (p - center).norm())
            .fold(0.0, f64::max);
        let s = Self { center, length };
        s.validate()?;
        Ok(s)
    }

    fn validate(&self) -> Result<()> {
        if !(self.length.is_finite() && self.length > 0.0) {
            return Err(invalid(
                "torque scale length",
                format!("{} m must be a positive length", self.length),
            ));
        }
        if !self.center.iter().all(|v| v.is_finite()) {
            return Err(invalid(
                "torque scale center",
                format!("{:?} must be finite", self.center),
            ));
        }
        Ok(())
    }
}

/// How contacts transmit wrenches (every field documented with its default and why).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GraspQualityConfig {
    /// Coulomb friction coefficient μ (default: 0.5). Half the simulated finger–object
    /// coefficient (1.0, Adroit's geom friction): the usual margin in grasp planning (GraspIt!
    /// and Dex-Net evaluate with μ = 0.5), so a grasp that passes does not rely on all of the
    /// simulator's friction.
    pub friction: f64,
    /// Edges of the linearised friction cone (default: 8, as GraspIt!; the inscribed polygon
    /// keeps cos(π/8) = 92 % of the cone's reach in its worst direction).
    pub cone_edges: usize,
    /// Torsional friction coefficient γ (m): the largest moment about the normal is γ·f_n
    /// (default: 0.005, MuJoCo's default torsional friction, geom `friction[1]`, which the
    /// Adroit models run with; it is also (2/3)·μ·a for a 7.5 mm contact patch with μ = 1).
    /// 0 gives hard point contacts.
    pub torsional_friction: f64,
}

impl Default for GraspQualityConfig {
    fn default() -> Self {
        Self {
            friction: 0.5,
            cone_edges: 8,
            torsional_friction: 0.005,
        }
    }
}

impl GraspQualityConfig {
    /// Validates: μ finite ≥ 0, 3 ≤ cone_edges ≤ 64, γ finite ≥ 0.
    pub fn build(&self) -> Result<GraspQuality> {
        if !(self.friction.is_finite() && self.friction >= 0.0) {
            return Err(invalid(
                "grasp quality friction",
                format!("μ = {} must be finite and ≥ 0", self.friction),
            ));
        }
        if !(3..=64).contains(&self.cone_edges) {
            return Err(invalid(
                "grasp quality cone_edges",
                format!("{} must be in 3..=64", self.cone_edges),
            ));
        }
        if !(self.torsional_friction.is_finite() && self.torsional_friction >= 0.0) {
            return Err(invalid(
                "grasp quality torsional_friction",
                format!("γ = {} m must be finite and ≥ 0", self.torsional_friction),
            ));
        }
        Ok(GraspQuality { cfg: self.clone() })
    }
}

/// The built metric: turns contacts into primitive wrenches and measures their hull.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspQuality {
    cfg: GraspQualityConfig,
}

/// The quality of a grasp (or of any wrench set).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct QualityReport {
    /// Whether the origin lies strictly inside the grasp wrench space (ε > 1e-9 · wrench size).
    pub force_closure: bool,
    /// Ferrari–Canny ε (dimensionless, ≥ 0; 0 when not force closure).
    pub epsilon: f64,
    /// Signed distance from the origin to the nearest facet: ε when positive, otherwise how far
    /// the origin is outside (negative) — a graded measure for search even without closure.
    pub signed_distance: f64,
    /// A unit wrench direction in which the grasp is weakest: `support(wrenches, u)` equals
    /// `signed_distance` (for a degenerate, lower-dimensional wrench set: a direction with
    /// support ≤ 0, i.e. a wrench the grasp cannot resist at all).
    pub weakest_direction: Wrench,
    /// Lift capacity: the largest upward force (object frame +z, through the torque reference
    /// point, with no torque — what holding the object's weight against gravity takes) that the
    /// grasp applies per unit total normal force; 0 when not force closure. ε is the worst case
    /// over every direction, this is the task's direction: a grasp far from the centre of mass
    /// must cancel gravity's torque too and carries less. The total normal force needed to hold
    /// a weight W is `W / lift`.
    #[serde(default)]
    pub lift: f64,
    /// Number of primitive wrenches.
    pub num_wrenches: usize,
    /// Number of facets of the hull (0 when the wrench set is not full-dimensional).
    pub num_facets: usize,
}

impl GraspQuality {
    /// The configuration.
    pub fn config(&self) -> &GraspQualityConfig {
        &self.cfg
    }

    /// Primitive wrenches of `contacts` (module docs), `cone_edges + 2` per contact with
    /// friction and torsion (fewer without), appended to `out` after clearing it.
    ///
    /// Errors ([`TaskError::Invalid`], naming the contact): a non-finite point or normal, a
    /// zero normal, or an invalid `scale`.
    pub fn wrenches_into(
        &self,
        contacts: &[GraspContact],
        scale: &TorqueScale,
        out: &mut Vec<Wrench>,
    ) -> Result<()> {
        out.clear();
        scale.validate()?;
        let normals = contacts
            .iter()
            .enumerate()
            .map(|(i, c)| {
                if !(c.point.iter().chain(c.normal.iter()).all(|v| v.is_finite())) {
                    return Err(invalid(
                        format!("grasp contact {i}"),
                        format!("point {:?} / normal {:?} must be finite", c.point, c.normal),
                    ));
                }
                c.normal.try_normalize(1e-12).ok_or_else(|| {
                    invalid(
                        format!("grasp contact {i}"),
                        format!("normal {:?} is zero", c.normal),
                    )
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let (mu, gamma, k) = (
            self.cfg.friction,
            self.cfg.torsional_friction,
            self.cfg.cone_edges,
        );
        let inv_l = 1.0 / scale.length;
        let mut push = |r: &Vector3<f64>, f: Vector3<f64>, extra: Vector3<f64>| {
            let t = (r.cross(&f) + extra) * inv_l;
            out.push([f.x, f.y, f.z, t.x, t.y, t.z]);
        };
        for (i, (c, n)) in contacts.iter().zip(&normals).enumerate() {
            let r = c.point - scale.center;
            if mu > 0.0 {
                let (t1, t2) = tangent_basis(contacts, i, n, &r);
                for j in 0..k {
                    let th = 2.0 * std::f64::consts::PI * j as f64 / k as f64;
                    push(
                        &r,
                        n + (t1 * th.cos() + t2 * th.sin()) * mu,
                        Vector3::zeros(),
                    );
                }
            }
            if gamma > 0.0 {
                push(&r, *n, n * gamma);
                push(&r, *n, -n * gamma);
            } else if mu == 0.0 {
                push(&r, *n, Vector3::zeros());
            }
        }
        Ok(())
    }

    /// Primitive wrenches of `contacts` (see [`GraspQuality::wrenches_into`]).
    pub fn wrenches(&self, contacts: &[GraspContact], scale: &TorqueScale) -> Result<Vec<Wrench>> {
        let mut out = Vec::new();
        self.wrenches_into(contacts, scale, &mut out)?;
        Ok(out)
    }

    /// Force closure and ε of a grasp. Fewer than 7 primitive wrenches, or contacts whose
    /// wrenches span less than 6 dimensions, give `force_closure = false`, ε = 0 (not an error).
    pub fn evaluate(
        &self,
        contacts: &[GraspContact],
        scale: &TorqueScale,
    ) -> Result<QualityReport> {
        let w = self.wrenches(contacts, scale)?;
        wrench_space_quality(&w)
    }
}

/// Support function of a wrench set: `max_i wᵢ·u` (−∞ for an empty set). The grasp resists
/// every wrench direction `u` with support ≥ ε, and ε is the minimum over unit `u`.
pub fn support(wrenches: &[Wrench], u: &Wrench) -> f64 {
    wrenches
        .iter()
        .map(|w| dot(w, u))
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Force closure and ε of an arbitrary wrench set (the hull of `wrenches` in 6-D), exactly
/// (module docs). Errors ([`TaskError::Invalid`]): a non-finite wrench, or a hull that fails its
/// certificate even after joggling (not seen in tests; reported rather than guessed).
pub fn wrench_space_quality(wrenches: &[Wrench]) -> Result<QualityReport> {
    if let Some((i, w)) = wrenches
        .iter()
        .enumerate()
        .find(|(_, w)| !w.iter().all(|v| v.is_finite()))
    {
        return Err(invalid(
            format!("wrench {i}"),
            format!("{w:?} must be finite"),
        ));
    }
    let size = wrenches.iter().map(norm).fold(0.0, f64::max);
    let degenerate = |u: Wrench, s: f64| QualityReport {
        force_closure: false,
        epsilon: 0.0,
        signed_distance: s,
        weakest_direction: u,
        lift: 0.0,
        num_wrenches: wrenches.len(),
        num_facets: 0,
    };
    if size == 0.0 {
        return Ok(degenerate([1.0, 0.0, 0.0, 0.0, 0.0, 0.0], 0.0));
    }
    let mut last_failure = String::new();
    for (attempt, joggle) in [0.0, 1e-11, 1e-9, 1e-7].into_iter().enumerate() {
        let pts: Vec<Wrench> = if joggle == 0.0 {
            wrenches.to_vec()
        } else {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(attempt as u64);
            wrenches
                .iter()
                .map(|w| w.map(|v| v + joggle * size * rng.gen_range(-1.0..1.0)))
                .collect()
        };
        match quickhull(&pts, size) {
            Ok(Hull::Degenerate(u)) => {
                // Lower-dimensional: the origin cannot be interior. Report the support in u.
                let s = support(wrenches, &u).min(0.0);
                return Ok(degenerate(u, s));
            }
            Ok(Hull::Full(facets)) => {
                let tol = 1e-9 * size;
                let (normal, offset) = facets
                    .iter()
                    .map(|f| (f.normal, f.offset))
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .expect("a full-dimensional hull has facets");
                // The certificate is checked on the *input* wrenches: every one inside every
                // facet (up to the joggle), and the weakest facet touches the input.
                let slack = tol + 2.0 * joggle * size * 6f64.sqrt();
                let outside = facets.iter().any(|f| {
                    wrenches
                        .iter()
                        .any(|w| dot(&f.normal, w) > f.offset + slack + 1e-7 * size)
                });
                let s = support(wrenches, &normal);
                if outside || (s - offset).abs() > slack + 1e-9 * size {
                    last_failure = format!(
                        "hull certificate failed (joggle {joggle:e}): support {s} vs facet {offset}"
                    );
                    continue;
                }
                let fc = s > tol;
                // Where the ray from the origin along +z leaves the hull (inside it: the origin).
                let lift = if fc {
                    facets
                        .iter()
                        .filter(|f| f.normal[2] > 1e-12)
                        .map(|f| f.offset / f.normal[2])
                        .fold(f64::INFINITY, f64::min)
                } else {
                    0.0
                };
                return Ok(QualityReport {
                    force_closure: fc,
                    epsilon: if fc { s } else { 0.0 },
                    signed_distance: s,
                    weakest_direction: normal,
                    lift,
                    num_wrenches: wrenches.len(),
                    num_facets: facets.len(),
                });
            }
            Err(msg) => last_failure = format!("{msg} (joggle {joggle:e})"),
        }
    }
    Err(invalid("grasp wrench hull", last_failure))
}

fn invalid(what: impl Into<String>, message: String) -> TaskError {
    TaskError::Invalid {
        what: what.into(),
        message,
    }
}

/// Tangent basis (t₁, t₂) at contact `i` with unit normal `n`, chosen from the geometry so that
/// a rigid motion of all contacts (and the centre) moves the friction-cone edges with them:
/// t₁ is the tangential part of the direction to the next contact that has one, else of the
/// lever arm `r`, else of a fixed axis (only then is the cone's rotation about n arbitrary).
fn tangent_basis(
    contacts: &[GraspContact],
    i: usize,
    n: &Vector3<f64>,
    r: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let p = contacts[i].point;
    let m = contacts.len();
    let candidates = (1..m).map(|k| contacts[(i + k) % m].point - p).chain([
        *r,
        Vector3::x(),
        Vector3::y(),
        Vector3::z(),
    ]);
    for d in candidates {
        let tangential = d - n * n.dot(&d);
        let len = d.norm();
        if len > 0.0 && tangential.norm() > 1e-6 * len {
            let t1 = tangential.normalize();
            return (t1, n.cross(&t1));
        }
    }
    unreachable!("one of three orthogonal axes has a tangential part")
}

fn dot(a: &Wrench, b: &Wrench) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn norm(a: &Wrench) -> f64 {
    dot(a, a).sqrt()
}

fn sub(a: &Wrench, b: &Wrench) -> Wrench {
    std::array::from_fn(|i| a[i] - b[i])
}

/// A facet of the hull: vertex indices, outward unit normal and offset (`normal·x = offset` on
/// the facet), the facet across the ridge opposite each vertex, and the points outside it.
struct Facet {
    verts: [usize; 6],
    normal: Wrench,
    offset: f64,
    neighbors: [usize; 6],
    outside: Vec<usize>,
    alive: bool,
}

/// A finished hull's facet plane.
struct Plane {
    normal: Wrench,
    offset: f64,
}

enum Hull {
    /// The points span less than 6 dimensions; a unit direction with support ≤ 0 after
    /// orienting (orthogonal to their affine hull).
    Degenerate(Wrench),
    Full(Vec<Plane>),
}

/// Outward hyperplane through six points, oriented away from `interior`.
fn hyperplane(pts: &[Wrench], verts: &[usize; 6], interior: &Wrench) -> Option<(Wrench, f64)> {
    let p0 = pts[verts[0]];
    let rows: [Wrench; 5] = std::array::from_fn(|k| sub(&pts[verts[k + 1]], &p0));
    // Generalised cross product: n_j = (−1)^j det(rows without column j).
    let mut n = [0.0; 6];
    for (j, nj) in n.iter_mut().enumerate() {
        let m = Matrix5::from_fn(|r, c| rows[r][if c < j { c } else { c + 1 }]);
        let d = m.determinant();
        *nj = if j % 2 == 0 { d } else { -d };
    }
    let len = norm(&n);
    if !(len.is_finite() && len > 1e-300) {
        return None;
    }
    let mut n = n.map(|v| v / len);
    if dot(&n, &sub(interior, &p0)) > 0.0 {
        n = n.map(|v| -v);
    }
    Some((n, dot(&n, &p0)))
}

/// Quickhull in 6-D: simplicial facets, furthest point first; points within `1e-10 · size`
/// of a facet count as inside. Returns a message on a topological inconsistency.
fn quickhull(pts: &[Wrench], size: f64) -> std::result::Result<Hull, String> {
    const D: usize = 6;
    let tol = 1e-10 * size;
    // Initial simplex: the point furthest from the origin, then repeatedly the point furthest
    // from the affine hull of those chosen (Gram–Schmidt on the differences).
    let first = (0..pts.len())
        .max_by(|&a, &b| norm(&pts[a]).total_cmp(&norm(&pts[b])))
        .ok_or("no points")?;
    let mut simplex = vec![first];
    let mut basis: Vec<Wrench> = Vec::new();
    for _ in 0..D {
        let mut best = (0.0, usize::MAX, [0.0; 6]);
        for (i, p) in pts.iter().enumerate() {
            let mut r = sub(p, &pts[first]);
            for b in &basis {
                let c = dot(&r, b);
                r = std::array::from_fn(|k| r[k] - c * b[k]);
            }
            let d = norm(&r);
            if d > best.0 {
                best = (d, i, r);
            }
        }
        if best.0 <= 1e-9 * size {
            return Ok(Hull::Degenerate(degenerate_direction(pts, &basis, first)));
        }
        simplex.push(best.1);
        basis.push(best.2.map(|v| v / best.0));
    }
    let interior: Wrench =
        std::array::from_fn(|k| simplex.iter().map(|&i| pts[i][k]).sum::<f64>() / 7.0);
    let mut facets: Vec<Facet> = Vec::new();
    for i in 0..=D {
        let verts: [usize; 6] = std::array::from_fn(|k| simplex[if k < i { k } else { k + 1 }]);
        // The ridge opposite vertex k of facet i is shared with the facet that omits it.
        let neighbors: [usize; 6] = std::array::from_fn(|k| if k < i { k } else { k + 1 });
        let (normal, offset) =
            hyperplane(pts, &verts, &interior).ok_or("degenerate initial simplex")?;
        facets.push(Facet {
            verts,
            normal,
            offset,
            neighbors,
            outside: Vec::new(),
            alive: true,
        });
    }
    let dist = |f: &Facet, p: &Wrench| dot(&f.normal, p) - f.offset;
    for (i, p) in pts.iter().enumerate() {
        if simplex.contains(&i) {
            continue;
        }
        if let Some(f) = facets.iter_mut().find(|f| dist(f, p) > tol) {
            f.outside.push(i);
        }
    }
    let mut pending: Vec<usize> = (0..=D).rev().collect();
    // Per-iteration visibility state: 0 unknown, 1 visible, 2 not visible (by facet id).
    let mut state: Vec<u8> = Vec::new();
    let mut ridges: HashMap<[usize; 5], (usize, usize)> = HashMap::new();
    let max_facets = 500_000;
    while let Some(fid) = pending.pop() {
        if !facets[fid].alive || facets[fid].outside.is_empty() {
            continue;
        }
        let apex = *facets[fid]
            .outside
            .iter()
            .max_by(|&&a, &&b| dist(&facets[fid], &pts[a]).total_cmp(&dist(&facets[fid], &pts[b])))
            .expect("non-empty");
        let p = pts[apex];
        state.clear();
        state.resize(facets.len(), 0);
        state[fid] = 1;
        let mut visible = vec![fid];
        let mut horizon: Vec<(usize, usize)> = Vec::new();
        let mut q = 0;
        while q < visible.len() {
            let f = visible[q];
            q += 1;
            for slot in 0..D {
                let g = facets[f].neighbors[slot];
                if state[g] == 0 {
                    state[g] = if dist(&facets[g], &p) > tol { 1 } else { 2 };
                    if state[g] == 1 {
                        visible.push(g);
                    }
                }
                if state[g] == 2 {
                    horizon.push((f, slot));
                }
            }
        }
        let first_new = facets.len();
        ridges.clear();
        for &(f, slot) in &horizon {
            let mut verts = facets[f].verts;
            verts[slot] = apex;
            let (normal, offset) = hyperplane(pts, &verts, &interior)
                .ok_or_else(|| format!("degenerate facet at point {apex}"))?;
            let g = facets[f].neighbors[slot];
            let mut neighbors = [usize::MAX; 6];
            neighbors[slot] = g;
            let id = facets.len();
            let back = facets[g]
                .neighbors
                .iter()
                .position(|&h| h == f)
                .ok_or("inconsistent adjacency")?;
            facets[g].neighbors[back] = id;
            for j in (0..D).filter(|&j| j != slot) {
                let mut key = [0usize; 5];
                let mut k = 0;
                for (m, &v) in verts.iter().enumerate() {
                    if m != j {
                        key[k] = v;
                        k += 1;
                    }
                }
                key.sort_unstable();
                if let Some((other, oslot)) = ridges.remove(&key) {
                    neighbors[j] = other;
                    facets[other].neighbors[oslot] = id;
                } else {
                    ridges.insert(key, (id, j));
                }
            }
            facets.push(Facet {
                verts,
                normal,
                offset,
                neighbors,
                outside: Vec::new(),
                alive: true,
            });
        }
        if !ridges.is_empty() || horizon.is_empty() {
            return Err(format!("open horizon at point {apex}"));
        }
        let mut orphans = Vec::new();
        for &f in &visible {
            facets[f].alive = false;
            orphans.append(&mut facets[f].outside);
        }
        for i in orphans {
            if i == apex {
                continue;
            }
            if let Some(nf) = (first_new..facets.len()).find(|&nf| dist(&facets[nf], &pts[i]) > tol)
            {
                facets[nf].outside.push(i);
            }
        }
        for nf in (first_new..facets.len()).rev() {
            if !facets[nf].outside.is_empty() {
                pending.push(nf);
            }
        }
        if facets.len() > max_facets {
            return Err(format!("more than {max_facets} facets"));
        }
    }
    Ok(Hull::Full(
        facets
            .into_iter()
            .filter(|f| f.alive)
            .map(|f| Plane {
                normal: f.normal,
                offset: f.offset,
            })
            .collect(),
    ))
}

/// For points whose affine hull is spanned by `basis` (orthonormal, fewer than 6 vectors)
/// through `pts[origin]`: a unit direction orthogonal to it, signed so that the support is
/// ≤ 0 (the origin is not strictly inside; the grasp cannot resist that wrench).
fn degenerate_direction(pts: &[Wrench], basis: &[Wrench], origin: usize) -> Wrench {
    // Complete the basis with the coordinate axis that leaves the largest residual.
    let residual = |e: &Wrench| {
        let mut r = *e;
        for b in basis {
            let c = dot(&r, b);
            r = std::array::from_fn(|k| r[k] - c * b[k]);
        }
        r
    };
    let u = (0..6)
        .map(|k| residual(&std::array::from_fn(|m| if m == k { 1.0 } else { 0.0 })))
        .max_by(|a, b| norm(a).total_cmp(&norm(b)))
        .expect("six axes");
    let u = u.map(|v| v / norm(&u));
    // All points have (nearly) the same u·p = h; pick the sign with h ≤ 0.
    if dot(&u, &pts[origin]) > 0.0 {
        u.map(|v| -v)
    } else {
        u
    }
}

#[cfg(test)]
mod tests;
