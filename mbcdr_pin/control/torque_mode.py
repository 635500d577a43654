r"""A joint torque asked for each tick, realised through the tension planner and closed
around the load cells: what the patient-cooperative modes (``impedance``, ``path``) share.

Each tick, from the sensors only (``docs/patient.md``):

1. the estimate :math:`\hat\theta, \hat{\dot\theta}` (:class:`~mbcdr_pin.estimation.
   ForwardKinematicsEstimator`, encoders and load cells);
2. the joint torque the mode asks for, :math:`U^\star` (:meth:`TorqueModeController.
   guidance_torque`), plus the optional supports shared by every mode, a share
   :math:`\gamma_g` of the gravity torque and :math:`\gamma_u` of the reference's planned
   torque :math:`U_d` (:meth:`TorqueModeController.asked_torque`);
3. the tensions :math:`J_c(\hat\theta)^T T^\star = U^\star` in the box (eq. 20 corrected):
   with :math:`U^\star = 0` they lie in the null space of :math:`J_c^T` (the cables taut,
   no net joint torque);
4. the winch angles that hold :math:`T^\star` where the limb *is*,
   :math:`q^\star = R^{-1}(\rho(\hat\theta) - \rho_0 - T^\star/k)`, followed at the cable
   rate :math:`\dot q^\star = -R^{-1}J_c(\hat\theta)\hat{\dot\theta}`, with a PD winch loop
   and the load cells' tension fed forward (eqs. 10, 11):

   .. math::
       \tau = -k_p(q - q^\star) - k_d(\hat{\dot q} - \dot q^\star) + f(\hat{\dot q})
       - R\,T_{meas}.

   Since :math:`\rho(\hat\theta) \approx \rho_0 + R q + T_{meas}/k`, the position error
   is a tension error, :math:`q - q^\star \approx (T^\star - T_{meas})/(k r)`: the loop
   closes on the load cells. A mode may hold the cables at a *virtual posture* instead
   (:meth:`TorqueModeController.virtual_share`: the impedance's guidance σ).

The estimate also feeds the momentum observer (:class:`~mbcdr_pin.estimation.
momentum_observer.MomentumObserver`) with the known torque
:math:`J_c(\hat\theta)^T T_{meas}` plus the known passive moments: its residual
(``tau_obs``) is the patient's torque as the device sees it, and ``tau_int`` the robot's
torque on the limb from the load cells.

**Assist as needed** (:class:`AssistAsNeeded`; Emken, Benitez & Reinkensmeyer 2007):
with a cyclic reference, at the end of each cycle c a mode's guidance stiffness adapts
to that cycle's RMS error :math:`e_c` (each mode says which error) by the error-based
rule with a forgetting factor,

.. math:: K_{c+1} = f K_c + g\, e_c,

clipped to [0, :data:`STIFFNESS_MAX`]; each cycle's stiffness is one of the controller's
events (``kind: guidance``).
"""

from __future__ import annotations

from abc import abstractmethod
from typing import Any

import numpy as np

from ..estimation.forward_kinematics import ForwardKinematicsEstimator
from ..estimation.momentum_observer import MomentumObserver
from ..exceptions import ConfigError
from ..model.robot import CableRobot
from ..model.winch import COULOMB_VELOCITY
from ..tension import TensionSolver
from .base import Controller
from .gains import PDGains

__all__ = ["STIFFNESS_MAX", "AssistAsNeeded", "TorqueModeController"]

#: The largest stiffness the assist-as-needed rule reaches [N m/rad, N/m].
STIFFNESS_MAX = 1e5


class AssistAsNeeded:
    r"""The error-based rule :math:`K_{c+1} = f K_c + g e_c` with a forgetting factor
    (module docs), on a vector of stiffnesses.

    Args:
        stiffness: the stiffness in force, adapted in place (a buffer the mode reads).
        forgetting: f [-] in [0, 1]. gain: g [stiffness per unit of error].
        period: the ticks of one cycle.
    """

    def __init__(self, stiffness: np.ndarray, forgetting: float, gain: float,
                 period: int) -> None:
        self.stiffness = stiffness
        self.forgetting, self.gain, self.period = float(forgetting), float(gain), int(period)
        self._sq = np.zeros_like(stiffness)
        self._count = 0
        self.events: list[dict[str, Any]] = []

    def reset(self, stiffness: float | np.ndarray) -> None:
        self.stiffness[:] = stiffness
        self._sq[:] = 0.0
        self._count = 0
        self.events = []

    def step(self, k: int, t: float, error: np.ndarray | float) -> None:
        """Tick k: at a cycle's end (k a multiple of the period) K = f K + g e with e the
        RMS of the errors accumulated since; then accumulate this tick's ``error``."""
        if k and k % self.period == 0 and self._count:
            e = np.sqrt(self._sq / self._count)
            K = self.stiffness
            K *= self.forgetting
            K += self.gain * e
            np.clip(K, 0.0, STIFFNESS_MAX, out=K)
            self.events.append({"kind": "guidance", "t_s": float(t),
                                "cycle": k // self.period, "rms_error": e.tolist(),
                                "stiffness": K.tolist()})
            self._sq[:] = 0.0
            self._count = 0
        self._sq += np.square(error)
        self._count += 1


