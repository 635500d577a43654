# leg4_abduction: cable file of the generic test model leg4_abduction.urdf. What it tests:
# non-planar 4-DOF chain (flexion and abduction axes perpendicular), anchors relative_to a
# joint, m - n = 2. Anchors placed by reasoning (opposing pulls about every joint) and
# refined by a short hill-climbing search on the excursion (joint i: home_i + a_i sin(2 pi t
# / 2.5 s + pi i / n)). Excursion, 100 samples: worst tension margin 88.67 N (t_min = 10 N,
# t_max = 300 N), force closure 100/100 samples, cable-limb interference at 0 samples, max
# cond(W) 43.00.
robot: leg4_abduction.urdf
gravity: [0.0, 0.0, -9.81]
joints: [hip_flexion, hip_abduction, knee, ankle]
home: [0.2, 0.1, 0.5, 0.0]
cables:
- name: thigh_front
  anchor: {relative_to: hip_flexion, point: [0.17, 0.61, 0.42]}
  attachment: {link: thigh, point: [0.05, 0.0, -0.25]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: thigh_back
  anchor: {relative_to: hip_flexion, point: [-0.95, 0.49, -0.16]}
  attachment: {link: thigh, point: [-0.05, 0.0, -0.25]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: thigh_lateral
  anchor: {relative_to: hip_flexion, point: [-0.81, 1.21, 0.42]}
  attachment: {link: thigh, along: 0.5, offset: [0.0, 0.05, 0.0]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: shank_front
  anchor: [1.1, 0.12, -0.93]
  attachment: {link: shank, point: [0.04, 0.0, -0.3]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: heel
  anchor: [-0.65, -0.05, -0.46]
  attachment: {link: foot, point: [-0.05, 0.0, -0.07]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: toe
  anchor: [0.55, -0.54, -0.5]
  attachment: {link: foot, point: [0.17, 0.0, -0.04]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
