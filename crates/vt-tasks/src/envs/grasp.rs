//! The grasp phase (paper, "The Grasping Phase"; docs/design.md §4) as a 7-agent
//! [`vt_marl::ParallelEnv`]: arm (6 joints), wrist (2), thumb (5), index, middle, ring (4 each),
//! little (5). It starts where the trained approach policy ends (its reset runs the approach
//! driver from the scene's initial pose on the episode's placement), and includes the lift:
//! the learned policy descends, closes, lifts and holds; nothing scripted takes over.
//!
//! * observations and global state: [`GraspObserver`];
//! * actions: per agent, its joints' values in [−1, 1] through [`GraspConfig`]'s
//!   [`ActionMap`]s;
//! * rewards (Eq. 5–7): finger `f(d_i) = β_f·(1 − min(d_i, d0)/d0)²`, a quadratic in the
//!   fingertip's distance to its reference target, largest (β_f) on it; arm and wrist
//!   `−α3·d6 + R_l` with `d6` the grasp point's distance to the reference (plus a rotation term)
//!   and `R_l = −α5·h² + α6·h + α7`, `h` the object's rise (m), peaking at `α6/(2α5)`;
//! * `terminated` on a stable grasp (the object's centre of mass ≥ the lift height above rest,
//!   clear of the table, touched by the hand, for `stable_steps` control steps in a row), with
//!   the terminal reward counted to the limit ([`GraspConfig::terminal_value`]); also when the
//!   object is knocked away (the same rule: a penalty) or the state is not finite;
//!   `truncated` at the step limit.

use crate::envs::approach::{check_obs, env_err, Actor, ApproachConfig, ApproachDriver};
use crate::grasp::ReferenceGrasp;
use crate::task::action::{ActionMap, Commander};
use crate::task::control::{Failure, HandEpisode, ObjectProbe};
use crate::task::hand::{HandLayout, Part};
use crate::task::observe::{GraspObserver, GraspTargets, ObsScales};
use crate::{Result, TaskError};
use serde::{Deserialize, Serialize};
use vt_marl::{AgentSpec, BoxSpace, MarlError, ParallelEnv, ParallelEnvSpec, ParallelStep};
use vt_sim::{RobotModel, Simulator};

