<?xml version="1.0" encoding="UTF-8"?>
<!--
  prismatic_revolute: a vertical slider carrying a pendulum (n = 2, m = 4). World z up,
  gravity -z. Base link "rail". Joint "slide" (prismatic, +z) moves the carriage (1.5 kg
  box 0.12 x 0.12 x 0.08, centred at its origin); joint "swing" about (0, -1, 0), 0.05 m below
  the carriage origin, carries the rod (0.8 kg cylinder r = 0.025, L = 0.5, CoM 0.25 m below).
  Closed form: M = [[2.3, 0.2 sin t], [0.2 sin t, 0.066791667]],
  gravity = [2.3 * 9.81, 0.8 * 9.81 * 0.25 sin t].
-->
<robot name="prismatic_revolute">
  <link name="rail">
    <visual name="rail_visual">
      <origin xyz="0.0 -0.12 0.0" rpy="0.0 0.0 0.0"/>
      <geometry>
        <box size="0.04 0.04 0.8"/>
      </geometry>
      <material name="rail_colour">
        <color rgba="0.6 0.6 0.65 1.0"/>
      </material>
    </visual>
    <collision name="rail_collision">
      <origin xyz="0.0 -0.12 0.0" rpy="0.0 0.0 0.0"/>
      <geometry>
        <box size="0.04 0.04 0.8"/>
      </geometry>
    </collision>
  </link>
  <link name="carriage">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="1.5"/>
      <inertia ixx="0.0026" ixy="0" ixz="0" iyy="0.0026" iyz="0" izz="0.0036"/>
    </inertial>
    <visual name="carriage_visual">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry>
        <box size="0.12 0.12 0.08"/>
      </geometry>
      <material name="carriage_colour">
        <color rgba="0.3 0.7 0.3 1.0"/>
      </material>
    </visual>
    <collision name="carriage_collision">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry>
        <box size="0.12 0.12 0.08"/>
      </geometry>
    </collision>
  </link>
  <link name="rod">
    <inertial>
      <origin xyz="0.0 0.0 -0.25" rpy="0.0 0.0 0.0"/>
      <mass value="0.8"/>
      <inertia ixx="0.016791666666666667" ixy="0" ixz="0" iyy="0.016791666666666667" iyz="0" izz="0.00025000000000000006"/>
    </inertial>
    <visual name="rod_visual">
      <origin xyz="0.0 0.0 -0.25" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.025" length="0.5"/>
      </geometry>
      <material name="rod_colour">
        <color rgba="0.6 0.6 0.65 1.0"/>
      </material>
    </visual>
    <collision name="rod_collision">
      <origin xyz="0.0 0.0 -0.25" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.025" length="0.5"/>
      </geometry>
    </collision>
  </link>
  <joint name="slide" type="prismatic">
    <parent link="rail"/>
    <child link="carriage"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-0.25" upper="0.25" effort="200.0" velocity="10.0"/>
  </joint>
  <joint name="swing" type="revolute">
    <parent link="carriage"/>
    <child link="rod"/>
    <origin xyz="0.0 0.0 -0.05" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 -1.0 0.0"/>
    <limit lower="-1.0" upper="1.0" effort="200.0" velocity="10.0"/>
  </joint>
</robot>
