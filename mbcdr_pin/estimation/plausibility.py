r"""Do a device's first readings fit the model? The check before a session drives it.

A session (``mbcdr control``) drives whatever answers at the device's address with the
model of its cable file. Another robot with as many winches speaks the same protocol, and
its readings would only show up as faults once the winches are driven. Before the first
``RUN`` command, with the limb at rest and the drives holding, two checks ask whether the
readings can come from this model:

* **The cable lengths.** The encoders and the load cells give each cable's length,
  :math:`\rho^* = \rho_0 + r q + T/k` (eq. 7 with the stretch); the posture that best
  explains them, :math:`\hat\theta = \arg\min \|\rho(\theta) - \rho^*\|` (Gauss–Newton from
  the reference's start, :meth:`~mbcdr_pin.estimation.ForwardKinematicsEstimator.
  initialise`), leaves a residual in the m − n directions no posture reaches. Its largest
  component must stay within ``length_tol``.
* **The statics.** At rest the cables, the passive joints and gravity balance:
  :math:`J_c(\hat\theta)^T T + \tau_{passive}(\hat\theta, 0) = g(\hat\theta)` (eq. 9 at
  :math:`\dot\theta = \ddot\theta = 0`). Its residual, joint by joint, must stay within
  ``statics_share`` of the largest gravity torque of the joints of its kind (revolute
  or prismatic; plus ``statics_floor``). With m = n
  the lengths always fit; the statics still test the load cells against the model.

Neither is the supervisor's monitor (it trips on a running session); this check refuses
to start one. Its defaults are loose on purpose: a real device's calibration is not the
emulator's, and only a reading that no posture of the model explains is refused.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np

from ..model.robot import CableRobot
from .forward_kinematics import TAUT_TENSION, ForwardKinematicsEstimator

__all__ = ["LENGTH_TOL", "STATICS_FLOOR", "STATICS_SHARE", "ReadingsFit", "fit_readings"]

#: The largest length mismatch of the best-fit posture [m]: ten times the supervisor's
#: residual limit at rest (0.3 mm with ideal sensors), room for a real device's calibration.
LENGTH_TOL: Final = 3e-3
#: The statics residual may reach this share of the largest gravity torque ...
STATICS_SHARE: Final = 0.5
#: ... plus this [N m] (or [N] on a prismatic joint): friction and a load cell's offset.
STATICS_FLOOR: Final = 1.0


@dataclass(frozen=True)
class ReadingsFit:
    """The best-fit posture of a set of readings, and what it leaves unexplained.

    Attributes:
        theta: the best-fit posture (n,).
        length_error: :math:`\\rho(\\hat\\theta) - \\rho^*` per cable (m,) [m]; 0 for a
            cable that reads slack (under the taut tension), which is not fitted.
        statics_error: :math:`J_c^T T + \\tau_{passive} - g` at rest (n,) [N m or N].
        gravity: :math:`g(\\hat\\theta)` (n,).
        taut: how many cables read taut.
    """

    theta: np.ndarray
    length_error: np.ndarray
    statics_error: np.ndarray
    gravity: np.ndarray
    taut: int

    def problems(self, cable_names: list[str], joint_names: list[str], *,
                 joint_units: list[str] | None = None, length_tol: float = LENGTH_TOL,
                 statics_share: float = STATICS_SHARE,
                 statics_floor: float = STATICS_FLOOR) -> list[str]:
        """What the model cannot explain, one phrase each (empty: the readings fit).
        ``joint_units``: each joint's ``rad`` or ``m`` (a prismatic joint's balance is a
        force [N]); without them every joint reads as revolute [N m]."""
        out = []
        n = len(joint_names)
        if self.taut < n:
            out.append(f"only {self.taut} of {len(cable_names)} cables read taut "
                       f"(>= {TAUT_TENSION:g} N), fewer than the {n} joints")
            return out
        j = int(np.argmax(np.abs(self.length_error)))
        if abs(self.length_error[j]) > length_tol:
            out.append(f"no posture explains the cable lengths: {cable_names[j]} is "
                       f"{self.length_error[j] * 1e3:+.1f} mm off at the best fit "
                       f"(limit {length_tol * 1e3:g} mm)")
        # the tolerance per kind of joint: a force [N] and a torque [N m] do not compare
        units = list(joint_units) if joint_units is not None else ["rad"] * n
        kinds = np.array([u == "m" for u in units])
        g = np.abs(self.gravity)
        tol = np.array([statics_share * float(np.max(g[kinds == kinds[i]])) + statics_floor
                        for i in range(n)])
        excess = np.abs(self.statics_error) / tol
        i = int(np.argmax(excess))
        if excess[i] > 1.0:
            unit = "N" if kinds[i] else "N m"
            out.append(f"the tensions do not hold the limb at rest: {joint_names[i]} is "
                       f"out of balance by {self.statics_error[i]:+.2f} {unit} "
                       f"(limit {tol[i]:.2f})")
        return out


def fit_readings(robot: CableRobot, q_meas: np.ndarray, T_meas: np.ndarray,
                 theta_guess: np.ndarray) -> ReadingsFit:
    """The best-fit posture of encoder angles ``q_meas`` [rad] and tensions ``T_meas`` [N]
    of a limb at rest, from ``theta_guess`` (module docs)."""
    q = np.asarray(q_meas, float)
    T = np.asarray(T_meas, float)
    est = ForwardKinematicsEstimator(robot, 1e-3)
    th = est.initialise(q, np.zeros_like(q), T, np.asarray(theta_guess, float),
                        max_iter=100).copy()
    taut = T >= TAUT_TENSION
    w = robot.winch
    target = np.asarray(w.rho0, float) + np.asarray(w.r, float) * q \
        + T / np.asarray(robot.stiffness, float)
    length_error = np.where(taut, robot.cable_lengths(th) - target, 0.0)
    g = robot.gravity_torque(th)
    statics = robot.cable_jacobian(th).T @ T + robot.passive.torque(th, np.zeros_like(th)) - g
    return ReadingsFit(theta=th, length_error=length_error, statics_error=statics,
                       gravity=g, taut=int(np.count_nonzero(taut)))
