//! The contact-force sensor on the rapier backend: readings against known physical forces.

use crate::common;

use common::*;
use vt_sensors::*;
use vt_sim::*;

fn group(label: &str, members: &[&str]) -> GroupConfig {
    GroupConfig {
        label: label.into(),
        members: labels(members),
    }
}

fn plates_sensor(model: &RobotModel, touch: TouchFilter) -> ContactForceSensor {
    ContactForceConfig {
        links: labels(&["plate", "left", "right", "far"]),
        groups: vec![
            group("pair", &["left", "right"]),
            group("all", &["plate", "left", "right", "far"]),
        ],
        touch,
        ..Default::default()
    }
    .build(model)
    .unwrap()
}

fn read(sensor: &mut ContactForceSensor, sim: &RapierSim) -> Vec<f32> {
    let mut contacts = Vec::new();
    sim.contacts(&mut contacts);
    let mut out = vec![f32::NAN; sensor.len()];
    sensor.read(&contacts, &mut out).unwrap();
    out
}

fn assert_weight(reading: f32, mass: f64, what: &str) {
    let w = (mass * G) as f32;
    assert!(
        ((reading - w) / w).abs() < 0.05,
        "{what}: {reading} N vs weight {w} N"
    );
}

#[test]
fn an_object_resting_on_a_sensing_link_reads_its_weight() {
    let model = robot(PLATES);
    for (object, mass) in [
        (cube(0.2, 0.05), 0.2),
        (cube(1.0, 0.08), 1.0),
        (ball(0.5, 0.04), 0.5),
    ] {
        let scene = SceneSpec::new(model.clone()).with_object(object, still([0.0, 0.0]));
        let mut sim = RapierSim::new(scene).unwrap();
        let mut sensor = plates_sensor(sim.model(), TouchFilter::default());
        run_for(&mut sim, 1.0);
        let r = read(&mut sensor, &sim);
        assert_weight(r[0], mass, &format!("plate under {mass} kg"));
        // The others touch nothing and read exactly 0.
        assert_eq!(&r[1..4], &[0.0, 0.0, 0.0], "left, right, far");
        assert_eq!(r[4], 0.0, "pair group");
        assert_eq!(r[5], r[0], "the `all` group is the sum of its links");
        check_sensor(&mut sensor).unwrap();
    }
}

#[test]
fn an_object_on_two_sensing_links_splits_its_weight_and_the_group_sums_it() {
    let model = robot(PLATES);
    let m = 0.3;
    let scene = SceneSpec::new(model).with_object(cube(m, 0.06), still([0.7, 0.0]));
    let mut sim = RapierSim::new(scene).unwrap();
    let mut sensor = plates_sensor(sim.model(), TouchFilter::OBJECTS_ONLY);
    run_for(&mut sim, 1.0);
    let r = read(&mut sensor, &sim);
    let w = (m * G) as f32;
    assert_eq!(r[0], 0.0, "plate");
    assert_eq!(r[3], 0.0, "far");
    for (i, side) in [(1, "left"), (2, "right")] {
        assert!(
            r[i] > 0.25 * w && r[i] < 0.75 * w,
            "{side} carries {} N of {w} N: the centred cube should rest on both",
            r[i]
        );
    }
    assert_weight(r[4], m, "pair = left + right");
    assert!((r[4] - (r[1] + r[2])).abs() <= 1e-6 * w);
    assert_eq!(reading_index(&sensor, "pair").unwrap(), 4);
    assert_eq!(sensor.group_reading("pair"), Some(4));
}

#[test]
fn a_scene_without_contacts_reads_zero() {
    let model = robot(PLATES);
    let scene = SceneSpec::new(model).with_object(cube(0.2, 0.05), still([3.0, 3.0]));
    let mut sim = RapierSim::new(scene).unwrap();
    let mut sensor = plates_sensor(sim.model(), TouchFilter::EVERYTHING);
    run_for(&mut sim, 0.2);
    assert_eq!(read(&mut sensor, &sim), vec![0.0; 6]);
}

/// LIFT_HAND over a table at z = 0.32 m, its fingertips 0.5 mm above the table (lift at
/// −11.5 mm), the lift commanded to −20 mm: the fingers press on the table.
fn fingers_on_the_table() -> RapierSim {
    let table = TableSpec {
        top_z: 0.32,
        size: [0.4, 0.4, 0.05],
        ..Default::default()
    };
    let mut scene = SceneSpec::new(robot(LIFT_HAND)).with_table(table);
    scene.initial_joint_positions = Some(vec![-0.0115, 0.0, 0.0, 0.0]);
    let mut sim = RapierSim::new(scene).unwrap();
    let lift = sim.model().joint_id("lift").unwrap();
    sim.set_joint_command(lift, CommandMode::Position, -0.02)
        .unwrap();
    sim
}

