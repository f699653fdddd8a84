//! Cooperative navigation ("spread"), the continuous-action version of MPE's `simple_spread`
//! (PettingZoo `mpe/simple_spread_v3`, openai/multiagent-particle-envs `scenarios/simple_spread.py`).
//!
//! N agents (default 3) and N landmarks in the plane. Physics as MPE's `core.py`: dt = 0.1 s,
//! velocity damping 0.25, unit mass, agent radius 0.15 m, force = 5 · action (MPE's default
//! acceleration sensitivity), soft contact forces between agents (contact force 100, margin 1e-3).
//! Differences from PettingZoo, on purpose: the action is the 2-D force direction in `[-1, 1]²`
//! (PettingZoo's continuous mode uses 5 non-negative components that combine to the same range), and
//! the always-zero communication entries are left out of the observation.
//!
//! Observation of agent i (14 = 2 + 2 + 2N + 2(N−1) for N = 3): own velocity, own position, landmark
//! positions relative to it, other agents' positions relative to it. Reward of agent i (PettingZoo
//! with `local_ratio`): `(1 − local_ratio) · G + local_ratio · L_i`, where `G = −Σ_landmarks min_agents
//! distance` is shared and `L_i = −(number of other agents colliding with i)` is its own. The state
//! for centralised critics is every agent's position and velocity followed by landmark positions.
//! Truncated after `max_cycles` steps (default 25); never terminated.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::env::{
    validate_action, AgentSpec, BoxSpace, ParallelEnv, ParallelEnvSpec, ParallelStep,
};
use crate::error::{bad_config, MarlError, Result};

/// Spread-task parameters (defaults from PettingZoo `simple_spread_v3` / MPE).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default)]
pub struct SpreadConfig {
    /// Number of agents and of landmarks (default: 3; PettingZoo `N=3`).
    pub n_agents: usize,
    /// Weight of the agent's own collision penalty against the shared coverage reward
    /// (default: 0.5; PettingZoo `local_ratio=0.5`).
    pub local_ratio: f32,
    /// Episode length in steps (default: 25; PettingZoo `max_cycles=25`).
    pub max_cycles: usize,
}

impl Default for SpreadConfig {
    fn default() -> Self {
        Self {
            n_agents: 3,
            local_ratio: 0.5,
            max_cycles: 25,
        }
    }
}

const DT: f32 = 0.1;
const DAMPING: f32 = 0.25;
const SIZE: f32 = 0.15;
const SENSITIVITY: f32 = 5.0;
const CONTACT_FORCE: f32 = 1e2;
const CONTACT_MARGIN: f32 = 1e-3;

impl SpreadConfig {
    /// Validates and builds the env.
    pub fn build(&self) -> Result<Spread> {
        if self.n_agents == 0 {
            return Err(bad_config("SpreadConfig", "n_agents", 0, "must be > 0"));
        }
        if !(0.0..=1.0).contains(&self.local_ratio) {
            return Err(bad_config(
                "SpreadConfig",
                "local_ratio",
                self.local_ratio,
                "must be in [0, 1]",
            ));
        }
        if self.max_cycles == 0 {
            return Err(bad_config("SpreadConfig", "max_cycles", 0, "must be > 0"));
        }
        let n = self.n_agents;
        let obs_dim = 4 + 2 * n + 2 * (n - 1);
        let agents = (0..n)
            .map(|i| AgentSpec {
                name: format!("agent_{i}"),
                obs_dim,
                action_space: BoxSpace::symmetric(2, 1.0),
            })
            .collect();
        Ok(Spread {
            cfg: self.clone(),
            spec: ParallelEnvSpec {
                name: "Spread-v0".into(),
                agents,
                state_dim: 4 * n + 2 * n,
                max_episode_steps: Some(self.max_cycles),
            },
            pos: vec![[0.0; 2]; n],
            vel: vec![[0.0; 2]; n],
            landmarks: vec![[0.0; 2]; n],
            force: vec![[0.0; 2]; n],
            t: 0,
            live: false,
            rng: ChaCha8Rng::seed_from_u64(0),
        })
    }
}

/// The spread environment. Build it with [`SpreadConfig::build`].
#[derive(Clone, Debug)]
pub struct Spread {
    cfg: SpreadConfig,
    spec: ParallelEnvSpec,
    pos: Vec<[f32; 2]>,
    vel: Vec<[f32; 2]>,
    landmarks: Vec<[f32; 2]>,
    force: Vec<[f32; 2]>,
    t: usize,
    live: bool,
    rng: ChaCha8Rng,
}

