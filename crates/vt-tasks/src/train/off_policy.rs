//! The multi-agent methods' learner in the grasp loop ([`OffPolicyTeam`]: MADDPG, MATD3):
//! rounds of parallel rollouts, then updates.
//!
//! Each *round*, every env copy plays one whole episode with a snapshot of the actors taken at
//! the round's start (one world per thread, on rayon's pool), each with exploration noise from
//! a generator seeded by the episode's seed; then the episodes' transitions are fed to the
//! learner in copy order ([`vt_marl::Maddpg::observe`] runs its updates at its own cadence).
//! Why rounds: the physics of the copies runs in parallel, the result does not depend on the
//! number of threads, and a checkpoint at a round boundary holds the whole state of the run
//! (no half-played episode), so a resumed run continues bit for bit. The price is a policy up
//! to one round stale while it acts (≤ copies × the step limit env steps).
//!
//! Early in a run some episodes follow the hand-written [`Prior`] (close, then lift) instead of
//! the actors, so that the replay buffer holds lifts ([`Prior::draw`] decides which, from the
//! episode's seed and the learner's env steps).

use super::grasp_loop::{GraspLearner, RoundTime};
use super::metrics::Window;
use super::networks::grasp_networks;
use super::setup::{grasp_env, train_seed, Sim};
use super::{Setup, TrainConfig};
use crate::envs::approach::NetActor;
use crate::envs::grasp::{GraspEnv, GraspOutcome};
use crate::Result;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use vt_marl::{Learner, Maddpg, MaddpgConfig, ParallelEnv, Transition, UpdateStats};
use vt_nets::Network;
use vt_sim::Simulator;

/// Exploration of the rollouts (normalised action units).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Exploration {
    /// Gaussian σ at the start [0.2].
    pub std_start: f32,
    /// σ after `decay_steps` env steps [0.05].
    pub std_end: f32,
    /// Env steps over which σ decays linearly [the whole budget when 0].
    pub decay_steps: u64,
    /// Step-to-step correlation ρ of the fingers' noise, an AR(1) process
    /// `x ← ρ·x + √(1−ρ²)·σ·z` with stationary σ [0.9: ~10 control steps, 0.1 s]. Why not
    /// i.i.d.: a finger's position servo barely moves in one 10 ms step, so independent noise
    /// made the fingers flicker — too little closure to be rewarded, enough to disturb the
    /// ball.
    pub correlation: f32,
    /// The same for the arm and the wrist [0: i.i.d.]. Their `Delta` map integrates the
    /// action, so correlated noise random-walks the hand (σ 0.3, ρ 0.9: ~4 cm in 50 steps,
    /// against ~8 mm i.i.d.).
    pub arm_correlation: f32,
    /// Episodes that follow a hand-written behaviour instead of the actors, early in the run
    /// [`Prior::default`].
    pub prior: Prior,
}

impl Default for Exploration {
    fn default() -> Self {
        Exploration {
            std_start: 0.2,
            std_end: 0.05,
            decay_steps: 0,
            correlation: 0.9,
            arm_correlation: 0.0,
            prior: Prior::default(),
        }
    }
}

