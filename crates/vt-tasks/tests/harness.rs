//! The evaluation harness on the physics-free dummy simulator: success, drop, no lift, policy
//! errors, the shake test's bookkeeping and the paper-layout tables.

use nalgebra::{Isometry3, Point3, Vector3};
use std::sync::{Arc, Mutex};
use vt_sim::{Body, CommandMode, Contact, ObjectId, ScriptedSim, Simulator};
use vt_tasks::eval::*;
use vt_tasks::*;

/// Lowers nothing: holds, closes the index finger, then lifts the arm's vertical slide.
struct TestPolicy {
    lift_to: f32,
    fail_reset: bool,
    arty: usize,
    ffj2: usize,
}

impl GraspPolicy for TestPolicy {
    fn name(&self) -> &str {
        "test"
    }
    fn reset(&mut self, _obs: &Observation, _seed: u64) -> vt_tasks::Result<()> {
        if self.fail_reset {
            return Err(TaskError::Invalid {
                what: "test".into(),
                message: "cannot reach".into(),
            });
        }
        Ok(())
    }
    fn act(&mut self, obs: &Observation, cmd: &mut [f32]) -> vt_tasks::Result<Step> {
        cmd.copy_from_slice(&obs.q);
        let t = obs.time as f32;
        cmd[self.ffj2] = if t > 0.3 { 1.0 } else { 0.0 };
        cmd[self.arty] = if t > 0.6 {
            0.05 + (self.lift_to - 0.05) * ((t - 0.6) / 0.5).min(1.0)
        } else {
            0.05
        };
        Ok(Step::Continue(CommandMode::Position))
    }
}

/// A dummy world: the object hangs 1 cm under the grasp point; it attaches to the palm once the
/// index finger closes, and (optionally) detaches at `drop_at` seconds.
fn world(drop_at: Option<f64>) -> (ScriptedSim, HandLayout) {
    world_with(drop_at, false)
}

/// As [`world`]; with `swing`, the object turns 90° about its y axis as it is caught (an object
/// picked up by one end swinging down to hang from it): its +x axis then points down.
fn world_with(drop_at: Option<f64>, swing: bool) -> (ScriptedSim, HandLayout) {
    let model = vt_sim::load_urdf(default_urdf()).unwrap();
    let hand = HandLayout::new(&model).unwrap();
    let mut q = vec![0.0; model.num_dofs()];
    q[hand.lift.0] = 0.05;
    let fk = model.forward_kinematics(&q);
    let gp = fk[hand.grasp_point.0].translation.vector - Vector3::new(0.0, 0.0, 0.01);
    let object = Isometry3::translation(gp.x as f32, gp.y as f32, gp.z as f32);
    let mut sim = ScriptedSim::new(model, 0.002, vec![object]);
    sim.tau = 0.01;
    let palm = hand.palm;
    let ffj2 = hand.joints(Part::Index)[1].0;
    let dropped = Arc::new(Mutex::new(false));
    sim.set_hook(Box::new(move |s: &mut ScriptedSim| {
        let mut q = vec![0.0; s.model().num_dofs()];
        s.joint_positions(&mut q).unwrap();
        if drop_at.is_some_and(|t| s.time() >= t) && !*dropped.lock().unwrap() {
            *dropped.lock().unwrap() = true;
            s.attach_object(ObjectId(0), None).unwrap();
            s.set_object_pose(ObjectId(0), Isometry3::translation(0.0, 0.0, -1.0))
                .unwrap();
            s.set_contacts(vec![]);
        }
        if q[ffj2] > 0.5 && s.attached_to(ObjectId(0)).is_none() && !*dropped.lock().unwrap() {
            if swing {
                let mut pose = s.object_pose(ObjectId(0)).unwrap();
                pose.rotation = nalgebra::UnitQuaternion::from_axis_angle(
                    &Vector3::y_axis(),
                    std::f32::consts::FRAC_PI_2,
                );
                s.set_object_pose(ObjectId(0), pose).unwrap();
            }
            s.attach_object(ObjectId(0), Some(palm)).unwrap();
            let p = s.object_pose(ObjectId(0)).unwrap().translation.vector;
            s.set_contacts(vec![Contact {
                link: palm,
                other: Body::Object(ObjectId(0)),
                normal_force: 1.0,
                point: Point3::from(p),
                normal: Vector3::z(),
                penetration: 0.0,
            }]);
        }
    }));
    // Start with the arm where the policy holds it.
    let _ = sim.set_joint_commands(
        CommandMode::Position,
        &q.iter().map(|&v| v as f32).collect::<Vec<_>>(),
    );
    (sim, hand)
}

