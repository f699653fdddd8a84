//! The control step, what a policy observes, and the lift/hold/drop checks: one implementation
//! used by the training environments ([`crate::ApproachEnv`], [`crate::GraspEnv`]) *and* by the
//! evaluation harness ([`crate::eval`]), so that a policy is judged on exactly what it was
//! trained on (docs/design.md §4).
//!
//! A control step ([`HandEpisode::advance`]) hands the 30 joint commands to the simulator and
//! runs `control_steps` physics steps (default 5 × 2 ms = 10 ms), then reads everything a policy
//! may observe into an [`Observation`]. The checks ([`HandEpisode::rise`],
//! [`HandEpisode::clearance`], [`HandEpisode::touching`], [`HoldTracker`]) are measured at the
//! object's centre of mass and on its surface points, as the harness has always measured them.

use crate::task::hand::HandLayout;
use crate::Result;
use nalgebra::{Isometry3, Point3};
use serde::{Deserialize, Serialize};
use vt_sim::{Body, CommandMode, Contact, LinkId, ObjectId, Simulator};

/// What a grasping policy sees at each control step (everything a visuo-tactile agent could be
/// given; each policy uses what it needs). World frame, metres, radians.
#[derive(Debug, Clone)]
pub struct Observation {
    /// Time since the start of the episode (s).
    pub time: f64,
    /// Joint positions (rad or m), one per DoF.
    pub q: Vec<f32>,
    /// Joint velocities (rad/s or m/s), one per DoF.
    pub qd: Vec<f32>,
    /// The object's pose (world), as vision would estimate it.
    pub object_pose: Isometry3<f32>,
    /// The object's rest height (world z of its frame at reset, m).
    pub object_rest_z: f32,
    /// The palm link's pose (world).
    pub palm_pose: Isometry3<f32>,
    /// The grasp point (4 cm below the palm centre along the palm normal; world, m).
    pub grasp_point: Point3<f32>,
    /// The fingertip sites, thumb first (world, m).
    pub fingertips: [Point3<f32>; 5],
    /// Contacts of the robot during the last physics step.
    pub contacts: Vec<Contact>,
}

impl Observation {
    /// Whether any robot link pressed on the object during the last physics step.
    pub fn touching_object(&self) -> bool {
        self.contacts
            .iter()
            .any(|c| c.other == Body::Object(ObjectId(0)) && c.normal_force > 0.0)
    }
}

/// Why an episode or a trial ended without success. Serialised in snake case (`"dropped"`,
/// `"policy_error"`, ...) in the JSON reports and counted in `metrics.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Failure {
    /// The object never rose to the lift height within the time allowed.
    NotLifted,
    /// The object fell below the hold height during the hold (or the shake).
    Dropped,
    /// No hand–object contact for longer than the allowed gap during the hold.
    LostContact,
    /// The object still leans on the table (its lowest point is not clear of it).
    OnTable,
    /// The policy returned an error (e.g. it cannot reach this placement).
    PolicyError,
    /// The policy produced a command that is not a finite number.
    NonFiniteCommand,
    /// The simulation state became non-finite.
    NonFiniteState,
    /// The simulator refused a step or a command.
    SimError,
}

impl Failure {
    /// The snake-case name (as serialised).
    pub fn name(self) -> &'static str {
        match self {
            Failure::NotLifted => "not_lifted",
            Failure::Dropped => "dropped",
            Failure::LostContact => "lost_contact",
            Failure::OnTable => "on_table",
            Failure::PolicyError => "policy_error",
            Failure::NonFiniteCommand => "non_finite_command",
            Failure::NonFiniteState => "non_finite_state",
            Failure::SimError => "sim_error",
        }
    }
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Where the object's height is measured, and which of its points must clear the table: the
/// object-specific part of the checks (see [`crate::eval_config_for`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ObjectProbe {
    /// The object's centre of mass (object frame, m).
    pub com: Point3<f32>,
    /// Points on the object's surface (object frame, m); empty = the table check is off.
    pub points: Vec<Point3<f32>>,
}

