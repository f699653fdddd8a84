//! N copies of an environment stepped together, on rayon's pool (Gymnasium `SyncVectorEnv` /
//! `AsyncVectorEnv` semantics with autoreset).

use rayon::prelude::*;

use crate::env::{Env, EnvSpec};
use crate::error::{bad_config, Result};

struct Slot<E> {
    env: E,
    obs: Vec<f32>,
    final_obs: Vec<f32>,
    reward: f32,
    terminated: bool,
    truncated: bool,
    ep_return: f64,
    ep_len: usize,
    finished: Option<(f64, usize)>,
}

/// A vector of environments. After [`VecEnv::step`], env i's slices hold: `obs(i)` the observation
/// to act on next (the reset observation if the episode just ended), `final_obs(i)` the true next
/// observation when it ended (bootstrap from it on truncation), plus reward and flags.
///
/// Each copy has its own generator (copy i is seeded with `seed + i`), so results do not depend on
/// the number of threads. With `parallel = false` the copies are stepped in order on the calling
/// thread — faster for cheap envs such as Pendulum, where a rayon dispatch costs more than a step.
pub struct VecEnv<E: Env> {
    slots: Vec<Slot<E>>,
    spec: EnvSpec,
    parallel: bool,
    completed: Vec<(f64, usize)>,
}

impl<E: Env> VecEnv<E> {
    /// Wraps the copies (at least one, all with the same spec).
    pub fn new(envs: Vec<E>, parallel: bool) -> Result<Self> {
        let Some(first) = envs.first() else {
            return Err(bad_config("VecEnv", "envs", 0, "needs at least one env"));
        };
        let spec = first.spec().clone();
        if envs.iter().any(|e| e.spec() != &spec) {
            return Err(bad_config(
                "VecEnv",
                "envs",
                spec.name,
                "all copies must share one spec",
            ));
        }
        let slots = envs
            .into_iter()
            .map(|env| Slot {
                env,
                obs: vec![0.0; spec.obs_dim],
                final_obs: vec![0.0; spec.obs_dim],
                reward: 0.0,
                terminated: false,
                truncated: false,
                ep_return: 0.0,
                ep_len: 0,
                finished: None,
            })
            .collect();
        Ok(Self {
            slots,
            spec,
            parallel,
            completed: Vec::new(),
        })
    }
    /// The copies' spec.
    pub fn spec(&self) -> &EnvSpec {
        &self.spec
    }
    /// Number of copies.
    pub fn len(&self) -> usize {
        self.slots.len()
    }
    /// Always false (a VecEnv has at least one copy).
    pub fn is_empty(&self) -> bool {
        false
    }
    /// Resets copy i with `seed + i`.
    pub fn reset(&mut self, seed: u64) -> Result<()> {
        for (i, s) in self.slots.iter_mut().enumerate() {
            s.env.reset(Some(seed.wrapping_add(i as u64)), &mut s.obs)?;
            s.ep_return = 0.0;
            s.ep_len = 0;
        }
        Ok(())
    }
    /// Steps every copy with its row of `actions` (`len × act_dim`), resetting finished ones.
    pub fn step(&mut self, actions: &[f32]) -> Result<()> {
        let a = self.spec.action_space.dim();
        vt_nets::check_len("vec actions", actions.len(), 1, self.slots.len() * a)?;
        let f = |(s, act): (&mut Slot<E>, &[f32])| -> Result<()> {
            let st = s.env.step(act, &mut s.obs)?;
            s.reward = st.reward;
            s.terminated = st.terminated;
            s.truncated = st.truncated;
            s.ep_return += st.reward as f64;
            s.ep_len += 1;
            s.finished = None;
            if st.done() {
                s.final_obs.copy_from_slice(&s.obs);
                s.finished = Some((s.ep_return, s.ep_len));
                s.ep_return = 0.0;
                s.ep_len = 0;
                s.env.reset(None, &mut s.obs)?;
            }
            Ok(())
        };
        if self.parallel {
            self.slots
                .par_iter_mut()
                .zip(actions.par_chunks(a))
                .try_for_each(f)?;
        } else {
            self.slots
                .iter_mut()
                .zip(actions.chunks(a))
                .try_for_each(f)?;
        }
        for s in &self.slots {
            if let Some(done) = s.finished {
                self.completed.push(done);
            }
        }
        Ok(())
    }
    /// Observation of copy i.
    pub fn obs(&self, i: usize) -> &[f32] {
        &self.slots[i].obs
    }
    /// Final observation of copy i (valid when it just finished an episode).
    pub fn final_obs(&self, i: usize) -> &[f32] {
        &self.slots[i].final_obs
    }
    /// Reward of copy i's last step.
    pub fn reward(&self, i: usize) -> f32 {
        self.slots[i].reward
    }
    /// Whether copy i's last step terminated the MDP.
    pub fn terminated(&self, i: usize) -> bool {
        self.slots[i].terminated
    }
    /// Whether copy i's last step hit the time limit.
    pub fn truncated(&self, i: usize) -> bool {
        self.slots[i].truncated
    }
    /// Episode step count of copy i's current episode.
    pub fn episode_len(&self, i: usize) -> usize {
        self.slots[i].ep_len
    }
    /// Takes the (return, length) of episodes completed since the last call.
    pub fn drain_completed(&mut self) -> Vec<(f64, usize)> {
        std::mem::take(&mut self.completed)
    }
    /// The copies.
    pub fn envs_mut(&mut self) -> impl Iterator<Item = &mut E> {
        self.slots.iter_mut().map(|s| &mut s.env)
    }
}
