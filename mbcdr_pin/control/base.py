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
  \ddot T_d` of the tensions planned once along the reference (the same solver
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

**Plan tables.** Everything a tick reads is precomputed in tables with one row per
reference row (:data:`Controller._TABLES`, and each subclass's). A *cyclic* reference
(:func:`~mbcdr_pin.plan.reference.sampled_reference` of a periodic task) holds one period
of P rows, so a session of any length costs one period of plan: tick k reads row
``k mod P``, and the stretch rates are differenced across the period's ends. What is not
periodic lives in one *window* of rows after the period: ticks [a, b) read rows
P .. P + b - a - 1 (:meth:`Controller.row`). :meth:`Controller.reset` opens it at tick 0
for the matched filters' start (the filters start from the reference's rate, then settle
on their periodic output: :func:`~mbcdr_pin.control.rate_filter.settle_ticks`); a
controller that re-plans (:class:`~mbcdr_pin.control.smc_reentry.ReentrySMC`) opens it
at the re-plan, with the re-planned rows and then the task's until its filters have
settled back. A reference that is not cyclic has one row per tick (P = K) and the same
window.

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

from ..estimation.rate_filter import RateFilter, filtered_rates, settle_ticks
from ..exceptions import ConfigError
from ..model.robot import CableRobot
from ..model.winch import COULOMB_VELOCITY
from ..tension import TensionSolver

__all__ = ["Controller"]

_REFERENCE_FIELDS = ("t", "theta", "q", "dq", "ddq", "rho", "U", "W")


class Controller(ABC):
    """A winch-space controller fed by the encoders and a sampled reference.

    Args:
        robot: the controller's model of the robot (nominal masses, winches, cables).
        reference: a :class:`~mbcdr_pin.plan.reference.Reference` sampled at the controller
            ticks: sample k is used at tick k (row ``k mod P`` of a cyclic one).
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
        T_plan: the tensions planned once along the reference, a plan table (rows, m)
            [N] (for the rates of the stretch compensation and for :meth:`desired`; read
            ticks with :meth:`table`).
        plan_status: 0 or 1 per row of T_plan.
        n_ticks: the ticks the reference stands for (K).
        period: P, the reference's rows (one period when it is cyclic, else K).
    """

    name = "controller"

    def __init__(self, robot: CableRobot, reference: Any, *, stretch_compensation: bool = True,
                 tension_solver: TensionSolver | None = None,
                 coulomb_velocity: float = COULOMB_VELOCITY) -> None:
        for f in _REFERENCE_FIELDS:
            if not hasattr(reference, f):
                raise ConfigError(f"the reference has no '{f}' array", key="reference")
        n, m = robot.n_dof, robot.n_cables
        R = int(np.asarray(reference.t).size)            # the rows it holds
        cyclic = getattr(reference, "n_ticks", None)
        K = R if cyclic is None else int(cyclic)          # the ticks it stands for
        if R < 1 or K < 1:
            raise ConfigError("the reference is empty", key="reference")
        shapes = {"q": (R, m), "dq": (R, m), "ddq": (R, m), "rho": (R, m), "U": (R, n),
                  "W": (R, n, m)}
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

        # The plan tables, one row per reference row (one period when the reference is
        # cyclic), then the rows of the open window (module docs, "Plan tables").
        self.cyclic = cyclic is not None
        P = R
        self.period = P
        t = np.asarray(reference.t, dtype=float)
        self._t0 = float(t[0])
        self.dt = float(t[1] - t[0]) if t.size > 1 else 1e-3
        self._W = np.array(reference.W, dtype=float, order="C")
        self._U = np.array(reference.U, dtype=float, order="C")
        self._q_ref = np.array(reference.q, dtype=float, order="C")
        self._dq_ref = np.array(reference.dq, dtype=float, order="C")
        self._ddq_ref = np.array(reference.ddq, dtype=float, order="C")
        self._inv_kr = 1.0 / (self.stiffness * self.r)
        self.T_plan, self.plan_status = self._plan_tensions()
        self._dq_d, self._ddq_d = self._compensated_rates(
            np.arange(-4, P + 4) if self.cyclic else np.arange(P), self.T_plan, self._dq_ref,
            self._ddq_ref, wrap=self.cyclic)
        #: the task's own winch reference (P, m) [rad], never re-planned: convergence is
        #: measured against it, whatever a controller tracks (:meth:`task_q`)
        self.q_task = self._q_plan(self._q_ref, self.T_plan)
        self._dq_d_est_plan = self._dq_d.copy()
        self._rate_filter: RateFilter | None = None
        #: the open window [a, b): ticks a..b-1 read rows P..P+b-a-1 of every table
        self._win = [0, 0]
        self._cap = 0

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
        self.dq_d_est = np.zeros(m)        # the reference rate the error rate uses

    # ----------------------------------------------------------------------------------
    # Plan tables
    # ----------------------------------------------------------------------------------
    #: the per-tick tables; subclasses add theirs
    _TABLES: tuple[str, ...] = ("_W", "_U", "_q_ref", "_dq_ref", "_ddq_ref", "T_plan",
                                "plan_status", "_dq_d", "_ddq_d", "_dq_d_est_plan")

    @property
    def window(self) -> list[int]:
        """The open window ``[a, b)`` of the plan tables: ticks a..b-1 read rows
        P..P+b-a-1 (a list that each re-plan updates in place)."""
        return self._win

    def row(self, k: int) -> int:
        """The table row of tick k (module docs, "Plan tables")."""
        a, b = self._win
        return k - a + self.period if a <= k < b else k % self.period

    def rows(self, start: int, stop: int) -> np.ndarray:
        """The table rows of ticks [start, stop) (an integer array)."""
        k = np.arange(start, stop)
        a, b = self._win
        return np.where((k >= a) & (k < b), k - a + self.period, k % self.period)

    def table(self, name: str, start: int, stop: int) -> np.ndarray:
        """Ticks [start, stop) of the plan table ``name`` as the controller reads them now
        (a copy): ``"T_plan"``, ``"plan_status"``, or a table's name without its leading
        underscore (``"dq_d"``, the planned winch rates [rad/s]; ``"W"``, ``"U"``,
        ``"q_ref"``, ...)."""
        attr = name if name in self._TABLES else f"_{name}"
        if attr not in self._TABLES:
            raise KeyError(f"no plan table {name!r} (tables: "
                           f"{', '.join(t.lstrip('_') for t in self._TABLES)})")
        return getattr(self, attr)[self.rows(start, stop)]

    def task_q(self, k: int) -> np.ndarray:
        """The task's winch reference at tick k (a view of :attr:`q_task`)."""
        return self.q_task[k % self.period]

    def _settle_ticks(self) -> int:
        """Ticks after which a matched filter started anywhere agrees with its periodic
        steady state to below 2^-60 of the start's difference."""
        rf = self._rate_filter
        return 1 if rf is None else settle_ticks(rf.alpha)

    def _window_capacity(self) -> int:
        """The window rows a run is likely to need (more are allocated on demand)."""
        return self._settle_ticks() + 8

    def _reserve(self, cap: int) -> None:
        """Room for a window of ``cap`` rows in every table (reallocates when needed)."""
        if cap <= self._cap:
            return
        P = self.period
        for name in self._TABLES:
            old = getattr(self, name)
            new = np.zeros((P + cap, *old.shape[1:]), dtype=old.dtype)
            new[:P] = old[:P]
            setattr(self, name, new)
        self._cap = cap
        self._tables_changed()

    def _tables_changed(self) -> None:  # noqa: B027 (a hook)
        """The tables were reallocated: rebuild whatever holds them (a tick closure)."""

    def _open_window(self, a: int, k1: int | None = None,
                     splice: dict[str, np.ndarray] | None = None,
                     rates0: dict[str, np.ndarray] | None = None) -> None:
        """Open the window of ticks [a, b): rows [a, k1) from ``splice`` (re-planned
        rows of some tables), the task's rows after, and the rates that follow (the
        stretch rates by differences one-sided at a, the matched filters started at a
        from ``rates0``) until they agree with the task's (:meth:`_settle_ticks`)."""
        K, P = self.n_ticks, self.period
        if a >= K:
            return
        k1 = a if k1 is None else k1
        b = min(K, k1 + self._settle_ticks() + 4)
        ticks = np.arange(a, min(K, b + 4))
        base = ticks % P
        win = {name: getattr(self, name)[:P][base] for name in self._TABLES}
        for name, v in (splice or {}).items():
            win[name][:k1 - a] = v
        self._window_rates(win, ticks, rates0 or {})
        n = b - a
        self._reserve(n)
        for name in self._TABLES:
            getattr(self, name)[P:P + n] = win[name][:n]
        self._win[0], self._win[1] = a, b

    def _window_rates(self, win: dict[str, np.ndarray], ticks: np.ndarray,
                      rates0: dict[str, np.ndarray]) -> None:
        """The rates of a window from its tables (subclasses add theirs, then pack)."""
        win["_dq_d"], win["_ddq_d"] = self._compensated_rates(
            ticks, win["T_plan"], win["_dq_ref"], win["_ddq_ref"], wrap=False)
        rf = self._rate_filter
        if rf is None:
            win["_dq_d_est_plan"] = win["_dq_d"].copy()
        else:
            q_plan = self._q_plan(win["_q_ref"], win["T_plan"])
            filtered_rates(q_plan, rates0.get("winch", win["_dq_d"][0]), rf.alpha, rf.dt,
                           win["_dq_d_est_plan"])

    def match_rate_filter(self, dt: float, cutoff_hz: float | None) -> None:
        r"""Run the encoders' rate filter on q_d too (:class:`~mbcdr_pin.control.
        rate_filter.RateFilter`).

        Then the error rate is :math:`\hat{\dot q} - \hat{\dot q}_d`, the encoders' filter
        applied to :math:`\dot e`: delayed, but without the bias :math:`\ddot q_d\,
        t_{lag}` that comparing a filtered rate with the exact :math:`\dot q_d` leaves.
        :func:`~mbcdr_pin.sim.loop.simulate` calls it with the encoder's settings; the
        start-up of the filter is in the window :meth:`reset` opens.
        """
        # q_d depends on the tick's T_d, which equals the planned T_d (same solver
        # settings, the solve is exact): so the filtered rate is computed here, once,
        # along the planned q_d, exactly as the filter would run tick by tick.
        self._rate_filter = RateFilter(self.m, dt, cutoff_hz)
        P = self.period
        q_plan = self._q_plan(self._q_ref[:P], self.T_plan[:P])
        self._dq_d_est_plan[:P] = self._filtered_table(q_plan, self._dq_d[0],
                                                       self._rate_filter.alpha)

    def match_sensors(self, noise: Any) -> None:  # noqa: B027 (a hook)
        """The sensors' noise settings (:class:`~mbcdr_pin.estimation.noise.SensorNoise`),
        before :meth:`match_rate_filter`: a controller that estimates the state derives
        its estimator's noise models from them. Default: nothing."""

    def _filtered_table(self, x: np.ndarray, rate0: np.ndarray, alpha: float) -> np.ndarray:
        """A matched filter's output along the table rows x (P, ...): from rate0 at row 0,
        or for a cyclic reference its periodic steady state (the filter run over enough
        periods before for its start to be forgotten)."""
        P = x.shape[0]
        if not self.cyclic:
            return filtered_rates(x, rate0, alpha, self.dt, np.empty_like(x))
        lead = settle_ticks(alpha) + 1
        idx = np.arange(-lead, P) % P
        out = filtered_rates(x[idx], rate0, alpha, self.dt, np.empty((idx.size, *x.shape[1:])))
        return out[lead:]

    # ----------------------------------------------------------------------------------
    def _plan_tensions(self) -> tuple[np.ndarray, np.ndarray]:
        """T_d along the reference's rows (a separate solver with the same settings)."""
        s = self.solver
        plan = TensionSolver(self.n, self.m, s.t_min, s.t_max, objective=s.objective,
                             method=s.method)
        P = self._W.shape[0]
        T = np.empty((P, self.m))
        status = np.zeros(P, dtype=np.int8)
        for k in range(P):
            res = plan.solve(self._W[k], self._U[k])
            T[k] = res.T
            status[k] = 0 if res.status == "optimal" else 1
        return T, status

    def _q_plan(self, q_ref: np.ndarray, T_plan: np.ndarray) -> np.ndarray:
        """q_d with the planned tensions (rows, m) [rad]."""
        if self.stretch_compensation:
            return q_ref - T_plan * self._inv_kr
        return q_ref.copy()

    def _compensated_rates(self, ticks: np.ndarray, T: np.ndarray, dq_ref: np.ndarray,
                           ddq_ref: np.ndarray, *, wrap: bool) -> tuple[np.ndarray, np.ndarray]:
        r"""dq_d, ddq_d at the rows of T: the reference's winch rates minus the rates of
        the stretch, :math:`\dot T_d / (k r)`, :math:`\ddot T_d / (k r)`, by
        second-order differences of T_plan (``numpy.gradient``) at the tick times.

        ``wrap``: T is one period, differenced across its ends (``ticks`` runs from -4
        to P + 4); else the differences are one-sided at the first row (a splice is not
        differenced across) and at the last."""
        rows = dq_ref.shape[0]
        if not self.stretch_compensation or rows < 3:
            return dq_ref.copy(), ddq_ref.copy()
        # the ticks are evenly spaced (simulate checks it): the spacing as one number, so
        # that a window and the table it overlays use the same formula
        Tw = T[ticks % rows] if wrap else T
        dT = np.gradient(Tw, self.dt, axis=0, edge_order=2)
        ddT = np.gradient(dT, self.dt, axis=0, edge_order=2)
        if wrap:
            dT, ddT = dT[4:4 + rows], ddT[4:4 + rows]
        return dq_ref - dT * self._inv_kr, ddq_ref - ddT * self._inv_kr

    def desired(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The planned winch reference at tick k: (q_d, dq_d, T_plan) (copies)."""
        j = self.row(k)
        q = self._q_ref[j] - (self.T_plan[j] * self._inv_kr if self.stretch_compensation
                              else 0.0)
        return np.array(q, dtype=float), self._dq_d[j].copy(), self.T_plan[j].copy()

    def start(self, q_meas: np.ndarray, dq_est: np.ndarray,  # noqa: B027 (a hook)
              T_meas: np.ndarray) -> None:
        """The run begins: the first sensor readings (a controller that estimates the
        state starts its estimate here). Default: nothing."""

    def events(self) -> list[dict[str, Any]]:
        """What the controller decided during the run (re-entries, ...), for the Result."""
        return []

    def reset(self) -> None:
        """Forget the previous run: warm starts, buffers and re-plans; open the window of
        the filters' start-up at tick 0."""
        self._reserve(self._window_capacity())
        self._open_window(0)
        self.solver.reset()
        for b in (self.tau, self.e, self.s, self.T_d, self.q_d, self.dq_d, self.ddq_d):
            b[:] = 0.0
        self.status = 0

    def _feedforward(self, k: int) -> None:
        """Fill T_d (tension QP at tick k), q_d, dq_d, ddq_d and status."""
        k = self.row(k)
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
