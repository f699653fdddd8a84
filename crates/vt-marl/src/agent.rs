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
        vt_nets::check_len("obs", obs.len(), 1, self.obs_dim)?;
        vt_nets::check_len("action", action.len(), 1, self.space.dim())?;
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
        vt_nets::check_len("obs", obs.len(), 1, self.len())?;
        vt_nets::check_len("actions", actions.len(), 1, self.len())?;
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

/// Conformance check for a [`Learner`]'s checkpoints, one that a `load` doing nothing (or
/// too little) fails:
///
/// 1. `learner` is saved; `other` — the same kind and shapes but built with a *different* seed
///    (and so different weights and generators) — is saved too, and the two files must differ
///    (else the check could not tell a load from a no-op, and says so);
/// 2. `other` loads the first file and saves again: every tensor (bitwise), every generator
///    state and counter (metadata) must now equal the first file's, and `env_steps` too (the
///    stored config, which holds the builder's seed, is not compared);
/// 3. what must be refused is: a checkpoint of another algorithm (the [`NullLearner`]'s), a
///    tensor of the wrong length, a file cut short and a file with one flipped data byte —
///    each a [`MarlError::Checkpoint`] naming the tensor or entry at fault.
///
/// Uses `dir` for the files.
pub fn check_learner_checkpoint<L: Learner + ?Sized, M: Learner + ?Sized>(
    learner: &L,
    other: &mut M,
    dir: &Path,
) -> Result<()> {
    use crate::checkpoint::Checkpoint;
    let kind = learner.algo();
    let fail = |problem: String| MarlError::Conformance {
        env: kind.into(),
        problem,
    };
    if other.algo() != kind {
        return Err(fail(format!(
            "the second learner is a `{}`, not a `{kind}`",
            other.algo()
        )));
    }
    let p = |name: &str| dir.join(format!("check_{name}.safetensors"));
    learner.save(&p("a"), true)?;
    other.save(&p("fresh"), true)?;
    let a = Checkpoint::load(&p("a"), kind)?;
    // The config is the one each learner was built with (its seed included); `load` restores
    // state, not the builder's settings, so it is not compared.
    let ignore = ["config"];
    if a.first_difference(&Checkpoint::load(&p("fresh"), kind)?, &ignore)
        .is_none()
    {
        return Err(fail(
            "a learner built with another seed saves the same checkpoint: the check cannot tell a load from a no-op".into(),
        ));
    }
    other.load(&p("a"))?;
    other.save(&p("b"), true)?;
    if let Some(d) = a.first_difference(&Checkpoint::load(&p("b"), kind)?, &ignore) {
        return Err(fail(format!(
            "after loading a checkpoint and saving it again: {d}"
        )));
    }
    if other.env_steps() != learner.env_steps() {
        return Err(fail(format!(
            "env_steps {} after loading a checkpoint of {}",
            other.env_steps(),
            learner.env_steps()
        )));
    }
    let refused = |what: &str, file: &Path, element: Option<&str>, other: &mut M| -> Result<()> {
        match other.load(file) {
            Ok(()) => Err(fail(format!("loaded {what}"))),
            Err(MarlError::Checkpoint { element: e, .. })
                if element.is_none_or(|want| e == want) =>
            {
                Ok(())
            }
            Err(e) => Err(fail(format!(
                "{what}: {e} (expected an error naming {element:?})"
            ))),
        }
    };
    // Another algorithm.
    NullLearner { steps: 3 }.save(&p("null"), false)?;
    refused(
        "a checkpoint of another algorithm",
        &p("null"),
        Some("kind"),
        other,
    )?;
    // A tensor of the wrong length.
    // (The replay buffer's tensors grow with it; a network's or an optimiser's cannot.)
    let name = a
        .tensor_names()
        .find(|n| !n.starts_with("replay"))
        .ok_or_else(|| fail("the checkpoint holds no tensor".into()))?
        .to_string();
    let mut wrong = a.clone();
    let mut longer = wrong.get(&name, a.tensor_len(&name))?.to_vec();
    longer.push(0.0);
    wrong.put(name.as_str(), &longer);
    wrong.save(&p("wrong_shape"))?;
    refused(
        "a tensor one value too long",
        &p("wrong_shape"),
        Some(&name),
        other,
    )?;
    // Cut short and corrupted files.
    let bytes = std::fs::read(p("a")).map_err(|source| MarlError::Io {
        path: p("a"),
        source,
    })?;
    let write = |name: &str, data: &[u8]| {
        std::fs::write(p(name), data).map_err(|source| MarlError::Io {
            path: p(name),
            source,
        })
    };
    write("truncated", &bytes[..bytes.len() - 5])?;
    refused("a truncated file", &p("truncated"), None, other)?;
    let mut flipped = bytes.clone();
    let last = flipped.len() - 1;
    flipped[last] ^= 0x40;
    write("flipped", &flipped)?;
    refused(
        "a file with a flipped data byte",
        &p("flipped"),
        None,
        other,
    )?;
    for f in [
        "a",
        "b",
        "fresh",
        "null",
        "wrong_shape",
        "truncated",
        "flipped",
    ] {
        let _ = std::fs::remove_file(p(f));
    }
    Ok(())
}
