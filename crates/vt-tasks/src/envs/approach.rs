//! The approach phase (paper, "The Approaching Phase"; docs/design.md §4) as a single-agent
//! [`vt_marl::Env`], trained by NPG: from the scene's initial arm pose, bring the grasp point
//! to the pre-grasp (the reference palm pose raised 5 cm, fingers extended) and stay there.
//!
//! * observation ([`crate::task::observe::approach_obs`]): 30 joint angles, grasp point → pre-grasp
//!   vector, the 5 fingertip → pre-grasp-fingertip distances;
//! * action: 30 values in [−1, 1] through [`ApproachConfig`]'s [`ActionMap`]s; the arm's three
//!   rotation joints are [`ActionMap::Fixed`] (translation only), their 3 action values ignored;
//! * reward (Eq. 1–4): `R = −α1·d_palm + α2·T_t − Σ β·d_i`, with `T_t` the count of steps with
//!   `d_palm ≤ 0.02 m` (Eq. 2);
//! * `terminated` when `T_t > 30` (success), with a bonus (see
//!   [`ApproachConfig::terminal_value`]); `truncated` at the step limit.

use crate::grasp::ReferenceGrasp;
use crate::task::action::{ActionMap, Commander};
use crate::task::control::{HandEpisode, ObjectProbe, Observation};
use crate::task::hand::{HandLayout, Part};
use crate::task::observe::{approach_obs, approach_obs_dim, GraspTargets, ObsScales};
use crate::{Result, TaskError};
use serde::{Deserialize, Serialize};
use vt_marl::{BoxSpace, Env, EnvSpec, MarlError, Step};
use vt_sim::{RobotModel, Simulator};

/// Every setting of the approach phase (defaults in brackets, with their reasons).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ApproachConfig {
    /// Height of the pre-grasp above the reference grasp (m) [0.05; paper].
    pub pregrasp_height_m: f64,
    /// Radius around the pre-grasp within which a step counts towards `T_t` (m) [0.02; paper,
    /// Eq. 2].
    pub radius_m: f64,
    /// Success when `T_t` exceeds this [30; paper].
    pub hold_steps: u32,
    /// Step limit (control steps) [150 = 1.5 s: the farthest pre-grasp (~20 cm) is reached in
    /// ~0.6 s at the default Delta speed, then 31 steps inside].
    pub max_steps: usize,
    /// Physics steps per control step [5: 10 ms at dt = 2 ms; docs/design.md §4].
    pub control_steps: usize,
    /// α1: weight of the grasp point's distance to the pre-grasp (1/m) [10: 10 cm costs 1 per
    /// step].
    pub alpha1: f64,
    /// α2: weight of `T_t` per step [0.05: T_t = 30 earns 1.5 per step, above any distance
    /// cost left inside the 2 cm ball].
    pub alpha2: f64,
    /// β: weight of each fingertip's distance to its pre-grasp position (1/m) [1].
    pub beta: f64,
    /// On success, the reward of the success step is added once more, discounted, for every
    /// step left to the limit: what staying at the pre-grasp until the limit would have
    /// earned [true]. Without it, Eq. 1–2 with termination at `T_t > 30` pay more for
    /// reaching `T_t = 30` and then leaving the 2 cm ball (T_t keeps its value outside it)
    /// than for succeeding.
    pub terminal_value: bool,
    /// γ of the terminal value [0.995: NPG's discount].
    pub terminal_gamma: f64,
    /// The arm's three slides [`ActionMap::ARM_DELTA`].
    pub arm_translation: ActionMap,
    /// The arm's three rotation joints [`ActionMap::Fixed`: paper, translation only].
    pub arm_rotation: ActionMap,
    /// The wrist [`ActionMap::DELTA`].
    pub wrist: ActionMap,
    /// The fingers [`ActionMap::DELTA`: they start extended, which the pre-grasp asks for, and
    /// a zero action keeps them so].
    pub fingers: ActionMap,
    /// Observation scales [`ObsScales::default`].
    pub scales: ObsScales,
}

impl Default for ApproachConfig {
    fn default() -> Self {
        ApproachConfig {
            pregrasp_height_m: 0.05,
            radius_m: 0.02,
            hold_steps: 30,
            max_steps: 150,
            control_steps: 5,
            alpha1: 10.0,
            alpha2: 0.05,
            beta: 1.0,
            terminal_value: true,
            terminal_gamma: 0.995,
            arm_translation: ActionMap::ARM_DELTA,
            arm_rotation: ActionMap::Fixed,
            wrist: ActionMap::DELTA,
            fingers: ActionMap::DELTA,
            scales: ObsScales::default(),
        }
    }
}

