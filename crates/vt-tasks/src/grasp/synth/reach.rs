//! Where the palm can go in synthesis: the arm's reach (also under the placement noise) and the palm's orientations.

use super::*;

/// Palm-down orientation with the fingers pointing at `yaw` in the object's xy plane:
/// palm +y up, palm +z (fingers) horizontal.
pub(super) fn palm_rotation(yaw: f64, pitch: f64) -> UnitQuaternion<f64> {
    let z = Vector3::new(yaw.cos(), yaw.sin(), 0.0);
    let y = Vector3::z();
    let x = y.cross(&z);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_basis_unchecked(&[x, y, z]))
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), pitch)
}

impl<'a> Ctx<'a> {
    /// The palm-origin heights (object frame) between which the arm can hold the palm at `rot`
    /// over the offset (x, y) and still lift it by the script's lift ([`DEFAULT_LIFT_M`], + a
    /// margin): found by inverse kinematics
    /// aimed far below and far above, whose joint limits stop it at the reachable extremes.
    pub(super) fn reach(
        &mut self,
        rot: &UnitQuaternion<f64>,
        x: f64,
        y: f64,
    ) -> Option<(f64, f64)> {
        let (yaw, pitch, _) = rot.euler_angles();
        let key = (
            (yaw * 100.0).round() as i64,
            (pitch * 100.0).round() as i64,
            (x * 200.0).round() as i64,
            (y * 200.0).round() as i64,
        );
        if let Some(v) = self.reach_cache.get(&key) {
            return *v;
        }
        let g = rot * self.grasp_point;
        let (cx, cy) = (self.com.x + x - g.x, self.com.y + y - g.y);
        let feasible = |z: f64| {
            self.arm_reaches(
                &(self.object_world * Isometry3::from_parts(Translation3::new(cx, cy, z), *rot)),
            )
        };
        // A height the arm surely reaches if any: mid-range above the object's top.
        let top = self.field_top();
        let (z0, z1) = (self.table_z - 0.05, top + 0.35);
        let n = 24;
        let zs: Vec<f64> = (0..=n)
            .map(|k| z0 + (z1 - z0) * k as f64 / n as f64)
            .collect();
        let ok: Vec<bool> = zs.iter().map(|&z| feasible(z)).collect();
        let (Some(first), Some(last)) = (ok.iter().position(|&o| o), ok.iter().rposition(|&o| o))
        else {
            self.reach_cache.insert(key, None);
            return None;
        };
        // Refine both ends by bisection.
        let refine = |mut good: f64, mut bad: f64| {
            for _ in 0..8 {
                let mid = 0.5 * (good + bad);
                if feasible(mid) {
                    good = mid;
                } else {
                    bad = mid;
                }
            }
            good
        };
        let lo = if first == 0 {
            zs[0]
        } else {
            refine(zs[first], zs[first - 1])
        };
        let hi = if last == n {
            zs[n]
        } else {
            refine(zs[last], zs[last + 1])
        };
        let bounds = (lo + 0.005, hi - DEFAULT_LIFT_M - 0.005);
        let v = (bounds.0 < bounds.1).then_some(bounds);
        self.reach_cache.insert(key, v);
        v
    }

    /// Whether inverse kinematics from the start pose puts the palm at `target` (world) within
    /// 1 mm and 0.01 rad.
    pub(super) fn arm_reaches(&self, target: &Isometry3<f64>) -> bool {
        let opts = vt_sim::IkOptions {
            orientation_weight: 1.0,
            ..Default::default()
        };
        let sol = vt_sim::solve_ik(
            self.model,
            self.hand.palm,
            target,
            &self.q_start,
            &self.carrier,
            &opts,
        );
        sol.position_error < 1e-3 && sol.orientation_error < 0.01
    }

    /// Whether the arm reaches the grasp `palm` (object frame), and the script's lift
    /// ([`DEFAULT_LIFT_M`], + 5 mm) above it,
    /// with the object at each extreme of the placement noise (x, y ± noise, yaw ± noise).
    pub(super) fn reachable_under_noise(&self, palm: &Isometry3<f64>) -> bool {
        let (dxy, dyaw) = self.placement_noise;
        for (sx, sy, syaw) in [
            (1.0, 1.0, 1.0),
            (1.0, -1.0, -1.0),
            (-1.0, 1.0, -1.0),
            (-1.0, -1.0, 1.0),
            (1.0, 1.0, -1.0),
            (-1.0, -1.0, -1.0),
            (1.0, -1.0, 1.0),
            (-1.0, 1.0, 1.0),
        ] {
            let shift = Isometry3::from_parts(
                Translation3::new(sx * dxy, sy * dxy, 0.0),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), syaw * dyaw),
            );
            let at = self.object_world * shift * palm;
            for lift in [0.0, DEFAULT_LIFT_M + 0.005] {
                if !self.arm_reaches(&(Translation3::new(0.0, 0.0, lift) * at)) {
                    return false;
                }
            }
        }
        true
    }

    /// Highest point of the object (object frame z, m).
    pub(super) fn field_top(&self) -> f64 {
        self.top
    }
}
