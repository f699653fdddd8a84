//! DDPG, TD3, MADDPG and MATD3 in one learner.
//!
//! MADDPG (Lowe et al. 2017; reference: openai/maddpg `maddpg/trainer/maddpg.py`): each agent i has
//! its own deterministic actor μ_i(o_i), its own reward r_i and a centralised critic
//! Q_i(s, a_1..a_N) that sees the global state (`ParallelEnv::state`) and every agent's action.
//! Critic target `y = r_i + γ(1 − terminated)·Q'_i(s', μ'_1(o'_1)..μ'_N(o'_N))`; actor loss
//! `−Q_i(s, a_1..μ_i(o_i)..a_N)` with the other agents' actions from the replay (as openai/maddpg).
//! With `critic = Local` the critic sees only `(o_i, a_i)`: independent DDPG per agent. With one
//! agent both are DDPG (Lillicrap et al. 2016; CleanRL `ddpg_continuous_action.py`, whose actor
//! update cadence `policy_frequency = 2` is `policy_delay` here). Twin critics with target
//! smoothing and `policy_delay = 2` give TD3 (CleanRL `td3_continuous_action.py`) and,
//! multi-agent, MATD3 (Ackermann et al. 2019).
//!
//! Actions are normalised to [-1, 1] inside the learner (actor outputs, replay, critic inputs) and
//! mapped to each agent's box only when handed to the env, so agents with different action ranges
//! share one code path. Networks are `Box<dyn vt_nets::Network>`: any actor type (vt-nets'
//! visuo-tactile fusion actor, an MLP actor) can be passed to [`Maddpg::with_networks`] without
//! touching this file. Every training step is one `forward_train` and one `backward` per network
//! (vt-nets' tape-free path); optimisers are vt-nets' [`Adam`].

use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use crate::agent::{Learner, Mode, MultiAgent, UpdateStats};
use crate::buffer::ReplayBuffer;
use crate::checkpoint::Checkpoint;
use crate::env::{BoxSpace, ParallelEnvSpec};
use crate::error::{bad_config, MarlError, Result};
use crate::noise::{Noise, NoiseConfig};
use vt_nets::{Activation, Adam, AdamConfig, MlpConfig, Network};

/// What each agent's critic sees.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum CriticInput {
    /// Global state plus all agents' actions (MADDPG).
    Centralised,
    /// The agent's own observation and action (independent DDPG).
    Local,
}

/// Every hyper-parameter of DDPG/TD3/MADDPG/MATD3. `Default` is openai/maddpg's setting
/// (`train.py` arguments); [`MaddpgConfig::ddpg`] and [`MaddpgConfig::td3`] give CleanRL's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MaddpgConfig {
    /// Discount γ (default: 0.95; openai/maddpg `--gamma`).
    pub gamma: f32,
    /// Soft target-update rate τ in θ' ← τθ + (1−τ)θ' (default: 0.01; openai/maddpg `polyak = 1 − 0.01`).
    pub tau: f32,
    /// Actor Adam learning rate (default: 1e-2; openai/maddpg `--lr`).
    pub actor_lr: f32,
    /// Critic Adam learning rate (default: 1e-2; openai/maddpg `--lr`).
    pub critic_lr: f32,
    /// Minibatch size (default: 1024; openai/maddpg `--batch-size`).
    pub batch_size: usize,
    /// Replay capacity in transitions (default: 1e6; openai/maddpg `ReplayBuffer(1e6)`).
    pub buffer_capacity: usize,
    /// Env steps before the first update (default: 25 600 = batch × episode length;
    /// openai/maddpg `max_replay_buffer_len`).
    pub learning_starts: u64,
    /// Take uniform random actions until `learning_starts` (default: false; openai/maddpg acts with
    /// its policy from the start, CleanRL samples the action space).
    pub random_warmup: bool,
    /// Env steps between update rounds (default: 100; openai/maddpg `if not t % 100 == 0: return`).
    pub update_every: u64,
    /// Gradient steps per update round (default: 1; openai/maddpg).
    pub gradient_steps: usize,
    /// Actor (and target) updates every this many critic updates (default: 1; CleanRL DDPG/TD3: 2).
    pub policy_delay: u64,
    /// Hidden widths of the default MLP actor and critic (default: [64, 64]; openai/maddpg `num_units`).
    pub hidden: Vec<usize>,
    /// Hidden activation of the default MLPs (default: `relu`; both references).
    pub activation: Activation,
    /// Global gradient-norm clip for actor and critic, 0 = off (default: 0.5; openai/maddpg
    /// `grad_norm_clipping=0.5`, applied there per variable, here jointly as PyTorch does).
    pub max_grad_norm: f32,
    /// Weight of the actor's pre-activation regulariser `c·mean(z²)`, z = atanh(a) the
    /// actor's output before its tanh head, added to the actor loss (default: 0; openai/maddpg
    /// `p_reg * 1e-3`). Why: a saturated tanh passes no gradient, and an actor pushed to ±1 by
    /// an untrained critic stays there; the regulariser pulls z back.
    pub actor_reg: f32,
    /// Divide the actor's Q term by the minibatch's mean |Q| (default: false; TD3+BC, Fujimoto
    /// & Gu 2021). Why: Adam makes the actor's step independent of the Q term's scale, so a
    /// fixed `actor_reg` is negligible where returns are large (grasp returns of ±100 swamped
    /// 1e-2); normalised, the regulariser weighs the same at any reward scale.
    pub normalise_q: bool,
    /// Weight of a behaviour-cloning term on demonstration transitions (those observed with
    /// [`Transition::demo`]), 0 = off (default: 0). With a Q filter, as in Nair et al. 2018
    /// ("Overcoming exploration in RL with demonstrations"): on the minibatch rows that are
    /// demonstrations and where the critic values the demonstrated action above the actor's,
    /// Q(s, a_demo) > Q(s, μ(s)), the actor loss −mean Q(s, μ(s)) gains
    /// `demo_bc · |Q|‾ · ½‖μ(s) − a_demo‖²` per row (summed over the filtered rows, divided by
    /// the batch size), |Q|‾ the minibatch's mean |Q(s, μ(s))|, so that the weight means the
    /// same at any reward scale (as TD3+BC's λ = α / |Q|‾; demo_bc ≈ 1/α). Why: actors that
    /// learnt a behaviour from demonstrations in their replay drift away from it once the
    /// critic's gradient points elsewhere (measured on the grasp phase: held-aside success 0.85
    /// at 20 k steps, 0 after the demonstrations stopped), and where the critic is flat (a
    /// sparse reward such as the lift's) its gradient alone cannot lead back; the filter keeps
    /// the pull only where the critic agrees the demonstration is better. On, the replay stores
    /// one more field (the demonstration flag).
    pub demo_bc: f32,
    /// Apply [`MaddpgConfig::demo_bc`] only where the critic values the demonstrated action
    /// above the actor's (Nair et al.'s Q filter) (default: true). Off, every demonstration row
    /// of the minibatch is cloned (TD3+BC's unfiltered term): for critics that over-estimate
    /// the actors' own actions, which switches the filtered term off where it is needed.
    pub demo_q_filter: bool,
    /// Exploration noise (default: Gaussian σ = 0.1, no decay).
    pub noise: NoiseConfig,
    /// Centralised (MADDPG) or local (independent DDPG) critics (default: Centralised).
    pub critic: CriticInput,
    /// Two critics, minimum in the target (TD3/MATD3) (default: false).
    pub twin_critics: bool,
    /// Target policy smoothing σ, 0 = off (default: 0; TD3: 0.2, Fujimoto et al.).
    pub target_noise: f32,
    /// Clip of the smoothing noise (default: 0.5; TD3 `noise_clip`).
    pub target_noise_clip: f32,
    /// Run the agents' updates of one round in parallel on rayon's pool (default: true). The
    /// results are bitwise the same either way and for any number of threads; only the wall
    /// time changes.
    pub parallel_updates: bool,
    /// Seed of network init, exploration and replay sampling (default: 1).
    pub seed: u64,
}

