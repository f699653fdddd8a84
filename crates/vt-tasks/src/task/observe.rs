//! What the learned policies observe, built from an [`Observation`]: the reference grasp's
//! targets in the world ([`GraspTargets`]), the approach phase's observation
//! ([`approach_obs`]), and the grasp phase's per-agent observations and global state
//! ([`GraspObserver`]). One implementation, used by the training environments and by the
//! learned policy in the harness (docs/design.md §4).
//!
//! Units of the observation vectors: joint angles in rad (slides in m), distances in
//! decimetres (`distance_scale` = 10 /m, so that the 5–20 cm the hand travels are O(1)
//! inputs), contact forces in units of 10 N (`force_scale` = 0.1 /N).

use crate::grasp::ReferenceGrasp;
use crate::task::control::Observation;
use crate::task::hand::{HandLayout, Part};
use crate::{Result, TaskError};
use nalgebra::{Isometry3, Point3, Translation3, Vector3};
use serde::{Deserialize, Serialize};
use vt_sensors::{ContactForceConfig, ContactForceSensor, GroupConfig, TactileSensor};
use vt_sim::RobotModel;

/// Observation scales (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ObsScales {
    /// Distances are multiplied by this (1/m) (default: 10: decimetres).
    pub distance: f32,
    /// Contact forces are multiplied by this (1/N) (default: 0.1: the scripted grip presses
    /// ~3–20 N per finger).
    pub force: f32,
    /// Joint velocities are multiplied by this (s/rad) (default: 0.1), global state only.
    pub velocity: f32,
}

impl Default for ObsScales {
    fn default() -> Self {
        ObsScales {
            distance: 10.0,
            force: 0.1,
            velocity: 0.1,
        }
    }
}

/// The reference grasp's targets, held in the object's frame and evaluated in the world at the
/// object's current pose (the targets move with the object: once it is lifted in the hand, the
/// hand is still at its grasp).
#[derive(Debug, Clone, PartialEq)]
pub struct GraspTargets {
    /// Reference palm pose, object frame.
    palm: Isometry3<f32>,
    /// The grasp point in the palm frame (fixed).
    palm_grasp_point: Point3<f32>,
    /// Reference fingertip positions, object frame, thumb first.
    tips: [Point3<f32>; 5],
    /// Fingertips with the fingers extended (all finger joints 0), palm frame.
    open_tips: [Point3<f32>; 5],
    /// Height of the pre-grasp above the grasp (m).
    pregrasp_height: f32,
}

impl GraspTargets {
    /// From a reference grasp on `model` (paper: the pre-grasp is "approximately 5 cm above
    /// the static reference grasp", fingers extended).
    pub fn new(
        model: &RobotModel,
        hand: &HandLayout,
        grasp: &ReferenceGrasp,
        pregrasp_height_m: f64,
    ) -> Result<Self> {
        let q0 = vec![0.0; model.num_dofs()];
        let fk = model.forward_kinematics(&q0);
        let palm_inv = fk[hand.palm.0].inverse();
        let in_palm = |l: vt_sim::LinkId| -> Point3<f32> {
            Point3::from((palm_inv * fk[l.0]).translation.vector).cast()
        };
        let mut tips = [Point3::origin(); 5];
        for (i, p) in Part::FINGERS.iter().enumerate() {
            let t = grasp.fingertip(*p).ok_or_else(|| TaskError::Config {
                path: format!("grasp `{}`", grasp.object).into(),
                element: format!("fingertips.{}", p.name()),
                message: "missing: the grasp phase needs every fingertip target".into(),
            })?;
            tips[i] = t.cast();
        }
        Ok(GraspTargets {
            palm: grasp.palm.cast(),
            palm_grasp_point: in_palm(hand.grasp_point),
            tips,
            open_tips: std::array::from_fn(|i| in_palm(hand.fingers[i].tip)),
            pregrasp_height: pregrasp_height_m as f32,
        })
    }

    /// The reference palm pose (world) for the object at `object`.
    pub fn palm(&self, object: &Isometry3<f32>) -> Isometry3<f32> {
        object * self.palm
    }

    /// The pre-grasp palm pose (world): the reference raised by the pre-grasp height.
    pub fn pregrasp_palm(&self, object: &Isometry3<f32>) -> Isometry3<f32> {
        Translation3::new(0.0, 0.0, self.pregrasp_height) * self.palm(object)
    }

