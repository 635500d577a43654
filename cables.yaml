# Default cable layout for urdf/lower_limb.urdf (placeholder, replaced by the layout search)
robot: urdf/lower_limb.urdf
gravity: [0.0, 0.0, -9.81]
joints: [hip, knee, ankle]
cables:
  - name: thigh_front
    anchor: {relative_to: hip, point: [0.5, 0.0, 0.3]}
    attachment: {link: thigh, point: [0.06, 0.0, -0.25]}
    winch: &winch {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 5.0e-4,
                   coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
    bounds: &bounds {t_min: 10.0, t_max: 300.0}
    cable: &cable {stiffness: 5.0e4, damping: 50.0}
  - name: shank_back
    anchor: {relative_to: hip, point: [-0.5, 0.0, 0.2]}
    attachment: {link: shank, point: [-0.05, 0.0, -0.2]}
    winch: *winch
    bounds: *bounds
    cable: *cable
  - name: foot_front
    anchor: {relative_to: hip, point: [0.6, 0.0, -0.7]}
    attachment: {link: foot, point: [0.15, 0.0, -0.03]}
    winch: *winch
    bounds: *bounds
    cable: *cable
  - name: foot_back
    anchor: {relative_to: hip, point: [-0.4, 0.0, -0.1]}
    attachment: {link: foot, point: [-0.05, 0.0, -0.05]}
    winch: *winch
    bounds: *bounds
    cable: *cable
