//! The [`TactileSensor`] trait: contacts in, readings out.

use crate::{Result, SensorError};
use vt_sim::Contact;

/// A model of a tactile sensor: turns the contacts of one physics step into a fixed-length
/// vector of readings (N).
///
/// # Why a pure function of the contacts
/// A sensor never sees the simulator, only the [`Contact`]s that
/// [`Simulator::contacts`](vt_sim::Simulator::contacts) reported, so the same sensor runs on any
/// backend, on recorded contacts, and on hand-written contacts in tests; and sensor models
/// compose: a decorator ([`Noisy`](crate::Noisy), [`Threshold`](crate::Threshold),
/// [`DeadTaxels`](crate::DeadTaxels), [`Grouped`](crate::Grouped)) wraps any sensor and
/// rewrites its readings in place.
///
/// # Contract (checked by [`check_sensor`](crate::check_sensor))
/// - The layout is fixed when the sensor is built: [`len`](TactileSensor::len) readings, one
///   [`label`](TactileSensor::labels) each, and decorators keep their inner sensor's layout
///   (or append to it), so an index found once by [`reading_index`] stays valid.
/// - [`read`](TactileSensor::read) overwrites all of `out`; a buffer of another length is a
///   [`SensorError::WrongLength`], never a panic. It does not allocate (this runs every control
///   step).
/// - Given contacts with finite, non-negative normal forces, every reading is finite and ≥ 0.
/// - Stateful sensors (noise, random dead taxels) are deterministic: after
///   [`reset(seed)`](TactileSensor::reset), the same contacts give bitwise the same readings.
///
/// The trait is object safe; `Box<dyn TactileSensor>` is itself a `TactileSensor`.
pub trait TactileSensor: Send {
    /// A short name for errors and logs, e.g. "contact_force" or "noisy(contact_force)".
    fn name(&self) -> &str;

    /// Number of readings.
    fn len(&self) -> usize;

    /// Whether the sensor has no readings (no sensor built by this crate is empty).
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// One label per reading, in reading order (e.g. "ffdistal", "index"). Allocates: call it
    /// at setup, not in the control loop.
    fn labels(&self) -> Vec<String>;

    /// Writes the readings (N) for the contacts of the last physics step into `out`
    /// (`out.len() == self.len()`). On error, `out` holds zeros or partial readings and must
    /// not be used.
    fn read(&mut self, contacts: &[Contact], out: &mut [f32]) -> Result<()>;

    /// Restarts the sensor's random state from `seed` (call it with the episode seed at each
    /// environment reset). Stateless sensors ignore it; decorators forward it to the sensor
    /// they wrap.
    fn reset(&mut self, seed: u64) {
        let _ = seed;
    }
}

impl<S: TactileSensor + ?Sized> TactileSensor for Box<S> {
    fn name(&self) -> &str {
        (**self).name()
    }
    fn len(&self) -> usize {
        (**self).len()
    }
    fn labels(&self) -> Vec<String> {
        (**self).labels()
    }
    fn read(&mut self, contacts: &[Contact], out: &mut [f32]) -> Result<()> {
        (**self).read(contacts, out)
    }
    fn reset(&mut self, seed: u64) {
        (**self).reset(seed)
    }
}

/// The index of the reading labelled `label` (e.g. a finger's group reading), for looking up
/// readings at setup time; an unknown label is a [`SensorError::UnknownLabel`].
pub fn reading_index(sensor: &dyn TactileSensor, label: &str) -> Result<usize> {
    sensor
        .labels()
        .iter()
        .position(|l| l == label)
        .ok_or_else(|| SensorError::UnknownLabel {
            sensor: sensor.name().to_owned(),
            label: label.to_owned(),
        })
}

/// Returns a [`SensorError::WrongLength`] unless `out` has `expected` values.
pub(crate) fn check_len(name: &str, expected: usize, out: &[f32]) -> Result<()> {
    if out.len() == expected {
        Ok(())
    } else {
        Err(SensorError::WrongLength {
            sensor: name.to_owned(),
            expected,
            got: out.len(),
        })
    }
}

/// Returns a [`SensorError::DuplicateLabel`] if two labels are equal (setup time only).
pub(crate) fn check_unique_labels(name: &str, labels: &[String]) -> Result<()> {
    let mut seen = std::collections::HashSet::new();
    for l in labels {
        if !seen.insert(l.as_str()) {
            return Err(SensorError::DuplicateLabel {
                sensor: name.to_owned(),
                label: l.clone(),
            });
        }
    }
    Ok(())
}
