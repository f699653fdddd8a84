//! The coupling of the carrier (our reduced-coordinate arm and wrist) with rapier's bodies:
//! the base proxy's inertia, driving the proxy and the finger drivers to the carrier's base
//! pose before rapier's step, and feeding the impulses they received back into the carrier
//! after it, in the same step.

use super::*;

impl RapierSim {
    /// Sets the base proxy's mass properties from the carrier's effective inverse inertia
    /// `A = J M⁻¹ Jᵀ`: mass `1/λ_max(A_lin)` and inertia `A_rot⁻¹`. Both are lower bounds of the
    /// true effective inertia (`A_rot⁻¹` ≤ the Schur complement), so a contact impulse computed
    /// on the proxy changes the carrier's base velocity by at most what rapier assumed.
    pub(super) fn refresh_proxy_inertia(&mut self) {
        let inv = self.carrier.base_inverse_inertia();
        let lin_block = inv.fixed_view::<3, 3>(0, 0).into_owned();
        let rot_block = inv.fixed_view::<3, 3>(3, 3).into_owned();
        let lin_max = nalgebra::SymmetricEigen::new(lin_block)
            .eigenvalues
            .max()
            .max(1e-6);
        let mass = (1.0 / lin_max).min(1e4);
        let rot_eig = nalgebra::SymmetricEigen::new(rot_block);
        // Principal moments `1/λ` about the eigenvectors (world frame), which in the proxy's
        // body frame are `Rᵀ V`.
        let moments = rot_eig.eigenvalues.map(|v| 1.0 / v.max(1e-4));
        let inertia_world = rot_eig.eigenvectors
            * Matrix3::from_diagonal(&moments)
            * rot_eig.eigenvectors.transpose();
        let share = match self.rapier.driver_share {
            Some(s) => s as f64,
            None => 1.0 / self.world.drivers.len().max(1) as f64,
        };
        self.proxy.driver_share = share;
        let w = &mut self.world;
        let Some(rb) = w.phys.bodies.get_mut(w.base) else {
            return;
        };
        let r = to_iso(rb.position()).rotation.to_rotation_matrix();
        let axes_local = r.matrix().transpose() * rot_eig.eigenvectors;
        let zero = Vector3::zeros();
        rb.set_additional_mass_properties(
            mass_props_principal(mass, &zero, &moments, axes_local),
            false,
        );
        self.proxy.mass = mass;
        self.proxy.inertia_local = r.matrix().transpose() * inertia_world * r.matrix();
        let props = mass_props_principal(mass * share, &zero, &(moments * share), axes_local);
        for &dh in &w.drivers {
            if let Some(rb) = w.phys.bodies.get_mut(dh) {
                rb.set_additional_mass_properties(props, false);
            }
        }
    }

    /// Steps 1–3 of [`Simulator::step`]: the carrier integrates its own dynamics (what the hand
    /// does to it arrives in [`RapierSim::feed_back`]), then the proxy and the drivers get the
    /// velocities that reach its new base pose, and the carrier's stage bodies their poses.
    pub(super) fn drive_to_carrier(&mut self) {
        let dt = self.spec.physics.dt;
        let dtd = dt as f64;
        // 1. Carrier: integrate its own dynamics (what the hand does to it arrives in step 6).
        let zero = Vector3::zeros();
        self.carrier.step(dtd, &zero, &zero);
        let target = to_pose(&self.carrier.base_pose());

        // 2. Base proxy: effective inertia (refreshed every few steps: it changes with the arm's
        //    configuration, slowly) and the velocity that reaches the target.
        if self.proxy.age == 0 {
            self.refresh_proxy_inertia();
        }
        self.proxy.age = (self.proxy.age + 1) % PROXY_REFRESH_STEPS;
        let w = &mut self.world;
        if let Some(rb) = w.phys.bodies.get_mut(w.base) {
            let (lin, ang) = drive_twist(rb.position(), &target, dt);
            rb.set_linvel(lin, false);
            rb.set_angvel(ang, false);
            w.base_cmd = (lin, ang);
            rb.reset_forces(false);
            rb.reset_torques(false);
        }
        for &(st, h) in &w.stage_bodies {
            if let Some(rb) = w.phys.bodies.get_mut(h) {
                rb.set_next_kinematic_position(to_pose(&self.carrier.stage_pose(st)));
            }
        }
        // 3. Drivers follow the target.
        for (k, &dh) in w.drivers.iter().enumerate() {
            let cur = w
                .phys
                .bodies
                .get(dh)
                .map(|b| *b.position())
                .unwrap_or(target);
            let (lin, ang) = drive_twist(&cur, &target, dt);
            w.driver_cmd[k] = (lin, ang);
            if let Some(&lid) = w.phys.multibody_joints.rigid_body_link(dh) {
                if let Some(mb) = w.phys.multibody_joints.get_multibody_mut(lid.multibody) {
                    let mut gv = mb.generalized_velocity_mut();
                    gv[0] = lin.x;
                    gv[1] = lin.y;
                    gv[2] = lin.z;
                    gv[3] = ang.x;
                    gv[4] = ang.y;
                    gv[5] = ang.z;
                }
            }
        }
    }

