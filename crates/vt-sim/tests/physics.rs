//! Physics of the rapier backend on small robots: free fall, resting contact force, PD tracking,
//! external forces, gravity compensation, the carrier's energy conservation, limits, conformance.

use crate::common;

use common::*;
use nalgebra::{Point3, Vector3};
use vt_sim::*;

fn lift_hand_scene() -> SceneSpec {
    let mut s = SceneSpec::new(robot(LIFT_HAND));
    s.articulation.base_link = Some("palm".into());
    s
}

#[test]
fn default_split_is_where_the_fingers_branch() {
    let sim = RapierSim::new(SceneSpec::new(robot(LIFT_HAND))).unwrap();
    assert_eq!(sim.model().links[sim.base_link().0].name, "palm");
}

#[test]
fn free_fall_matches_half_g_t_squared() {
    let scene = lift_hand_scene().with_object(ball(0.1, 0.02), still([1.0, 1.0]));
    let mut sim = RapierSim::new(scene).unwrap();
    let z0 = sim.object_pose(ObjectId(0)).unwrap().translation.z as f64;
    let t = 0.5;
    run_for(&mut sim, t);
    let drop = z0 - sim.object_pose(ObjectId(0)).unwrap().translation.z as f64;
    let expected = 0.5 * 9.81 * t * t;
    assert!(
        ((drop - expected) / expected).abs() < 0.01,
        "fell {drop} m, expected {expected} m"
    );
}

#[test]
fn resting_object_contact_force_equals_weight() {
    let m = 0.2;
    let scene = SceneSpec::new(robot(PLATE)).with_object(cube(m, 0.05), still([0.0, 0.0]));
    let mut sim = RapierSim::new(scene).unwrap();
    run_for(&mut sim, 1.0);
    let mut contacts = Vec::new();
    sim.contacts(&mut contacts);
    let f: f32 = contacts
        .iter()
        .filter(|c| c.other == Body::Object(ObjectId(0)))
        .map(|c| c.normal_force)
        .sum();
    let w = (m * 9.81) as f32;
    assert!(
        ((f - w) / w).abs() < 0.05,
        "contact force {f} N vs weight {w} N"
    );
    let c = contacts[0];
    assert!(
        c.normal.z > 0.99,
        "normal from the plate into the cube: {:?}",
        c.normal
    );
    assert!(c.penetration < 0.002, "penetration {} m", c.penetration);
    // A link touching nothing reads nothing.
    let scene = SceneSpec::new(robot(PLATE)).with_object(cube(m, 0.05), still([1.0, 1.0]));
    let mut sim = RapierSim::new(scene).unwrap();
    run_for(&mut sim, 0.2);
    sim.contacts(&mut contacts);
    assert!(contacts.is_empty());
}

#[test]
fn pd_servo_tracks_a_step_target() {
    let mut sim = RapierSim::new(lift_hand_scene()).unwrap();
    let lift = sim.model().joint_id("lift").unwrap();
    let f1 = sim.model().joint_id("f1").unwrap();
    sim.set_joint_command(lift, CommandMode::Position, 0.05)
        .unwrap();
    sim.set_joint_command(f1, CommandMode::Position, 0.8)
        .unwrap();
    let mut q = vec![0.0; 4];
    let mut peak = 0.0f32;
    for _ in 0..1000 {
        sim.step();
        sim.joint_positions(&mut q).unwrap();
        peak = peak.max(q[lift.0]);
    }
    assert!((q[lift.0] - 0.05).abs() < 1e-3, "lift at {} m", q[lift.0]);
    assert!(
        peak < 0.055,
        "lift overshoot to {peak} m (critically damped gains)"
    );
    assert!((q[f1.0] - 0.8).abs() < 0.03, "finger at {} rad", q[f1.0]);
    // The palm moved with the lift.
    let palm = sim.model().link_id("palm").unwrap();
    let z = sim.link_pose(palm).unwrap().translation.z;
    assert!((z - (0.5 - 0.1 + 0.05)).abs() < 2e-3, "palm at z = {z}");
}

