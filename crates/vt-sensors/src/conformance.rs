//! [`check_sensor`]: the behaviour every [`TactileSensor`] must show, shipped as library code so
//! that every sensor and decorator (this crate's and a user's) is tested against the same
//! contract.

use crate::{Result, SensorError, TactileSensor};
use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vt_sim::{Body, Contact, LinkId, ObjectId};

/// Number of contact frames the check feeds the sensor.
const FRAMES: usize = 24;

/// Checks the [`TactileSensor`] contract (see the trait docs) on `sensor`:
///
/// 1. `name()` is not empty, `len() ≥ 1`, `labels()` has `len()` entries, all distinct;
/// 2. a buffer of length `len() + 1` or `len() − 1` is a [`SensorError::WrongLength`];
/// 3. on seeded synthetic contacts (no contacts at all; light, heavy and `1e37` N forces;
///    link ids 0..256 with objects, the table and other links; a final frame of 40 contacts of
///    `1e37` N on every link id below 64), every `read` succeeds and every
///    reading is finite and ≥ 0;
/// 4. determinism: after `reset(s)` the same contacts give bitwise the same readings, whatever
///    `out` held before the read (so `read` overwrites all of it), and a second `reset(s)`
///    gives the same again.
///
/// The sensor is left reset with seed 0. Returns the first failure as a
/// [`SensorError::Conformance`] (or the sensor's own error if a valid read fails).
pub fn check_sensor(sensor: &mut dyn TactileSensor) -> Result<()> {
    let name = sensor.name().to_owned();
    let fail = |check: &'static str, message: String| SensorError::Conformance {
        sensor: name.clone(),
        check,
        message,
    };
    if name.is_empty() {
        return Err(fail("name", "name() is empty".into()));
    }
    let n = sensor.len();
    if n == 0 {
        return Err(fail("len", "len() is 0".into()));
    }
    let labels = sensor.labels();
    if labels.len() != n {
        return Err(fail(
            "labels",
            format!("len() = {n} but labels() has {} entries", labels.len()),
        ));
    }
    if let Some(dup) = labels
        .iter()
        .enumerate()
        .find(|(i, l)| labels[..*i].contains(l))
    {
        return Err(fail("labels", format!("label `{}` repeats", dup.1)));
    }
    for bad in [n + 1, n - 1] {
        let mut out = vec![0.0; bad];
        match sensor.read(&[], &mut out) {
            Err(SensorError::WrongLength { .. }) => {}
            other => {
                return Err(fail(
                    "wrong length",
                    format!("read into {bad} values for {n} readings gave {other:?}"),
                ))
            }
        }
    }

    let frames = synthetic_contacts();
    let run = |sensor: &mut dyn TactileSensor, seed: u64, prefill: f32| -> Result<Vec<u32>> {
        sensor.reset(seed);
        let mut out = vec![0.0f32; n];
        let mut trace = Vec::with_capacity(n * frames.len());
        for (k, contacts) in frames.iter().enumerate() {
            out.fill(prefill);
            sensor.read(contacts, &mut out)?;
            if let Some((i, v)) = out
                .iter()
                .enumerate()
                .find(|(_, v)| !(v.is_finite() && **v >= 0.0))
            {
                return Err(SensorError::Conformance {
                    sensor: sensor.name().to_owned(),
                    check: "readings",
                    message: format!(
                        "frame {k} ({} contacts): reading {i} (`{}`) = {v}",
                        contacts.len(),
                        labels[i]
                    ),
                });
            }
            trace.extend(out.iter().map(|v| v.to_bits()));
        }
        Ok(trace)
    };
    for seed in [3u64, 0x5eed] {
        let a = run(sensor, seed, 0.0)?;
        let b = run(sensor, seed, 12345.5)?;
        if a != b {
            return Err(fail(
                "determinism",
                format!("reset({seed}) then the same contacts gave different readings (or read kept values from `out`)"),
            ));
        }
    }
    sensor.reset(0);
    Ok(())
}

/// Seeded contact frames covering the cases a sensor meets (see [`check_sensor`]).
fn synthetic_contacts() -> Vec<Vec<Contact>> {
    let mut rng = ChaCha8Rng::seed_from_u64(0xc0_47ac7);
    let mut frames = vec![Vec::new()];
    for k in 1..FRAMES - 1 {
        let count = rng.gen_range(0..48);
        let contacts = (0..count)
            .map(|_| {
                let link = if rng.gen_bool(0.8) {
                    rng.gen_range(0..64)
                } else {
                    rng.gen_range(0..256)
                };
                let other = match rng.gen_range(0..3) {
                    0 => Body::Object(ObjectId(rng.gen_range(0..3))),
                    1 => Body::Table,
                    _ => Body::Link(LinkId(rng.gen_range(0..64))),
                };
                let normal_force = match k % 4 {
                    0 => 0.0,
                    1 | 2 => rng.gen_range(0.0..50.0),
                    _ => rng.gen_range(0.0f32..1.0).powi(4) * 2e3,
                };
                Contact {
                    link: LinkId(link),
                    other,
                    normal_force,
                    point: Point3::new(0.0, 0.0, 0.0),
                    normal: Vector3::z(),
                    penetration: 0.0,
                }
            })
            .collect();
        frames.push(contacts);
    }
    // Forty 1e37 N contacts on every link id below 64: sums overflow f32 unless saturated.
    frames.push(
        (0..64 * 40)
            .map(|i| Contact {
                link: LinkId(i % 64),
                other: Body::Object(ObjectId(0)),
                normal_force: 1e37,
                point: Point3::new(0.0, 0.0, 0.0),
                normal: Vector3::z(),
                penetration: 0.0,
            })
            .collect(),
    );
    frames
}
