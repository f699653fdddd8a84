//! [`Noisy`]: seeded Gaussian noise on every reading.

use super::shared::{non_negative, seeded_rng, NOISE_STREAM};
use crate::{Result, TactileSensor};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use vt_sim::Contact;

/// Configuration of [`Noisy`].
///
/// The paper's simulated sensors are noise-free (MuJoCo's touch sensors have `noise = 0` by
/// default); noise is for robustness studies and sim-to-real, so the defaults are our
/// assumptions, not the paper's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NoisyConfig {
    /// Standard deviation σ of the additive noise (N) (default: 0.1; our assumption, of the
    /// order of the resolution of fingertip force sensors).
    pub sigma: f32,
    /// Standard deviation σ_rel of the multiplicative noise, relative to the reading
    /// (dimensionless) (default: 0.0 = off; e.g. 0.05 models a 5 % gain error per reading).
    pub sigma_rel: f32,
    /// Seed of the noise until the first [`reset`](TactileSensor::reset) (default: 0).
    pub seed: u64,
}

impl Default for NoisyConfig {
    fn default() -> Self {
        Self {
            sigma: 0.1,
            sigma_rel: 0.0,
            seed: 0,
        }
    }
}

impl NoisyConfig {
    /// Wraps `inner`. Errors: a σ that is negative or not finite.
    pub fn build<S: TactileSensor>(&self, inner: S) -> Result<Noisy<S>> {
        let name = format!("noisy({})", inner.name());
        non_negative(&name, "NoisyConfig.sigma", self.sigma)?;
        non_negative(&name, "NoisyConfig.sigma_rel", self.sigma_rel)?;
        Ok(Noisy {
            inner,
            name,
            sigma: self.sigma as f64,
            sigma_rel: self.sigma_rel as f64,
            rng: seeded_rng(self.seed, NOISE_STREAM),
        })
    }
}

/// Additive and multiplicative Gaussian noise: each reading `r` becomes
/// `max(0, r·(1 + σ_rel·ε₁) + σ·ε₂)` with independent `ε₁, ε₂ ~ N(0, 1)` drawn fresh at every
/// read (ε₁ only if σ_rel > 0), computed in f64 and saturated at `f32::MAX`.
///
/// The clamp at 0 keeps readings physical (a force sensor does not read a pull), which biases
/// readings near 0 upwards: with no contact a reading is |σ·ε₂| half the time, mean ≈ 0.4·σ.
/// Put a [`Threshold`](crate::Threshold) with `min_force` ≈ 3σ on top to read clean zeros
/// without contact.
///
/// Deterministic: [`reset(seed)`](TactileSensor::reset) restarts the noise from `seed` (ChaCha8
/// on a stream of its own) and resets the inner sensor with the same seed.
#[derive(Debug, Clone)]
pub struct Noisy<S = Box<dyn TactileSensor>> {
    inner: S,
    name: String,
    sigma: f64,
    sigma_rel: f64,
    rng: ChaCha8Rng,
}

super::shared::wrapper_accessors!(Noisy);

impl<S: TactileSensor> TactileSensor for Noisy<S> {
    fn name(&self) -> &str {
        &self.name
    }
    fn len(&self) -> usize {
        self.inner.len()
    }
    fn labels(&self) -> Vec<String> {
        self.inner.labels()
    }
    fn read(&mut self, contacts: &[Contact], out: &mut [f32]) -> Result<()> {
        self.inner.read(contacts, out)?;
        for v in out.iter_mut() {
            let r = *v as f64;
            let mut x = r;
            if self.sigma_rel > 0.0 {
                let e1: f64 = self.rng.sample(StandardNormal);
                x += r * self.sigma_rel * e1;
            }
            let e2: f64 = self.rng.sample(StandardNormal);
            x += self.sigma * e2;
            *v = x.clamp(0.0, f32::MAX as f64) as f32;
        }
        Ok(())
    }
    fn reset(&mut self, seed: u64) {
        self.rng = seeded_rng(seed, NOISE_STREAM);
        self.inner.reset(seed);
    }
}