/// A hand-written behaviour that some early training episodes follow instead of the actors, so
/// that the replay buffer holds lifts (off-policy learning from a scripted prior, as in Nair et
/// al. 2018, "Overcoming exploration in RL with demonstrations"): every finger closes fully
/// (a = +1: the reference grasp and the squeeze), arm and wrist hold the reference posture
/// (a = 0), and after `close_steps` control steps the lift action is `lift`; the exploration
/// noise is added as in every episode. It acts in the same action space as the actors and
/// only during training: the evaluated policy is the actors alone.
///
/// The prior's transitions are marked as demonstrations ([`vt_marl::Transition::demo`]), so
/// that the learner's behaviour-cloning term ([`vt_marl::MaddpgConfig::demo_bc`]) keeps the
/// actors near them where the critic agrees they are better (with
/// [`Prior::successes_only`], only those of its episodes that ended in a stable grasp).
///
/// Why: the lift is one action dimension of the arm agent and `R_l` pays only once the object
/// rises, which needs every finger closed first. Without the prior, runs learnt to close the
/// fingers but never to lift (measured: ball seed 2, rubber duck, water bottle, hammer: 0 %
/// after 55–100 k steps), while the same open-loop behaviour lifts the duck 4 of 4 times, the
/// bottle 5 of 5, the hammer 3 of 5 (`examples/open_loop_grasp.rs`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Prior {
    /// Fraction of the episodes that follow the prior at the run's start; it falls linearly to
    /// 0 at `until` of the budget [0.3; 0 turns the prior off].
    pub fraction: f32,
    /// Fraction of the env-step budget after which no episode follows the prior [1: the
    /// share falls over the whole budget. With 0.5 the actors forgot the lift once the prior
    /// stopped (held-aside success 0 from 50 k steps on the bottle and the hammer; rubber duck
    /// seed 0: 24 % of 50 with 0.5, 68 % with 1)].
    pub until: f32,
    /// Control steps of closing before the lift, drawn uniformly per episode from
    /// `[close_steps[0], close_steps[1]]` [100, 160; the open-loop probe lifts after 130].
    pub close_steps: [usize; 2],
    /// The lift action after the closing, drawn uniformly per episode [0.6, 0.9; 0.75 lifts
    /// the palm 15 cm at the default 20 cm range].
    pub lift: [f32; 2],
    /// The exploration noise's σ in a prior episode, as a fraction of the actors' [0.25]. Why:
    /// the open-loop prior lifts the duck 6 of 6 times without noise, 4 of 6 at σ 0.05, 3 of 6
    /// at 0.1 and 0 of 6 at the schedule's starting 0.2 (the lift slot's σ of 0.2 is 4 cm of
    /// lift goal per control step); the point of the prior is lifts in the replay buffer.
    pub noise_scale: f32,
    /// Mark only the prior's episodes that ended in a stable grasp as demonstrations, as DAPG
    /// keeps only successful demonstrations (the single-agent methods' `demo_episodes`); the
    /// failed ones still enter the replay buffer, as ordinary transitions [false: every prior
    /// episode is a demonstration. Why the option: the noisy prior lifts the watch in 39 of
    /// 54 training episodes and the hammer in 32 of 54 (seed 0), so with `false` the cloning
    /// term also pulls the actors towards the failures, where the Q filter does not reject
    /// them].
    pub successes_only: bool,
}

impl Prior {
    /// Whether the episode of `log` is a demonstration for the cloning term: one of the prior,
    /// and with [`Prior::successes_only`] one that ended in a stable grasp.
    pub fn is_demo(&self, log: &EpisodeLog) -> bool {
        log.prior && (!self.successes_only || matches!(log.outcome, Some(GraspOutcome::Success)))
    }
}

impl Default for Prior {
    fn default() -> Self {
        Prior {
            fraction: 0.3,
            until: 1.0,
            close_steps: [100, 160],
            lift: [0.6, 0.9],
            noise_scale: 0.25,
            successes_only: false,
        }
    }
}

/// One episode of the prior: when it lifts and how far.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PriorEpisode {
    /// Control steps of closing before the lift.
    pub close_steps: usize,
    /// The lift action after it.
    pub lift: f32,
}

impl Prior {
    /// The fraction of episodes that follow the prior after `steps` of a `budget`-step run.
    pub fn fraction_at(&self, steps: u64, budget: u64) -> f32 {
        let end = self.until as f64 * budget as f64;
        if self.fraction <= 0.0 || end <= 0.0 {
            return 0.0;
        }
        let f = (1.0 - steps as f64 / end).max(0.0);
        self.fraction * f as f32
    }

    /// Whether the episode seeded `seed`, started after `steps` of `budget`, follows the prior,
    /// and how (deterministic in its arguments).
    pub fn draw(&self, seed: u64, steps: u64, budget: u64) -> Option<PriorEpisode> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x7072696f72);
        let u: f32 = rng.gen();
        if u >= self.fraction_at(steps, budget) {
            return None;
        }
        Some(self.episode(&mut rng))
    }

    /// A prior episode drawn from `seed` whatever the schedule (the single-agent methods'
    /// demonstrations).
    pub fn sample(&self, seed: u64) -> PriorEpisode {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x7072696f72);
        let _: f32 = rng.gen();
        self.episode(&mut rng)
    }

    fn episode(&self, rng: &mut ChaCha8Rng) -> PriorEpisode {
        let (c0, c1) = (
            self.close_steps[0].min(self.close_steps[1]),
            self.close_steps[0].max(self.close_steps[1]),
        );
        let (l0, l1) = (
            self.lift[0].min(self.lift[1]),
            self.lift[0].max(self.lift[1]),
        );
        PriorEpisode {
            close_steps: rng.gen_range(c0..=c1),
            lift: (l0 + (l1 - l0) * rng.gen::<f32>()).clamp(-1.0, 1.0),
        }
    }
}

