//! Unit tests of the quality metrics on analytic cases (a sphere's antipodal contacts, …).

use super::*;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};

const R: f64 = 0.05;

fn sphere_scale() -> TorqueScale {
    TorqueScale {
        center: Point3::origin(),
        length: R,
    }
}

/// A contact on the sphere of radius R at unit direction `d` (outward), pushing inward.
fn on_sphere(d: Vector3<f64>) -> GraspContact {
    let d = d.normalize();
    GraspContact::new(Point3::from(d * R), -d)
}

fn quality(mu: f64, gamma: f64) -> GraspQuality {
    GraspQualityConfig {
        friction: mu,
        torsional_friction: gamma,
        ..GraspQualityConfig::default()
    }
    .build()
    .unwrap()
}

fn antipodal() -> Vec<GraspContact> {
    vec![on_sphere(Vector3::x()), on_sphere(-Vector3::x())]
}

fn equator3() -> Vec<GraspContact> {
    (0..3)
        .map(|k| {
            let a = 2.0 * std::f64::consts::PI * k as f64 / 3.0;
            on_sphere(Vector3::new(a.cos(), a.sin(), 0.0))
        })
        .collect()
}

fn tetrahedron() -> Vec<GraspContact> {
    [
        (1.0, 1.0, 1.0),
        (1.0, -1.0, -1.0),
        (-1.0, 1.0, -1.0),
        (-1.0, -1.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| on_sphere(Vector3::new(x, y, z)))
    .collect()
}

/// Deterministic pseudo-random unit directions in 6-D.
fn directions(n: usize, seed: u64) -> Vec<Wrench> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let v: Wrench = std::array::from_fn(|_| rng.gen_range(-1.0..1.0));
            let l = norm(&v);
            v.map(|x| x / l)
        })
        .collect()
}

/// ε is certified: the weakest direction's support equals it, and no sampled direction
/// has a smaller support (the ε-ball is inside the hull).
fn check_certificate(w: &[Wrench], rep: &QualityReport) {
    assert!((norm(&rep.weakest_direction) - 1.0).abs() < 1e-9);
    let s = support(w, &rep.weakest_direction);
    assert!(
        (s - rep.signed_distance).abs() < 1e-9,
        "support {s} vs {}",
        rep.signed_distance
    );
    if !rep.force_closure {
        assert!(
            rep.epsilon == 0.0 && s <= 1e-9,
            "not closed but support {s}"
        );
        return;
    }
    for u in directions(2000, 7) {
        let h = support(w, &u);
        assert!(h >= rep.epsilon - 1e-9, "support {h} < ε {}", rep.epsilon);
    }
}

#[test]
fn two_antipodal_soft_contacts_on_a_sphere_are_force_closure() {
    let q = GraspQualityConfig::default().build().unwrap();
    let rep = q.evaluate(&antipodal(), &sphere_scale()).unwrap();
    assert!(rep.force_closure, "{rep:?}");
    assert_eq!(rep.num_wrenches, 2 * (8 + 2));
    check_certificate(&q.wrenches(&antipodal(), &sphere_scale()).unwrap(), &rep);
    // Hand-derived (see `antipodal_epsilon_matches_the_closed_form`).
    assert!(
        rep.epsilon > 0.09 && rep.epsilon < 0.1,
        "ε = {}",
        rep.epsilon
    );
}

#[test]
fn lift_capacity_of_a_pinch_is_its_friction_and_falls_off_centre() {
    // Two antipodal contacts on the equator carry the weight by friction alone: an upward
    // force of at most μ per unit total normal force (μ cos(π/k) with k cone edges when
    // no edge points straight up).
    let mu = 0.5;
    let q = quality(mu, 0.01);
    let rep = q.evaluate(&antipodal(), &sphere_scale()).unwrap();
    let k = GraspQualityConfig::default().cone_edges as f64;
    assert!(
        rep.lift <= mu + 1e-9 && rep.lift >= mu * (std::f64::consts::PI / k).cos() - 1e-9,
        "lift {}",
        rep.lift
    );
    // The same pinch (flat faces, normals ∓x) moved off the centre of mass along y: the
    // friction that lifts now also twists the object, and only torsion resists the twist.
    let pinch = |d: f64| {
        vec![
            GraspContact::new(Point3::new(R, d, 0.0), -Vector3::x()),
            GraspContact::new(Point3::new(-R, d, 0.0), Vector3::x()),
        ]
    };
    let lifts: Vec<f64> = [0.0, 0.01, 0.03]
        .iter()
        .map(|&d| q.evaluate(&pinch(d), &sphere_scale()).unwrap().lift)
        .collect();
    assert!((lifts[0] - rep.lift).abs() < 1e-9, "{lifts:?}");
    assert!(
        lifts[0] > lifts[1] && lifts[1] > lifts[2] && lifts[2] > 0.0,
        "{lifts:?}"
    );
    // Not force closure: nothing is carried.
    let one = q
        .evaluate(&[on_sphere(-Vector3::z())], &sphere_scale())
        .unwrap();
    assert_eq!(one.lift, 0.0);
}

