//! Reading the world back: link and object poses and twists (an unknown id is an error), and
//! the contacts of the last step.

use super::*;

impl RapierSim {
    /// The rapier body of a free object.
    pub(super) fn object_body(&self, object: ObjectId) -> Result<&RigidBody> {
        self.world
            .objects
            .get(object.0)
            .and_then(|h| self.world.phys.bodies.get(*h))
            .ok_or(SimError::UnknownId {
                kind: "object",
                id: object.0,
                count: self.world.objects.len(),
            })
    }

    /// [`Simulator::link_pose`].
    pub(super) fn pose_of_link(&self, link: LinkId) -> Result<Isometry3<f32>> {
        let unknown = || SimError::UnknownId {
            kind: "link",
            id: link.0,
            count: self.link_loc.len(),
        };
        let iso = match self.link_loc.get(link.0).ok_or_else(unknown)? {
            LinkLoc::World(o) => *o,
            LinkLoc::Carrier(s, o) => self.carrier.stage_pose(*s) * o,
            LinkLoc::Base(o) => {
                self.world
                    .phys
                    .bodies
                    .get(self.world.base)
                    .map_or(self.carrier.base_pose(), |b| to_iso(b.position()))
                    * o
            }
            LinkLoc::Branch(b, o) => {
                let rb = self
                    .world
                    .bodies
                    .get(*b)
                    .and_then(|h| self.world.phys.bodies.get(*h))
                    .ok_or_else(unknown)?;
                to_iso(rb.position()) * o
            }
        };
        Ok(iso.cast::<f32>())
    }

    /// [`Simulator::link_twist`].
    pub(super) fn twist_of_link(&self, link: LinkId) -> Result<Twist> {
        let origin = self.pose_of_link(link)?.translation.vector;
        let (h, stage) = match self.link_loc.get(link.0) {
            Some(LinkLoc::Carrier(s, _)) => (None, Some(*s)),
            Some(LinkLoc::Base(_)) => (Some(self.world.base), None),
            Some(LinkLoc::Branch(b, _)) => (Some(self.world.bodies[*b]), None),
            _ => (None, None),
        };
        if let Some(s) = stage {
            let (v, w) = self
                .carrier
                .stage_twist(s, &Point3::from(origin.cast::<f64>()));
            return Ok(Twist {
                linear: v.cast(),
                angular: w.cast(),
            });
        }
        // A link fixed to the world does not move.
        Ok(match h.and_then(|h| self.world.phys.bodies.get(h)) {
            Some(rb) => body_twist_at(rb, origin),
            None => Twist::default(),
        })
    }

    /// [`Simulator::contacts`].
    pub(super) fn collect_contacts(&self, out: &mut Vec<Contact>) {
        out.clear();
        let w = &self.world.phys;
        let dt = self.spec.physics.dt;
        for pair in w.narrow_phase.contact_pairs() {
            if !pair.has_any_active_contact() {
                continue;
            }
            let (Some(c1), Some(c2)) = (
                w.colliders.get(pair.collider1),
                w.colliders.get(pair.collider2),
            ) else {
                continue;
            };
            let classify = |u: u128| -> Option<Body> {
                let idx = (u & u64::MAX as u128) as usize;
                match u & !(u64::MAX as u128) {
                    TAG_LINK => Some(Body::Link(LinkId(idx))),
                    TAG_OBJECT => Some(Body::Object(ObjectId(idx))),
                    TAG_TABLE => Some(Body::Table),
                    _ => None,
                }
            };
            let (Some(b1), Some(b2)) = (classify(c1.user_data), classify(c2.user_data)) else {
                continue;
            };
            let (link, other, flip) = match (b1, b2) {
                (Body::Link(l), o) => (l, o, false),
                (o, Body::Link(l)) => (l, o, true),
                _ => continue,
            };
            let mut impulse = 0.0f32;
            let mut point = V3::ZERO;
            let mut normal = V3::ZERO;
            let mut depth = 0.0f32;
            let pos1 = c1.position();
            for m in pair.solver_manifolds() {
                for pt in &m.points {
                    let imp = pt.data.impulse.max(0.0);
                    impulse += imp;
                    point += pos1.transform_point(pt.local_p1) * imp.max(1e-12);
                    depth = depth.max(-pt.dist);
                }
                normal += m.data.normal
                    * m.points
                        .iter()
                        .map(|p| p.data.impulse)
                        .sum::<f32>()
                        .max(1e-12);
            }
            let wsum: f32 = pair
                .solver_manifolds()
                .iter()
                .flat_map(|m| m.points.iter())
                .map(|pt| pt.data.impulse.max(0.0).max(1e-12))
                .sum();
            if wsum <= 0.0 {
                continue;
            }
            let point = point / wsum;
            let mut n = normal.normalize_or_zero();
            if flip {
                n = -n;
            }
            out.push(Contact {
                link,
                other,
                normal_force: impulse / dt,
                point: Point3::new(point.x, point.y, point.z),
                normal: Vector3::new(n.x, n.y, n.z),
                penetration: depth.max(0.0),
            });
        }
    }
}

pub(super) fn body_twist_at(rb: &RigidBody, origin: Vector3<f32>) -> Twist {
    let com = rb.center_of_mass();
    let w = rb.angvel();
    let v = rb.linvel() + w.cross(V3::new(origin.x, origin.y, origin.z) - com);
    Twist {
        linear: Vector3::new(v.x, v.y, v.z),
        angular: Vector3::new(w.x, w.y, w.z),
    }
}
