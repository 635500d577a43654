<?xml version="1.0" encoding="UTF-8"?>
<!--
  leg4_abduction: a 4-DOF non-planar leg-like chain (n = 4, m = 6). World z up, gravity -z.
  Base link "pelvis". hip_flexion about (0, -1, 0) and hip_abduction about (1, 0, 0), both at
  the origin (a 0.3 kg yoke between them), knee about (0, 1, 0) at 0.4 m, ankle about
  (0, -1, 0) at 0.4 m below the knee. thigh 3.0 kg, shank 1.5 kg, foot 0.6 kg.
-->
<robot name="leg4_abduction">
  <link name="pelvis">
    <visual name="pelvis_visual">
      <origin xyz="0.0 0.0 0.12" rpy="0.0 0.0 0.0"/>
      <geometry>
        <box size="0.16 0.24 0.1"/>
      </geometry>
      <material name="pelvis_colour">
        <color rgba="0.6 0.6 0.65 1.0"/>
      </material>
    </visual>
    <collision name="pelvis_collision">
      <origin xyz="0.0 0.0 0.12" rpy="0.0 0.0 0.0"/>
      <geometry>
        <box size="0.16 0.24 0.1"/>
      </geometry>
    </collision>
  </link>
  <link name="hip_yoke">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="0.3"/>
      <inertia ixx="0.00017999999999999998" ixy="0" ixz="0" iyy="0.00017999999999999998" iyz="0" izz="0.00017999999999999998"/>
    </inertial>
    <visual name="hip_yoke_visual">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry>
        <box size="0.06 0.06 0.06"/>
      </geometry>
      <material name="hip_yoke_colour">
        <color rgba="0.6 0.6 0.65 1.0"/>
      </material>
    </visual>
    <collision name="hip_yoke_collision">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry>
        <box size="0.06 0.06 0.06"/>
      </geometry>
    </collision>
  </link>
  <link name="thigh">
    <inertial>
      <origin xyz="0.0 0.0 -0.2" rpy="0.0 0.0 0.0"/>
      <mass value="3.0"/>
      <inertia ixx="0.041875000000000016" ixy="0" ixz="0" iyy="0.041875000000000016" iyz="0" izz="0.0037500000000000007"/>
    </inertial>
    <visual name="thigh_visual">
      <origin xyz="0.0 0.0 -0.2" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.05" length="0.4"/>
      </geometry>
      <material name="thigh_colour">
        <color rgba="0.6 0.6 0.65 1.0"/>
      </material>
    </visual>
    <collision name="thigh_collision">
      <origin xyz="0.0 0.0 -0.2" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.05" length="0.4"/>
      </geometry>
    </collision>
  </link>
  <link name="shank">
    <inertial>
      <origin xyz="0.0 0.0 -0.2" rpy="0.0 0.0 0.0"/>
      <mass value="1.5"/>
      <inertia ixx="0.020600000000000004" ixy="0" ixz="0" iyy="0.020600000000000004" iyz="0" izz="0.0012"/>
    </inertial>
    <visual name="shank_visual">
      <origin xyz="0.0 0.0 -0.2" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.04" length="0.4"/>
      </geometry>
      <material name="shank_colour">
        <color rgba="0.3 0.5 0.8 1.0"/>
      </material>
    </visual>
    <collision name="shank_collision">
      <origin xyz="0.0 0.0 -0.2" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.04" length="0.4"/>
      </geometry>
    </collision>
  </link>
  <link name="foot">
    <inertial>
      <origin xyz="0.06 0.0 -0.04" rpy="0.0 0.0 0.0"/>
      <mass value="0.6"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0026" iyz="0" izz="0.00274"/>
    </inertial>
    <visual name="foot_visual">
      <origin xyz="0.06 0.0 -0.04" rpy="0.0 0.0 0.0"/>
      <geometry>
        <box size="0.22 0.08 0.06"/>
      </geometry>
      <material name="foot_colour">
        <color rgba="0.8 0.3 0.2 1.0"/>
      </material>
    </visual>
    <collision name="foot_collision">
      <origin xyz="0.06 0.0 -0.04" rpy="0.0 0.0 0.0"/>
      <geometry>
        <box size="0.22 0.08 0.06"/>
      </geometry>
    </collision>
  </link>
  <joint name="hip_flexion" type="revolute">
    <parent link="pelvis"/>
    <child link="hip_yoke"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 -1.0 0.0"/>
    <limit lower="-0.5" upper="1.2" effort="200.0" velocity="10.0"/>
  </joint>
  <joint name="hip_abduction" type="revolute">
    <parent link="hip_yoke"/>
    <child link="thigh"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-0.3" upper="0.6" effort="200.0" velocity="10.0"/>
  </joint>
  <joint name="knee" type="revolute">
    <parent link="thigh"/>
    <child link="shank"/>
    <origin xyz="0.0 0.0 -0.4" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="0.0" upper="1.4" effort="200.0" velocity="10.0"/>
  </joint>
  <joint name="ankle" type="revolute">
    <parent link="shank"/>
    <child link="foot"/>
    <origin xyz="0.0 0.0 -0.4" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 -1.0 0.0"/>
    <limit lower="-0.5" upper="0.4" effort="200.0" velocity="10.0"/>
  </joint>
</robot>
