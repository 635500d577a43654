# The left leg of example-robot-data's full-body human (human_description/robots/human.urdf),
# reduced to its sagittal hip, knee and ankle joints. Every other joint is locked at 0
# (pinocchio.buildReducedModel). This model has y up and x forward, and its sagittal
# joints turn about z: hip and ankle about +z, the knee about -z, so that flexion and
# dorsiflexion are positive, as in the default leg. Gravity is therefore along -y.
# Anchors are relative to the left hip joint centre; the layout was found by mbcdr design in
# the leg's default frame (the first release's layout had shank_back and heel, and
# shank_front and toe, running through each other).
# search: SciPy differential evolution, seed 0, 90400 evaluations, 903 generations, 377 s,
# 10 parameters; constraints: no cable-limb interference, cables 20 mm apart, anchors 100 mm
# from the limbs and 50 mm above the floor, cond(W) <= 100.
# mbcdr check: worst-case margin 46.18 N over 250 samples of the gait cycle (every 0.01 s),
# no interference, no cables touching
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
    point: [0.523415, -0.558285, 0.0]
  attachment:
    link: left_lowerleg
    along: 0.656386
    offset: [0.066656, 0.0, 0.0]
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001,
    torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: shank_back
  anchor:
    relative_to: left_hip_Z
    point: [-0.293041, -0.523934, 0.0]
  attachment:
    link: left_lowerleg
    along: 0.200016
    offset: [-0.066656, 0.0, 0.0]
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001,
    torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: toe
  anchor:
    relative_to: left_hip_Z
    point: [0.608122, -0.544513, 0.0]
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
    point: [-0.317762, -0.537942, 0.0]
  attachment:
    link: left_foot
    point: [-0.06, -0.05, 0.0]
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001,
    torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
