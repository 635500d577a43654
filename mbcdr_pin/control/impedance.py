r"""Joint-space impedance through the tension planner, closed around the load cells.

Each tick, from the sensors only (``docs/patient.md``, "The impedance mode"):

1. the estimate :math:`\hat\theta, \hat{\dot\theta}` (:class:`~mbcdr_pin.estimation.
   ForwardKinematicsEstimator`, encoders and load cells);
2. the joint torque asked for, a virtual spring-damper around the reference with an
   optional share γ of the gravity torque and of the reference's own torque,

   .. math::
       U^\star = K(\theta_d - \hat\theta) + D(\dot\theta_d - \hat{\dot\theta})
       + \gamma_g\, g(\hat\theta) + \gamma_u U_d,

   (K, D the same on every joint; :math:`U_d` the planned torque of the reference);
3. the tensions :math:`J_c(\hat\theta)^T T^\star = U^\star` in the box (eq. 20 corrected):
   at K = D = γ = 0 they lie in the null space of :math:`J_c^T` (the cables taut, no net
   joint torque): the mode is **transparent**;
4. the winch angles that hold :math:`T^\star` where the limb *is*,
   :math:`q^\star = R^{-1}(\rho(\hat\theta) - \rho_0 - T^\star/k)`, followed at the cable
   rate :math:`\dot q^\star = -R^{-1}J_c(\hat\theta)\hat{\dot\theta}`, with a PD winch loop
   and the load cells' tension fed forward (eqs. 10, 11):

   .. math::
       \tau = -k_p(q - q^\star) - k_d(\hat{\dot q} - \dot q^\star) + f(\hat{\dot q})
       - R\,T_{meas}.

   Since :math:`\rho(\hat\theta) \approx \rho_0 + R q + T_{meas}/k`, the position error
   is a tension error, :math:`q - q^\star \approx (T^\star - T_{meas})/(k r)`: the loop
   closes on the load cells, not on the reference (unlike the CTC's, which holds the
   limb on its reference through the cables' stiffness).

**Assist as needed** (Emken, Benitez & Reinkensmeyer 2007): with a cyclic reference, at
the end of each cycle c the stiffness of every joint adapts to the cycle's RMS error
:math:`e_c = \mathrm{rms}(\theta_d - \hat\theta)` by the error-based rule with a
forgetting factor,

.. math:: K_{c+1} = f K_c + g\, e_c,

clipped to [0, :data:`STIFFNESS_MAX`]; each cycle's stiffness is one of the controller's
events (``kind: guidance``). With f < 1 a patient who walks the reference is given less
and less guidance; one who does not keeps the stiffness at about g e / (1 - f).

The estimate also feeds the momentum observer (:class:`~mbcdr_pin.estimation.
momentum_observer.MomentumObserver`) with the known torque
:math:`J_c(\hat\theta)^T T_{meas}` plus the known passive moments: its residual
(:attr:`ImpedanceController.tau_obs`) is the patient's torque as the device sees it, and
:attr:`ImpedanceController.tau_int` the robot's torque on the limb from the load cells.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..estimation.forward_kinematics import ForwardKinematicsEstimator
from ..estimation.momentum_observer import DEFAULT_OBSERVER_GAIN, MomentumObserver
from ..exceptions import ConfigError
from ..model.robot import CableRobot
from ..model.winch import COULOMB_VELOCITY
from ..tension import TensionSolver
from .base import Controller
from .gains import PDGains, ScalarSettings

__all__ = ["STIFFNESS_MAX", "ImpedanceController", "ImpedanceGains"]

#: The largest stiffness the assist-as-needed rule reaches [N m/rad or N/m].
STIFFNESS_MAX = 1e5


@dataclass(frozen=True)
class ImpedanceGains(ScalarSettings):
    """The virtual spring-damper and the supports (module docs).

    Attributes:
        stiffness: K [N m/rad or N/m], >= 0. damping: D [N m s/rad or N s/m], >= 0.
        gravity_support: γ_g [-] in [0, 1]. feedforward: γ_u [-] in [0, 1].
        guidance: σ [-] in [0, 1], the share of the way from the estimate to the
            reference at which the winches hold the cables (module docs, step 4).
        observer_gain: the momentum observer's K_O [1/s].
        aan_forgetting, aan_gain: the assist-as-needed rule's forgetting factor f [-] in
            [0, 1] and error gain g [N m/rad per rad] (module docs; g = 0 with f = 1:
            the stiffness stays as set).
    """

    stiffness: float = 0.0
    damping: float = 0.0
    gravity_support: float = 0.0
    feedforward: float = 0.0
    observer_gain: float = DEFAULT_OBSERVER_GAIN
    guidance: float = 0.0
    aan_forgetting: float = 1.0
    aan_gain: float = 0.0

    KEYS = {"stiffness": "stiffness", "damping": "damping", "guidance": "guidance",
            "aan_forgetting": "aan_forgetting", "aan_gain": "aan_gain",
            "gravity_support": "gravity_support", "feedforward": "feedforward",
            "observer_gain": "observer_gain"}

    def check(self) -> None:
        for yk, a in self.KEYS.items():
            v = getattr(self, a)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v >= 0):
                raise ConfigError("must be finite and >= 0", key=f"controller.{yk}", value=v)
        for yk in ("gravity_support", "feedforward", "guidance", "aan_forgetting"):
            if getattr(self, yk) > 1.0:
                raise ConfigError("must be in [0, 1]", key=f"controller.{yk}",
                                  value=getattr(self, yk))



class ImpedanceController(Controller):
    """Joint-space impedance through the tension QP, on the load cells (module docs).

    Args:
        robot: the controller's (nominal) model.
        reference: the reference sampled at the ticks.
        gains: :class:`ImpedanceGains`.
        winch: the winch loop's PD gains (:class:`~mbcdr_pin.control.gains.PDGains`).
        stretch_compensation, tension_solver, coulomb_velocity: as :class:`Controller`.

    Attributes:
        tau_int: the robot's joint torque from the load cells, J_c(θ̂)ᵀ T_meas (n,) [N m].
        tau_obs: the momentum observer's residual (n,) [N m].
        observer: the :class:`~mbcdr_pin.estimation.momentum_observer.MomentumObserver`.
    """

    name = "impedance"
    uses_load_cells = True

    def __init__(self, robot: CableRobot, reference: Any, gains: ImpedanceGains,
                 winch: PDGains, *, stretch_compensation: bool = True,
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
        #: the stiffness in force (n,) [N m/rad]: the set one, adapted cycle by cycle
        #: by the assist-as-needed rule
        self.stiffness_now = np.full(n, float(gains.stiffness))
        self._adapt = self.cyclic and (gains.aan_gain > 0.0 or gains.aan_forgetting < 1.0)
        self._sq = np.zeros(n)
        self._count = 0
        self._events: list[dict[str, Any]] = []
        self._dq_prev = np.zeros(self.m)
        self._started = False
        self._rho0 = np.asarray(robot.winch.rho0, float)
        self._inv_k = 1.0 / self.stiffness

    _TABLES = (*Controller._TABLES, "_theta_d", "_dtheta_d")

    def match_rate_filter(self, dt: float, cutoff_hz: float | None) -> None:
        super().match_rate_filter(dt, cutoff_hz)
        self.estimator = ForwardKinematicsEstimator(self.robot, dt, cutoff_hz)

    def reset(self) -> None:
        super().reset()
        self._started = False
        self.stiffness_now[:] = self.gains.stiffness
        self._sq[:] = 0.0
        self._count = 0
        self._events = []

    def events(self) -> list[dict[str, Any]]:
        return list(self._events)

    def _assist_as_needed(self, k: int, t: float) -> None:
        """At a cycle's end, K = f K + g e (module docs)."""
        if k == 0 or k % self.period or not self._count:
            return
        g = self.gains
        e = np.sqrt(self._sq / self._count)
        K = self.stiffness_now
        K *= g.aan_forgetting
        K += g.aan_gain * e
        np.clip(K, 0.0, STIFFNESS_MAX, out=K)
        self._events.append({"kind": "guidance", "t_s": float(t), "cycle": k // self.period,
                             "rms_error": e.tolist(), "stiffness": K.tolist()})
        self._sq[:] = 0.0
        self._count = 0

    def _asked(self, j: int, theta: np.ndarray, dtheta: np.ndarray,
               own: CableRobot) -> np.ndarray:
        """U* at reference row j and the state (module docs, step 2)."""
        g, U = self.gains, self._Ustar
        np.multiply(self._theta_d[j] - theta, self.stiffness_now, out=U)
        U += g.damping * (self._dtheta_d[j] - dtheta)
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
        T = np.array(self.solver.solve(st.J_c.T, self._asked(j, th, dth, own)).T, float)
        self.solver.reset()
        q = (st.rho - self._rho0 - T * self._inv_k) / self.r
        return q, -(st.J_c @ dth) / self.r, T

    def start(self, q_meas: np.ndarray, dq_est: np.ndarray, T_meas: np.ndarray) -> None:
        self.estimator.initialise(q_meas, dq_est, T_meas, self._theta_d[0])
        x = self.estimator.x
        self.observer.reset(x[:self.n], x[self.n:])

    def tick(self, k: int, t: float, q_meas: np.ndarray, dq_est: np.ndarray,
             T_meas: np.ndarray | None = None) -> np.ndarray:
        """Estimate, impedance torque, tension QP, winch loop on the load cells."""
        if T_meas is None:
            raise ConfigError("this controller needs the load cells' readings",
                              key="controller", value=self.name)
        n = self.n
        j = self.row(k)
        x = self.estimator.update(q_meas, dq_est, T_meas, None)
        th, dth = x[:n], x[n:]
        if self._adapt:
            self._assist_as_needed(k, t)
            self._sq += (self._theta_d[j] - th) ** 2
            self._count += 1
        own = self._own
        st = own.update(th)
        U = self._asked(j, th, dth, own)
        res = self.solver.solve(st.J_c.T, U)                    # eq. (20), corrected
        np.copyto(self.T_d, res.T)
        self.status = 0 if res.status == "optimal" else 1
        q_d = self.q_d
        sg = self.gains.guidance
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