#[test]
fn external_forces_deflect_the_servo_by_f_over_kp() {
    for link in ["arm", "palm"] {
        let mut sim = RapierSim::new(lift_hand_scene()).unwrap();
        let id = sim.model().link_id(link).unwrap();
        let at = Point3::from(sim.link_pose(id).unwrap().translation.vector);
        sim.apply_link_force(id, Vector3::new(0.0, 0.0, 20.0), at)
            .unwrap();
        run_for(&mut sim, 2.0);
        let mut q = vec![0.0; 4];
        sim.joint_positions(&mut q).unwrap();
        let expected = 20.0 / 400.0;
        assert!(
            ((q[0] - expected) / expected).abs() < 0.05,
            "{link}: lift {} vs {expected}",
            q[0]
        );
        sim.clear_external_forces();
        run_for(&mut sim, 2.0);
        sim.joint_positions(&mut q).unwrap();
        assert!(q[0].abs() < 2e-3, "{link}: back to {} after clearing", q[0]);
    }
}

#[test]
fn gravity_compensation_holds_the_chain() {
    let mut scene = lift_hand_scene();
    let mut sim = RapierSim::new(scene.clone()).unwrap();
    run_for(&mut sim, 1.5);
    let mut q = vec![0.0; 4];
    sim.joint_positions(&mut q).unwrap();
    assert!(q[0].abs() < 5e-4, "compensated lift sags to {}", q[0]);
    scene.physics.gravity_compensation = false;
    let mut sim = RapierSim::new(scene).unwrap();
    run_for(&mut sim, 1.5);
    sim.joint_positions(&mut q).unwrap();
    let expected = -(1.0 + 0.2 + 0.04) * 9.81 / 400.0;
    assert!(
        ((q[0] as f64 - expected) / expected).abs() < 0.1,
        "sag {} vs {expected}",
        q[0]
    );
}

/// Three stages (revolute, revolute, prismatic) with offset centres of mass.
const TRIPLE_URDF: &str = r#"<robot name="triple"><link name="w"/>
      <link name="a"><inertial><origin xyz="0 0 0.1"/><mass value="1"/><inertia ixx="0.003" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.001"/></inertial></link>
      <link name="b"><inertial><origin xyz="0 0.05 0.1"/><mass value="0.5"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.002"/></inertial></link>
      <link name="c"><inertial><origin xyz="0.05 0 0.05"/><mass value="0.3"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
      <joint name="j1" type="revolute"><parent link="w"/><child link="a"/><axis xyz="0 0 1"/><limit lower="-100" upper="100" effort="100" velocity="9"/></joint>
      <joint name="j2" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0 0 0.2"/><axis xyz="1 0 0"/><limit lower="-100" upper="100" effort="100" velocity="9"/></joint>
      <joint name="j3" type="prismatic"><parent link="b"/><child link="c"/><origin xyz="0 0.1 0.2"/><axis xyz="0 1 0"/><limit lower="-100" upper="100" effort="100" velocity="9"/></joint>
    </robot>"#;

#[test]
fn carrier_conserves_energy_without_damping_or_gravity() {
    let urdf = TRIPLE_URDF;
    let m = robot(urdf);
    let base = m.link_id("c").unwrap();
    let mut c = Carrier::new(&m, base, Vector3::zeros(), false).unwrap();
    for i in 0..3 {
        c.set_command(i, CommandMode::Torque, 0.0);
    }
    c.qd[0] = 2.0;
    c.qd[1] = -1.5;
    c.qd[2] = 0.3;
    let e0 = c.kinetic_energy();
    let zero = Vector3::zeros();
    for _ in 0..2000 {
        c.step(1e-4, &zero, &zero);
    }
    let e1 = c.kinetic_energy();
    assert!(((e1 - e0) / e0).abs() < 0.01, "energy {e0} → {e1}");
    assert!(c.q[1].abs() > 0.05, "the chain moved: q = {:?}", c.q);
}

