//! The behaviour the vendored rapier3d patch (vendor/rapier3d/PATCHES.md) must keep: the
//! multibody mass matrix (assembled over each link's non-zero Jacobian columns, solved by its
//! own LU) against a closed form and against `Σ Jᵀ M J` summed here, on chains and on a
//! branching tree with a free root; the skipped pre-step kinematics, which must change no
//! trajectory and must still follow a root moved between steps; and the batched contact rows
//! (item 11), which must keep a box carried by a multibody's friction (a mutant that exchanges
//! the tangent rows slides it off by 0.33 m).

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use rapier3d::prelude::*;

type V = rapier3d::math::Vector;

/// A dynamic body with its centre of mass `com` (body frame) and principal inertia `inertia`
/// along the body axes.
fn body(world: &mut PhysicsWorld, at: V, mass: f32, com: V, inertia: V) -> RigidBodyHandle {
    world.bodies.insert(
        RigidBodyBuilder::dynamic()
            .translation(at)
            .can_sleep(false)
            .additional_mass_properties(MassProperties::new(com, mass, inertia))
            .build(),
    )
}

/// One step without gravity: rapier settles the roots' body types and the bodies' mass
/// properties in its first step.
fn settle(world: &mut PhysicsWorld) {
    world.gravity = V::ZERO;
    world.step();
}

/// A revolute joint about `axis` at `anchor1` in the parent's frame, at the child's origin.
fn hinge(axis: V, anchor1: V) -> GenericJoint {
    RevoluteJointBuilder::new(axis)
        .local_anchor1(anchor1)
        .local_anchor2(V::ZERO)
        .contacts_enabled(false)
        .build()
        .into()
}

/// A chain of `axes.len()` links hinged onto `root`: link `k` starts `spacing · (k + 1)` along
/// x, hinged about `axes[k]` `spacing` along x from its parent's origin, with mass `mass(k)`,
/// centre of mass `com` and principal inertia `inertia`. Returns the first joint.
fn chain(
    w: &mut PhysicsWorld,
    root: RigidBodyHandle,
    spacing: f32,
    axes: &[V],
    mass: impl Fn(usize) -> f32,
    com: V,
    inertia: V,
) -> MultibodyJointHandle {
    let mut parent = root;
    let mut first = None;
    for (k, axis) in axes.iter().enumerate() {
        let at = V::new(spacing * (k + 1) as f32, 0.0, 0.0);
        let b = body(w, at, mass(k), com, inertia);
        let joint = hinge(*axis, V::new(spacing, 0.0, 0.0));
        let h = w.multibody_joints.insert(parent, b, joint, true).unwrap();
        first.get_or_insert(h);
        parent = b;
    }
    first.expect("a chain of at least one link")
}

/// A double pendulum in the x-y plane hinged on z to a fixed base: link i has mass `m[i]`, its
/// centre of mass `c[i]` along x from its hinge and inertia `i[i]` about it; hinge 2 is `l1`
/// along link 1.
#[test]
fn a_double_pendulum_mass_matrix_matches_its_closed_form() {
    let (m, c, iz, l1) = ([0.7f32, 0.4], [0.12f32, 0.09], [2e-3f32, 1e-3], 0.25f32);
    let mut w = PhysicsWorld::new();
    let base = w.bodies.insert(RigidBodyBuilder::fixed().build());
    let inertia = |i: usize| V::new(iz[i], iz[i], iz[i]);
    let a = body(&mut w, V::ZERO, m[0], V::new(c[0], 0.0, 0.0), inertia(0));
    let b = body(
        &mut w,
        V::new(l1, 0.0, 0.0),
        m[1],
        V::new(c[1], 0.0, 0.0),
        inertia(1),
    );
    let j1 = w
        .multibody_joints
        .insert(base, a, hinge(V::Z, V::ZERO), true)
        .unwrap();
    w.multibody_joints
        .insert(a, b, hinge(V::Z, V::new(l1, 0.0, 0.0)), true)
        .unwrap();
    settle(&mut w);
    let q2 = 0.8f32;
    let (mb, _) = w.multibody_joints.get_mut(j1).unwrap();
    assert_eq!(mb.ndofs(), 2);
    mb.apply_displacements(&[0.3, q2]);
    let got = mb.dof_inverse_inertia(&w.bodies);

    let (m11, m12, m22) = {
        let (m, c, iz, l1, q2) = (
            m.map(f64::from),
            c.map(f64::from),
            iz.map(f64::from),
            l1 as f64,
            q2 as f64,
        );
        (
            iz[0]
                + m[0] * c[0] * c[0]
                + iz[1]
                + m[1] * (l1 * l1 + c[1] * c[1] + 2.0 * l1 * c[1] * q2.cos()),
            iz[1] + m[1] * (c[1] * c[1] + l1 * c[1] * q2.cos()),
            iz[1] + m[1] * c[1] * c[1],
        )
    };
    let det = m11 * m22 - m12 * m12;
    let want = [m22 / det, m11 / det];
    for k in 0..2 {
        let rel = (got[k] as f64 - want[k]).abs() / want[k];
        assert!(
            rel < 1e-4,
            "dof {k}: (M⁻¹)kk {} vs closed form {}",
            got[k],
            want[k]
        );
    }
}

