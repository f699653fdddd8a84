//! vt-sensors: models of tactile sensors, from simulated contacts to readings in newtons.
//!
//! Why a crate of its own: what the agents feel is a modelling choice as much as the physics
//! is, so it is kept apart from both the simulator (which reports raw [`vt_sim::Contact`]s) and
//! the tasks (which decide which links are sensed). A sensor is a pure function of the contacts
//! of one step, so it runs on any [`vt_sim::Simulator`] backend, on recorded contacts, and on
//! hand-written contacts in tests.
//!
//! - [`TactileSensor`]: the trait (contacts in, a fixed-length vector of readings out, no
//!   allocation); [`reading_index`] finds a reading by label.
//! - [`ContactForceSensor`] ([`ContactForceConfig`]): the normal force on each sensing link and
//!   the per-group force magnitude, e.g. per finger (paper, "The Grasping Phase": "the
//!   magnitude of contact force feedback from sensors on the finger").
//! - Decorators wrapping any sensor: [`Noisy`] (seeded Gaussian noise), [`Threshold`] (dead band
//!   and saturation), [`DeadTaxels`] (readings stuck at 0), [`Grouped`] (group sums over the
//!   decorated readings).
//! - For tests: [`DummySensor`] (fixed or scripted readings) and [`check_sensor`], the
//!   conformance check every sensor passes.
//! - Errors: [`SensorError`].
#![warn(missing_docs)]

mod conformance;
mod contact_force;
mod decorators;
mod dummy;
mod error;
mod groups;
mod sensor;

pub use conformance::check_sensor;
pub use contact_force::{
    ContactForceConfig, ContactForceSensor, GroupConfig, LinkGroup, SensingLink, TouchFilter,
};
pub use decorators::{
    DeadTaxels, DeadTaxelsConfig, Grouped, GroupedConfig, Noisy, NoisyConfig, Threshold,
    ThresholdConfig,
};
pub use dummy::DummySensor;
pub use error::{Result, SensorError};
pub use sensor::{reading_index, TactileSensor};