#[test]
fn one_contact_is_not_force_closure() {
    let q = GraspQualityConfig::default().build().unwrap();
    let rep = q
        .evaluate(&[on_sphere(Vector3::x())], &sphere_scale())
        .unwrap();
    assert!(!rep.force_closure);
    assert_eq!(rep.epsilon, 0.0);
    assert!(rep.signed_distance <= 0.0);
    // The weakest direction is a wrench the contact cannot produce (support ≤ 0): the
    // contact only pushes along −x.
    let w = q
        .wrenches(&[on_sphere(Vector3::x())], &sphere_scale())
        .unwrap();
    assert!(support(&w, &rep.weakest_direction) <= 1e-12);
    // No contacts at all: also just "not force closure".
    let none = q.evaluate(&[], &sphere_scale()).unwrap();
    assert!(!none.force_closure && none.epsilon == 0.0);
}

#[test]
fn two_antipodal_frictionless_or_hard_contacts_are_not_force_closure() {
    let frictionless = quality(0.0, 0.0)
        .evaluate(&antipodal(), &sphere_scale())
        .unwrap();
    assert!(!frictionless.force_closure);
    assert_eq!(frictionless.num_wrenches, 2);
    // Friction but hard point contacts: no torque about the line joining them.
    let hard = quality(0.5, 0.0)
        .evaluate(&antipodal(), &sphere_scale())
        .unwrap();
    assert!(!hard.force_closure, "{hard:?}");
    let w = quality(0.5, 0.0)
        .wrenches(&antipodal(), &sphere_scale())
        .unwrap();
    let about_x = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0];
    assert!(support(&w, &about_x).abs() < 1e-12);
    assert!(support(&w, &hard.weakest_direction) <= 1e-9);
}

#[test]
fn three_contacts_at_120_degrees_on_the_equator_are_force_closure() {
    for gamma in [0.0, 0.005] {
        let q = quality(0.5, gamma);
        let rep = q.evaluate(&equator3(), &sphere_scale()).unwrap();
        assert!(rep.force_closure, "γ = {gamma}: {rep:?}");
        check_certificate(&q.wrenches(&equator3(), &sphere_scale()).unwrap(), &rep);
    }
    // Without friction three contacts cannot hold anything.
    assert!(
        !quality(0.0, 0.005)
            .evaluate(&equator3(), &sphere_scale())
            .unwrap()
            .force_closure
    );
}

#[test]
fn epsilon_grows_with_friction() {
    let eps: Vec<f64> = [0.1, 0.2, 0.4, 0.6, 0.8, 1.0]
        .iter()
        .map(|&mu| {
            quality(mu, 0.005)
                .evaluate(&equator3(), &sphere_scale())
                .unwrap()
                .epsilon
        })
        .collect();
    for w in eps.windows(2) {
        assert!(w[1] > w[0], "ε not increasing in μ: {eps:?}");
    }
}

#[test]
fn epsilon_is_invariant_to_rigid_motion() {
    let q = GraspQualityConfig::default().build().unwrap();
    let t = Isometry3::from_parts(
        Translation3::new(0.3, -0.2, 0.7),
        UnitQuaternion::from_euler_angles(0.4, -1.1, 2.3),
    );
    for contacts in [antipodal(), equator3(), tetrahedron()] {
        let base = q.evaluate(&contacts, &sphere_scale()).unwrap();
        let moved: Vec<GraspContact> = contacts
            .iter()
            .map(|c| GraspContact::new(t * c.point, t * c.normal))
            .collect();
        let scale = TorqueScale {
            center: t * Point3::origin(),
            length: R,
        };
        let rep = q.evaluate(&moved, &scale).unwrap();
        assert!(
            (rep.epsilon - base.epsilon).abs() < 1e-9,
            "{} vs {}",
            rep.epsilon,
            base.epsilon
        );
        assert_eq!(rep.force_closure, base.force_closure);
    }
}