/// A free "palm" with two two-link "fingers" (a tree: the second finger's columns come after
/// the first's).
#[test]
fn a_free_rooted_tree_mass_matrix_is_the_sum_of_its_links_inertia() {
    let mut w = PhysicsWorld::new();
    let palm = body(
        &mut w,
        V::ZERO,
        0.5,
        V::new(0.01, 0.0, 0.0),
        V::new(1e-3, 2e-3, 3e-3),
    );
    let mut links = vec![palm];
    let mut first = None;
    for (f, y) in [0.03f32, -0.03].into_iter().enumerate() {
        let mut parent = palm;
        let mut anchor = V::new(0.05, y, 0.0);
        for k in 0..2 {
            let mass = 0.05 + 0.01 * (f * 2 + k) as f32;
            let b = body(
                &mut w,
                anchor,
                mass,
                V::new(0.015, 0.002, 0.0),
                V::new(2e-6, 3e-6, 4e-6),
            );
            let axis = if k == 0 { V::Y } else { V::Z };
            let joint = hinge(
                axis,
                if parent == palm {
                    anchor
                } else {
                    V::new(0.03, 0.0, 0.0)
                },
            );
            let h = w.multibody_joints.insert(parent, b, joint, true).unwrap();
            first.get_or_insert(h);
            links.push(b);
            parent = b;
            anchor = V::new(0.0, 0.0, 0.0);
        }
    }
    settle(&mut w);
    assert_inverse_mass_is_the_sum_of_link_inertias(&mut w, first.unwrap(), 6 + 4);
}

/// Asserts that `M⁻¹` from the LU of the multibody holding `joint` (of `ndofs` DoF), at a
/// non-trivial configuration, equals the inverse of `Σ Jᵀ diag(m, I) J` summed here from its
/// public body Jacobians: factorised by `dof_inverse_inertia` (the pivoted LU), then by a step
/// of the explicit Coriolis mode (`set_explicit_coriolis`: the symmetric elimination), which
/// moves nothing here (no gravity, no velocity, no damping).
fn assert_inverse_mass_is_the_sum_of_link_inertias(
    w: &mut PhysicsWorld,
    joint: MultibodyJointHandle,
    ndofs: usize,
) {
    {
        let (mb, _) = w.multibody_joints.get_mut(joint).unwrap();
        let n = mb.ndofs();
        assert_eq!(n, ndofs);
        let mut disp = vec![0.0f32; n];
        for (k, d) in disp.iter_mut().enumerate() {
            *d = 0.1 + 0.07 * k as f32;
        }
        mb.apply_displacements(&disp);
        // No joint damping (rapier's default is not zero): a step's matrix is then `M` too.
        mb.damping_mut().fill(0.0);
        // The bodies' world inertias at the new configuration first: the mass matrix reads them.
        mb.forward_kinematics(&w.bodies, false);
        mb.update_rigid_bodies(&mut w.bodies, true);
        let _ = mb.dof_inverse_inertia(&w.bodies); // forward kinematics, Jacobians, the LU
    }
    assert_inverse_mass_matches(w, joint);
    let symmetric = |w: &mut PhysicsWorld| {
        let (mb, _) = w.multibody_joints.get_mut(joint).unwrap();
        mb.inv_augmented_mass().is_symmetric()
    };
    assert!(
        !symmetric(w),
        "dof_inverse_inertia factorises with the pivoted LU"
    );
    w.gravity = V::ZERO;
    w.multibody_joints.set_explicit_coriolis(true);
    w.step();
    assert!(
        symmetric(w),
        "the symmetric elimination fell back to the pivoted LU"
    );
    assert_inverse_mass_matches(w, joint);
}

