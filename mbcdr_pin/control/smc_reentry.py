r"""The paper's sliding-mode control with an estimate of the chain, load-cell tensions,
joint-space feedback through the tension QP, and a planned re-entry onto the reference.

Four additions to :class:`~mbcdr_pin.control.smc.SlidingModeController`, each from what
the sensors report (never from the plant's state):

1. **Estimate** (:class:`~mbcdr_pin.estimation.ForwardKinematicsEstimator`):
   :math:`\hat\theta, \hat{\dot\theta}` from the encoders, with the cable stretch from the
   load cells, one quasi-Newton step per tick along the controller's own reference.
2. **Re-entry** (:func:`~mbcdr_pin.plan.reentry.plan_reentry`,
   :func:`~mbcdr_pin.plan.min_time.plan_min_time`): at the start, and whenever
   :math:`\|\hat\theta - \theta_r\|` exceeds ``trigger`` (a disturbance), or on request
   (:meth:`ReentrySMC.reenter`, after a pause), the controller re-plans its reference
   from the estimated state: :math:`\theta_r = \theta_d + e(t)`, a quintic error decay of
   the shortest duration whose planned tensions keep the margin, and at the start (the
   limb held at rest while it is planned) the shortest error decay of optimised shape
   (``planner="min-time"``), the quintic its fallback (:meth:`ReentrySMC._replan`). The
   re-plan's winch reference carries the cables' damping (:meth:`ReentrySMC.
   _damping_lead`), and the tick's tension solve keeps :data:`TRACKING_SHARE` of the
   margin from the box inside the re-plan's window. The window's joint,
   cable and winch samples, planned tensions, stretch-compensated rates and matched
   filter rates go into the window of the controller's plan tables (the "Plan tables"
   of :mod:`mbcdr_pin.control.base`), then the task's rows until the filters have
   settled; the task's reference is untouched, and the metrics grade the run against it.
3. **Joint feedback through the tension QP** (the stiffness and damping a stiff cable
   robot lacks where its passive stiffness is low):

   .. math::
       U = U_r + K_\theta(\theta_r - \hat\theta) + D_\theta(\dot\theta_r - \hat{\dot\theta}),
       \qquad W_r T_d = U,\ t_{\min} \le T_d \le t_{\max} \ \text{(eq. 20 corrected)},

   :math:`K_\theta = \omega_\theta^2 M_0`, :math:`D_\theta = 2\zeta\omega_\theta M_0`
   (:math:`M_0` the mass matrix at the reference's start), and the winch reference holds
   those tensions: :math:`q_d = R^{-1}(\rho_r - \rho_0) - T_d/(k r)` (stretch
   compensation, :mod:`mbcdr_pin.control.base`).
4. **Load-cell feedforward**: the equivalent control cancels the tension the drum
   actually feels, :math:`-R\,T_{meas}` instead of :math:`-R\,T_d` (eq. 28 corrected):
   the winch loop then sees a double integrator, not the cable's tension error. With
   noisy load cells (:meth:`ReentrySMC.match_sensors`) it cancels :math:`-R\,T_d`: the
   reading's noise would enter the torque unfiltered, and a filter's lag on a tension
   the drum feels directly makes the winch loop ring; the estimate then fuses the
   dynamics (a Kalman filter, :mod:`mbcdr_pin.estimation.noise`).

The winch law itself is the paper's (:class:`SlidingModeController`'s, same gains).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Final

import numpy as np
import pinocchio as pin

from ..estimation.forward_kinematics import ForwardKinematicsEstimator
from ..estimation.noise import SensorNoise, kalman_gain
from ..estimation.rate_filter import filtered_rates, settle_ticks
from ..exceptions import ConfigError
from ..model.robot import CableRobot
from ..model.winch import COULOMB_VELOCITY
from ..plan.min_time import ShapedReentry, plan_min_time
from ..plan.reentry import D_MAX, Reentry, plan_reentry
from ..plan.reference import reference_from_samples
from ..tension import TensionSolver
from . import tick_kernel
from .gains import ScalarSettings, SMCGains, limb_modes
from .smc import SlidingModeController

__all__ = ["ACCEL_SHARE", "PLANNERS", "START_TRIGGER", "TRACKING_SHARE", "JointGains",
           "MODE_SAMPLES", "ReentrySMC", "default_joint_gains", "tension_accel_limit"]

#: At the start a re-entry is planned when the estimate is this far off [rad or m].
START_TRIGGER: Final = 1e-3
#: The re-entry planners: ``min-time`` (:mod:`mbcdr_pin.plan.min_time`, the quintic as
#: its fallback) and ``quintic`` (:mod:`mbcdr_pin.plan.reentry` alone).
PLANNERS: Final = ("min-time", "quintic")
#: The share of ``accel_max`` the min-time plan may use (the rest is the tracking
#: transient's: the light distal links follow a fast plan with some overshoot).
ACCEL_SHARE: Final = 0.75
#: The postures of the reference at which :func:`default_joint_gains` finds the limb's
#: lowest mode on its cables (evenly spaced, the first and last included).
MODE_SAMPLES: Final = 100
#: The share of the re-entry margin the tick's tension solve keeps from the box (what is
#: left of the margin is the joint feedback's; this share is the winch tracking error's).
TRACKING_SHARE: Final = 0.25


def tension_accel_limit(robot: CableRobot, t_max: np.ndarray) -> np.ndarray:
    r"""The largest tension acceleration each winch can produce [N/s²] (m,).

    The cable's tension follows its stretch, :math:`T = k(\rho - \rho_0 - r q)`, so
    :math:`\ddot T \approx -k r \ddot q` while the limb moves slowly compared with the
    drum, and the drum accelerates by at most :math:`(\tau_{\max} - r t_{\max} -
    F_s)/I_m` with the cable at its largest tension (eqs. 10, 11)."""
    w = robot.winch
    head = np.asarray(w.torque_max, float) - np.asarray(w.r, float) * t_max \
        - np.asarray(w.coulomb, float)
    qdd = np.maximum(head, 0.0) / np.asarray(w.inertia, float)
    return qdd * np.asarray(robot.stiffness, float) * np.asarray(w.r, float)


@dataclass(frozen=True)
class JointGains(ScalarSettings):
    r"""Joint-space feedback and re-entry settings (defaults: :func:`default_joint_gains`).

    Attributes:
        omega: :math:`\omega_\theta` [rad/s] of :math:`K_\theta = \omega^2 M_0`.
        zeta: damping ratio of :math:`D_\theta = 2\zeta\omega M_0`.
        margin: the tension margin a re-entry keeps [N].
        d_min: the shortest re-entry [s].
        accel_max: the largest acceleration a re-entry may add to the task's [rad/s² or
            m/s²] (patient comfort).
        trigger: re-plan when :math:`\|\hat\theta - \theta_r\|_2` exceeds it [rad or m].
        min_interval: at least this long between two re-plans [s].
    """

    omega: float
    zeta: float = 1.0
    margin: float = 15.0
    d_min: float = 0.1
    accel_max: float = 100.0
    trigger: float = 5e-3
    min_interval: float = 0.05

    #: YAML keys of the ``controller:`` section and the attribute each one sets.
    KEYS = {"joint_omega": "omega", "joint_zeta": "zeta", "reentry_margin": "margin",
            "reentry_min_duration": "d_min", "reentry_max_accel": "accel_max",
            "reentry_trigger": "trigger",
            "reentry_min_interval": "min_interval"}

    def check(self) -> None:
        for yk, name in self.KEYS.items():
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ConfigError("must be finite and >= 0", key=f"controller.{yk}", value=v)
        for yk, name in (("reentry_min_duration", "d_min"), ("reentry_max_accel", "accel_max")):
            if not getattr(self, name) > 0:
                raise ConfigError("must be > 0", key=f"controller.{yk}",
                                  value=getattr(self, name))



def default_joint_gains(robot: CableRobot, gains: SMCGains,
                        reference: Any | None = None) -> JointGains:
    r"""The joint feedback and re-entry settings of ``robot`` under the SMC ``gains``.

    * :math:`\omega_\theta = \min(\min_j \lambda_j,\ \omega_{L,\min}/\sqrt 6)`: the
      joint loop as fast as the winch surface it acts through (faster, the tension it
      commands outruns the winches and rings; slower, it corrects less), but no faster
      than the surface rule allows against the limb's lowest mode on its held cables
      anywhere along the motion (:func:`~mbcdr_pin.control.gains.limb_modes` at up to
      :data:`MODE_SAMPLES` postures of ``reference``, at home without one): the tension
      that accelerates the limb along the loop's response is then at most 1/6 of the
      stiffness force of the error (:func:`~mbcdr_pin.control.gains.model_gains`).
      Critically damped (:math:`\zeta = 1`). Where the cables hold the limb softly at
      some posture of the task (a weak direction of J_c), a loop at the surface's rate
      rings there: on ``tests/models/leg4_abduction.yaml``, where W is worst conditioned
      along the excursion, its lowest mode falls to 42 rad/s (68 at the start).
    * The re-entry lasts at least :math:`4/\min\lambda` (the surface settles to 2 % in
      four time constants: a transition shorter than that is not tracked, whatever the
      tensions allow), adds at most 100 rad/s² (m/s²) to the task's accelerations (a
      comfortable bound for a patient's limb), and keeps 5 % of the smallest tension range
      :math:`t_{\max} - t_{\min}` as margin for the tracking error.
    * A re-plan when the estimate is 5 mrad (5 mm) off the tracked reference, at most
      every 50 ms.
    """
    lam = float(np.min(gains.lam))
    if reference is None:
        postures = np.asarray(robot.home, float)[None, :]
    else:
        theta = np.asarray(reference.theta, float)
        postures = theta[np.unique(np.linspace(0, len(theta) - 1, MODE_SAMPLES).astype(int))]
    w_limb = min(float(limb_modes(robot, th)[0]) for th in postures)
    omega = min(lam, w_limb / math.sqrt(6.0)) if w_limb > 0.0 else lam
    span = float(np.min(np.asarray(robot.t_max, float) - np.asarray(robot.t_min, float)))
    return JointGains(omega=omega, zeta=1.0, margin=0.05 * span, d_min=4.0 / lam)


class ReentrySMC(SlidingModeController):
    """The SMC with estimation, load cells, joint feedback and re-entry (module docs).

    Args:
        robot, reference, gains, switching, stretch_compensation, tension_solver,
            coulomb_velocity: as :class:`SlidingModeController` (the corrected law).
        joint: :class:`JointGains`.
        estimator_iterations: the estimator's exact iterations when its quasi-Newton step
            is long (:class:`~mbcdr_pin.estimation.ForwardKinematicsEstimator`).

    Attributes:
        estimator: the estimator (its ``x`` holds the last estimate).
        reentries: the re-entries planned during the run.
    """

    name = "smc-reentry"
    uses_load_cells = True

    def __init__(self, robot: CableRobot, reference: Any, gains: SMCGains | None = None, *,
                 joint: JointGains | None = None, switching: str = "sat",
                 stretch_compensation: bool = True,
                 tension_solver: TensionSolver | None = None,
                 coulomb_velocity: float = COULOMB_VELOCITY,
                 estimator_iterations: int = 3, planner: str = "min-time") -> None:
        super().__init__(robot, reference, gains, switching=switching, law="corrected",
                         stretch_compensation=stretch_compensation,
                         tension_solver=tension_solver, coulomb_velocity=coulomb_velocity)
        self.joint = joint if joint is not None else default_joint_gains(robot, self.gains,
                                                                          reference)
        self.joint.check()
        if planner not in PLANNERS:
            raise ConfigError(f"must be one of {PLANNERS}", key="controller.reentry_planner",
                              value=planner)
        self.planner = planner
        n, m = self.n, self.m
        # the task's joint reference, one row per reference row (never re-planned)
        self._task = (np.asarray(reference.theta, float), np.asarray(reference.dtheta, float),
                      np.asarray(reference.ddtheta, float))
        # the tracked joint reference [theta_r, its rate through the estimator's filter]
        # and J_c^+ along it
        self._X_r = np.ascontiguousarray(np.hstack([self._task[0], self._task[1]]))
        # the dynamics along the reference for a fusing estimator (match_sensors): zeros
        # until the sensors are noisy
        self._Am = np.zeros((self.period, n, m))
        self._ba = np.zeros((self.period, n))
        self._noise: SensorNoise | None = None
        #: the feedforward cancels the planned tensions instead of the load cells' reading
        #: (noisy load cells, :meth:`match_sensors`)
        self.planned_feedforward = False
        self._acc = np.zeros(n)
        self._acc_prev = np.zeros(n)
        self._acc_mid = np.zeros(n)
        self._P = np.ascontiguousarray(np.linalg.pinv(self._W.transpose(0, 2, 1)))
        own = robot.clone()
        M0 = own.mass_matrix(self._task[0][0])
        w, z = self.joint.omega, self.joint.zeta
        self._G = np.ascontiguousarray(np.hstack([w * w * M0, 2.0 * z * w * M0]))
        self._plan_robot = own
        self._plan_data = own.model.createData()
        self._plan_solver = TensionSolver(n, m, self.solver.t_min, self.solver.t_max,
                                          objective=self.solver.objective,
                                          method=self.solver.method)
        # during a re-entry the tick's solve keeps a share of the margin from the box (the
        # tracking error's); on the task it uses the box the task's tensions were planned
        # in, so that it gives them back exactly (min_norm plans on t_min)
        allow = TRACKING_SHARE * self.joint.margin
        lo, hi = self.solver.t_min + allow, self.solver.t_max - allow
        self._tick_solver = TensionSolver(n, m, lo, hi, objective=self.solver.objective,
                                          method=self.solver.method) \
            if allow > 0 and np.all(lo < hi) else self.solver
        self._tension_accel = tension_accel_limit(robot, self.solver.t_max)
        #: [whether the open window is a re-plan's] (the filters' start-up is not)
        self._replanned = [False]
        self.estimator_iterations = int(estimator_iterations)
        self.estimator = ForwardKinematicsEstimator(robot, self.dt, None,
                                                    max_iter=self.estimator_iterations)
        # our own T_d buffer: the law's tension slot holds the load cells' readings
        self.T_d = np.zeros(m)
        self._ex = np.zeros(2 * n)
        self._dU = np.zeros(n)
        self._trigger2 = self.joint.trigger ** 2
        self._sat = self.switching == "sat"
        self._C = self._pack_fused(self._q_ref, self.T_plan, self._dq_d_est_plan,
                                   self._ddq_d, self._dq_d)
        self._build_fused()
        self._min_gap = max(1, int(round(self.joint.min_interval / self.dt)))
        self._last_plan = -self._min_gap
        self._request = False
        self.reentries: list[Reentry | ShapedReentry] = []
        #: per re-entry: the planner used and, after a fallback, why (for the events)
        self.plan_notes: list[dict[str, Any]] = []
        #: per re-entry: the wall time its planning took [s] (for :meth:`describe`)
        self.plan_walls: list[float] = []
        #: the joint speeds a re-entry stays under (n,) (the supervisor sets 0.8 of its
        #: limits), or None
        self.speed_limit: np.ndarray | None = None
        #: called with the first re-planned tick after each splice (the supervisor)
        self.replan_listeners: list[Callable[[int], None]] = []

    # ----------------------------------------------------------------------------------
    _TABLES = (*SlidingModeController._TABLES, "_X_r", "_P", "_C", "_Am", "_ba")

    def match_sensors(self, noise: SensorNoise) -> None:
        """Noisy sensors: the estimator fuses the dynamics (a Kalman filter, :mod:`mbcdr_pin.
        estimation.noise`) from the next :meth:`match_rate_filter` on."""
        self._noise = noise

    def _dynamics_rows(self, theta: np.ndarray, dtheta: np.ndarray,
                       W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r"""Per row: :math:`M^{-1}W` (rows, n, m) and :math:`M^{-1}(\tau_p - N)` (rows,
        n), so that the measured tensions give the joint acceleration
        :math:`a = M^{-1}(W T_{meas} + \tau_p - N)` (eqs. 12, 16) by one product."""
        own = self._plan_robot
        Am = np.empty((theta.shape[0], self.n, self.m))
        ba = np.empty((theta.shape[0], self.n))
        for i in range(theta.shape[0]):
            M = own.mass_matrix(theta[i])
            rhs = np.column_stack([W[i], own.passive_torque(theta[i], dtheta[i])
                                   - own.nonlinear_effects(theta[i], dtheta[i])])
            sol = np.linalg.solve(M, rhs)
            Am[i], ba[i] = sol[:, :self.m], sol[:, self.m]
        return Am, ba

    def match_rate_filter(self, dt: float, cutoff_hz: float | None) -> None:
        super().match_rate_filter(dt, cutoff_hz)
        self.estimator = ForwardKinematicsEstimator(self.robot, dt, cutoff_hz,
                                                    max_iter=self.estimator_iterations)
        n, P = self.n, self.period
        noise = self._noise
        if noise is not None and not noise.ideal:
            th, dth = self._task[0], self._task[1]
            self._Am[:P], self._ba[:P] = self._dynamics_rows(th, dth, self._W[:P])
            own = self._plan_robot
            g = np.linalg.solve(own.mass_matrix(th[0]), own.gravity_torque(th[0]))
            w = self.robot.winch
            self.estimator.use_kalman(kalman_gain(
                noise, dt=dt, pinv=self._P[0], accel_map=self._Am[0], gravity_accel=g,
                r=w.r, k=self.robot.stiffness, c=self.robot.damping))
            # the filter has no lag: the joint rate error uses the reference's own rate
            self._X_r[:P, n:] = dth
        else:
            # the estimator's rate filter along theta_r: the joint rate error is then the
            # filter applied to the true one (no lag bias, as Controller.match_rate_filter
            # does for the winches)
            self._X_r[:P, n:] = self._filtered_table(self._task[0], self._task[1][0],
                                                     self.estimator.alpha)
        self.planned_feedforward = noise is not None and noise.load_cell_var > 0.0
        self._build_fused()
        self._C[:P] = self._pack_fused(self._q_ref[:P], self.T_plan[:P],
                                       self._dq_d_est_plan[:P], self._ddq_d[:P],
                                       self._dq_d[:P])

    def _settle_ticks(self) -> int:
        return max(super()._settle_ticks(), settle_ticks(self.estimator.alpha))

    def _window_capacity(self) -> int:
        # the longest re-entry the planner tries, and the filters' settling after it
        return super()._window_capacity() + int(math.ceil(D_MAX / self.dt)) + 2

    def _window_rates(self, win: dict[str, np.ndarray], ticks: np.ndarray,
                      rates0: dict[str, np.ndarray]) -> None:
        super()._window_rates(win, ticks, rates0)
        n, X = self.n, win["_X_r"]
        if self.estimator.kalman is None:
            rate0 = rates0.get("joint", self._task[1][ticks[0] % self.period])
            X[:, n:] = filtered_rates(X[:, :n], rate0, self.estimator.alpha, self.dt,
                                      np.empty((X.shape[0], n)))
        win["_C"] = self._pack_fused(win["_q_ref"], win["T_plan"], win["_dq_d_est_plan"],
                                     win["_ddq_d"], win["_dq_d"])

    def _tables_changed(self) -> None:
        super()._tables_changed()
        self._tick = self._make_tick()

    def reset(self) -> None:
        super().reset()                       # the window of a re-plan is closed
        self._tick_solver.reset()
        self.reentries = []
        self.plan_notes = []
        self.plan_walls = []
        self._replanned[0] = False
        self._B[:] = 0.0
        self._last_plan = -self._min_gap
        self._request = False

    def start(self, q_meas: np.ndarray, dq_est: np.ndarray, T_meas: np.ndarray) -> None:
        """Find the posture from the first readings; re-enter if it is off the task."""
        self.estimator.initialise(q_meas, dq_est, T_meas, self._task[0][0])
        e = self._X_r[self.row(0), :self.n] - self.estimator.theta
        if float(e @ e) > START_TRIGGER ** 2:
            self._replan(0, T_meas, dq_est)
        j = self.row(0)
        np.matmul(self._Am[j], T_meas, out=self._acc_prev)
        self._acc_prev += self._ba[j]

    def reenter(self) -> None:
        """Re-plan at the next tick (after a pause: the state is wherever it stopped)."""
        self._request = True

    def events(self) -> list[dict[str, Any]]:
        return [{"kind": "reentry", **r.describe(), **note}
                for r, note in zip(self.reentries, self.plan_notes, strict=True)]

    # ----------------------------------------------------------------------------------
    def _desired(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The task's joint reference at tick times (nearest tick, held past the end)."""
        k = np.clip(np.rint((np.asarray(t, float) - self._t0) / self.dt).astype(int), 0,
                    self.n_ticks - 1) % self.period
        return self._task[0][k], self._task[1][k], self._task[2][k]

    def _replan(self, k: int, T_meas: np.ndarray, dq_est: np.ndarray) -> None:
        """Plan a re-entry from the estimate at tick k and splice it in (module docs)."""
        est = self.estimator
        th0, dth0 = est.theta.copy(), est.dtheta.copy()
        own, data = self._plan_robot, self._plan_data
        # the acceleration the measured tensions give, M^-1 (J_c^T T + tau_p - N) (eqs. 12,
        # 16; tau_p: the passive moments the controller knows)
        Jc = own.update(th0).J_c
        ddth0 = pin.aba(own.model, data, th0, dth0,
                        Jc.T @ T_meas + own.passive_torque(th0, dth0))
        t0 = self._t0 + k * self.dt
        wall0 = time.perf_counter()
        quintic = plan_reentry(own, self._desired, t0, th0, dth0, ddth0,
                               margin=self.joint.margin, d_min=self.joint.d_min, dt=self.dt,
                               accel_max=self.joint.accel_max, speed_max=self.speed_limit)
        plan: Reentry | ShapedReentry = quintic
        note: dict[str, Any] = {"planner": "quintic"}
        if self.planner == "min-time":
            if k > 0:
                # a plan takes far longer than the 1 ms tick: during the run it would be
                # late, so the quintic (planned within the tick budget of the old
                # planner) is kept, and the events say so
                note["fallback"] = "min-time plan would be late (the run is under way)"
            elif not quintic.feasible:
                note["fallback"] = "no tension-feasible quintic to start the search from"
            else:
                try:
                    shaped = plan_min_time(
                        own, self._desired, t0, th0, dth0, ddth0, margin=self.joint.margin,
                        dt=self.dt, d_max=quintic.duration,
                        accel_max=ACCEL_SHARE * self.joint.accel_max,
                        speed_max=self.speed_limit, T0=T_meas,
                        tension_accel=self._tension_accel)
                except (ValueError, np.linalg.LinAlgError) as exc:  # a failed plan
                    shaped = None
                    note["fallback"] = f"min-time plan failed: {exc}"
                if shaped is not None:
                    plan, note = shaped, {"planner": "min-time"}
                else:
                    note.setdefault("fallback", "min-time plan found nothing shorter than "
                                    "the quintic that passes the exact check")
        # the wall time is not part of the event (a run repeated is the same run)
        self.plan_walls.append(time.perf_counter() - wall0)
        self.reentries.append(plan)
        self.plan_notes.append(note)
        self._last_plan = k
        steps = int(round(plan.duration / self.dt))
        k1 = min(self.n_ticks, k + steps + 1)
        t = self._t0 + np.arange(k, k1) * self.dt
        th_d, dth_d, ddth_d = self._desired(t)
        e, de, dde = plan.offset(t)
        ref = reference_from_samples(own, t, th_d + e, dth_d + de, ddth_d + dde)
        solver = self._plan_solver
        solver.reset()
        T = np.empty((k1 - k, self.m))
        status = np.zeros(k1 - k, dtype=np.int8)
        for i in range(k1 - k):
            res = solver.solve(ref.W[i], ref.U[i])
            T[i] = res.T
            status[i] = 0 if res.status == "optimal" else 1
        q_r, dq_r = self._damping_lead(ref.q, ref.dq, T)
        splice = {"_W": ref.W, "_U": ref.U, "_q_ref": q_r, "_dq_ref": dq_r,
                  "_ddq_ref": ref.ddq, "T_plan": T, "plan_status": status,
                  "_X_r": np.hstack([ref.theta, ref.dtheta]),
                  "_P": np.linalg.pinv(ref.W.transpose(0, 2, 1))}
        if self.estimator.kalman is not None:
            splice["_Am"], splice["_ba"] = self._dynamics_rows(ref.theta, ref.dtheta, ref.W)
        # the rates follow in the window: the stretch's from the splice, the matched
        # filters' from the estimate's and the encoders' rates
        self._open_window(k, k1, splice, {"winch": dq_est, "joint": dth0})
        self._replanned[0] = True
        for listener in self.replan_listeners:
            listener(k)

    def _damping_lead(self, q: np.ndarray, dq: np.ndarray,
                      T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r"""A re-plan's winch angles and rates with the cables' damping (copies).

        The plant's cable pulls with :math:`T = k\delta + c\dot\delta`
        (:mod:`mbcdr_pin.sim.plant`), so a tension that changes at :math:`\dot T` needs
        the stretch :math:`\delta = (T - \tau_c\dot T)/k`, :math:`\tau_c = c/k`, to
        first order, not :math:`T/k`: the winch pays out :math:`\tau_c\dot T/(kr)` more
        (and its rate :math:`\tau_c\ddot T/(kr)` more), by differences of the
        re-planned tensions. A re-entry changes its tensions on its own time scale, far
        faster than the task's, where this matters; the task's rows do not get it.
        The acceleration's share, :math:`\tau_c\dddot T/(kr)`, is left out: the third
        difference of the planned tensions amplifies their kinks where a bound becomes
        active."""
        c = np.asarray(self.robot.damping, float) / self.stiffness * self._inv_kr
        if not self.stretch_compensation or T.shape[0] < 3 or not np.any(c > 0):
            return q.copy(), dq.copy()
        d1 = np.gradient(T, self.dt, axis=0, edge_order=2)
        d2 = np.gradient(d1, self.dt, axis=0, edge_order=2)
        return q + c * d1, dq + c * d2

    # ----------------------------------------------------------------------------------
    def tick(self, k: int, t: float, q_meas: np.ndarray, dq_est: np.ndarray,
             T_meas: np.ndarray | None = None) -> np.ndarray:
        """Estimate, re-plan if off, joint feedback through the QP, then the SMC law."""
        if T_meas is None:
            raise ConfigError("this controller needs the load cells' readings",
                              key="controller", value=self.name)
        return self._tick(k, q_meas, dq_est, T_meas)

    def _make_tick(self) -> Callable[[int, np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
        """:meth:`tick`'s body as a closure over the buffers (an attribute lookup costs
        about 40 ns; the tick has about forty). Rebuilt whenever a buffer is replaced
        (:meth:`_build_fused`); the arrays a re-plan changes are changed in place."""
        n = self.n
        est_update = self.estimator.update
        fuse = self.estimator.kalman is not None
        mul, copyto = np.multiply, np.copyto
        planned_ff = self.planned_feedforward
        Am, ba, acc, acc_prev, acc_mid = self._Am, self._ba, self._acc, self._acc_prev, \
            self._acc_mid
        X_r, P, ex, G, dU, U_r, W_r = self._X_r, self._P, self._ex, self._G, self._dU, \
            self._U, self._W
        eth = ex[:n]
        solve_into = self.solver.solve_into
        narrow_into, replanned = self._tick_solver.solve_into, self._replanned
        T_d, C, B_prev, z, L, B = self.T_d, self._C, self._B_prev, self._z, self._L, self._B
        sw, th, A, B_law, tau, s = self._B_sw, self._B_th, self._A, self._B_law, self.tau, \
            self.s
        sat, trigger2 = self._sat, self._trigger2
        sub, matmul, add, concat = np.subtract, np.matmul, np.add, np.concatenate
        minimum, maximum, sign, tanh = np.minimum, np.maximum, np.sign, np.tanh
        win, R = self._win, self.period
        # the compiled form of finish (tick_kernel), with the closed-form tension solve
        packed = getattr(self, "_kernel", None)
        kernel, KB, KI = (None, None, None) if packed is None else packed

        def tick(k: int, q_meas: np.ndarray, dq_est: np.ndarray,
                 T_meas: np.ndarray) -> np.ndarray:
            a = win[0]
            j = k - a + R if a <= k < win[1] else k % R        # the tick's row (self.row)
            if fuse:
                # the acceleration the load cells give, averaged over the sample
                matmul(Am[j], T_meas, out=acc)
                add(acc, ba[j], out=acc)
                add(acc, acc_prev, out=acc_mid)
                mul(acc_mid, 0.5, out=acc_mid)
                copyto(acc_prev, acc)
                x = est_update(q_meas, dq_est, T_meas, P[j], acc_mid)
            else:
                x = est_update(q_meas, dq_est, T_meas, P[j])
            sub(X_r[j], x, out=ex)
            if self._request or (eth.dot(eth) > trigger2
                                 and k - self._last_plan >= self._min_gap):
                self._request = False
                self._replan(k, T_meas, dq_est)
                # the re-plan opened a window (and may have reallocated the tables)
                return self._finish(self.row(k), q_meas, dq_est, T_meas, x)
            return finish(j, q_meas, dq_est, T_meas, x)

        def finish(j: int, q_meas: np.ndarray, dq_est: np.ndarray, T_meas: np.ndarray,
                   x: np.ndarray) -> np.ndarray:
            """The tick after the estimate, at table row j."""
            # the kernel is today's tick: not in a re-entry's narrowed box, nor with the
            # planned feedforward of noisy load cells (both stay in numpy below)
            if kernel is not None and not planned_ff and not (j >= R and replanned[0]) \
                    and kernel(j, q_meas, dq_est, T_meas, x, X_r, U_r, W_r, C, KB, KI,
                               sat) == 0:
                self.status = 0
                return tau
            sub(X_r[j], x, out=ex)
            matmul(G, ex, out=dU)
            add(dU, U_r[j], out=dU)                             # U_r + K e + D de
            # eq. (20), corrected; in a window (a re-entry) in the narrowed box
            solve = narrow_into if j >= R and replanned[0] else solve_into
            self.status = 0 if solve(W_r[j], dU, T_d) else 1
            if planned_ff:
                # noisy load cells: the feedforward cancels the planned tensions, as the
                # paper's law does (module docs, item 4)
                concat((q_meas, dq_est, T_d, T_d, C[j], B_prev), out=z)
            else:
                concat((q_meas, dq_est, T_meas, T_d, C[j], B_prev), out=z)
            matmul(L, z, out=B)                                 # every linear term (docs)
            if sat:
                minimum(sw, 1.0, out=sw)                        # sat(s / phi)
                maximum(sw, -1.0, out=sw)
            else:
                sign(s, out=sw)                                 # eq. (27)
            tanh(th, out=th)                                    # eq. (11), smoothed sign
            return matmul(A, B_law, out=tau)                    # eqs. (25), (28), -R T_meas

        self._finish = finish
        return tick

    # ----------------------------------------------------------------------------------
    def _build_fused(self) -> None:
        r"""The matrix L of the tick's linear part: with
        :math:`z = [q, \hat{\dot q}, T_{meas}, T_d, q_{ref,k}, T_{plan,k}/(kr),
        \hat{\dot q}_{d,k}, \ddot q_{d,k}, \dot q_{d,k}, \delta_{k-1}, v_{k-1}]`,
        :math:`L z` gives the law's vector :math:`[\ddot q_d, \dot e, s/\varphi, s,
        \dot q/v_s, \dot q, T_{meas}]` and :math:`[e, q_d, \dot q_d, \hat{\dot q}_d,
        \delta_k, v_k]`, where :math:`\delta = (T_{plan} - T_d)/(kr)` is the joint
        feedback's share of :math:`q_d` (:math:`q_d = q_{ref} - T_d/(kr)`) and
        :math:`v_k = (1-\alpha) v_{k-1} + (\alpha/\Delta t)(\delta_k - \delta_{k-1})`
        its rate through the encoders' filter, added to the planned
        :math:`\hat{\dot q}_d` (the winches follow the feedback without the surface's
        lag :math:`1/\lambda`)."""
        m = self.m
        a = self.estimator.alpha
        g = a / self.dt
        ikr = self._inv_kr
        lam = self._lam
        iphi = self._inv_phi
        Q, DQ, TM, TD, QR, TP, PE, DDQ, DQD, DP, VP = range(11)          # z blocks
        ddq, de, sw, s_, th, dq, T, e, qd, dqd, dqe, dn, vn = range(13)   # output blocks
        L = np.zeros((13 * m, 11 * m))
        eye = np.ones(m)

        def put(row: int, col: int, coef: np.ndarray | float) -> None:
            blk = L[row * m:(row + 1) * m, col * m:(col + 1) * m]
            blk[np.diag_indices(m)] += np.broadcast_to(coef, (m,))

        put(ddq, DDQ, eye)
        put(th, DQ, eye * self._inv_vs)
        put(dq, DQ, eye)
        put(T, TM, eye)
        put(dqd, DQD, eye)
        # delta_k = Tp/(kr) - T_d/(kr);  v_k = (1-a) v + g (delta_k - delta_{k-1})
        put(dn, TP, eye)
        put(dn, TD, -ikr)
        for row, c in ((vn, 1.0), (dqe, 1.0)):
            put(row, VP, c * (1.0 - a))
            put(row, TP, c * g)
            put(row, TD, -c * g * ikr)
            put(row, DP, -c * g)
        put(dqe, PE, eye)                                   # dq_d_est = pe + v_k
        # e = q - q_ref + T_d/(kr);  q_d = q_ref - T_d/(kr)
        put(e, Q, eye)
        put(e, QR, -eye)
        put(e, TD, ikr)
        put(qd, QR, eye)
        put(qd, TD, -ikr)
        # de = dq_est - dq_d_est;  s = de + lambda e;  s / phi
        L[de * m:(de + 1) * m] = -L[dqe * m:(dqe + 1) * m]
        put(de, DQ, eye)
        L[s_ * m:(s_ + 1) * m] = L[de * m:(de + 1) * m] + lam[:, None] * L[e * m:(e + 1) * m]
        L[sw * m:(sw + 1) * m] = iphi[:, None] * L[s_ * m:(s_ + 1) * m]
        self._L = L
        self._z = np.zeros(11 * m)
        B = self._B = np.zeros(13 * m)
        self._B_law = B[:7 * m]
        self._B_sw, self._B_th = B[sw * m:(sw + 1) * m], B[th * m:(th + 1) * m]
        self._B_prev = B[dn * m:]
        self.ddq_d = B[:m]
        self.s = B[s_ * m:(s_ + 1) * m]
        self.e = B[e * m:(e + 1) * m]
        self.q_d = B[qd * m:(qd + 1) * m]
        self.dq_d = B[dqd * m:(dqd + 1) * m]
        self.dq_d_est = B[dqe * m:(dqe + 1) * m]
        self._pack_kernel()
        self._tick = self._make_tick()

    def _pack_kernel(self) -> None:
        """The compiled tick's buffers in one array (tick_kernel.pack), when the tension
        solve is the compiled closed form: the tick's own buffers become its views."""
        cst = getattr(self.solver, "kernel_constants", None)
        self._kernel: tuple[Any, np.ndarray, np.ndarray] | None = None
        if cst is None or not getattr(self.solver, "_use_closed_form", False):
            return
        compiled = tick_kernel.compiled()
        if compiled is None:
            return
        m = self.m
        K, KI, v = tick_kernel.pack({"G": self._G, "L": self._L, "A": self._A, "cst": cst,
                                     "ex": self._ex, "dU": self._dU, "T_d": self.T_d,
                                     "z": self._z, "B": self._B, "tau": self.tau})
        self._kernel = (compiled["reentry_finish_packed"], K, KI)
        self._ex, self._dU, self.T_d, self._z, self.tau = v["ex"], v["dU"], v["T_d"], \
            v["z"], v["tau"]
        B = self._B = v["B"]
        # the views of B, as above
        self._B_law = B[:7 * m]
        self._B_sw, self._B_th = B[2 * m:3 * m], B[4 * m:5 * m]
        self._B_prev = B[11 * m:]
        self.ddq_d = B[:m]
        self.s = B[3 * m:4 * m]
        self.e = B[7 * m:8 * m]
        self.q_d = B[8 * m:9 * m]
        self.dq_d = B[9 * m:10 * m]
        self.dq_d_est = B[10 * m:11 * m]

    def _pack_fused(self, q_ref: np.ndarray, T_plan: np.ndarray, dq_d_est: np.ndarray,
                    ddq_d: np.ndarray, dq_d: np.ndarray) -> np.ndarray:
        """The per-tick inputs of L, one row per table row."""
        return np.hstack([q_ref, T_plan * self._inv_kr, dq_d_est, ddq_d, dq_d])

    def describe(self) -> dict[str, Any]:
        d = super().describe()
        est = self.estimator.describe()
        d.update({"joint": self.joint.as_dict(), "estimator": est,
                  "reentry_planner": self.planner,
                  "reentry_plan_wall_s": list(self.plan_walls),
                  "load_cell_feedforward": True, "replans": True})
        return d
