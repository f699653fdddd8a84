//! The paper's evaluation (Section "Evaluation Metrics"), generic over the grasping policy and
//! the simulator backend:
//! - **success rate**: the object is lifted ≥ 10 cm above its rest height, then held ≥ 5 s
//!   without dropping (it stays ≥ 8 cm above rest and touches the hand); trial k is seeded k;
//! - **shake test**: after a successful hold, a square-wave force on the arm along x, y or z
//!   (each from a fresh successful grasp); the maximum displacement of the object in the palm
//!   frame, or `Fall`; for the water bottle, the number of half-periods survived;
//! - reports as JSON and as Markdown tables in the layout of the paper's Tables 1 and 2.

pub use crate::task::control::{Failure, Observation};
use crate::task::control::{HandEpisode, HoldLimits, HoldTracker, ObjectProbe};
use crate::task::hand::HandLayout;
use crate::Result;
use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};
use vt_sim::{CommandMode, Simulator};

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

/// Evaluation protocol parameters (defaults: docs/design.md §5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EvalConfig {
    /// Physics steps per control step (default: 5, i.e. 10 ms at dt = 2 ms; docs/design.md §4).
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

/// Shake-test parameters (defaults: docs/design.md §5).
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
    /// Objects whose column counts the half-periods survived, shaken past `duration_s` until
    /// they drop or `count_cap` (docs/design.md §5: within 3 s the bottle's count saturates at 12
    /// and no longer tells methods apart) (default: `water_bottle`). Their displacement is
    /// still measured over `duration_s`.
    pub counted: Vec<String>,
    /// Most half-periods counted (default: 60).
    pub count_cap: usize,
    /// Whether this test counts (set per object by [`ShakeConfig::for_object`]).
    #[serde(skip)]
    pub counting: bool,
}

impl ShakeConfig {
    /// The test for the object named `name`: counting if it is one of `counted`.
    pub fn for_object(&self, name: &str) -> ShakeConfig {
        ShakeConfig {
            counting: self.counted.iter().any(|c| c == name),
            ..self.clone()
        }
    }
}