/// The check of [`assert_inverse_mass_is_the_sum_of_link_inertias`] on the multibody's current
/// factorisation.
fn assert_inverse_mass_matches(w: &mut PhysicsWorld, joint: MultibodyJointHandle) {
    let (mb, _) = w.multibody_joints.get_mut(joint).unwrap();
    let n = mb.ndofs();
    let mut m_ref = DMatrix::<f64>::zeros(n, n);
    for (id, link) in mb.links().enumerate() {
        let rb = &w.bodies[link.rigid_body_handle()];
        let j = mb.body_jacobian(id).map(f64::from);
        let mp = rb.mass_properties().local_mprops;
        let r = {
            let q = rb.rotation();
            nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                q.w as f64, q.x as f64, q.y as f64, q.z as f64,
            ))
            .to_rotation_matrix()
            .into_inner()
        };
        let pi = mp.principal_inertia();
        let i_w = r
            * Matrix3::from_diagonal(&Vector3::new(pi.x, pi.y, pi.z).map(f64::from))
            * r.transpose();
        let mut m6 = DMatrix::<f64>::zeros(6, 6);
        for a in 0..3 {
            m6[(a, a)] = mp.mass() as f64;
        }
        m6.view_mut((3, 3), (3, 3)).copy_from(&i_w);
        m_ref += j.transpose() * m6 * &j;
    }
    let inv_ref = m_ref.try_inverse().expect("M is invertible");
    for k in 0..n {
        let mut e = DVector::<f32>::zeros(n);
        e[k] = 1.0;
        assert!(mb.inv_augmented_mass().solve_mut(&mut e));
        for r in 0..n {
            let want = inv_ref[(r, k)];
            let scale = inv_ref[(k, k)].abs().max(inv_ref[(r, r)].abs());
            assert!(
                (e[r] as f64 - want).abs() <= 2e-3 * scale,
                "(M⁻¹)[{r},{k}] = {} vs Σ Jᵀ M J: {want}",
                e[r]
            );
        }
    }
}

/// A free root with a 7-link chain: 13 DoF, so the last links have more non-zero Jacobian
/// columns than the patch's fixed-width sums take (12) and go through its dot-product path.
#[test]
fn a_long_free_rooted_chain_mass_matrix_is_the_sum_of_its_links_inertia() {
    let mut w = PhysicsWorld::new();
    let root = body(
        &mut w,
        V::ZERO,
        0.4,
        V::new(0.0, 0.01, 0.0),
        V::new(1e-3, 2e-3, 3e-3),
    );
    let axes: Vec<V> = (0..7).map(|k| [V::Z, V::Y, V::X][k % 3]).collect();
    let first = chain(
        &mut w,
        root,
        0.04,
        &axes,
        |k| 0.05 + 0.005 * k as f32,
        V::new(0.015, 0.002, 0.0),
        V::new(2e-6, 3e-6, 4e-6),
    );
    settle(&mut w);
    assert_inverse_mass_is_the_sum_of_link_inertias(&mut w, first, 6 + 7);
}

/// A free-rooted chain tumbling under gravity with joint velocities; returns its link poses
/// after `steps`, and optionally moves the root body by `teleport` after the first step.
fn tumble(skip: bool, steps: usize, teleport: Option<V>) -> Vec<Pose> {
    let mut w = PhysicsWorld::new();
    w.multibody_joints.set_skip_pre_step_kinematics(skip);
    let root = body(&mut w, V::ZERO, 0.3, V::ZERO, V::new(1e-3, 1e-3, 1e-3));
    let first = chain(
        &mut w,
        root,
        0.05,
        &[V::Z; 3],
        |_| 0.05,
        V::new(0.02, 0.0, 0.0),
        V::new(1e-5, 1e-5, 1e-5),
    );
    {
        let (mb, _) = w.multibody_joints.get_mut(first).unwrap();
        let mut v = mb.generalized_velocity_mut();
        for (k, x) in v.iter_mut().enumerate() {
            *x = 0.5 - 0.15 * k as f32;
        }
    }
    let handles: Vec<_> = w.bodies.iter().map(|(h, _)| h).collect();
    for s in 0..steps {
        w.step();
        if s == 0 {
            if let Some(to) = teleport {
                w.bodies[root].set_translation(to, true);
            }
        }
    }
    handles.iter().map(|h| *w.bodies[*h].position()).collect()
}