/// Every setting of the grasp phase (defaults in brackets, with their reasons).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GraspConfig {
    /// Step limit (control steps) [300 = 3 s; the scripted executor descends, closes, lifts
    /// in 3.3 s from the pre-grasp, most of it waiting].
    pub max_steps: usize,
    /// Physics steps per control step [5; docs/design.md §4].
    pub control_steps: usize,
    /// The object counts as lifted when its centre of mass is this far above rest (m) [0.10;
    /// the evaluation's lift height].
    pub lift_height_m: f64,
    /// Control steps the lift must be held (clear of the table, in contact) before the grasp
    /// is stable and the episode terminates [30 = 0.3 s].
    pub stable_steps: usize,
    /// Lowest clearance of the object's surface above where it rested, for a stable grasp (m)
    /// [0.02; the evaluation's].
    pub off_table_m: f64,
    /// β_f: a finger's reward on its target [1].
    pub finger_beta: f64,
    /// d0: distance at which a finger's reward reaches 0 (m) [0.04: with 0.1 a finger curled
    /// in the air 5 cm above the ball was nearer its target than an extended one, so the
    /// fingers learnt to close at the pre-grasp and the thumb swept the ball off the table;
    /// within 4 cm only a finger at its grasp is paid].
    pub finger_d0_m: f64,
    /// α3: weight of the grasp point's distance to the reference (1/m) [10].
    pub alpha3: f64,
    /// Metres of `d6` per radian of the palm's rotation error [0.05].
    pub rotation_weight_m_per_rad: f64,
    /// α5 of `R_l` (1/m²) [50].
    pub alpha5: f64,
    /// α6 of `R_l` (1/m) [12: with α5 = 50 the peak is at h = 0.12 m, the 10 cm lift plus
    /// margin].
    pub alpha6: f64,
    /// α7 of `R_l` [0.1].
    pub alpha7: f64,
    /// Share of the lift term a finger is paid besides Eq. 5: each finger's reward gains
    /// `finger_lift_share · (R_l(h) − R_l(0))`, zero at rest [1; 0 is the paper's Eq. 5, fingers
    /// paid for their targets only]. A departure from the paper, made the default on 2026-12-21
    /// from these measurements: with Eq. 5 alone a finger at its target is paid the same whether
    /// it squeezes or not, so nothing asks the fingers for the grip a lift needs; on the watch
    /// and the hammer the arm then learnt not to lift (held-aside success 0 from 20 k steps, the
    /// team return rising as success fell) although the prior's squeeze-and-lift episodes
    /// succeed. With 1 (VT-MAGIC seed 0, 50 trials, the 100 k budget; with 0 in brackets):
    /// hammer 100 % (46), light bulb 96 (92), rubber duck 96 (96), elephant 96 (100), water
    /// bottle 96 (100), flashlight 84 (92), watch 72 (32), ball 100/100/100 over seeds 0–2
    /// (100/100/56): 92.5 % over the 8 objects (80.4). docs/results has the
    /// runs. The single-agent methods are paid the sum, so it changes every method's rewards.
    pub finger_lift_share: f64,
    /// On termination each agent's reward of the terminal step `r` is added once more,
    /// discounted, for every step left to the limit — `r·(γ + … + γ^left)`, the value of the
    /// terminal state if it lasted until the limit [true]: a bonus on a stable grasp, a
    /// penalty when the object is knocked away. Without it the terminations pay for the wrong
    /// thing: ending positive rewards early is avoided (the stable grasp), ending negative
    /// ones early is sought (measured: after 15 k steps every training episode ended with the
    /// ball knocked off the table). Discounted rather than summed: an undiscounted sum put
    /// ±300 spikes among rewards of ±1 and the critics chased them.
    pub terminal_value: bool,
    /// γ of the terminal value [0.98: the grasp learner's discount].
    pub terminal_gamma: f64,
    /// The episode terminates (failure) when the object's centre of mass has moved this far
    /// horizontally from where it rested (m) [0.12: knocked away].
    pub knocked_away_m: f64,
    /// The arm's six joints [`ActionMap::ARM_CORRECTION`: ±1 cm, ±0.03 rad around the reference
    /// posture, lift up to 20 cm; why there].
    pub arm: ActionMap,
    /// The wrist [`ActionMap::ARM_CORRECTION`] (the inverse kinematics of the reference posture
    /// moves it too).
    pub wrist: ActionMap,
    /// The fingers [`ActionMap::Closure`] with a 0.5 rad squeeze (the scripted executor's),
    /// closed over 120 control steps (1.2 s, as the scripted executor's).
    pub fingers: ActionMap,
    /// Observation scales [`ObsScales::default`].
    pub scales: ObsScales,
    /// Whether the finger agents receive their tactile inputs [true; false: the no-force
    /// ablation, readings and gate zero].
    pub tactile: bool,
}

impl Default for GraspConfig {
    fn default() -> Self {
        GraspConfig {
            max_steps: 300,
            control_steps: 5,
            lift_height_m: 0.10,
            stable_steps: 30,
            off_table_m: 0.02,
            finger_beta: 1.0,
            finger_d0_m: 0.04,
            alpha3: 10.0,
            rotation_weight_m_per_rad: 0.05,
            alpha5: 50.0,
            alpha6: 12.0,
            alpha7: 0.1,
            finger_lift_share: 1.0,
            terminal_value: true,
            terminal_gamma: 0.98,
            knocked_away_m: 0.12,
            arm: ActionMap::ARM_CORRECTION,
            wrist: ActionMap::ARM_CORRECTION,
            fingers: ActionMap::Closure {
                squeeze_rad: 0.5,
                step: 1.0 / 120.0,
            },
            scales: ObsScales::default(),
            tactile: true,
        }
    }
}

impl GraspConfig {
    /// The action map of `part`.
    pub fn map(&self, part: Part) -> ActionMap {
        match part {
            Part::Arm => self.arm,
            Part::Wrist => self.wrist,
            _ => self.fingers,
        }
    }

