"""The motion: tasks to joint trajectories to the reference in cable and winch space.

* :mod:`~mbcdr_pin.plan.joint_trajectory`: the C² joint spline every task becomes;
* :mod:`~mbcdr_pin.plan.excursion`: the default motion of any model;
* :mod:`~mbcdr_pin.plan.task_path`, :mod:`~mbcdr_pin.plan.ik`: task-space paths and IK;
* :mod:`~mbcdr_pin.plan.trajectory_io`: joint and task CSV files;
* recorded motions: :mod:`~mbcdr_pin.plan.motion_files` (OpenSim, CSV with units),
  :mod:`~mbcdr_pin.plan.c3d_file` (C3D, optional), :mod:`~mbcdr_pin.plan.motion_map`
  (columns to joints), :mod:`~mbcdr_pin.plan.motion_prep` (cycle, closure, filter, range,
  speed); the leg's: :mod:`~mbcdr_pin.plan.gait_models`,
  :mod:`~mbcdr_pin.plan.gait_models_data`, :mod:`~mbcdr_pin.plan.gait_events`;
* :mod:`~mbcdr_pin.plan.task`: the cable file's ``task:`` resolved;
* :mod:`~mbcdr_pin.plan.reference`: eqs. (6)-(9), (12), (16) along the trajectory;
* :mod:`~mbcdr_pin.plan.gait`, :mod:`~mbcdr_pin.plan.gait_data`: the leg's normative gait.
"""
