//! Building the rapier world from the scene: collider prototypes (cached once), the split of
//! the robot at the base link into carrier, proxy and branch multibodies, the objects; and
//! the rebuild at every reset.

use super::*;

/// Mass properties (kg, COM in body frame, inertia about COM in body frame) as rapier wants them.
pub(super) fn mass_props(mass: f64, com: &Vector3<f64>, inertia: &Matrix3<f64>) -> MassProperties {
    let eig = nalgebra::SymmetricEigen::new(*inertia);
    mass_props_principal(mass, com, &eig.eigenvalues, eig.eigenvectors)
}

/// [`mass_props`] from the inertia's principal moments (kg·m²) and axes (orthonormal columns,
/// body frame), for callers that have them already.
pub(super) fn mass_props_principal(
    mass: f64,
    com: &Vector3<f64>,
    moments: &Vector3<f64>,
    mut axes: Matrix3<f64>,
) -> MassProperties {
    if axes.determinant() < 0.0 {
        let c = -axes.column(2);
        axes.set_column(2, &c);
    }
    let rot =
        UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(axes));
    let q = rot.into_inner();
    let principal = moments.map(|v| v.max(1e-10));
    MassProperties::with_principal_inertia_frame(
        v3(com),
        mass as f32,
        v3(&principal),
        Rot::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize(),
    )
}

/// A collider ready to be cloned into a fresh world: its shape and pose in the body frame.
#[derive(Clone)]
pub(super) struct ColliderProto {
    shape: SharedShape,
    pose: Pose,
    friction: f32,
    restitution: f32,
}

/// Sides of the prism that stands for a cylinder (see `shape_protos`).
pub(super) const CYLINDER_SIDES: usize = 32;

/// Most points a mesh's convex hull is built from (see `hull_points`).
pub(super) const HULL_POINTS: usize = 256;

/// The points whose convex hull stands for a mesh: all its vertices when there are at most
/// [`HULL_POINTS`], else its support points in that many evenly spread (Fibonacci) directions.
/// Why: rapier's convex polyhedra find support points and bounding boxes by scanning every
/// vertex, each contact every step; the hull of a 5,120-triangle scan (2,562 vertices) made the
/// grasp search's physics check several times slower than a ball's. The sampled hull lies inside
/// the true one, within r·(1 − cos θ/2) of it (r the mesh's radius, θ ≈ 0.22 rad the directions'
/// spacing: 0.2 mm for a 7 cm stone).
pub(super) fn hull_points(vertices: &[Point3<f64>]) -> Vec<V3> {
    let all = || {
        vertices
            .iter()
            .map(|p| V3::new(p.x as f32, p.y as f32, p.z as f32))
    };
    if vertices.len() <= HULL_POINTS {
        return all().collect();
    }
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let mut picked: Vec<usize> = (0..HULL_POINTS)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / HULL_POINTS as f64;
            let r = (1.0 - z * z).sqrt();
            let d = Vector3::new(
                r * (golden * i as f64).cos(),
                r * (golden * i as f64).sin(),
                z,
            );
            (0..vertices.len())
                .max_by(|&a, &b| {
                    vertices[a]
                        .coords
                        .dot(&d)
                        .total_cmp(&vertices[b].coords.dot(&d))
                })
                .unwrap_or(0)
        })
        .collect();
    picked.sort_unstable();
    picked.dedup();
    let pts: Vec<V3> = all().collect();
    picked.into_iter().map(|i| pts[i]).collect()
}