    /// Step 6 of [`Simulator::step`]: the impulses that contacts, gravity and the branches'
    /// joints gave the base proxy and the drivers during rapier's step, into the carrier.
    pub(super) fn feed_back(&mut self) {
        let dtd = self.spec.physics.dt as f64;
        let (base_mass, inertia_local) = (self.proxy.mass, self.proxy.inertia_local);
        let w = &self.world;
        // 6. Feedback: the impulses that contacts, gravity and the branches' joints gave the
        //    base proxy and the drivers during this step, into the carrier (same step,
        //    semi-implicit; see `Carrier::apply_base_impulse`).
        let base_origin = self.carrier.base_pose().translation.vector;
        let mut p_lin = Vector3::zeros();
        let mut p_ang = Vector3::zeros();
        if let Some(rb) = w.phys.bodies.get(w.base) {
            let dv = na3(rb.linvel() - w.base_cmd.0);
            let dw = na3(rb.angvel() - w.base_cmd.1);
            let r = to_iso(rb.position()).rotation.to_rotation_matrix();
            p_lin += dv * base_mass;
            p_ang += r.matrix() * (inertia_local * (r.matrix().transpose() * dw));
        }
        let share = self.proxy.driver_share;
        for (k, &dh) in w.drivers.iter().enumerate() {
            let Some(&lid) = w.phys.multibody_joints.rigid_body_link(dh) else {
                continue;
            };
            let Some(mb) = w.phys.multibody_joints.get_multibody(lid.multibody) else {
                continue;
            };
            let gv = mb.generalized_velocity();
            let dv = na3(V3::new(gv[0], gv[1], gv[2]) - w.driver_cmd[k].0);
            let dw = na3(V3::new(gv[3], gv[4], gv[5]) - w.driver_cmd[k].1);
            let Some(rb) = w.phys.bodies.get(dh) else {
                continue;
            };
            let r = to_iso(rb.position()).rotation.to_rotation_matrix();
            let f = dv * (base_mass * share);
            let t = r.matrix() * (inertia_local * (r.matrix().transpose() * dw)) * share;
            let o = na3(rb.position().translation);
            p_lin += f;
            p_ang += t + (o - base_origin).cross(&f);
        }
        self.branch_wrench = (p_lin / dtd, p_ang / dtd);
        self.carrier.apply_base_impulse(&p_lin, &p_ang, dtd);
    }
}

/// Twist that moves `from` onto `to` in `dt`: (linear, angular), world frame.
pub(super) fn drive_twist(from: &Pose, to: &Pose, dt: f32) -> (V3, V3) {
    let lin = (to.translation - from.translation) / dt;
    let dq = to.rotation * from.rotation.inverse();
    // Shortest rotation.
    let dq = if dq.w < 0.0 { -dq } else { dq };
    (lin, dq.to_scaled_axis() / dt)
}
