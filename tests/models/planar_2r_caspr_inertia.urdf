<?xml version="1.0" encoding="UTF-8"?>
<!--
  CASPR's "Example_2R_planar_XZ" (darwinlau/CASPR,
  data/model_config/models/examples/Example_2R_planar_XZ/*_bodies.xml), as a URDF.
  World: x right, y out of the plane, z up, gravity -z (CASPR's convention). Two revolute
  joints about +y (CASPR joint type R_Y): "shoulder" at the origin, "elbow" at (0, 0, 1)
  of link1. theta = 0 is the arm standing straight up (an inverted double pendulum held
  by four cables from anchors on the ground, see planar_2r.yaml).
  Links as in CASPR: 1.0 m long, 0.1 kg, CoM at mid-length (0, 0, 0.5).
  VARIANT with CASPR's inertias kept (Iyy raised from 0 to 1e-6 to be positive definite).
  Not physical for a 0.1 kg, 1 m rod; kept to reproduce the light-arm slack, which is a
  plant-step instability (needs dt_plant <= 0.28 ms), see the report. Original note:
  Inertias: CASPR's file gives Ixx = Izz = 0.083333, Iyy = 0 about the CoM (the 1 kg rod's
  values, with the zero on the joint axis): not positive definite. Here the uniform thin
  rod of 0.1 kg, 1 m, radius 0.01 m along z: Ixx = Iyy = m L^2/12 = 8.3333e-3,
  Izz = m r^2/2 = 5e-6 kg m^2 (positive definite, triangle inequality holds).
  Joint limits: +-75 deg = +-1.3089969 rad (CASPR: +-pi, with which the excursion,
  a = 0.2 x range = 1.26 rad, is not tensionable within 10-100 N). With +-75 deg the
  excursion (a = 0.524 rad) has a worst tension margin of 13.48 N.
-->
<robot name="planar_2r_caspr_inertia">
  <link name="base"/>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.5" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.083333" ixy="0" ixz="0" iyy="1.0e-6" iyz="0" izz="0.083333"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.5" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="1.0"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.5" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="1.0"/></geometry>
    </collision>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0 0 0.5" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.083333" ixy="0" ixz="0" iyy="1.0e-6" iyz="0" izz="0.083333"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.5" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="1.0"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.5" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="1.0"/></geometry>
    </collision>
  </link>
  <link name="tip"/>
  <joint name="shoulder" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.3089969" upper="1.3089969" effort="50.0" velocity="10.0"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 1.0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.3089969" upper="1.3089969" effort="50.0" velocity="10.0"/>
  </joint>
  <joint name="tip_joint" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="0 0 1.0" rpy="0 0 0"/>
  </joint>
</robot>
