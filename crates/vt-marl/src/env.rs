//! Environment APIs with Gymnasium / PettingZoo semantics.
//!
//! Why output buffers: the training loops step millions of times; `reset`/`step` write into
//! caller-owned slices so the inner loop never allocates.
//!
//! `terminated` means the MDP reached a terminal state (the value of the next state is 0, do not
//! bootstrap); `truncated` means a time limit or other external cut (bootstrap from the value of the
//! observation returned with it). After either, the caller must `reset` before stepping again; the
//! observation written by the final `step` is the true next observation (Gymnasium's
//! `final_observation`), which is what bootstrapping on truncation needs.

use serde::{Deserialize, Serialize};

use crate::error::{MarlError, Result};

/// A box-shaped continuous space `[low, high]` (Gymnasium `spaces.Box`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoxSpace {
    /// Lower bounds, one per dimension.
    pub low: Vec<f32>,
    /// Upper bounds, one per dimension.
    pub high: Vec<f32>,
}

impl BoxSpace {
    /// The symmetric box `[-bound, bound]^dim`.
    pub fn symmetric(dim: usize, bound: f32) -> Self {
        Self {
            low: vec![-bound; dim],
            high: vec![bound; dim],
        }
    }
    /// Number of dimensions.
    pub fn dim(&self) -> usize {
        self.low.len()
    }
    /// Whether `x` lies inside the box (inclusive).
    pub fn contains(&self, x: &[f32]) -> bool {
        x.len() == self.dim()
            && x.iter()
                .zip(self.low.iter().zip(&self.high))
                .all(|(v, (l, h))| *v >= *l && *v <= *h)
    }
    /// Maps `u ∈ [-1, 1]^dim` to the box: `low + (u + 1)/2 · (high − low)` (CleanRL's
    /// `action_scale`/`action_bias`).
    pub fn from_unit(&self, u: &[f32], out: &mut [f32]) {
        for i in 0..out.len() {
            let (l, h) = (self.low[i], self.high[i]);
            out[i] = l + (u[i].clamp(-1.0, 1.0) + 1.0) * 0.5 * (h - l);
        }
    }
}

/// What a single-agent environment looks like.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EnvSpec {
    /// Environment id, e.g. `"Pendulum-v1"`.
    pub name: String,
    /// Observation length.
    pub obs_dim: usize,
    /// Action space; actions outside it are clipped by the env (Gymnasium's Pendulum does this).
    pub action_space: BoxSpace,
    /// Time limit in steps after which `truncated` is set (Gymnasium `max_episode_steps`).
    pub max_episode_steps: Option<usize>,
}

/// What one step returned besides the observation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// Scalar reward.
    pub reward: f32,
    /// The MDP ended (do not bootstrap).
    pub terminated: bool,
    /// The episode was cut by a time limit (bootstrap from the returned observation).
    pub truncated: bool,
}

impl Step {
    /// True if the episode is over for either reason.
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// A single-agent environment (Gymnasium `Env`).
pub trait Env: Send {
    /// Static description.
    fn spec(&self) -> &EnvSpec;
    /// Starts an episode. `Some(seed)` reseeds the env's generator (Gymnasium `reset(seed=..)`), `None`
    /// continues it. Writes the first observation into `obs` (length `obs_dim`).
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<()>;
    /// Applies `action` (length `action_space.dim()`), writes the next observation into `obs`.
    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> Result<Step>;
}

/// One agent of a parallel multi-agent environment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AgentSpec {
    /// Agent name (PettingZoo's agent id), e.g. `"thumb"`.
    pub name: String,
    /// Observation length of this agent.
    pub obs_dim: usize,
    /// Action space of this agent.
    pub action_space: BoxSpace,
}

/// What a parallel multi-agent environment looks like.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParallelEnvSpec {
    /// Environment id.
    pub name: String,
    /// The agents, in the fixed order used by every per-agent slice.
    pub agents: Vec<AgentSpec>,
    /// Length of the global state returned by [`ParallelEnv::state`] (centralised critics).
    pub state_dim: usize,
    /// Time limit in steps.
    pub max_episode_steps: Option<usize>,
}

/// What one parallel step returned besides observations and per-agent rewards.
///
/// Agents form a fixed team (as the hand's seven agents do): the episode ends for all of them at
/// once, so `terminated`/`truncated` are shared rather than PettingZoo's per-agent dicts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParallelStep {
    /// The MDP ended for the team (do not bootstrap).
    pub terminated: bool,
    /// Time limit reached (bootstrap).
    pub truncated: bool,
}