impl Exploration {
    /// σ after `steps` env steps of a `budget`-step run.
    pub fn std(&self, steps: u64, budget: u64) -> f32 {
        let span = if self.decay_steps == 0 {
            budget
        } else {
            self.decay_steps
        };
        let f = (steps as f64 / span.max(1) as f64).min(1.0) as f32;
        self.std_start + (self.std_end - self.std_start) * f
    }
}

/// One episode's record: per-agent observations (T + 1 rows, the last the final observation),
/// actions and rewards (T rows), global states (T + 1 rows), how it ended.
#[derive(Debug, Clone, Default)]
pub struct EpisodeLog {
    obs: Vec<Vec<f32>>,
    acts: Vec<Vec<f32>>,
    rewards: Vec<f32>,
    states: Vec<f32>,
    /// Steps played.
    pub len: usize,
    /// The MDP ended (stable grasp, knocked away, fault).
    pub terminated: bool,
    /// How it ended.
    pub outcome: Option<GraspOutcome>,
    /// Whether the approach that started it succeeded.
    pub approach_ok: bool,
    /// The episode's seed.
    pub seed: u64,
    /// Per-agent undiscounted return.
    pub returns: Vec<f64>,
    /// The episode followed the [`Prior`], not the actors.
    pub prior: bool,
}

impl EpisodeLog {
    /// The actions agent `agent` took at control step `t` (normalised, noise included), if the
    /// episode has that agent and step.
    pub fn action(&self, agent: usize, t: usize) -> Option<&[f32]> {
        let a = self.acts.get(agent)?;
        let d = a.len() / self.len.max(1);
        a.get(t * d..(t + 1) * d).filter(|_| t < self.len)
    }

    /// The global state before control step `t` (`t = len`: the final one).
    pub fn state(&self, t: usize) -> Option<&[f32]> {
        let d = self.states.len() / (self.len + 1);
        self.states
            .get(t * d..(t + 1) * d)
            .filter(|_| t <= self.len)
    }
}

/// Plays one episode of `env` with `actors` (normalised actions, clamped to [−1, 1]) plus
/// Gaussian noise σ = `std` from a generator seeded by `seed`; with `prior` the hand-written
/// [`Prior`] acts in place of the actors (the noise is the same).
pub fn play_episode<S: Simulator>(
    env: &mut GraspEnv<S>,
    actors: &mut [Box<dyn Network>],
    seed: u64,
    std: f32,
    explore: &Exploration,
    prior: Option<PriorEpisode>,
    log: &mut EpisodeLog,
) -> Result<()> {
    let spec = env.spec().clone();
    let n = spec.agents.len();
    let sd = spec.state_dim;
    let mut obs = vt_marl::obs_buffers(&spec);
    let mut acts = vt_marl::action_buffers(&spec);
    let mut rew = vec![0.0f32; n];
    let mut state = vec![0.0f32; sd];
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6e6f697365);
    // Per agent: (ρ, √(1−ρ²)); agents 0 and 1 are the arm and the wrist.
    let ar: Vec<(f32, f32)> = (0..n)
        .map(|i| {
            let rho = if i < 2 {
                explore.arm_correlation
            } else {
                explore.correlation
            }
            .clamp(0.0, 0.999);
            (rho, (1.0 - rho * rho).sqrt())
        })
        .collect();
    // The noise starts from its stationary distribution.
    let mut noise: Vec<Vec<f32>> = acts
        .iter()
        .map(|a| {
            a.iter()
                .map(|_| {
                    let z: f32 = StandardNormal.sample(&mut rng);
                    std * z
                })
                .collect()
        })
        .collect();
    log.obs.resize(n, Vec::new());
    log.acts.resize(n, Vec::new());
    for i in 0..n {
        log.obs[i].clear();
        log.acts[i].clear();
    }
    log.rewards.clear();
    log.states.clear();
    log.returns = vec![0.0; n];
    log.seed = seed;
    log.prior = prior.is_some();
    let lift_slot = env.lift_slot();
    env.reset(Some(seed), &mut obs)?;
    log.approach_ok = env.approach_succeeded();
    env.state(&mut state);
    for (log_obs, o) in log.obs.iter_mut().zip(&obs) {
        log_obs.extend_from_slice(o);
    }
    log.states.extend_from_slice(&state);
    let mut t = 0;
    loop {
        for i in 0..n {
            match prior {
                None => actors[i].act(&obs[i], &mut acts[i])?,
                Some(p) => {
                    // Agents 0 and 1 are the arm and the wrist, the others the fingers.
                    acts[i].fill(if i >= 2 { 1.0 } else { 0.0 });
                    if let (0, Some(k), true) = (i, lift_slot, t >= p.close_steps) {
                        acts[0][k] = p.lift;
                    }
                }
            }
            let (rho, kick) = ar[i];
            for (a, x) in acts[i].iter_mut().zip(noise[i].iter_mut()) {
                let z: f32 = StandardNormal.sample(&mut rng);
                *x = rho * *x + kick * std * z;
                *a = (*a + *x).clamp(-1.0, 1.0);
            }
            log.acts[i].extend_from_slice(&acts[i]);
        }
        let st = env.step(&acts, &mut obs, &mut rew)?;
        env.state(&mut state);
        for i in 0..n {
            log.obs[i].extend_from_slice(&obs[i]);
            log.returns[i] += rew[i] as f64;
        }
        log.rewards.extend_from_slice(&rew);
        log.states.extend_from_slice(&state);
        t += 1;
        if st.done() {
            log.terminated = st.terminated;
            break;
        }
    }
    log.len = t;
    log.outcome = Some(env.outcome());
    Ok(())
}

