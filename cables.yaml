# Default cable layout for urdf/lower_limb.urdf, found by mbcdr design in the leg's default
# frame (the largest worst-case tension margin over the default gait cycle, no cable-limb
# interference, every two cables at least 20 mm apart surface to surface), from the first
# release's layout, whose shank_front and toe cables ran through each other: the anchors of
# thigh_back, shank_front and toe and the thigh and shank cuffs moved, the heel cable kept.
# Anchors are relative to the hip joint centre (world axes: x forward, z up),
# attachments are fractions along the thigh and shank (front or back surface)
# and the heel and toe frames of the foot, so the layout scales with the patient.
# search: SciPy differential evolution, seed 0, 26160 evaluations, 326 generations, 56 s,
# 8 parameters; cond(W) <= 100, anchors 100 mm from the limbs and 50 mm above the floor.
# mbcdr check: worst-case margin 45.99 N over 250 samples of the gait cycle (every 0.01 s),
# no interference, no cables touching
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
    point: [-0.868068, 0.0, -0.368611]
  attachment:
    link: thigh
    along: 0.84999
    offset: [-0.097099, 0.0, 0.0]
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001,
    torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: shank_front
  anchor:
    relative_to: hip
    point: [0.508668, 0.0, -0.554336]
  attachment:
    link: shank
    along: 0.631432
    offset: [0.056625, 0.0, 0.0]
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001,
    torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: toe
  anchor:
    relative_to: hip
    point: [0.575881, 0.0, -0.549129]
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