impl ParallelStep {
    /// True if the episode is over for either reason.
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// A parallel multi-agent environment (PettingZoo `ParallelEnv`), agents keyed by their index in
/// `spec().agents`. Observation and action sizes may differ per agent.
pub trait ParallelEnv: Send {
    /// Static description.
    fn spec(&self) -> &ParallelEnvSpec;
    /// Starts an episode; `obs[i]` gets agent i's first observation (each pre-sized to its obs_dim).
    fn reset(&mut self, seed: Option<u64>, obs: &mut [Vec<f32>]) -> Result<()>;
    /// All agents act at once; writes next observations and per-agent rewards.
    fn step(
        &mut self,
        actions: &[Vec<f32>],
        obs: &mut [Vec<f32>],
        rewards: &mut [f32],
    ) -> Result<ParallelStep>;
    /// The global state (length `state_dim`) for centralised critics (PettingZoo `state()`).
    fn state(&self, out: &mut [f32]);
}

/// Allocates per-agent observation buffers of the right sizes.
pub fn obs_buffers(spec: &ParallelEnvSpec) -> Vec<Vec<f32>> {
    spec.agents.iter().map(|a| vec![0.0; a.obs_dim]).collect()
}

/// Allocates per-agent action buffers of the right sizes.
pub fn action_buffers(spec: &ParallelEnvSpec) -> Vec<Vec<f32>> {
    spec.agents
        .iter()
        .map(|a| vec![0.0; a.action_space.dim()])
        .collect()
}

/// Checks an action handed to an env: its length and that every element is finite (what
/// every [`Env::step`] / [`ParallelEnv::step`] should refuse).
pub fn validate_action(env: &str, space: &BoxSpace, action: &[f32]) -> Result<()> {
    if action.len() != space.dim() {
        return Err(MarlError::Shape {
            what: "action",
            expected: space.dim(),
            got: action.len(),
        });
    }
    if let Some((index, &value)) = action.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(MarlError::NonFiniteAction {
            env: env.to_string(),
            index,
            value,
        });
    }
    Ok(())
}

/// Presents a single-agent env as a one-agent parallel env whose `state()` is the observation,
/// so multi-agent learners (MADDPG) run unchanged on single-agent tasks.
pub struct SingleAgent<E: Env> {
    env: E,
    spec: ParallelEnvSpec,
    last_obs: Vec<f32>,
}

impl<E: Env> SingleAgent<E> {
    /// Wraps `env`; the agent is named `"agent_0"`.
    pub fn new(env: E) -> Self {
        let s = env.spec().clone();
        let spec = ParallelEnvSpec {
            name: s.name.clone(),
            agents: vec![AgentSpec {
                name: "agent_0".into(),
                obs_dim: s.obs_dim,
                action_space: s.action_space.clone(),
            }],
            state_dim: s.obs_dim,
            max_episode_steps: s.max_episode_steps,
        };
        Self {
            env,
            spec,
            last_obs: vec![0.0; s.obs_dim],
        }
    }
    /// The wrapped env.
    pub fn inner(&self) -> &E {
        &self.env
    }
}

impl<E: Env> ParallelEnv for SingleAgent<E> {
    fn spec(&self) -> &ParallelEnvSpec {
        &self.spec
    }
    fn reset(&mut self, seed: Option<u64>, obs: &mut [Vec<f32>]) -> Result<()> {
        vt_nets::check_len("obs buffers", obs.len(), 1, 1)?;
        self.env.reset(seed, &mut obs[0])?;
        self.last_obs.copy_from_slice(&obs[0]);
        Ok(())
    }
    fn step(
        &mut self,
        actions: &[Vec<f32>],
        obs: &mut [Vec<f32>],
        rewards: &mut [f32],
    ) -> Result<ParallelStep> {
        vt_nets::check_len("actions", actions.len(), 1, 1)?;
        vt_nets::check_len("obs buffers", obs.len(), 1, 1)?;
        vt_nets::check_len("rewards", rewards.len(), 1, 1)?;
        let s = self.env.step(&actions[0], &mut obs[0])?;
        self.last_obs.copy_from_slice(&obs[0]);
        rewards[0] = s.reward;
        Ok(ParallelStep {
            terminated: s.terminated,
            truncated: s.truncated,
        })
    }
    fn state(&self, out: &mut [f32]) {
        out.copy_from_slice(&self.last_obs);
    }
}

