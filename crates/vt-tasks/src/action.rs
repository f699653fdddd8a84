//! From a learned agent's action (normalised to [−1, 1] per joint) to joint commands: the
//! action parametrisations of the approach and grasp phases ([`ActionMap`]) and the per-episode
//! state they need ([`Commander`]). Shared by the training environments and the learned policy
//! in the harness, so that both turn the same action into the same command.

use crate::hand::{HandLayout, Part};
use crate::{Result, TaskError};
use serde::{Deserialize, Serialize};
use vt_sim::{JointKind, RobotModel};

/// How an action in [−1, 1] becomes a joint's position target (DESIGN.md §2: `Position` mode
/// by default). Each field documents the unit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ActionMap {
    /// `target ← target + a · max_step`, the previous *target* integrated (a velocity command
    /// in target space), clamped to the joint range and to `max_lead` from the measured
    /// position. Why the target and not the measured position: the arm's servos (kp 500 N/m)
    /// need ~1 cm of lead to carry a 0.5 kg object; a target relative to the measured position
    /// could never lead by more than one step. Slides in m, hinges in rad.
    Delta {
        /// Largest step of a slide's target per control step (m).
        slide_step_m: f32,
        /// Largest step of a hinge's target per control step (rad).
        hinge_step_rad: f32,
        /// Largest lead of a slide's target over its position (m).
        slide_lead_m: f32,
        /// Largest lead of a hinge's target over its position (rad).
        hinge_lead_rad: f32,
    },
    /// `target = lo + (a + 1)/2 · (hi − lo)` over the joint's range (the paper's "actions in
    /// [−1, 1] map to the joint range").
    Absolute,
    /// `target = open + max(a, 0) · (reference + squeeze − open)` — through the reference
    /// grasp's via posture where the finger has one (`[via]` in the grasp file: open → via for
    /// a in (0, 0.5], via → reference + squeeze for a in (0.5, 1], as the scripted executor
    /// closes; straight closings of the thumb run into large objects). a ≤ 0 the extended finger
    /// (every finger joint 0, the pre-grasp), a = +1 the reference grasp closed further by
    /// `squeeze_rad` on the flexion joints ([`HandLayout::is_flexion`], in their direction of
    /// closure) — the overshoot the position servos (kp 1 N·m/rad) turn into grip torque, as
    /// in the scripted executor. Why the negative half is "open": an untrained actor outputs
    /// ≈ 0, and half-closed fingers arriving from the pre-grasp swept the ball off the table in
    /// 72 % of the first 50 training episodes. Per joint, so a finger may close some joints
    /// before others (the thumb's via postures are then the policy's to find).
    Closure {
        /// Extra closure of the flexion joints at a = +1 (rad).
        squeeze_rad: f32,
    },
    /// The target stays at the joint's position at the episode start; the action is ignored
    /// (the approach phase's arm rotation, paper: "limited to three-dimensional translation").
    Fixed,
}

impl ActionMap {
    /// The default `Delta` of the wrist and the fingers: slides 4 mm and hinges 0.02 rad per
    /// 10 ms control step (0.4 m/s, 2 rad/s), leads 3 cm and 0.3 rad.
    pub const DELTA: ActionMap = ActionMap::Delta {
        slide_step_m: 0.004,
        hinge_step_rad: 0.02,
        slide_lead_m: 0.03,
        hinge_lead_rad: 0.3,
    };

    /// The default `Delta` of the arm: slides as [`ActionMap::DELTA`], hinges 0.005 rad per
    /// step and a 0.1 rad lead. Why smaller: the arm's hinges sit ~0.4 m from the palm, so
    /// 0.02 rad moved the palm 8 mm per step, and exploration noise swung the hand into the
    /// ball (measured: a 55 N hit of the little finger 0.8 s into an episode).
    pub const ARM_DELTA: ActionMap = ActionMap::Delta {
        slide_step_m: 0.004,
        hinge_step_rad: 0.005,
        slide_lead_m: 0.03,
        hinge_lead_rad: 0.1,
    };

    fn validate(&self, what: &str) -> Result<()> {
        let bad = |field: &str, v: f32| TaskError::Invalid {
            what: format!("{what}.{field}"),
            message: format!("{v} must be finite and >= 0"),
        };
        match *self {
            ActionMap::Delta {
                slide_step_m,
                hinge_step_rad,
                slide_lead_m,
                hinge_lead_rad,
            } => {
                for (f, v) in [
                    ("slide_step_m", slide_step_m),
                    ("hinge_step_rad", hinge_step_rad),
                    ("slide_lead_m", slide_lead_m),
                    ("hinge_lead_rad", hinge_lead_rad),
                ] {
                    if !(v.is_finite() && v >= 0.0) {
                        return Err(bad(f, v));
                    }
                }
            }
            ActionMap::Closure { squeeze_rad } => {
                if !(squeeze_rad.is_finite() && squeeze_rad >= 0.0) {
                    return Err(bad("squeeze_rad", squeeze_rad));
                }
            }
            ActionMap::Absolute | ActionMap::Fixed => {}
        }
        Ok(())
    }
}

