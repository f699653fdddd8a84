//! Prints the grasp-quality metric on the textbook cases and the median time of one evaluation
//! for growing numbers of random contacts on a sphere (timings are noisy on a shared machine).
//!
//! `cargo run --release -p vt-tasks --example grasp_quality`

use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use std::time::Instant;
use vt_tasks::grasp::quality::{GraspContact, GraspQualityConfig, TorqueScale};

fn on_sphere(d: Vector3<f64>, r: f64) -> GraspContact {
    let d = d.normalize();
    GraspContact::new(Point3::from(d * r), -d)
}

fn main() -> anyhow::Result<()> {
    let r = 0.035;
    let scale = TorqueScale {
        center: Point3::origin(),
        length: r,
    };
    let ring = |n: usize| -> Vec<GraspContact> {
        (0..n)
            .map(|k| {
                let a = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
                on_sphere(Vector3::new(a.cos(), a.sin(), 0.0), r)
            })
            .collect()
    };
    let tetra: Vec<GraspContact> = [(1., 1., 1.), (1., -1., -1.), (-1., 1., -1.), (-1., -1., 1.)]
        .iter()
        .map(|&(x, y, z)| on_sphere(Vector3::new(x, y, z), r))
        .collect();
    let cases = [
        ("1 contact", vec![on_sphere(Vector3::x(), r)]),
        ("2 antipodal", ring(2)),
        ("3 on the equator at 120°", ring(3)),
        ("4 tetrahedral", tetra),
    ];
    println!("sphere r = {r} m, L = r");
    for (mu, gamma) in [(0.5, 0.005), (0.5, 0.0), (1.0, 0.005), (0.0, 0.005)] {
        let q = GraspQualityConfig {
            friction: mu,
            torsional_friction: gamma,
            ..Default::default()
        }
        .build()?;
        for (name, c) in &cases {
            let rep = q.evaluate(c, &scale)?;
            println!(
                "μ={mu} γ={gamma}: {name:<26} force_closure={:<5} ε={:.5} ({} wrenches, {} facets)",
                rep.force_closure, rep.epsilon, rep.num_wrenches, rep.num_facets
            );
        }
    }
    let q = GraspQualityConfig::default().build()?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    for n in [3, 5, 8, 12, 16] {
        let mut times = Vec::new();
        let mut facets = 0;
        for _ in 0..9 {
            let c: Vec<GraspContact> = (0..n)
                .map(|_| {
                    on_sphere(
                        Vector3::new(
                            rng.gen_range(-1.0..1.0),
                            rng.gen_range(-1.0..1.0),
                            rng.gen_range(-1.0..1.0),
                        ),
                        r,
                    )
                })
                .collect();
            let t = Instant::now();
            let rep = q.evaluate(&c, &scale)?;
            times.push(t.elapsed().as_secs_f64());
            facets = facets.max(rep.num_facets);
        }
        times.sort_by(f64::total_cmp);
        println!(
            "{n:>2} random contacts ({} wrenches): median {:.2} ms, max {:.2} ms, up to {facets} facets",
            n * 10,
            times[4] * 1e3,
            times[8] * 1e3
        );
    }
    Ok(())
}