impl ApproachConfig {
    /// The action map of joint `k` of `part`.
    pub fn map(&self, part: Part, k: usize) -> ActionMap {
        match part {
            Part::Arm if k < 3 => self.arm_translation,
            Part::Arm => self.arm_rotation,
            Part::Wrist => self.wrist,
            _ => self.fingers,
        }
    }

    /// Checks the values (a one-line error naming the field).
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, v: f64, why: &str| TaskError::Invalid {
            what: format!("approach.{field}"),
            message: format!("{v} {why}"),
        };
        for (f, v) in [
            ("pregrasp_height_m", self.pregrasp_height_m),
            ("radius_m", self.radius_m),
            ("alpha1", self.alpha1),
            ("alpha2", self.alpha2),
            ("beta", self.beta),
            ("terminal_gamma", self.terminal_gamma),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(f, v, "must be finite and >= 0"));
            }
        }
        if self.max_steps == 0 || self.control_steps == 0 {
            return Err(bad(
                "max_steps/control_steps",
                self.max_steps.min(self.control_steps) as f64,
                "must be > 0",
            ));
        }
        Ok(())
    }
}

/// The reward of one approach step (Eq. 1–4): `−α1·d_palm + α2·T_t − β·Σ d_i`.
pub fn approach_reward(cfg: &ApproachConfig, d_palm: f64, tt: u32, d_tips: &[f32; 5]) -> f64 {
    let pose: f64 = d_tips.iter().map(|d| *d as f64).sum();
    -cfg.alpha1 * d_palm + cfg.alpha2 * tt as f64 - cfg.beta * pose
}

/// The pre-grasp counter `T_t` of Eq. 2 and the success test, step by step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PregraspCounter {
    /// `T_t`.
    pub tt: u32,
}

impl PregraspCounter {
    /// Counts one step at grasp-point distance `d_palm` (m); returns `T_t`.
    pub fn count(&mut self, cfg: &ApproachConfig, d_palm: f64) -> u32 {
        if d_palm <= cfg.radius_m {
            self.tt += 1;
        }
        self.tt
    }

    /// Whether the approach has succeeded (`T_t > hold_steps`).
    pub fn succeeded(&self, cfg: &ApproachConfig) -> bool {
        self.tt > cfg.hold_steps
    }
}

/// The approach phase of one scene and reference grasp as a [`vt_marl::Env`].
pub struct ApproachEnv<S: Simulator> {
    sim: S,
    ep: HandEpisode,
    targets: GraspTargets,
    commander: Commander,
    cfg: ApproachConfig,
    spec: EnvSpec,
    t: usize,
    counter: PregraspCounter,
    next_seed: u64,
    live: bool,
    forbidden: std::ops::Range<u64>,
}

impl<S: Simulator> ApproachEnv<S> {
    /// The env on `sim` (a world of the grasp scene) for `grasp`.
    pub fn new(
        sim: S,
        hand: &HandLayout,
        grasp: &ReferenceGrasp,
        cfg: ApproachConfig,
    ) -> Result<Self> {
        cfg.validate()?;
        let model = sim.model().clone();
        let targets = GraspTargets::new(&model, hand, grasp, cfg.pregrasp_height_m)?;
        let commander = approach_commander(&model, hand, &cfg)?;
        let n = model.num_dofs();
        let spec = EnvSpec {
            name: format!("Approach-{}-v0", grasp.object),
            obs_dim: approach_obs_dim(n),
            action_space: BoxSpace::symmetric(commander.len(), 1.0),
            max_episode_steps: Some(cfg.max_steps),
        };
        Ok(ApproachEnv {
            ep: HandEpisode::new(hand, n, cfg.control_steps, ObjectProbe::default()),
            sim,
            targets,
            commander,
            cfg,
            spec,
            t: 0,
            counter: PregraspCounter::default(),
            next_seed: 0,
            live: false,
            forbidden: 0..0,
        })
    }

    /// Refuses resets with a seed in `seeds` (training envs forbid the evaluation seeds 0..49).
    pub fn forbid_seeds(mut self, seeds: std::ops::Range<u64>) -> Self {
        self.forbidden = seeds;
        self
    }

    /// `T_t` of the running episode.
    pub fn pregrasp_steps(&self) -> u32 {
        self.counter.tt
    }

    /// Whether the running episode has succeeded.
    pub fn succeeded(&self) -> bool {
        self.counter.succeeded(&self.cfg)
    }

    /// The simulator.
    pub fn sim(&self) -> &S {
        &self.sim
    }

    /// The config.
    pub fn config(&self) -> &ApproachConfig {
        &self.cfg
    }
}