pub(super) fn shape_protos(
    shape: &Shape,
    origin: &Isometry3<f64>,
    decomposition: Decomposition,
) -> Vec<(SharedShape, Pose)> {
    let pose = to_pose(origin);
    match shape {
        Shape::Box { size } => vec![(
            SharedShape::cuboid(
                size.x as f32 * 0.5,
                size.y as f32 * 0.5,
                size.z as f32 * 0.5,
            ),
            pose,
        )],
        Shape::Sphere { radius } => vec![(SharedShape::ball(*radius as f32), pose)],
        Shape::Capsule { radius, length } => vec![(
            SharedShape::capsule_z(*length as f32 * 0.5, *radius as f32),
            pose,
        )],
        Shape::Cylinder { radius, length } => {
            // A 32-sided prism (convex hull) rather than parry's exact cylinder: in rapier 0.36 an
            // exact cylinder lying on a box gains energy and rolls away on its own (a water
            // bottle left on the table rolled 40 cm in 5 s); a prism rests on a facet.
            let (r, h) = (*radius as f32, *length as f32 * 0.5);
            let pts: Vec<V3> = (0..CYLINDER_SIDES)
                .flat_map(|k| {
                    let a = std::f32::consts::TAU * (k as f32 + 0.5) / CYLINDER_SIDES as f32;
                    [
                        V3::new(r * a.cos(), r * a.sin(), -h),
                        V3::new(r * a.cos(), r * a.sin(), h),
                    ]
                })
                .collect();
            SharedShape::convex_hull(&pts)
                .map(|s| vec![(s, pose)])
                .unwrap_or_default()
        }
        Shape::Mesh {
            vertices,
            triangles,
            ..
        } => {
            let shape = match decomposition {
                Decomposition::Hull => SharedShape::convex_hull(&hull_points(vertices)),
                Decomposition::Vhacd => {
                    let pts: Vec<V3> = vertices
                        .iter()
                        .map(|p| V3::new(p.x as f32, p.y as f32, p.z as f32))
                        .collect();
                    Some(SharedShape::convex_decomposition(&pts, triangles))
                }
            };
            shape.map(|s| vec![(s, pose)]).unwrap_or_default()
        }
    }
}

impl RapierSim {
    /// Builds the backend for a scene with the default [`RapierConfig`] and resets it with
    /// seed 0.
    pub fn new(spec: SceneSpec) -> Result<Self> {
        Self::with_config(spec, RapierConfig::default())
    }

