# arm_yup: cable file of the generic test model arm_yup.urdf. What it tests: y-up world,
# gravity (0, -9.81, 0); n = 3, m = 4: the 3 x 4 closed-form tension path on a non-leg;
# anchor relative_to a non-first joint. Anchors placed by reasoning (opposing pulls about
# every joint) and refined by a short hill-climbing search on the excursion (joint i: home_i
# + a_i sin(2 pi t / 2.5 s + pi i / n)). Excursion, 100 samples: worst tension margin 57.10
# N (t_min = 10 N, t_max = 300 N), force closure 100/100 samples, cable-limb interference at
# 0 samples, max cond(W) 18.52.
robot: arm_yup.urdf
gravity: [0.0, -9.81, 0.0]
joints: [shoulder, elbow, wrist]
home: [0.0, 0.5, -0.2]
cables:
- name: upper_right
  anchor: [0.72, 0.35, -0.01]
  attachment: {link: upper, point: [0.03, 0.25, 0.0]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: fore_left
  anchor: {relative_to: elbow, point: [-0.57, -0.5, 0.0]}
  attachment: {link: fore, point: [-0.025, 0.2, 0.0]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: hand_a
  anchor: [0.34, 1.37, 0.1]
  attachment: {link: hand, point: [-0.12, 0.06, 0.0]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: hand_b
  anchor: [-0.29, 1.6, -0.16]
  attachment: {link: hand, point: [0.12, 0.06, 0.0]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
