# arm5_locked3: cable file of the generic test model arm5_locked3.urdf. What it tests: 3
# locked joints between and after the 2 driven ones, non-zero locked angles (non-planar
# through j2); n = 2, m = 3 (closed form, not 3 x 4). Anchors placed by reasoning (opposing
# pulls about every joint) and refined by a short hill-climbing search on the excursion
# (joint i: home_i + a_i sin(2 pi t / 2.5 s + pi i / n)). Excursion, 100 samples: worst
# tension margin 78.84 N (t_min = 10 N, t_max = 300 N), force closure 100/100 samples,
# cable-limb interference at 0 samples, max cond(W) 6.41.
robot: arm5_locked3.urdf
gravity: [0.0, 0.0, -9.81]
joints: [j1, j3]
home: [0.1, -0.3]
locked:
  j2: 0.3
  j4: -0.4
  j5: 0.25
cables:
- name: l1_front
  anchor: [0.69, -0.02, -0.38]
  attachment: {link: l1, point: [0.03, 0.0, -0.2]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: l3_back
  anchor: [-1.11, 0.69, -0.27]
  attachment: {link: l3, point: [-0.025, 0.0, -0.15]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: l5_front
  anchor: [0.68, -1.6, -0.89]
  attachment: {link: l5, point: [0.08, 0.0, -0.04]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
