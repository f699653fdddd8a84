//! The scripted grasp executor: the physics sanity check of a reference grasp (issue 3). It
//! sees the object's true pose (perfect vision) and plays a fixed script under Position control:
//! move to the pre-grasp (the reference palm pose raised 5 cm, fingers extended), descend, close
//! to the reference joint angles (through the grasp's via posture where it has one, plus a
//! squeeze), lift 10 cm, hold. If this cannot lift an object
//! in our simulator, no learned policy will.

use crate::eval::{GraspPolicy, Observation, Step};
use crate::grasp::ReferenceGrasp;
use crate::task::hand::{HandLayout, Part};
use crate::{Result, TaskError};
use nalgebra::{Isometry3, Translation3};
use serde::{Deserialize, Serialize};
use vt_sim::{solve_ik, Body, CommandMode, IkOptions, JointId, RobotModel};

/// The script's default lift of the palm (m; [`ScriptConfig::lift_m`]). Grasp synthesis keeps
/// only grasps the arm can also hold this much higher.
pub const DEFAULT_LIFT_M: f64 = 0.13;

/// The script's timing and margins (defaults in brackets).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScriptConfig {
    /// Height of the pre-grasp above the grasp (m) [0.05; paper, approach phase].
    pub pregrasp_height_m: f64,
    /// Time to move from the start pose to the pre-grasp (s) [1.0].
    pub approach_s: f64,
    /// Time to descend from the pre-grasp to the grasp (s) [0.6].
    pub descend_s: f64,
    /// Time to close the fingers (s) [1.2: at 0.6 s the flashlight and the watch are knocked
    /// about by the arriving fingers (7/10 and 5/10 held, against 10/10 and 6/10)].
    pub close_s: f64,
    /// Time to squeeze from the reference angles to the squeezed ones (s) [0.3].
    pub squeeze_s: f64,
    /// Settling time before lifting (s) [0.2].
    pub settle_s: f64,
    /// Extra closure beyond the reference (first-contact) joint angles (rad) [0.5], added to
    /// every flexion joint ([`HandLayout::is_flexion`]) that closes (|reference| > 0.05 rad) in
    /// its direction of closure (abduction and thumb rotation are held where they are): the
    /// overshoot the position servos (kp 1 N·m/rad) turn into grip torque, ~0.5 N·m per joint.
    pub squeeze_rad: f64,
    /// Lift of the palm (m) [0.13]: 10 cm plus the servos' sag under load plus what the
    /// object slips in the hand as it leaves the table. At 0.115 a third of the watch's
    /// failures were near misses (held, but risen 8–9.9 cm): over placements 0–599 the watch
    /// held 88.8 % at 0.115 and 90.7 % at 0.13, the hammer 98.0 and 97.3 % (a few more drops
    /// in the hold); every other object the same over 0–199 (2026-12-24, explicit Coriolis).
    pub lift_m: f64,
    /// Time to lift (s) [1.0].
    pub lift_s: f64,
    /// Grip force control (touch feedback) [on]: each finger stops closing once its links
    /// press on the object with more than `grip_force_n`, and its squeeze (0..`squeeze_rad`)
    /// is then adjusted so that it presses with `grip_force_n` (the thumb with
    /// `thumb_force_ratio` times that): balanced forces do not push the object out of the
    /// hand. Off: every finger closes blindly to its reference angles and squeezes fully.
    pub grip_control: bool,
    /// Target normal force per finger on the object (N) [20.0: 3 N lets the 0.18 kg ball slip
    /// out within the 5 s hold in 3 of 10 trials; 6 N and more hold it; the squeeze limit caps
    /// what a finger can reach, so this mostly says "squeeze fully unless pressing hard"].
    pub grip_force_n: f64,
    /// The thumb's target as a multiple of a finger's [1.0]; the thumb opposes several
    /// fingers, but the squeeze limit caps what it can add anyway.
    pub thumb_force_ratio: f64,
    /// Rate of the squeeze adjustment (fraction of the full squeeze per second at a force
    /// error of one target) [4.0].
    pub grip_rate: f64,
}

impl Default for ScriptConfig {
    fn default() -> Self {
        Self {
            pregrasp_height_m: 0.05,
            approach_s: 1.0,
            descend_s: 0.6,
            close_s: 1.2,
            squeeze_s: 0.3,
            settle_s: 0.2,
            squeeze_rad: 0.5,
            lift_m: DEFAULT_LIFT_M,
            lift_s: 1.0,
            grip_control: true,
            grip_force_n: 20.0,
            thumb_force_ratio: 1.0,
            grip_rate: 4.0,
        }
    }
}

/// One finger of the scripted grip.
struct FingerGrip {
    part: Part,
    /// Its joints in the grasp file: (joint, reference angle, squeeze) (rad; the squeeze is
    /// signed in the direction of closure, 0 for joints that only place the finger).
    joints: Vec<(JointId, f64, f64)>,
    /// The via angle of each joint ([`ReferenceGrasp::via`]; rad), if the finger closes
    /// through one: open → via over the first half of the closing, via → reference over the
    /// second.
    via: Option<Vec<f64>>,
    /// Its sensing links (the force it presses with).
    links: [vt_sim::LinkId; 3],
    /// Closing progress (0..1) and squeeze level (0..1).
    progress: f64,
    squeeze: f64,
}