fn policy(hand: &HandLayout, lift_to: f32) -> TestPolicy {
    TestPolicy {
        lift_to,
        fail_reset: false,
        arty: hand.lift.0,
        ffj2: hand.joints(Part::Index)[1].0,
    }
}

fn cfg() -> EvalConfig {
    EvalConfig {
        trials: 3,
        policy_timeout_s: 3.0,
        hold_s: 1.0,
        ..Default::default()
    }
}

#[test]
fn a_lift_and_hold_succeeds() {
    let (mut sim, hand) = world(None);
    let mut p = policy(&hand, 0.17);
    let (r, _) = run_trial(&mut sim, &hand, &mut p, &cfg(), 0, None).unwrap();
    assert!(r.success, "{r:?}");
    assert!(r.max_rise_m >= 0.10 && r.held_s >= 1.0, "{r:?}");
}

/// The lift is measured at the object's centre of mass: an object whose frame origin rises 12 cm
/// while its centre of mass (10 cm along its x axis, swung to point down) rises only 2 cm has not
/// been lifted 10 cm.
#[test]
fn the_lift_is_measured_at_the_centre_of_mass() {
    let (mut sim, hand) = world_with(None, true);
    let mut p = policy(&hand, 0.17);
    let (r, _) = run_trial(&mut sim, &hand, &mut p, &cfg(), 0, None).unwrap();
    assert!(r.success, "origin as the measured point: {r:?}");
    let (mut sim, hand) = world_with(None, true);
    let at_com = EvalConfig {
        object_com: [0.1, 0.0, 0.0],
        ..cfg()
    };
    let (r, _) = run_trial(&mut sim, &hand, &mut p, &at_com, 0, None).unwrap();
    assert!(!r.success, "{r:?}");
    assert!(
        r.failure == Some(Failure::NotLifted)
            && r.detail.as_deref().unwrap_or("").contains("lifted only"),
        "{r:?}"
    );
    assert!(r.max_rise_m < 0.05, "{r:?}");
}

/// An object whose centre of mass rose 12 cm but whose far end (15 cm along its x axis, swung
/// down) is lower than it was at rest still leans on the table: not held.
#[test]
fn an_object_leaning_on_the_table_is_not_held() {
    let (mut sim, hand) = world_with(None, true);
    let mut p = policy(&hand, 0.17);
    let leaning = EvalConfig {
        object_points: vec![[0.0, 0.0, 0.0], [0.15, 0.0, 0.0]],
        ..cfg()
    };
    let (r, _) = run_trial(&mut sim, &hand, &mut p, &leaning, 0, None).unwrap();
    assert!(!r.success, "{r:?}");
    assert!(r.failure == Some(Failure::OnTable), "{r:?}");
    assert!(r.max_rise_m >= 0.10, "{r:?}");
}

#[test]
fn a_drop_during_the_hold_fails() {
    let (mut sim, hand) = world(Some(1.6));
    let mut p = policy(&hand, 0.17);
    let (r, _) = run_trial(&mut sim, &hand, &mut p, &cfg(), 0, None).unwrap();
    assert!(!r.success);
    assert!(r.failure == Some(Failure::Dropped), "{r:?}");
}

