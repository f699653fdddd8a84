//! The paper's evaluation (Section "Evaluation Metrics"), generic over the grasping policy and
//! the simulator backend:
//! - **success rate**: the object is lifted ≥ 10 cm above its rest height, then held ≥ 5 s
//!   without dropping (it stays ≥ 8 cm above rest and touches the hand); trial k is seeded k;
//! - **shake test**: after a successful hold, a square-wave force on the arm along x, y or z
//!   (each from a fresh successful grasp); the maximum displacement of the object in the palm
//!   frame, or `Fall`; for the water bottle, the number of half-periods survived;
//! - reports as JSON and as Markdown tables in the layout of the paper's Tables 1 and 2.

use crate::hand::{HandLayout, Part};
use crate::Result;
use nalgebra::{Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};
use vt_sim::{Body, CommandMode, Contact, ObjectId, Simulator};

/// What a grasping policy sees at each control step (everything a visuo-tactile agent could be
/// given; each policy uses what it needs).
#[derive(Debug, Clone)]
pub struct Observation {
    /// Time since the start of the episode (s).
    pub time: f64,
    /// Joint positions (rad or m), one per DoF.
    pub q: Vec<f32>,
    /// Joint velocities.
    pub qd: Vec<f32>,
    /// The object's pose (world), as vision would estimate it.
    pub object_pose: Isometry3<f32>,
    /// The object's rest height (world z of its frame at reset, m).
    pub object_rest_z: f32,
    /// The palm link's pose (world).
    pub palm_pose: Isometry3<f32>,
    /// Contacts of the robot during the last step.
    pub contacts: Vec<Contact>,
}

/// What a policy asks for after writing its joint commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Step {
    /// Apply the commands in this mode and keep going.
    Continue(CommandMode),
    /// The grasp is done: the harness lifts the object (keeping the last commands) and holds.
    Handover,
}

/// A grasping policy: observation in, joint commands out (one per DoF). Learned policies and the
/// scripted executor implement it; the harness drives either.
pub trait GraspPolicy {
    /// A short name for reports.
    fn name(&self) -> &str;
    /// Starts an episode (the world has just been reset with `seed`).
    fn reset(&mut self, obs: &Observation, seed: u64) -> Result<()>;
    /// Writes the joint commands for the next control period into `commands`.
    fn act(&mut self, obs: &Observation, commands: &mut [f32]) -> Result<Step>;
}

/// Evaluation protocol parameters (defaults: DESIGN.md §5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EvalConfig {
    /// Physics steps per control step (default: 5, i.e. 10 ms at dt = 2 ms; DESIGN.md §4).
    pub control_steps: usize,
    /// Longest time the policy may take to lift the object (s) (default: 8).
    pub policy_timeout_s: f64,
    /// Height the object must rise above its rest height (m) (default: 0.10; paper).
    pub lift_height_m: f64,
    /// Duration of the harness's lift after a handover (s) (default: 1.0).
    pub harness_lift_s: f64,
    /// Hold duration (s) (default: 5; paper).
    pub hold_s: f64,
    /// During the hold the object must stay at least this far above rest (m) (default: 0.08).
    pub hold_min_height_m: f64,
    /// Longest gap without any hand–object contact during the hold (s) (default: 0.1).
    pub contact_gap_s: f64,
    /// Trials per object; trial k is seeded with `first_seed + k` (default: 50 trials, seed 0).
    pub trials: usize,
    /// Seed of the first trial (default: 0).
    pub first_seed: u64,
    /// The point of the object (object frame, m) whose height is the object's height: its
    /// centre of mass (the runners set it from the object's spec; default: the frame origin).
    /// An object lifted by one end and hanging from it has not been lifted by the distance its
    /// frame origin rose.
    pub object_com: [f32; 3],
    /// Points of the object's surface (object frame, m; the runners set them from the
    /// object's spec; default: none, not checked): during the hold the lowest of them must stay
    /// `off_table_m` above where the lowest was at rest, so that an object levered up at one
    /// end and still leaning on the table is not counted as held.
    pub object_points: Vec<[f32; 3]>,
    /// See `object_points` (m) (default: 0.02).
    pub off_table_m: f64,
}