    /// Checks the values (a one-line error naming the field).
    pub fn validate(&self) -> Result<()> {
        for (f, v) in [
            ("lift_height_m", self.lift_height_m),
            ("off_table_m", self.off_table_m),
            ("finger_beta", self.finger_beta),
            ("alpha3", self.alpha3),
            ("rotation_weight_m_per_rad", self.rotation_weight_m_per_rad),
            ("alpha5", self.alpha5),
            ("alpha6", self.alpha6),
            ("alpha7", self.alpha7),
            ("finger_lift_share", self.finger_lift_share),
            ("knocked_away_m", self.knocked_away_m),
            ("terminal_gamma", self.terminal_gamma),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(TaskError::Invalid {
                    what: format!("grasp.{f}"),
                    message: format!("{v} must be finite and >= 0"),
                });
            }
        }
        if !(self.finger_d0_m.is_finite() && self.finger_d0_m > 0.0) {
            return Err(TaskError::Invalid {
                what: "grasp.finger_d0_m".into(),
                message: format!("{} must be finite and > 0", self.finger_d0_m),
            });
        }
        if self.max_steps == 0 || self.control_steps == 0 {
            return Err(TaskError::Invalid {
                what: "grasp.max_steps/control_steps".into(),
                message: "must be > 0".into(),
            });
        }
        Ok(())
    }

    /// A finger's reward (Eq. 5) at fingertip distance `d` (m).
    pub fn finger_reward(&self, d: f64) -> f64 {
        let x = 1.0 - d.min(self.finger_d0_m) / self.finger_d0_m;
        self.finger_beta * x * x
    }

    /// `R_l` (Eq. 7) at rise `h` (m).
    pub fn lift_reward(&self, h: f64) -> f64 {
        -self.alpha5 * h * h + self.alpha6 * h + self.alpha7
    }

    /// A finger's reward: Eq. 5 at fingertip distance `d` (m) plus its share of the lift at
    /// rise `h` (m) ([`GraspConfig::finger_lift_share`]).
    pub fn finger_team_reward(&self, d: f64, h: f64) -> f64 {
        self.finger_reward(d)
            + self.finger_lift_share * (self.lift_reward(h) - self.lift_reward(0.0))
    }

    /// The arm's and the wrist's reward (Eq. 6): grasp-point distance `d` (m), palm rotation
    /// error `rot` (rad), rise `h` (m).
    pub fn arm_reward(&self, d: f64, rot: f64, h: f64) -> f64 {
        -self.alpha3 * (d + self.rotation_weight_m_per_rad * rot) + self.lift_reward(h)
    }
}

/// `γ + γ² + … + γ^left`: how many more times a terminal reward is counted.
pub fn terminal_factor(gamma: f64, left: usize) -> f64 {
    if gamma >= 1.0 {
        return left as f64;
    }
    gamma * (1.0 - gamma.powi(left as i32)) / (1.0 - gamma)
}

/// How a grasp episode ended (for metrics).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GraspOutcome {
    /// Still running.
    Running,
    /// A stable grasp at the lift height.
    Success,
    /// The step limit.
    TimeLimit,
    /// The object was knocked away.
    KnockedAway,
    /// A fault (non-finite state or command, simulator refusal).
    Fault(Failure),
}

/// The 7 agents' action slots, in [`Part::ALL`] order. A finger that has a via posture in
/// the grasp file closes through it (its joints the file does not list pass their straight
/// midpoint, as in the scripted executor).
pub fn grasp_commander(
    model: &RobotModel,
    hand: &HandLayout,
    grasp: &ReferenceGrasp,
    cfg: &GraspConfig,
) -> Result<Commander> {
    let names: Vec<String> = model.dof_names().iter().map(|s| s.to_string()).collect();
    let via_of = |dof: usize| {
        grasp
            .via
            .iter()
            .find(|(n, _)| *n == names[dof])
            .map(|v| v.1)
    };
    let mut via: Vec<Option<f64>> = vec![None; model.num_dofs()];
    for p in Part::FINGERS {
        let joints = hand.joints(p);
        if joints.iter().any(|j| via_of(j.0).is_some()) {
            for j in joints {
                let r = grasp.joint(&names[j.0]).unwrap_or(0.0);
                via[j.0] = Some(via_of(j.0).unwrap_or(0.5 * r));
            }
        }
    }
    Commander::new(
        model,
        hand,
        &Part::ALL,
        |p, _| cfg.map(p),
        |dof| grasp.joint(&names[dof]),
        |dof| via[dof],
    )
}