/// The other direction of [`SingleAgent`]: a parallel env seen by one centralised agent
/// (the paper's single-agent baselines SAPG/SAPPO): its observation is the parallel env's
/// global `state()`, its action every agent's action concatenated in agent order (a box over
/// their boxes), its reward the sum of the agents' rewards (docs/design.md §4: "a single agent's
/// reward is the sum of the 7 agents' rewards"). Buffers are allocated once.
pub struct TeamEnv<P: ParallelEnv> {
    env: P,
    spec: EnvSpec,
    obs: Vec<Vec<f32>>,
    actions: Vec<Vec<f32>>,
    rewards: Vec<f32>,
}

impl<P: ParallelEnv> TeamEnv<P> {
    /// Wraps `env`; the spec's name is the parallel env's with a `Team-` prefix.
    pub fn new(env: P) -> Self {
        let s = env.spec().clone();
        let mut low = Vec::new();
        let mut high = Vec::new();
        for a in &s.agents {
            low.extend_from_slice(&a.action_space.low);
            high.extend_from_slice(&a.action_space.high);
        }
        let spec = EnvSpec {
            name: format!("Team-{}", s.name),
            obs_dim: s.state_dim,
            action_space: BoxSpace { low, high },
            max_episode_steps: s.max_episode_steps,
        };
        TeamEnv {
            obs: obs_buffers(&s),
            actions: action_buffers(&s),
            rewards: vec![0.0; s.agents.len()],
            env,
            spec,
        }
    }
    /// The wrapped env.
    pub fn inner(&self) -> &P {
        &self.env
    }
}

impl<P: ParallelEnv> Env for TeamEnv<P> {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<()> {
        vt_nets::check_len("obs", obs.len(), 1, self.spec.obs_dim)?;
        self.env.reset(seed, &mut self.obs)?;
        self.env.state(obs);
        Ok(())
    }
    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> Result<Step> {
        vt_nets::check_len("action", action.len(), 1, self.spec.action_space.dim())?;
        vt_nets::check_len("obs", obs.len(), 1, self.spec.obs_dim)?;
        let mut off = 0;
        for a in &mut self.actions {
            let n = a.len();
            a.copy_from_slice(&action[off..off + n]);
            off += n;
        }
        let s = self
            .env
            .step(&self.actions, &mut self.obs, &mut self.rewards)?;
        self.env.state(obs);
        Ok(Step {
            reward: self.rewards.iter().sum(),
            terminated: s.terminated,
            truncated: s.truncated,
        })
    }
}

/// A scripted single-agent env for tests of code that takes any [`Env`]: the observation is
/// `[t/limit, x]` where `x` integrates the action; the reward is `−x²`; the episode terminates when
/// `|x| > 1` and is truncated at `limit` steps. Reset draws `x ~ U(−0.5, 0.5)` from the seed.
pub struct DummyEnv {
    spec: EnvSpec,
    t: usize,
    x: f32,
    rng: rand_chacha::ChaCha8Rng,
    live: bool,
}

impl DummyEnv {
    /// A dummy with time limit `limit` steps.
    pub fn new(limit: usize) -> Self {
        use rand::SeedableRng;
        Self {
            spec: EnvSpec {
                name: "Dummy-v0".into(),
                obs_dim: 2,
                action_space: BoxSpace::symmetric(1, 1.0),
                max_episode_steps: Some(limit),
            },
            t: 0,
            x: 0.0,
            rng: rand_chacha::ChaCha8Rng::seed_from_u64(0),
            live: false,
        }
    }
    fn write_obs(&self, obs: &mut [f32]) {
        obs[0] = self.t as f32 / self.spec.max_episode_steps.unwrap_or(1) as f32;
        obs[1] = self.x;
    }
}

