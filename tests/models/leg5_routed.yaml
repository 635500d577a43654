# leg5_routed: the shipped leg (cables.yaml) and a fifth cable routed over the thigh to the
# shank (docs/routing.md): hamstring runs from a winch behind the hip over a guide on the
# back of the thigh cuff to the back of the shank cuff, so that it acts on the hip and the
# knee at once, like the biarticular cables of C-ALEX. It runs 5 cm beside the plane of
# the others, clear of thigh_back. The other four cables are the shipped ones.
robot: ../../urdf/lower_limb.urdf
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
- name: hamstring
  anchor:
    relative_to: hip
    point: [-0.75, 0.05, 0.05]
  route:
  - {link: thigh, along: 0.85, offset: [-0.12, 0.05, 0.0]}
  attachment:
    link: shank
    along: 0.25
    offset: [-0.07, 0.05, 0.0]
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001,
    torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