/// The episode's reference arm posture (one value per DoF) for [`ActionMap::Reference`]: the
/// arm and wrist angles that put the palm at the reference grasp's palm pose on the object where
/// it lies now (inverse kinematics from `obs.q`, [`crate::grasp::scripted::reach_palm`], as the
/// scripted executor reaches), the fingers as they are. Where the pose cannot be reached (the
/// object knocked out of reach) the current joint positions: the policy then corrects from
/// where it is.
pub fn reference_posture(
    model: &RobotModel,
    hand: &HandLayout,
    grasp: &ReferenceGrasp,
    obs: &crate::Observation,
) -> Vec<f32> {
    let palm = obs.object_pose.cast::<f64>() * grasp.palm;
    let q0: Vec<f64> = obs.q.iter().map(|&v| v as f64).collect();
    match crate::grasp::scripted::reach_palm(model, hand, &grasp.object, &palm, &q0) {
        Ok(q) => q.iter().map(|&v| v as f32).collect(),
        Err(_) => obs.q.clone(),
    }
}

/// Points `commander` at the episode's grasp, from the observation where the grasp phase
/// starts: its reference posture ([`reference_posture`]) and, where the lift goes by inverse
/// kinematics ([`Commander::ik_lift_height`]), the posture that raises the palm by the lift
/// height above the reference grasp (tried at the full height, then at 75 % and 60 % of it, so
/// that a full lift action reaches the highest reachable of those; where none is, the lift
/// slide alone lifts). Shared by [`GraspEnv`] and the harness's learned policy.
pub fn aim_commander(
    commander: &mut Commander,
    model: &RobotModel,
    hand: &HandLayout,
    grasp: &ReferenceGrasp,
    obs: &crate::Observation,
) {
    let posture = reference_posture(model, hand, grasp, obs);
    commander.set_reference(&posture);
    let Some(h) = commander.ik_lift_height() else {
        return;
    };
    let palm = obs.object_pose.cast::<f64>() * grasp.palm;
    let q0: Vec<f64> = posture.iter().map(|&v| v as f64).collect();
    for f in [1.0, 0.75, 0.6] {
        let mut up = palm;
        up.translation.vector.z += f * h as f64;
        if let Ok(q) = crate::grasp::scripted::reach_palm(model, hand, &grasp.object, &up, &q0) {
            let q: Vec<f32> = q.iter().map(|&v| v as f32).collect();
            commander.set_lift_posture(&q);
            return;
        }
    }
}

/// The grasp phase of one scene and reference grasp, with a trained approach actor.
pub struct GraspEnv<S: Simulator> {
    sim: S,
    ep: HandEpisode,
    approach: ApproachDriver,
    observer: GraspObserver,
    commander: Commander,
    cfg: GraspConfig,
    spec: ParallelEnvSpec,
    /// Per agent: its offset in the concatenated action vector.
    offsets: Vec<usize>,
    actions: Vec<f32>,
    t: usize,
    stable: usize,
    next_seed: u64,
    live: bool,
    outcome: GraspOutcome,
    approach_ok: bool,
    forbidden: std::ops::Range<u64>,
    hand: HandLayout,
    grasp: ReferenceGrasp,
}

