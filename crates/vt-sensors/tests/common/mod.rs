//! Fixtures shared by vt-sensors' tests: small robots written inline (after vt-sim's
//! tests/common.rs), so the tests depend neither on the hand model nor on vt-sim's test files.
#![allow(dead_code)]

use nalgebra::{Point3, Vector3};
use std::path::Path;
use vt_sim::*;

/// Fixed plates, all rigidly attached to the root `plate` (top faces at z = 0):
/// `plate` (0.4 × 0.4 m) centred at the origin; `left` and `right` (0.1 × 0.2 m each), side by
/// side at x ∈ [0.6, 0.7] and [0.7, 0.8], so that a cube centred at x = 0.7 rests on both;
/// `far` (0.1 × 0.1 m) at x = −1, touching nothing; `site`, a pure frame with no collision.
pub const PLATES: &str = r#"<robot name="plates">
  <link name="plate"><inertial><origin xyz="0 0 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <collision><origin xyz="0 0 -0.01"/><geometry><box size="0.4 0.4 0.02"/></geometry></collision></link>
  <link name="left"><inertial><origin xyz="0 0 0"/><mass value="0.1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <collision><origin xyz="0 0 -0.01"/><geometry><box size="0.1 0.2 0.02"/></geometry></collision></link>
  <link name="right"><inertial><origin xyz="0 0 0"/><mass value="0.1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <collision><origin xyz="0 0 -0.01"/><geometry><box size="0.1 0.2 0.02"/></geometry></collision></link>
  <link name="far"><inertial><origin xyz="0 0 0"/><mass value="0.1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <collision><origin xyz="0 0 -0.01"/><geometry><box size="0.1 0.1 0.02"/></geometry></collision></link>
  <link name="site"/>
  <joint name="left_fix" type="fixed"><parent link="plate"/><child link="left"/><origin xyz="0.65 0 0"/></joint>
  <joint name="right_fix" type="fixed"><parent link="plate"/><child link="right"/><origin xyz="0.75 0 0"/></joint>
  <joint name="far_fix" type="fixed"><parent link="plate"/><child link="far"/><origin xyz="-1 0 0"/></joint>
  <joint name="site_fix" type="fixed"><parent link="plate"/><child link="site"/><origin xyz="0 0 0.1"/></joint>
</robot>"#;

/// vt-sim's LIFT_HAND: a lift (prismatic z, palm at z = 0.4 m) and a wrist carrying a palm with
/// two one-joint fingers hanging down (capsules, lowest point 0.1 m below the palm's centre).
pub const LIFT_HAND: &str = r#"<robot name="lift_hand">
  <link name="world"/>
  <link name="arm"><inertial><origin xyz="0 0 0"/><mass value="1.0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="palm"><inertial><origin xyz="0 0 0"/><mass value="0.2"/><inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0002"/></inertial>
    <collision><origin xyz="0 0 0"/><geometry><box size="0.08 0.08 0.02"/></geometry></collision></link>
  <link name="finger1"><inertial><origin xyz="0 0 -0.03"/><mass value="0.02"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-6"/></inertial>
    <collision><origin xyz="0 0 -0.03"/><geometry><capsule radius="0.008" length="0.04"/></geometry></collision></link>
  <link name="finger2"><inertial><origin xyz="0 0 -0.03"/><mass value="0.02"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-6"/></inertial>
    <collision><origin xyz="0 0 -0.03"/><geometry><capsule radius="0.008" length="0.04"/></geometry></collision></link>
  <joint name="lift" type="prismatic"><parent link="world"/><child link="arm"/><origin xyz="0 0 0.5"/><axis xyz="0 0 1"/>
    <limit lower="-0.2" upper="0.2" effort="200" velocity="2"/><dynamics damping="5"/><servo kp="400" kd="40" armature="0.01"/></joint>
  <joint name="wrist" type="revolute"><parent link="arm"/><child link="palm"/><origin xyz="0 0 -0.1"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="20" velocity="5"/><dynamics damping="0.1"/><servo kp="20" kd="0.5" armature="0.001"/></joint>
  <joint name="f1" type="revolute"><parent link="palm"/><child link="finger1"/><origin xyz="0.03 0 -0.01"/><axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="1.5" effort="2" velocity="5"/><dynamics damping="0.02"/><servo kp="1" kd="0" armature="0.001"/></joint>
  <joint name="f2" type="revolute"><parent link="palm"/><child link="finger2"/><origin xyz="-0.03 0 -0.01"/><axis xyz="0 -1 0"/>
    <limit lower="-0.5" upper="1.5" effort="2" velocity="5"/><dynamics damping="0.02"/><servo kp="1" kd="0" armature="0.001"/></joint>
</robot>"#;

/// Gravity (m/s²), as vt-sim's default.
pub const G: f64 = 9.81;

/// Parses a fixture URDF.
pub fn robot(xml: &str) -> RobotModel {
    parse_urdf(xml, Path::new("test.urdf")).expect("fixture URDF parses")
}

/// A box of `side` m and `mass` kg.
pub fn cube(mass: f64, side: f64) -> ObjectSpec {
    ObjectSpec::parse(
        &format!("mass = {mass}\n[[parts]]\nshape = \"box\"\nsize = [{side}, {side}, {side}]\n"),
        Path::new("cube.toml"),
    )
    .expect("fixture object parses")
}

/// A sphere of `radius` m and `mass` kg.
pub fn ball(mass: f64, radius: f64) -> ObjectSpec {
    ObjectSpec::parse(
        &format!("mass = {mass}\n[[parts]]\nshape = \"sphere\"\nradius = {radius}\n"),
        Path::new("ball.toml"),
    )
    .expect("fixture object parses")
}

/// A placement without randomisation.
pub fn still(xy: [f64; 2]) -> Placement {
    Placement {
        xy,
        xy_noise: 0.0,
        yaw_noise: 0.0,
        ..Default::default()
    }
}

/// Steps until the simulated time reaches `t` (s).
pub fn run_for(sim: &mut dyn Simulator, t: f64) {
    let n = (t / sim.dt() as f64).round() as usize;
    for _ in 0..n {
        sim.step();
    }
}

/// A contact of `link` with `other` pressing with `force` N (geometry irrelevant to sensors).
pub fn contact(link: usize, other: Body, force: f32) -> Contact {
    Contact {
        link: LinkId(link),
        other,
        normal_force: force,
        point: Point3::origin(),
        normal: Vector3::z(),
        penetration: 0.0,
    }
}

/// Owned labels.
pub fn labels(names: &[&str]) -> Vec<String> {
    names.iter().map(|s| s.to_string()).collect()
}