/// `Carrier::q` is public: a step after writing it directly must start from the written
/// positions, not from the poses the last step ended at (the carrier skips a forward
/// kinematics whose positions did not change).
#[test]
fn a_carrier_step_starts_from_positions_written_directly() {
    let m = robot(TRIPLE_URDF);
    let base = m.link_id("c").unwrap();
    let zero = Vector3::zeros();
    let gravity = Vector3::new(0.0, 0.0, -9.81);
    let mut moved = Carrier::new(&m, base, gravity, false).unwrap();
    let mut fresh = moved.clone();
    for i in 0..3 {
        moved.set_command(i, CommandMode::Torque, 0.0);
        fresh.set_command(i, CommandMode::Torque, 0.0);
    }
    moved.qd[0] = 2.0;
    for _ in 0..50 {
        moved.step(1e-3, &zero, &zero);
    }
    let q = [0.3, -0.4, 0.05];
    moved.q.copy_from_slice(&q);
    moved.qd.fill(0.0);
    fresh.set_state(&q);
    moved.step(1e-3, &zero, &zero);
    fresh.step(1e-3, &zero, &zero);
    for i in 0..3 {
        assert!(
            (moved.qd[i] - fresh.qd[i]).abs() <= 1e-12 * fresh.qd[i].abs().max(1.0),
            "joint {i}: q̇ {} after a direct write vs {} after set_state",
            moved.qd[i],
            fresh.qd[i]
        );
    }
    let (a, b) = (moved.base_pose(), fresh.base_pose());
    assert!((a.translation.vector - b.translation.vector).norm() < 1e-12);
}

/// The carrier's mass matrix (composite-rigid-body algorithm, about the world origin) against
/// the kinetic energy summed body by body from the stages' twists at their centres of mass
/// and TRIPLE_URDF's inertials: `½ q̇ᵀ M q̇ = Σ ½ m |v_c|² + ½ ωᵀ I_w ω`.
#[test]
fn carrier_kinetic_energy_matches_the_bodies_twists() {
    let m = robot(TRIPLE_URDF);
    let base = m.link_id("c").unwrap();
    let mut c = Carrier::new(&m, base, Vector3::zeros(), false).unwrap();
    // (mass, COM in the link frame, diagonal inertia) of links a, b, c.
    let bodies = [
        (
            1.0,
            Vector3::new(0.0, 0.0, 0.1),
            Vector3::new(0.003, 0.003, 0.001),
        ),
        (
            0.5,
            Vector3::new(0.0, 0.05, 0.1),
            Vector3::new(0.002, 0.001, 0.002),
        ),
        (
            0.3,
            Vector3::new(0.05, 0.0, 0.05),
            Vector3::new(0.001, 0.001, 0.001),
        ),
    ];
    for (q, qd) in [
        ([0.3, -0.4, 0.05], [2.0, -1.5, 0.3]),
        ([-1.2, 0.9, -0.1], [0.4, 1.1, -0.8]),
    ] {
        c.set_state(&q);
        c.qd.copy_from_slice(&qd);
        let mut e = 0.0;
        for (i, (mass, com, inertia)) in bodies.iter().enumerate() {
            let pose = c.stage_pose(i);
            let at = pose * Point3::from(*com);
            let (v, w) = c.stage_twist(i, &at);
            let r = pose.rotation.to_rotation_matrix();
            let iw =
                r.matrix() * nalgebra::Matrix3::from_diagonal(inertia) * r.matrix().transpose();
            e += 0.5 * mass * v.norm_squared() + 0.5 * w.dot(&(iw * w));
        }
        let ke = c.kinetic_energy();
        assert!(
            ((ke - e) / e).abs() < 1e-12,
            "mass matrix energy {ke} vs bodies {e}"
        );
    }
}