#[test]
fn a_short_lift_fails_and_a_policy_error_fails_the_trial_only() {
    let (mut sim, hand) = world(None);
    let mut p = policy(&hand, 0.10);
    let (r, _) = run_trial(&mut sim, &hand, &mut p, &cfg(), 0, None).unwrap();
    assert!(!r.success && r.failure == Some(Failure::NotLifted), "{r:?}");
    assert!(r.max_rise_m < 0.10 && r.max_rise_m > 0.03, "{r:?}");
    let mut bad = policy(&hand, 0.17);
    bad.fail_reset = true;
    let (r, _) = run_trial(&mut sim, &hand, &mut bad, &cfg(), 0, None).unwrap();
    assert!(
        !r.success
            && r.failure == Some(Failure::PolicyError)
            && r.detail.as_deref().unwrap_or("").contains("cannot reach"),
        "{r:?}"
    );
}

#[test]
fn evaluate_object_counts_and_shakes_three_axes() {
    let (mut sim, hand) = world(None);
    let mut p = policy(&hand, 0.17);
    let shake = ShakeConfig {
        duration_s: 1.0,
        ..Default::default()
    };
    let mut seen = 0;
    let r = evaluate_object(&mut sim, &hand, &mut p, &cfg(), Some(&shake), |k| seen = k).unwrap();
    assert_eq!((r.trials, r.successes, seen), (3, 3, 3));
    assert_eq!(r.success_rate, 1.0);
    assert_eq!(r.shake.len(), 3);
    for (axis, s) in r.shake.iter().enumerate() {
        assert_eq!(s.axis, axis);
        assert!(!s.fell);
        // 1 s of a 2 Hz square wave = 4 half-periods; the dummy ignores forces: no displacement.
        assert_eq!(s.half_periods_survived, 4);
        assert!(s.max_displacement_m < 1e-5, "{s:?}");
    }
    // The forearm was pushed along each axis (the dummy records forces).
    let (t1, t2) = markdown_tables(
        "Test",
        &[("ball".into(), r.clone()), ("water_bottle".into(), r)],
    );
    assert!(t1.contains("| Success | 100% |"), "{t1}");
    assert!(
        t2.contains("Ball ↓") && t2.contains("Water bottle ↑"),
        "{t2}"
    );
    assert!(t2.contains("| Test | x (cm) | 0.000 | 4 Times |"), "{t2}");
}

#[test]
fn a_fall_reads_fall_in_table_two() {
    let mut r = ObjectReport {
        success_rate: 0.5,
        trials: 2,
        successes: 1,
        wall_s: 0.0,
        results: vec![],
        shake: vec![],
        approach_success_rate: None,
    };
    r.shake.push(ShakeResult {
        axis: 0,
        seed: 0,
        max_displacement_m: 0.02,
        fell: true,
        half_periods_survived: 3,
    });
    r.shake.push(ShakeResult {
        axis: 1,
        seed: 0,
        max_displacement_m: 0.01234,
        fell: false,
        half_periods_survived: 12,
    });
    let (t1, t2) = markdown_tables("M", &[("hammer".into(), r)]);
    assert!(t1.contains("50%"));
    assert!(t2.contains("| M | x (cm) | Fall |"), "{t2}");
    assert!(t2.contains("| y (cm) | 1.234 |"), "{t2}");
    assert!(t2.contains("| z (cm) | – |"), "{t2}");
}

/// docs/design.md §5: the water bottle's column counts the half-periods survived past the 3 s
/// test, up to the cap; other objects stop at the duration.
#[test]
fn the_water_bottle_is_shaken_until_it_drops_or_the_cap() {
    let (mut sim, hand) = world(None);
    let mut p = policy(&hand, 0.17);
    let base = ShakeConfig {
        duration_s: 1.0,
        count_cap: 10,
        ..Default::default()
    };
    let mut c = cfg();
    c.trials = 1;
    for (name, want) in [("water_bottle", 10), ("ball", 4)] {
        let shake = base.for_object(name);
        assert_eq!(shake.counting, name == "water_bottle");
        let r = evaluate_object(&mut sim, &hand, &mut p, &c, Some(&shake), |_| {}).unwrap();
        for s in &r.shake {
            assert!(!s.fell);
            assert_eq!(s.half_periods_survived, want, "{name}: {s:?}");
        }
    }
}