impl Default for EvalConfig {
    fn default() -> Self {
        Self {
            control_steps: 5,
            policy_timeout_s: 8.0,
            lift_height_m: 0.10,
            harness_lift_s: 1.0,
            hold_s: 5.0,
            hold_min_height_m: 0.08,
            contact_gap_s: 0.1,
            trials: 50,
            first_seed: 0,
            object_com: [0.0; 3],
            object_points: Vec::new(),
            off_table_m: 0.02,
        }
    }
}

/// Shake-test parameters (defaults: DESIGN.md §5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ShakeConfig {
    /// Amplitude of the square-wave force on the arm (N) (default: 10).
    pub force_n: f64,
    /// Frequency (Hz) (default: 2).
    pub frequency_hz: f64,
    /// Duration (s) (default: 3).
    pub duration_s: f64,
    /// The link pushed (default: `forearm`, the arm's last link before the wrist).
    pub link: String,
}

impl Default for ShakeConfig {
    fn default() -> Self {
        Self {
            force_n: 10.0,
            frequency_hz: 2.0,
            duration_s: 3.0,
            link: "forearm".into(),
        }
    }
}

/// Outcome of one trial.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrialResult {
    /// The seed.
    pub seed: u64,
    /// Lifted ≥ `lift_height_m` and held for `hold_s`.
    pub success: bool,
    /// Highest rise of the object above rest (m).
    pub max_rise_m: f64,
    /// How long it was held after reaching the lift height (s).
    pub held_s: f64,
    /// Why it failed, if it did.
    pub failure: Option<String>,
}

/// Outcome of one shake along one axis.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShakeResult {
    /// Axis: 0 = x, 1 = y, 2 = z (world).
    pub axis: usize,
    /// Seed of the grasp shaken.
    pub seed: u64,
    /// Maximum displacement of the object in the palm frame during the shake (m).
    pub max_displacement_m: f64,
    /// Whether the object fell.
    pub fell: bool,
    /// Half-periods of the square wave completed while the object was still held.
    pub half_periods_survived: usize,
}

/// Per-object summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObjectReport {
    /// Fraction of successful trials.
    pub success_rate: f64,
    /// Trials run.
    pub trials: usize,
    /// Successful trials.
    pub successes: usize,
    /// Wall time of the evaluation of this object (s).
    pub wall_s: f64,
    /// Every trial.
    pub results: Vec<TrialResult>,
    /// Shake results (x, y, z) if the shake test ran.
    pub shake: Vec<ShakeResult>,
}

/// Internal: the per-step bookkeeping of a running episode.
struct Episode<'a, S: Simulator> {
    sim: &'a mut S,
    hand: &'a HandLayout,
    obs: Observation,
    commands: Vec<f32>,
    mode: CommandMode,
    /// The object's centre of mass (object frame) and its height at rest (world z).
    com: nalgebra::Point3<f32>,
    com_rest_z: f32,
    /// The object's surface points (object frame) and the lowest one's height at rest.
    points: Vec<nalgebra::Point3<f32>>,
    lowest_rest_z: f32,
}

impl<'a, S: Simulator> Episode<'a, S> {
    fn new(sim: &'a mut S, hand: &'a HandLayout, seed: u64, cfg: &EvalConfig) -> Result<Self> {
        sim.reset(seed)?;
        let n = sim.model().num_dofs();
        let mut q = vec![0.0; n];
        sim.joint_positions(&mut q);
        let object_pose = sim.object_pose(ObjectId(0));
        let obs = Observation {
            time: 0.0,
            qd: vec![0.0; n],
            object_rest_z: object_pose.translation.z,
            object_pose,
            palm_pose: sim.link_pose(hand.palm),
            contacts: Vec::with_capacity(64),
            q: q.clone(),
        };
        let com = nalgebra::Point3::from(cfg.object_com);
        let points: Vec<nalgebra::Point3<f32>> = cfg
            .object_points
            .iter()
            .map(|&p| nalgebra::Point3::from(p))
            .collect();
        let lowest_rest_z = lowest(&object_pose, &points);
        Ok(Episode {
            com_rest_z: (object_pose * com).z,
            com,
            points,
            lowest_rest_z,
            sim,
            hand,
            obs,
            commands: q,
            mode: CommandMode::Position,
        })
    }

