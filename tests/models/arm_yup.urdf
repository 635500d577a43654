<?xml version="1.0" encoding="UTF-8"?>
<!--
  arm_yup: a 3-link planar arm in a y-up world (n = 3, m = 4), gravity (0, -9.81, 0).
  Base link "ground". shoulder, elbow (0.4 m) and wrist (0.35 m further) all about +z; links
  along +y. upper 1.5 kg cylinder r = 0.03, L = 0.4; fore 1.0 kg cylinder r = 0.025,
  L = 0.35; hand 0.4 kg bar 0.24 x 0.04 x 0.04 centred 0.04 m beyond the wrist.
-->
<robot name="arm_yup">
  <link name="ground">
    <visual name="ground_visual">
      <origin xyz="0.0 -0.06 0.0" rpy="0.0 0.0 0.0"/>
      <geometry>
        <box size="0.16 0.06 0.16"/>
      </geometry>
      <material name="ground_colour">
        <color rgba="0.6 0.6 0.65 1.0"/>
      </material>
    </visual>
    <collision name="ground_collision">
      <origin xyz="0.0 -0.06 0.0" rpy="0.0 0.0 0.0"/>
      <geometry>
        <box size="0.16 0.06 0.16"/>
      </geometry>
    </collision>
  </link>
  <link name="upper">
    <inertial>
      <origin xyz="0.0 0.2 0.0" rpy="1.5707963267948966 0.0 0.0"/>
      <mass value="1.5"/>
      <inertia ixx="0.020337500000000005" ixy="0" ixz="0" iyy="0.020337500000000005" iyz="0" izz="0.0006749999999999999"/>
    </inertial>
    <visual name="upper_visual">
      <origin xyz="0.0 0.2 0.0" rpy="1.5707963267948966 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.03" length="0.4"/>
      </geometry>
      <material name="upper_colour">
        <color rgba="0.6 0.6 0.65 1.0"/>
      </material>
    </visual>
    <collision name="upper_collision">
      <origin xyz="0.0 0.2 0.0" rpy="1.5707963267948966 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.03" length="0.4"/>
      </geometry>
    </collision>
  </link>
  <link name="fore">
    <inertial>
      <origin xyz="0.0 0.175 0.0" rpy="1.5707963267948966 0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="0.010364583333333332" ixy="0" ixz="0" iyy="0.010364583333333332" iyz="0" izz="0.00031250000000000006"/>
    </inertial>
    <visual name="fore_visual">
      <origin xyz="0.0 0.175 0.0" rpy="1.5707963267948966 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.025" length="0.35"/>
      </geometry>
      <material name="fore_colour">
        <color rgba="0.3 0.5 0.8 1.0"/>
      </material>
    </visual>
    <collision name="fore_collision">
      <origin xyz="0.0 0.175 0.0" rpy="1.5707963267948966 0.0 0.0"/>
      <geometry>
        <cylinder radius="0.025" length="0.35"/>
      </geometry>
    </collision>
  </link>
  <link name="hand">
    <inertial>
      <origin xyz="0.0 0.04 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="0.4"/>
      <inertia ixx="0.00010666666666666667" ixy="0" ixz="0" iyy="0.001973333333333333" iyz="0" izz="0.001973333333333333"/>
    </inertial>
    <visual name="hand_visual">
      <origin xyz="0.0 0.04 0.0" rpy="0.0 0.0 0.0"/>
      <geometry>
        <box size="0.24 0.04 0.04"/>
      </geometry>
      <material name="hand_colour">
        <color rgba="0.8 0.3 0.2 1.0"/>
      </material>
    </visual>
    <collision name="hand_collision">
      <origin xyz="0.0 0.04 0.0" rpy="0.0 0.0 0.0"/>
      <geometry>
        <box size="0.24 0.04 0.04"/>
      </geometry>
    </collision>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="ground"/>
    <child link="upper"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-0.6" upper="0.6" effort="200.0" velocity="10.0"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper"/>
    <child link="fore"/>
    <origin xyz="0.0 0.4 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-0.2" upper="1.2" effort="200.0" velocity="10.0"/>
  </joint>
  <joint name="wrist" type="revolute">
    <parent link="fore"/>
    <child link="hand"/>
    <origin xyz="0.0 0.35 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-0.8" upper="0.4" effort="200.0" velocity="10.0"/>
  </joint>
</robot>