impl Default for MaddpgConfig {
    fn default() -> Self {
        Self {
            gamma: 0.95,
            tau: 0.01,
            actor_lr: 1e-2,
            critic_lr: 1e-2,
            batch_size: 1024,
            buffer_capacity: 1_000_000,
            learning_starts: 1024 * 25,
            random_warmup: false,
            update_every: 100,
            gradient_steps: 1,
            policy_delay: 1,
            hidden: vec![64, 64],
            activation: Activation::Relu,
            max_grad_norm: 0.5,
            actor_reg: 0.0,
            normalise_q: false,
            demo_bc: 0.0,
            demo_q_filter: true,
            noise: NoiseConfig::default(),
            critic: CriticInput::Centralised,
            twin_critics: false,
            target_noise: 0.0,
            target_noise_clip: 0.5,
            parallel_updates: true,
            seed: 1,
        }
    }
}

impl MaddpgConfig {
    /// CleanRL `ddpg_continuous_action.py` defaults (γ 0.99, τ 0.005, lr 3e-4, batch 256,
    /// [256, 256] ReLU, σ 0.1, policy_frequency 2, one update per step, no clipping, random
    /// warm-up), with `learning_starts` lowered from 25 000 to 1 000 so that it fits a 20k-step
    /// budget.
    pub fn ddpg() -> Self {
        Self {
            gamma: 0.99,
            tau: 0.005,
            actor_lr: 3e-4,
            critic_lr: 3e-4,
            batch_size: 256,
            learning_starts: 1_000,
            random_warmup: true,
            update_every: 1,
            gradient_steps: 1,
            policy_delay: 2,
            hidden: vec![256, 256],
            max_grad_norm: 0.0,
            ..Self::default()
        }
    }
    /// CleanRL `td3_continuous_action.py` defaults: [`MaddpgConfig::ddpg`] plus twin critics and
    /// target smoothing σ 0.2 clipped at 0.5.
    pub fn td3() -> Self {
        Self {
            twin_critics: true,
            target_noise: 0.2,
            target_noise_clip: 0.5,
            ..Self::ddpg()
        }
    }

    fn validate(&self) -> Result<()> {
        let c = "MaddpgConfig";
        if !(0.0..=1.0).contains(&self.gamma) {
            return Err(bad_config(c, "gamma", self.gamma, "must be in [0, 1]"));
        }
        if !(self.tau > 0.0 && self.tau <= 1.0) {
            return Err(bad_config(c, "tau", self.tau, "must be in (0, 1]"));
        }
        if !(self.actor_lr >= 0.0 && self.critic_lr >= 0.0) {
            return Err(bad_config(
                c,
                "actor_lr/critic_lr",
                self.actor_lr,
                "must be >= 0",
            ));
        }
        if self.batch_size == 0 {
            return Err(bad_config(c, "batch_size", 0, "must be > 0"));
        }
        if self.buffer_capacity == 0 {
            return Err(bad_config(c, "buffer_capacity", 0, "must be > 0"));
        }
        if self.update_every == 0 || self.policy_delay == 0 || self.gradient_steps == 0 {
            return Err(bad_config(
                c,
                "update_every/policy_delay/gradient_steps",
                format!(
                    "{}/{}/{}",
                    self.update_every, self.policy_delay, self.gradient_steps
                ),
                "must be > 0",
            ));
        }
        if !(self.actor_reg >= 0.0) {
            return Err(bad_config(c, "actor_reg", self.actor_reg, "must be >= 0"));
        }
        if !(self.demo_bc >= 0.0 && self.demo_bc.is_finite()) {
            return Err(bad_config(
                c,
                "demo_bc",
                self.demo_bc,
                "must be finite and >= 0",
            ));
        }
        if !(self.max_grad_norm >= 0.0) {
            return Err(bad_config(
                c,
                "max_grad_norm",
                self.max_grad_norm,
                "must be >= 0",
            ));
        }
        if !(self.target_noise >= 0.0 && self.target_noise_clip >= 0.0) {
            return Err(bad_config(
                c,
                "target_noise",
                self.target_noise,
                "must be >= 0",
            ));
        }
        Ok(())
    }
}

