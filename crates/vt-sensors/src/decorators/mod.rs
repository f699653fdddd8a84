//! Decorators: sensor models that wrap any [`TactileSensor`](crate::TactileSensor) and rewrite
//! its readings in place, so that sensor imperfections compose (e.g.
//! `Threshold(Noisy(ContactForceSensor))`) instead of being options of every sensor.

mod dead_taxels;
mod grouped;
mod noisy;
mod shared;
mod threshold;

pub use dead_taxels::{DeadTaxels, DeadTaxelsConfig};
pub use grouped::{Grouped, GroupedConfig};
pub use noisy::{Noisy, NoisyConfig};
pub use threshold::{Threshold, ThresholdConfig};
