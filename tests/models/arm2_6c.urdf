<?xml version="1.0" encoding="UTF-8"?>
<!--
  arm2_6c: a 2-link planar arm standing up from its base (n = 2, m = 6). World z up,
  gravity -z. Base link "base". Shoulder at the origin and elbow at 0.5 m along the upper
  arm, both about +y (theta > 0 leans toward +x).
  upper: 2.0 kg cylinder r = 0.035, L = 0.5, CoM 0.25 m along +z.
  fore: 1.0 kg cylinder r = 0.03, L = 0.4, CoM 0.2 m along +z.
-->
<robot name="arm2_6c">
  <link name="base">
    <visual name="base_visual">
      <origin xyz="0.0 0.0 -0.06" rpy="0.0 0.0 0.0"/>
      <geometry>
        <box size="0.12 0.12 0.08"/>
      </geometry>
      <material name="base_colour">
        <color rgba="0.6 0.6 0.65 1.0"/>
      </material>
    </visual>
    <collision name="base_collision">
      <origin xyz="0.0 0.0 -0.06" rpy="0.0 0.0 0.0"/>
      <geometry>
        <box size="0.12 0.12 0.08"/>
      </geometry>
    </collision>
  </link>
  <link name="upper">
    <inertial>
      <origin xyz="0.0 0.0 0.25" rpy="0.0 0.0 0.0"/>
      <mass value="2.0"/>
      <inertia ixx="0.042279166666666666" ixy="0" ixz="0" iyy="0.042279166666666666" iyz="0" izz="0.0012250000000000002"/>
    </inertial>
    <visual name="upper_visual">
      <origin xyz="0.0 0.0 0.25" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.035" length="0.5"/>
      </geometry>
      <material name="upper_colour">
        <color rgba="0.6 0.6 0.65 1.0"/>
      </material>
    </visual>
    <collision name="upper_collision">
      <origin xyz="0.0 0.0 0.25" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.035" length="0.5"/>
      </geometry>
    </collision>
  </link>
  <link name="fore">
    <inertial>
      <origin xyz="0.0 0.0 0.2" rpy="0.0 0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="0.013558333333333337" ixy="0" ixz="0" iyy="0.013558333333333337" iyz="0" izz="0.00045"/>
    </inertial>
    <visual name="fore_visual">
      <origin xyz="0.0 0.0 0.2" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.03" length="0.4"/>
      </geometry>
      <material name="fore_colour">
        <color rgba="0.3 0.5 0.8 1.0"/>
      </material>
    </visual>
    <collision name="fore_collision">
      <origin xyz="0.0 0.0 0.2" rpy="0.0 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.03" length="0.4"/>
      </geometry>
    </collision>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/>
    <child link="upper"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-1.0" upper="1.0" effort="200.0" velocity="10.0"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper"/>
    <child link="fore"/>
    <origin xyz="0.0 0.0 0.5" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-1.2" upper="1.2" effort="200.0" velocity="10.0"/>
  </joint>
</robot>
