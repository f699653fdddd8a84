//! Reference-grasp synthesis on small, fast search grids: deterministic, force closure without
//! penetration, the lift-capacity weight and negative pitches do what `SynthConfig` documents.

use nalgebra::Vector3;
use vt_tasks::grasp::{synthesize, ReferenceGrasp, SynthConfig};
use vt_tasks::*;

/// A coarse grid (one yaw, one pitch, two gaps, 3 cm offsets, short refinement): seconds.
fn small() -> SynthConfig {
    SynthConfig {
        yaw_steps: 1,
        pitches_deg: vec![0.0],
        palm_gaps: vec![0.0, 0.01],
        xy_step: 0.03,
        refine_iterations: 10,
        refine_seeds: 2,
        ..SynthConfig::default()
    }
}

fn synth(object: &str, cfg: &SynthConfig) -> ReferenceGrasp {
    let model = vt_sim::load_urdf(default_urdf()).unwrap();
    let hand = HandLayout::new(&model).unwrap();
    let spec = vt_sim::ObjectSpec::load(object_path(object)).unwrap();
    synthesize(&model, &hand, &spec, &SceneConfig::default(), cfg).unwrap()
}

#[test]
fn synthesis_is_deterministic_and_force_closure_without_penetration() {
    let a = synth("ball", &small());
    let b = synth("ball", &small());
    assert_eq!(a.to_toml(), b.to_toml());
    assert!(
        a.quality.force_closure && a.quality.epsilon > 0.0,
        "{:?}",
        a.quality
    );
    assert!(a.quality.lift > 0.0);
    assert!(a.quality.max_penetration_m <= 0.002);
}

#[test]
fn weighting_the_lift_capacity_finds_a_grasp_that_carries_more() {
    // The bottle is heavy and held off its centre of mass: ε alone picks a grasp that carries
    // its weight poorly; weighting the lift capacity finds one that needs far less grip.
    let plain = synth(
        "water_bottle",
        &SynthConfig {
            lift_weight: 0.0,
            thumb_via_samples: 0,
            ..small()
        },
    );
    let weighted = synth(
        "water_bottle",
        &SynthConfig {
            lift_weight: 5.0,
            thumb_via_samples: 0,
            ..small()
        },
    );
    assert!(plain.quality.force_closure && weighted.quality.force_closure);
    assert!(
        weighted.quality.lift > 2.0 * plain.quality.lift,
        "lift {} vs {}",
        weighted.quality.lift,
        plain.quality.lift
    );
}

#[test]
fn negative_pitches_tilt_the_fingers_up() {
    let g = synth(
        "ball",
        &SynthConfig {
            pitches_deg: vec![-15.0],
            ..small()
        },
    );
    // The palm frame's z axis points along the fingers.
    let fingers = g.palm.rotation * Vector3::z();
    assert!(fingers.z > 0.05, "fingers {fingers:?}");
}

#[test]
fn thumb_vias_reach_the_lying_bottles_near_side() {
    // Adroit's thumb lies along the lying bottle's axis, over it: straight closings from open
    // do not reach the side opposite the fingers; through a via posture they do.
    let thumb_contact = |g: &ReferenceGrasp| {
        g.quality
            .contacts
            .iter()
            .find(|c| c.link.starts_with("th"))
            .cloned()
    };
    let grid = SynthConfig {
        pitches_deg: vec![20.0],
        palm_gaps: vec![0.0, 0.01, 0.02],
        ..small()
    };
    let straight = synth(
        "water_bottle",
        &SynthConfig {
            thumb_via_samples: 0,
            ..grid.clone()
        },
    );
    let via = synth("water_bottle", &grid);
    assert!(straight.via.is_empty());
    let mut names: Vec<&str> = via.via.iter().map(|(n, _)| n.as_str()).collect();
    names.sort_unstable();
    assert_eq!(names, ["THJ0", "THJ1", "THJ2", "THJ3", "THJ4"]);
    // The fingers wrap the far side (+y in the bottle's frame at the default yaw); the thumb
    // now presses on the near side towards them, below the axis (z = 0.035 m).
    let c = thumb_contact(&via).expect("a thumb contact");
    assert!(
        c.point.y < -0.02 && c.point.z < 0.035,
        "thumb at {:?}",
        c.point
    );
    assert!(c.normal.y > 0.7, "thumb normal {:?}", c.normal);
    if let Some(s) = thumb_contact(&straight) {
        assert!(
            s.point.y > -0.02 || s.point.z > 0.035,
            "straight thumb at {:?}",
            s.point
        );
    }
    assert!(
        via.quality.lift > straight.quality.lift,
        "lift {} vs {}",
        via.quality.lift,
        straight.quality.lift
    );
}