/// Scratch for feeding logs to the learner without allocating per step.
#[derive(Default)]
pub struct Feeder {
    obs: Vec<Vec<f32>>,
    next_obs: Vec<Vec<f32>>,
    acts: Vec<Vec<f32>>,
}

impl Feeder {
    /// Feeds one episode's transitions to `learner` in order, marked as demonstrations when
    /// `demo` ([`Prior::is_demo`]); returns the last update's stats.
    pub fn feed(
        &mut self,
        learner: &mut Maddpg,
        log: &EpisodeLog,
        demo: bool,
    ) -> Result<Option<UpdateStats>> {
        let n = log.obs.len();
        let od: Vec<usize> = (0..n).map(|i| log.obs[i].len() / (log.len + 1)).collect();
        let ad: Vec<usize> = (0..n).map(|i| log.acts[i].len() / log.len.max(1)).collect();
        let sd = log.states.len() / (log.len + 1);
        self.obs.resize(n, Vec::new());
        self.next_obs.resize(n, Vec::new());
        self.acts.resize(n, Vec::new());
        let mut last = None;
        for t in 0..log.len {
            for i in 0..n {
                self.obs[i].clear();
                self.obs[i].extend_from_slice(&log.obs[i][t * od[i]..(t + 1) * od[i]]);
                self.next_obs[i].clear();
                self.next_obs[i].extend_from_slice(&log.obs[i][(t + 1) * od[i]..(t + 2) * od[i]]);
                self.acts[i].clear();
                self.acts[i].extend_from_slice(&log.acts[i][t * ad[i]..(t + 1) * ad[i]]);
            }
            let end = t + 1 == log.len;
            let s = learner.observe(&Transition {
                obs: &self.obs,
                actions: &self.acts,
                rewards: &log.rewards[t * n..(t + 1) * n],
                next_obs: &self.next_obs,
                state: &log.states[t * sd..(t + 1) * sd],
                next_state: &log.states[(t + 1) * sd..(t + 2) * sd],
                terminated: end && log.terminated,
                episode_end: end,
                demo,
            })?;
            if s.is_some() {
                last = s;
            }
        }
        Ok(last)
    }
}

/// Plays one round: env copy `k` plays the episode seeded `seeds[k]` with a snapshot of the
/// learner's actors (or the [`Prior`], as [`Prior::draw`] decides at the learner's env steps of
/// a `budget`-step run), all copies in parallel; the logs come back in copy order.
pub fn play_round<S: Simulator>(
    envs: &mut [GraspEnv<S>],
    learner: &Maddpg,
    seeds: &[u64],
    std: f32,
    explore: &Exploration,
    budget: u64,
    logs: &mut [EpisodeLog],
) -> Result<()> {
    let n = learner_agents(learner);
    let steps = env_steps(learner);
    envs.par_iter_mut()
        .zip(logs.par_iter_mut())
        .zip(seeds.par_iter())
        .try_for_each(|((env, log), &seed)| {
            let mut actors: Vec<Box<dyn Network>> =
                (0..n).map(|i| learner.actor(i).box_clone()).collect();
            let prior = explore.prior.draw(seed, steps, budget);
            let std = match prior {
                Some(_) => std * explore.prior.noise_scale,
                None => std,
            };
            play_episode(env, &mut actors, seed, std, explore, prior, log)
        })
}

