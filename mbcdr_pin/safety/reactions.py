r"""The supervisor's reactions: a controlled stop and hold, or a controlled descent.

Both take over the winches from the controller and use only the cables that can still
pull (a broken cable, a lost motor, or a channel the supervisor no longer trusts is left
out), the estimate θ̂, θ̂̇ and the load cells. Neither ever commands a tension above
t_max: the tensions come from the tension QP or the bounded least squares in the box.

* **Stop and hold** (the remaining cables still give force closure): a quintic from the
  state at the trip to rest at :math:`\theta_h = \theta_0 + \dot\theta_0 D/2` (inside
  the range of motion), of duration D (``stop_duration``):
  :math:`\theta_s(t) = \theta_h + e(t)`, the error decay of
  :func:`~mbcdr_pin.plan.reentry.quintic_decay` with :math:`e(0) = \theta_0 - \theta_h`,
  :math:`\dot e(0) = \dot\theta_0`, :math:`\ddot e(0) = \ddot\theta_0`. Each tick the
  joint torques :math:`U = M\ddot\theta_s + N + M_0(\omega^2(\theta_s - \hat\theta) +
  2\omega(\dot\theta_s - \hat{\dot\theta}))` (eq. 12 with stiffness and damping),
  tensions :math:`W_s' T = U` in the box on the remaining cables (eq. 20 corrected), and
  the winch angles that hold them on the stop's path,
  :math:`q^\star = R^{-1}(\rho(\theta_s) - \rho_0) - T/(k r)`.
* **Controlled descent** (force closure lost, e.g. one cable of m = n + 1): every
  winch brakes where it was, so each remaining cable keeps its length and opposes any
  motion that would stretch it, with the stiffness and damping of the cable; the limb
  moves only where gravity leads it and the remaining cables cannot pull against (a
  cable shortened by the motion goes slack: with m = n + 1 one direction of the chain is
  then free). Tensions stay below what the limb's weight and momentum put on the
  cables, and each winch slips (pays out) above :data:`YIELD` × t_max. Tried and
  rejected: tensions of a damping law by bounded least squares realised on the
  estimated posture, and torque-mode tension loops; both
  lose the cables to slack within tens of milliseconds (the reflected winch inertia,
  0.8 kg per cable on the leg, cannot follow the freed limb at a few newtons) and then
  the estimate, and whip the cables above t_max.

The hold's winch loop is a PD on :math:`q^\star` with the load cells' tension fed
forward, :math:`\tau = I_m\ddot q^\star - k_p(q - q^\star) - k_d(\dot q - \dot q^\star) +
f(\dot q) - R\,T_{meas}` (eqs. 10, 11); a winch whose cable is out holds its drum.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Final

import numpy as np
import pinocchio as pin

from ..plan.reentry import quintic_decay
from ..tension import TensionSolver
from ..tension.margins import HOLD_MARGIN, tension_margins

if TYPE_CHECKING:
    from ..control.gains import PDGains
    from ..estimation import ForwardKinematicsEstimator
    from ..model.robot import CableRobot
    from .settings import SafetySettings

__all__ = ["HOLD_MARGIN", "YIELD", "StopController"]

#: A braking winch pays out above this fraction of its cable's t_max (a slipping clutch).
YIELD: Final = 0.9


class StopController:
    """The reactions of the supervisor (module docs).

    Args:
        robot: the controller's model.
        settings: the supervisor's settings (range of motion, stop duration).
        dt: the control period [s].
        winch: the winch loop's PD gains.
        omega: the joint loop's rate [rad/s] (the SMC surface's).
        estimator: the estimate to use (the controller's, or the supervisor's own).
        coulomb_velocity: the friction model's v_s [rad/s].
    """

    def __init__(self, robot: CableRobot, settings: SafetySettings, dt: float, winch: PDGains,
                 omega: float, estimator: ForwardKinematicsEstimator,
                 coulomb_velocity: float) -> None:
        self.robot = robot.clone()
        self.settings = settings
        self.dt = float(dt)
        self.n, self.m = robot.n_dof, robot.n_cables
        self.kp, self.kd = np.asarray(winch.kp, float), np.asarray(winch.kd, float)
        self.omega = float(omega)
        self.estimator = estimator
        w = robot.winch
        self.r, self.inertia = np.asarray(w.r, float), np.asarray(w.inertia, float)
        self.rho0 = np.asarray(w.rho0, float)
        self.coulomb, self.viscous = np.asarray(w.coulomb, float), np.asarray(w.viscous, float)
        self.inv_kr = 1.0 / (np.asarray(robot.stiffness, float) * self.r)
        self.vs = float(coulomb_velocity)
        self.M0 = self.robot.mass_matrix(robot.home)
        self.mode = "none"
        self.usable = np.ones(self.m, dtype=bool)
        self.free = np.zeros(self.m, dtype=bool)
        self.no_cell = np.zeros(self.m, dtype=bool)
        self._t_yield = YIELD * np.asarray(robot.t_max, float)
        self._data = self.robot.model.createData()
        self._solver: TensionSolver | None = None
        self.tau = np.zeros(self.m)
        self.T_d = np.zeros(self.m)
        self.q_d = np.zeros(self.m)
        self.theta_hold = np.zeros(self.n)
        # what the recorder reads of an active controller
        self.s = np.zeros(self.m)
        self.e = np.zeros(self.m)
        self.dq_d = np.zeros(self.m)

    # ----------------------------------------------------------------------------------
    def can_hold(self, usable: np.ndarray, theta: np.ndarray) -> bool:
        """Whether the usable cables hold the limb at rest at theta with the margin."""
        if int(np.count_nonzero(usable)) < self.n + 1:
            return False
        W = self.robot.structure_matrix(theta)[:, usable]
        U = self.robot.gravity_torque(theta)
        t_min, t_max = self.robot.t_min[usable], self.robot.t_max[usable]
        return bool(tension_margins(W[None], U[None], t_min, t_max)[0] >= HOLD_MARGIN)

    def engage(self, k: int, usable: np.ndarray, theta0: np.ndarray, dtheta0: np.ndarray,
               ddtheta0: np.ndarray, q_meas: np.ndarray,
               bad_encoder: np.ndarray | None = None,
               bad_cell: np.ndarray | None = None) -> str:
        """Take over at tick k with the cables ``usable`` (m,) from the estimated state.
        A winch with a ``bad_encoder`` pulls in torque mode (its planned tension, or its
        cell's reading when braking); one with a ``bad_cell`` feeds its planned tension
        forward instead of the reading. Returns the mode, ``hold`` or ``descent``."""
        self.usable = np.asarray(usable, bool).copy()
        m = self.m
        self.free = np.zeros(m, dtype=bool) if bad_encoder is None else \
            np.asarray(bad_encoder, bool).copy()
        self.no_cell = np.zeros(m, dtype=bool) if bad_cell is None else \
            np.asarray(bad_cell, bool).copy()
        self.k0 = k
        s = self.settings
        D = s.stop_duration
        th_h = np.clip(theta0 + 0.5 * D * dtheta0, s.rom_lower, s.rom_upper)
        self.theta_hold = th_h
        self._e0 = np.asarray(theta0, float) - th_h
        self._de0 = np.asarray(dtheta0, float).copy()
        self._dde0 = np.asarray(ddtheta0, float).copy()
        self.q_hold = np.asarray(q_meas, float).copy()
        mu = int(np.count_nonzero(self.usable))
        if self.can_hold(self.usable, th_h):
            self.mode = "hold"
            self._solver = TensionSolver(self.n, mu, self.robot.t_min[self.usable],
                                         self.robot.t_max[self.usable],
                                         objective="mid_range", method="auto")
        else:
            self.mode = "descent"
        return self.mode

    def tick(self, k: int, q_meas: np.ndarray, dq_est: np.ndarray,
             T_meas: np.ndarray) -> np.ndarray:
        """The winch torques of the reaction (m,) [N m] (a buffer)."""
        x = self.estimator.update(q_meas, dq_est, T_meas, None)
        n = self.n
        th, dth = x[:n], x[n:]
        own, u = self.robot, self.usable
        if self.mode == "hold":
            D = self.settings.stop_duration
            s = np.array([min(1.0, (k - self.k0) * self.dt / D)])
            e, de, dde = (a[0] for a in quintic_decay(s, D, self._e0, self._de0, self._dde0))
            th_s, dth_s = self.theta_hold + e, de
            w = self.omega
            U = pin.rnea(own.model, self._data, th_s, dth_s, dde) + self.M0 @ (
                w * w * (th_s - th) + 2.0 * w * (dth_s - dth))
            st = own.update(th_s)
            assert self._solver is not None
            T_u = self._solver.solve(st.J_c.T[:, u], U).T
            dq_s = -(st.J_c @ dth_s) / self.r
            ddq_s = -(st.J_c @ dde) / self.r
        else:
            # brake every winch where it was: each remaining cable keeps its length and
            # opposes any motion that would stretch it; no pull can oppose one that
            # shortens it (module docs)
            f = self.coulomb * np.tanh(dq_est / self.vs) + self.viscous * dq_est
            tau = self.tau
            tau[:] = -self.kp * (q_meas - self.q_hold) - self.kd * dq_est + f \
                - self.r * T_meas
            # a slipping clutch: no winch holds more than YIELD x t_max, it pays out
            np.maximum(tau, f - self.r * self._t_yield, out=tau)
            # no encoder: hold its cable's tension by torque, as its cell reads it
            tau[self.free] = np.where(self.no_cell, 0.0, -self.r * T_meas)[self.free]
            self.T_d[:] = 0.0
            self.q_d[:] = self.q_hold
            np.subtract(q_meas, self.q_hold, out=self.e)
            self.dq_d[:] = 0.0
            return tau
        T = self.T_d
        T[:] = 0.0
        T[u] = T_u
        q_d = self.q_d
        np.subtract(st.rho, self.rho0, out=q_d)
        q_d /= self.r
        q_d -= T * self.inv_kr                         # R^-1 (rho - rho0) - T/(k r)
        q_d[~u] = self.q_hold[~u]                      # a cable that is out: hold its drum
        dq_s[~u] = 0.0
        ddq_s[~u] = 0.0
        f = self.coulomb * np.tanh(dq_est / self.vs) + self.viscous * dq_est
        np.subtract(q_meas, q_d, out=self.e)
        self.dq_d[:] = dq_s
        T_ff = np.where(self.no_cell, T, T_meas)       # a cell that failed: the plan
        tau = self.tau
        tau[:] = (self.inertia * ddq_s - self.kp * (q_meas - q_d) - self.kd * (dq_est - dq_s)
                  + f - self.r * T_ff)
        torque = self.free & u                         # no encoder: pull its tension
        tau[torque] = -(self.r * T)[torque]
        tau[self.free & ~u] = 0.0
        return tau

    def describe(self) -> dict[str, Any]:
        return {"mode": self.mode, "usable": self.usable.tolist(),
                "theta_hold": self.theta_hold.tolist(), "omega": self.omega}