impl ObjectProbe {
    /// From the raw arrays of an [`crate::eval::EvalConfig`].
    pub fn new(com: [f32; 3], points: &[[f32; 3]]) -> Self {
        ObjectProbe {
            com: Point3::from(com),
            points: points.iter().map(|&p| Point3::from(p)).collect(),
        }
    }

    /// World height of the lowest surface point at `pose` (+∞ without points).
    pub fn lowest_z(&self, pose: &Isometry3<f32>) -> f32 {
        self.points
            .iter()
            .map(|p| (pose * p).z)
            .fold(f32::INFINITY, f32::min)
    }
}

/// The control step and the per-step bookkeeping of one episode on any [`Simulator`].
///
/// It owns no simulator (the training envs own theirs, the harness borrows one), only the
/// buffers, so the inner loop allocates nothing.
#[derive(Debug, Clone)]
pub struct HandEpisode {
    /// The last observation.
    pub obs: Observation,
    /// The joint commands applied at the next [`HandEpisode::advance`] (one per DoF).
    pub commands: Vec<f32>,
    /// Their mode.
    pub mode: CommandMode,
    /// Physics steps per control step.
    pub control_steps: usize,
    probe: ObjectProbe,
    com_rest_z: f32,
    lowest_rest_z: f32,
    palm: LinkId,
    grasp_point: LinkId,
    tips: [LinkId; 5],
}

impl HandEpisode {
    /// Buffers for `hand` on a robot with `num_dofs` joints; `control_steps` physics steps per
    /// control step; heights measured with `probe`.
    pub fn new(
        hand: &HandLayout,
        num_dofs: usize,
        control_steps: usize,
        probe: ObjectProbe,
    ) -> Self {
        let tips = std::array::from_fn(|i| hand.fingers[i].tip);
        HandEpisode {
            obs: Observation {
                time: 0.0,
                q: vec![0.0; num_dofs],
                qd: vec![0.0; num_dofs],
                object_pose: Isometry3::identity(),
                object_rest_z: 0.0,
                palm_pose: Isometry3::identity(),
                grasp_point: Point3::origin(),
                fingertips: [Point3::origin(); 5],
                contacts: Vec::with_capacity(64),
            },
            commands: vec![0.0; num_dofs],
            mode: CommandMode::Position,
            control_steps: control_steps.max(1),
            probe,
            com_rest_z: 0.0,
            lowest_rest_z: 0.0,
            palm: hand.palm,
            grasp_point: hand.grasp_point,
            tips,
        }
    }

    /// Resets the world with `seed`, observes it, and records the object's rest heights. The
    /// commands start at the current joint positions (hold still), in `Position` mode.
    pub fn reset<S: Simulator + ?Sized>(&mut self, sim: &mut S, seed: u64) -> Result<()> {
        sim.reset(seed)?;
        self.observe(sim)?;
        self.obs.qd.fill(0.0);
        self.obs.object_rest_z = self.obs.object_pose.translation.z;
        self.com_rest_z = (self.obs.object_pose * self.probe.com).z;
        self.lowest_rest_z = self.probe.lowest_z(&self.obs.object_pose);
        self.commands.copy_from_slice(&self.obs.q);
        self.mode = CommandMode::Position;
        Ok(())
    }

    /// Reads the simulator into [`HandEpisode::obs`]. Errors: the simulator's, if it has no
    /// object, is not the hand this episode was built for (unknown links) or has another number
    /// of joints.
    pub fn observe<S: Simulator + ?Sized>(&mut self, sim: &S) -> Result<()> {
        let o = &mut self.obs;
        sim.joint_positions(&mut o.q)?;
        sim.joint_velocities(&mut o.qd)?;
        o.object_pose = sim.object_pose(ObjectId(0))?;
        o.palm_pose = sim.link_pose(self.palm)?;
        o.grasp_point = Point3::from(sim.link_pose(self.grasp_point)?.translation.vector);
        for (t, id) in o.fingertips.iter_mut().zip(&self.tips) {
            *t = Point3::from(sim.link_pose(*id)?.translation.vector);
        }
        sim.contacts(&mut o.contacts);
        o.time = sim.time();
        Ok(())
    }