/// One experience step of the whole team, as handed to [`Maddpg::observe`]. Actions are the
/// env-scale actions that were executed.
#[derive(Clone, Copy, Debug)]
pub struct Transition<'a> {
    /// Observations the agents acted on.
    pub obs: &'a [Vec<f32>],
    /// Executed actions (inside each agent's box).
    pub actions: &'a [Vec<f32>],
    /// Per-agent rewards.
    pub rewards: &'a [f32],
    /// Next observations (the final observation if the episode just ended).
    pub next_obs: &'a [Vec<f32>],
    /// Global state before the step.
    pub state: &'a [f32],
    /// Global state after the step.
    pub next_state: &'a [f32],
    /// The MDP ended (no bootstrap). Truncation is not termination.
    pub terminated: bool,
    /// The episode ended for any reason (resets noise; counts episodes).
    pub episode_end: bool,
    /// The actions came from a demonstrator, not from the actors (the behaviour-cloning term
    /// of [`MaddpgConfig::demo_bc`] uses these transitions; ignored when it is 0).
    pub demo: bool,
}

struct AgentNets {
    actor: Box<dyn Network>,
    actor_target: Box<dyn Network>,
    critics: Vec<Box<dyn Network>>,
    critic_targets: Vec<Box<dyn Network>>,
    actor_opt: Adam,
    critic_opts: Vec<Adam>,
    /// Gradient buffers, laid out like θ (zeroed after every step).
    actor_grad: Vec<f32>,
    critic_grads: Vec<Vec<f32>>,
    noise: Noise,
    space: BoxSpace,
    obs_dim: usize,
    act_dim: usize,
    /// This agent's update buffers (per agent, so agents update in parallel).
    w: AgentScratch,
}

/// One agent's buffers of an update (kept to avoid allocation).
#[derive(Default)]
struct AgentScratch {
    rew: Vec<f32>,
    mu: Vec<f32>,
    x: Vec<f32>,
    x_next: Vec<f32>,
    q: Vec<f32>,
    q_next: Vec<f32>,
    y: Vec<f32>,
    g: Vec<f32>,
    g_mu: Vec<f32>,
    /// The minibatch rows that are demonstrations (with `demo_bc`).
    demo_rows: Vec<usize>,
    /// Those rows of the critic input `x` (s, a_replay), gathered.
    x_demo: Vec<f32>,
    /// Q(s, a_replay) on those rows, for the behaviour-cloning filter.
    q_demo: Vec<f32>,
}

/// The minibatch of one update, shared (read-only) by every agent's update.
#[derive(Default)]
struct Scratch {
    idx: Vec<usize>,
    obs: Vec<Vec<f32>>,
    next_obs: Vec<Vec<f32>>,
    act: Vec<Vec<f32>>,
    next_act: Vec<Vec<f32>>,
    state: Vec<f32>,
    next_state: Vec<f32>,
    term: Vec<f32>,
    /// The minibatch's demonstration flags (1 = demonstration; only with `demo_bc`).
    demo: Vec<f32>,
    unit: Vec<f32>,
}

/// The DDPG/TD3/MADDPG/MATD3 learner. See the module docs.
pub struct Maddpg {
    cfg: MaddpgConfig,
    spec: ParallelEnvSpec,
    agents: Vec<AgentNets>,
    replay: ReplayBuffer,
    rng: ChaCha8Rng,
    env_steps: u64,
    episodes: u64,
    updates: u64,
    s: Scratch,
}

/// DDPG is MADDPG with one agent (see the module docs).
pub type Ddpg = Maddpg;

fn critic_in_dim(cfg: &MaddpgConfig, spec: &ParallelEnvSpec, i: usize) -> usize {
    match cfg.critic {
        CriticInput::Centralised => {
            spec.state_dim
                + spec
                    .agents
                    .iter()
                    .map(|a| a.action_space.dim())
                    .sum::<usize>()
        }
        CriticInput::Local => spec.agents[i].obs_dim + spec.agents[i].action_space.dim(),
    }
}

impl Maddpg {
    /// Builds the learner with vt-nets MLP actors (tanh output) and critics from `cfg.hidden`,
    /// PyTorch default initialisation ([`vt_nets::WeightInit::Torch`]).
    pub fn new(cfg: MaddpgConfig, spec: &ParallelEnvSpec) -> Result<Self> {
        cfg.validate()?;
        let mut actors: Vec<Box<dyn Network>> = Vec::new();
        let mut critics: Vec<Vec<Box<dyn Network>>> = Vec::new();
        let mlp = |i: usize, o: usize, out: Activation, seed: u64| -> Result<Box<dyn Network>> {
            let m = MlpConfig {
                in_dim: i,
                out_dim: o,
                hidden: cfg.hidden.clone(),
                activation: cfg.activation,
                output_activation: out,
                ..MlpConfig::default()
            }
            .build::<f32>(seed)?;
            Ok(Box::new(m))
        };
        for (i, a) in spec.agents.iter().enumerate() {
            let seed = cfg.seed.wrapping_mul(1000).wrapping_add(10 * i as u64);
            actors.push(mlp(
                a.obs_dim,
                a.action_space.dim(),
                Activation::Tanh,
                seed,
            )?);
            let n_critics = if cfg.twin_critics { 2 } else { 1 };
            critics.push(
                (0..n_critics)
                    .map(|k| {
                        mlp(
                            critic_in_dim(&cfg, spec, i),
                            1,
                            Activation::Identity,
                            seed + 1 + k as u64,
                        )
                    })
                    .collect::<Result<_>>()?,
            );
        }
        Self::with_networks(cfg, spec, actors, critics)
    }