/// One joint's mapping, resolved.
#[derive(Debug, Clone, Copy)]
struct JointMap {
    dof: usize,
    map: ActionMap,
    slide: bool,
    lo: f32,
    hi: f32,
    /// Closure: open and closed (reference + squeeze) targets, and the via on the way.
    open: f32,
    closed: f32,
    via: Option<f32>,
}

/// Turns agents' actions into the 30 joint commands; holds the integrated targets of `Delta`
/// joints and the start positions of `Fixed` ones.
#[derive(Debug, Clone)]
pub struct Commander {
    /// Per action slot (agents' actions concatenated in agent order): its joint mapping.
    slots: Vec<JointMap>,
    /// Integrated targets (Delta) / start positions (Fixed), per DoF.
    state: Vec<f32>,
}

impl Commander {
    /// A commander for the action slots `parts` (their joints in [`HandLayout::joints`] order,
    /// concatenated), each part with its map (`map_of`). `reference` gives the reference grasp
    /// angle of a DoF for [`ActionMap::Closure`] (`None`: 0), `via` its via angle (`None`:
    /// closes straight).
    pub fn new(
        model: &RobotModel,
        hand: &HandLayout,
        parts: &[Part],
        map_of: impl Fn(Part, usize) -> ActionMap,
        reference: impl Fn(usize) -> Option<f64>,
        via: impl Fn(usize) -> Option<f64>,
    ) -> Result<Self> {
        let limits = model.dof_limits();
        let mut slots = Vec::new();
        for &p in parts {
            for (k, j) in hand.joints(p).iter().enumerate() {
                let map = map_of(p, k);
                map.validate(&format!("action map of `{}`", model.dof(*j).name))?;
                let (lo, hi) = limits[j.0];
                let (lo, hi) = (lo as f32, hi as f32);
                let r = reference(j.0).unwrap_or(0.0) as f32;
                let closed = match map {
                    ActionMap::Closure { squeeze_rad } if hand.is_flexion(*j) && r.abs() > 0.05 => {
                        (r + squeeze_rad * r.signum()).clamp(lo, hi)
                    }
                    _ => r,
                };
                slots.push(JointMap {
                    dof: j.0,
                    map,
                    slide: model.dof(*j).kind == JointKind::Prismatic,
                    lo,
                    hi,
                    open: 0.0f32.clamp(lo, hi),
                    closed,
                    via: via(j.0).map(|v| (v as f32).clamp(lo, hi)),
                });
            }
        }
        Ok(Commander {
            slots,
            state: vec![0.0; model.num_dofs()],
        })
    }

    /// Number of action slots.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// Whether there are no slots.
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// Starts an episode from the commands `commands` (Delta targets) and joint positions `q`
    /// (Fixed holds).
    pub fn reset(&mut self, q: &[f32], commands: &[f32]) {
        for s in &self.slots {
            self.state[s.dof] = match s.map {
                ActionMap::Fixed => q[s.dof],
                _ => commands[s.dof],
            };
        }
    }

    /// Writes the commands of the slots from `actions` (all slots' actions concatenated, each
    /// clamped to [−1, 1]; non-finite actions are written through so that the control step
    /// refuses them), given the measured joint positions `q`. DoFs without a slot keep their
    /// command.
    pub fn apply(&mut self, actions: &[f32], q: &[f32], commands: &mut [f32]) {
        for (s, &a) in self.slots.iter().zip(actions) {
            if !a.is_finite() {
                commands[s.dof] = a;
                continue;
            }
            let a = a.clamp(-1.0, 1.0);
            commands[s.dof] = match s.map {
                ActionMap::Absolute => s.lo + 0.5 * (a + 1.0) * (s.hi - s.lo),
                ActionMap::Closure { .. } => {
                    let u = a.max(0.0);
                    match s.via {
                        None => s.open + u * (s.closed - s.open),
                        Some(v) if u <= 0.5 => s.open + 2.0 * u * (v - s.open),
                        Some(v) => v + (2.0 * u - 1.0) * (s.closed - v),
                    }
                }
                ActionMap::Fixed => self.state[s.dof],
                ActionMap::Delta {
                    slide_step_m,
                    hinge_step_rad,
                    slide_lead_m,
                    hinge_lead_rad,
                } => {
                    let (step, lead) = if s.slide {
                        (slide_step_m, slide_lead_m)
                    } else {
                        (hinge_step_rad, hinge_lead_rad)
                    };
                    let t = self.state[s.dof] + a * step;
                    let t = t.clamp(q[s.dof] - lead, q[s.dof] + lead).clamp(s.lo, s.hi);
                    self.state[s.dof] = t;
                    t
                }
            };
        }
    }
}
