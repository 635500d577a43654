# Default cable layout for urdf/lower_limb.urdf, found by demos/design_layout.py
# (the largest worst-case tension margin over the default gait cycle).
# Anchors are relative to the hip joint centre (world axes: x forward, z up),
# attachments are fractions along the thigh and shank (front or back surface)
# and the heel and toe frames of the foot, so the layout scales with the patient.
# search: seed 0, 1500 candidates x pattern, 18732 evaluations, 84 s; patients: default 1.75:75:male;
# worst-case margin 48.75 N, mean margin 65.11 N over 100 samples of the gait cycle; interference: 0
robot: urdf/lower_limb.urdf
gravity: [0.0, 0.0, -9.81]
joints: [hip, knee, ankle]
cables:
- name: shank_back
  anchor:
    relative_to: hip
    point: [-0.6837, 0.0, -0.9289]
  attachment:
    link: shank
    along: 0.2
    offset: [-0.0566, 0.0, 0.0]
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001,
    torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: shank_front
  anchor:
    relative_to: hip
    point: [1.2, 0.0, -0.0902]
  attachment:
    link: shank
    along: 0.6371
    offset: [0.0566, 0.0, 0.0]
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001,
    torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: toe
  anchor:
    relative_to: hip
    point: [0.6021, 0.0, -0.5343]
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
    point: [-0.318, 0.0, -0.3142]
  attachment:
    link: heel
    point: [0.0, 0.0, 0.0]
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001,
    torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