    /// The grasp point of the reference grasp (world).
    pub fn grasp_point(&self, object: &Isometry3<f32>) -> Point3<f32> {
        self.palm(object) * self.palm_grasp_point
    }

    /// The grasp point of the pre-grasp (world).
    pub fn pregrasp_point(&self, object: &Isometry3<f32>) -> Point3<f32> {
        self.pregrasp_palm(object) * self.palm_grasp_point
    }

    /// Reference fingertip `i` (thumb first; world).
    pub fn tip(&self, object: &Isometry3<f32>, i: usize) -> Point3<f32> {
        object * self.tips[i]
    }

    /// Pre-grasp fingertip `i`: the extended finger at the pre-grasp palm pose (world).
    pub fn pregrasp_tip(&self, object: &Isometry3<f32>, i: usize) -> Point3<f32> {
        self.pregrasp_palm(object) * self.open_tips[i]
    }

    /// The palm's orientation error to the reference (rotation vector, world, rad): the
    /// rotation that takes the current palm to the reference one.
    pub fn palm_rotation_error(
        &self,
        object: &Isometry3<f32>,
        palm: &Isometry3<f32>,
    ) -> Vector3<f32> {
        (self.palm(object).rotation * palm.rotation.inverse()).scaled_axis()
    }
}

/// Length of the approach observation: 30 joint angles, the grasp point → pre-grasp vector (3),
/// the 5 fingertip → pre-grasp-fingertip distances.
pub fn approach_obs_dim(num_dofs: usize) -> usize {
    num_dofs + 3 + 5
}

/// The approach phase's observation (paper, "The Approaching Phase", state space) into `out`
/// (length [`approach_obs_dim`]). Returns `(d_palm, [d_i])` (m), what the reward uses.
pub fn approach_obs(
    obs: &Observation,
    targets: &GraspTargets,
    scales: &ObsScales,
    out: &mut [f32],
) -> (f32, [f32; 5]) {
    let n = obs.q.len();
    out[..n].copy_from_slice(&obs.q);
    let e = targets.pregrasp_point(&obs.object_pose) - obs.grasp_point;
    for k in 0..3 {
        out[n + k] = e[k] * scales.distance;
    }
    let mut d = [0.0; 5];
    for (i, di) in d.iter_mut().enumerate() {
        *di = (targets.pregrasp_tip(&obs.object_pose, i) - obs.fingertips[i]).norm();
        out[n + 3 + i] = *di * scales.distance;
    }
    (e.norm(), d)
}

/// Touch sensing of the grasp phase: a [`ContactForceSensor`] on each finger's distal, middle
/// and proximal links plus one group reading per finger, and the tactile activation (paper:
/// "once contact occurs, tactile feedback is activated, and the hand's current configuration
/// is recorded").
pub struct Tactile {
    sensor: ContactForceSensor,
    readings: Vec<f32>,
    /// Per finger (thumb first): indices of its [distal, middle, proximal, sum] readings.
    index: [[usize; 4]; 5],
    /// Whether the hand has touched the object since the episode began.
    pub active: bool,
    /// The joint positions at the first hand–object contact (empty before).
    pub activation_q: Vec<f32>,
    /// The episode time of the first contact (s; NaN before).
    pub activation_time: f64,
}

impl Tactile {
    /// Readings per finger (distal, middle, proximal, sum).
    pub const PER_FINGER: usize = 4;

    /// Builds the sensor for `hand` on `model`.
    pub fn new(model: &RobotModel, hand: &HandLayout) -> Result<Self> {
        let names = |l: vt_sim::LinkId| model.link(l).name.clone();
        let mut links = Vec::new();
        let mut groups = Vec::new();
        for f in &hand.fingers {
            let members: Vec<String> = f.links.iter().map(|l| names(*l)).collect();
            links.extend(members.iter().cloned());
            groups.push(GroupConfig {
                label: f.part.name().into(),
                members,
            });
        }
        let sensor = ContactForceConfig {
            name: "finger_contact_force".into(),
            links,
            groups,
            ..Default::default()
        }
        .build(model)?;
        let index = std::array::from_fn(|i| [3 * i, 3 * i + 1, 3 * i + 2, 15 + i]);
        Ok(Tactile {
            readings: vec![0.0; sensor.len()],
            sensor,
            index,
            active: false,
            activation_q: Vec::new(),
            activation_time: f64::NAN,
        })
    }