fn learner_agents(l: &Maddpg) -> usize {
    vt_marl::MultiAgent::n_agents(l)
}

/// Env steps the learner has consumed.
pub fn env_steps(l: &Maddpg) -> u64 {
    Learner::env_steps(l)
}

/// The seven agents' off-policy learner with its env copies, as the grasp loop drives it: a
/// round is one episode per copy ([`play_round`]), then their transitions fed in copy order
/// ([`Feeder`]; the learner updates at its own cadence).
pub struct OffPolicyTeam {
    learner: Maddpg,
    envs: Vec<GraspEnv<Sim>>,
    logs: Vec<EpisodeLog>,
    feeder: Feeder,
}

impl OffPolicyTeam {
    /// MADDPG (MATD3 with `twin_critics`) over `cfg.grasp_training.envs` copies of the grasp env
    /// starting from the `approach` actor, with the method's actors and centralised critics.
    pub fn new(cfg: &TrainConfig, setup: &Setup, approach: &dyn Network) -> Result<Self> {
        let g = &cfg.grasp_training;
        let mut envs = Vec::new();
        for _ in 0..g.envs {
            envs.push(grasp_env(
                cfg,
                setup,
                Box::new(NetActor(approach.box_clone())),
            )?);
        }
        let Some(first) = envs.first() else {
            return Err(crate::TaskError::Invalid {
                what: "grasp_training.envs".into(),
                message: "0 must be > 0".into(),
            });
        };
        let spec = ParallelEnv::spec(first).clone();
        let (actors, critics) = grasp_networks(cfg, &spec)?;
        let mcfg = MaddpgConfig {
            seed: cfg.seed.wrapping_mul(31).wrapping_add(5),
            ..g.maddpg.clone()
        };
        let learner = Maddpg::with_networks(mcfg, &spec, actors, critics)?;
        Ok(OffPolicyTeam {
            learner,
            logs: vec![EpisodeLog::default(); envs.len()],
            envs,
            feeder: Feeder::default(),
        })
    }
}

impl GraspLearner for OffPolicyTeam {
    fn env_steps(&self) -> u64 {
        self.learner.env_steps()
    }
    fn episodes(&self) -> u64 {
        self.learner.episodes()
    }
    fn round(&mut self, cfg: &TrainConfig, window: &mut Window) -> Result<RoundTime> {
        let g = &cfg.grasp_training;
        let k0 = self.learner.episodes();
        let seeds: Vec<u64> = (0..self.envs.len() as u64)
            .map(|k| train_seed(cfg.seed, k0 + k))
            .collect();
        let std = g.exploration.std(self.learner.env_steps(), g.env_steps);
        let t = std::time::Instant::now();
        play_round(
            &mut self.envs,
            &self.learner,
            &seeds,
            std,
            &g.exploration,
            g.env_steps,
            &mut self.logs,
        )?;
        let rollout_s = t.elapsed().as_secs_f64();
        let t = std::time::Instant::now();
        for l in &self.logs {
            let demo = g.exploration.prior.is_demo(l);
            if let Some(st) = self.feeder.feed(&mut self.learner, l, demo)? {
                window.stats(&st);
            }
            window.add(l);
        }
        Ok(RoundTime {
            rollout_s,
            update_s: t.elapsed().as_secs_f64(),
        })
    }
    fn actors(&self) -> Vec<Box<dyn Network>> {
        (0..vt_marl::MultiAgent::n_agents(&self.learner))
            .map(|i| self.learner.actor(i).box_clone())
            .collect()
    }
    fn learner(&self) -> &dyn Learner {
        &self.learner
    }
    fn learner_mut(&mut self) -> &mut dyn Learner {
        &mut self.learner
    }
    fn update_flops(&self) -> Option<f64> {
        self.learner
            .update_flops()
            .map(|f| f * self.learner.updates() as f64)
    }
}
