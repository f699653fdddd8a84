//! TEMPORARY stand-in (replaced by the grasp-quality module being written on branch `viz`):
//! soft-finger friction cones, Ferrari–Canny ε by support-function sampling.

use nalgebra::{Point3, Vector3, Vector6};
use serde::{Deserialize, Serialize};

/// Friction model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Friction {
    /// Coulomb coefficient.
    pub mu: f64,
    /// Torsional coefficient (m).
    pub torsional: f64,
    /// Cone edges.
    pub edges: usize,
}

impl Default for Friction {
    fn default() -> Self {
        Self {
            mu: 1.0,
            torsional: 0.005,
            edges: 8,
        }
    }
}

/// (force closure, ε).
pub fn ferrari_canny(
    contacts: &[(Point3<f64>, Vector3<f64>)],
    f: &Friction,
    center: &Point3<f64>,
    scale: f64,
) -> crate::Result<(bool, f64)> {
    let mut w = Vec::new();
    for (p, n) in contacts {
        let n = n.normalize();
        let t1 = n
            .cross(&if n.x.abs() < 0.9 {
                Vector3::x()
            } else {
                Vector3::y()
            })
            .normalize();
        let t2 = n.cross(&t1);
        let r = (p - center) / scale;
        for k in 0..f.edges {
            let a = std::f64::consts::TAU * k as f64 / f.edges as f64;
            let fv = n + (t1 * a.cos() + t2 * a.sin()) * f.mu;
            let tq = r.cross(&fv);
            w.push(Vector6::new(fv.x, fv.y, fv.z, tq.x, tq.y, tq.z));
        }
        for s in [-1.0, 1.0] {
            let tq = r.cross(&n) + n * (s * f.torsional / scale);
            w.push(Vector6::new(n.x, n.y, n.z, tq.x, tq.y, tq.z));
        }
    }
    if w.len() < 7 {
        return Ok((false, 0.0));
    }
    // min over directions of max_i <w_i, d>
    let mut rng_state = 12345u64;
    let mut next = || {
        rng_state = rng_state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((rng_state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    let mut eps = f64::INFINITY;
    for _ in 0..4000 {
        let d = Vector6::new(next(), next(), next(), next(), next(), next()).normalize();
        let h = w
            .iter()
            .map(|wi| wi.dot(&d))
            .fold(f64::NEG_INFINITY, f64::max);
        eps = eps.min(h);
    }
    Ok((eps > 0.0, eps.max(0.0)))
}