    /// Starts an episode (nothing felt yet).
    pub fn reset(&mut self, seed: u64) {
        self.sensor.reset(seed);
        self.readings.fill(0.0);
        self.active = false;
        self.activation_q.clear();
        self.activation_time = f64::NAN;
    }

    /// Reads the contacts of the last step; activates on the first hand–object contact.
    pub fn update(&mut self, obs: &Observation) -> Result<()> {
        self.sensor.read(&obs.contacts, &mut self.readings)?;
        if !self.active && obs.touching_object() {
            self.active = true;
            self.activation_q.clear();
            self.activation_q.extend_from_slice(&obs.q);
            self.activation_time = obs.time;
        }
        Ok(())
    }

    /// Finger `i`'s readings (N; distal, middle, proximal, sum), zero before activation.
    pub fn finger(&self, i: usize) -> [f32; 4] {
        if !self.active {
            return [0.0; 4];
        }
        self.index[i].map(|k| self.readings[k])
    }
}

/// Per-agent observations and the global state of the grasp phase (paper, "The Grasping
/// Phase", state space; docs/design.md §4), agents in [`Part::ALL`] order.
///
/// * finger agent: `[visual | tactile | gate]` — visual = own joint angles, the adjacent
///   fingers' joint angles ([`Part::adjacent`]), fingertip → reference-target vector (3) and
///   distance (1); tactile = the finger's [`Tactile::PER_FINGER`] force readings (zero until
///   activation); gate = 1 once activated, else 0 (the fusion actor's
///   [`vt_nets::TactileGate::InputColumn`]). With `tactile = false` (single-agent visual-only
///   baselines, the no-force ablation) the tactile readings and the gate are 0.
/// * arm and wrist agents: every joint angle of the hand and arm (paper: "each joint angle"),
///   the grasp point → reference vector (3), the palm's rotation error (3, rad) and the
///   object's rise above its rest height (1) — the quantities of their reward (Eq. 6–7).
/// * global state (critics): all joint angles and velocities, the object's displacement from
///   rest and its rotation, the grasp-point and fingertip errors, every force reading, the
///   gate and the rise.
pub struct GraspObserver {
    /// The targets.
    pub targets: GraspTargets,
    /// Touch sensing and activation.
    pub tactile: Tactile,
    /// Observation scales.
    pub scales: ObsScales,
    /// Whether tactile inputs are given (false: zeroed, the "-NF" ablation).
    pub tactile_inputs: bool,
    /// Joint indices of each part (agent order).
    joints: Vec<Vec<usize>>,
    /// Obs layout per agent: (visual, tactile + gate).
    dims: Vec<(usize, usize)>,
    rest: Point3<f32>,
}

impl GraspObserver {
    /// Builds the observer for a scene and a reference grasp.
    pub fn new(
        model: &RobotModel,
        hand: &HandLayout,
        targets: GraspTargets,
        scales: ObsScales,
        tactile_inputs: bool,
    ) -> Result<Self> {
        let joints: Vec<Vec<usize>> = Part::ALL
            .iter()
            .map(|p| hand.joints(*p).iter().map(|j| j.0).collect())
            .collect();
        let n = model.num_dofs();
        let dims = Part::ALL
            .iter()
            .map(|p| {
                if p.is_finger() {
                    let adj: usize = p.adjacent().iter().map(|a| joints[*a as usize].len()).sum();
                    (joints[*p as usize].len() + adj + 4, Tactile::PER_FINGER + 1)
                } else {
                    (n + 7, 0)
                }
            })
            .collect();
        Ok(GraspObserver {
            tactile: Tactile::new(model, hand)?,
            targets,
            scales,
            tactile_inputs,
            joints,
            dims,
            rest: Point3::origin(),
        })
    }

    /// Observation width of agent `i` (Part::ALL order).
    pub fn obs_dim(&self, i: usize) -> usize {
        self.dims[i].0 + self.dims[i].1
    }

    /// The visual part's width of agent `i` (a finger's fusion actor `visual_dim`).
    pub fn visual_dim(&self, i: usize) -> usize {
        self.dims[i].0
    }