#[test]
fn limits_hold_under_maximal_torques() {
    let mut sim = RapierSim::new(lift_hand_scene()).unwrap();
    let n = sim.model().num_dofs();
    let lim = sim.model().dof_limits();
    let mut q = vec![0.0; n];
    for sign in [1.0f32, -1.0] {
        sim.set_joint_commands(CommandMode::Torque, &vec![1e6 * sign; n])
            .unwrap();
        for _ in 0..1000 {
            sim.step();
            sim.joint_positions(&mut q).unwrap();
            for (i, (lo, hi)) in lim.iter().enumerate() {
                let v = q[i] as f64;
                assert!(
                    v.is_finite() && v >= lo - 0.01 && v <= hi + 0.01,
                    "joint {i} at {v} outside [{lo}, {hi}]"
                );
            }
        }
    }
}

#[test]
fn rapier_and_scripted_backends_pass_conformance() {
    let scene = lift_hand_scene()
        .with_table(TableSpec {
            top_z: 0.3,
            ..Default::default()
        })
        .with_object(ball(0.05, 0.02), Placement::default());
    let mut sim = RapierSim::new(scene).unwrap();
    check_simulator(&mut sim, 400).unwrap();
    let mut dummy = ScriptedSim::new(
        robot(LIFT_HAND),
        0.002,
        vec![nalgebra::Isometry3::identity()],
    );
    check_simulator(&mut dummy, 100).unwrap();
}

/// The pipeline builds its worlds from a scene spec and holds them boxed: the dummy built from
/// the scene and a boxed rapier world pass the same check, and the dummy starts where the scene
/// says (the object resting on the table, the joints at the scene's initial positions).
#[test]
fn worlds_built_from_a_scene_and_boxed_pass_conformance() {
    let mut scene = lift_hand_scene()
        .with_table(TableSpec {
            top_z: 0.3,
            ..Default::default()
        })
        .with_object(ball(0.05, 0.02), Placement::default());
    let n = scene.robot.num_dofs();
    let q0: Vec<f64> = (0..n).map(|i| 0.01 * i as f64).collect();
    scene.initial_joint_positions = Some(q0.clone());
    let mut dummy = ScriptedSim::from_scene(&scene).unwrap();
    let mut q = vec![0.0f32; n];
    dummy.joint_positions(&mut q).unwrap();
    let (lo_hi, q0c): (Vec<_>, Vec<f32>) = scene
        .robot
        .dof_limits()
        .into_iter()
        .zip(&q0)
        .map(|((lo, hi), v)| ((lo, hi), v.clamp(lo, hi) as f32))
        .unzip();
    assert_eq!(q, q0c, "limits {lo_hi:?}");
    let z = dummy
        .object_pose(vt_sim::ObjectId(0))
        .unwrap()
        .translation
        .z;
    // Resting on the table: its lowest point at the top (0.3 m) plus the release height.
    let rest = 0.3 - scene.objects[0].0.min_z() + scene.objects[0].1.drop_height;
    assert!(
        (z as f64 - rest).abs() < 1e-6,
        "object at z {z}, rest {rest}"
    );
    check_simulator(&mut dummy, 100).unwrap();
    let mut boxed: Box<dyn Simulator> = Box::new(RapierSim::new(scene.clone()).unwrap());
    check_simulator(&mut boxed, 200).unwrap();
    scene.physics.dt = 0.0;
    assert!(ScriptedSim::from_scene(&scene).is_err());
}

/// The settings a config written before the backend split names under `physics` are exactly
/// rapier's own ([`vt_sim::RAPIER_ONLY_PHYSICS_KEYS`] is kept by hand beside `RapierConfig`).
#[test]
fn the_rapier_only_keys_are_the_rapier_configs_fields() {
    let t = toml::Table::try_from(vt_sim::RapierConfig {
        driver_share: Some(0.5),
        ..Default::default()
    })
    .unwrap();
    let mut fields: Vec<&str> = t.keys().map(|k| k.as_str()).collect();
    let mut keys = vt_sim::RAPIER_ONLY_PHYSICS_KEYS.to_vec();
    fields.sort();
    keys.sort();
    assert_eq!(fields, keys);
}