#[test]
fn epsilon_is_invariant_to_the_unit_of_length() {
    // Scaling the object, the contacts and γ by 10 changes nothing: ε is dimensionless.
    let q1 = quality(0.5, 0.005);
    let q10 = quality(0.5, 0.05);
    let big: Vec<GraspContact> = tetrahedron()
        .iter()
        .map(|c| GraspContact::new(Point3::from(c.point.coords * 10.0), c.normal))
        .collect();
    let s10 = TorqueScale {
        center: Point3::origin(),
        length: 10.0 * R,
    };
    let a = q1
        .evaluate(&tetrahedron(), &sphere_scale())
        .unwrap()
        .epsilon;
    let b = q10.evaluate(&big, &s10).unwrap().epsilon;
    assert!((a - b).abs() < 1e-9, "{a} vs {b}");
}

#[test]
fn tetrahedral_grasp_beats_three_on_the_equator() {
    let q = GraspQualityConfig::default().build().unwrap();
    let e3 = q.evaluate(&equator3(), &sphere_scale()).unwrap();
    let e4 = q.evaluate(&tetrahedron(), &sphere_scale()).unwrap();
    assert!(e4.force_closure && e3.force_closure);
    assert!(
        e4.epsilon > e3.epsilon,
        "tetra {} vs equator {}",
        e4.epsilon,
        e3.epsilon
    );
    check_certificate(&q.wrenches(&tetrahedron(), &sphere_scale()).unwrap(), &e4);
}

#[test]
fn six_frictionless_soft_contacts_match_the_free_sum_value() {
    // Contacts at ±x, ±y, ±z of a sphere, μ = 0, torsion γ: the wrenches are (±e, ±g·e)
    // with g = γ/L on each axis e, three orthogonal rectangles [−1,1]×[−g,g]. The hull of
    // their union (a free sum) has its nearest facet at 1/√(3/g²) = g/√3.
    let contacts: Vec<GraspContact> = [
        Vector3::x(),
        -Vector3::x(),
        Vector3::y(),
        -Vector3::y(),
        Vector3::z(),
        -Vector3::z(),
    ]
    .into_iter()
    .map(on_sphere)
    .collect();
    let gamma = 0.005;
    let rep = quality(0.0, gamma)
        .evaluate(&contacts, &sphere_scale())
        .unwrap();
    let g = gamma / R;
    assert!(rep.force_closure);
    assert!(
        (rep.epsilon - g / 3f64.sqrt()).abs() < 1e-12,
        "ε = {}, expected {}",
        rep.epsilon,
        g / 3f64.sqrt()
    );
}

#[test]
fn antipodal_epsilon_matches_the_closed_form() {
    // Two antipodal soft contacts on a sphere, L = R. In coordinates (f_x, τ_x) and the
    // rotated tangential blocks a = (u + Rᵀv)/√2, b = (u − Rᵀv)/√2 (u = (f_y, f_z),
    // v = (τ_y, τ_z)/L), contact +x contributes the octagon √2·μ·e_k in block a and ±g in
    // τ_x, contact −x the same octagon in block b: the weakest direction has f_x = 0 and
    // equal support c·|x| in three blocks with c = √2 μ cos(π/8) (a, b) and g (τ_x), so
    // ε = 1/√(2/c² + 1/g²).
    for (mu, gamma) in [(0.5, 0.005), (0.3, 0.002), (1.0, 0.01)] {
        let rep = quality(mu, gamma)
            .evaluate(&antipodal(), &sphere_scale())
            .unwrap();
        let c = 2f64.sqrt() * mu * (std::f64::consts::PI / 8.0).cos();
        let g = gamma / R;
        let expected = 1.0 / (2.0 / (c * c) + 1.0 / (g * g)).sqrt();
        assert!(
            (rep.epsilon - expected).abs() < 1e-9,
            "μ {mu} γ {gamma}: ε = {}, expected {expected}",
            rep.epsilon
        );
    }
}