    fn observe(&mut self) {
        self.sim.joint_positions(&mut self.obs.q);
        self.sim.joint_velocities(&mut self.obs.qd);
        self.obs.object_pose = self.sim.object_pose(ObjectId(0));
        self.obs.palm_pose = self.sim.link_pose(self.hand.palm);
        self.sim.contacts(&mut self.obs.contacts);
        self.obs.time = self.sim.time();
    }

    fn advance(&mut self, steps: usize) -> Result<()> {
        self.sim.set_joint_commands(self.mode, &self.commands)?;
        for _ in 0..steps {
            self.sim.step();
        }
        self.observe();
        Ok(())
    }

    /// Rise of the object's lowest surface point above the lowest at rest (m; +∞ without
    /// points).
    fn clearance(&self) -> f64 {
        if self.points.is_empty() {
            return f64::INFINITY;
        }
        (lowest(&self.obs.object_pose, &self.points) - self.lowest_rest_z) as f64
    }

    /// Rise of the object's centre of mass above its rest height (m).
    fn rise(&self) -> f64 {
        ((self.obs.object_pose * self.com).z - self.com_rest_z) as f64
    }

    fn touching(&self) -> bool {
        self.obs
            .contacts
            .iter()
            .any(|c| c.other == Body::Object(ObjectId(0)) && c.normal_force > 0.0)
    }

    fn finite(&self) -> bool {
        self.obs.q.iter().all(|v| v.is_finite())
            && self
                .obs
                .object_pose
                .translation
                .vector
                .iter()
                .all(|v| v.is_finite())
    }
}

/// World height of the lowest of `points` (object frame) at `pose` (+∞ if none).
fn lowest(pose: &Isometry3<f32>, points: &[nalgebra::Point3<f32>]) -> f32 {
    points
        .iter()
        .map(|p| (pose * p).z)
        .fold(f32::INFINITY, f32::min)
}