impl Default for ShakeConfig {
    fn default() -> Self {
        Self {
            force_n: 10.0,
            frequency_hz: 2.0,
            duration_s: 3.0,
            link: "forearm".into(),
            counted: vec!["water_bottle".into()],
            count_cap: 60,
            counting: false,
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
    pub failure: Option<Failure>,
    /// The failure in words (e.g. "lifted only 0.031 m", the policy's error message).
    pub detail: Option<String>,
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
    /// For a learned policy: the fraction of the same placements on which its approach phase
    /// alone succeeds (T_t > 30; docs/design.md §4), `None` for the scripted executor.
    pub approach_success_rate: Option<f64>,
}

impl EvalConfig {
    /// The hold limits of this protocol.
    pub fn hold_limits(&self) -> HoldLimits {
        HoldLimits {
            min_rise_m: self.hold_min_height_m,
            off_table_m: self.off_table_m,
            contact_gap_s: self.contact_gap_s,
        }
    }

    /// The object probe (centre of mass and surface points) of this protocol.
    pub fn probe(&self) -> ObjectProbe {
        ObjectProbe::new(self.object_com, &self.object_points)
    }
}

/// How a trial ended early: the reason and its words.
type Fail = (Failure, String);

fn fault(f: Failure) -> Fail {
    (f, f.name().replace('_', " "))
}

/// Runs one trial and, if `shake` is given and the trial succeeds, shakes the grasp afterwards.
///
/// Faults are data: an error of the policy, a non-finite command or state, or a refused
/// simulator step fail *this trial* with a typed [`Failure`]; only a world that cannot be reset
/// or a shake link the model lacks is an `Err`.
pub fn run_trial<S: Simulator + ?Sized, P: GraspPolicy + ?Sized>(
    sim: &mut S,
    hand: &HandLayout,
    policy: &mut P,
    cfg: &EvalConfig,
    seed: u64,
    shake: Option<(&ShakeConfig, usize)>,
) -> Result<(TrialResult, Option<ShakeResult>)> {
    let shake_link = match shake {
        Some((sc, _)) => Some(sim.model().link_id(&sc.link)?),
        None => None,
    };
    let n = sim.model().num_dofs();
    let mut ep = HandEpisode::new(hand, n, cfg.control_steps, cfg.probe());
    ep.reset(sim, seed)?;
    let mut max_rise: f64 = 0.0;
    let mut held = 0.0;
    let outcome = trial_body(
        sim,
        hand,
        &mut ep,
        policy,
        cfg,
        seed,
        &mut max_rise,
        &mut held,
    );
    let handed_over = match outcome {
        Ok(h) => h,
        Err((why, detail)) => {
            return Ok((
                TrialResult {
                    seed,
                    success: false,
                    max_rise_m: max_rise,
                    held_s: held,
                    failure: Some(why),
                    detail: Some(detail),
                },
                None,
            ))
        }
    };
    let trial = TrialResult {
        seed,
        success: true,
        max_rise_m: max_rise,
        held_s: held,
        failure: None,
        detail: None,
    };
    let (Some((shake_cfg, axis)), Some(link)) = (shake, shake_link) else {
        return Ok((trial, None));
    };
    let s = shake_grasp(
        sim,
        &mut ep,
        policy,
        cfg,
        shake_cfg,
        axis,
        link,
        handed_over,
    );
    sim.clear_external_forces();
    Ok((trial, Some(ShakeResult { seed, ..s })))
}

/// Policy step with faults as data: writes the commands and returns the mode to apply
/// (`None` after a handover request).
fn policy_step<P: GraspPolicy + ?Sized>(
    policy: &mut P,
    ep: &mut HandEpisode,
) -> Result<Option<CommandMode>, Fail> {
    match policy.act(&ep.obs, &mut ep.commands) {
        Ok(Step::Continue(mode)) => Ok(Some(mode)),
        Ok(Step::Handover) => Ok(None),
        Err(e) => Err((Failure::PolicyError, format!("policy: {e}"))),
    }
}

/// Grasp, lift and hold; returns whether the policy handed over.
#[allow(clippy::too_many_arguments)]
fn trial_body<S: Simulator + ?Sized, P: GraspPolicy + ?Sized>(
    sim: &mut S,
    hand: &HandLayout,
    ep: &mut HandEpisode,
    policy: &mut P,
    cfg: &EvalConfig,
    seed: u64,
    max_rise: &mut f64,
    held: &mut f64,
) -> Result<bool, Fail> {
    let dt_ctrl = sim.dt() as f64 * cfg.control_steps as f64;
    // A policy that cannot act (e.g. cannot reach this placement) fails the trial, not the run.
    policy
        .reset(&ep.obs, seed)
        .map_err(|e| (Failure::PolicyError, format!("policy: {e}")))?;
    // 1. The policy grasps (and possibly lifts).
    let mut handed_over = false;
    let mut lifted = false;
    while ep.obs.time < cfg.policy_timeout_s {
        match policy_step(policy, ep)? {
            Some(mode) => ep.mode = mode,
            None => {
                handed_over = true;
                break;
            }
        }
        ep.advance(sim).map_err(fault)?;
        *max_rise = max_rise.max(ep.rise());
        if ep.rise() >= cfg.lift_height_m {
            lifted = true;
            break;
        }
    }
    // 2. After a handover, the harness lifts along the arm's vertical slide.
    if handed_over {
        let lift = hand.lift.0;
        let start = ep.commands[lift];
        let n = (cfg.harness_lift_s / dt_ctrl).ceil() as usize;
        for k in 1..=n {
            ep.commands[lift] = start + (cfg.lift_height_m as f32 + 0.01) * k as f32 / n as f32;
            ep.advance(sim).map_err(fault)?;
            *max_rise = max_rise.max(ep.rise());
            if ep.rise() >= cfg.lift_height_m {
                lifted = true;
            }
        }
    }
    if !lifted {
        return Err((
            Failure::NotLifted,
            format!("lifted only {:.3} m", *max_rise),
        ));
    }
    // 3. Hold: the policy keeps acting unless it handed over (then the commands stay).
    let mut hold = HoldTracker::start(cfg.hold_limits(), ep);
    while hold.held_s(ep) < cfg.hold_s {
        if !handed_over {
            if let Some(mode) = policy_step(policy, ep)? {
                ep.mode = mode;
            }
        }
        let r = ep.advance(sim).map_err(fault);
        *held = hold.held_s(ep);
        r?;
        *max_rise = max_rise.max(ep.rise());
        if let Err(f) = hold.check(ep) {
            let what = match f {
                Failure::Dropped => "dropped",
                Failure::OnTable => "still on the table (one end)",
                _ => "lost contact",
            };
            return Err((f, format!("{what} after {:.2} s of hold", *held)));
        }
    }
    *held = hold.held_s(ep);
    Ok(handed_over)
}

/// The shake test on a held grasp (seed filled in by the caller).
#[allow(clippy::too_many_arguments)]
fn shake_grasp<S: Simulator + ?Sized, P: GraspPolicy + ?Sized>(
    sim: &mut S,
    ep: &mut HandEpisode,
    policy: &mut P,
    cfg: &EvalConfig,
    shake_cfg: &ShakeConfig,
    axis: usize,
    link: vt_sim::LinkId,
    handed_over: bool,
) -> ShakeResult {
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
    let mut hold = HoldTracker::start(
        HoldLimits {
            off_table_m: f64::NEG_INFINITY,
            ..cfg.hold_limits()
        },
        ep,
    );
    let mut current_half = usize::MAX;
    // Counting objects are shaken until they drop or the cap; the displacement and `fell`
    // columns stay those of the first `duration_s`.
    let duration = if shake_cfg.counting {
        shake_cfg.duration_s.max(shake_cfg.count_cap as f64 * half)
    } else {
        shake_cfg.duration_s
    };
    let mut fell_late = false;
    while ep.obs.time - t0 < duration {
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
            sim.clear_external_forces();
            let at = match sim.link_pose(link) {
                Ok(pose) => Point3::from(pose.translation.vector),
                Err(_) => {
                    fell = true;
                    break;
                }
            };
            if sim.apply_link_force(link, f, at).is_err() {
                fell = true;
                break;
            }
        }
        if !handed_over {
            match policy_step(policy, ep) {
                Ok(Some(mode)) => ep.mode = mode,
                Ok(None) => {}
                Err(_) => {
                    fell = true;
                    break;
                }
            }
        }
        if ep.advance(sim).is_err() {
            fell = true;
            break;
        }
        let rel = Point3::from(
            (ep.obs.palm_pose.inverse() * ep.obs.object_pose)
                .translation
                .vector,
        );
        let within = ep.obs.time - t0 < shake_cfg.duration_s;
        if within {
            max_disp = max_disp.max((rel - rel0).norm() as f64);
        }
        if hold.check(ep).is_err() {
            if within {
                fell = true;
            } else {
                fell_late = true;
            }
            break;
        }
    }
    if !fell && !fell_late {
        half_periods = (duration / half).round() as usize;
    }
    ShakeResult {
        axis,
        seed: 0,
        max_displacement_m: max_disp,
        fell,
        half_periods_survived: half_periods,
    }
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
        approach_success_rate: None,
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

/// An object's name as the paper's tables print it ("Duck", "Water bottle").
pub(crate) fn pretty(name: &str) -> String {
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
