//! Geometry for grasp synthesis: the object's signed distance field (union of its parts) and
//! the hand's collision shapes in the palm frame, evaluated without a physics engine.

use nalgebra::{Isometry3, Point3, Vector3};
use vt_sim::{shapes, LinkId, ObjectSpec, RobotModel, Shape};

/// The object as a signed distance field in its own frame (m; negative inside).
#[derive(Debug, Clone)]
pub struct ObjectField<'a> {
    spec: &'a ObjectSpec,
    inv: Vec<Isometry3<f64>>,
}

impl<'a> ObjectField<'a> {
    /// Wraps an object.
    pub fn new(spec: &'a ObjectSpec) -> Self {
        let inv = spec.parts.iter().map(|p| p.origin.inverse()).collect();
        ObjectField { spec, inv }
    }

    /// Signed distance of `p` (object frame) to the object's surface: the minimum over parts
    /// (exact outside the union; inside, the deepest part's depth).
    pub fn sdf(&self, p: &Point3<f64>) -> f64 {
        self.spec
            .parts
            .iter()
            .zip(&self.inv)
            .map(|(part, inv)| shapes::signed_distance(&part.shape, &(inv * p)))
            .fold(f64::INFINITY, f64::min)
    }

    /// [`Self::sdf`] where it is below `bound`; elsewhere possibly just `f64::INFINITY`
    /// (see [`shapes::signed_distance_below`]): a minimum over points for less.
    pub fn sdf_below(&self, p: &Point3<f64>, bound: f64) -> f64 {
        self.spec
            .parts
            .iter()
            .zip(&self.inv)
            .map(|(part, inv)| shapes::signed_distance_below(&part.shape, &(inv * p), bound))
            .fold(f64::INFINITY, f64::min)
    }

    /// Outward unit normal at the surface point nearest to `p` (central differences).
    pub fn normal(&self, p: &Point3<f64>) -> Vector3<f64> {
        let h = 1e-5;
        let mut g = Vector3::zeros();
        for i in 0..3 {
            let mut e = Vector3::zeros();
            e[i] = h;
            g[i] = self.sdf(&(p + e)) - self.sdf(&(p - e));
        }
        g.try_normalize(1e-12).unwrap_or(Vector3::z())
    }

    /// Projects `p` onto the surface (Newton steps along the normal).
    pub fn project(&self, p: &Point3<f64>) -> Point3<f64> {
        let mut q = *p;
        for _ in 0..8 {
            let d = self.sdf(&q);
            if d.abs() < 1e-7 {
                break;
            }
            q -= self.normal(&q) * d;
        }
        q
    }

    /// The object's lowest z in its frame (the table plane at rest).
    pub fn min_z(&self) -> f64 {
        self.spec.min_z()
    }
}

/// One collision primitive of the hand, posed in the palm frame at some joint positions.
#[derive(Debug, Clone)]
pub struct HandPrimitive {
    /// The link it belongs to.
    pub link: LinkId,
    /// Its shape.
    pub shape: Shape,
    /// `palm_T_shape`.
    pub pose: Isometry3<f64>,
}

/// Sample points (shape frame) spread over a primitive's surface, and the radius to subtract
/// from distances measured at them (capsules are sampled on their axis).
pub fn probe_points(shape: &Shape) -> (Vec<Point3<f64>>, f64) {
    match shape {
        Shape::Capsule { radius, length } => (
            (0..=6)
                .map(|i| Point3::new(0.0, 0.0, -0.5 * length + length * i as f64 / 6.0))
                .collect(),
            *radius,
        ),
        Shape::Sphere { radius } => (vec![Point3::origin()], *radius),
        other => (shapes::surface_points(other, 0.01), 0.0),
    }
}

/// World (here: palm-frame) poses of every link with collisions, at joint positions `q`
/// (arm and wrist joints should be zero so that the palm is where `palm_inv` expects).
pub fn hand_primitives(model: &RobotModel, q: &[f64], palm: LinkId, out: &mut Vec<HandPrimitive>) {
    out.clear();
    let fk = model.forward_kinematics(q);
    let inv = fk[palm.0].inverse();
    for (i, link) in model.links.iter().enumerate() {
        for c in &link.collisions {
            out.push(HandPrimitive {
                link: LinkId(i),
                shape: c.shape.clone(),
                pose: inv * fk[i] * c.origin,
            });
        }
    }
}

/// Signed distance (m) between a posed primitive (in palm frame, placed by `object_t_palm`)
/// and the object, with the primitive's closest probe point in the object frame; when that
/// distance is not below `below` it may be reported as `f64::INFINITY` (callers that compare it
/// with a threshold, or with a best so far, pass that: the answer to their question is the same,
/// and on meshes most probes then cost a bounding-box test instead of a BVH search).
pub fn primitive_distance(
    field: &ObjectField,
    object_t_palm: &Isometry3<f64>,
    prim_pose: &Isometry3<f64>,
    probes: &(Vec<Point3<f64>>, f64),
    below: f64,
) -> (f64, Point3<f64>) {
    let t = object_t_palm * prim_pose;
    let mut best = (f64::INFINITY, Point3::origin());
    for p in &probes.0 {
        let w = t * p;
        // Only a probe nearer than the best so far (and than `below`) matters; the margin keeps
        // a tie within rounding exact.
        let bound = best.0.min(below) + probes.1 + 1e-9;
        let d = field.sdf_below(&w, bound) - probes.1;
        if d < best.0 {
            best = (d, w);
        }
    }
    best
}
