//! The fingers' joints: an explicit PD servo (or a torque command) per branch joint, applied
//! as equal and opposite torques on the joint's two bodies so that the reaction reaches the
//! driver and the base, and limit rows enabled only near a limit, predictively.

use super::*;

impl RapierSim {
    /// Joint coordinate and velocity of a branch DoF.
    pub(super) fn branch_joint_state(
        &self,
        jh: MultibodyJointHandle,
        kind: JointKind,
    ) -> (f32, f32) {
        match self.world.phys.multibody_joints.get(jh) {
            Some((mb, link_id)) => match mb.link(link_id) {
                Some(link) => {
                    let c = link.joint().coords();
                    let q = match kind {
                        JointKind::Prismatic => c[0],
                        _ => c[3],
                    };
                    let v = mb.joint_velocity(link);
                    (q, if v.is_empty() { 0.0 } else { v[0] })
                }
                None => (0.0, 0.0),
            },
            None => (0.0, 0.0),
        }
    }

    /// Step 4 of [`Simulator::step`]: clears the forces of the bodies rapier integrates, then
    /// applies the branch joints' servo or torque commands and the user's forces.
    pub(super) fn apply_branch_torques(&mut self) {
        let dt = self.spec.physics.dt;
        let w = &mut self.world;
        // 4. Forces on branch bodies: torque commands and user forces.
        for &h in w.bodies.iter().chain(&w.objects).chain(&w.drivers) {
            if let Some(rb) = w.phys.bodies.get_mut(h) {
                rb.reset_forces(false);
                rb.reset_torques(false);
            }
        }
        // Branch joints: explicit PD servo or torque command, applied as equal and opposite
        // torques on the joint's two bodies (so the reaction reaches the driver and the base);
        // limit constraints only where a joint is near a limit (see `limit_margin`).
        for bd in &self.branch_dofs {
            let jh = w.joints[bd.body];
            let Some((mb, link_id)) = w.phys.multibody_joints.get_mut(jh) else {
                continue;
            };
            let Some(link) = mb.link(link_id) else {
                continue;
            };
            let c = link.joint().coords();
            let q = match bd.kind {
                JointKind::Prismatic => c[0],
                _ => c[3],
            };
            let v = mb.joint_velocity(link);
            let qd = if v.is_empty() { 0.0 } else { v[0] };
            let tau = match self.modes[bd.dof] {
                CommandMode::Position => {
                    let target = self.commands[bd.dof].clamp(bd.lower, bd.upper);
                    bd.kp * (target - q) - bd.kd * qd
                }
                CommandMode::Torque => self.commands[bd.dof],
            }
            .clamp(-bd.effort, bd.effort);
            if bd.limited {
                let m = limit_margin(qd, dt);
                let near = q < bd.lower + m || q > bd.upper - m;
                if let Some(link) = mb.link_mut(link_id) {
                    let (bit, ax) = match bd.kind {
                        JointKind::Prismatic => (JointAxesMask::LIN_X, 0),
                        _ => (JointAxesMask::ANG_X, 3),
                    };
                    let data = &mut link.joint.data;
                    data.limit_axes.set(bit, near);
                    if near {
                        // rapier's multibody limits act only once violated, so a fast joint
                        // would overshoot by up to q̇·dt. Predict: if this step would cross a
                        // limit, stop at the current position instead.
                        let next = q + qd * dt;
                        let (lo, hi) = predictive_limits(q, next, bd.lower, bd.upper);
                        data.limits[ax].min = lo;
                        data.limits[ax].max = hi;
                    }
                }
            }
            if tau == 0.0 {
                continue;
            }
            let child_h = w.bodies[bd.body];
            let parent_h = bd.parent.map_or(w.drivers[bd.branch], |p| w.bodies[p]);
            let Some(child) = w.phys.bodies.get(child_h) else {
                continue;
            };
            let axis_w = child.position().rotation * v3(&bd.axis);
            let anchor = child.position().translation;
            match bd.kind {
                JointKind::Prismatic => {
                    if let Some(c) = w.phys.bodies.get_mut(child_h) {
                        c.add_force_at_point(axis_w * tau, anchor, false);
                    }
                    if let Some(p) = w.phys.bodies.get_mut(parent_h) {
                        p.add_force_at_point(-axis_w * tau, anchor, false);
                    }
                }
                _ => {
                    if let Some(c) = w.phys.bodies.get_mut(child_h) {
                        c.add_torque(axis_w * tau, false);
                    }
                    if let Some(p) = w.phys.bodies.get_mut(parent_h) {
                        p.add_torque(-axis_w * tau, false);
                    }
                }
            }
        }
        for (link, f, p) in &self.link_forces {
            let h = match self.link_loc[link.0] {
                LinkLoc::Branch(b, _) => w.bodies[b],
                LinkLoc::Base(_) => w.base,
                _ => continue,
            };
            if let Some(rb) = w.phys.bodies.get_mut(h) {
                rb.add_force_at_point(V3::new(f.x, f.y, f.z), V3::new(p.x, p.y, p.z), false);
            }
        }
    }
}

/// How close (rad or m) to a limit a branch joint must be for its limit constraint to be
/// enabled: 0.02 plus three steps of travel. Far from its limits a joint has no constraint,
/// which saves an `M⁻¹ Jᵀ` solve per joint and step (rapier builds limit rows even when inactive).
pub(super) fn limit_margin(qd: f32, dt: f32) -> f32 {
    0.02 + 3.0 * qd.abs() * dt
}

/// The limits to give rapier for a joint at `q` predicted to reach `next` this step: the true
/// limits, except that a limit about to be crossed (and not yet violated) moves to `q` itself,
/// so the limit row engages now and the joint stops short instead of overshooting.
pub(super) fn predictive_limits(q: f32, next: f32, lower: f32, upper: f32) -> (f32, f32) {
    let hi = if next > upper && q <= upper {
        q.max(lower) - 1e-6
    } else {
        upper
    };
    let lo = if next < lower && q >= lower {
        q.min(upper) + 1e-6
    } else {
        lower
    };
    (lo.min(hi), hi.max(lo))
}
