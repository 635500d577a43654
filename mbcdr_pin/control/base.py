r"""The controller base class and the feedforward shared by every winch-space controller.

Every controller sees only the winch encoders (``q_meas``, ``dq_est``) and the reference.
The base class owns the feedforward that all of them share (eqs. 7-9, 20, 28):

* **Planned tensions** :math:`T_d`: at each tick k, the :class:`~mbcdr_pin.tension.
  TensionSolver` distributes the reference's joint torques over the cables,
  :math:`W_d T_d = U_d` with :math:`t_{\min} \le T_d \le t_{\max}` (eq. 20 corrected,
  ``W = J_c^T``), warm-started from the previous tick. That is the paper's feedforward
  (eq. 28). The solve never raises; an infeasible tick is recorded (``status = 1``) and
  uses the admissible tensions of least violation.

  The default objective is ``mid_range`` (:math:`\min\|T - (t_{\min}+t_{\max})/2\|^2`),
  not the paper's ``min_norm`` (:math:`\min T^T T`). With elastic cables a planned
  tension is also a planned stretch, :math:`T_d/k`: at t_min = 10 N and k = 5e4 N/m the
  least-norm plan leaves one cable 0.2 mm from slack, and any transient error of that
  size slackens it (the README compares the two objectives on the leg's scenarios). The
  price is higher tensions and motor torques. ``objective`` in the YAML's
  ``controller:`` section selects ``min_norm``.
* **Stretch compensation** (``stretch_compensation=True``, the default): the plant's
  cables are elastic, so to hold the tension :math:`T_d` with the leg on its reference,
  the winch must pay out *less* than :math:`\rho_d - \rho_0` by the stretch
  :math:`T_d / k`:

  .. math::
      q_d = R^{-1}(\rho_d - T_d / k - \rho_0), \qquad
      \dot q_d = R^{-1}(\dot\rho_d - \dot T_d / k), \qquad
      \ddot q_d = R^{-1}(\ddot\rho_d - \ddot T_d / k).

  :math:`q_d` uses the tick's own :math:`T_d`. Its rates use :math:`\dot T_d,
  \ddot T_d` of the tensions planned once along the whole reference (the same solver
  settings) by second-order central differences (``numpy.gradient``) at the reference's
  sample times. A spline through a QP solution would ring at the active-set changes,
  where :math:`\dot T_d` jumps. The rates matter: on the sliding surface a rate error
  :math:`\delta\dot q` leaves a position error :math:`\delta\dot q / \lambda`. With
  ``stretch_compensation=False``, :math:`q_d = R^{-1}(\rho_d - \rho_0)` (eq. 7) and
  the leg sags by about :math:`T_d / (k J_c)` off its reference.
* **Winch feedforward**: :math:`I_m\ddot q_d + f(\dot q) - R T_d` (eqs. 10, 25 with the
  sign decision of :mod:`mbcdr_pin.sim.plant`: the tension unwinds the drum, so the motor
  holds it with :math:`-R T_d`). The friction :math:`f` is the model of eq. (11) with
  the smoothed sign that the plant uses (``coulomb_velocity``), evaluated at the
  estimated rate.

Subclasses implement :meth:`Controller.tick`. It writes into and returns one
preallocated torque array, and allocates nothing of its own; the tension solver returns
a small result object per solve. After each tick the buffers ``s``, ``e``, ``T_d``,
``q_d``, ``dq_d`` and ``status`` hold what the :class:`~mbcdr_pin.sim.result.Result`
records.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np

from ..exceptions import ConfigError
from ..model.robot import CableRobot
from ..model.winch import COULOMB_VELOCITY
from ..tension import TensionSolver
from .rate_filter import RateFilter, filtered_rates

__all__ = ["Controller"]

_REFERENCE_FIELDS = ("t", "theta", "q", "dq", "ddq", "rho", "U", "W")


class Controller(ABC):
    """A winch-space controller fed by the encoders and a sampled reference.

    Args:
        robot: the controller's model of the robot (nominal masses, winches, cables).
        reference: a :class:`~mbcdr_pin.plan.reference.Reference` sampled at the controller
            ticks: sample k is used at tick k.
        stretch_compensation: build q_d from :math:`\\rho_d - T_d/k` (module docs).
        tension_solver: the solver of eq. (20) (default: ``mid_range``, ``auto``, i.e. the
            exact closed form when m - n = 1, with the robot's bounds).
        coulomb_velocity: v_s of the friction model's smoothed sign [rad/s].

    Attributes:
        name: a short name (``"smc"``, ``"pd"``).
        tau: the last torque (m,) [N m] (before the plant's saturation).
        e: winch-angle error ``q_meas - q_d`` (m,) [rad].
        s: sliding variable ``de + lambda e`` (m,) [rad/s] (zeros for controllers
            without one).
        T_d: planned tensions (m,) [N].
        q_d, dq_d, ddq_d: the (compensated) winch reference at the tick (m,).
        dq_d_est: the reference rate the error rate is formed with: ``dq_d``, or after
            :meth:`match_rate_filter` the encoders' filter applied to q_d.
        status: 0 when the tick's tension QP was feasible, 1 when not.
        T_plan: the tensions planned once along the whole reference (K, m) [N] (for the
            rates of the stretch compensation and for :meth:`desired`).
        plan_status: 0 or 1 per reference sample for T_plan (K,).
    """

    name = "controller"

    def __init__(self, robot: CableRobot, reference: Any, *, stretch_compensation: bool = True,
                 tension_solver: TensionSolver | None = None,
                 coulomb_velocity: float = COULOMB_VELOCITY) -> None:
        for f in _REFERENCE_FIELDS:
            if not hasattr(reference, f):
                raise ConfigError(f"the reference has no '{f}' array", key="reference")
        n, m = robot.n_dof, robot.n_cables
        K = int(np.asarray(reference.t).size)
        if K < 1:
            raise ConfigError("the reference is empty", key="reference")
        shapes = {"q": (K, m), "dq": (K, m), "ddq": (K, m), "rho": (K, m), "U": (K, n),
                  "W": (K, n, m)}
        for f, shape in shapes.items():
            if np.shape(getattr(reference, f)) != shape:
                raise ConfigError(f"reference.{f} must have shape {shape}", key="reference",
                                  value=np.shape(getattr(reference, f)))
        if not coulomb_velocity > 0:
            raise ConfigError("must be > 0 [rad/s]", key="coulomb_velocity",
                              value=coulomb_velocity)
        self.robot = robot
        self.reference = reference
        self.n, self.m, self.n_ticks = n, m, K
        self.stretch_compensation = bool(stretch_compensation)
        w = robot.winch
        self.r = np.array(w.r, dtype=float)
        self.inertia = np.array(w.inertia, dtype=float)
        self.coulomb = np.array(w.coulomb, dtype=float)
        self.viscous = np.array(w.viscous, dtype=float)
        self.stiffness = np.array(robot.stiffness, dtype=float)
        self.coulomb_velocity = float(coulomb_velocity)
        self._inv_vs = 1.0 / self.coulomb_velocity
        self.solver = tension_solver if tension_solver is not None else TensionSolver(
            n, m, robot.t_min, robot.t_max, objective="mid_range", method="auto")

        # Reference arrays: the controller's own contiguous copies (a controller that
        # re-plans may overwrite a window of them; views per tick cost ~0.1 us each).
        self._W = np.array(reference.W, dtype=float, order="C")
        self._U = np.array(reference.U, dtype=float, order="C")
        self._q_ref = np.array(reference.q, dtype=float, order="C")
        self._dq_ref = np.array(reference.dq, dtype=float, order="C")
        self._ddq_ref = np.array(reference.ddq, dtype=float, order="C")
        self._inv_kr = 1.0 / (self.stiffness * self.r)
        self._t = np.asarray(reference.t, dtype=float)
        self.T_plan, self.plan_status = self._plan_tensions()
        self._dq_d = np.empty((K, m))
        self._ddq_d = np.empty((K, m))
        self._dT_plan = np.zeros((K, m))
        self._compensated_rates(0, K)
        #: the task's own winch reference (K, m) [rad], never re-planned: convergence is
        #: measured against it, whatever a controller tracks
        self.q_task = self._q_plan().copy()

        # Recorded buffers.
        self.tau = np.zeros(m)
        self.e = np.zeros(m)
        self.s = np.zeros(m)
        self.T_d = np.zeros(m)
        self.q_d = np.zeros(m)
        self.dq_d = np.zeros(m)
        self.ddq_d = np.zeros(m)
        self.status = 0
        self._tmp = np.zeros(m)
        self._rate_filter: RateFilter | None = None
        self._dq_d_est_plan = self._dq_d
        self.dq_d_est = np.zeros(m)        # the reference rate the error rate uses

    def match_rate_filter(self, dt: float, cutoff_hz: float | None) -> None:
        r"""Run the encoders' rate filter on q_d too (:class:`~mbcdr_pin.control.
        rate_filter.RateFilter`).

        Then the error rate is :math:`\hat{\dot q} - \hat{\dot q}_d`, the encoders' filter
        applied to :math:`\dot e`: delayed, but without the bias :math:`\ddot q_d\,
        t_{lag}` that comparing a filtered rate with the exact :math:`\dot q_d` leaves.
        :func:`~mbcdr_pin.sim.loop.simulate` calls it with the encoder's settings.
        """
        # q_d depends on the tick's T_d, which equals the planned T_d (same solver
        # settings, the solve is exact): so the filtered rate is computed here, once,
        # along the planned q_d, exactly as the filter would run tick by tick.
        self._rate_filter = RateFilter(self.m, dt, cutoff_hz)
        self._dq_d_est_plan = np.empty((self.n_ticks, self.m))
        self._filter_plan_rates(0, self._dq_d[0])

    def _filter_plan_rates(self, k0: int, rate0: np.ndarray) -> None:
        """The matched filter's output along the planned q_d from tick k0 on, starting
        from the rate rate0 at k0 (a re-planned reference starts from the state)."""
        rf = self._rate_filter
        if rf is None:
            return                          # dq_d_est_plan is dq_d itself
        if self.stretch_compensation:
            q_plan = self._q_ref[k0:] - self.T_plan[k0:] * self._inv_kr
        else:
            q_plan = self._q_ref[k0:]
        filtered_rates(q_plan, rate0, rf.alpha, rf.dt, self._dq_d_est_plan[k0:])

    # ----------------------------------------------------------------------------------
    def _plan_tensions(self) -> tuple[np.ndarray, np.ndarray]:
        """T_d along the whole reference (a separate solver with the same settings)."""
        s = self.solver
        plan = TensionSolver(self.n, self.m, s.t_min, s.t_max, objective=s.objective,
                             method=s.method)
        T = np.empty((self.n_ticks, self.m))
        status = np.zeros(self.n_ticks, dtype=np.int8)
        for k in range(self.n_ticks):
            res = plan.solve(self._W[k], self._U[k])
            T[k] = res.T
            status[k] = 0 if res.status == "optimal" else 1
        return T, status

    def _q_plan(self) -> np.ndarray:
        """q_d along the whole reference with the planned tensions (K, m) [rad]."""
        if self.stretch_compensation:
            return self._q_ref - self.T_plan * self._inv_kr
        return self._q_ref.copy()

    def _compensated_rates(self, a: int, b: int) -> None:
        r"""dq_d, ddq_d on ticks [a, b): the reference's winch rates minus the rates of
        the stretch, :math:`\dot T_d / (k r)`, :math:`\ddot T_d / (k r)`, by
        second-order differences of T_plan (``numpy.gradient``). The differences span
        [a, b + 4), one-sided at a: a splice at a (a re-planned window) is not
        differenced across, and inside the run the values equal a whole-run gradient."""
        K = self.n_ticks
        b = min(b, K)
        hi = min(K, b + 4)
        if not self.stretch_compensation or hi - a < 3:
            self._dq_d[a:b] = self._dq_ref[a:b]
            self._ddq_d[a:b] = self._ddq_ref[a:b]
            return
        t = self._t[a:hi]
        dT = np.gradient(self.T_plan[a:hi], t, axis=0, edge_order=2)
        ddT = np.gradient(dT, t, axis=0, edge_order=2)
        n = b - a
        self._dT_plan[a:b] = dT[:n]
        self._dq_d[a:b] = self._dq_ref[a:b] - dT[:n] * self._inv_kr
        self._ddq_d[a:b] = self._ddq_ref[a:b] - ddT[:n] * self._inv_kr

    def desired(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The planned winch reference at sample k: (q_d, dq_d, T_plan) (copies)."""
        q = self._q_ref[k] - (self.T_plan[k] * self._inv_kr if self.stretch_compensation
                              else 0.0)
        return np.array(q, dtype=float), self._dq_d[k].copy(), self.T_plan[k].copy()

    def start(self, q_meas: np.ndarray, dq_est: np.ndarray,  # noqa: B027 (a hook)
              T_meas: np.ndarray) -> None:
        """The run begins: the first sensor readings (a controller that estimates the
        state starts its estimate here). Default: nothing."""

    def events(self) -> list[dict[str, Any]]:
        """What the controller decided during the run (re-entries, ...), for the Result."""
        return []

    def reset(self) -> None:
        """Forget the previous run: warm starts and buffers."""
        self.solver.reset()
        for b in (self.tau, self.e, self.s, self.T_d, self.q_d, self.dq_d, self.ddq_d):
            b[:] = 0.0
        self.status = 0

    def _feedforward(self, k: int) -> None:
        """Fill T_d (tension QP at tick k), q_d, dq_d, ddq_d and status."""
        res = self.solver.solve(self._W[k], self._U[k])          # eq. (20), corrected
        T_d = self.T_d
        np.copyto(T_d, res.T)
        self.status = 0 if res.status == "optimal" else 1
        q_d = self.q_d
        if self.stretch_compensation:
            np.multiply(T_d, self._inv_kr, out=q_d)
            np.subtract(self._q_ref[k], q_d, out=q_d)             # R^-1 (rho_d - T_d/k - rho0)
        else:
            np.copyto(q_d, self._q_ref[k])                        # eq. (7)
        np.copyto(self.dq_d, self._dq_d[k])
        np.copyto(self.ddq_d, self._ddq_d[k])
        np.copyto(self.dq_d_est, self._dq_d_est_plan[k])

    def friction(self, dq: np.ndarray, out: np.ndarray) -> np.ndarray:
        """The friction model f(dq) of eq. (11) with the smoothed sign [N m]."""
        tmp = self._tmp
        np.multiply(dq, self._inv_vs, out=tmp)
        np.tanh(tmp, out=tmp)
        np.multiply(tmp, self.coulomb, out=out)
        np.multiply(dq, self.viscous, out=tmp)
        np.add(out, tmp, out=out)
        return out

    @abstractmethod
    def tick(self, k: int, t: float, q_meas: np.ndarray, dq_est: np.ndarray,
             T_meas: np.ndarray | None = None) -> np.ndarray:
        """The motor torque (m,) [N m] for tick k at time t from the sensors' outputs:
        the encoders' readings and rates, and the load cells' tensions (which the paper's
        SMC and the PD do not use).

        Writes into and returns :attr:`tau` (overwritten by the next tick).
        """

    def describe(self) -> dict[str, Any]:
        """JSON-ready description (name, options, gains) for the Result's metadata."""
        return {"name": self.name, "stretch_compensation": self.stretch_compensation,
                "tension_solver": {"objective": self.solver.objective,
                                   "method": self.solver.method},
                "coulomb_velocity": self.coulomb_velocity}
