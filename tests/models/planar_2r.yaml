# CASPR's "Example_2R_planar_XZ", cable set "basic" (darwinlau/CASPR,
# data/model_config/models/examples/Example_2R_planar_XZ/*_cables.xml), for planar_2r.urdf.
# CASPR gives attachments relative to the link's CoM (attachment_reference="com"):
# (+-0.1, 0, 0.3) from the CoM at (0, 0, 0.5) is (+-0.1, 0, 0.8) in the link frame.
# Anchors on the ground (link 0) at x = +-0.5 (to link1) and x = +-1.5 (to link2).
# CASPR's bounds: force_min 10 N, force_max 100 N. Winches and cables as the leg's
# (cables.yaml): 5e4 N/m, 50 N s/m (a property of the cable, not of the load).
robot: planar_2r.urdf
gravity: [0.0, 0.0, -9.81]
joints: [shoulder, elbow]
home: [0.0, 0.0]
cables:
- name: c1_link1_right
  anchor: [0.5, 0.0, 0.0]
  attachment: {link: link1, point: [0.1, 0.0, 0.8]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001,
    torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 100.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: c2_link2_right
  anchor: [1.5, 0.0, 0.0]
  attachment: {link: link2, point: [0.1, 0.0, 0.8]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001,
    torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 100.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: c3_link1_left
  anchor: [-0.5, 0.0, 0.0]
  attachment: {link: link1, point: [-0.1, 0.0, 0.8]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001,
    torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 100.0}
  cable: {stiffness: 50000.0, damping: 50.0}
- name: c4_link2_left
  anchor: [-1.5, 0.0, 0.0]
  attachment: {link: link2, point: [-0.1, 0.0, 0.8]}
  winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 0.0005, coulomb: 0.02, viscous: 0.001,
    torque_max: 10.0}
  bounds: {t_min: 10.0, t_max: 100.0}
  cable: {stiffness: 50000.0, damping: 50.0}
