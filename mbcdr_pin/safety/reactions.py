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
* **Controlled descent** (force closure lost, e.g. one cable of m = n + 1, or a cable
  out of use that still pulls: a lost motor's braked drum): a reference model
  :math:`(\theta_s, \dot\theta_s)` starts at the estimate of the trip and advances each
  tick, in :data:`DESCENT_SUBSTEPS` substeps (they resolve the end stops), under eq. (18)
  with the tensions of a braking law: :math:`U = M(-K_v\dot\theta_s) + N -
  \tau_{passive}` (:math:`K_v` = :data:`DESCENT_RATE`), realised as nearly as the usable
  cables can, :math:`\min_T (W_u T - U)^T M^{-1} (W_u T - U)` over
  :math:`t_{min} \le T \le t_{max} - \text{band}` (the error in joint acceleration;
  projected Gauss-Seidel). A cable out of use that still pulls at the trip is whole: the
  model keeps it as the plant's one-way spring from its drum's measured angle. The
  winches follow the model as in the hold, :math:`q^\star = R^{-1}(\rho(\theta_s) -
  \rho_0) - T/(k r)` with the model's rates fed forward, so the cables stay taut while
  gravity, the passive moments and the end stops take the limb where no cable can brake
  it. Tried before and rejected: every winch braking where it was (the cables that the
  motion shortens go slack, the limb falls freely and snaps them taut again), and a
  braking law on the estimate itself (a slack cable corrupts the estimate the law
  needs).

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
from ..tension.margins import tension_margins

if TYPE_CHECKING:
    from ..control.gains import PDGains
    from ..estimation import ForwardKinematicsEstimator
    from ..model.robot import CableRobot
    from .settings import SafetySettings

__all__ = ["DESCENT_BAND", "DESCENT_FLOOR", "DESCENT_FOLLOW", "DESCENT_RATE",
           "DESCENT_SUBSTEPS", "HOLD_MARGIN", "RUNAWAY", "WHOLE", "YIELD",
           "StopController"]

#: Hold (not descend) when the remaining cables keep this tension margin holding the
#: limb at rest where it stops [N].
HOLD_MARGIN: Final = 1.0
#: A descending winch pays out above this fraction of its cable's t_max (a slipping
#: clutch) [-].
YIELD: Final = 0.9
#: The descent's model has run away when a joint is this many times faster than the
#: supervisor's joint speed limit [-].
RUNAWAY: Final = 10.0
#: The descent's tensions keep this fraction of [t_min, t_max] from either bound [-].
DESCENT_BAND: Final = 0.05
#: A cable out of use that reads more than this is whole (its motor is lost) [N].
WHOLE: Final = 1.0
#: The descent's model is drawn toward a sound estimate at this rate [1/s].
DESCENT_FOLLOW: Final = 50.0
#: The descent's model advances in this many steps per tick (it resolves the stops).
DESCENT_SUBSTEPS: Final = 8
#: The descent lets a cable down to this fraction of its t_min [-].
DESCENT_FLOOR: Final = 1.0
#: The descent's braking rate: the joint speeds it asks to decay at [1/s].
DESCENT_RATE: Final = 10.0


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
        self._data = self.robot.model.createData()
        self._solver: TensionSolver | None = None
        self.tau = np.zeros(self.m)
        self.T_d = np.zeros(self.m)
        self.q_d = np.zeros(self.m)
        self.theta_hold = np.zeros(self.n)
        self.k_v = DESCENT_RATE
        self._t_yield = YIELD * np.asarray(robot.t_max, float)
        self._runaway = RUNAWAY * np.asarray(settings.joint_speed, float)
        self._lo = self._hi = np.zeros(0)
        self._held = np.zeros(self.m, dtype=bool)
        self._th_s, self._dth_s = np.zeros(self.n), np.zeros(self.n)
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
               bad_cell: np.ndarray | None = None,
               T_meas: np.ndarray | None = None) -> str:
        """Take over at tick k with the cables ``usable`` (m,) from the estimated state.
        A winch with a ``bad_encoder`` pulls in torque mode (its planned tension, or its
        cell's reading when braking); one with a ``bad_cell`` feeds its planned tension
        forward instead of the reading; ``T_meas``: the load cells now (a cable out of use
        that still pulls is whole, and the descent's model keeps it). Returns the mode,
        ``hold`` or ``descent``."""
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
        # a cable out of use that still pulls now is whole (its motor is lost, its drum
        # braked or free): its length is no longer ours to set, so the descent's model
        # keeps it; one that reads nothing is broken
        pulls = np.zeros(self.m) if T_meas is None else np.asarray(T_meas, float)
        self._held = ~self.usable & ~self.no_cell & (pulls > WHOLE)
        if not self._held.any() and self.can_hold(self.usable, th_h):
            self.mode = "hold"
            self._solver = TensionSolver(self.n, mu, self.robot.t_min[self.usable],
                                         self.robot.t_max[self.usable],
                                         objective="mid_range", method="auto")
        else:
            self.mode = "descent"
            self.T_d[:] = 0.0
            band = DESCENT_BAND * (self.robot.t_max - self.robot.t_min)
            self._lo = (DESCENT_FLOOR * self.robot.t_min)[self.usable]
            self._hi = (self.robot.t_max - band)[self.usable]
            self.T_d[self.usable] = self._lo
            self._th_s = np.asarray(theta0, float).copy()
            self._dth_s = np.asarray(dtheta0, float).copy()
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
            return self._descent(q_meas, dq_est, T_meas, th, dth)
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

    def _descent(self, q_meas: np.ndarray, dq_est: np.ndarray, T_meas: np.ndarray,
                 th: np.ndarray, dth: np.ndarray) -> np.ndarray:
        """The controlled descent's winch torques (module docs): the reference model
        advances one tick under the braking law's tensions, the winches follow it."""
        own, u, held = self.robot, self.usable, self._held
        # the cables out of use that are still whole pull as the plant's one-way law
        # says, from their drums' measured angles
        free_len = self.rho0 + self.r * q_meas
        k_c = 1.0 / (self.inv_kr * self.r)
        th_s, dth_s = self._th_s, self._dth_s
        st = own.update(th_s, dth_s)
        M, J = st.M, st.J_c
        T_out = np.where(held, np.maximum(k_c * (st.rho - free_len), 0.0), 0.0)
        # the joint torque of the braking law on the model: M (-K_v dtheta) + N - tau_p
        U = M @ (-self.k_v * dth_s) + st.N - own.passive_torque(th_s, dth_s) - J.T @ T_out
        W = J.T[:, u]
        Minv = np.linalg.inv(M)
        T_u = self._box_qp(W.T @ Minv @ W, W.T @ Minv @ U, self._lo, self._hi,
                           self.T_d[u])
        T = self.T_d
        T[:] = 0.0
        T[u] = T_u
        # the model's motion under these tensions over the tick (eq. 18; substeps that
        # resolve the end stops)
        h = self.dt / DESCENT_SUBSTEPS
        ddth = np.zeros(self.n)
        for _ in range(DESCENT_SUBSTEPS):
            st = own.update(th_s, dth_s)
            T_all = T + np.where(held, np.maximum(k_c * (st.rho - free_len), 0.0), 0.0)
            ddth = np.linalg.solve(st.M, st.J_c.T @ T_all + own.passive_torque(th_s, dth_s)
                                   - st.N)
            dth_s += h * ddth
            th_s += h * dth_s
        # the model follows the limb while the estimate is sound (every usable cable
        # taut: a slack one gives the forward kinematics a wrong length): the winches
        # cannot change a tension at once, so the limb leaves the model at first
        if np.all(T_meas[u] > WHOLE):
            g = min(1.0, DESCENT_FOLLOW * self.dt)
            th_s += g * (th - th_s)
            dth_s += g * (dth - dth_s)
        if not (np.all(np.isfinite(th_s)) and np.all(np.abs(dth_s) <= self._runaway)) \
                and np.all(np.isfinite(th)) and np.all(np.isfinite(dth)):
            # the model ran away (a light limb on stiff cables between two ticks): it
            # starts again from the estimate
            th_s[:] = th
            dth_s[:] = dth
            ddth[:] = 0.0
        st = own.update(th_s)
        J = st.J_c
        dq_s = -(J @ dth_s) / self.r
        ddq_s = -(J @ ddth) / self.r
        q_d = self.q_d
        np.subtract(st.rho, self.rho0, out=q_d)
        q_d /= self.r
        q_d -= T * self.inv_kr                         # R^-1 (rho - rho0) - T/(k r)
        q_d[~u] = self.q_hold[~u]
        dq_s[~u] = 0.0
        ddq_s[~u] = 0.0
        f = self.coulomb * np.tanh(dq_est / self.vs) + self.viscous * dq_est
        np.subtract(q_meas, q_d, out=self.e)
        self.dq_d[:] = dq_s
        T_ff = np.where(self.no_cell, T, T_meas)
        tau = self.tau
        tau[:] = (self.inertia * ddq_s - self.kp * (q_meas - q_d) - self.kd * (dq_est - dq_s)
                  + f - self.r * T_ff)
        # a slipping clutch: no winch holds its cable above YIELD x t_max, it pays out
        np.maximum(tau, f - self.r * self._t_yield, out=tau)
        torque = self.free & u                         # no encoder: pull its tension
        tau[torque] = -(self.r * T)[torque]
        tau[self.free & ~u] = 0.0
        return tau

    @staticmethod
    def _box_qp(Q: np.ndarray, c: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                x0: np.ndarray, sweeps: int = 30) -> np.ndarray:
        r"""min 1/2 x^T Q x - c^T x over lo <= x <= hi (Q positive definite): projected
        Gauss-Seidel, warm-started at x0 (clipped), on plain floats (a few cables)."""
        k = len(c)
        Ql = Q.tolist()
        cl = c.tolist()
        lol, hil = lo.tolist(), hi.tolist()
        x = np.clip(x0, lo, hi).tolist()
        for _ in range(sweeps):
            moved = 0.0
            for i in range(k):
                row = Ql[i]
                g = cl[i] - sum(row[j] * x[j] for j in range(k))
                xi = x[i] + g / row[i]
                xi = lol[i] if xi < lol[i] else hil[i] if xi > hil[i] else xi
                moved = max(moved, abs(xi - x[i]))
                x[i] = xi
            if moved < 1e-6:
                break
        return np.asarray(x)

    def describe(self) -> dict[str, Any]:
        return {"mode": self.mode, "usable": self.usable.tolist(),
                "theta_hold": self.theta_hold.tolist(), "omega": self.omega}