/// The scripted executor of one reference grasp.
pub struct ScriptedGrasp {
    model: RobotModel,
    hand: HandLayout,
    grasp: ReferenceGrasp,
    cfg: ScriptConfig,
    carrier: Vec<JointId>,
    start: Vec<f32>,
    pregrasp: Vec<f32>,
    at_grasp: Vec<f32>,
    /// The arm and wrist lifted by `lift_m` (IK), fingers as at the grasp.
    lifted: Vec<f32>,
    /// Per finger (thumb first): what it closes and its grip state.
    fingers: Vec<FingerGrip>,
    /// Time of the previous `act` (s).
    t_prev: f64,
    name: String,
}

impl ScriptedGrasp {
    /// Builds the executor; fails if the grasp names joints the model lacks.
    pub fn new(
        model: RobotModel,
        hand: HandLayout,
        grasp: ReferenceGrasp,
        cfg: ScriptConfig,
    ) -> Result<Self> {
        let mut reference = Vec::new();
        for (name, v) in &grasp.joints {
            let id = model.joint_id(name).map_err(|_| TaskError::Config {
                path: format!("grasp `{}`", grasp.object).into(),
                element: format!("joints.{name}"),
                message: "the robot has no such joint".into(),
            })?;
            reference.push((id, *v));
        }
        let carrier: Vec<JointId> = hand
            .joints(Part::Arm)
            .iter()
            .chain(hand.joints(Part::Wrist))
            .copied()
            .collect();
        let fingers = hand
            .fingers
            .iter()
            .map(|f| {
                let joints = hand
                    .joints(f.part)
                    .iter()
                    .filter_map(|id| {
                        let &(_, v) = reference.iter().find(|(j, _)| j == id)?;
                        let squeeze = if v.abs() > 0.05 && hand.is_flexion(*id) {
                            cfg.squeeze_rad * v.signum()
                        } else {
                            0.0
                        };
                        Some((*id, v, squeeze))
                    })
                    .collect::<Vec<_>>();
                let via_of = |id: &JointId| {
                    let name = &model.dof(*id).name;
                    grasp.via.iter().find(|(n, _)| n == name).map(|(_, v)| *v)
                };
                let via = joints
                    .iter()
                    .any(|(id, _, _)| via_of(id).is_some())
                    .then(|| {
                        joints
                            .iter()
                            .map(|(id, v, _)| via_of(id).unwrap_or(0.5 * v))
                            .collect()
                    });
                FingerGrip {
                    part: f.part,
                    via,
                    joints,
                    links: f.links,
                    progress: 0.0,
                    squeeze: 0.0,
                }
            })
            .collect::<Vec<_>>();
        Ok(ScriptedGrasp {
            fingers,
            t_prev: 0.0,
            name: format!("scripted:{}", grasp.object),
            model,
            hand,
            grasp,
            cfg,
            carrier,
            start: Vec::new(),
            pregrasp: Vec::new(),
            at_grasp: Vec::new(),
            lifted: Vec::new(),
        })
    }

    /// Joint positions putting the palm at `palm` (world) with the fingers as in `q0`.
    fn ik(&self, palm: &Isometry3<f64>, q0: &[f64]) -> Result<Vec<f64>> {
        reach_palm(&self.model, &self.hand, &self.grasp.object, palm, q0)
    }
}

/// Joint positions (one per DoF) that put the palm at `palm` (world frame) by moving the arm
/// and the wrist from `q0` (inverse kinematics; the fingers keep their `q0` angles). An error
/// naming the grasp of `object` when the pose is missed by more than 2 mm or 0.02 rad. Shared
/// by the scripted executor and the learned grasp phase's reference arm posture.
pub fn reach_palm(
    model: &RobotModel,
    hand: &HandLayout,
    object: &str,
    palm: &Isometry3<f64>,
    q0: &[f64],
) -> Result<Vec<f64>> {
    let carrier: Vec<JointId> = hand
        .joints(Part::Arm)
        .iter()
        .chain(hand.joints(Part::Wrist))
        .copied()
        .collect();
    let sol = solve_ik(model, hand.palm, palm, q0, &carrier, &IkOptions::default());
    if sol.position_error > 2e-3 || sol.orientation_error > 0.02 {
        return Err(TaskError::Invalid {
            what: format!("reaching the grasp of `{object}`"),
            message: format!(
                "inverse kinematics misses the palm pose by {:.1} mm / {:.3} rad",
                sol.position_error * 1e3,
                sol.orientation_error
            ),
        });
    }
    Ok(sol.q)
}

fn lerp(a: &[f32], b: &[f32], s: f32, out: &mut [f32]) {
    let s = s.clamp(0.0, 1.0);
    for ((o, x), y) in out.iter_mut().zip(a).zip(b) {
        *o = x + (y - x) * s;
    }
}

