"""The robot: a Pinocchio model of the chain plus the cable geometry and the winches.

:class:`~mbcdr_pin.model.robot.CableRobot` gives rho, J_c, J_c-dot theta-dot, M and N;
:mod:`~mbcdr_pin.model.winch` the drums (eqs. 3, 4, 7-11). The leg's patient generator
(:mod:`~mbcdr_pin.model.patient`, de Leva tables in :mod:`~mbcdr_pin.model.anthropometry`)
writes URDFs for the shipped default.
"""