#[test]
fn known_polytopes() {
    // The cross-polytope ±e_i: nearest facet at 1/√6. The hypercube {±1}^6: at 1.
    let cross: Vec<Wrench> = (0..12)
        .map(|i| {
            std::array::from_fn(|k| {
                if k == i / 2 {
                    if i % 2 == 0 {
                        1.0
                    } else {
                        -1.0
                    }
                } else {
                    0.0
                }
            })
        })
        .collect();
    let rep = wrench_space_quality(&cross).unwrap();
    assert!(
        (rep.epsilon - 1.0 / 6f64.sqrt()).abs() < 1e-12,
        "{}",
        rep.epsilon
    );
    assert_eq!(rep.num_facets, 64);
    let cube: Vec<Wrench> = (0..64)
        .map(|b: usize| std::array::from_fn(|k| if b >> k & 1 == 1 { 1.0 } else { -1.0 }))
        .collect();
    let rep = wrench_space_quality(&cube).unwrap();
    assert!((rep.epsilon - 1.0).abs() < 1e-12, "{}", rep.epsilon);
    // A simplex not containing the origin: not force closure, a separating direction.
    let shifted: Vec<Wrench> = cross
        .iter()
        .map(|w| std::array::from_fn(|k| w[k] + if k == 0 { 2.0 } else { 0.0 }))
        .collect();
    let rep = wrench_space_quality(&shifted).unwrap();
    assert!(!rep.force_closure && rep.signed_distance < 0.0);
    assert!((support(&shifted, &rep.weakest_direction) - rep.signed_distance).abs() < 1e-12);
    // Translating the cross-polytope by 0.1 along e_1: facet (s₁..s₆)/√6 moves to offset
    // (1 + 0.1·s₁)/√6, nearest for s₁ = −1: ε = 0.9/√6.
    let moved: Vec<Wrench> = cross
        .iter()
        .map(|w| std::array::from_fn(|k| w[k] + if k == 0 { 0.1 } else { 0.0 }))
        .collect();
    let rep = wrench_space_quality(&moved).unwrap();
    // The ray along +z leaves through the facets with s₃ = +1 at t = 1 + 0.1·s₁ ≥ 0.9.
    assert!((rep.lift - 0.9).abs() < 1e-12, "lift {}", rep.lift);
    assert!(
        (rep.epsilon - 0.9 / 6f64.sqrt()).abs() < 1e-12,
        "{}",
        rep.epsilon
    );
}

#[test]
fn random_grasps_are_certified() {
    // Random contacts on a sphere and a box-like cloud: whatever the hull says is checked
    // against the support function in 2000 directions.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let q = GraspQualityConfig::default().build().unwrap();
    let mut closures = 0;
    for _ in 0..12 {
        let n = rng.gen_range(2..=6);
        let contacts: Vec<GraspContact> = (0..n)
            .map(|_| {
                let d = Vector3::new(
                    rng.gen_range(-1.0..1.0),
                    rng.gen_range(-1.0..1.0),
                    rng.gen_range(-1.0..1.0),
                );
                on_sphere(d)
            })
            .collect();
        let w = q.wrenches(&contacts, &sphere_scale()).unwrap();
        let rep = wrench_space_quality(&w).unwrap();
        closures += rep.force_closure as usize;
        check_certificate(&w, &rep);
    }
    assert!(closures > 0 && closures < 12, "{closures} of 12 closed");
}

#[test]
fn degenerate_input_is_handled() {
    let q = GraspQualityConfig::default().build().unwrap();
    // Coincident contacts: lower-dimensional, not force closure, no panic.
    let same = [on_sphere(Vector3::x()); 4];
    let rep = q.evaluate(&same, &sphere_scale()).unwrap();
    assert!(!rep.force_closure && rep.epsilon == 0.0);
    // Fewer than 7 wrenches.
    let rep = wrench_space_quality(&[[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]; 3]).unwrap();
    assert!(!rep.force_closure);
    assert!(wrench_space_quality(&[]).unwrap().epsilon == 0.0);
    assert!(wrench_space_quality(&[[0.0; 6]; 10]).unwrap().epsilon == 0.0);
    // Coplanar contact points (all on one face of a box), normals all the same: no closure.
    let face: Vec<GraspContact> = (0..5)
        .map(|i| {
            GraspContact::new(
                Point3::new(0.01 * i as f64, 0.02 * (i % 2) as f64, 0.03),
                -Vector3::z(),
            )
        })
        .collect();
    let scale = TorqueScale {
        center: Point3::origin(),
        length: 0.05,
    };
    let rep = q.evaluate(&face, &scale).unwrap();
    assert!(!rep.force_closure);
    // A zero normal, NaN point, bad scale and bad config are typed errors.
    let zero = [GraspContact::new(Point3::origin(), Vector3::zeros())];
    let err = q.evaluate(&zero, &sphere_scale()).unwrap_err();
    assert!(
        matches!(err, TaskError::Invalid { .. }) && err.to_string().contains("contact 0"),
        "{err}"
    );
    let nan = [GraspContact::new(
        Point3::new(f64::NAN, 0.0, 0.0),
        Vector3::x(),
    )];
    assert!(q.evaluate(&nan, &sphere_scale()).is_err());
    let bad_scale = TorqueScale {
        center: Point3::origin(),
        length: 0.0,
    };
    assert!(q.evaluate(&antipodal(), &bad_scale).is_err());
    for cfg in [
        GraspQualityConfig {
            friction: -1.0,
            ..Default::default()
        },
        GraspQualityConfig {
            friction: f64::NAN,
            ..Default::default()
        },
        GraspQualityConfig {
            cone_edges: 2,
            ..Default::default()
        },
        GraspQualityConfig {
            torsional_friction: -0.1,
            ..Default::default()
        },
    ] {
        assert!(
            matches!(cfg.build(), Err(TaskError::Invalid { .. })),
            "{cfg:?}"
        );
    }
    assert!(wrench_space_quality(&[[f64::INFINITY; 6]]).is_err());
}

