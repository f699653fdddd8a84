//! The `Agent` (acts from its own observation) and `Learner` (improves from experience) traits,
//! their dummy implementations and a conformance check for agents.

use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::env::BoxSpace;
use crate::error::{MarlError, Result};

/// Whether an agent explores (noise / sampling) or acts greedily for evaluation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Exploration: noisy or sampled actions; advances the agent's generator.
    Explore,
    /// Evaluation: deterministic (mean / noiseless) actions; touches no generator.
    Eval,
}

/// Something that maps its own observation to an env-ready action (inside the action box).
pub trait Agent {
    /// Observation width it expects.
    fn obs_dim(&self) -> usize;
    /// The action box it acts in.
    fn action_space(&self) -> &BoxSpace;
    /// Writes an action for `obs` into `action`.
    fn act(&mut self, obs: &[f32], mode: Mode, action: &mut [f32]) -> Result<()>;
}

/// A team of agents acting on a parallel env, agent i from `obs[i]` only (decentralised execution).
pub trait MultiAgent {
    /// Number of agents.
    fn n_agents(&self) -> usize;
    /// Writes every agent's action.
    fn act_all(&mut self, obs: &[Vec<f32>], mode: Mode, actions: &mut [Vec<f32>]) -> Result<()>;
}

/// What update cycle a learner just ran (for logs).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct UpdateStats {
    /// Gradient updates (or policy iterations) so far.
    pub updates: u64,
    /// Named scalar diagnostics (losses, KL, step size, …).
    pub values: Vec<(&'static str, f32)>,
}

/// A learner: owns its networks, optimisers, generators and (off-policy) replay, and can save and
/// restore all of it. How experience reaches it differs by family and is an inherent method
/// (`Maddpg::observe`, `Ppo::collect`, `Npg::collect`); the runners in this crate drive them.
pub trait Learner {
    /// Algorithm name, e.g. `"maddpg"`.
    fn algo(&self) -> &'static str;
    /// Environment steps consumed so far.
    fn env_steps(&self) -> u64;
    /// Writes a checkpoint atomically (temp file + rename). `include_replay` adds the replay buffer.
    fn save(&self, path: &Path, include_replay: bool) -> Result<()>;
    /// Restores a checkpoint written by the same kind of learner with the same shapes.
    fn load(&mut self, path: &Path) -> Result<()>;
}

/// Dummy agent: uniform random actions from a seeded generator in explore mode, the box centre in
/// eval mode.
#[derive(Clone, Debug)]
pub struct RandomAgent {
    obs_dim: usize,
    space: BoxSpace,
    rng: ChaCha8Rng,
}

impl RandomAgent {
    /// A random agent for the given observation width and action box.
    pub fn new(obs_dim: usize, space: BoxSpace, seed: u64) -> Self {
        Self {
            obs_dim,
            space,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }
}

impl Agent for RandomAgent {
    fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    fn action_space(&self) -> &BoxSpace {
        &self.space
    }
    fn act(&mut self, obs: &[f32], mode: Mode, action: &mut [f32]) -> Result<()> {
        crate::error::check_len("obs", self.obs_dim, obs.len())?;
        crate::error::check_len("action", self.space.dim(), action.len())?;
        for (i, a) in action.iter_mut().enumerate() {
            let (l, h) = (self.space.low[i], self.space.high[i]);
            *a = match mode {
                Mode::Explore if l < h => self.rng.gen_range(l..=h),
                _ => 0.5 * (l + h),
            };
        }
        Ok(())
    }
}

/// A dummy learner that learns nothing but honours the checkpoint contract (its only state is a
/// step counter), for code that drives any [`Learner`].
#[derive(Clone, Debug, Default)]
pub struct NullLearner {
    /// Steps counted.
    pub steps: u64,
}

impl Learner for NullLearner {
    fn algo(&self) -> &'static str {
        "null"
    }
    fn env_steps(&self) -> u64 {
        self.steps
    }
    fn save(&self, path: &Path, _include_replay: bool) -> Result<()> {
        let mut c = crate::checkpoint::Checkpoint::new("null");
        c.put_meta("env_steps", self.steps);
        c.save(path)
    }
    fn load(&mut self, path: &Path) -> Result<()> {
        let c = crate::checkpoint::Checkpoint::load(path, "null")?;
        self.steps = c.meta_parse("env_steps")?;
        Ok(())
    }
}

