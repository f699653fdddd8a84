//! Shared fixtures for vt-sim's tests: small robots written inline, so the tests do not depend on
//! the hand model.
#![allow(dead_code)]

use std::path::Path;
use vt_sim::*;

/// A lift (prismatic z) + wrist (revolute x) carrier chain ending at a palm from which two
/// one-joint fingers branch: exercises the carrier, the base proxy and the branches.
pub const LIFT_HAND: &str = r#"<robot name="lift_hand">
  <link name="world"/>
  <link name="arm"><inertial><origin xyz="0 0 0"/><mass value="1.0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="palm"><inertial><origin xyz="0 0 0"/><mass value="0.2"/><inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0002"/></inertial>
    <collision><origin xyz="0 0 0"/><geometry><box size="0.08 0.08 0.02"/></geometry></collision></link>
  <link name="finger1"><inertial><origin xyz="0 0 -0.03"/><mass value="0.02"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-6"/></inertial>
    <collision><origin xyz="0 0 -0.03"/><geometry><capsule radius="0.008" length="0.04"/></geometry></collision></link>
  <link name="finger2"><inertial><origin xyz="0 0 -0.03"/><mass value="0.02"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-6"/></inertial>
    <collision><origin xyz="0 0 -0.03"/><geometry><capsule radius="0.008" length="0.04"/></geometry></collision></link>
  <link name="tip1"/>
  <joint name="lift" type="prismatic"><parent link="world"/><child link="arm"/><origin xyz="0 0 0.5"/><axis xyz="0 0 1"/>
    <limit lower="-0.2" upper="0.2" effort="200" velocity="2"/><dynamics damping="5"/><servo kp="400" kd="40" armature="0.01"/></joint>
  <joint name="wrist" type="revolute"><parent link="arm"/><child link="palm"/><origin xyz="0 0 -0.1"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="20" velocity="5"/><dynamics damping="0.1"/><servo kp="20" kd="0.5" armature="0.001"/></joint>
  <joint name="f1" type="revolute"><parent link="palm"/><child link="finger1"/><origin xyz="0.03 0 -0.01"/><axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="1.5" effort="2" velocity="5"/><dynamics damping="0.02"/><servo kp="1" kd="0" armature="0.001"/></joint>
  <joint name="f2" type="revolute"><parent link="palm"/><child link="finger2"/><origin xyz="-0.03 0 -0.01"/><axis xyz="0 -1 0"/>
    <limit lower="-0.5" upper="1.5" effort="2" velocity="5"/><dynamics damping="0.02"/><servo kp="1" kd="0" armature="0.001"/></joint>
  <joint name="tip1_frame" type="fixed"><parent link="finger1"/><child link="tip1"/><origin xyz="0 0 -0.06"/></joint>
</robot>"#;

/// A single fixed plate: a robot with no joints, to test contact readings.
pub const PLATE: &str = r#"<robot name="plate">
  <link name="plate"><inertial><origin xyz="0 0 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <collision><origin xyz="0 0 -0.01"/><geometry><box size="0.4 0.4 0.02"/></geometry></collision></link>
</robot>"#;

pub fn robot(xml: &str) -> RobotModel {
    parse_urdf(xml, Path::new("test.urdf")).expect("fixture URDF parses")
}

pub fn cube(mass: f64, side: f64) -> ObjectSpec {
    ObjectSpec::parse(
        &format!("mass = {mass}\n[[parts]]\nshape = \"box\"\nsize = [{side}, {side}, {side}]\n"),
        Path::new("cube.toml"),
    )
    .expect("fixture object parses")
}

pub fn ball(mass: f64, radius: f64) -> ObjectSpec {
    ObjectSpec::parse(
        &format!("mass = {mass}\n[[parts]]\nshape = \"sphere\"\nradius = {radius}\n"),
        Path::new("ball.toml"),
    )
    .expect("fixture object parses")
}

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
