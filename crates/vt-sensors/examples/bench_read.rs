//! Benchmark of `TactileSensor::read` on a hand-sized layout (16 sensing links, 5 groups of 3,
//! 24 contacts per step on link ids 0..40): nanoseconds per read, median of 7 runs.
//!
//! `cargo run --release -p vt-sensors --example bench_read`
//!
//! Timings are noisy on a shared machine; this is a benchmark, not a test.

use std::time::Instant;
use vt_sensors::*;
use vt_sim::{Body, Contact, LinkId, ObjectId};

fn sensor() -> ContactForceSensor {
    // Link ids spread as in a URDF with frames and knuckles between the sensing links.
    let links: Vec<SensingLink> = (0..16)
        .map(|i| SensingLink {
            link: LinkId(8 + 2 * i),
            label: format!("l{i}"),
        })
        .collect();
    let groups = (0..5)
        .map(|g| LinkGroup {
            label: format!("g{g}"),
            links: (0..3).map(|k| LinkId(8 + 2 * (1 + 3 * g + k))).collect(),
        })
        .collect();
    ContactForceSensor::new("bench", links, groups, TouchFilter::default()).unwrap()
}

fn frames() -> Vec<Vec<Contact>> {
    (0..64u64)
        .map(|f| {
            (0..24u64)
                .map(|i| {
                    let h = (f * 31 + i * 17) % 97;
                    Contact {
                        link: LinkId((h % 40) as usize),
                        other: if h % 5 == 0 {
                            Body::Table
                        } else {
                            Body::Object(ObjectId(0))
                        },
                        normal_force: (h as f32) * 0.1,
                        point: nalgebra::Point3::origin(),
                        normal: nalgebra::Vector3::z(),
                        penetration: 0.0,
                    }
                })
                .collect()
        })
        .collect()
}

fn median_ns(s: &mut dyn TactileSensor, frames: &[Vec<Contact>], reads: usize) -> f64 {
    let mut out = vec![0.0f32; s.len()];
    let mut runs: Vec<f64> = (0..7)
        .map(|_| {
            let t = Instant::now();
            for k in 0..reads {
                s.read(&frames[k % frames.len()], &mut out).unwrap();
                std::hint::black_box(&mut out);
            }
            t.elapsed().as_nanos() as f64 / reads as f64
        })
        .collect();
    runs.sort_by(f64::total_cmp);
    runs[3]
}

fn main() {
    let frames = frames();
    let reads = 200_000;
    let mut plain = sensor();
    println!(
        "contact_force (21 readings, 24 contacts): {:.0} ns/read",
        median_ns(&mut plain, &frames, reads)
    );
    let mut stack = ThresholdConfig::default()
        .build(
            NoisyConfig {
                sigma: 0.1,
                sigma_rel: 0.05,
                seed: 0,
            }
            .build(
                DeadTaxelsConfig {
                    fraction: 0.1,
                    ..Default::default()
                }
                .build(sensor())
                .unwrap(),
            )
            .unwrap(),
        )
        .unwrap();
    let ns = median_ns(&mut stack, &frames, reads);
    println!("{}: {ns:.0} ns/read", stack.name());
}
