//! [`Threshold`]: a dead band at small forces and optional saturation.

use super::shared::non_negative;
use crate::{Result, SensorError, TactileSensor};
use serde::{Deserialize, Serialize};
use vt_sim::Contact;

/// Configuration of [`Threshold`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ThresholdConfig {
    /// Readings strictly below this force read 0 (N) (default: 0.3 = 3 × [`NoisyConfig`]'s
    /// default σ, so that `Threshold(Noisy(..))` reads 0 without contact 99.7 % of the time).
    ///
    /// [`NoisyConfig`]: crate::NoisyConfig
    pub min_force: f32,
    /// Readings above this force read `max_force` (N), like a sensor at the end of its range
    /// (default: `None` = no saturation). Must be ≥ `min_force`.
    pub max_force: Option<f32>,
}

impl Default for ThresholdConfig {
    fn default() -> Self {
        Self {
            min_force: 0.3,
            max_force: None,
        }
    }
}

impl ThresholdConfig {
    /// Wraps `inner`. Errors: a negative or non-finite force, `max_force < min_force`.
    pub fn build<S: TactileSensor>(&self, inner: S) -> Result<Threshold<S>> {
        let name = format!("threshold({})", inner.name());
        non_negative(&name, "ThresholdConfig.min_force", self.min_force)?;
        if let Some(max) = self.max_force {
            non_negative(&name, "ThresholdConfig.max_force", max)?;
            if max < self.min_force {
                return Err(SensorError::InvalidParameter {
                    sensor: name,
                    parameter: "ThresholdConfig.max_force",
                    value: max as f64,
                    message: "must be >= min_force",
                });
            }
        }
        Ok(Threshold {
            inner,
            name,
            min_force: self.min_force,
            max_force: self.max_force.unwrap_or(f32::INFINITY),
        })
    }
}

/// Dead band and saturation: a reading `r < min_force` reads 0, a reading `r > max_force` reads
/// `max_force`, any other reads `r`. Why: real force sensors do not register light touches and
/// saturate at the end of their range; a dead band also turns noise without contact into clean
/// zeros.
#[derive(Debug, Clone)]
pub struct Threshold<S = Box<dyn TactileSensor>> {
    inner: S,
    name: String,
    min_force: f32,
    max_force: f32,
}

super::shared::wrapper_accessors!(Threshold);

impl<S: TactileSensor> TactileSensor for Threshold<S> {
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
            if *v < self.min_force {
                *v = 0.0;
            } else if *v > self.max_force {
                *v = self.max_force;
            }
        }
        Ok(())
    }
    fn reset(&mut self, seed: u64) {
        self.inner.reset(seed);
    }
}