#[test]
fn skipping_the_pre_step_kinematics_changes_no_trajectory() {
    let (on, off) = (tumble(true, 300, None), tumble(false, 300, None));
    assert_eq!(on, off, "the skip must be exact");
    // And the chain did move (a test of a still world would prove nothing).
    assert!((on[1].translation - tumble(false, 1, None)[1].translation).length() > 0.05);
}

#[test]
fn a_root_moved_between_steps_is_followed_with_the_skip_on() {
    let to = V::new(1.0, 2.0, 3.0);
    for skip in [true, false] {
        let poses = tumble(skip, 3, Some(to));
        let d = (poses[0].translation - to).length();
        // Two steps of 1/60 s at < 1 m/s from where it was put; 3.7 m if it were not followed.
        assert!(
            d < 0.05,
            "skip {skip}: the root is {d} m from where it was moved"
        );
    }
}

/// Linear and angular momentum (world frame, about the origin; kg·m/s, kg·m²/s) of a
/// world's dynamic bodies.
fn momentum(w: &PhysicsWorld) -> (Vector3<f64>, Vector3<f64>) {
    let v3 = |v: V| Vector3::new(v.x as f64, v.y as f64, v.z as f64);
    let (mut p, mut l) = (Vector3::zeros(), Vector3::zeros());
    for (_, rb) in w.bodies.iter().filter(|(_, rb)| rb.is_dynamic()) {
        let mv = rb.mass() as f64 * v3(rb.linvel());
        let q = rb.rotation();
        let r = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            q.w as f64, q.x as f64, q.y as f64, q.z as f64,
        ))
        .to_rotation_matrix()
        .into_inner();
        // The test's bodies have their principal axes along the body axes.
        let i_w = r
            * Matrix3::from_diagonal(&v3(rb.mass_properties().local_mprops.principal_inertia()))
            * r.transpose();
        p += mv;
        l += v3(rb.center_of_mass()).cross(&mv) + i_w * v3(rb.angvel());
    }
    (p, l)
}

/// A free-rooted 3-link chain coasting without gravity or damping, its joints spun up: the
/// explicit Coriolis mode (`set_explicit_coriolis`) must keep its linear and angular momentum,
/// i.e. its velocity-product forces must be there (without them the joint velocities would
/// stay constant while the links' centres of mass swing); and it must stay close to the
/// default semi-implicit mode, without being identical to it (the option must act). A mutant
/// that leaves those forces out fails both checks.
#[test]
fn the_explicit_coriolis_mode_keeps_momentum_and_follows_the_semi_implicit_one() {
    let coast = |explicit: bool, steps: usize| {
        let mut w = PhysicsWorld::new();
        w.gravity = V::ZERO;
        w.multibody_joints.set_explicit_coriolis(explicit);
        let root = body(&mut w, V::ZERO, 0.3, V::ZERO, V::new(1e-3, 1e-3, 1e-3));
        let first = chain(
            &mut w,
            root,
            0.05,
            &[V::Z, V::Y, V::Z],
            |_| 0.05,
            V::new(0.02, 0.0, 0.0),
            V::new(1e-5, 1e-5, 1e-5),
        );
        w.step(); // settles body types and mass properties; nothing moves yet
        {
            let (mb, _) = w.multibody_joints.get_mut(first).unwrap();
            mb.damping_mut().fill(0.0); // rapier's default joint damping would take momentum
            let mut v = mb.generalized_velocity_mut();
            for (k, x) in v.iter_mut().enumerate() {
                // The root at rest, the three joints at 3, −2 and 4 rad/s.
                *x = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.0, -2.0, 4.0][k];
            }
        }
        w.step();
        let start = momentum(&w);
        let handles: Vec<_> = w.bodies.iter().map(|(h, _)| h).collect();
        for _ in 0..steps {
            w.step();
        }
        let poses: Vec<Pose> = handles.iter().map(|h| *w.bodies[*h].position()).collect();
        (start, momentum(&w), poses)
    };
    let steps = 120; // 2 s at rapier's default 1/60 s
    let ((p0, l0), (p1, l1), explicit) = coast(true, steps);
    // Measured: 0.33 % and 0.65 % here (2.5 % and 1.5 % in the semi-implicit mode); 73 % and
    // 85 % with the explicit mode's velocity-product forces left out.
    assert!(
        (p1 - p0).norm() <= 0.01 * p0.norm() && (l1 - l0).norm() <= 0.02 * l0.norm(),
        "explicit Coriolis: momentum {p0:?} -> {p1:?} kg m/s, {l0:?} -> {l1:?} kg m²/s"
    );
    let (_, _, implicit) = coast(false, steps);
    let (mut largest, mut moved) = (0.0f32, 0.0f32);
    for (a, b) in explicit.iter().zip(&implicit) {
        largest = largest.max((a.translation - b.translation).length());
    }
    let (_, _, start) = coast(true, 0);
    for (a, b) in explicit.iter().zip(&start) {
        moved = moved.max((a.translation - b.translation).length());
    }
    assert!(moved > 0.02, "the chain must move: {moved} m");
    // 3.6 mm of 205 mm here; 205 mm with the velocity-product forces left out.
    assert!(
        largest > 0.0 && largest < 0.05 * moved,
        "explicit vs semi-implicit: {largest} m apart after {steps} steps (moved {moved} m)"
    );
}

