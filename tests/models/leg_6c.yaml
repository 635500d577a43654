# The shipped leg with a second toe and a second heel cable (m - n = 3): each foot cable
# has a twin, so that losing one keeps force closure (issue 12's safe hold).
robot: ../../urdf/lower_limb.urdf
gravity:
- 0.0
- 0.0
- -9.81
joints:
- hip
- knee
- ankle
task:
  type: gait
  period: 2.5
floor: auto
end_effector:
  frame: ankle
roles:
  hip: hip
  knee: knee
  ankle: ankle
cables:
- name: thigh_back
  anchor:
    relative_to: hip
    point:
    - -0.868068
    - 0.0
    - -0.368611
  attachment:
    link: thigh
    along: 0.84999
    offset:
    - -0.097099
    - 0.0
    - 0.0
  winch:
    drum_radius: 0.025
    pitch: 0.0025
    ratio: 1.0
    inertia: 0.0005
    coulomb: 0.02
    viscous: 0.001
    torque_max: 10.0
  bounds:
    t_min: 10.0
    t_max: 300.0
  cable:
    stiffness: 50000.0
    damping: 50.0
- name: shank_front
  anchor:
    relative_to: hip
    point:
    - 0.508668
    - 0.0
    - -0.554336
  attachment:
    link: shank
    along: 0.631432
    offset:
    - 0.056625
    - 0.0
    - 0.0
  winch:
    drum_radius: 0.025
    pitch: 0.0025
    ratio: 1.0
    inertia: 0.0005
    coulomb: 0.02
    viscous: 0.001
    torque_max: 10.0
  bounds:
    t_min: 10.0
    t_max: 300.0
  cable:
    stiffness: 50000.0
    damping: 50.0
- name: toe
  anchor:
    relative_to: hip
    point:
    - 0.575881
    - 0.0
    - -0.549129
  attachment:
    link: toe
    point:
    - 0.0
    - 0.0
    - 0.0
  winch:
    drum_radius: 0.025
    pitch: 0.0025
    ratio: 1.0
    inertia: 0.0005
    coulomb: 0.02
    viscous: 0.001
    torque_max: 10.0
  bounds:
    t_min: 10.0
    t_max: 300.0
  cable:
    stiffness: 50000.0
    damping: 50.0
- name: heel
  anchor:
    relative_to: hip
    point:
    - -0.3015
    - 0.0
    - -0.4624
  attachment:
    link: heel
    point:
    - 0.0
    - 0.0
    - 0.0
  winch:
    drum_radius: 0.025
    pitch: 0.0025
    ratio: 1.0
    inertia: 0.0005
    coulomb: 0.02
    viscous: 0.001
    torque_max: 10.0
  bounds:
    t_min: 10.0
    t_max: 300.0
  cable:
    stiffness: 50000.0
    damping: 50.0
- name: toe_2
  anchor:
    relative_to: hip
    point:
    - 0.9
    - 0.0
    - -0.5
  attachment:
    link: toe
    point:
    - 0.0
    - 0.0
    - 0.0
  winch:
    drum_radius: 0.025
    pitch: 0.0025
    ratio: 1.0
    inertia: 0.0005
    coulomb: 0.02
    viscous: 0.001
    torque_max: 10.0
  bounds:
    t_min: 10.0
    t_max: 300.0
  cable:
    stiffness: 50000.0
    damping: 50.0
- name: heel_2
  anchor:
    relative_to: hip
    point:
    - -0.45
    - 0.0
    - -0.6
  attachment:
    link: heel
    point:
    - 0.0
    - 0.0
    - 0.0
  winch:
    drum_radius: 0.025
    pitch: 0.0025
    ratio: 1.0
    inertia: 0.0005
    coulomb: 0.02
    viscous: 0.001
    torque_max: 10.0
  bounds:
    t_min: 10.0
    t_max: 300.0
  cable:
    stiffness: 50000.0
    damping: 50.0
