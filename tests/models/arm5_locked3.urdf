<?xml version="1.0" encoding="UTF-8"?>
<!--
  arm5_locked3: a 5-joint hanging arm of which j1 and j3 are driven and j2, j4, j5 locked
  (n = 2, m = 3); the cable file locks j2 = 0.3, j4 = -0.4, j5 = 0.25 rad. World z up,
  gravity -z. Base link "stand". j1 about +y at the origin, j2 about +x at 0.3 m, j3 about +y
  0.15 m further, j4 about +y 0.3 m further, j5 about +z 0.12 m further. Links l1 1.2 kg,
  l2 0.5 kg, l3 1.0 kg, l4 0.4 kg, l5 0.3 kg. j2 tilts the distal chain out of the x-z plane.
-->
<robot name="arm5_locked3">
  <link name="stand">
    <visual name="stand_visual">
      <origin xyz="0.0 0.0 0.06" rpy="0.0 0.0 0.0"/>
      <geometry>
        <box size="0.1 0.1 0.08"/>
      </geometry>
      <material name="stand_colour">
        <color rgba="0.6 0.6 0.65 1.0"/>
      </material>
    </visual>
    <collision name="stand_collision">
      <origin xyz="0.0 0.0 0.06" rpy="0.0 0.0 0.0"/>
      <geometry>
        <box size="0.1 0.1 0.08"/>
      </geometry>
    </collision>
  </link>
  <link name="l1">
    <inertial>
      <origin xyz="0.0 0.0 -0.15" rpy="0.0 0.0 0.0"/>
      <mass value="1.2"/>
      <inertia ixx="0.009269999999999999" ixy="0" ixz="0" iyy="0.009269999999999999" iyz="0" izz="0.0005399999999999999"/>
    </inertial>
    <visual name="l1_visual">
      <origin xyz="0.0 0.0 -0.15" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.03" length="0.3"/>
      </geometry>
      <material name="l1_colour">
        <color rgba="0.6 0.6 0.65 1.0"/>
      </material>
    </visual>
    <collision name="l1_collision">
      <origin xyz="0.0 0.0 -0.15" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.03" length="0.3"/>
      </geometry>
    </collision>
  </link>
  <link name="l2">
    <inertial>
      <origin xyz="0.0 0.0 -0.075" rpy="0.0 0.0 0.0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0010355" ixy="0" ixz="0" iyy="0.0010355" iyz="0" izz="0.00019600000000000002"/>
    </inertial>
    <visual name="l2_visual">
      <origin xyz="0.0 0.0 -0.075" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.028" length="0.15"/>
      </geometry>
      <material name="l2_colour">
        <color rgba="0.5 0.5 0.5 1.0"/>
      </material>
    </visual>
    <collision name="l2_collision">
      <origin xyz="0.0 0.0 -0.075" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.028" length="0.15"/>
      </geometry>
    </collision>
  </link>
  <link name="l3">
    <inertial>
      <origin xyz="0.0 0.0 -0.15" rpy="0.0 0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="0.00765625" ixy="0" ixz="0" iyy="0.00765625" iyz="0" izz="0.00031250000000000006"/>
    </inertial>
    <visual name="l3_visual">
      <origin xyz="0.0 0.0 -0.15" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.025" length="0.3"/>
      </geometry>
      <material name="l3_colour">
        <color rgba="0.3 0.5 0.8 1.0"/>
      </material>
    </visual>
    <collision name="l3_collision">
      <origin xyz="0.0 0.0 -0.15" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.025" length="0.3"/>
      </geometry>
    </collision>
  </link>
  <link name="l4">
    <inertial>
      <origin xyz="0.0 0.0 -0.06" rpy="0.0 0.0 0.0"/>
      <mass value="0.4"/>
      <inertia ixx="0.0005283999999999999" ixy="0" ixz="0" iyy="0.0005283999999999999" iyz="0" izz="9.68e-05"/>
    </inertial>
    <visual name="l4_visual">
      <origin xyz="0.0 0.0 -0.06" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.022" length="0.12"/>
      </geometry>
      <material name="l4_colour">
        <color rgba="0.5 0.5 0.5 1.0"/>
      </material>
    </visual>
    <collision name="l4_collision">
      <origin xyz="0.0 0.0 -0.06" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.022" length="0.12"/>
      </geometry>
    </collision>
  </link>
  <link name="l5">
    <inertial>
      <origin xyz="0.03 0.0 -0.04" rpy="0.0 0.0 0.0"/>
      <mass value="0.3"/>
      <inertia ixx="0.00019999999999999998" ixy="0" ixz="0" iyy="0.00041" iyz="0" izz="0.00029000000000000006"/>
    </inertial>
    <visual name="l5_visual">
      <origin xyz="0.03 0.0 -0.04" rpy="0.0 0.0 0.0"/>
      <geometry>
        <box size="0.1 0.04 0.08"/>
      </geometry>
      <material name="l5_colour">
        <color rgba="0.8 0.3 0.2 1.0"/>
      </material>
    </visual>
    <collision name="l5_collision">
      <origin xyz="0.03 0.0 -0.04" rpy="0.0 0.0 0.0"/>
      <geometry>
        <box size="0.1 0.04 0.08"/>
      </geometry>
    </collision>
  </link>
  <joint name="j1" type="revolute">
    <parent link="stand"/>
    <child link="l1"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-0.7" upper="0.7" effort="200.0" velocity="10.0"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="l1"/>
    <child link="l2"/>
    <origin xyz="0.0 0.0 -0.3" rpy="0.0 0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-0.5" upper="0.5" effort="200.0" velocity="10.0"/>
  </joint>
  <joint name="j3" type="revolute">
    <parent link="l2"/>
    <child link="l3"/>
    <origin xyz="0.0 0.0 -0.15" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-1.0" upper="0.6" effort="200.0" velocity="10.0"/>
  </joint>
  <joint name="j4" type="revolute">
    <parent link="l3"/>
    <child link="l4"/>
    <origin xyz="0.0 0.0 -0.3" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-1.0" upper="1.0" effort="200.0" velocity="10.0"/>
  </joint>
  <joint name="j5" type="revolute">
    <parent link="l4"/>
    <child link="l5"/>
    <origin xyz="0.0 0.0 -0.12" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-1.0" upper="1.0" effort="200.0" velocity="10.0"/>
  </joint>
</robot>
