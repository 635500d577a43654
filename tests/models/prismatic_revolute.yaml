# prismatic_revolute: cable file of the generic test model prismatic_revolute.urdf. What it
# tests: a prismatic joint (J_c column of a slider, constant gravity force on it) carrying a
# revolute one; box capsules. Anchors placed by reasoning (opposing pulls about every joint)
# and refined by a short hill-climbing search on the excursion (joint i: home_i + a_i sin(2
# pi t / 2.5 s + pi i / n)). Excursion, 100 samples: worst tension margin 65.90 N (t_min =
# 10 N, t_max = 300 N), force closure 100/100 samples, cable-limb interference at 0 samples,
# max cond(W) 3.32.
robot: prismatic_revolute.urdf
gravity: [0.0, 0.0, -9.81]
joints: [slide, swing]
home: [0.0, 0.0]
cables:
- name: car_up_front
  anchor: [0.4, 0.0, 0.8]
  attachment: {link: carriage, point: [0.06, 0.0, 0.04]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: car_up_back
  anchor: [-0.4, 0.0, 0.8]
  attachment: {link: carriage, point: [-0.06, 0.0, 0.04]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: rod_front
  anchor: [0.6, 0.0, -0.7]
  attachment: {link: rod, point: [0.025, 0.0, -0.4]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: rod_back
  anchor: [-0.6, 0.0, -0.7]
  attachment: {link: rod, point: [-0.025, 0.0, -0.4]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