fn dist(a: [f32; 2], b: [f32; 2]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

impl Spread {
    /// Mean over landmarks of the distance to the nearest agent, in metres (the usual
    /// "coverage" metric reported for this task).
    pub fn mean_min_distance(&self) -> f32 {
        let n = self.landmarks.len();
        self.landmarks
            .iter()
            .map(|l| {
                self.pos
                    .iter()
                    .map(|p| dist(*p, *l))
                    .fold(f32::INFINITY, f32::min)
            })
            .sum::<f32>()
            / n as f32
    }

    fn write_obs(&self, obs: &mut [Vec<f32>]) {
        let n = self.pos.len();
        for (i, o) in obs.iter_mut().enumerate() {
            let p = self.pos[i];
            o[0] = self.vel[i][0];
            o[1] = self.vel[i][1];
            o[2] = p[0];
            o[3] = p[1];
            let mut k = 4;
            for l in &self.landmarks {
                o[k] = l[0] - p[0];
                o[k + 1] = l[1] - p[1];
                k += 2;
            }
            for j in 0..n {
                if j != i {
                    o[k] = self.pos[j][0] - p[0];
                    o[k + 1] = self.pos[j][1] - p[1];
                    k += 2;
                }
            }
        }
    }
}

impl ParallelEnv for Spread {
    fn spec(&self) -> &ParallelEnvSpec {
        &self.spec
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [Vec<f32>]) -> Result<()> {
        let n = self.pos.len();
        vt_nets::check_len("obs buffers", obs.len(), 1, n)?;
        for o in obs.iter() {
            vt_nets::check_len("agent obs", o.len(), 1, self.spec.agents[0].obs_dim)?;
        }
        if let Some(s) = seed {
            self.rng = ChaCha8Rng::seed_from_u64(s);
        }
        for i in 0..n {
            self.pos[i] = [self.rng.gen_range(-1.0..1.0), self.rng.gen_range(-1.0..1.0)];
            self.vel[i] = [0.0; 2];
        }
        for l in &mut self.landmarks {
            *l = [self.rng.gen_range(-0.9..0.9), self.rng.gen_range(-0.9..0.9)];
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
        let n = self.pos.len();
        vt_nets::check_len("actions", actions.len(), 1, n)?;
        vt_nets::check_len("obs buffers", obs.len(), 1, n)?;
        vt_nets::check_len("rewards", rewards.len(), 1, n)?;
        for (a, s) in actions.iter().zip(&self.spec.agents) {
            validate_action(&self.spec.name, &s.action_space, a)?;
        }
        if !self.live {
            return Err(MarlError::NeedsReset {
                env: self.spec.name.clone(),
                when: "after the episode ended or before the first reset",
            });
        }
        // Action forces (MPE: u *= sensitivity).
        for i in 0..n {
            self.force[i] = [
                SENSITIVITY * actions[i][0].clamp(-1.0, 1.0),
                SENSITIVITY * actions[i][1].clamp(-1.0, 1.0),
            ];
        }
        // Soft contact forces between agents (MPE `get_collision_force`).
        for a in 0..n {
            for b in (a + 1)..n {
                let d = [
                    self.pos[a][0] - self.pos[b][0],
                    self.pos[a][1] - self.pos[b][1],
                ];
                let distance = (d[0] * d[0] + d[1] * d[1]).sqrt();
                let dist_min = 2.0 * SIZE;
                let x = -(distance - dist_min) / CONTACT_MARGIN;
                // logaddexp(0, x) computed stably.
                let penetration = (x.max(0.0) + (-x.abs()).exp().ln_1p()) * CONTACT_MARGIN;
                let scale = if distance > 0.0 {
                    CONTACT_FORCE * penetration / distance
                } else {
                    0.0
                };
                for k in 0..2 {
                    self.force[a][k] += scale * d[k];
                    self.force[b][k] -= scale * d[k];
                }
            }
        }
        // Integrate (MPE `integrate_state`, unit mass).
        for i in 0..n {
            for k in 0..2 {
                self.vel[i][k] = self.vel[i][k] * (1.0 - DAMPING) + self.force[i][k] * DT;
                self.pos[i][k] += self.vel[i][k] * DT;
            }
        }
        // Rewards.
        let global: f32 = -self
            .landmarks
            .iter()
            .map(|l| {
                self.pos
                    .iter()
                    .map(|p| dist(*p, *l))
                    .fold(f32::INFINITY, f32::min)
            })
            .sum::<f32>();
        for i in 0..n {
            let collisions = (0..n)
                .filter(|&j| j != i && dist(self.pos[i], self.pos[j]) < 2.0 * SIZE)
                .count() as f32;
            rewards[i] =
                (1.0 - self.cfg.local_ratio) * global + self.cfg.local_ratio * (-collisions);
        }
        self.t += 1;
        let truncated = self.t >= self.cfg.max_cycles;
        self.live = !truncated;
        self.write_obs(obs);
        Ok(ParallelStep {
            terminated: false,
            truncated,
        })
    }

    fn state(&self, out: &mut [f32]) {
        let mut k = 0;
        for i in 0..self.pos.len() {
            out[k..k + 2].copy_from_slice(&self.pos[i]);
            out[k + 2..k + 4].copy_from_slice(&self.vel[i]);
            k += 4;
        }
        for l in &self.landmarks {
            out[k..k + 2].copy_from_slice(l);
            k += 2;
        }
    }
}