    /// Builds the backend for a scene with these rapier settings and resets it with seed 0.
    pub fn with_config(spec: SceneSpec, rapier: RapierConfig) -> Result<Self> {
        let model = &spec.robot;
        let p = &spec.physics;
        if !(p.dt > 0.0 && p.dt.is_finite()) {
            return Err(SimError::InvalidValue {
                what: "physics.dt".into(),
                value: p.dt as f64,
                message: "must be a positive time step (s)".into(),
            });
        }
        let base_link = match &spec.articulation.base_link {
            Some(name) => model.link_id(name)?,
            None => default_base_link(model),
        };
        let g = Vector3::from(p.gravity.map(|v| v as f64));
        let mut carrier = Carrier::new(model, base_link, g, p.gravity_compensation)?;
        let carrier_to_dof: Vec<usize> = (0..carrier.len()).map(|i| carrier.dof(i).0).collect();

        // Locate every link.
        let mut link_loc = vec![LinkLoc::World(Isometry3::identity()); model.links.len()];
        let mut dof_loc = vec![DofLoc::Carrier(0); model.num_dofs()];
        for (i, &d) in carrier_to_dof.iter().enumerate() {
            dof_loc[d] = DofLoc::Carrier(i);
        }
        let robot_collider = |c: &crate::model::Collision, at: &Isometry3<f64>| {
            shape_protos(&c.shape, &(at * c.origin), Decomposition::Hull)
                .into_iter()
                .map(|(shape, pose)| ColliderProto {
                    shape,
                    pose,
                    friction: 1.0,
                    restitution: 0.0,
                })
                .collect::<Vec<_>>()
        };
        let mut base_colliders = Vec::new();
        let mut branch_protos: Vec<BranchBodyProto> = Vec::new();
        let mut num_branches = 0;
        let mut carried = Vec::new();
        // DFS from the root.
        let mut carrier_colliders: Vec<Vec<(ColliderProto, LinkId)>> =
            vec![Vec::new(); carrier.len()];
        let mut world_colliders: Vec<(ColliderProto, LinkId)> = Vec::new();
        let root_loc = if model.root == base_link {
            LinkLoc::Base(Isometry3::identity())
        } else {
            LinkLoc::World(Isometry3::identity())
        };
        let mut stack: Vec<(LinkId, LinkLoc)> = vec![(model.root, root_loc)];
        let mut stage_of_dof = std::collections::HashMap::new();
        for (i, &d) in carrier_to_dof.iter().enumerate() {
            stage_of_dof.insert(d, i);
        }
        while let Some((l, loc)) = stack.pop() {
            link_loc[l.0] = loc;
            let link = &model.links[l.0];
            for c in &link.collisions {
                let (list, at) = match loc {
                    LinkLoc::Base(o) => (&mut base_colliders, o),
                    LinkLoc::Branch(b, o) => (&mut branch_protos[b].colliders, o),
                    LinkLoc::Carrier(st, o) => (&mut carrier_colliders[st], o),
                    LinkLoc::World(o) => (&mut world_colliders, o),
                };
                list.extend(robot_collider(c, &at).into_iter().map(|c| (c, l)));
            }
            for &j in &link.child_joints {
                let joint = &model.joints[j];
                let child = joint.child;
                let child_loc = match loc {
                    LinkLoc::World(o) | LinkLoc::Carrier(_, o) if !joint.kind.is_movable() => {
                        if child == base_link {
                            LinkLoc::Base(Isometry3::identity())
                        } else {
                            match loc {
                                LinkLoc::Carrier(s, _) => LinkLoc::Carrier(s, o * joint.origin),
                                _ => LinkLoc::World(o * joint.origin),
                            }
                        }
                    }
                    LinkLoc::World(_) | LinkLoc::Carrier(..) => {
                        let d = joint.dof.expect("movable joints have a dof").0;
                        let Some(&s) = stage_of_dof.get(&d) else {
                            return Err(SimError::BadScene {
                                message: format!(
                                    "movable joint `{}` branches off the chain from the root to the base link `{}`; choose a base link where all branches start",
                                    joint.name, model.links[base_link.0].name
                                ),
                            });
                        };
                        if child == base_link {
                            LinkLoc::Base(Isometry3::identity())
                        } else {
                            LinkLoc::Carrier(s, Isometry3::identity())
                        }
                    }
                    LinkLoc::Base(o) | LinkLoc::Branch(_, o) if !joint.kind.is_movable() => {
                        match loc {
                            LinkLoc::Branch(b, _) => LinkLoc::Branch(b, o * joint.origin),
                            _ => LinkLoc::Base(o * joint.origin),
                        }
                    }
                    LinkLoc::Base(o) | LinkLoc::Branch(_, o) => {
                        let parent = match loc {
                            LinkLoc::Branch(b, _) => Some(b),
                            _ => None,
                        };
                        let branch = match parent {
                            Some(pb) => branch_protos[pb].branch,
                            None => {
                                num_branches += 1;
                                num_branches - 1
                            }
                        };
                        let (mass, com, inertia) = branch_mass(model, child);
                        let idx = branch_protos.len();
                        branch_protos.push(BranchBodyProto {
                            branch,
                            link: child,
                            parent,
                            joint: j,
                            frame_in_parent: o * joint.origin,
                            mass: mass_props(mass, &com, &inertia),
                            colliders: Vec::new(),
                        });
                        dof_loc[joint.dof.expect("movable joints have a dof").0] = DofLoc::Branch {
                            body: idx,
                            parent,
                            branch,
                            kind: joint.kind,
                            axis: joint.axis.into_inner(),
                        };
                        carried.push((mass, child, com));
                        LinkLoc::Branch(idx, Isometry3::identity())
                    }
                };
                stack.push((child, child_loc));
            }
        }
        // Gravity compensation also holds the branches' own weight (COM at zero joint position,
        // base frame): a documented approximation (fingers are ~4 % of the arm's mass).
        let q0 = vec![0.0; model.num_dofs()];
        let fk = model.forward_kinematics(&q0);
        let base0 = fk[base_link.0];
        carrier.set_carried_masses(
            carried
                .iter()
                .map(|(m, l, com)| {
                    let p = base0.inverse() * (fk[l.0] * Point3::from(*com));
                    (*m, p.coords)
                })
                .collect(),
        );
        let object_protos = spec
            .objects
            .iter()
            .map(|(o, _)| {
                let mut cs = Vec::new();
                for part in &o.parts {
                    for (shape, pose) in shape_protos(&part.shape, &part.origin, part.decomposition)
                    {
                        cs.push(ColliderProto {
                            shape,
                            pose,
                            friction: o.friction as f32,
                            restitution: o.restitution as f32,
                        });
                    }
                }
                let mp = mass_props(o.mass(), &o.center_of_mass().coords, &o.inertia());
                (cs, mp, o.min_z())
            })
            .collect();
        let branch_dofs = dof_loc
            .iter()
            .enumerate()
            .filter_map(|(d, loc)| match *loc {
                DofLoc::Branch {
                    body,
                    parent,
                    branch,
                    kind,
                    axis,
                } => {
                    let j = model.dof(JointId(d));
                    let lim = j.limits.expect("movable joints have limits");
                    Some(BranchDof {
                        dof: d,
                        body,
                        parent,
                        branch,
                        kind,
                        axis,
                        kp: j.servo.kp as f32,
                        kd: j.servo.kd as f32,
                        effort: lim.effort.min(f32::MAX as f64) as f32,
                        lower: lim.lower.max(f32::MIN as f64) as f32,
                        upper: lim.upper.min(f32::MAX as f64) as f32,
                        limited: j.kind != JointKind::Continuous,
                    })
                }
                _ => None,
            })
            .collect();
        let n = model.num_dofs();
        let world = World {
            phys: PhysicsWorld::new(),
            base: RigidBodyHandle::invalid(),
            stage_bodies: Vec::new(),
            drivers: Vec::new(),
            bodies: Vec::new(),
            joints: Vec::new(),
            objects: Vec::new(),
            driver_cmd: Vec::new(),
            base_cmd: (V3::ZERO, V3::ZERO),
        };
        let mut sim = RapierSim {
            base_link,
            carrier,
            carrier_to_dof,
            link_loc,
            dof_loc,
            base_colliders,
            carrier_colliders,
            world_colliders,
            branch_protos,
            branch_dofs,
            num_branches,
            object_protos,
            modes: vec![CommandMode::Position; n],
            commands: vec![0.0; n],
            link_forces: Vec::new(),
            branch_wrench: (Vector3::zeros(), Vector3::zeros()),
            time: 0.0,
            world,
            proxy: ProxyInertia {
                mass: 1.0,
                driver_share: 1.0,
                inertia_local: Matrix3::from_diagonal_element(0.01),
                age: 0,
            },
            spec,
            rapier,
        };
        sim.reset(0)?;
        Ok(sim)
    }