#[test]
fn torque_scale_of_the_ball_is_its_radius() {
    let ball = ObjectSpec::parse(
        "mass = 0.18\n[[parts]]\nshape = \"sphere\"\nradius = 0.035\n",
        std::path::Path::new("<ball>"),
    )
    .unwrap();
    let s = TorqueScale::of_object(&ball).unwrap();
    assert!((s.length - 0.035).abs() < 1e-12 && s.center.coords.norm() < 1e-12);
    let brick = ObjectSpec::parse(
        "mass = 1.0\n[[parts]]\nshape = \"box\"\nsize = [0.2, 0.1, 0.04]\npos = [0.0, 0.0, 0.02]\n",
        std::path::Path::new("<brick>"),
    )
    .unwrap();
    let s = TorqueScale::of_object(&brick).unwrap();
    let half_diag = (0.1f64 * 0.1 + 0.05 * 0.05 + 0.02 * 0.02).sqrt();
    assert!((s.length - half_diag).abs() < 1e-12, "{}", s.length);
    assert!((s.center.z - 0.02).abs() < 1e-12);
}

#[test]
fn serde_config_round_trip() {
    let cfg: GraspQualityConfig = toml::from_str("friction = 0.8").unwrap();
    assert_eq!(cfg.friction, 0.8);
    assert_eq!(cfg.cone_edges, 8);
    assert!(toml::from_str::<GraspQualityConfig>("frction = 0.8").is_err());
}
#[test]
fn structured_box_grasps_are_certified() {
    // Contacts snapped to a coarse grid on a box's faces: coincident and coplanar points,
    // parallel normals, every friction setting. Whatever the hull says is checked.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(99);
    let mut fc = 0;
    let mut fails = 0;
    for it in 0..100 {
        let q = GraspQualityConfig {
            friction: [0.0, 0.3, 0.5, 1.0][it % 4],
            cone_edges: [4, 6, 8][it % 3],
            torsional_friction: [0.0, 0.005][it % 2],
        }
        .build()
        .unwrap();
        let n = rng.gen_range(1..=10);
        let h = [0.05, 0.03, 0.02];
        let contacts: Vec<GraspContact> = (0..n)
            .map(|_| {
                let axis = rng.gen_range(0..3);
                let sign = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
                let mut p = Vector3::zeros();
                for k in 0..3 {
                    p[k] = (rng.gen_range(-2..=2) as f64) * 0.5 * h[k];
                }
                p[axis] = sign * h[axis];
                let mut nrm = Vector3::zeros();
                nrm[axis] = -sign;
                GraspContact::new(Point3::from(p), nrm)
            })
            .collect();
        let scale = TorqueScale {
            center: Point3::origin(),
            length: 0.062,
        };
        let w = q.wrenches(&contacts, &scale).unwrap();
        match wrench_space_quality(&w) {
            Ok(rep) => {
                fc += rep.force_closure as usize;
                let s = support(&w, &rep.weakest_direction);
                assert!((s - rep.signed_distance).abs() < 1e-6, "{it}");
                if rep.force_closure {
                    let mut r2 = rand_chacha::ChaCha8Rng::seed_from_u64(it as u64);
                    for _ in 0..300 {
                        let v: Wrench = std::array::from_fn(|_| r2.gen_range(-1.0..1.0));
                        let l = norm(&v);
                        let u = v.map(|x| x / l);
                        assert!(support(&w, &u) >= rep.epsilon - 1e-6, "{it}");
                    }
                }
            }
            Err(e) => {
                fails += 1;
                eprintln!("{it}: {e}");
            }
        }
    }
    assert_eq!(fails, 0);
    assert!(fc > 10 && fc < 90, "{fc} of 100 closed");
}
