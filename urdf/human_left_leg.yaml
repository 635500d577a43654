# The left leg of example-robot-data's full-body human (human_description/robots/human.urdf),
# reduced to its sagittal hip, knee and ankle joints. Every other joint is locked at 0
# (pinocchio.buildReducedModel). This model has y up and x forward, and its sagittal
# joints turn about z: hip and ankle about +z, the knee about -z, so that flexion and
# dorsiflexion are positive, as in the default leg. Gravity is therefore along -y.
# Anchors are relative to the left hip joint centre; the layout was found by the first
# release's layout search (random sampling and Nelder-Mead; mbcdr design replaces it).
# search: seed 0, 1000 candidates x pattern, 12344 evaluations, 249 s; patients: default 1.75:75:male;
# worst-case margin 46.73 N, mean margin 66.03 N over 100 samples of the gait cycle, worst patient; interference: 0
robot: example-robot-data:human_description/robots/human.urdf
gravity: [0.0, -9.81, 0.0]
joints: [left_hip_Z, left_knee_Z, left_ankle_Z]
# the leg presets: the normative gait, the floor, the foot's path, the hip/knee/ankle roles
task: {type: gait, period: 2.5}
floor: auto
end_effector: {frame: left_ankle_Z}
roles: {hip: left_hip_Z, knee: left_knee_Z, ankle: left_ankle_Z}
# the leg's passive elastic moments (docs/passive_joints.md) are off for this 4-cable
# layout: with them the normative gait is not tensionable (terminal stance, worst margin
# -77 N); the end stops stay on
joints_passive: {leg: false}
cables:
- name: shank_front
  anchor:
    relative_to: left_hip_Z
    point: [1.1968, -0.3471, 0.0]
  attachment:
    link: left_lowerleg
    along: 0.6626
    offset: [0.0667, 0.0, 0.0]
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001,
    torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: shank_back
  anchor:
    relative_to: left_hip_Z
    point: [-0.3609, -0.5961, 0.0]
  attachment:
    link: left_lowerleg
    along: 0.2
    offset: [-0.0667, 0.0, 0.0]
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001,
    torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: toe
  anchor:
    relative_to: left_hip_Z
    point: [0.6646, -0.4714, 0.0]
  attachment:
    link: left_foot
    point: [0.2, -0.05, 0.0]
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001,
    torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: heel
  anchor:
    relative_to: left_hip_Z
    point: [-0.3287, -0.4757, 0.0]
  attachment:
    link: left_foot
    point: [-0.06, -0.05, 0.0]
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001,
    torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