impl Env for DummyEnv {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<()> {
        use rand::{Rng, SeedableRng};
        vt_nets::check_len("obs", obs.len(), 1, 2)?;
        if let Some(s) = seed {
            self.rng = rand_chacha::ChaCha8Rng::seed_from_u64(s);
        }
        self.t = 0;
        self.x = self.rng.gen_range(-0.5..0.5);
        self.live = true;
        self.write_obs(obs);
        Ok(())
    }
    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> Result<Step> {
        validate_action(&self.spec.name, &self.spec.action_space, action)?;
        vt_nets::check_len("obs", obs.len(), 1, 2)?;
        if !self.live {
            return Err(MarlError::NeedsReset {
                env: self.spec.name.clone(),
                when: "after the episode ended or before the first reset",
            });
        }
        self.x += 0.1 * action[0].clamp(-1.0, 1.0);
        self.t += 1;
        let terminated = self.x.abs() > 1.0;
        let truncated = !terminated && Some(self.t) >= self.spec.max_episode_steps;
        self.live = !(terminated || truncated);
        self.write_obs(obs);
        Ok(Step {
            reward: -self.x * self.x,
            terminated,
            truncated,
        })
    }
}

/// A scripted parallel env for tests: `n` agents, agent i has obs dim `i + 2` and action dim `i + 1`
/// (heterogeneous on purpose). Each agent's scalar `x_i` integrates the mean of its action; reward
/// `−x_i²`; the state is all `x_i` plus the step fraction; truncated at `limit`, never terminated.
pub struct DummyParallelEnv {
    spec: ParallelEnvSpec,
    x: Vec<f32>,
    t: usize,
    rng: rand_chacha::ChaCha8Rng,
    live: bool,
}

impl DummyParallelEnv {
    /// `n` heterogeneous agents, time limit `limit`.
    pub fn new(n: usize, limit: usize) -> Self {
        use rand::SeedableRng;
        let agents = (0..n)
            .map(|i| AgentSpec {
                name: format!("agent_{i}"),
                obs_dim: i + 2,
                action_space: BoxSpace::symmetric(i + 1, 1.0),
            })
            .collect();
        Self {
            spec: ParallelEnvSpec {
                name: "DummyParallel-v0".into(),
                agents,
                state_dim: n + 1,
                max_episode_steps: Some(limit),
            },
            x: vec![0.0; n],
            t: 0,
            rng: rand_chacha::ChaCha8Rng::seed_from_u64(0),
            live: false,
        }
    }
    fn write_obs(&self, obs: &mut [Vec<f32>]) {
        let frac = self.t as f32 / self.spec.max_episode_steps.unwrap_or(1) as f32;
        for (i, o) in obs.iter_mut().enumerate() {
            o.fill(frac);
            o[0] = self.x[i];
        }
    }
}

impl ParallelEnv for DummyParallelEnv {
    fn spec(&self) -> &ParallelEnvSpec {
        &self.spec
    }
    fn reset(&mut self, seed: Option<u64>, obs: &mut [Vec<f32>]) -> Result<()> {
        use rand::{Rng, SeedableRng};
        vt_nets::check_len("obs buffers", obs.len(), 1, self.x.len())?;
        if let Some(s) = seed {
            self.rng = rand_chacha::ChaCha8Rng::seed_from_u64(s);
        }
        for x in &mut self.x {
            *x = self.rng.gen_range(-0.5..0.5);
        }
        self.t = 0;
        self.live = true;
        self.write_obs(obs);
        Ok(())
    }
    fn step(
        &mut self,
        actions: &[Vec<f32>],
        obs: &mut [Vec<f32>],
        rewards: &mut [f32],
    ) -> Result<ParallelStep> {
        let n = self.x.len();
        vt_nets::check_len("actions", actions.len(), 1, n)?;
        vt_nets::check_len("rewards", rewards.len(), 1, n)?;
        for (a, spec) in actions.iter().zip(&self.spec.agents) {
            validate_action(&self.spec.name, &spec.action_space, a)?;
        }
        if !self.live {
            return Err(MarlError::NeedsReset {
                env: self.spec.name.clone(),
                when: "after the episode ended or before the first reset",
            });
        }
        for i in 0..n {
            let m = actions[i].iter().map(|v| v.clamp(-1.0, 1.0)).sum::<f32>()
                / actions[i].len() as f32;
            self.x[i] += 0.1 * m;
            rewards[i] = -self.x[i] * self.x[i];
        }
        self.t += 1;
        let truncated = Some(self.t) >= self.spec.max_episode_steps;
        self.live = !truncated;
        self.write_obs(obs);
        Ok(ParallelStep {
            terminated: false,
            truncated,
        })
    }
    fn state(&self, out: &mut [f32]) {
        out[..self.x.len()].copy_from_slice(&self.x);
        out[self.x.len()] = self.t as f32 / self.spec.max_episode_steps.unwrap_or(1) as f32;
    }
}
