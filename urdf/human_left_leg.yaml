# The left leg of example-robot-data's full-body human (human_description/robots/human.urdf),
# reduced to its sagittal hip, knee and ankle joints. Every other joint is locked at 0
# (pinocchio.buildReducedModel). This model has y up and x forward, and its sagittal
# joints turn about z: hip and ankle about +z, the knee about -z, so that flexion and
# dorsiflexion are positive, as in the default leg. Gravity is therefore along -y.
robot: example-robot-data:human_description/robots/human.urdf
gravity: [0.0, -9.81, 0.0]
joints: [left_hip_Z, left_knee_Z, left_ankle_Z]
cables:
  - name: thigh_front
    anchor: {relative_to: left_hip_Z, point: [0.5, 0.3, 0.0]}
    attachment: {link: left_upperleg, along: 0.6, offset: [0.06, 0.0, 0.0]}
    winch: &winch {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 5.0e-4,
                   coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
    bounds: &bounds {t_min: 10.0, t_max: 300.0}
    cable: &cable {stiffness: 5.0e4, damping: 50.0}
  - name: shank_back
    anchor: {relative_to: left_hip_Z, point: [-0.5, 0.2, 0.0]}
    attachment: {link: left_lowerleg, along: 0.45, offset: [-0.05, 0.0, 0.0]}
    winch: *winch
    bounds: *bounds
    cable: *cable
  - name: foot_front
    anchor: {relative_to: left_hip_Z, point: [0.6, -0.7, 0.0]}
    attachment: {link: left_foot, point: [0.15, -0.03, 0.0]}
    winch: *winch
    bounds: *bounds
    cable: *cable
  - name: foot_back
    anchor: {relative_to: left_hip_Z, point: [-0.4, -0.1, 0.0]}
    attachment: {link: left_foot, point: [-0.05, -0.05, 0.0]}
    winch: *winch
    bounds: *bounds
    cable: *cable