#[test]
fn same_seed_same_world_other_seed_other_placement() {
    let scene = lift_hand_scene()
        .with_table(TableSpec {
            top_z: 0.3,
            ..Default::default()
        })
        .with_object(ball(0.05, 0.02), Placement::default());
    let mut sim = RapierSim::new(scene).unwrap();
    sim.reset(11).unwrap();
    let a = sim.object_pose(ObjectId(0)).unwrap();
    sim.reset(12).unwrap();
    let b = sim.object_pose(ObjectId(0)).unwrap();
    sim.reset(11).unwrap();
    let c = sim.object_pose(ObjectId(0)).unwrap();
    assert_eq!(a, c);
    assert_ne!(a, b);
    let d = (a.translation.vector - b.translation.vector).xy().norm();
    assert!(
        d <= 0.02 * 2f32.sqrt() * 2.0 + 1e-6,
        "placements within the noise box: {d}"
    );
}

#[test]
fn bad_commands_are_typed_errors() {
    let mut sim = RapierSim::new(lift_hand_scene()).unwrap();
    let e = sim
        .set_joint_commands(CommandMode::Position, &[0.0; 3])
        .unwrap_err();
    assert!(
        matches!(
            e,
            SimError::WrongLength {
                expected: 4,
                got: 3,
                ..
            }
        ),
        "{e}"
    );
    let e = sim
        .set_joint_command(JointId(1), CommandMode::Torque, f32::INFINITY)
        .unwrap_err();
    assert!(e.to_string().contains("wrist"), "{e}");
    let e = sim
        .apply_link_force(LinkId(99), Vector3::zeros(), Point3::origin())
        .unwrap_err();
    assert!(
        matches!(
            e,
            SimError::UnknownId {
                kind: "link",
                id: 99,
                ..
            }
        ),
        "{e}"
    );
    let mut scene = lift_hand_scene();
    scene.articulation.base_link = Some("nope".into());
    assert!(matches!(
        RapierSim::new(scene),
        Err(SimError::UnknownName { .. })
    ));
}

/// Regression: parry's exact cylinder lying on a box gained energy and rolled away in rapier
/// 0.36; cylinders are 32-sided prisms now. A lying cylinder must stay put, even yawed.
#[test]
fn lying_cylinder_rests_at_its_radius() {
    // A cylinder part rotated to lie along x (rpy pitch 90°) must rest on its side.
    let obj = ObjectSpec::parse(
        "mass = 0.3\n[[parts]]\nshape = \"cylinder\"\nradius = 0.03\nlength = 0.2\nrpy = [0.0, 1.5707963, 0.0]\n",
        std::path::Path::new("cyl.toml"),
    )
    .unwrap();
    assert!((obj.min_z() + 0.03).abs() < 1e-6, "min z {}", obj.min_z());
    let scene = SceneSpec::new(robot(PLATE))
        .with_table(TableSpec {
            top_z: 0.1,
            ..Default::default()
        })
        .with_object(
            obj,
            Placement {
                yaw: 0.2,
                ..still([0.0, 0.0])
            },
        );
    let mut sim = RapierSim::new(scene).unwrap();
    let p0 = sim.object_pose(ObjectId(0)).unwrap();
    run_for(&mut sim, 3.0);
    let p = sim.object_pose(ObjectId(0)).unwrap();
    assert!(
        (p.translation.vector - p0.translation.vector).norm() < 2e-3,
        "moved from {:?} to {:?}",
        p0.translation,
        p.translation
    );
    assert!(
        p.rotation.angle_to(&p0.rotation) < 0.01,
        "rolled by {} rad",
        p.rotation.angle_to(&p0.rotation)
    );
}