    /// One control step: applies [`HandEpisode::commands`] in [`HandEpisode::mode`], runs the
    /// physics steps, observes. A non-finite command is refused before anything moves
    /// ([`Failure::NonFiniteCommand`]); a refusal of the simulator is [`Failure::SimError`];
    /// a state that became non-finite is [`Failure::NonFiniteState`].
    pub fn advance<S: Simulator + ?Sized>(&mut self, sim: &mut S) -> Result<(), Failure> {
        if self.commands.iter().any(|v| !v.is_finite()) {
            return Err(Failure::NonFiniteCommand);
        }
        sim.set_joint_commands(self.mode, &self.commands)
            .map_err(|_| Failure::SimError)?;
        for _ in 0..self.control_steps {
            sim.step();
        }
        self.observe(sim).map_err(|_| Failure::SimError)?;
        if !self.finite() {
            return Err(Failure::NonFiniteState);
        }
        Ok(())
    }

    /// Rise of the object's centre of mass above its rest height (m).
    pub fn rise(&self) -> f64 {
        ((self.obs.object_pose * self.probe.com).z - self.com_rest_z) as f64
    }

    /// Rise of the object's lowest surface point above the lowest at rest (m; +∞ without
    /// points).
    pub fn clearance(&self) -> f64 {
        if self.probe.points.is_empty() {
            return f64::INFINITY;
        }
        (self.probe.lowest_z(&self.obs.object_pose) - self.lowest_rest_z) as f64
    }

    /// Whether the hand pressed on the object during the last physics step.
    pub fn touching(&self) -> bool {
        self.obs.touching_object()
    }

    /// Whether the joint positions and the object's position are finite.
    pub fn finite(&self) -> bool {
        self.obs.q.iter().all(|v| v.is_finite())
            && self.obs.qd.iter().all(|v| v.is_finite())
            && self
                .obs
                .object_pose
                .translation
                .vector
                .iter()
                .all(|v| v.is_finite())
    }

    /// The probe the heights are measured with.
    pub fn probe(&self) -> &ObjectProbe {
        &self.probe
    }
}

/// The hold criteria (paper: lifted ≥ 10 cm, then held ≥ 5 s without dropping), as limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoldLimits {
    /// The object's centre of mass must stay this far above rest (m).
    pub min_rise_m: f64,
    /// Its lowest surface point must stay this far above where it rested (m).
    pub off_table_m: f64,
    /// Longest gap without hand–object contact (s).
    pub contact_gap_s: f64,
}

/// Tracks a hold step by step: the object high enough, clear of the table, touched by the hand
/// at least every `contact_gap_s`. Used by the harness's hold and shake and by the grasp
/// environment's stable-grasp termination.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoldTracker {
    limits: HoldLimits,
    start: f64,
    last_touch: f64,
}

impl HoldTracker {
    /// Starts a hold at the episode's current time.
    pub fn start(limits: HoldLimits, ep: &HandEpisode) -> Self {
        HoldTracker {
            limits,
            start: ep.obs.time,
            last_touch: ep.obs.time,
        }
    }

    /// Seconds held so far.
    pub fn held_s(&self, ep: &HandEpisode) -> f64 {
        ep.obs.time - self.start
    }

    /// Checks the step just taken: `Err` with the reason if the hold is lost.
    pub fn check(&mut self, ep: &HandEpisode) -> Result<(), Failure> {
        if ep.touching() {
            self.last_touch = ep.obs.time;
        }
        if ep.rise() < self.limits.min_rise_m {
            return Err(Failure::Dropped);
        }
        if ep.clearance() < self.limits.off_table_m {
            return Err(Failure::OnTable);
        }
        if ep.obs.time - self.last_touch > self.limits.contact_gap_s {
            return Err(Failure::LostContact);
        }
        Ok(())
    }
}