    /// Builds the learner around caller-supplied vt-nets networks: `actors[i]` maps agent i's
    /// observation to its normalised action (outputs are clamped to [-1, 1]; use a tanh head,
    /// e.g. [`vt_nets::ActorConfig`] or [`vt_nets::FusionActorConfig`]); `critics[i]` holds one
    /// (two with `twin_critics`) networks mapping the critic input (see
    /// [`Maddpg::critic_input_dim`]) to one value. Network types may differ between agents.
    pub fn with_networks(
        cfg: MaddpgConfig,
        spec: &ParallelEnvSpec,
        actors: Vec<Box<dyn Network>>,
        critics: Vec<Vec<Box<dyn Network>>>,
    ) -> Result<Self> {
        cfg.validate()?;
        let n = spec.agents.len();
        vt_nets::check_len("actors", actors.len(), 1, n)?;
        vt_nets::check_len("critics", critics.len(), 1, n)?;
        let n_critics = if cfg.twin_critics { 2 } else { 1 };
        let adam = |lr: f32, n: usize| -> Result<Adam> {
            Ok(AdamConfig {
                lr: lr as f64,
                max_grad_norm: (cfg.max_grad_norm > 0.0).then_some(cfg.max_grad_norm as f64),
                ..AdamConfig::default()
            }
            .build::<f32>(n)?)
        };
        let mut agents = Vec::new();
        for (i, (actor, cs)) in actors.into_iter().zip(critics).enumerate() {
            let a = &spec.agents[i];
            vt_nets::check_len("actor input", actor.in_dim(), 1, a.obs_dim)?;
            vt_nets::check_len("actor output", actor.out_dim(), 1, a.action_space.dim())?;
            vt_nets::check_len("critics per agent", cs.len(), 1, n_critics)?;
            for c in &cs {
                vt_nets::check_len("critic input", c.in_dim(), 1, critic_in_dim(&cfg, spec, i))?;
                vt_nets::check_len("critic output", c.out_dim(), 1, 1)?;
            }
            let actor_opt = adam(cfg.actor_lr, actor.num_params())?;
            let critic_opts = cs
                .iter()
                .map(|c| adam(cfg.critic_lr, c.num_params()))
                .collect::<Result<_>>()?;
            agents.push(AgentNets {
                actor_target: actor.box_clone(),
                critic_targets: cs.iter().map(|c| c.box_clone()).collect(),
                actor_grad: vec![0.0; actor.num_params()],
                critic_grads: cs.iter().map(|c| vec![0.0; c.num_params()]).collect(),
                actor,
                critics: cs,
                actor_opt,
                critic_opts,
                noise: cfg.noise.build(a.action_space.dim())?,
                space: a.action_space.clone(),
                obs_dim: a.obs_dim,
                act_dim: a.action_space.dim(),
                w: AgentScratch::default(),
            });
        }
        let mut widths = Vec::new();
        for a in &spec.agents {
            widths.extend([a.obs_dim, a.action_space.dim(), 1, a.obs_dim]);
        }
        widths.extend([spec.state_dim, spec.state_dim, 1]);
        if cfg.demo_bc > 0.0 {
            widths.push(1);
        }
        let replay = ReplayBuffer::new(cfg.buffer_capacity, &widths, cfg.seed ^ 0x7265706c6179)?;
        Ok(Self {
            rng: ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x6578706c6f7265),
            cfg,
            spec: spec.clone(),
            agents,
            replay,
            env_steps: 0,
            episodes: 0,
            updates: 0,
            s: Scratch::default(),
        })
    }

    /// The config.
    pub fn config(&self) -> &MaddpgConfig {
        &self.cfg
    }
    /// Critic input width of agent i.
    pub fn critic_input_dim(&self, i: usize) -> usize {
        critic_in_dim(&self.cfg, &self.spec, i)
    }
    /// Completed episodes observed.
    pub fn episodes(&self) -> u64 {
        self.episodes
    }
    /// Critic updates done.
    pub fn updates(&self) -> u64 {
        self.updates
    }
    /// Floating-point operations of one update round (one gradient step of every agent), from
    /// the networks' [`Network::flops_per_sample`], averaged over the policy delay; `None` if
    /// a network does not count them. Per agent and sample: the target actor's forward, each
    /// target critic's forward and each critic's training step, and every `policy_delay`
    /// rounds the actor's training step with its critic's forward (twice with `demo_bc`: the
    /// Q filter) and its backward to the action only (counted as half a backward). Adam and
    /// the soft updates (a few operations per parameter, not per sample) are left out. Why:
    /// the round's time against its arithmetic says how far the learner is from the machine's
    /// floating-point rate (`vt-magic bench-train`).
    pub fn update_flops(&self) -> Option<f64> {
        let b = self.cfg.batch_size as f64;
        let delay = self.cfg.policy_delay.max(1) as f64;
        let mut total = 0.0;
        for a in &self.agents {
            let actor = a.actor.flops_per_sample()?;
            let critic = a.critics.first()?.flops_per_sample()?;
            let nc = a.critics.len() as f64;
            let critic_fwds = if self.cfg.demo_bc > 0.0 { 2.0 } else { 1.0 };
            let per_sample = actor.forward as f64
                + nc * (critic.forward + critic.training()) as f64
                + (actor.training() as f64
                    + critic_fwds * critic.forward as f64
                    + 0.5 * critic.backward as f64)
                    / delay;
            total += b * per_sample;
        }
        Some(total)
    }
    /// Agent i's actor.
    pub fn actor(&self, i: usize) -> &dyn Network {
        self.agents[i].actor.as_ref()
    }
    /// Agent i's critic k and its target (tests of the target update).
    pub fn critic_and_target(&self, i: usize, k: usize) -> (&dyn Network, &dyn Network) {
        (
            self.agents[i].critics[k].as_ref(),
            self.agents[i].critic_targets[k].as_ref(),
        )
    }
    /// The replay buffer.
    pub fn replay(&self) -> &ReplayBuffer {
        &self.replay
    }
    /// Resets per-episode exploration state (OU noise). Call at every env reset.
    pub fn episode_start(&mut self) {
        for a in &mut self.agents {
            a.noise.reset();
        }
    }

    /// Stores one team transition and runs the update rounds the cadence calls for.
    pub fn observe(&mut self, t: &Transition<'_>) -> Result<Option<UpdateStats>> {
        let n = self.agents.len();
        vt_nets::check_len("transition obs", t.obs.len(), 1, n)?;
        vt_nets::check_len("transition actions", t.actions.len(), 1, n)?;
        vt_nets::check_len("transition rewards", t.rewards.len(), 1, n)?;
        vt_nets::check_len("transition next_obs", t.next_obs.len(), 1, n)?;
        vt_nets::check_len("transition state", t.state.len(), 1, self.spec.state_dim)?;
        vt_nets::check_len(
            "transition next_state",
            t.next_state.len(),
            1,
            self.spec.state_dim,
        )?;
        for (i, a) in self.agents.iter().enumerate() {
            vt_nets::check_len("transition action", t.actions[i].len(), 1, a.act_dim)?;
        }
        let mut unit = std::mem::take(&mut self.s.unit);
        for (i, a) in self.agents.iter().enumerate() {
            unit.clear();
            for (k, v) in t.actions[i].iter().enumerate() {
                let (l, h) = (a.space.low[k], a.space.high[k]);
                let u = if h > l {
                    2.0 * (v - l) / (h - l) - 1.0
                } else {
                    0.0
                };
                unit.push(u.clamp(-1.0, 1.0));
            }
            self.replay.write(4 * i, &t.obs[i])?;
            self.replay.write(4 * i + 1, &unit)?;
            self.replay.write(4 * i + 2, &[t.rewards[i]])?;
            self.replay.write(4 * i + 3, &t.next_obs[i])?;
        }
        self.s.unit = unit;
        self.replay.write(4 * n, t.state)?;
        self.replay.write(4 * n + 1, t.next_state)?;
        self.replay
            .write(4 * n + 2, &[if t.terminated { 1.0 } else { 0.0 }])?;
        if self.cfg.demo_bc > 0.0 {
            self.replay
                .write(4 * n + 3, &[if t.demo { 1.0 } else { 0.0 }])?;
        }
        self.replay.commit();
        self.env_steps += 1;
        if t.episode_end {
            self.episodes += 1;
        }
        if self.env_steps >= self.cfg.learning_starts
            && self.env_steps % self.cfg.update_every == 0
            && self.replay.len() >= self.cfg.batch_size.min(self.replay.capacity())
        {
            let mut stats = UpdateStats::default();
            for _ in 0..self.cfg.gradient_steps {
                stats = self.update()?;
            }
            return Ok(Some(stats));
        }
        Ok(None)
    }

    /// One gradient step for every agent on one shared minibatch: sample, target actions, then
    /// each agent's critic and actor update. Given the minibatch and the target actions, the
    /// agents' updates are independent (agent i's actor is judged by agent i's critic; the other
    /// agents' actions come from the replay), so with `parallel_updates` they run on rayon's
    /// pool; each computes exactly what it would sequentially, so results do not depend on the
    /// number of threads.
    fn update(&mut self) -> Result<UpdateStats> {
        let n = self.agents.len();
        let b = self.cfg.batch_size;
        let nf = 4 * n;
        // Sample and gather.
        let mut idx = std::mem::take(&mut self.s.idx);
        self.replay.sample_indices(b, &mut idx);
        self.s.obs.resize(n, Vec::new());
        self.s.next_obs.resize(n, Vec::new());
        self.s.act.resize(n, Vec::new());
        self.s.next_act.resize(n, Vec::new());
        for (i, a) in self.agents.iter_mut().enumerate() {
            self.s.obs[i].resize(b * a.obs_dim, 0.0);
            self.s.next_obs[i].resize(b * a.obs_dim, 0.0);
            self.s.act[i].resize(b * a.act_dim, 0.0);
            self.s.next_act[i].resize(b * a.act_dim, 0.0);
            a.w.rew.resize(b, 0.0);
            self.replay.gather(4 * i, &idx, &mut self.s.obs[i])?;
            self.replay.gather(4 * i + 1, &idx, &mut self.s.act[i])?;
            self.replay.gather(4 * i + 2, &idx, &mut a.w.rew)?;
            self.replay
                .gather(4 * i + 3, &idx, &mut self.s.next_obs[i])?;
        }
        let sd = self.spec.state_dim;
        self.s.state.resize(b * sd, 0.0);
        self.s.next_state.resize(b * sd, 0.0);
        self.s.term.resize(b, 0.0);
        self.replay.gather(nf, &idx, &mut self.s.state)?;
        self.replay.gather(nf + 1, &idx, &mut self.s.next_state)?;
        self.replay.gather(nf + 2, &idx, &mut self.s.term)?;
        if self.cfg.demo_bc > 0.0 {
            self.s.demo.resize(b, 0.0);
            self.replay.gather(nf + 3, &idx, &mut self.s.demo)?;
        }
        self.s.idx = idx;
        // Target actions: the agents' forward passes are independent, so with
        // `parallel_updates` they run on rayon's pool (five fusion actors at batch 256 were
        // ~a quarter of a grasp round, one after the other); then the TD3 smoothing,
        // sequentially: its noise comes from the learner's one generator in agent order.
        let (agents, s) = (&self.agents, &mut self.s);
        let forward = |((a, x), y): ((&AgentNets, &Vec<f32>), &mut Vec<f32>)| {
            a.actor_target.forward_into(x, b, y)
        };
        if self.cfg.parallel_updates && n > 1 {
            use rayon::prelude::*;
            agents
                .par_iter()
                .zip(s.next_obs.par_iter())
                .zip(s.next_act.par_iter_mut())
                .try_for_each(forward)?;
        } else {
            agents
                .iter()
                .zip(s.next_obs.iter())
                .zip(s.next_act.iter_mut())
                .try_for_each(forward)?;
        }
        for act in &mut self.s.next_act {
            for v in act.iter_mut() {
                if self.cfg.target_noise > 0.0 {
                    let z: f32 = self.rng.sample(StandardNormal);
                    let c = self.cfg.target_noise_clip;
                    *v += (z * self.cfg.target_noise).clamp(-c, c);
                }
                *v = v.clamp(-1.0, 1.0);
            }
        }
        self.updates += 1;
        let actor_step = self.updates % self.cfg.policy_delay == 0;
        let ctx = UpdateCtx {
            cfg: &self.cfg,
            spec: &self.spec,
            s: &self.s,
            actor_step,
        };
        let run = |(i, ag): (usize, &mut AgentNets)| ctx.agent(i, ag);
        let losses: Vec<Result<AgentLosses>> = if self.cfg.parallel_updates && n > 1 {
            use rayon::prelude::*;
            self.agents.par_iter_mut().enumerate().map(run).collect()
        } else {
            self.agents.iter_mut().enumerate().map(run).collect()
        };
        // Summed in agent order, as a sequential loop would.
        let mut critic_loss_sum = 0.0f32;
        let mut actor_loss_sum = 0.0f32;
        for l in losses {
            let l = l?;
            for c in &l.critic[..l.n_critics] {
                critic_loss_sum += c;
            }
            actor_loss_sum -= l.q_mean;
            if !critic_loss_sum.is_finite() {
                return Err(MarlError::NonFinite {
                    algo: "maddpg",
                    what: "critic loss",
                    update: self.updates,
                });
            }
        }
        Ok(UpdateStats {
            updates: self.updates,
            values: vec![
                ("critic_loss", critic_loss_sum / n as f32),
                ("actor_loss", actor_loss_sum / n as f32),
            ],
        })
    }

    fn save_inner(&self, include_replay: bool) -> Result<Checkpoint> {
        let mut c = Checkpoint::new("maddpg");
        c.put_config(&self.cfg)?;
        c.put_meta("env_steps", self.env_steps);
        c.put_meta("episodes", self.episodes);
        c.put_meta("updates", self.updates);
        c.put_rng("rng", &self.rng);
        c.put_rng("replay.rng", self.replay.rng());
        for (i, a) in self.agents.iter().enumerate() {
            let p = format!("agent{i}");
            c.put(format!("{p}.actor"), a.actor.params().as_slice());
            c.put(
                format!("{p}.actor_target"),
                a.actor_target.params().as_slice(),
            );
            c.put_adam(&format!("{p}.actor_adam"), &a.actor_opt);
            for k in 0..a.critics.len() {
                c.put(format!("{p}.critic{k}"), a.critics[k].params().as_slice());
                c.put(
                    format!("{p}.critic{k}_target"),
                    a.critic_targets[k].params().as_slice(),
                );
                c.put_adam(&format!("{p}.critic{k}_adam"), &a.critic_opts[k]);
            }
            c.put(format!("{p}.noise.x"), &a.noise.x);
            c.put_meta(&format!("{p}.noise.steps"), a.noise.steps);
        }
        c.put_meta("replay.included", include_replay);
        if include_replay {
            c.put_meta("replay.len", self.replay.len());
            c.put_meta("replay.pos", self.replay.write_pos());
            // Only the filled rows: a buffer sized for a whole run is mostly empty at its
            // early checkpoints (a 150 000-step grasp replay wrote 2.4 GB of zeros).
            let len = self.replay.len();
            for (k, w) in self.replay.widths().iter().enumerate() {
                c.put(format!("replay.field{k}"), &self.replay.raw(k)[..len * w]);
            }
        }
        Ok(c)
    }
}

