# arm2_routed: the 2-link arm of arm2_6c (its URDF and its six cables) with a seventh,
# biarticular cable (docs/routing.md): from a winch behind and below the shoulder over two
# guides on the back of the upper arm (8 cm off its axis, 4 cm beside the plane of the
# other cables) to the back of the forearm, so that it acts on the shoulder and the elbow
# at once. Guides placed by a short random search on the excursion for the planned
# tensions' floor, with no interference and no contact.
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
- name: biarticular
  anchor: [-0.66, -0.04, -0.02]
  route:
  - {link: upper, point: [-0.08, -0.04, 0.1]}
  - {link: upper, along: 0.97, offset: [-0.08, -0.04, 0.0]}
  attachment: {link: fore, point: [-0.06, -0.04, 0.07]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 300.0}
  cable: {stiffness: 50000.0, damping: 50.0}
