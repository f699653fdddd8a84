//! Experience storage: a preallocated replay ring buffer (off-policy learners) and a rollout
//! buffer with generalised advantage estimation (on-policy learners).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::error::{bad_config, Result};

/// A ring buffer of transitions stored as named-by-index f32 fields of fixed widths (e.g. obs,
/// action, reward, next obs, terminated), all preallocated at construction so pushing and
/// sampling never allocate. When full, a push overwrites the oldest entry, so the buffer always
/// holds the newest `capacity` transitions. Sampling is uniform with replacement from a seeded
/// generator (SB3/CleanRL `ReplayBuffer.sample`).
#[derive(Clone, Debug)]
pub struct ReplayBuffer {
    capacity: usize,
    widths: Vec<usize>,
    data: Vec<Vec<f32>>,
    len: usize,
    pos: usize,
    rng: ChaCha8Rng,
}

impl ReplayBuffer {
    /// A buffer of `capacity` transitions with fields of the given widths.
    pub fn new(capacity: usize, widths: &[usize], seed: u64) -> Result<Self> {
        if capacity == 0 {
            return Err(bad_config("ReplayBuffer", "capacity", 0, "must be > 0"));
        }
        if widths.is_empty() {
            return Err(bad_config(
                "ReplayBuffer",
                "widths",
                "[]",
                "needs at least one field",
            ));
        }
        Ok(Self {
            capacity,
            widths: widths.to_vec(),
            data: widths.iter().map(|w| vec![0.0; w * capacity]).collect(),
            len: 0,
            pos: 0,
            rng: ChaCha8Rng::seed_from_u64(seed),
        })
    }
    /// Maximum number of transitions.
    pub fn capacity(&self) -> usize {
        self.capacity
    }
    /// Stored transitions.
    pub fn len(&self) -> usize {
        self.len
    }
    /// True if nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Field widths.
    pub fn widths(&self) -> &[usize] {
        &self.widths
    }
    /// Slot the next push writes to.
    pub fn write_pos(&self) -> usize {
        self.pos
    }
    /// Appends one transition; `fields[k]` must have `widths[k]` entries.
    pub fn push(&mut self, fields: &[&[f32]]) -> Result<()> {
        vt_nets::check_len("replay fields", fields.len(), 1, self.widths.len())?;
        for (k, f) in fields.iter().enumerate() {
            vt_nets::check_len("replay field", f.len(), 1, self.widths[k])?;
        }
        for (k, f) in fields.iter().enumerate() {
            let w = self.widths[k];
            self.data[k][self.pos * w..(self.pos + 1) * w].copy_from_slice(f);
        }
        self.pos = (self.pos + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
        Ok(())
    }
    /// Writes field `k` of the transition being assembled in the next slot (allocation-free
    /// alternative to [`ReplayBuffer::push`]: write every field, then [`ReplayBuffer::commit`]).
    pub fn write(&mut self, k: usize, data: &[f32]) -> Result<()> {
        if k >= self.widths.len() {
            return Err(crate::error::MarlError::Shape {
                what: "replay field index",
                expected: self.widths.len(),
                got: k,
            });
        }
        let w = self.widths[k];
        vt_nets::check_len("replay field", data.len(), 1, w)?;
        self.data[k][self.pos * w..(self.pos + 1) * w].copy_from_slice(data);
        Ok(())
    }
    /// Commits the transition assembled with [`ReplayBuffer::write`].
    pub fn commit(&mut self) {
        self.pos = (self.pos + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
    }
    /// Draws `batch` slot indices uniformly with replacement into `out` (cleared first).
    pub fn sample_indices(&mut self, batch: usize, out: &mut Vec<usize>) {
        out.clear();
        if self.len == 0 {
            return;
        }
        for _ in 0..batch {
            out.push(self.rng.gen_range(0..self.len));
        }
    }
    /// Copies field `k` of the slots `idx` into `out` (row-major, `idx.len() × widths[k]`).
    pub fn gather(&self, k: usize, idx: &[usize], out: &mut [f32]) -> Result<()> {
        let w = self.widths[k];
        vt_nets::check_len("replay gather output", out.len(), 1, idx.len() * w)?;
        for (r, &i) in idx.iter().enumerate() {
            out[r * w..(r + 1) * w].copy_from_slice(&self.data[k][i * w..(i + 1) * w]);
        }
        Ok(())
    }
    /// The stored entry of field `k` at slot `i`.
    pub fn get(&self, k: usize, i: usize) -> &[f32] {
        let w = self.widths[k];
        &self.data[k][i * w..(i + 1) * w]
    }
    /// Raw storage of field `k` (checkpointing).
    pub fn raw(&self, k: usize) -> &[f32] {
        &self.data[k]
    }
    /// The sampling generator (checkpointing).
    pub fn rng(&self) -> &ChaCha8Rng {
        &self.rng
    }
    /// Restores the full state (checkpointing).
    pub fn restore(
        &mut self,
        data: Vec<Vec<f32>>,
        len: usize,
        pos: usize,
        rng: ChaCha8Rng,
    ) -> Result<()> {
        vt_nets::check_len("replay fields", data.len(), 1, self.widths.len())?;
        for (k, d) in data.iter().enumerate() {
            vt_nets::check_len(
                "replay field storage",
                d.len(),
                1,
                self.widths[k] * self.capacity,
            )?;
        }
        if len > self.capacity || pos >= self.capacity {
            return Err(bad_config(
                "ReplayBuffer",
                "len/pos",
                format!("{len}/{pos}"),
                "exceeds capacity",
            ));
        }
        self.data = data;
        self.len = len;
        self.pos = pos;
        self.rng = rng;
        Ok(())
    }
    /// Replaces the sampling generator (checkpointing).
    pub fn set_rng(&mut self, rng: ChaCha8Rng) {
        self.rng = rng;
    }
}

/// Generalised advantage estimation (Schulman et al. 2016) over a time-major rollout of `n_envs`
/// interleaved environments (index `t * n_envs + e`).
///
/// `next_values[i]` is V of the observation that followed step i (on truncation: of the final
/// observation, which is how a time limit bootstraps); `terminated[i]` zeroes it; `episode_end[i]`
/// (terminated or truncated) stops the λ-trace. `δ_t = r_t + γ(1−term_t)V(s_{t+1}) − V(s_t)`,
/// `A_t = δ_t + γλ(1−end_t)A_{t+1}`, return `= A + V`.
#[allow(clippy::too_many_arguments)]
pub fn gae(
    n_envs: usize,
    rewards: &[f32],
    values: &[f32],
    next_values: &[f32],
    terminated: &[bool],
    episode_end: &[bool],
    gamma: f32,
    lambda: f32,
    advantages: &mut [f32],
    returns: &mut [f32],
) -> Result<()> {
    let n = rewards.len();
    for (what, len) in [
        ("gae values", values.len()),
        ("gae next_values", next_values.len()),
        ("gae terminated", terminated.len()),
        ("gae episode_end", episode_end.len()),
        ("gae advantages", advantages.len()),
        ("gae returns", returns.len()),
    ] {
        vt_nets::check_len(what, len, 1, n)?;
    }
    if n_envs == 0 || n % n_envs != 0 {
        return Err(bad_config(
            "gae",
            "n_envs",
            n_envs,
            "must divide the rollout length",
        ));
    }
    let steps = n / n_envs;
    for e in 0..n_envs {
        let mut last = 0.0f32;
        for t in (0..steps).rev() {
            let i = t * n_envs + e;
            let nonterminal = if terminated[i] { 0.0 } else { 1.0 };
            let cont = if episode_end[i] { 0.0 } else { 1.0 };
            let delta = rewards[i] + gamma * nonterminal * next_values[i] - values[i];
            last = delta + gamma * lambda * cont * last;
            advantages[i] = last;
            returns[i] = last + values[i];
        }
    }
    Ok(())
}

/// A time-major on-policy rollout of `steps × n_envs` transitions (CleanRL's storage tensors).
#[derive(Clone, Debug)]
pub struct RolloutBuffer {
    /// Steps per environment.
    pub steps: usize,
    /// Environments.
    pub n_envs: usize,
    /// Observation width.
    pub obs_dim: usize,
    /// Action width.
    pub act_dim: usize,
    /// Observations, `(steps·n_envs) × obs_dim`.
    pub obs: Vec<f32>,
    /// Actions as sampled (unclipped), `(steps·n_envs) × act_dim`.
    pub actions: Vec<f32>,
    /// log π(a|s) at collection.
    pub log_probs: Vec<f32>,
    /// Rewards (as the learner sees them, e.g. scaled).
    pub rewards: Vec<f32>,
    /// V(s_t) at collection.
    pub values: Vec<f32>,
    /// V(s_{t+1}) (final observation's value on truncation).
    pub next_values: Vec<f32>,
    /// MDP ended at this step.
    pub terminated: Vec<bool>,
    /// Episode ended (terminated or truncated) at this step.
    pub episode_end: Vec<bool>,
    /// Episode step index of s_t (time features).
    pub timestep: Vec<u32>,
    /// GAE advantages (after [`RolloutBuffer::compute_gae`]).
    pub advantages: Vec<f32>,
    /// λ-returns (after [`RolloutBuffer::compute_gae`]).
    pub returns: Vec<f32>,
}

impl RolloutBuffer {
    /// Preallocates a rollout.
    pub fn new(steps: usize, n_envs: usize, obs_dim: usize, act_dim: usize) -> Self {
        let n = steps * n_envs;
        Self {
            steps,
            n_envs,
            obs_dim,
            act_dim,
            obs: vec![0.0; n * obs_dim],
            actions: vec![0.0; n * act_dim],
            log_probs: vec![0.0; n],
            rewards: vec![0.0; n],
            values: vec![0.0; n],
            next_values: vec![0.0; n],
            terminated: vec![false; n],
            episode_end: vec![false; n],
            timestep: vec![0; n],
            advantages: vec![0.0; n],
            returns: vec![0.0; n],
        }
    }
    /// Number of transitions.
    pub fn len(&self) -> usize {
        self.steps * self.n_envs
    }
    /// True if empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Fills `advantages` and `returns` by [`gae`].
    pub fn compute_gae(&mut self, gamma: f32, lambda: f32) -> Result<()> {
        gae(
            self.n_envs,
            &self.rewards,
            &self.values,
            &self.next_values,
            &self.terminated,
            &self.episode_end,
            gamma,
            lambda,
            &mut self.advantages,
            &mut self.returns,
        )
    }
}