/// One agent's losses in an update: its critics' mean squared errors and the mean Q of its
/// actor's actions (0 when the actor did not step).
struct AgentLosses {
    critic: [f32; 2],
    n_critics: usize,
    q_mean: f32,
}

/// What every agent's update reads: the config, the spec and the shared minibatch.
struct UpdateCtx<'a> {
    cfg: &'a MaddpgConfig,
    spec: &'a ParallelEnvSpec,
    s: &'a Scratch,
    actor_step: bool,
}

impl UpdateCtx<'_> {
    /// Fills `x` with agent i's critic input rows for the minibatch: next-step or current, with
    /// agent i's action replaced by `mu` if given.
    fn critic_input(&self, i: usize, next: bool, mu: Option<&[f32]>, x: &mut Vec<f32>) {
        let s = self.s;
        let b = s.idx.len();
        let acts = if next { &s.next_act } else { &s.act };
        let d = critic_in_dim(self.cfg, self.spec, i);
        x.resize(b * d, 0.0);
        for r in 0..b {
            let row = &mut x[r * d..(r + 1) * d];
            let mut k = 0;
            let mut put = |src: &[f32]| {
                row[k..k + src.len()].copy_from_slice(src);
                k += src.len();
            };
            match self.cfg.critic {
                CriticInput::Centralised => {
                    let sd = self.spec.state_dim;
                    let st = if next { &s.next_state } else { &s.state };
                    put(&st[r * sd..(r + 1) * sd]);
                    for (j, a) in self.spec.agents.iter().enumerate() {
                        let ad = a.action_space.dim();
                        let src = match mu {
                            Some(m) if j == i => m,
                            _ => &acts[j],
                        };
                        put(&src[r * ad..(r + 1) * ad]);
                    }
                }
                CriticInput::Local => {
                    let a = &self.spec.agents[i];
                    let (od, ad) = (a.obs_dim, a.action_space.dim());
                    let o = if next { &s.next_obs[i] } else { &s.obs[i] };
                    put(&o[r * od..(r + 1) * od]);
                    put(&mu.unwrap_or(&acts[i])[r * ad..(r + 1) * ad]);
                }
            }
        }
    }

    /// Agent i's critic regression and (on actor steps) actor update and target soft updates.
    fn agent(&self, i: usize, ag: &mut AgentNets) -> Result<AgentLosses> {
        let cfg = self.cfg;
        let b = cfg.batch_size;
        let mut w = std::mem::take(&mut ag.w);
        let mut out = AgentLosses {
            critic: [0.0; 2],
            n_critics: ag.critics.len().min(2),
            q_mean: 0.0,
        };
        // Targets y = r + γ(1 − terminated)·min_k Q'_k(s', μ'(o')).
        self.critic_input(i, true, None, &mut w.x_next);
        w.q_next.resize(b, 0.0);
        w.y.clear();
        w.y.resize(b, f32::INFINITY);
        for ct in ag.critic_targets.iter_mut() {
            ct.forward_into(&w.x_next, b, &mut w.q_next)?;
            for (y, q) in w.y.iter_mut().zip(&w.q_next) {
                *y = y.min(*q);
            }
        }
        for r in 0..b {
            w.y[r] = w.rew[r] + cfg.gamma * (1.0 - self.s.term[r]) * w.y[r];
        }
        // Critic regression.
        self.critic_input(i, false, None, &mut w.x);
        w.q.resize(b, 0.0);
        w.g.resize(b, 0.0);
        for (k, ((c, opt), grad)) in ag
            .critics
            .iter_mut()
            .zip(ag.critic_opts.iter_mut())
            .zip(ag.critic_grads.iter_mut())
            .enumerate()
        {
            c.forward_train(&w.x, b, &mut w.q)?;
            let mut loss = 0.0f32;
            for r in 0..b {
                let e = w.q[r] - w.y[r];
                loss += e * e;
                w.g[r] = 2.0 * e / b as f32;
            }
            if k < 2 {
                out.critic[k] = loss / b as f32;
            }
            c.backward(&w.g, Some(grad), None)?;
            opt.step(c.params_mut(), grad)?;
            grad.fill(0.0);
        }
        if self.actor_step {
            let (od, ad) = (ag.obs_dim, ag.act_dim);
            w.mu.resize(b * ad, 0.0);
            ag.actor.forward_train(&self.s.obs[i], b, &mut w.mu)?;
            for v in w.mu.iter_mut() {
                *v = v.clamp(-1.0, 1.0);
            }
            if cfg.demo_bc > 0.0 {
                w.demo_rows.clear();
                w.demo_rows.extend((0..b).filter(|&r| self.s.demo[r] > 0.5));
                if cfg.demo_q_filter && !w.demo_rows.is_empty() {
                    // Q(s, a_replay) by the critic as just updated (w.x: the replay's
                    // actions), on the demonstration rows only: the filter reads no other
                    // (a sixth or less of a grasp minibatch; the whole batch's forward was
                    // ~9 % of the critics' work in an update round).
                    let (d, nd) = (w.x.len() / b, w.demo_rows.len());
                    w.x_demo.clear();
                    for &r in &w.demo_rows {
                        w.x_demo.extend_from_slice(&w.x[r * d..(r + 1) * d]);
                    }
                    w.q_demo.resize(nd, 0.0);
                    ag.critics[0].forward_into(&w.x_demo, nd, &mut w.q_demo)?;
                }
            }
            let mut x_mu = std::mem::take(&mut w.x);
            self.critic_input(i, false, Some(&w.mu), &mut x_mu);
            w.g.clear();
            w.g.resize(b, -1.0 / b as f32);
            ag.critics[0].forward_train(&x_mu, b, &mut w.q)?;
            out.q_mean = w.q.iter().sum::<f32>() / b as f32;
            if cfg.normalise_q {
                let mean_abs = w.q.iter().map(|q| q.abs()).sum::<f32>() / b as f32;
                w.g.fill(-1.0 / (b as f32 * mean_abs.max(1e-6)));
            }
            // Only dQ/da is needed: no critic parameter gradient, and of the input gradient
            // only the columns of agent i's action.
            let col = match cfg.critic {
                CriticInput::Centralised => {
                    self.spec.state_dim
                        + self.spec.agents[..i]
                            .iter()
                            .map(|a| a.action_space.dim())
                            .sum::<usize>()
                }
                CriticInput::Local => od,
            };
            w.g_mu.resize(b * ad, 0.0);
            ag.critics[0].backward_input_cols(&w.g, col..col + ad, &mut w.g_mu)?;
            if cfg.demo_bc > 0.0 {
                // Q filter: Q(s, a_demo) > Q(s, μ(s)) (w.q_demo, w.q).
                // (With `normalise_q` the Q term is already divided by |Q|‾.)
                let q_scale = if cfg.normalise_q {
                    1.0
                } else {
                    w.q.iter().map(|q| q.abs()).sum::<f32>() / b as f32
                };
                let k = cfg.demo_bc * q_scale / b as f32;
                let a_demo = &self.s.act[i];
                for (j, &r) in w.demo_rows.iter().enumerate() {
                    if !cfg.demo_q_filter || w.q_demo[j] > w.q[r] {
                        for c in r * ad..(r + 1) * ad {
                            w.g_mu[c] += k * (w.mu[c] - a_demo[c]);
                        }
                    }
                }
            }
            if cfg.actor_reg > 0.0 {
                // d/da of c·mean(z²) with z = atanh(a): 2cz / ((1 − a²)·b·ad); the tanh head's
                // backward multiplies by 1 − a² again, leaving 2cz on z.
                let k = 2.0 * cfg.actor_reg / (b * ad) as f32;
                for (g, &a) in w.g_mu.iter_mut().zip(&w.mu) {
                    let a = a.clamp(-1.0 + 1e-6, 1.0 - 1e-6);
                    *g += k * a.atanh() / (1.0 - a * a);
                }
            }
            ag.actor.backward(&w.g_mu, Some(&mut ag.actor_grad), None)?;
            ag.actor_opt.step(ag.actor.params_mut(), &ag.actor_grad)?;
            ag.actor_grad.fill(0.0);
            w.x = x_mu;
            let tau = cfg.tau as f64;
            ag.actor_target.soft_update_from(ag.actor.as_ref(), tau)?;
            for (t, c) in ag.critic_targets.iter_mut().zip(&ag.critics) {
                t.soft_update_from(c.as_ref(), tau)?;
            }
        }
        ag.w = w;
        Ok(out)
    }
}

