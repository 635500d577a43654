<?xml version="1.0" encoding="UTF-8"?>
<!--
  pendulum_3c: a 1-DOF pendulum for the generic test suite (n = 1, m = 3), written by a
  generator script (exact values). World x forward, y left, z up, gravity -z. Base link "mount".
  Joint "swing" turns about (0, -1, 0) at the origin (theta > 0 swings the rod toward +x).
  rod: 1.0 kg solid cylinder r = 0.03 m, L = 0.6 m, CoM 0.3 m below the pivot.
  bob: 0.5 kg cube of side 0.08 m centred 0.6 m below the pivot, on a fixed joint.
  Closed form: M = I_rod + m_rod 0.3^2 + I_bob + m_bob 0.6^2 = 0.300758333 kg m^2,
  gravity torque = (1.0 * 0.3 + 0.5 * 0.6) * 9.81 * sin(theta).
-->
<robot name="pendulum_3c">
  <link name="mount">
    <visual name="mount_visual">
      <origin xyz="0.0 0.0 0.06" rpy="0.0 0.0 0.0"/>
      <geometry>
        <box size="0.08 0.08 0.08"/>
      </geometry>
      <material name="mount_colour">
        <color rgba="0.6 0.6 0.65 1.0"/>
      </material>
    </visual>
    <collision name="mount_collision">
      <origin xyz="0.0 0.0 0.06" rpy="0.0 0.0 0.0"/>
      <geometry>
        <box size="0.08 0.08 0.08"/>
      </geometry>
    </collision>
  </link>
  <link name="rod">
    <inertial>
      <origin xyz="0.0 0.0 -0.3" rpy="0.0 0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="0.030225" ixy="0" ixz="0" iyy="0.030225" iyz="0" izz="0.00045"/>
    </inertial>
    <visual name="rod_visual">
      <origin xyz="0.0 0.0 -0.3" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.03" length="0.6"/>
      </geometry>
      <material name="rod_colour">
        <color rgba="0.6 0.6 0.65 1.0"/>
      </material>
    </visual>
    <collision name="rod_collision">
      <origin xyz="0.0 0.0 -0.3" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.03" length="0.6"/>
      </geometry>
    </collision>
  </link>
  <link name="bob">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0005333333333333334" ixy="0" ixz="0" iyy="0.0005333333333333334" iyz="0" izz="0.0005333333333333334"/>
    </inertial>
    <visual name="bob_visual">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry>
        <box size="0.08 0.08 0.08"/>
      </geometry>
      <material name="bob_colour">
        <color rgba="0.8 0.3 0.2 1.0"/>
      </material>
    </visual>
    <collision name="bob_collision">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry>
        <box size="0.08 0.08 0.08"/>
      </geometry>
    </collision>
  </link>
  <joint name="swing" type="revolute">
    <parent link="mount"/>
    <child link="rod"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 -1.0 0.0"/>
    <limit lower="-1.0" upper="1.0" effort="200.0" velocity="10.0"/>
  </joint>
  <joint name="bob_joint" type="fixed">
    <parent link="rod"/>
    <child link="bob"/>
    <origin xyz="0.0 0.0 -0.6" rpy="0.0 0.0 0.0"/>
  </joint>
</robot>