/// A free-rooted 3-link chain carrying a box, sliding down a frictionless 20° slope (gravity
/// tilted by 20° over a flat floor; friction 1 between the chain and the box): the two must
/// slide as one, the box held by static friction (tan 20° = 0.36 < 1). The box's contacts are
/// multibody links against a body that is not one, so their normal and tangent rows go through
/// the patch's batched `fill_jacobians_rows` and transposed solve (item 11), and with both
/// bodies moving a link's rows must match the box's: a mismatch (e.g. the tangent rows
/// exchanged) slides the box off. Returns (how far the box moved against the chain's root,
/// how far the root slid) over `steps`, in m.
fn slide_on_a_slope(steps: usize) -> (f32, f32) {
    let mut w = PhysicsWorld::new();
    w.multibody_joints.set_explicit_coriolis(true);
    let tilt = 20f32.to_radians();
    w.gravity = V::new(9.81 * tilt.sin(), 0.0, -9.81 * tilt.cos());
    let floor = w.bodies.insert(RigidBodyBuilder::fixed().build());
    w.colliders.insert_with_parent(
        ColliderBuilder::cuboid(10.0, 10.0, 0.05)
            .translation(V::new(0.0, 0.0, -0.06))
            .friction(0.0)
            .friction_combine_rule(CoefficientCombineRule::Min)
            .build(),
        floor,
        &mut w.bodies,
    );
    let root = body(&mut w, V::ZERO, 0.3, V::ZERO, V::new(1e-3, 1e-3, 1e-3));
    chain(
        &mut w,
        root,
        0.05,
        &[V::Z, V::Y, V::Z],
        |_| 0.05,
        V::ZERO,
        V::new(1e-5, 1e-5, 1e-5),
    );
    let links: Vec<_> = w
        .bodies
        .iter()
        .map(|(h, _)| h)
        .filter(|h| *h != floor)
        .collect();
    for h in links {
        w.colliders.insert_with_parent(
            ColliderBuilder::cuboid(0.02, 0.015, 0.01)
                .friction(1.0)
                .build(),
            h,
            &mut w.bodies,
        );
    }
    let load = w.bodies.insert(
        RigidBodyBuilder::dynamic()
            .translation(V::new(0.025, 0.0, 0.02))
            .can_sleep(false)
            .build(),
    );
    w.colliders.insert_with_parent(
        ColliderBuilder::cuboid(0.04, 0.03, 0.01)
            .density(500.0)
            .friction(1.0)
            .build(),
        load,
        &mut w.bodies,
    );
    let offset = |w: &PhysicsWorld| w.bodies[load].translation() - w.bodies[root].translation();
    let (o0, r0) = (offset(&w), w.bodies[root].translation());
    for _ in 0..steps {
        w.step();
    }
    let (o1, r1) = (offset(&w), w.bodies[root].translation());
    ((o1 - o0).length(), (r1 - r0).length())
}

#[test]
fn a_multibody_carries_a_box_down_a_slope_by_static_friction() {
    let (slip, slid) = slide_on_a_slope(30);
    assert!(
        slid > 0.1,
        "the chain must slide down the frictionless slope: {slid} m"
    );
    assert!(
        slip < 2e-3,
        "the box slipped {slip} m on the chain (friction 1, slope 20°)"
    );
}
