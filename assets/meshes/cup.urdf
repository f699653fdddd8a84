<?xml version="1.0"?>
<!-- cup.obj as PyBullet writes an object URDF; written by tools/gen_mesh_objects.py -->
<robot name="cup">
  <link name="baseLink">
    <contact>
      <lateral_friction value="0.9"/>
      <rolling_friction value="0.0"/>
      <spinning_friction value="0.001"/>
    </contact>
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 0.04"/>
      <mass value="0.25"/>
      <inertia ixx="3e-4" ixy="0" ixz="0" iyy="3e-4" iyz="0" izz="2e-4"/>
    </inertial>
    <visual>
      <geometry><mesh filename="package://cup.obj" scale="1 1 1"/></geometry>
      <material name="white"><color rgba="1 1 1 1"/></material>
    </visual>
    <collision>
      <geometry><mesh filename="package://cup.obj" scale="1 1 1"/></geometry>
    </collision>
  </link>
</robot>