class TorqueModeController(Controller):
    """A joint torque through the tension QP, on the load cells (module docs).

    A mode implements :meth:`guidance_torque` (and may override :meth:`virtual_share`,
    :meth:`guidance_error`); its settings object carries ``gravity_support``,
    ``feedforward``, ``observer_gain``, ``aan_forgetting``, ``aan_gain`` and a ``check()``.

    Args:
        robot: the controller's (nominal) model.
        reference: the reference sampled at the ticks.
        gains: the mode's settings.
        winch: the winch loop's PD gains (:class:`~mbcdr_pin.control.gains.PDGains`).
        stiffness: the guidance stiffness the assist-as-needed rule adapts (one value
            per joint, or one for the mode).
        stretch_compensation, tension_solver, coulomb_velocity: as :class:`Controller`.

    Attributes:
        tau_int: the robot's joint torque from the load cells, J_c(θ̂)ᵀ T_meas (n,) [N m].
        tau_obs: the momentum observer's residual (n,) [N m].
        observer: the :class:`~mbcdr_pin.estimation.momentum_observer.MomentumObserver`.
        stiffness_now: the guidance stiffness in force (adapted cycle by cycle).
    """

    uses_load_cells = True

    def __init__(self, robot: CableRobot, reference: Any, gains: Any, winch: PDGains,
                 stiffness: np.ndarray, *, stretch_compensation: bool = True,
                 tension_solver: TensionSolver | None = None,
                 coulomb_velocity: float = COULOMB_VELOCITY) -> None:
        super().__init__(robot, reference, stretch_compensation=stretch_compensation,
                         tension_solver=tension_solver, coulomb_velocity=coulomb_velocity)
        gains.check()
        winch.check(self.m)
        self.gains = gains
        self.winch_gains = winch
        n = self.n
        self._theta_d = np.ascontiguousarray(reference.theta, dtype=float)
        self._dtheta_d = np.ascontiguousarray(reference.dtheta, dtype=float)
        self._own = robot.clone()
        self._passive_known = robot.passive.known_to_controller
        self.estimator = ForwardKinematicsEstimator(robot, self.dt, None)
        self.observer = MomentumObserver(robot, self.dt, gains.observer_gain)
        self._kpw = np.asarray(winch.kp, float)
        self._kdw = np.asarray(winch.kd, float)
        self._f = np.zeros(self.m)
        self._Ustar = np.zeros(n)
        self.tau_int = np.zeros(n)
        self.tau_obs = self.observer.r
        self._stiffness0 = np.array(stiffness, dtype=float)
        self.stiffness_now = self._stiffness0.copy()
        adapt = self.cyclic and (gains.aan_gain > 0.0 or gains.aan_forgetting < 1.0)
        self._aan = AssistAsNeeded(self.stiffness_now, gains.aan_forgetting, gains.aan_gain,
                                   self.period) if adapt else None
        self._dq_prev = np.zeros(self.m)
        self._started = False
        self._rho0 = np.asarray(robot.winch.rho0, float)
        self._inv_k = 1.0 / self.stiffness

    _TABLES = (*Controller._TABLES, "_theta_d", "_dtheta_d")

    # ----------------------------------------------------------------------------------
    # What a mode says
    # ----------------------------------------------------------------------------------
    @abstractmethod
    def guidance_torque(self, j: int, theta: np.ndarray, dtheta: np.ndarray,
                        own: CableRobot, out: np.ndarray) -> None:
        """The mode's own joint torque at reference row j and the state, into ``out``
        (n,) [N m]; ``own`` has been updated at ``theta``."""

    def guidance_error(self, j: int, theta: np.ndarray) -> np.ndarray | float:
        """The error the assist-as-needed rule reads this tick (the shape of the
        stiffness): by default the joint error against the reference."""
        return self._theta_d[j] - theta

    def virtual_share(self) -> float:
        """The share σ of the way from the estimate to the reference at which the winches
        hold the cables (0: where the limb is)."""
        return 0.0

    # ----------------------------------------------------------------------------------
    def match_rate_filter(self, dt: float, cutoff_hz: float | None) -> None:
        super().match_rate_filter(dt, cutoff_hz)
        self.estimator = ForwardKinematicsEstimator(self.robot, dt, cutoff_hz)

    def reset(self) -> None:
        super().reset()
        self._started = False
        self.stiffness_now[:] = self._stiffness0
        if self._aan is not None:
            self._aan.reset(self._stiffness0)

    def events(self) -> list[dict[str, Any]]:
        return [] if self._aan is None else list(self._aan.events)

    def asked_torque(self, j: int, theta: np.ndarray, dtheta: np.ndarray,
                     own: CableRobot | None = None) -> np.ndarray:
        """U* at reference row j and the state: the mode's torque plus the supports
        γ_g g(θ) + γ_u U_d (module docs, step 2). A buffer, overwritten by the next call;
        without ``own`` the controller's model is updated at ``theta`` here."""
        if own is None:
            own = self._own
            own.update(theta)
        g, U = self.gains, self._Ustar
        self.guidance_torque(j, theta, dtheta, own, U)
        if g.gravity_support:
            U += g.gravity_support * own.gravity_torque(theta)
        if g.feedforward:
            U += g.feedforward * self._U[j]                    # the reference's torque U_d
        return U

    def desired(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The winch state that starts the run on the reference with the tensions this
        mode asks for there (not the reference's planned ones): (q*, dq*, T*)."""
        j = self.row(k)
        th, dth = self._theta_d[j], self._dtheta_d[j]
        own = self._own
        st = own.update(th)
        T = np.array(self.solver.solve(st.J_c.T, self.asked_torque(j, th, dth, own)).T,
                     float)
        self.solver.reset()
        q = (st.rho - self._rho0 - T * self._inv_k) / self.r
        return q, -(st.J_c @ dth) / self.r, T

    def start(self, q_meas: np.ndarray, dq_est: np.ndarray, T_meas: np.ndarray) -> None:
        self.estimator.initialise(q_meas, dq_est, T_meas, self._theta_d[0])
        x = self.estimator.x
        self.observer.reset(x[:self.n], x[self.n:])

    def tick(self, k: int, t: float, q_meas: np.ndarray, dq_est: np.ndarray,
             T_meas: np.ndarray | None = None) -> np.ndarray:
        """Estimate, the mode's torque, tension QP, winch loop on the load cells."""
        if T_meas is None:
            raise ConfigError("this controller needs the load cells' readings",
                              key="controller", value=self.name)
        n = self.n
        j = self.row(k)
        x = self.estimator.update(q_meas, dq_est, T_meas, None)
        th, dth = x[:n], x[n:]
        own = self._own
        st = own.update(th)
        if self._aan is not None:
            self._aan.step(k, t, self.guidance_error(j, th))
        U = self.asked_torque(j, th, dth, own)
        res = self.solver.solve(st.J_c.T, U)                    # eq. (20), corrected
        np.copyto(self.T_d, res.T)
        self.status = 0 if res.status == "optimal" else 1
        q_d = self.q_d
        sg = self.virtual_share()
        if sg:                                    # the lengths at the virtual posture
            rho_v = own.update_lengths(th + sg * (self._theta_d[j] - th))
            q_d[:] = (rho_v - self._rho0 - self.T_d * self._inv_k) / self.r
        else:
            q_d[:] = (st.rho - self._rho0 - self.T_d * self._inv_k) / self.r
        dq_prev = self._dq_prev
        self.dq_d[:] = -(st.J_c @ dth) / self.r                  # the cable rate, -J_c dθ
        if self._started:                                        # its rate, differenced
            np.subtract(self.dq_d, dq_prev, out=self.ddq_d)
            self.ddq_d *= 1.0 / self.dt
        else:
            self.ddq_d[:] = 0.0
            self._started = True
        np.copyto(dq_prev, self.dq_d)
        np.copyto(self.dq_d_est, self.dq_d)
        if sg:                                    # the share σ of the planned winch rates
            for buf, plan in ((self.dq_d, self._dq_d), (self.ddq_d, self._ddq_d),
                              (self.dq_d_est, self._dq_d_est_plan)):
                buf *= 1.0 - sg
                buf += sg * plan[j]
        np.subtract(q_meas, q_d, out=self.e)
        tau = self.tau
        np.multiply(self.e, -self._kpw, out=tau)
        tau -= self._kdw * (dq_est - self.dq_d_est)
        tau += self.inertia * self.ddq_d
        tau += self.friction(dq_est, self._f)
        tau -= self.r * T_meas                                  # -R T_meas (load cells)
        # the interaction torque from the load cells, and the observer's residual
        np.matmul(T_meas, st.J_c, out=self.tau_int)
        known = self.tau_int + (own.passive_torque(th, dth) if self._passive_known else 0.0)
        self.observer.update(th, dth, known)
        return tau

    def describe(self) -> dict[str, Any]:
        d = super().describe()
        d.update({"gains": self.gains.as_dict(), "winch_gains": self.winch_gains.as_dict(),
                  "estimator": self.estimator.describe(),
                  "observer": self.observer.describe(), "load_cell_feedforward": True})
        return d
