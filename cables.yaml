# Default cable layout for urdf/lower_limb.urdf, found by demos/design_layout.py
# (the largest worst-case tension margin over the default gait cycle).
# Anchors are relative to the hip joint centre (world axes: x forward, z up),
# attachments are fractions along the thigh and shank (front or back surface)
# and the heel and toe frames of the foot, so the layout scales with the patient.
# search: seed 0, 1500 candidates x pattern, anchors at least -0.78 m from the hip height, 18411 evaluations, 90 s; patients: default 1.75:75:male;
# worst-case margin 48.82 N, mean margin 65.71 N over 100 samples of the gait cycle, worst patient; interference: 0
robot: urdf/lower_limb.urdf
gravity: [0.0, 0.0, -9.81]
joints: [hip, knee, ankle]
# the leg presets: the normative gait, the floor, the foot's path, the hip/knee/ankle roles
task: {type: gait, period: 2.5}
floor: auto
end_effector: {frame: ankle}
roles: {hip: hip, knee: knee, ankle: ankle}
# the leg's passive elastic moments (docs/passive_joints.md) are off for this 4-cable
# layout: with them the normative gait is not tensionable (terminal stance, worst margin
# -41 N); the end stops stay on
joints_passive: {leg: false}
cables:
- name: thigh_back
  anchor:
    relative_to: hip
    point: [-1.2, -0.0, 0.1496]
  attachment:
    link: thigh
    along: 0.8484
    offset: [-0.0971, 0.0, 0.0]
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001,
    torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: shank_front
  anchor:
    relative_to: hip
    point: [1.1961, 0.0, -0.7134]
  attachment:
    link: shank
    along: 0.6506
    offset: [0.0566, 0.0, 0.0]
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001,
    torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: toe
  anchor:
    relative_to: hip
    point: [0.5431, 0.0, -0.5089]
  attachment:
    link: toe
    point: [0.0, 0.0, 0.0]
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001,
    torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: heel
  anchor:
    relative_to: hip
    point: [-0.3015, 0.0, -0.4624]
  attachment:
    link: heel
    point: [0.0, 0.0, 0.0]
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001,
    torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
