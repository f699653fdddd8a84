//! [`DeadTaxels`]: readings that always read 0, listed or drawn at random.

use super::shared::{seeded_rng, DEAD_TAXELS_STREAM};
use crate::{Result, SensorError, TactileSensor};
use rand::Rng;
use serde::{Deserialize, Serialize};
use vt_sim::Contact;

/// Configuration of [`DeadTaxels`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DeadTaxelsConfig {
    /// Reading indices that are always dead (default: none).
    pub indices: Vec<usize>,
    /// Fraction of the other readings that are dead, drawn anew at every
    /// [`reset`](TactileSensor::reset): `round(fraction · len)` readings (at most all those
    /// not listed in `indices`), uniformly without replacement (default: 0.0). In [0, 1].
    pub fraction: f32,
    /// Seed of the random choice until the first reset (default: 0).
    pub seed: u64,
}

impl Default for DeadTaxelsConfig {
    fn default() -> Self {
        Self {
            indices: Vec::new(),
            fraction: 0.0,
            seed: 0,
        }
    }
}

impl DeadTaxelsConfig {
    /// Wraps `inner`. Errors: an index ≥ `inner.len()`, a fraction outside [0, 1].
    pub fn build<S: TactileSensor>(&self, inner: S) -> Result<DeadTaxels<S>> {
        let name = format!("dead_taxels({})", inner.name());
        let n = inner.len();
        if !(self.fraction.is_finite() && (0.0..=1.0).contains(&self.fraction)) {
            return Err(SensorError::InvalidParameter {
                sensor: name,
                parameter: "DeadTaxelsConfig.fraction",
                value: self.fraction as f64,
                message: "must be in [0, 1]",
            });
        }
        let mut listed = vec![false; n];
        for &i in &self.indices {
            if i >= n {
                return Err(SensorError::IndexOutOfRange {
                    sensor: name,
                    index: i,
                    len: n,
                });
            }
            listed[i] = true;
        }
        let candidates = Vec::with_capacity(n);
        let mut d = DeadTaxels {
            inner,
            name,
            num_random: (self.fraction as f64 * n as f64).round() as usize,
            dead: listed.clone(),
            listed,
            candidates,
        };
        d.draw(self.seed);
        Ok(d)
    }
}

/// Dead taxels: the readings listed in the configuration, plus a random set drawn at each
/// [`reset(seed)`](TactileSensor::reset), always read 0. Why: real tactile skins lose taxels
/// and cables; a policy that is trained with random dead taxels does not rely on any single one.
///
/// Indices are reading indices of the wrapped sensor. To make a dead link drop out of a
/// per-finger sum too, wrap a link-only [`ContactForceSensor`](crate::ContactForceSensor) and
/// put [`Grouped`](crate::Grouped) on top; a group reading of the inner sensor is itself just
/// one reading here.
#[derive(Debug, Clone)]
pub struct DeadTaxels<S = Box<dyn TactileSensor>> {
    inner: S,
    name: String,
    num_random: usize,
    listed: Vec<bool>,
    dead: Vec<bool>,
    /// Scratch for the draw (capacity `len`, so a reset does not allocate).
    candidates: Vec<usize>,
}

super::shared::wrapper_accessors!(DeadTaxels);

impl<S: TactileSensor> DeadTaxels<S> {
    /// The indices of the readings that are dead now, ascending.
    pub fn dead_indices(&self) -> Vec<usize> {
        (0..self.dead.len()).filter(|&i| self.dead[i]).collect()
    }

    /// Draws the random dead set: a partial Fisher–Yates shuffle of the readings not listed.
    fn draw(&mut self, seed: u64) {
        let mut rng = seeded_rng(seed, DEAD_TAXELS_STREAM);
        self.dead.copy_from_slice(&self.listed);
        self.candidates.clear();
        self.candidates
            .extend((0..self.listed.len()).filter(|&i| !self.listed[i]));
        let k = self.num_random.min(self.candidates.len());
        for i in 0..k {
            let j = rng.gen_range(i..self.candidates.len());
            self.candidates.swap(i, j);
            self.dead[self.candidates[i]] = true;
        }
    }
}

impl<S: TactileSensor> TactileSensor for DeadTaxels<S> {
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
        for (v, &dead) in out.iter_mut().zip(&self.dead) {
            if dead {
                *v = 0.0;
            }
        }
        Ok(())
    }
    fn reset(&mut self, seed: u64) {
        self.draw(seed);
        self.inner.reset(seed);
    }
}
