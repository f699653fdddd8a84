//! What the decorators share: seeding, parameter validation, accessors.

/// `inner`, `inner_mut` and `into_inner` for a decorator whose wrapped sensor is the field
/// `inner`.
macro_rules! wrapper_accessors {
    ($ty:ident) => {
        impl<S: $crate::TactileSensor> $ty<S> {
            /// The wrapped sensor.
            pub fn inner(&self) -> &S {
                &self.inner
            }
            /// The wrapped sensor, mutably.
            pub fn inner_mut(&mut self) -> &mut S {
                &mut self.inner
            }
            /// Unwraps the sensor.
            pub fn into_inner(self) -> S {
                self.inner
            }
        }
    };
}
pub(crate) use wrapper_accessors;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The generator of a decorator: ChaCha8 seeded from `seed`, on a stream of its own, so that
/// stacked decorators reset with the same seed draw independent numbers.
pub(super) fn seeded_rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

/// Stream of [`Noisy`](crate::Noisy)'s generator.
pub(super) const NOISE_STREAM: u64 = 1;
/// Stream of [`DeadTaxels`](crate::DeadTaxels)' generator.
pub(super) const DEAD_TAXELS_STREAM: u64 = 2;

/// `Ok(())` if `value` is finite and ≥ 0, else an [`InvalidParameter`](crate::SensorError::InvalidParameter).
pub(super) fn non_negative(sensor: &str, parameter: &'static str, value: f32) -> crate::Result<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(crate::SensorError::InvalidParameter {
            sensor: sensor.to_owned(),
            parameter,
            value: value as f64,
            message: "must be finite and >= 0",
        })
    }
}