/// Conformance check for agents: actions are finite and inside the box for random observations,
/// eval mode is deterministic, wrong observation widths are errors.
pub fn check_agent<A: Agent + ?Sized>(agent: &mut A, seed: u64, samples: usize) -> Result<()> {
    let space = agent.action_space().clone();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut obs = vec![0.0f32; agent.obs_dim()];
    let mut a1 = vec![0.0f32; space.dim()];
    let mut a2 = vec![0.0f32; space.dim()];
    let fail = |p: String| MarlError::Conformance {
        env: "agent".into(),
        problem: p,
    };
    for k in 0..samples {
        for o in obs.iter_mut() {
            *o = rng.gen_range(-2.0..2.0);
        }
        for mode in [Mode::Explore, Mode::Eval] {
            agent.act(&obs, mode, &mut a1)?;
            if !a1.iter().all(|v| v.is_finite()) || !space.contains(&a1) {
                return Err(fail(format!(
                    "sample {k} {mode:?}: action {a1:?} outside {space:?}"
                )));
            }
        }
        agent.act(&obs, Mode::Eval, &mut a2)?;
        if a1 != a2 {
            return Err(fail(format!("sample {k}: eval mode not deterministic")));
        }
    }
    let wrong = vec![0.0; agent.obs_dim() + 1];
    if agent.act(&wrong, Mode::Eval, &mut a1).is_ok() {
        return Err(fail("a wrong-width observation was accepted".into()));
    }
    Ok(())
}

/// A team of independent single agents is a [`MultiAgent`] (agent i acts on `obs[i]`); with
/// [`RandomAgent`]s it is the dummy multi-agent.
impl<A: Agent> MultiAgent for Vec<A> {
    fn n_agents(&self) -> usize {
        self.len()
    }
    fn act_all(&mut self, obs: &[Vec<f32>], mode: Mode, actions: &mut [Vec<f32>]) -> Result<()> {
        crate::error::check_len("obs", self.len(), obs.len())?;
        crate::error::check_len("actions", self.len(), actions.len())?;
        for ((a, o), act) in self.iter_mut().zip(obs).zip(actions.iter_mut()) {
            a.act(o, mode, act)?;
        }
        Ok(())
    }
}

/// Conformance check for a [`MultiAgent`] on the agents of `spec`: every agent's actions are
/// finite and inside its own box for random observations, eval mode is deterministic, and a wrong
/// number of observations is an error.
pub fn check_multi_agent<A: MultiAgent + ?Sized>(
    agent: &mut A,
    spec: &crate::env::ParallelEnvSpec,
    seed: u64,
    samples: usize,
) -> Result<()> {
    let fail = |p: String| MarlError::Conformance {
        env: "multi-agent".into(),
        problem: p,
    };
    if agent.n_agents() != spec.agents.len() {
        return Err(fail(format!(
            "{} agents for a {}-agent env",
            agent.n_agents(),
            spec.agents.len()
        )));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut obs = crate::env::obs_buffers(spec);
    let mut a1 = crate::env::action_buffers(spec);
    let mut a2 = crate::env::action_buffers(spec);
    for k in 0..samples {
        for o in obs.iter_mut().flat_map(|o| o.iter_mut()) {
            *o = rng.gen_range(-2.0..2.0);
        }
        for mode in [Mode::Explore, Mode::Eval] {
            agent.act_all(&obs, mode, &mut a1)?;
            for (i, (a, s)) in a1.iter().zip(&spec.agents).enumerate() {
                if !a.iter().all(|v| v.is_finite()) || !s.action_space.contains(a) {
                    return Err(fail(format!(
                        "sample {k} {mode:?}: agent {i} action {a:?} outside its box"
                    )));
                }
            }
        }
        agent.act_all(&obs, Mode::Eval, &mut a2)?;
        if a1 != a2 {
            return Err(fail(format!("sample {k}: eval mode not deterministic")));
        }
    }
    if agent
        .act_all(&obs[..obs.len() - 1], Mode::Eval, &mut a1)
        .is_ok()
    {
        return Err(fail("a wrong number of observations was accepted".into()));
    }
    Ok(())
}

/// Conformance check for a [`Learner`]'s checkpoints: save, load back into the same learner,
/// save again; the two files must hold identical tensors (bitwise) and metadata, and `env_steps` unchanged (the state written
/// is the state read). Uses `dir` for the files.
pub fn check_learner_checkpoint<L: Learner + ?Sized>(learner: &mut L, dir: &Path) -> Result<()> {
    let (p1, p2) = (
        dir.join("check_a.safetensors"),
        dir.join("check_b.safetensors"),
    );
    let steps = learner.env_steps();
    learner.save(&p1, true)?;
    learner.load(&p1)?;
    learner.save(&p2, true)?;
    let kind = learner.algo();
    let (a, b) = (
        crate::checkpoint::Checkpoint::load(&p1, kind)?,
        crate::checkpoint::Checkpoint::load(&p2, kind)?,
    );
    if !a.same_content(&b) || learner.env_steps() != steps {
        return Err(MarlError::Conformance {
            env: kind.into(),
            problem: "checkpoint changed after a save/load round trip".into(),
        });
    }
    Ok(())
}
