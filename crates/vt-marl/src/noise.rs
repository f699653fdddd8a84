//! Exploration noise for deterministic policies, with a linear decay schedule.

use rand::Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use crate::error::{bad_config, Result};

/// Which process.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum NoiseKind {
    /// i.i.d. N(0, σ²) per step (CleanRL DDPG/TD3, Fujimoto et al.).
    Gaussian,
    /// Ornstein–Uhlenbeck `x ← x + θ(0 − x)dt + σ√dt·N(0,1)` (Lillicrap et al. 2016; openai
    /// baselines `OrnsteinUhlenbeckActionNoise`), reset at episode start.
    OrnsteinUhlenbeck,
}

/// Exploration-noise settings. σ is in normalised action units ([-1, 1] ↔ the action box), so
/// σ = 0.1 is CleanRL's `exploration_noise=0.1` times `action_scale`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct NoiseConfig {
    /// Process (default: Gaussian; CleanRL).
    pub kind: NoiseKind,
    /// σ at the start (default: 0.1; CleanRL `exploration_noise`).
    pub std_start: f32,
    /// σ after `decay_steps` (default: 0.1, i.e. no decay).
    pub std_end: f32,
    /// Env steps over which σ decays linearly (default: 0 = constant σ).
    pub decay_steps: u64,
    /// OU mean reversion θ (default: 0.15; openai baselines).
    pub ou_theta: f32,
    /// OU time step (default: 0.01; openai baselines).
    pub ou_dt: f32,
}

impl Default for NoiseConfig {
    fn default() -> Self {
        Self {
            kind: NoiseKind::Gaussian,
            std_start: 0.1,
            std_end: 0.1,
            decay_steps: 0,
            ou_theta: 0.15,
            ou_dt: 0.01,
        }
    }
}

impl NoiseConfig {
    /// Validates and builds noise for an action of width `dim`.
    pub fn build(&self, dim: usize) -> Result<Noise> {
        if !(self.std_start >= 0.0 && self.std_end >= 0.0) {
            return Err(bad_config(
                "NoiseConfig",
                "std_start/std_end",
                format!("{}/{}", self.std_start, self.std_end),
                "must be >= 0",
            ));
        }
        if !(self.ou_theta >= 0.0 && self.ou_dt > 0.0) {
            return Err(bad_config(
                "NoiseConfig",
                "ou_theta/ou_dt",
                self.ou_dt,
                "theta >= 0, dt > 0",
            ));
        }
        Ok(Noise {
            cfg: self.clone(),
            x: vec![0.0; dim],
            steps: 0,
        })
    }
}

/// A noise process; its state (`x`, `steps`) is checkpointed.
#[derive(Clone, Debug)]
pub struct Noise {
    cfg: NoiseConfig,
    /// OU state.
    pub x: Vec<f32>,
    /// Samples drawn so far (drives the decay).
    pub steps: u64,
}

impl Noise {
    /// Current σ.
    pub fn std(&self) -> f32 {
        let c = &self.cfg;
        if c.decay_steps == 0 {
            return c.std_start;
        }
        let f = (self.steps as f64 / c.decay_steps as f64).min(1.0) as f32;
        c.std_start + f * (c.std_end - c.std_start)
    }
    /// Resets the OU state (call at episode start).
    pub fn reset(&mut self) {
        self.x.fill(0.0);
    }
    /// Adds one noise sample to `action` (normalised units) and advances the schedule.
    pub fn add<R: Rng>(&mut self, rng: &mut R, action: &mut [f32]) {
        let s = self.std();
        match self.cfg.kind {
            NoiseKind::Gaussian => {
                for a in action.iter_mut() {
                    let z: f32 = rng.sample(StandardNormal);
                    *a += s * z;
                }
            }
            NoiseKind::OrnsteinUhlenbeck => {
                let (th, dt) = (self.cfg.ou_theta, self.cfg.ou_dt);
                for (a, x) in action.iter_mut().zip(self.x.iter_mut()) {
                    let z: f32 = rng.sample(StandardNormal);
                    *x += th * (0.0 - *x) * dt + s * dt.sqrt() * z;
                    *a += *x;
                }
            }
        }
        self.steps += 1;
    }
}