/// The approach phase's commander (all 30 joints, arm first).
pub fn approach_commander(
    model: &RobotModel,
    hand: &HandLayout,
    cfg: &ApproachConfig,
) -> Result<Commander> {
    Commander::new(
        model,
        hand,
        &Part::ALL,
        |p, k| cfg.map(p, k),
        |_| None,
        |_| None,
    )
}

/// An observation buffer of the wrong length, as vt-marl's error.
pub(crate) fn check_obs(expected: usize, got: usize) -> vt_marl::Result<()> {
    if expected != got {
        return Err(MarlError::Shape {
            what: "observation buffer",
            expected,
            got,
        });
    }
    Ok(())
}

pub(crate) fn env_err(e: TaskError) -> MarlError {
    MarlError::Env {
        env: "approach".into(),
        message: e.to_string(),
    }
}

impl<S: Simulator> Env for ApproachEnv<S> {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> vt_marl::Result<()> {
        check_obs(self.spec.obs_dim, obs.len())?;
        let seed = seed.unwrap_or(self.next_seed);
        if self.forbidden.contains(&seed) {
            return Err(env_err(TaskError::Invalid {
                what: format!("training seed {seed}"),
                message: format!("seeds {:?} are the evaluation's", self.forbidden),
            }));
        }
        self.next_seed = seed.wrapping_add(1);
        self.ep.reset(&mut self.sim, seed).map_err(env_err)?;
        self.commander.reset(&self.ep.obs.q, &self.ep.commands);
        self.t = 0;
        self.counter = PregraspCounter::default();
        self.live = true;
        approach_obs(&self.ep.obs, &self.targets, &self.cfg.scales, obs);
        Ok(())
    }

    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> vt_marl::Result<Step> {
        vt_marl::validate_action(&self.spec.name, &self.spec.action_space, action)?;
        check_obs(self.spec.obs_dim, obs.len())?;
        if !self.live {
            return Err(MarlError::NeedsReset {
                env: self.spec.name.clone(),
                when: "after the episode ended or before the first reset",
            });
        }
        self.commander
            .apply(action, &self.ep.obs.q, &mut self.ep.commands);
        let fault = self.ep.advance(&mut self.sim).err();
        self.t += 1;
        let (d_palm, d_tips) = approach_obs(&self.ep.obs, &self.targets, &self.cfg.scales, obs);
        if fault.is_some() {
            // A non-finite state ends the episode; the observation is zeroed so nothing
            // non-finite reaches a learner.
            obs.fill(0.0);
            self.live = false;
            return Ok(Step {
                reward: 0.0,
                terminated: true,
                truncated: false,
            });
        }
        let tt = self.counter.count(&self.cfg, d_palm as f64);
        let mut reward = approach_reward(&self.cfg, d_palm as f64, tt, &d_tips);
        let terminated = self.counter.succeeded(&self.cfg);
        if terminated && self.cfg.terminal_value {
            reward += reward
                * crate::envs::grasp::terminal_factor(
                    self.cfg.terminal_gamma,
                    self.cfg.max_steps.saturating_sub(self.t),
                );
        }
        let truncated = !terminated && self.t >= self.cfg.max_steps;
        self.live = !(terminated || truncated);
        Ok(Step {
            reward: reward as f32,
            terminated,
            truncated,
        })
    }
}

/// Something that acts deterministically from an observation (a trained actor's mean): the
/// seam between vt-tasks' drivers and whatever network a learner trained.
pub trait Actor: Send {
    /// Writes the action (normalised, [−1, 1]) for `obs` into `action`.
    fn act(&mut self, obs: &[f32], action: &mut [f32]) -> Result<()>;
}

/// Runs a trained approach actor on a [`HandEpisode`] (the grasp environment's reset and the
/// learned policy in the harness use it, so both start the grasp phase where the trained
/// approach ends).
pub struct ApproachDriver {
    /// The actor (the NPG policy's mean: deterministic).
    pub actor: Box<dyn Actor>,
    targets: GraspTargets,
    commander: Commander,
    cfg: ApproachConfig,
    counter: PregraspCounter,
    obs: Vec<f32>,
    action: Vec<f32>,
    steps: usize,
}

impl ApproachDriver {
    /// A driver for `grasp` with `actor`.
    pub fn new(
        model: &RobotModel,
        hand: &HandLayout,
        grasp: &ReferenceGrasp,
        cfg: ApproachConfig,
        actor: Box<dyn Actor>,
    ) -> Result<Self> {
        cfg.validate()?;
        let commander = approach_commander(model, hand, &cfg)?;
        Ok(ApproachDriver {
            targets: GraspTargets::new(model, hand, grasp, cfg.pregrasp_height_m)?,
            obs: vec![0.0; approach_obs_dim(model.num_dofs())],
            action: vec![0.0; commander.len()],
            commander,
            actor,
            cfg,
            counter: PregraspCounter::default(),
            steps: 0,
        })
    }