/// Runs one trial and, if `shake` is given and the trial succeeds, shakes the grasp afterwards.
pub fn run_trial<S: Simulator, P: GraspPolicy + ?Sized>(
    sim: &mut S,
    hand: &HandLayout,
    policy: &mut P,
    cfg: &EvalConfig,
    seed: u64,
    shake: Option<(&ShakeConfig, usize)>,
) -> Result<(TrialResult, Option<ShakeResult>)> {
    let mut ep = Episode::new(sim, hand, seed, cfg)?;
    let dt_ctrl = ep.sim.dt() as f64 * cfg.control_steps as f64;
    let mut max_rise: f64 = 0.0;
    let fail = |why: String, max_rise: f64, held: f64| {
        Ok((
            TrialResult {
                seed,
                success: false,
                max_rise_m: max_rise,
                held_s: held,
                failure: Some(why),
            },
            None,
        ))
    };
    // A policy that cannot act (e.g. cannot reach this placement) fails the trial, not the run.
    if let Err(e) = policy.reset(&ep.obs, seed) {
        return fail(format!("policy: {e}"), 0.0, 0.0);
    }
    // 1. The policy grasps (and possibly lifts).
    let mut handed_over = false;
    let mut lifted = false;
    while ep.obs.time < cfg.policy_timeout_s {
        let step = match policy.act(&ep.obs, &mut ep.commands) {
            Ok(s) => s,
            Err(e) => return fail(format!("policy: {e}"), max_rise, 0.0),
        };
        match step {
            Step::Continue(mode) => ep.mode = mode,
            Step::Handover => {
                handed_over = true;
                break;
            }
        }
        ep.advance(cfg.control_steps)?;
        if !ep.finite() {
            return fail("state became NaN".into(), max_rise, 0.0);
        }
        max_rise = max_rise.max(ep.rise());
        if ep.rise() >= cfg.lift_height_m {
            lifted = true;
            break;
        }
    }
    // 2. After a handover, the harness lifts along the arm's vertical slide.
    if handed_over {
        let arty = hand.joints(Part::Arm)[1];
        let start = ep.commands[arty.0];
        let n = (cfg.harness_lift_s / dt_ctrl).ceil() as usize;
        for k in 1..=n {
            ep.commands[arty.0] = start + (cfg.lift_height_m as f32 + 0.01) * k as f32 / n as f32;
            ep.advance(cfg.control_steps)?;
            max_rise = max_rise.max(ep.rise());
            if ep.rise() >= cfg.lift_height_m {
                lifted = true;
            }
        }
    }
    if !lifted {
        return fail(format!("lifted only {:.3} m", max_rise), max_rise, 0.0);
    }
    // 3. Hold: the policy keeps acting unless it handed over (then the commands stay).
    let hold_start = ep.obs.time;
    let mut last_touch = ep.obs.time;
    while ep.obs.time - hold_start < cfg.hold_s {
        if !handed_over {
            if let Step::Continue(mode) = policy.act(&ep.obs, &mut ep.commands)? {
                ep.mode = mode;
            }
        }
        ep.advance(cfg.control_steps)?;
        max_rise = max_rise.max(ep.rise());
        if ep.touching() {
            last_touch = ep.obs.time;
        }
        let held = ep.obs.time - hold_start;
        if !ep.finite() {
            return fail("state became NaN".into(), max_rise, held);
        }
        if ep.rise() < cfg.hold_min_height_m {
            return fail(format!("dropped after {held:.2} s of hold"), max_rise, held);
        }
        if ep.clearance() < cfg.off_table_m {
            return fail(
                format!("still on the table (one end) after {held:.2} s of hold"),
                max_rise,
                held,
            );
        }
        if ep.obs.time - last_touch > cfg.contact_gap_s {
            return fail(
                format!("lost contact after {held:.2} s of hold"),
                max_rise,
                held,
            );
        }
    }
    let trial = TrialResult {
        seed,
        success: true,
        max_rise_m: max_rise,
        held_s: ep.obs.time - hold_start,
        failure: None,
    };
    let Some((shake_cfg, axis)) = shake else {
        return Ok((trial, None));
    };
    // 4. Shake.
    let link = ep.sim.model().link_id(&shake_cfg.link)?;
    let rel0: Point3<f32> = Point3::from(
        (ep.obs.palm_pose.inverse() * ep.obs.object_pose)
            .translation
            .vector,
    );
    let half = 0.5 / shake_cfg.frequency_hz;
    let mut max_disp: f64 = 0.0;
    let mut half_periods = 0usize;
    let mut fell = false;
    let t0 = ep.obs.time;
    let mut last_touch = ep.obs.time;
    let mut current_half = usize::MAX;
    while ep.obs.time - t0 < shake_cfg.duration_s {
        let t = ep.obs.time - t0;
        let k = (t / half) as usize;
        if k != current_half {
            if current_half != usize::MAX {
                half_periods = k;
            }
            current_half = k;
            let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
            let mut f = Vector3::zeros();
            f[axis] = (sign * shake_cfg.force_n) as f32;
            ep.sim.clear_external_forces();
            let at = Point3::from(ep.sim.link_pose(link).translation.vector);
            ep.sim.apply_link_force(link, f, at)?;
        }
        if !handed_over {
            if let Step::Continue(mode) = policy.act(&ep.obs, &mut ep.commands)? {
                ep.mode = mode;
            }
        }
        ep.advance(cfg.control_steps)?;
        if ep.touching() {
            last_touch = ep.obs.time;
        }
        let rel = Point3::from(
            (ep.obs.palm_pose.inverse() * ep.obs.object_pose)
                .translation
                .vector,
        );
        max_disp = max_disp.max((rel - rel0).norm() as f64);
        if !ep.finite()
            || ep.rise() < cfg.hold_min_height_m
            || ep.obs.time - last_touch > cfg.contact_gap_s
        {
            fell = true;
            break;
        }
    }
    if !fell {
        half_periods = (shake_cfg.duration_s / half).round() as usize;
    }
    ep.sim.clear_external_forces();
    Ok((
        trial,
        Some(ShakeResult {
            axis,
            seed,
            max_displacement_m: max_disp,
            fell,
            half_periods_survived: half_periods,
        }),
    ))
}

