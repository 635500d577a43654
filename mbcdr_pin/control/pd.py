r"""A baseline: PD on the winch angles plus the same feedforward as the SMC.

.. math::
    \tau = I_m\ddot q_d + f(\dot q) - R T_d - K_p e - K_d \dot e,
    \qquad e = q - q_d

(eq. 10 with the sign decision of :mod:`mbcdr_pin.sim.plant`; the feedforward, including
the stretch compensation, is :class:`~mbcdr_pin.control.base.Controller`'s). It shows
what the sliding-mode terms add on the same scenarios.

Default gains (:func:`~mbcdr_pin.control.gains.model_gains`): the winch alone,
:math:`I_m\ddot e = -K_p e - K_d\dot e`, critically damped at :math:`\omega`:
:math:`K_p = I_m\omega^2`, :math:`K_d = 2 I_m\omega`, a textbook servo design with
:math:`\omega` from the winch and its cable. For comparison, the SMC's linear part
inside its boundary layer is :math:`K_p = I_m\lambda(K/\varphi+\beta)`,
:math:`K_d = I_m(\lambda + K/\varphi + \beta)`; unlike the PD, its switching term bounds
the reaching torque (the README compares the two on the scenarios).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..model.robot import CableRobot
from ..model.winch import COULOMB_VELOCITY
from ..tension import TensionSolver
from .base import Controller
from .gains import PDGains, default_pd_gains

__all__ = ["PDController"]


class PDController(Controller):
    """PD on the winch angles plus the SMC's feedforward (module docs).

    Args:
        robot, reference, stretch_compensation, tension_solver, coulomb_velocity: as for
            :class:`~mbcdr_pin.control.base.Controller`.
        gains: :class:`PDGains` (default :func:`default_pd_gains` of the robot's winches).
    """

    name = "pd"

    def __init__(self, robot: CableRobot, reference: Any, gains: PDGains | None = None, *,
                 stretch_compensation: bool = True,
                 tension_solver: TensionSolver | None = None,
                 coulomb_velocity: float = COULOMB_VELOCITY) -> None:
        super().__init__(robot, reference, stretch_compensation=stretch_compensation,
                         tension_solver=tension_solver, coulomb_velocity=coulomb_velocity)
        m = self.m
        gains = gains if gains is not None else default_pd_gains(self.inertia)
        gains.check(m)
        self.gains = gains
        # tau = A @ [ddq_d, e, de, f, T_d]
        A = np.zeros((m, 5 * m))
        A[:, :m] = np.diag(self.inertia)
        A[:, m:2 * m] = -np.diag(gains.kp)
        A[:, 2 * m:3 * m] = -np.diag(gains.kd)
        A[:, 3 * m:4 * m] = np.eye(m)
        A[:, 4 * m:] = -np.diag(self.r)
        self._A = A
        self._v = np.zeros(5 * m)
        v = self._v
        self.ddq_d, self.e, self._de = v[:m], v[m:2 * m], v[2 * m:3 * m]
        self._f, self.T_d = v[3 * m:4 * m], v[4 * m:]

    def tick(self, k: int, t: float, q_meas: np.ndarray, dq_est: np.ndarray,
             T_meas: np.ndarray | None = None) -> np.ndarray:
        """tau = I_m ddq_d + f(dq) - R T_d - kp e - kd de."""
        self._feedforward(k)
        np.subtract(q_meas, self.q_d, out=self.e)
        np.subtract(dq_est, self.dq_d_est, out=self._de)
        self.friction(dq_est, self._f)
        return np.matmul(self._A, self._v, out=self.tau)

    def describe(self) -> dict[str, Any]:
        d = super().describe()
        d["gains"] = self.gains.as_dict()
        return d