impl Learner for Maddpg {
    fn algo(&self) -> &'static str {
        "maddpg"
    }
    fn env_steps(&self) -> u64 {
        self.env_steps
    }
    fn save(&self, path: &Path, include_replay: bool) -> Result<()> {
        self.save_inner(include_replay)?.save(path)
    }
    fn load(&mut self, path: &Path) -> Result<()> {
        let c = Checkpoint::load(path, "maddpg")?;
        // Validate everything before mutating anything.
        for (i, a) in self.agents.iter().enumerate() {
            let p = format!("agent{i}");
            c.get(&format!("{p}.actor"), a.actor.num_params())?;
            c.get(&format!("{p}.actor_adam.m"), a.actor.num_params())?;
            for k in 0..a.critics.len() {
                c.get(&format!("{p}.critic{k}"), a.critics[k].num_params())?;
                c.get(&format!("{p}.critic{k}_target"), a.critics[k].num_params())?;
                c.get(&format!("{p}.critic{k}_adam.m"), a.critics[k].num_params())?;
            }
        }
        let include_replay: bool = c.meta_parse("replay.included")?;
        let mut replay_data = Vec::new();
        if include_replay {
            let len: usize = c.meta_parse("replay.len")?;
            if len > self.replay.capacity() {
                return Err(MarlError::Checkpoint {
                    path: path.to_path_buf(),
                    element: "replay.len".into(),
                    problem: format!(
                        "{len} rows do not fit this learner's replay of {}",
                        self.replay.capacity()
                    ),
                });
            }
            for (k, w) in self.replay.widths().iter().enumerate() {
                let mut d = c.get(&format!("replay.field{k}"), w * len)?.to_vec();
                d.resize(w * self.replay.capacity(), 0.0);
                replay_data.push(d);
            }
        }
        let rng = c.get_rng("rng")?;
        let replay_rng = c.get_rng("replay.rng")?;
        for (i, a) in self.agents.iter_mut().enumerate() {
            let p = format!("agent{i}");
            c.get_params(&format!("{p}.actor"), a.actor.as_mut())?;
            c.get_params(&format!("{p}.actor_target"), a.actor_target.as_mut())?;
            c.get_adam(&format!("{p}.actor_adam"), &mut a.actor_opt)?;
            for k in 0..a.critics.len() {
                c.get_params(&format!("{p}.critic{k}"), a.critics[k].as_mut())?;
                c.get_params(
                    &format!("{p}.critic{k}_target"),
                    a.critic_targets[k].as_mut(),
                )?;
                c.get_adam(&format!("{p}.critic{k}_adam"), &mut a.critic_opts[k])?;
                a.critic_grads[k].fill(0.0);
            }
            a.actor_grad.fill(0.0);
            let n = a.noise.x.len();
            a.noise
                .x
                .copy_from_slice(c.get(&format!("{p}.noise.x"), n)?);
            a.noise.steps = c.meta_parse(&format!("{p}.noise.steps"))?;
        }
        if include_replay {
            let len = c.meta_parse("replay.len")?;
            let pos = c.meta_parse("replay.pos")?;
            self.replay.restore(replay_data, len, pos, replay_rng)?;
        } else {
            self.replay.set_rng(replay_rng);
        }
        self.rng = rng;
        self.env_steps = c.meta_parse("env_steps")?;
        self.episodes = c.meta_parse("episodes")?;
        self.updates = c.meta_parse("updates")?;
        Ok(())
    }
}

