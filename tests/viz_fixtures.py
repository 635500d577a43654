"""Fabricated Results for the viewer and plot tests (no simulator involved).

:func:`fabricate_result` builds a :class:`~mbcdr_pin.sim.result.Result` with every field of
:data:`mbcdr_pin.sim.result.FIELDS` from a smooth, gait-like joint motion of the default leg:
the kinematic fields (attachment points, end effector, winch angles) are exact for the motion,
the tensions are smooth positive values inside the bounds, and one cable goes slack
(below 1 N) for a short time so that the viewer's grey is exercised.
"""

from __future__ import annotations

import numpy as np

from mbcdr_pin import CableRobot
from mbcdr_pin.config.resources import default_cables
from mbcdr_pin.sim.result import Result

#: Cable that goes slack, and when (fractions of the duration).
SLACK_CABLE = 1
SLACK_WINDOW = (0.30, 0.40)


def default_robot() -> CableRobot:
    return CableRobot.from_files(None, default_cables())


def gait_angles(t: np.ndarray, period: float = 1.6) -> np.ndarray:
    """A gait-like motion (K, 3) [rad]: hip, knee and ankle sinusoids within the limits."""
    w = 2.0 * np.pi / period
    hip = 0.20 + 0.38 * np.sin(w * t)
    knee = 0.55 + 0.50 * np.sin(w * t - 1.3)
    ankle = -0.08 + 0.18 * np.sin(w * t + 0.6)
    return np.column_stack([hip, knee, ankle])


def fabricate_result(robot: CableRobot | None = None, *, duration: float = 2.0,
                     dt: float = 1e-3, spike: float | None = None) -> Result:
    """A Result over ``duration`` [s] sampled every ``dt`` [s].

    Args:
        robot: the robot (default: the shipped leg and cables).
        duration: length of the run [s].
        dt: sample period [s] (1 kHz like the controller).
        spike: if given, one sample of cable 0's tension jumps to this value [N]
            (to check that downsampling keeps extremes).
    """
    robot = default_robot() if robot is None else robot
    m, n = robot.n_cables, robot.n_dof
    t = np.arange(0.0, duration + 0.5 * dt, dt)
    K = t.size
    theta_d = gait_angles(t)
    # The actual motion lags a little and carries a small error.
    theta = gait_angles(t - 0.015) + 0.01 * np.sin(7.0 * t)[:, None] * np.array([1.0, -0.6, 0.4])
    dtheta = np.gradient(theta, dt, axis=0)

    attach = np.empty((K, m, 3))
    rho = np.empty((K, m))
    rho_d = np.empty((K, m))
    foot = np.empty((K, 3))
    foot_d = np.empty((K, 3))
    for k in range(K):
        st = robot.update(theta[k])
        attach[k] = st.B
        rho[k] = st.rho
        foot[k] = robot.frame_position("ankle", theta[k])
        rho_d[k] = robot.cable_lengths(theta_d[k])
        foot_d[k] = robot.frame_position("ankle", theta_d[k])
    q = robot.winch.angles(rho)
    q_d = robot.winch.angles(rho_d)
    dq = np.gradient(q, dt, axis=0)
    dq_d = np.gradient(q_d, dt, axis=0)
    e = q - q_d
    s = (dq - dq_d) + 20.0 * e

    t_min = float(robot.t_min.min())
    t_max = float(robot.t_max.max())
    phase = np.arange(m) * 1.3
    T_d = 60.0 + 45.0 * np.sin(2.0 * np.pi * t[:, None] / 1.6 + phase)
    T_d[:, 0] += 230.0 * np.exp(-((t - 0.75 * duration) / (0.08 * duration)) ** 2)  # nearly red
    T_d = np.clip(T_d, t_min + 2.0, t_max - 2.0)
    T = T_d + 3.0 * np.sin(11.0 * t)[:, None]
    lo, hi = (int(f * K) for f in SLACK_WINDOW)
    T[lo:hi, SLACK_CABLE] = 0.4  # slack: below 1 N
    if spike is not None:
        T[K // 2, 0] = spike
    tau = robot.winch.r * T + 0.01 * np.cos(5.0 * t)[:, None]

    arrays = {
        "t": t, "theta": theta, "dtheta": dtheta, "theta_d": theta_d,
        "q": q, "dq": dq, "q_d": q_d, "dq_d": dq_d, "q_meas": q.copy(),
        "tau": tau, "T": T, "T_d": T_d, "s": s, "e": e,
        "ee": foot, "ee_d": foot_d, "attach": attach,
        "status": np.zeros(K, dtype=np.int8),
    }
    meta = {
        "joint_names": list(robot.joint_names), "cable_names": list(robot.cable_names),
        "t_min": t_min, "t_max": t_max, "anchors": robot.anchors.tolist(),
        "urdf": str(robot.urdf_path), "cables": str(robot.config.file or default_cables()),
        "controller": "smc", "scenario": "fabricated gait", "dt_control": dt,
        "dt_plant": dt, "n_dof": n, "end_effector": "ankle",
    }
    return Result(arrays=arrays, meta=meta)
