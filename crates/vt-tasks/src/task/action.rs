//! From a learned agent's action (normalised to [−1, 1] per joint) to joint commands: the
//! action parametrisations of the approach and grasp phases ([`ActionMap`]) and the per-episode
//! state they need ([`Commander`]). Shared by the training environments and the learned policy
//! in the harness, so that both turn the same action into the same command.

use crate::task::hand::{HandLayout, Part};
use crate::{Result, TaskError};
use serde::{Deserialize, Serialize};
use vt_sim::{JointKind, RobotModel};

/// How an action in [−1, 1] becomes a joint's position target (docs/design.md §2: `Position` mode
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
    /// The finger's path from open to closed, followed by the closure progress `u`: open → via
    /// (where the grasp file has a `[via]` posture; straight closings of the thumb run into
    /// large objects) → the reference grasp at `u` = [`CLOSURE_AT_REFERENCE`] → the reference
    /// closed further by `squeeze_rad` on the flexion joints ([`HandLayout::is_flexion`], in
    /// their direction of closure) at `u` = 1: the overshoot the position servos (kp
    /// 1 N·m/rad) turn into grip torque, as in the scripted executor. Every finger reaches its
    /// reference (first-contact) posture at the same `u`, so that fingers closed together meet
    /// the object together (measured: with the squeeze spread over the whole path the fingers
    /// reached the ball long before the thumb on its via path, and pushed it away).
    ///
    /// The action sets the goal `u = (a + 1)/2` over the whole path: a = −1 the extended finger
    /// (every finger joint 0, the pre-grasp), a = 0 (an untrained actor) half-way, a = +0.6
    /// the reference grasp. Why the whole path: exploration around a = 0 then moves the
    /// fingertips within reach of their rewards (with `u = max(a, 0)` the first 16 k steps
    /// never rewarded a finger); the arm's [`ActionMap::Reference`] brings the palm down
    /// straight, so half-closed fingers do not touch the ball (measured: 3 placements, 3 s at
    /// u = 0.5 and 0.6, the ball unmoved). Per joint, so a finger may close some joints before
    /// others.
    ///
    /// The progress follows the goal at a bounded rate, by at most `step` per control step, so
    /// that the fingers close along the path over `1/step` control steps as the scripted
    /// executor's do (measured: targets that jumped flicked the ball out of the hand, and
    /// joints slewed one by one skipped the thumb's via).
    Closure {
        /// Extra closure of the flexion joints at a = +1 (rad).
        squeeze_rad: f32,
        /// Largest change of the closure progress per control step (fraction of the path).
        step: f32,
    },
    /// `goal = reference + a · range` around the episode's reference posture (the arm posture
    /// that puts the palm at the reference grasp's palm pose on the object where it lies,
    /// [`crate::reference_posture`]); the target slews toward the goal by at most one step per
    /// control step. For the hand's lift slide ([`HandLayout::lift`]) the positive half reaches
    /// `lift_range_m` above the reference (a ≤ 0: `slide_range_m` below). Why: the paper's
    /// grasp phase starts at the pre-grasp, where the reference grasp is known; a target relative
    /// to it makes a = 0 "at the grasp" and leaves the policy the corrections, the timing of the
    /// closing and the lift, instead of a 6-D path (measured: with [`ActionMap::Delta`] arms the
    /// first 100k-step runs never reached the grasp pose, their hinges rotated away from it).
    Reference {
        /// Reach of a slide's goal around its reference (m).
        slide_range_m: f32,
        /// Reach of a hinge's goal around its reference (rad).
        hinge_range_rad: f32,
        /// Reach of the lift slide's goal above its reference at a = +1 (m).
        lift_range_m: f32,
        /// Largest step of a slide's target per control step (m).
        slide_step_m: f32,
        /// Largest step of a hinge's target per control step (rad).
        hinge_step_rad: f32,
        /// Whether the lift raises the whole arm posture toward the one that puts the palm
        /// `lift_range_m` above the reference grasp (inverse kinematics at the episode start,
        /// [`Commander::set_lift_posture`], as the scripted executor lifts), rather than the
        /// lift slide alone [true for the grasp phase; false in files that predate it]. Why:
        /// the lift slide (Adroit's ARTy) spans 0–0.2 m, and the rubber duck's reference grasp
        /// puts it at 0.19 m, so the slide alone lifted the duck at most 1–5 cm (measured with
        /// the open-loop probe, `examples/open_loop_grasp.rs`: 0 of 4 lifts, the ball 3 of 3);
        /// the arm's other joints can still raise the palm. The lift action's positive part `s`
        /// moves every `Reference` joint by `s` times its difference to that posture (the
        /// wrist's too); where the posture cannot be reached, the slide alone lifts.
        #[serde(default)]
        lift_ik: bool,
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

    /// The default `Reference` of the arm: ±3 cm and ±0.1 rad of correction, the lift up to
    /// 20 cm above the grasp, steps 4 mm and 0.01 rad per 10 ms control step (0.4 m/s, 1 rad/s).
    pub const ARM_REFERENCE: ActionMap = ActionMap::Reference {
        slide_range_m: 0.03,
        hinge_range_rad: 0.1,
        lift_range_m: 0.2,
        slide_step_m: 0.004,
        hinge_step_rad: 0.01,
        lift_ik: false,
    };

    /// The grasp phase's default for arm and wrist: ±1 cm and ±0.03 rad of correction around
    /// the reference posture (the inverse kinematics does the reaching), the lift up to 20 cm,
    /// the same steps as [`ActionMap::ARM_REFERENCE`]. Why small: DDPG's actors saturate, and a
    /// saturated arm at ±0.03 rad moves the palm ~1.5 cm. Measured on the ball (not a clean
    /// A/B: the finger actors and the update cadence differed too): ±2 cm / ±0.05 rad with MLP
    /// fingers, updates every 2 steps, held-aside 0–20 % in 30 k steps and most training
    /// episodes knocking the ball away; these ranges with fusion fingers, updates every 4
    /// steps, 64 % of the 50 evaluation placements after 60 k steps.
    pub const ARM_CORRECTION: ActionMap = ActionMap::Reference {
        slide_range_m: 0.01,
        hinge_range_rad: 0.03,
        lift_range_m: 0.2,
        slide_step_m: 0.004,
        hinge_step_rad: 0.01,
        lift_ik: true,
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
            ActionMap::Reference {
                slide_range_m,
                hinge_range_rad,
                lift_range_m,
                slide_step_m,
                hinge_step_rad,
                lift_ik: _,
            } => {
                for (f, v) in [
                    ("slide_range_m", slide_range_m),
                    ("hinge_range_rad", hinge_range_rad),
                    ("lift_range_m", lift_range_m),
                    ("slide_step_m", slide_step_m),
                    ("hinge_step_rad", hinge_step_rad),
                ] {
                    if !(v.is_finite() && v >= 0.0) {
                        return Err(bad(f, v));
                    }
                }
            }
            ActionMap::Closure { squeeze_rad, step } => {
                for (f, v) in [("squeeze_rad", squeeze_rad), ("step", step)] {
                    if !(v.is_finite() && v >= 0.0) {
                        return Err(bad(f, v));
                    }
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
    /// The hand's lift slide.
    lift: bool,
    lo: f32,
    hi: f32,
    /// Closure: open, reference and closed (reference + squeeze) targets, and the via on the
    /// way.
    open: f32,
    reference: f32,
    closed: f32,
    via: Option<f32>,
}

/// The closure progress at which every finger is at its reference grasp posture
/// ([`ActionMap::Closure`]); the squeeze takes the rest of the path.
pub const CLOSURE_AT_REFERENCE: f32 = 0.8;

impl JointMap {
    /// The closure target at progress `u` ∈ [0, 1].
    fn closure(&self, u: f32) -> f32 {
        let r = CLOSURE_AT_REFERENCE;
        if u >= r {
            return self.reference + (u - r) / (1.0 - r) * (self.closed - self.reference);
        }
        match self.via {
            None => self.open + u / r * (self.reference - self.open),
            Some(v) if u <= 0.5 * r => self.open + 2.0 * u / r * (v - self.open),
            Some(v) => v + (2.0 * u / r - 1.0) * (self.reference - v),
        }
    }
}

/// Turns agents' actions into the 30 joint commands; holds the integrated targets of `Delta`
/// joints and the start positions of `Fixed` ones.
#[derive(Debug, Clone)]
pub struct Commander {
    /// Per action slot (agents' actions concatenated in agent order): its joint mapping.
    slots: Vec<JointMap>,
    /// Integrated targets (Delta, Reference) / start positions (Fixed) / closure progress
    /// (Closure), per DoF.
    state: Vec<f32>,
    /// The episode's reference posture (Reference), per DoF.
    reference: Vec<f32>,
    /// Per DoF: how far a `Reference` joint's goal moves at a full lift (lift action +1):
    /// `lift_range_m` for the lift slide and 0 for the others, or the differences to the
    /// lifted posture ([`Commander::set_lift_posture`]).
    lift_delta: Vec<f32>,
    /// The action slot of the hand's lift slide, if it has one.
    lift_slot: Option<usize>,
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
                    ActionMap::Closure { squeeze_rad, .. }
                        if hand.is_flexion(*j) && r.abs() > 0.05 =>
                    {
                        (r + squeeze_rad * r.signum()).clamp(lo, hi)
                    }
                    _ => r,
                };
                slots.push(JointMap {
                    dof: j.0,
                    map,
                    slide: model.dof(*j).kind == JointKind::Prismatic,
                    lift: *j == hand.lift,
                    lo,
                    hi,
                    open: 0.0f32.clamp(lo, hi),
                    reference: r.clamp(lo, hi),
                    closed,
                    via: via(j.0).map(|v| (v as f32).clamp(lo, hi)),
                });
            }
        }
        let lift_slot = slots.iter().position(|s| s.lift);
        Ok(Commander {
            slots,
            state: vec![0.0; model.num_dofs()],
            reference: vec![0.0; model.num_dofs()],
            lift_delta: vec![0.0; model.num_dofs()],
            lift_slot,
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

    /// Starts an episode from the commands `commands` (Delta and Reference targets) and joint
    /// positions `q` (Fixed holds). The reference posture is `commands` until
    /// [`Commander::set_reference`].
    pub fn reset(&mut self, q: &[f32], commands: &[f32]) {
        for s in &self.slots {
            self.state[s.dof] = match s.map {
                ActionMap::Fixed => q[s.dof],
                // The phases start with the fingers open (the pre-grasp).
                ActionMap::Closure { .. } => 0.0,
                _ => commands[s.dof],
            };
            self.reference[s.dof] = commands[s.dof];
            self.lift_delta[s.dof] = match s.map {
                ActionMap::Reference { lift_range_m, .. } if s.lift => lift_range_m,
                _ => 0.0,
            };
        }
    }

    /// The height (m) to which [`Commander::set_lift_posture`] wants a posture: the lift
    /// slide's `lift_range_m` when its map lifts by inverse kinematics, else `None`.
    pub fn ik_lift_height(&self) -> Option<f32> {
        match self.slots.get(self.lift_slot?)?.map {
            ActionMap::Reference {
                lift_range_m,
                lift_ik: true,
                ..
            } => Some(lift_range_m),
            _ => None,
        }
    }

    /// Sets the posture of a full lift (one value per DoF; call after
    /// [`Commander::set_reference`]): every `Reference` slot whose map has `lift_ik` then moves
    /// toward it with the lift action's positive part.
    pub fn set_lift_posture(&mut self, lifted: &[f32]) {
        for s in &self.slots {
            if let (ActionMap::Reference { lift_ik: true, .. }, Some(&v)) =
                (s.map, lifted.get(s.dof))
            {
                self.lift_delta[s.dof] = v.clamp(s.lo, s.hi) - self.reference[s.dof];
            }
        }
    }

    /// Sets the episode's reference posture (one value per DoF) of the `Reference` slots.
    pub fn set_reference(&mut self, posture: &[f32]) {
        for s in &self.slots {
            if let (ActionMap::Reference { .. }, Some(&v)) = (s.map, posture.get(s.dof)) {
                self.reference[s.dof] = v.clamp(s.lo, s.hi);
            }
        }
    }

    /// Writes the commands of the slots from `actions` (all slots' actions concatenated, each
    /// clamped to [−1, 1]; non-finite actions are written through so that the control step
    /// refuses them), given the measured joint positions `q`. DoFs without a slot keep their
    /// command.
    pub fn apply(&mut self, actions: &[f32], q: &[f32], commands: &mut [f32]) {
        // The lift's progress, for every `Reference` joint.
        let lift = self
            .lift_slot
            .and_then(|k| actions.get(k))
            .filter(|a| a.is_finite())
            .map_or(0.0, |a| a.clamp(0.0, 1.0));
        for (s, &a) in self.slots.iter().zip(actions) {
            if !a.is_finite() {
                commands[s.dof] = a;
                continue;
            }
            let a = a.clamp(-1.0, 1.0);
            commands[s.dof] = match s.map {
                ActionMap::Absolute => s.lo + 0.5 * (a + 1.0) * (s.hi - s.lo),
                ActionMap::Closure { step, .. } => {
                    let p = self.state[s.dof];
                    let u = p + (0.5 * (a + 1.0) - p).clamp(-step, step);
                    self.state[s.dof] = u;
                    s.closure(u)
                }
                ActionMap::Fixed => self.state[s.dof],
                ActionMap::Reference {
                    slide_range_m,
                    hinge_range_rad,
                    lift_range_m: _,
                    slide_step_m,
                    hinge_step_rad,
                    lift_ik: _,
                } => {
                    let (range, step) = if s.slide {
                        (slide_range_m, slide_step_m)
                    } else {
                        (hinge_range_rad, hinge_step_rad)
                    };
                    // The lift slide's positive half is the lift itself (`lift_delta`).
                    let correction = if s.lift && a > 0.0 { 0.0 } else { a * range };
                    let goal = (self.reference[s.dof] + correction + lift * self.lift_delta[s.dof])
                        .clamp(s.lo, s.hi);
                    let t = self.state[s.dof] + (goal - self.state[s.dof]).clamp(-step, step);
                    self.state[s.dof] = t;
                    t
                }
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