    pub(super) fn initial_q(&self) -> Vec<f64> {
        let model = &self.spec.robot;
        let lim = model.dof_limits();
        match &self.spec.initial_joint_positions {
            Some(q) => q
                .iter()
                .zip(&lim)
                .map(|(v, (lo, hi))| v.clamp(*lo, *hi))
                .collect(),
            None => lim.iter().map(|(lo, hi)| 0.0f64.clamp(*lo, *hi)).collect(),
        }
    }

    pub(super) fn build_world(&mut self, seed: u64) -> Result<()> {
        let p = &self.spec.physics;
        let r = &self.rapier;
        let mut phys = PhysicsWorld::new();
        // Between steps the fingers change only through velocities, torques and limits (the
        // poses are set once, below), so rapier's step need not redo their kinematics first
        // (vendor/rapier3d/PATCHES.md).
        phys.multibody_joints.set_skip_pre_step_kinematics(true);
        phys.multibody_joints
            .set_explicit_coriolis(r.explicit_coriolis);
        phys.gravity = V3::new(p.gravity[0], p.gravity[1], p.gravity[2]);
        let ip = &mut phys.integration_parameters;
        ip.dt = p.dt;
        ip.num_solver_iterations = r.solver_iterations.max(1);
        ip.num_internal_pgs_iterations = r.pgs_iterations.max(1);
        ip.num_internal_stabilization_iterations = r.stabilization_iterations;
        ip.contact_softness =
            SpringCoefficients::new(r.contact_natural_frequency, r.contact_damping_ratio);
        ip.static_contact_softness =
            SpringCoefficients::new(2.0 * r.contact_natural_frequency, r.contact_damping_ratio);
        ip.length_unit = r.length_unit;
        ip.max_ccd_substeps = r.ccd_substeps;

        let q0 = self.initial_q();
        let model = &self.spec.robot;
        let carrier_q: Vec<f64> = self.carrier_to_dof.iter().map(|&d| q0[d]).collect();
        self.carrier.set_state(&carrier_q);
        self.carrier.clear_external_forces();
        for (i, &d) in self.carrier_to_dof.iter().enumerate() {
            self.carrier.set_command(i, CommandMode::Position, q0[d]);
        }
        let base_pose = self.carrier.base_pose();

        let robot_groups = InteractionGroups::new(
            GROUP_ROBOT,
            GROUP_OBJECT | GROUP_TABLE,
            InteractionTestMode::And,
        );
        let insert_colliders =
            |phys: &mut PhysicsWorld, body: RigidBodyHandle, cs: &[(ColliderProto, LinkId)]| {
                for (c, l) in cs {
                    let col = ColliderBuilder::new(c.shape.clone())
                        .position(c.pose)
                        .density(0.0)
                        .friction(c.friction)
                        .restitution(c.restitution)
                        .collision_groups(robot_groups)
                        .user_data(TAG_LINK | l.0 as u128)
                        .build();
                    phys.colliders
                        .insert_with_parent(col, body, &mut phys.bodies);
                }
            };

        // Table.
        if let Some(t) = &self.spec.table {
            let col = ColliderBuilder::cuboid(
                t.size[0] as f32 * 0.5,
                t.size[1] as f32 * 0.5,
                t.size[2] as f32 * 0.5,
            )
            .translation(V3::new(
                t.center_xy[0] as f32,
                t.center_xy[1] as f32,
                (t.top_z - 0.5 * t.size[2]) as f32,
            ))
            .friction(t.friction as f32)
            .collision_groups(InteractionGroups::new(
                GROUP_TABLE,
                GROUP_ROBOT | GROUP_OBJECT,
                InteractionTestMode::And,
            ))
            .user_data(TAG_TABLE)
            .build();
            // On a fixed body: parentless colliders behave differently in rapier's solver (a
            // lying cylinder slowly rolled away on one).
            let table = phys.bodies.insert(RigidBodyBuilder::fixed().build());
            phys.colliders
                .insert_with_parent(col, table, &mut phys.bodies);
        }

        // Base proxy.
        let base_builder = if self.carrier.is_empty() {
            RigidBodyBuilder::fixed()
        } else {
            RigidBodyBuilder::dynamic()
        };
        let base = phys.bodies.insert(
            base_builder
                .pose(to_pose(&base_pose))
                .gravity_scale(0.0)
                .can_sleep(false)
                .linear_damping(0.0)
                .angular_damping(0.0)
                .additional_mass_properties(MassProperties::new(V3::ZERO, 1.0, V3::splat(0.01)))
                .build(),
        );
        insert_colliders(&mut phys, base, &self.base_colliders);
        if !self.world_colliders.is_empty() {
            let fixed = phys.bodies.insert(RigidBodyBuilder::fixed().build());
            insert_colliders(&mut phys, fixed, &self.world_colliders);
        }
        let mut stage_bodies = Vec::new();
        for (st, cs) in self.carrier_colliders.iter().enumerate() {
            if cs.is_empty() {
                continue;
            }
            let h = phys.bodies.insert(
                RigidBodyBuilder::kinematic_position_based()
                    .pose(to_pose(&self.carrier.stage_pose(st)))
                    .build(),
            );
            insert_colliders(&mut phys, h, cs);
            stage_bodies.push((st, h));
        }

        // Branches: a driver per branch, a body per movable joint.
        let mut drivers = Vec::with_capacity(self.num_branches);
        for _ in 0..self.num_branches {
            drivers.push(
                phys.bodies.insert(
                    RigidBodyBuilder::dynamic()
                        .pose(to_pose(&base_pose))
                        .gravity_scale(0.0)
                        .can_sleep(false)
                        // Placeholder: refresh_proxy_inertia sets the share before the first step.
                        .additional_mass_properties(MassProperties::new(
                            V3::ZERO,
                            1.0,
                            V3::splat(0.01),
                        ))
                        .build(),
                ),
            );
        }
        // World poses of bodies at q0, from the model's kinematics.
        let mut fk = model.forward_kinematics(&q0);
        let fk_base = fk[self.base_link.0];
        let correction = base_pose * fk_base.inverse();
        for pose in fk.iter_mut() {
            *pose = correction * *pose;
        }
        let mut bodies = Vec::with_capacity(self.branch_protos.len());
        let mut joints = Vec::with_capacity(self.branch_protos.len());
        for bp in &self.branch_protos {
            let h = phys.bodies.insert(
                RigidBodyBuilder::dynamic()
                    .pose(to_pose(&fk[bp.link.0]))
                    .can_sleep(false)
                    .additional_mass_properties(bp.mass)
                    .build(),
            );
            insert_colliders(&mut phys, h, &bp.colliders);
            bodies.push(h);
        }
        for (i, bp) in self.branch_protos.iter().enumerate() {
            let joint = &model.joints[bp.joint];
            let parent_h = bp.parent.map_or(drivers[bp.branch], |pb| bodies[pb]);
            let axis = joint.axis.into_inner();
            // Joint frames: x along the joint axis, on both sides.
            let align =
                UnitQuaternion::rotation_between(&Vector3::x(), &axis).unwrap_or_else(|| {
                    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
                });
            let f1 = bp.frame_in_parent * Isometry3::from_parts(Default::default(), align);
            let f2 = Isometry3::from_parts(Default::default(), align);
            let (locked, ax) = match joint.kind {
                JointKind::Prismatic => (JointAxesMask::LOCKED_PRISMATIC_AXES, JointAxis::LinX),
                _ => (JointAxesMask::LOCKED_REVOLUTE_AXES, JointAxis::AngX),
            };
            let lim = joint.limits.expect("movable");
            let mut b = GenericJointBuilder::new(locked)
                .local_frame1(to_pose(&f1))
                .local_frame2(to_pose(&f2))
                .contacts_enabled(false);
            if joint.kind != JointKind::Continuous {
                b = b.limits(ax, [lim.lower as f32, lim.upper as f32]);
            }
            let jh = phys
                .multibody_joints
                .insert(parent_h, bodies[i], b.build(), true)
                .ok_or_else(|| SimError::BadScene {
                    message: format!("rapier refused the multibody joint `{}`", joint.name),
                })?;
            joints.push(jh);
        }
        // Per-DoF damping/armature, initial joint coordinates.
        for (bi, jh) in joints.iter().enumerate() {
            let joint = &model.joints[self.branch_protos[bi].joint];
            let d = joint.dof.expect("movable").0;
            if let Some((mb, link_id)) = phys.multibody_joints.get_mut(*jh) {
                let dof0 = mb.link(link_id).map(|l| l.assembly_id()).unwrap_or(0);
                let ndofs = mb.ndofs();
                if mb.damping().len() == ndofs {
                    mb.damping_mut()[dof0] = joint.damping as f32;
                }
                if mb.armature().len() == ndofs {
                    mb.armature_mut()[dof0] = joint.servo.armature as f32;
                }
                let _ = d;
            }
        }
        // Zero the driver DoFs' default damping and set initial finger positions.
        for &dh in &drivers {
            if let Some(&lid) = phys.multibody_joints.rigid_body_link(dh) {
                if let Some(mb) = phys.multibody_joints.get_multibody_mut(lid.multibody) {
                    let n = mb.ndofs();
                    for k in 0..6.min(mb.damping().len()) {
                        mb.damping_mut()[k] = 0.0;
                    }
                    let mut disp = vec![0.0f32; n];
                    for link in mb.links() {
                        if link.is_root() {
                            continue;
                        }
                        let rb = link.rigid_body_handle();
                        if let Some(bi) = bodies.iter().position(|&h| h == rb) {
                            let d = model.joints[self.branch_protos[bi].joint]
                                .dof
                                .expect("movable")
                                .0;
                            disp[link.assembly_id()] = q0[d] as f32;
                        }
                    }
                    mb.apply_displacements(&disp);
                    mb.forward_kinematics(&phys.bodies, true);
                    mb.update_rigid_bodies(&mut phys.bodies, true);
                }
            }
        }

        // Objects.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut objects = Vec::with_capacity(self.object_protos.len());
        let table_top = self.spec.table.as_ref().map_or(0.0, |t| t.top_z);
        for (oi, ((cs, mp, min_z), (_, place))) in self
            .object_protos
            .iter()
            .zip(&self.spec.objects)
            .enumerate()
        {
            let dx = if place.xy_noise > 0.0 {
                rng.gen_range(-place.xy_noise..=place.xy_noise)
            } else {
                0.0
            };
            let dy = if place.xy_noise > 0.0 {
                rng.gen_range(-place.xy_noise..=place.xy_noise)
            } else {
                0.0
            };
            let dyaw = if place.yaw_noise > 0.0 {
                rng.gen_range(-place.yaw_noise..=place.yaw_noise)
            } else {
                0.0
            };
            let pose = Isometry3::from_parts(
                Translation3::new(
                    place.xy[0] + dx,
                    place.xy[1] + dy,
                    table_top - min_z + place.drop_height,
                ),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), place.yaw + dyaw),
            );
            let h = phys.bodies.insert(
                RigidBodyBuilder::dynamic()
                    .pose(to_pose(&pose))
                    .can_sleep(false)
                    .additional_mass_properties(*mp)
                    .build(),
            );
            for c in cs {
                let col = ColliderBuilder::new(c.shape.clone())
                    .position(c.pose)
                    .density(0.0)
                    .friction(c.friction)
                    .restitution(c.restitution)
                    .collision_groups(InteractionGroups::new(
                        GROUP_OBJECT,
                        Group::ALL,
                        InteractionTestMode::And,
                    ))
                    .user_data(TAG_OBJECT | oi as u128)
                    .build();
                phys.colliders.insert_with_parent(col, h, &mut phys.bodies);
            }
            objects.push(h);
        }
        let nd = drivers.len();
        self.world = World {
            phys,
            base,
            stage_bodies,
            drivers,
            bodies,
            joints,
            objects,
            driver_cmd: vec![(V3::ZERO, V3::ZERO); nd],
            base_cmd: (V3::ZERO, V3::ZERO),
        };
        Ok(())
    }
}