impl<S: Simulator> GraspEnv<S> {
    /// The env on `sim` (a world of the grasp scene) for `grasp`; `approach` is the trained
    /// approach actor (deterministic) with its config; `probe` measures the object's rise.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        sim: S,
        hand: &HandLayout,
        grasp: &ReferenceGrasp,
        probe: ObjectProbe,
        approach_cfg: ApproachConfig,
        approach: Box<dyn Actor>,
        cfg: GraspConfig,
    ) -> Result<Self> {
        cfg.validate()?;
        let model = sim.model().clone();
        let targets = GraspTargets::new(&model, hand, grasp, approach_cfg.pregrasp_height_m)?;
        let observer = GraspObserver::new(&model, hand, targets, cfg.scales, cfg.tactile)?;
        let commander = grasp_commander(&model, hand, grasp, &cfg)?;
        let mut agents = Vec::new();
        let mut offsets = Vec::new();
        let mut off = 0;
        for (i, p) in Part::ALL.iter().enumerate() {
            let n = hand.joints(*p).len();
            offsets.push(off);
            off += n;
            agents.push(AgentSpec {
                name: p.name().into(),
                obs_dim: observer.obs_dim(i),
                action_space: BoxSpace::symmetric(n, 1.0),
            });
        }
        let spec = ParallelEnvSpec {
            name: format!("Grasp-{}-v0", grasp.object),
            agents,
            state_dim: observer.state_dim(),
            max_episode_steps: Some(cfg.max_steps),
        };
        let n = model.num_dofs();
        Ok(GraspEnv {
            approach: ApproachDriver::new(&model, hand, grasp, approach_cfg, approach)?,
            ep: HandEpisode::new(hand, n, cfg.control_steps, probe),
            sim,
            observer,
            commander,
            actions: vec![0.0; off],
            offsets,
            cfg,
            spec,
            t: 0,
            stable: 0,
            next_seed: 0,
            live: false,
            outcome: GraspOutcome::Running,
            approach_ok: false,
            forbidden: 0..0,
            hand: hand.clone(),
            grasp: grasp.clone(),
        })
    }

    /// Refuses resets with a seed in `seeds` (training envs forbid the evaluation's 0..49).
    pub fn forbid_seeds(mut self, seeds: std::ops::Range<u64>) -> Self {
        self.forbidden = seeds;
        self
    }

    /// How the last (or running) episode ended.
    pub fn outcome(&self) -> GraspOutcome {
        self.outcome
    }

    /// Whether the approach of the running episode succeeded (T_t > 30).
    pub fn approach_succeeded(&self) -> bool {
        self.approach_ok
    }

    /// The slot of the hand's lift slide ([`HandLayout::lift`]) among the arm agent's actions,
    /// if the arm agent has it.
    pub fn lift_slot(&self) -> Option<usize> {
        self.hand
            .joints(Part::Arm)
            .iter()
            .position(|j| *j == self.hand.lift)
    }

    /// The config.
    pub fn config(&self) -> &GraspConfig {
        &self.cfg
    }

    /// The observer (targets, tactile state).
    pub fn observer(&self) -> &GraspObserver {
        &self.observer
    }

    /// The control-step state (observation, commands).
    pub fn episode(&self) -> &HandEpisode {
        &self.ep
    }

    /// The simulator.
    pub fn sim(&self) -> &S {
        &self.sim
    }

    fn write_obs(&self, obs: &mut [Vec<f32>]) {
        let rise = self.ep.rise() as f32;
        for (i, o) in obs.iter_mut().enumerate() {
            self.observer.agent_obs(i, &self.ep.obs, rise, o);
        }
    }

    /// Per-agent rewards of the current state.
    fn rewards(&self, out: &mut [f32]) {
        let obs = &self.ep.obs;
        let h = self.ep.rise();
        let d = self.observer.grasp_point_error(obs).norm() as f64;
        let rot = self
            .observer
            .targets
            .palm_rotation_error(&obs.object_pose, &obs.palm_pose)
            .norm() as f64;
        let arm = self.cfg.arm_reward(d, rot, h) as f32;
        out[0] = arm;
        out[1] = arm;
        for f in 0..5 {
            let di = self.observer.tip_error(obs, f).norm() as f64;
            out[2 + f] = self.cfg.finger_team_reward(di, h) as f32;
        }
    }
}

fn check_agents(what: &'static str, n: usize, got: usize) -> vt_marl::Result<()> {
    if n != got {
        return Err(MarlError::Shape {
            what,
            expected: n,
            got,
        });
    }
    Ok(())
}

