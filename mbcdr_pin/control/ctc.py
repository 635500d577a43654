r"""Computed-torque control (CTC) in joint space through the tension QP, with a winch
loop that realises the tensions: the standard baseline of cable-robot toolkits (CASPR's
``ComputedTorqueController``), here on elastic cables and winches.

Each tick, from the sensors only:

1. the estimate :math:`\hat\theta, \hat{\dot\theta}` (:class:`~mbcdr_pin.estimation.
   ForwardKinematicsEstimator`, encoders and load cells);
2. the joint torques of the computed-torque law (eq. 12 with a PD on the task's
   reference),

   .. math::
       U^\star = M(\hat\theta)\big(\ddot\theta_d + K_p(\theta_d - \hat\theta)
       + K_d(\dot\theta_d - \hat{\dot\theta})\big) + N(\hat\theta, \hat{\dot\theta}),

   one RNEA call at the estimate, :math:`K_p = \omega^2`, :math:`K_d = 2\zeta\omega`;
3. the tensions :math:`W(\hat\theta) T^\star = U^\star` in the box (eq. 20 corrected,
   ``W = J_c^T`` at the estimate);
4. the winch angles that hold them with the limb on its reference,
   :math:`q^\star = R^{-1}(\rho(\theta_d) - \rho_0) - T^\star/(k r)` (eq. 7 with the
   stretch compensation of :mod:`mbcdr_pin.control.base`), and a PD winch loop with the
   load cells' tension fed forward:

   .. math::
       \tau = I_m\ddot q_d - k_p(q - q^\star) - k_d(\hat{\dot q} - \hat{\dot q}_d)
       + f(\hat{\dot q}) - R\,T_{meas}

   (eqs. 10, 11; :math:`k_p, k_d` the PD controller's, :func:`~mbcdr_pin.control.gains.
   model_gains`).

The winch angles come from the reference's cable lengths, not the estimate's: with
:math:`\rho(\hat\theta)` the winch loop would close on the tension alone
(:math:`q^\star - q = (T_{meas} - T^\star)/(k r)`), and a pure tension loop gives up the
cables' passive stiffness, which holds a light distal link (on the leg the ankle drifts
by 0.03 rad and the nominal error grows a thousandfold). It tracks the task's
reference from the first tick (no re-entry): that is the baseline's behaviour.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..estimation.forward_kinematics import ForwardKinematicsEstimator
from ..estimation.rate_filter import filtered_rates, settle_ticks
from ..exceptions import ConfigError
from ..model.robot import CableRobot
from ..model.winch import COULOMB_VELOCITY
from ..tension import TensionSolver
from .base import Controller
from .gains import PDGains, ScalarSettings, SMCGains

__all__ = ["CTCGains", "ComputedTorqueController", "default_ctc_gains"]


@dataclass(frozen=True)
class CTCGains(ScalarSettings):
    r"""Joint-space gains of the computed-torque law.

    Attributes:
        omega: :math:`\omega` [rad/s] of :math:`K_p = \omega^2`, :math:`K_d = 2\zeta\omega`.
        zeta: damping ratio.
    """

    omega: float
    zeta: float = 1.0

    KEYS = {"ctc_omega": "omega", "ctc_zeta": "zeta"}

    def check(self) -> None:
        for yk, a in self.KEYS.items():
            v = getattr(self, a)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise ConfigError("must be finite and > 0", key=f"controller.{yk}", value=v)



def default_ctc_gains(smc: SMCGains) -> CTCGains:
    r"""The default CTC gains: the joint loop at the SMC surface's rate
    (:math:`\omega = \min\lambda`; :func:`~mbcdr_pin.control.smc_reentry.
    default_joint_gains` may bound its own loop below that), critically damped."""
    return CTCGains(omega=float(np.min(smc.lam)), zeta=1.0)


class ComputedTorqueController(Controller):
    """Computed torque in joint space through the tension QP (module docs).

    Args:
        robot: the controller's (nominal) model.
        reference: the reference sampled at the ticks.
        gains: :class:`CTCGains`.
        winch: the winch loop's PD gains (:class:`~mbcdr_pin.control.gains.PDGains`).
        stretch_compensation, tension_solver, coulomb_velocity: as :class:`Controller`.
    """

    name = "ctc"
    uses_load_cells = True

    def __init__(self, robot: CableRobot, reference: Any, gains: CTCGains, winch: PDGains, *,
                 stretch_compensation: bool = True,
                 tension_solver: TensionSolver | None = None,
                 coulomb_velocity: float = COULOMB_VELOCITY) -> None:
        super().__init__(robot, reference, stretch_compensation=stretch_compensation,
                         tension_solver=tension_solver, coulomb_velocity=coulomb_velocity)
        gains.check()
        winch.check(self.m)
        self.gains = gains
        self.winch_gains = winch
        n = self.n
        self._theta_d = np.asarray(reference.theta, float)
        self._ddtheta_d = np.ascontiguousarray(reference.ddtheta, dtype=float)
        self._X_d = np.ascontiguousarray(np.hstack([reference.theta, reference.dtheta]))
        self._P = np.ascontiguousarray(np.linalg.pinv(self._W.transpose(0, 2, 1)))
        w, z = float(gains.omega), float(gains.zeta)
        self._kp, self._kd = w * w, 2.0 * z * w
        self._own = robot.clone()
        self._passive_known = robot.passive.known_to_controller
        self.estimator = ForwardKinematicsEstimator(robot, self.dt, None)
        self._ex = np.zeros(2 * n)
        self._acc = np.zeros(n)
        self._kpw = np.asarray(winch.kp, float)
        self._kdw = np.asarray(winch.kd, float)
        self._f = np.zeros(self.m)

    _TABLES = (*Controller._TABLES, "_ddtheta_d", "_X_d", "_P")

    def match_rate_filter(self, dt: float, cutoff_hz: float | None) -> None:
        super().match_rate_filter(dt, cutoff_hz)
        self.estimator = ForwardKinematicsEstimator(self.robot, dt, cutoff_hz)
        n, P = self.n, self.period
        dtheta = np.asarray(self.reference.dtheta, float)
        self._X_d[:P, n:] = self._filtered_table(self._theta_d, dtheta[0],
                                                 self.estimator.alpha)

    def _settle_ticks(self) -> int:
        return max(super()._settle_ticks(), settle_ticks(self.estimator.alpha))

    def _window_rates(self, win: dict[str, np.ndarray], ticks: np.ndarray,
                      rates0: dict[str, np.ndarray]) -> None:
        super()._window_rates(win, ticks, rates0)
        n, X = self.n, win["_X_d"]
        rate0 = np.asarray(self.reference.dtheta, float)[ticks[0] % self.period]
        X[:, n:] = filtered_rates(X[:, :n], rate0, self.estimator.alpha, self.dt,
                                  np.empty((X.shape[0], n)))

    def start(self, q_meas: np.ndarray, dq_est: np.ndarray, T_meas: np.ndarray) -> None:
        self.estimator.initialise(q_meas, dq_est, T_meas, self._theta_d[0])

    def tick(self, k: int, t: float, q_meas: np.ndarray, dq_est: np.ndarray,
             T_meas: np.ndarray | None = None) -> np.ndarray:
        """Estimate, computed torque, tension QP, winch PD (module docs)."""
        if T_meas is None:
            raise ConfigError("this controller needs the load cells' readings",
                              key="controller", value=self.name)
        n = self.n
        k = self.row(k)
        x = self.estimator.update(q_meas, dq_est, T_meas, self._P[k])
        ex = np.subtract(self._X_d[k], x, out=self._ex)
        acc = self._acc
        np.multiply(ex[:n], self._kp, out=acc)
        acc += self._kd * ex[n:]
        acc += self._ddtheta_d[k]
        own = self._own
        th, dth = x[:n], x[n:]
        U = pin.rnea(own.model, own.data, th, dth, acc)        # M v + N (eq. 12)
        if self._passive_known:
            U -= own.passive_torque(th, dth)                    # less tau_passive
        st = own.update(th)
        res = self.solver.solve(st.J_c.T, U)                    # eq. (20), corrected
        np.copyto(self.T_d, res.T)
        self.status = 0 if res.status == "optimal" else 1
        q_d = self.q_d
        np.multiply(self.T_d, self._inv_kr, out=q_d)
        np.subtract(self._q_ref[k], q_d, out=q_d)              # R^-1 (rho_d - rho0) - T/(k r)
        np.copyto(self.ddq_d, self._ddq_d[k])
        np.copyto(self.dq_d, self._dq_d[k])
        np.copyto(self.dq_d_est, self._dq_d_est_plan[k])
        np.subtract(q_meas, q_d, out=self.e)
        tau = self.tau
        np.multiply(self.e, -self._kpw, out=tau)
        tau -= self._kdw * (dq_est - self.dq_d_est)
        tau += self.inertia * self.ddq_d
        tau += self.friction(dq_est, self._f)
        tau -= self.r * T_meas                                  # -R T_meas (load cells)
        return tau

    def describe(self) -> dict[str, Any]:
        d = super().describe()
        d.update({"gains": self.gains.as_dict(), "winch_gains": self.winch_gains.as_dict(),
                  "estimator": self.estimator.describe(), "load_cell_feedforward": True})
        return d