    /// Width of the global state.
    pub fn state_dim(&self) -> usize {
        let n: usize = self.joints.iter().map(Vec::len).sum();
        2 * n + 3 + 3 + 6 + 15 + 20 + 2
    }

    /// Starts an episode: nothing felt, the object's rest position recorded.
    pub fn reset(&mut self, obs: &Observation, seed: u64) {
        self.tactile.reset(seed);
        self.rest = Point3::from(obs.object_pose.translation.vector);
    }

    /// The object's position when the episode started (world, m).
    pub fn rest_position(&self) -> Point3<f32> {
        self.rest
    }

    /// Feeds the last step's contacts to the tactile sensor (call once per control step).
    pub fn update(&mut self, obs: &Observation) -> Result<()> {
        self.tactile.update(obs)
    }

    /// Fingertip `i`'s error to its reference target (world, m).
    pub fn tip_error(&self, obs: &Observation, i: usize) -> Vector3<f32> {
        self.targets.tip(&obs.object_pose, i) - obs.fingertips[i]
    }

    /// The grasp point's error to the reference (world, m).
    pub fn grasp_point_error(&self, obs: &Observation) -> Vector3<f32> {
        self.targets.grasp_point(&obs.object_pose) - obs.grasp_point
    }

    /// Agent `i`'s observation into `out` (length [`GraspObserver::obs_dim`]); `rise` is the
    /// object's rise above rest (m, [`crate::HandEpisode::rise`]).
    pub fn agent_obs(&self, i: usize, obs: &Observation, rise: f32, out: &mut [f32]) {
        let part = Part::ALL[i];
        let s = &self.scales;
        let mut k = 0;
        let mut put = |v: f32| {
            out[k] = v;
            k += 1;
        };
        if part.is_finger() {
            let f = i - 2;
            for &j in &self.joints[i] {
                put(obs.q[j]);
            }
            for a in part.adjacent() {
                for &j in &self.joints[*a as usize] {
                    put(obs.q[j]);
                }
            }
            let e = self.tip_error(obs, f);
            for c in 0..3 {
                put(e[c] * s.distance);
            }
            put(e.norm() * s.distance);
            let on = self.tactile_inputs && self.tactile.active;
            for r in self.tactile.finger(f) {
                put(if on { r * s.force } else { 0.0 });
            }
            put(if on { 1.0 } else { 0.0 });
        } else {
            for &v in &obs.q {
                put(v);
            }
            let e = self.grasp_point_error(obs);
            for c in 0..3 {
                put(e[c] * s.distance);
            }
            let r = self
                .targets
                .palm_rotation_error(&obs.object_pose, &obs.palm_pose);
            for c in 0..3 {
                put(r[c]);
            }
            put(rise * s.distance);
        }
        debug_assert_eq!(k, out.len());
    }

    /// The global state into `out` (length [`GraspObserver::state_dim`]).
    pub fn state(&self, obs: &Observation, rise: f32, out: &mut [f32]) {
        let s = &self.scales;
        let mut k = 0;
        let mut put = |v: f32| {
            out[k] = v;
            k += 1;
        };
        for &v in &obs.q {
            put(v);
        }
        for &v in &obs.qd {
            put(v * s.velocity);
        }
        let d = Point3::from(obs.object_pose.translation.vector) - self.rest;
        for c in 0..3 {
            put(d[c] * s.distance);
        }
        let r = obs.object_pose.rotation.scaled_axis();
        for c in 0..3 {
            put(r[c]);
        }
        let e = self.grasp_point_error(obs);
        for c in 0..3 {
            put(e[c] * s.distance);
        }
        let r = self
            .targets
            .palm_rotation_error(&obs.object_pose, &obs.palm_pose);
        for c in 0..3 {
            put(r[c]);
        }
        for f in 0..5 {
            let e = self.tip_error(obs, f);
            for c in 0..3 {
                put(e[c] * s.distance);
            }
        }
        let on = self.tactile_inputs && self.tactile.active;
        for f in 0..5 {
            for r in self.tactile.finger(f) {
                put(if on { r * s.force } else { 0.0 });
            }
        }
        put(if on { 1.0 } else { 0.0 });
        put(rise * s.distance);
        debug_assert_eq!(k, out.len());
    }
}
