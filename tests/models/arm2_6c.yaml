# arm2_6c: cable file of the generic test model arm2_6c.urdf. What it tests: planar 2-link,
# m - n = 4 (LP margin and LP force closure); 'along' on a non-terminal link. Anchors placed
# by reasoning (opposing pulls about every joint) and refined by a short hill-climbing
# search on the excursion (joint i: home_i + a_i sin(2 pi t / 2.5 s + pi i / n)). Excursion,
# 100 samples: worst tension margin 102.86 N (t_min = 10 N, t_max = 300 N), force closure
# 100/100 samples, cable-limb interference at 0 samples, max cond(W) 8.87.
robot: arm2_6c.urdf
gravity: [0.0, 0.0, -9.81]
joints: [shoulder, elbow]
home: [0.0, 0.3]
cables:
- name: upper_front
  anchor: [0.43, 0.03, 0.5]
  attachment: {link: upper, point: [0.035, 0.0, 0.3]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: upper_back
  anchor: [-0.74, 0.02, 0.4]
  attachment: {link: upper, along: 0.6, offset: [-0.035, 0.0, 0.0]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: upper_low
  anchor: [0.26, -0.17, -0.27]
  attachment: {link: upper, point: [0.035, 0.0, 0.1]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: fore_front
  anchor: [1.22, 0.01, -0.22]
  attachment: {link: fore, point: [0.03, 0.0, 0.25]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: fore_back
  anchor: [-1.15, -0.18, -0.33]
  attachment: {link: fore, point: [-0.03, 0.0, 0.25]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: fore_top
  anchor: [-0.03, -0.34, 1.6]
  attachment: {link: fore, point: [0.0, 0.0, 0.4]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