/// Runs `cfg.trials` trials (trial k seeded `first_seed + k`), then, if `shake` is given, the
/// shake test along x, y and z, each from a fresh successful grasp (the first successful seeds).
pub fn evaluate_object<S: Simulator, P: GraspPolicy + ?Sized>(
    sim: &mut S,
    hand: &HandLayout,
    policy: &mut P,
    cfg: &EvalConfig,
    shake: Option<&ShakeConfig>,
    mut progress: impl FnMut(usize),
) -> Result<ObjectReport> {
    let t0 = std::time::Instant::now();
    let mut results = Vec::with_capacity(cfg.trials);
    for k in 0..cfg.trials {
        let (r, _) = run_trial(sim, hand, policy, cfg, cfg.first_seed + k as u64, None)?;
        results.push(r);
        progress(k + 1);
    }
    let successes = results.iter().filter(|r| r.success).count();
    let mut shakes = Vec::new();
    if let Some(sc) = shake {
        let good: Vec<u64> = results
            .iter()
            .filter(|r| r.success)
            .map(|r| r.seed)
            .collect();
        for axis in 0..3 {
            // A fresh successful grasp per axis; if fewer successes than axes, reuse seeds.
            let Some(&seed) = good.get(axis).or(good.first()) else {
                break;
            };
            let (_, s) = run_trial(sim, hand, policy, cfg, seed, Some((sc, axis)))?;
            if let Some(s) = s {
                shakes.push(s);
            }
        }
    }
    Ok(ObjectReport {
        success_rate: if cfg.trials == 0 {
            0.0
        } else {
            successes as f64 / cfg.trials as f64
        },
        trials: cfg.trials,
        successes,
        wall_s: t0.elapsed().as_secs_f64(),
        results,
        shake: shakes,
    })
}

/// Markdown tables in the layout of the paper's Table 1 (average success) and Table 2 (shake
/// displacements, cm, or `Fall`; the water bottle column counts shakes survived), for one
/// method and the objects in `reports` (paper order where known).
pub fn markdown_tables(method: &str, reports: &[(String, ObjectReport)]) -> (String, String) {
    let avg = if reports.is_empty() {
        0.0
    } else {
        reports.iter().map(|(_, r)| r.success_rate).sum::<f64>() / reports.len() as f64
    };
    let t1 = format!(
        "| Method | {method} |\n|---|---|\n| Success | {:.0}% |\n",
        avg * 100.0
    );
    let mut t2 = String::from("| Method | Displacement ↓ |");
    for (name, _) in reports {
        let arrow = if name == "water_bottle" { "↑" } else { "↓" };
        t2 += &format!(" {} {arrow} |", pretty(name));
    }
    t2 += "\n|---|---|";
    for _ in reports {
        t2 += "---|";
    }
    t2 += "\n";
    for (axis, label) in ["x", "y", "z"].iter().enumerate() {
        t2 += &format!("| {} | {label} (cm) |", if axis == 0 { method } else { "" });
        for (name, r) in reports {
            let cell = match r.shake.iter().find(|s| s.axis == axis) {
                None => "–".to_string(),
                Some(s) if name == "water_bottle" => {
                    format!("{} Times", s.half_periods_survived)
                }
                Some(s) if s.fell => "Fall".to_string(),
                Some(s) => format!("{:.3}", s.max_displacement_m * 100.0),
            };
            t2 += &format!(" {cell} |");
        }
        t2 += "\n";
    }
    (t1, t2)
}

fn pretty(name: &str) -> String {
    match name {
        "light_bulb" => "Light".into(),
        "rubber_duck" => "Duck".into(),
        "water_bottle" => "Water bottle".into(),
        other => {
            let mut c = other.chars();
            c.next()
                .map(|f| f.to_uppercase().collect::<String>() + c.as_str())
                .unwrap_or_default()
        }
    }
}
