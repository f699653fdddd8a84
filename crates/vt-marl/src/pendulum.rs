//! Gymnasium's `Pendulum-v1`, reproduced exactly (gymnasium/envs/classic_control/pendulum.py).
//!
//! State `(θ, θ̇)` in f64 as numpy keeps it; observation `[cos θ, sin θ, θ̇]` (f32); action torque in
//! `[-2, 2]` N·m, clipped; reward `−(angle_normalize(θ)² + 0.1 θ̇² + 0.001 u²)`; dynamics
//! `θ̇' = clip(θ̇ + (3g/(2l) sin θ + 3/(m l²) u) dt, ±8)`, `θ' = θ + θ̇' dt` with g = 10, m = l = 1,
//! dt = 0.05; never terminates; truncated at 200 steps (the registered `TimeLimit`). Reset draws
//! `θ ~ U(−π, π)`, `θ̇ ~ U(−1, 1)`.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::env::{validate_action, BoxSpace, Env, EnvSpec, Step};
use crate::error::{bad_config, MarlError, Result};

/// Pendulum parameters (defaults are Gymnasium's).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default)]
pub struct PendulumConfig {
    /// Gravity in m/s² (default: 10.0; Gymnasium `g=10.0`).
    pub g: f64,
    /// Time limit in steps (default: 200; Gymnasium registration `max_episode_steps=200`).
    pub max_episode_steps: usize,
}

impl Default for PendulumConfig {
    fn default() -> Self {
        Self {
            g: 10.0,
            max_episode_steps: 200,
        }
    }
}

impl PendulumConfig {
    /// Validates and builds the env.
    pub fn build(&self) -> Result<Pendulum> {
        if !(self.g.is_finite() && self.g >= 0.0) {
            return Err(bad_config(
                "PendulumConfig",
                "g",
                self.g,
                "must be finite and >= 0",
            ));
        }
        if self.max_episode_steps == 0 {
            return Err(bad_config(
                "PendulumConfig",
                "max_episode_steps",
                0,
                "must be > 0",
            ));
        }
        Ok(Pendulum {
            spec: EnvSpec {
                name: "Pendulum-v1".into(),
                obs_dim: 3,
                action_space: BoxSpace::symmetric(1, MAX_TORQUE as f32),
                max_episode_steps: Some(self.max_episode_steps),
            },
            g: self.g,
            th: 0.0,
            thdot: 0.0,
            t: 0,
            live: false,
            rng: ChaCha8Rng::seed_from_u64(0),
        })
    }
}

const MAX_SPEED: f64 = 8.0;
const MAX_TORQUE: f64 = 2.0;
const DT: f64 = 0.05;
const M: f64 = 1.0;
const L: f64 = 1.0;

/// Gymnasium `angle_normalize`: `((x + π) mod 2π) − π` with Python's floor modulo.
pub fn angle_normalize(x: f64) -> f64 {
    (x + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI
}

/// The Pendulum-v1 environment. Build it with [`PendulumConfig::build`].
#[derive(Clone, Debug)]
pub struct Pendulum {
    spec: EnvSpec,
    g: f64,
    th: f64,
    thdot: f64,
    t: usize,
    live: bool,
    rng: ChaCha8Rng,
}

impl Pendulum {
    /// The physical state `(θ in rad, θ̇ in rad/s)`.
    pub fn state(&self) -> (f64, f64) {
        (self.th, self.thdot)
    }
    /// Sets the physical state (for tests against reference trajectories) and starts an episode.
    pub fn set_state(&mut self, th: f64, thdot: f64) {
        self.th = th;
        self.thdot = thdot;
        self.t = 0;
        self.live = true;
    }
    fn write_obs(&self, obs: &mut [f32]) {
        obs[0] = self.th.cos() as f32;
        obs[1] = self.th.sin() as f32;
        obs[2] = self.thdot as f32;
    }
}

impl Env for Pendulum {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<()> {
        vt_nets::check_len("obs", obs.len(), 1, 3)?;
        if let Some(s) = seed {
            self.rng = ChaCha8Rng::seed_from_u64(s);
        }
        self.th = self
            .rng
            .gen_range(-std::f64::consts::PI..std::f64::consts::PI);
        self.thdot = self.rng.gen_range(-1.0..1.0);
        self.t = 0;
        self.live = true;
        self.write_obs(obs);
        Ok(())
    }
    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> Result<Step> {
        validate_action(&self.spec.name, &self.spec.action_space, action)?;
        vt_nets::check_len("obs", obs.len(), 1, 3)?;
        if !self.live {
            return Err(MarlError::NeedsReset {
                env: self.spec.name.clone(),
                when: "after the episode ended or before the first reset",
            });
        }
        let u = (action[0] as f64).clamp(-MAX_TORQUE, MAX_TORQUE);
        let (th, thdot) = (self.th, self.thdot);
        let costs = angle_normalize(th).powi(2) + 0.1 * thdot * thdot + 0.001 * u * u;
        let newthdot = (thdot + (3.0 * self.g / (2.0 * L) * th.sin() + 3.0 / (M * L * L) * u) * DT)
            .clamp(-MAX_SPEED, MAX_SPEED);
        self.th = th + newthdot * DT;
        self.thdot = newthdot;
        self.t += 1;
        let truncated = Some(self.t) >= self.spec.max_episode_steps;
        self.live = !truncated;
        self.write_obs(obs);
        Ok(Step {
            reward: -costs as f32,
            terminated: false,
            truncated,
        })
    }
}