impl MultiAgent for Maddpg {
    fn n_agents(&self) -> usize {
        self.agents.len()
    }
    fn act_all(&mut self, obs: &[Vec<f32>], mode: Mode, actions: &mut [Vec<f32>]) -> Result<()> {
        let n = self.agents.len();
        vt_nets::check_len("obs", obs.len(), 1, n)?;
        vt_nets::check_len("actions", actions.len(), 1, n)?;
        let warmup = mode == Mode::Explore
            && self.cfg.random_warmup
            && self.env_steps < self.cfg.learning_starts;
        let mut u = std::mem::take(&mut self.s.unit);
        for (i, a) in self.agents.iter_mut().enumerate() {
            vt_nets::check_len("agent obs", obs[i].len(), 1, a.obs_dim)?;
            vt_nets::check_len("agent action", actions[i].len(), 1, a.act_dim)?;
            u.resize(a.act_dim, 0.0);
            if warmup {
                for v in u.iter_mut() {
                    *v = self.rng.gen_range(-1.0..=1.0);
                }
            } else {
                a.actor.act(&obs[i], &mut u)?;
                if mode == Mode::Explore {
                    a.noise.add(&mut self.rng, &mut u);
                }
            }
            a.space.from_unit(&u, &mut actions[i]);
        }
        self.s.unit = u;
        Ok(())
    }
}