    /// Starts an episode at the current state: `obs` just after the reset, `commands` the
    /// commands in force.
    pub fn reset(&mut self, obs: &Observation, commands: &[f32]) {
        self.commander.reset(&obs.q, commands);
        self.counter = PregraspCounter::default();
        self.steps = 0;
    }

    /// Whether the approach is over: succeeded (`T_t > 30`) or at its step limit.
    pub fn done(&self) -> bool {
        self.counter.succeeded(&self.cfg) || self.steps >= self.cfg.max_steps
    }

    /// Whether it succeeded.
    pub fn succeeded(&self) -> bool {
        self.counter.succeeded(&self.cfg)
    }

    /// Control steps taken.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Writes the commands of the next control step (from `obs`) into `commands`.
    pub fn act(&mut self, obs: &Observation, commands: &mut [f32]) -> Result<()> {
        approach_obs(obs, &self.targets, &self.cfg.scales, &mut self.obs);
        self.actor.act(&self.obs, &mut self.action)?;
        self.commander.apply(&self.action, &obs.q, commands);
        Ok(())
    }

    /// Counts the step just taken towards `T_t` (`obs` after it).
    pub fn observe(&mut self, obs: &Observation) {
        let d = (self.targets.pregrasp_point(&obs.object_pose) - obs.grasp_point).norm();
        self.counter.count(&self.cfg, d as f64);
        self.steps += 1;
    }

    /// Runs the approach to its end on `sim` from the episode's current state (just reset);
    /// `Ok(Ok(success))`, or the fault that ended it.
    pub fn run<S: Simulator + ?Sized>(
        &mut self,
        sim: &mut S,
        ep: &mut HandEpisode,
    ) -> Result<std::result::Result<bool, crate::Failure>> {
        self.reset(&ep.obs, &ep.commands);
        while !self.done() {
            self.act(&ep.obs, &mut ep.commands)?;
            if let Err(f) = ep.advance(sim) {
                return Ok(Err(f));
            }
            self.observe(&ep.obs);
        }
        Ok(Ok(self.succeeded()))
    }
}

/// A network as an [`Actor`] (an MLP or fusion actor, or the NPG Gaussian policy, whose
/// output is its mean μ(s)); outputs clamped to [−1, 1].
pub struct NetActor(pub Box<dyn vt_nets::Network>);

impl Actor for NetActor {
    fn act(&mut self, obs: &[f32], action: &mut [f32]) -> Result<()> {
        self.0.act(obs, action)?;
        for a in action.iter_mut() {
            *a = a.clamp(-1.0, 1.0);
        }
        Ok(())
    }
}

/// What [`evaluate_approach`] measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ApproachReport {
    /// Fraction of placements on which `T_t > 30` was reached.
    pub success_rate: f64,
    /// Placements tried.
    pub trials: usize,
    /// Mean control steps to success (successful trials only; NaN if none).
    pub mean_steps_to_success: f64,
    /// Per placement: (seed, success, control steps, final grasp-point distance in m).
    pub results: Vec<(u64, bool, usize, f32)>,
}

/// Runs a trained approach actor on the placements `seeds` (the evaluation's are 0..49) with
/// the same control step and counter as training.
pub fn evaluate_approach<S: Simulator + ?Sized>(
    sim: &mut S,
    hand: &HandLayout,
    driver: &mut ApproachDriver,
    seeds: impl IntoIterator<Item = u64>,
) -> Result<ApproachReport> {
    let n = sim.model().num_dofs();
    let mut ep = HandEpisode::new(hand, n, driver.cfg.control_steps, ObjectProbe::default());
    let mut results = Vec::new();
    for seed in seeds {
        ep.reset(sim, seed)?;
        let ok = matches!(driver.run(sim, &mut ep)?, Ok(true));
        let d = (driver.targets.pregrasp_point(&ep.obs.object_pose) - ep.obs.grasp_point).norm();
        results.push((seed, ok, driver.steps(), d));
    }
    let wins: Vec<_> = results.iter().filter(|r| r.1).collect();
    Ok(ApproachReport {
        success_rate: wins.len() as f64 / results.len().max(1) as f64,
        trials: results.len(),
        mean_steps_to_success: if wins.is_empty() {
            f64::NAN
        } else {
            wins.iter().map(|r| r.2 as f64).sum::<f64>() / wins.len() as f64
        },
        results,
    })
}