/// The default split: the first link from the root with more than one movable child subtree.
pub(super) fn default_base_link(model: &RobotModel) -> LinkId {
    let mut cur = model.root;
    loop {
        let movable: Vec<usize> = model.links[cur.0]
            .child_joints
            .iter()
            .copied()
            .filter(|&j| {
                subtree_has_dof(model, model.joints[j].child) || model.joints[j].kind.is_movable()
            })
            .collect();
        match movable.as_slice() {
            [only] => cur = model.joints[*only].child,
            _ => return cur,
        }
    }
}

pub(super) fn subtree_has_dof(model: &RobotModel, link: LinkId) -> bool {
    model.links[link.0].child_joints.iter().any(|&j| {
        model.joints[j].kind.is_movable() || subtree_has_dof(model, model.joints[j].child)
    })
}

/// Mass properties of a branch body: the link and everything fixed to it. Links without an
/// `<inertial>` get the mass of their collision volume at 1000 kg/m³ (water), or 1 g.
pub(super) fn branch_mass(model: &RobotModel, link: LinkId) -> (f64, Vector3<f64>, Matrix3<f64>) {
    let mut parts: Vec<(f64, Vector3<f64>, Matrix3<f64>)> = Vec::new();
    let mut stack = vec![(link, Isometry3::identity())];
    while let Some((l, t)) = stack.pop() {
        let lk = &model.links[l.0];
        if let Some(i) = &lk.inertial {
            let pose = t * i.origin;
            let r = pose.rotation.to_rotation_matrix();
            parts.push((
                i.mass,
                pose.translation.vector,
                r.matrix() * i.inertia * r.matrix().transpose(),
            ));
        } else {
            for c in &lk.collisions {
                let m = c.shape.volume() * 1000.0;
                if m > 0.0 {
                    let pose = t * c.origin;
                    let r = pose.rotation.to_rotation_matrix();
                    let inr = c.shape.solid_inertia(m);
                    parts.push((
                        m,
                        pose.translation.vector,
                        r.matrix() * inr * r.matrix().transpose(),
                    ));
                }
            }
        }
        for &j in &lk.child_joints {
            if !model.joints[j].kind.is_movable() {
                stack.push((model.joints[j].child, t * model.joints[j].origin));
            }
        }
    }
    let m: f64 = parts.iter().map(|p| p.0).sum();
    if m <= 0.0 {
        return (1e-3, Vector3::zeros(), Matrix3::from_diagonal_element(1e-8));
    }
    let c = parts.iter().map(|p| p.1 * p.0).sum::<Vector3<f64>>() / m;
    let mut i = Matrix3::zeros();
    for (pm, pc, pi) in &parts {
        let d = pc - c;
        i += pi + (Matrix3::identity() * d.dot(&d) - d * d.transpose()) * *pm;
    }
    (m, c, i)
}