impl<S: Simulator> ParallelEnv for GraspEnv<S> {
    fn spec(&self) -> &ParallelEnvSpec {
        &self.spec
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [Vec<f32>]) -> vt_marl::Result<()> {
        check_agents("obs buffers", 7, obs.len())?;
        for (o, a) in obs.iter().zip(&self.spec.agents) {
            check_obs(a.obs_dim, o.len())?;
        }
        let seed = seed.unwrap_or(self.next_seed);
        if self.forbidden.contains(&seed) {
            return Err(env_err(TaskError::Invalid {
                what: format!("training seed {seed}"),
                message: format!("seeds {:?} are the evaluation's", self.forbidden),
            }));
        }
        self.next_seed = seed.wrapping_add(1);
        self.ep.reset(&mut self.sim, seed).map_err(env_err)?;
        let approach = self
            .approach
            .run(&mut self.sim, &mut self.ep)
            .map_err(env_err)?;
        self.approach_ok = matches!(approach, Ok(true));
        self.observer.reset(&self.ep.obs, seed);
        self.commander.reset(&self.ep.obs.q, &self.ep.commands);
        aim_commander(
            &mut self.commander,
            self.sim.model(),
            &self.hand,
            &self.grasp,
            &self.ep.obs,
        );
        self.t = 0;
        self.stable = 0;
        self.live = true;
        self.outcome = GraspOutcome::Running;
        if let Err(f) = approach {
            // The approach itself faulted: the grasp episode starts finished (all zero).
            for o in obs.iter_mut() {
                o.fill(0.0);
            }
            self.outcome = GraspOutcome::Fault(f);
            return Ok(());
        }
        self.write_obs(obs);
        Ok(())
    }

    fn step(
        &mut self,
        actions: &[Vec<f32>],
        obs: &mut [Vec<f32>],
        rewards: &mut [f32],
    ) -> vt_marl::Result<ParallelStep> {
        check_agents("actions", 7, actions.len())?;
        check_agents("obs buffers", 7, obs.len())?;
        check_agents("rewards", 7, rewards.len())?;
        for (a, spec) in actions.iter().zip(&self.spec.agents) {
            vt_marl::validate_action(&self.spec.name, &spec.action_space, a)?;
        }
        if !self.live {
            return Err(MarlError::NeedsReset {
                env: self.spec.name.clone(),
                when: "after the episode ended or before the first reset",
            });
        }
        if let GraspOutcome::Fault(_) = self.outcome {
            // Reset found a faulted approach: end at once.
            self.live = false;
            rewards.fill(0.0);
            return Ok(ParallelStep {
                terminated: true,
                truncated: false,
            });
        }
        for (i, a) in actions.iter().enumerate() {
            self.actions[self.offsets[i]..self.offsets[i] + a.len()].copy_from_slice(a);
        }
        self.commander
            .apply(&self.actions, &self.ep.obs.q, &mut self.ep.commands);
        let fault = self.ep.advance(&mut self.sim).err();
        self.t += 1;
        if let Some(f) = fault {
            for o in obs.iter_mut() {
                o.fill(0.0);
            }
            rewards.fill(0.0);
            self.live = false;
            self.outcome = GraspOutcome::Fault(f);
            return Ok(ParallelStep {
                terminated: true,
                truncated: false,
            });
        }
        self.observer.update(&self.ep.obs).map_err(env_err)?;
        self.write_obs(obs);
        self.rewards(rewards);
        let lifted = self.ep.rise() >= self.cfg.lift_height_m
            && self.ep.clearance() >= self.cfg.off_table_m
            && self.ep.touching();
        self.stable = if lifted { self.stable + 1 } else { 0 };
        let rest = self.observer_rest_distance();
        let mut terminated = false;
        if self.stable >= self.cfg.stable_steps {
            terminated = true;
            self.outcome = GraspOutcome::Success;
        } else if rest > self.cfg.knocked_away_m {
            terminated = true;
            self.outcome = GraspOutcome::KnockedAway;
        }
        if terminated && self.cfg.terminal_value {
            let k = terminal_factor(
                self.cfg.terminal_gamma,
                self.cfg.max_steps.saturating_sub(self.t),
            );
            for r in rewards.iter_mut() {
                *r += *r * k as f32;
            }
        }
        let truncated = !terminated && self.t >= self.cfg.max_steps;
        if truncated {
            self.outcome = GraspOutcome::TimeLimit;
        }
        self.live = !(terminated || truncated);
        Ok(ParallelStep {
            terminated,
            truncated,
        })
    }

    fn state(&self, out: &mut [f32]) {
        self.observer
            .state(&self.ep.obs, self.ep.rise() as f32, out);
    }
}

impl<S: Simulator> GraspEnv<S> {
    /// Horizontal distance of the object's frame from where it rested at the grasp phase's
    /// start (m).
    fn observer_rest_distance(&self) -> f64 {
        let p = self.ep.obs.object_pose.translation.vector;
        let rest = self.observer.rest_position();
        ((p.x - rest.x).powi(2) + (p.y - rest.y).powi(2)).sqrt() as f64
    }
}