/// Smoothstep: zero velocity at both ends of each segment.
fn smooth(s: f64) -> f32 {
    let s = s.clamp(0.0, 1.0);
    (s * s * (3.0 - 2.0 * s)) as f32
}

impl GraspPolicy for ScriptedGrasp {
    fn name(&self) -> &str {
        &self.name
    }

    fn reset(&mut self, obs: &Observation, _seed: u64) -> Result<()> {
        let n = self.model.num_dofs();
        vt_nets::check_len("scripted grasp: observed joints", obs.q.len(), 1, n)?;
        let object = obs.object_pose.cast::<f64>();
        let palm = object * self.grasp.palm;
        let pre = Isometry3::from_parts(
            Translation3::from(
                palm.translation.vector + nalgebra::Vector3::z() * self.cfg.pregrasp_height_m,
            ),
            palm.rotation,
        );
        let q0: Vec<f64> = obs.q.iter().map(|&v| v as f64).collect();
        let open: Vec<f64> = {
            let mut q = q0.clone();
            for j in self.hand.finger_joints() {
                q[j.0] = 0.0;
            }
            q
        };
        let q_pre = self.ik(&pre, &open)?;
        let q_grasp = self.ik(&palm, &q_pre)?;
        let up = Isometry3::from_parts(
            Translation3::from(palm.translation.vector + nalgebra::Vector3::z() * self.cfg.lift_m),
            palm.rotation,
        );
        let q_up = self.ik(&up, &q_grasp)?;
        self.lifted = q_up.iter().map(|&v| v as f32).collect();
        self.start = obs.q.clone();
        self.pregrasp = q_pre.iter().map(|&v| v as f32).collect();
        self.at_grasp = q_grasp.iter().map(|&v| v as f32).collect();
        for f in &mut self.fingers {
            f.progress = 0.0;
            f.squeeze = 0.0;
        }
        self.t_prev = obs.time;
        Ok(())
    }

    fn act(&mut self, obs: &Observation, cmd: &mut [f32]) -> Result<Step> {
        // Before a reset the trajectory is empty: no length matches it.
        let n = self.at_grasp.len();
        vt_nets::check_len("scripted grasp: observed joints", obs.q.len(), 1, n)?;
        vt_nets::check_len("scripted grasp: commands", cmd.len(), 1, n)?;
        let c = &self.cfg;
        let t = obs.time;
        let t_pre = c.approach_s;
        let t_down = t_pre + c.descend_s;
        let t_close = t_down + c.close_s;
        let t_squeeze = t_close + c.squeeze_s;
        let t_lift = t_squeeze + c.settle_s;
        if t < t_pre {
            lerp(&self.start, &self.pregrasp, smooth(t / t_pre), cmd);
        } else if t < t_down {
            lerp(
                &self.pregrasp,
                &self.at_grasp,
                smooth((t - t_pre) / c.descend_s),
                cmd,
            );
        } else {
            cmd.copy_from_slice(&self.at_grasp);
            let dt = (t - self.t_prev).max(0.0);
            // Close every finger to its reference (first-contact) angles at once, so that they
            // arrive together and no finger pushes the object away alone; then squeeze.
            for f in &mut self.fingers {
                let target = c.grip_force_n
                    * if f.part == Part::Thumb {
                        c.thumb_force_ratio
                    } else {
                        1.0
                    };
                let force: f64 = obs
                    .contacts
                    .iter()
                    .filter(|k| f.links.contains(&k.link) && matches!(k.other, Body::Object(_)))
                    .map(|k| k.normal_force as f64)
                    .sum();
                if c.grip_control {
                    if force < target {
                        f.progress = (f.progress + dt / c.close_s).min(1.0);
                    }
                    if t >= t_close {
                        let err = ((target - force) / target).clamp(-1.0, 1.0);
                        f.squeeze = (f.squeeze + c.grip_rate * err * dt).clamp(0.0, 1.0);
                    }
                } else {
                    f.progress = ((t - t_down) / c.close_s).clamp(0.0, 1.0);
                    f.squeeze = ((t - t_close) / c.squeeze_s).clamp(0.0, 1.0);
                }
                let s_close = smooth(f.progress) as f64;
                let s_squeeze = smooth(f.squeeze) as f64;
                for (k, &(id, v, squeeze)) in f.joints.iter().enumerate() {
                    let closed = match &f.via {
                        None => v * s_close,
                        Some(via) if s_close < 0.5 => via[k] * 2.0 * s_close,
                        Some(via) => via[k] + (v - via[k]) * (2.0 * s_close - 1.0),
                    };
                    cmd[id.0] = (closed + squeeze * s_squeeze) as f32;
                }
            }
            if t >= t_lift {
                let s = smooth((t - t_lift) / c.lift_s);
                for &j in &self.carrier {
                    cmd[j.0] = self.at_grasp[j.0] + (self.lifted[j.0] - self.at_grasp[j.0]) * s;
                }
            }
        }
        self.t_prev = t;
        Ok(Step::Continue(CommandMode::Position))
    }
}
