<?xml version="1.0" encoding="UTF-8"?>
<!--
  A single pendulum for analytic tests (hand-written).
  World: x forward, y left, z up, gravity -z. The joint turns about (0, -1, 0) at the
  origin, so theta > 0 swings the hanging link toward +x.
  Link: m = 1.0 kg, CoM at (0, 0, -0.5) (l_c = 0.5 m), Ixx = Iyy = Izz = 0.02 kg m^2 about
  the CoM, length 1 m; massless frame "tip" at (0, 0, -1).
  Analytic values: M = m l_c^2 + Iyy = 0.27 kg m^2, gravity torque g(theta) = m g l_c sin(theta).
-->
<robot name="pendulum">
  <link name="base"/>
  <link name="link">
    <inertial>
      <origin xyz="0 0 -0.5" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/>
    </inertial>
    <visual name="link_visual">
      <origin xyz="0 0 -0.5" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.02" length="1.0"/>
      </geometry>
      <material name="steel">
        <color rgba="0.6 0.6 0.65 1.0"/>
      </material>
    </visual>
  </link>
  <link name="tip"/>
  <joint name="joint" type="revolute">
    <parent link="base"/>
    <child link="link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="100.0" velocity="10.0"/>
  </joint>
  <joint name="tip_joint" type="fixed">
    <parent link="link"/>
    <child link="tip"/>
    <origin xyz="0 0 -1.0" rpy="0 0 0"/>
  </joint>
</robot>