fn finger_sensor(model: &RobotModel, touch: TouchFilter) -> ContactForceSensor {
    ContactForceConfig {
        links: labels(&["finger1", "finger2", "palm"]),
        groups: vec![group("fingers", &["finger1", "finger2"])],
        touch,
        ..Default::default()
    }
    .build(model)
    .unwrap()
}

#[test]
fn fingers_touching_the_table_are_felt_unless_the_table_is_filtered_out() {
    let mut sim = fingers_on_the_table();
    let mut felt = finger_sensor(sim.model(), TouchFilter::default());
    let mut unfelt = finger_sensor(sim.model(), TouchFilter::OBJECTS_ONLY);
    let (mut peak, mut touches) = ([0.0f32; 4], 0);
    for _ in 0..250 {
        sim.step();
        let r = read(&mut felt, &sim);
        for (p, v) in peak.iter_mut().zip(&r) {
            *p = p.max(*v);
        }
        touches += (r[0] > 0.0) as usize;
        assert_eq!(r[2], 0.0, "the palm stays above the table: {r:?}");
        assert_eq!(r[3], r[0] + r[1], "group = sum of the fingers: {r:?}");
        assert_eq!(read(&mut unfelt, &sim), vec![0.0; 4]);
    }
    assert!(
        touches > 0 && peak[0] > 0.1 && peak[1] > 0.1,
        "the fingers never pressed on the table: peaks {peak:?}"
    );
}

/// Regression test for a vt-sim defect found while writing these tests: a finger of a carried
/// branch hitting the immovable table received the impulse that stops its (then 100 kg) driver
/// body, and the carrier (1.3 kg) got it back: ~800 N at first touch, the lift bouncing at
/// ~2.4 m/s. Fixed by giving the drivers a share of the base's effective inertia
/// (`PhysicsConfig::driver_share`): the fingers rest on the table pressing with the lift
/// servo's force, kp · (q − target) (gravity is compensated).
#[test]
fn fingers_pressed_on_the_table_read_the_servo_force() {
    let mut sim = fingers_on_the_table();
    let mut sensor = finger_sensor(sim.model(), TouchFilter::default());
    run_for(&mut sim, 1.0);
    let (mut sum, mut q, n) = (0.0f64, vec![0.0; 4], 250);
    for _ in 0..n {
        sim.step();
        sum += read(&mut sensor, &sim)[3] as f64;
    }
    sim.joint_positions(&mut q).unwrap();
    let mut v = vec![0.0; 4];
    sim.joint_velocities(&mut v).unwrap();
    assert!(v[0].abs() < 1e-3, "the lift still moves at {} m/s", v[0]);
    let kp = 400.0;
    let want = kp * (q[0] as f64 + 0.02);
    let got = sum / n as f64;
    assert!(
        want > 1.0 && ((got - want) / want).abs() < 0.1,
        "mean finger force {got} N vs servo force {want} N (lift at {} m)",
        q[0]
    );
}

#[test]
fn building_from_names_reports_the_bad_name() {
    let model = robot(PLATES);
    let err = ContactForceConfig {
        links: labels(&["plate", "nope"]),
        ..Default::default()
    }
    .build(&model)
    .unwrap_err();
    assert!(
        matches!(&err, SensorError::UnknownLink { name, .. } if name == "nope"),
        "{err}"
    );
    assert!(err.to_string().contains("`nope`"), "{err}");
    let err = ContactForceConfig {
        links: labels(&["plate", "site"]),
        ..Default::default()
    }
    .build(&model)
    .unwrap_err();
    assert!(
        matches!(&err, SensorError::NoCollision { name, .. } if name == "site"),
        "{err}"
    );
    let err = ContactForceConfig {
        links: labels(&["plate"]),
        groups: vec![group("g", &["plate", "far"])],
        ..Default::default()
    }
    .build(&model)
    .unwrap_err();
    assert!(
        matches!(&err, SensorError::UnknownMember { member, .. } if member == "far"),
        "{err}"
    );
    let err = ContactForceConfig::default().build(&model).unwrap_err();
    assert!(matches!(err, SensorError::NoReadings { .. }), "{err}");
}
