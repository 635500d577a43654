# pendulum_3c: cable file of the generic test model pendulum_3c.urdf. What it tests: n = 1,
# m = 3 (LP margin, m - n = 2); non-zero home; a fixed-joint bob merged into the rod;
# 'along' on a terminal link (distal = the bob frame). Anchors placed by reasoning (opposing
# pulls about every joint) and refined by a short hill-climbing search on the excursion
# (joint i: home_i + a_i sin(2 pi t / 2.5 s + pi i / n)). Excursion, 100 samples: worst
# tension margin 91.23 N (t_min = 10 N, t_max = 300 N), force closure 100/100 samples,
# cable-limb interference at 0 samples, max cond(W) 1.00.
robot: pendulum_3c.urdf
gravity: [0.0, 0.0, -9.81]
joints: [swing]
home: [0.2]
cables:
- name: front_low
  anchor: [0.7, 0.0, -0.45]
  attachment: {link: rod, point: [0.03, 0.0, -0.45]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: back_low
  anchor: [-0.7, 0.0, -0.45]
  attachment: {link: rod, point: [-0.03, 0.0, -0.45]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: back_high
  anchor: [-0.5, 0.1, 0.1]
  attachment: {link: rod, along: 0.5, offset: [-0.03, 0.0, 0.0]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
