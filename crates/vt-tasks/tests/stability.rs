//! Issue 2, "Stability": fingers closed on the ball, lifted and held 5 s under Position control.

use vt_sim::Simulator;
use vt_tasks::*;

#[test]
fn ball_grasp_holds_five_seconds_without_penetration_or_drift() {
    let cfg = SceneConfig {
        object_xy_noise: 0.0,
        object_yaw_noise: 0.0,
        ..Default::default()
    };
    let scene = GraspScene::new(&cfg, "ball", None).unwrap();
    let mut held = grasp_ball(&scene).unwrap();
    assert!(held.lifted_m > 0.08, "lifted only {} m", held.lifted_m);
    let st = held.hold(5.0);
    assert!(!st.nan);
    assert!(
        st.max_penetration_m <= 0.002,
        "penetration {} m",
        st.max_penetration_m
    );
    assert!(st.max_drift_m <= 0.002, "drift {} m", st.max_drift_m);
    // Still held: well above the table.
    let z = held
        .sim
        .object_pose(vt_sim::ObjectId(0))
        .unwrap()
        .translation
        .z as f64;
    assert!(z > cfg.table_top_z + 0.035 + 0.08, "object at z = {z}");
}

#[test]
fn hand_layout_names_the_seven_agents() {
    let model = vt_sim::load_urdf(default_urdf()).unwrap();
    let hand = HandLayout::new(&model).unwrap();
    let counts: Vec<usize> = Part::ALL.iter().map(|p| hand.joints(*p).len()).collect();
    assert_eq!(counts, vec![6, 2, 5, 4, 4, 4, 5]);
    assert_eq!(hand.finger_joints().count(), 22);
    assert_eq!(Part::Thumb.adjacent(), &[Part::Index]);
    // Another robot is not the hand.
    let other = vt_sim::parse_urdf(
        r#"<robot name="x"><link name="a"/></robot>"#,
        std::path::Path::new("x.urdf"),
    )
    .unwrap();
    let e = HandLayout::new(&other).unwrap_err();
    assert!(e.to_string().contains("ARTx"), "{e}");
}
