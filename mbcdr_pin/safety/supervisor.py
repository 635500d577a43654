r"""The safety supervisor: monitors every controller tick, and a state machine of stops.

**Monitors** (thresholds: :mod:`mbcdr_pin.safety.settings`), on the sensors' outputs and
the estimate only, each declared in its own module (:mod:`mbcdr_pin.safety.monitors`,
:data:`~mbcdr_pin.variants.MONITORS`):

==================  =================================================================
monitor             trips when, for longer than its hold time
==================  =================================================================
``tension``         a load cell reads outside [t_min − δ, t_max + δ]
``rom``             a joint's estimate leaves the patient's range of motion
``joint_speed``     a joint's estimated speed exceeds its limit
``winch_speed``     a winch's estimated speed exceeds its limit
``torque``          a commanded motor torque is at ±torque_max (saturated)
``encoder_jump``    a reading moves farther in one tick than the commanded rate explains
``encoder_frozen``  a winch's estimated rate is ``frozen_rate`` off its commanded rate
                    through the encoders' filter (a reading that stopped while its
                    winch is driven)
``residual``        the forward kinematics' residual (the length mismatch no posture
                    explains, :math:`Z^T(\rho(\hat\theta^-) - \rho^\star)` with Z a basis of
                    the null space of W) exceeds ``residual``: an encoder or a load cell
                    disagrees with the others
``winch_model``     a load cell disagrees with its winch's equation (eq. 10),
                    :math:`T = (I_m\ddot q - \tau + f(\dot q))/r`, filtered: the cell,
                    the motor or the encoder of that winch is wrong
``motor``           a drive's applied torque is off the last command (motor lost)
``e_stop``          the external emergency stop
``overrun``         a tick took longer than ``overrun`` (``warn``: an event only)
``link``            a device session's link: no fresh sensor datagram for the link
                    timeout (:meth:`Supervisor.link_lost`; the device is told to stop)
==================  =================================================================

Every monitor is a set of linear inequalities on one vector of the tick's readings,
:math:`y = S z \ge 0`; S stacks the declared monitors' rows, in their order, when the
supervisor is built, so the check stays one matrix product; only a violated row costs
more.

**States** (``state_code`` is recorded every tick):

``running`` (0) → on a trip or an e-stop → ``protective_stop`` (1, the trip's tick) →
``safe_hold`` (2) when the cables still usable hold the limb at rest with a margin,
else ``controlled_descent`` (3) → ``stopped`` (4) once every joint is slower than
``rest_speed`` for 50 ms (the reaction keeps holding, or keeps opposing motion).
The reactions are :class:`~mbcdr_pin.safety.reactions.StopController`'s.

**Diagnosis.** At the trip the supervisor names the fault class that explains it and
the cable it blames (:mod:`mbcdr_pin.safety.diagnosis`; a ``diagnosis`` event, and
``diagnosis`` in its record): a lost motor's or a broken cable's winch is left out of
the reaction, a failed encoder's winch pulls in torque mode without it, a biased load
cell's winch feeds its planned tension forward. When no signature explains the trip, the
monitor that names a cable (or the encoder check violated the most) classifies it by its
verdict, as a ``blame`` event.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..estimation import ForwardKinematicsEstimator
from ..variants import MONITORS, MonitorBlock, MonitorContext, MonitorSpec
from . import check_kernel
from .diagnosis import Diagnosis, diagnose
from .reactions import StopController
from .states import DESCENT, PROTECTIVE_STOP, REST_HOLD, RUNNING, SAFE_HOLD, STATES, STOPPED

if TYPE_CHECKING:
    from ..control.base import Controller
    from ..control.gains import PDGains
    from ..model.robot import CableRobot
    from .settings import SafetySettings

__all__ = ["REST_HOLD", "STATES", "Monitor", "Supervisor"]


@dataclass(frozen=True)
class Monitor:
    """One row block of S: its name, the channel names of its rows, its hold [ticks]."""

    name: str
    rows: slice
    channels: tuple[str, ...]
    hold: int


class Supervisor:
    """Monitors and state machine (module docs).

    Args:
        robot: the controller's model.
        settings: the thresholds.
        controller: the controller it watches (its estimate, reference rate and
            reference; a controller without an estimator gets one of the supervisor's).
        dt: the control period [s].
        winch: the reactions' winch PD gains.
        omega: the reactions' joint rate [rad/s].
    """

    def __init__(self, robot: CableRobot, settings: SafetySettings, controller: Controller,
                 dt: float, winch: PDGains, omega: float) -> None:
        self.robot = robot
        self.settings = settings
        self.controller = controller
        self.dt = float(dt)
        n, m = robot.n_dof, robot.n_cables
        self.n, self.m, self.p = n, m, m - n
        self._own_estimator = getattr(controller, "estimator", None) is None
        self._P: np.ndarray = np.zeros((0, 0, 0))
        self.Z: np.ndarray = np.zeros((0, 0, 0))
        self._follow_plan()
        self._build_monitors()
        self.events: list[dict[str, Any]] = []
        self.state = RUNNING
        self.usable = np.ones(m, dtype=bool)
        self.bad_encoder = np.zeros(m, dtype=bool)
        self.bad_cell = np.zeros(m, dtype=bool)
        self.trip_time: float | None = None
        self.stop_time: float | None = None
        self.reaction: StopController | None = None
        self.diagnosis: Diagnosis | None = None
        self._torque_max = np.asarray(robot.winch.torque_max, float)
        self._winch, self._omega = winch, float(omega)
        self._e_stop = False
        listeners = getattr(controller, "replan_listeners", None)
        if listeners is not None:
            listeners[:] = [self.refresh]          # one supervisor per controller

    # ----------------------------------------------------------------------------------
    @property
    def estimator(self) -> ForwardKinematicsEstimator:
        est = getattr(self.controller, "estimator", None)
        return est if est is not None else self._estimator

    def _build_monitors(self) -> None:
        s, robot = self.settings, self.robot
        n, m, p = self.n, self.m, self.p
        # z = [T, q, dq, x_hat (2n), r (p), tau_cmd, tau_prev, q_prev, dq_prev, elc_prev,
        #      cmd_prev, dq_d, 1]; tau_prev is the torque the drives applied over the last
        #      interval, cmd_prev the torque commanded for it (the diagnosis compares them)
        names = ("T", "q", "dq", "x", "r", "tau", "tau_prev", "q_prev", "dq_prev", "elc",
                 "cmd_prev", "dq_d", "one")
        sizes = (m, m, m, 2 * n, p, m, m, m, m, m, m, m, 1)
        zs: dict[str, slice] = {}
        o = 0
        for name, size in zip(names, sizes, strict=True):
            zs[name] = slice(o, o + size)
            o += size
        self._zs, nz = zs, o
        rows: list[np.ndarray] = []
        monitors: list[Monitor] = []
        ctx = MonitorContext(robot, s, self.dt, n, m, p)

        def ticks(spec: MonitorSpec) -> int:
            hold = s.holds.get(spec.name, spec.hold)
            return max(1, int(math.ceil(hold / self.dt - 1e-9)))

        def block(spec: MonitorSpec, b: MonitorBlock) -> None:
            const = np.asarray(b.const, float)
            size = const.size
            B = np.zeros((size, nz))
            for zname, c in b.coef.items():
                sl = zs[zname]
                if np.ndim(c) == 2:
                    B[:, sl] = c
                else:
                    B[np.arange(size), np.arange(sl.start, sl.start + size)] = c
            B[:, zs["one"].start] = const
            start = sum(r.shape[0] for r in rows)
            rows.append(B)
            monitors.append(Monitor(spec.name, slice(start, start + size), tuple(b.channels),
                                    ticks(spec)))

        # every declared monitor's rows, in their order (safety/monitors/)
        self._specs = {spec.name: spec for spec in MONITORS}
        e_coef: Mapping[str, Any] = {}
        for spec in self._specs.values():
            for b in spec.rows(ctx) if spec.rows is not None else ():
                block(spec, b)
            if spec.state is not None:
                if e_coef:
                    raise ValueError(f"monitor {spec.name}: only one monitor keeps a state")
                e_coef = spec.state(ctx)
        self._cable_faults = tuple(n_ for n_, sp in self._specs.items() if sp.names_cable)
        self._blamers = tuple(n_ for n_, sp in self._specs.items() if sp.blames)
        self._n_check = sum(r.shape[0] for r in rows)
        # the state carried to the next tick: tau_prev <- tau applied, q_prev <- q,
        # dq_prev <- dq, elc <- e_k, cmd_prev <- tau_cmd (a pass-through block after the
        # checks)
        carry = np.zeros((5 * m, nz))
        carry[4 * m:, zs["tau"]] = np.eye(m)
        for i, src in enumerate(("q", "dq")):                   # q_prev, dq_prev
            carry[(i + 1) * m:(i + 2) * m, zs[src]] = np.eye(m)
        for zname, c in e_coef.items():
            carry[3 * m:4 * m, zs[zname]] += np.diag(c)
        self._S = np.ascontiguousarray(np.vstack(rows + [carry]))
        self.monitors = monitors
        self._z = np.zeros(nz)
        self._z[-1] = 1.0
        self._one = np.ones(1)
        self._y = np.zeros(self._S.shape[0])
        self._y_check = self._y[:self._n_check]
        carry_out = self._y[self._n_check:]
        self._carry = carry_out     # [tau (filled by the loop), q, dq, e, tau commanded]
        self._r = np.zeros(p)
        self._counters: dict[tuple[int, int], int] = {}
        self._row_owner = np.zeros(self._n_check, dtype=int)
        self._tmax = np.asarray(robot.winch.torque_max, float) * np.ones(m)
        for i, mon in enumerate(monitors):
            self._row_owner[mon.rows] = i

    # ----------------------------------------------------------------------------------
    def reset(self, q0: np.ndarray, dq0: np.ndarray, T0: np.ndarray,
              tau0: np.ndarray) -> None:
        """Start a run from the first readings and the torque the plant holds."""
        self.events = []
        self.state = RUNNING
        self.usable = np.ones(self.m, dtype=bool)
        self.bad_encoder = np.zeros(self.m, dtype=bool)
        self.bad_cell = np.zeros(self.m, dtype=bool)
        self.trip_time = self.stop_time = None
        self.reaction = None
        self.diagnosis = None
        self._e_stop = False
        self._counters.clear()
        self._rest_ticks = 0
        c = self._carry
        m = self.m
        c[:m] = tau0
        c[m:2 * m] = q0
        c[2 * m:3 * m] = dq0
        c[3 * m:4 * m] = 0.0
        c[4 * m:] = tau0
        self._first = True
        self._last_overrun = -math.inf
        if self._own_estimator:
            k0 = 0
            self._estimator = ForwardKinematicsEstimator(self.robot, self.dt,
                                                         self.controller_cutoff())
            self._estimator.initialise(q0, dq0, T0, self.controller.reference.theta[k0])
        self._follow_plan()
        self._check = self._make_check()

    def _follow_plan(self, window: bool = False) -> None:
        """J_c^+ and the null-space bases Z at every row of the controller's plan tables
        (:meth:`~mbcdr_pin.control.base.Controller.row`); ``window``: only at its window's
        rows, when the tables kept their shape."""
        c = self.controller
        W = c._W
        own_P = getattr(c, "_P", None)
        if window and self.Z.shape[0] == W.shape[0] and (
                own_P is not None or self._P.shape[0] == W.shape[0]):
            rows = slice(c.period, None)
            if own_P is None:
                self._P[rows] = np.linalg.pinv(W[rows].transpose(0, 2, 1))
            else:
                self._P = own_P
            self.Z[rows] = self._null_basis(W[rows])
            return
        self._P = own_P if own_P is not None else \
            np.ascontiguousarray(np.linalg.pinv(W.transpose(0, 2, 1)))
        self.Z = self._null_basis(W)

    def controller_cutoff(self) -> float | None:
        rf = getattr(self.controller, "_rate_filter", None)
        return None if rf is None else rf.cutoff_hz

    def _null_basis(self, W: np.ndarray) -> np.ndarray:
        """Z (rows, p, m): an orthonormal basis of the null space of each W (rows, n, m)."""
        _, _, vh = np.linalg.svd(W, full_matrices=True)
        return np.ascontiguousarray(vh[:, self.n:, :])

    def refresh(self, k0: int) -> None:
        """The controller re-planned its reference from tick k0 (a window of its plan
        tables): the bases follow."""
        self._follow_plan(window=True)
        self._check = self._make_check()

    def e_stop(self) -> None:
        """The external emergency stop (from the next check on)."""
        self._e_stop = True

    def link_timeout(self) -> float:
        """The link monitor's hold [s] (the settings' ``holds["link"]``, else its own)."""
        spec = self._specs.get("link")
        default = 0.0 if spec is None else spec.hold
        return float(self.settings.holds.get("link", default))

    def link_lost(self, t: float, age: float) -> None:
        """The link monitor tripped at ``t`` [s]: no fresh sensor datagram for ``age`` [s].

        Nothing is measured any more, so no reaction can be computed here: the state is
        ``protective_stop`` and the session hands the stop to the device (it brakes);
        :meth:`device_stopped` ends it once the device reports its brakes on.
        """
        if self.state in (PROTECTIVE_STOP, STOPPED) and self.reaction is None:
            return
        self.state = PROTECTIVE_STOP
        self.reaction = None
        self.trip_time = float(t)
        self._event(t, "link", "device", f"no fresh sensor datagram for {age * 1e3:.1f} ms "
                    f"(link timeout {self.link_timeout() * 1e3:.0f} ms): protective stop "
                    "handed to the device")

    def device_stopped(self, t: float) -> None:
        """The device reports every brake on after :meth:`link_lost`: ``stopped``."""
        if self.state == PROTECTIVE_STOP and self.reaction is None:
            self.state = STOPPED
            self.stop_time = float(t)
            self._event(t, "state", "device", "the device reports its brakes on")

    def commanded(self, tau: np.ndarray) -> None:
        """The torque the drives were commanded over the last interval, when it is not
        this supervisor's previous command: a device that lost a command goes on applying
        an earlier one (its sensor datagram names it), and the motor monitor compares the
        applied torque with that one. Call it before :meth:`check`; the value is clipped
        to the winches' torque_max as the previous command would have been."""
        np.clip(tau, -self._tmax, self._tmax, out=self._carry[4 * self.m:])

    @property
    def state_name(self) -> str:
        return STATES[self.state]

    # ----------------------------------------------------------------------------------
    def check(self, k: int, t: float, q_meas: np.ndarray, dq_est: np.ndarray,
              T_meas: np.ndarray, tau: np.ndarray, tau_applied: np.ndarray,
              tick_ns: int) -> np.ndarray:
        """One tick: the monitors, then the torque to apply (the controller's, or the
        reaction's once a monitor tripped).

        Args:
            k, t: the tick and its time [s].
            q_meas, dq_est, T_meas: the sensors' outputs.
            tau: the controller's torque of this tick.
            tau_applied: the torque the plant applied over the last interval.
            tick_ns: the controller's compute time of this tick [ns].
        """
        return self._check(k, t, q_meas, dq_est, T_meas, tau, tau_applied, tick_ns)

    def _make_check(self) -> Callable[..., np.ndarray]:
        """:meth:`check`'s body as a closure over the buffers (the budget is a few
        microseconds, and an attribute lookup costs about 40 ns)."""
        est = self.estimator
        own, Z, f, r, x = self._own_estimator, self.Z, est.length_error, self._r, est.x
        P = self._P
        win, R = self.controller.window, self.controller.period
        est_update = est.update
        c, c_rest, z, y, S, one = self._carry, self._carry[self.m:], self._z, self._y, \
            self._S, self._one
        y_check, dq_ref = self._y_check, self.controller.dq_d_est
        p, overrun_ns = self.p, self.settings.overrun * 1e9
        concat, matmul = np.concatenate, np.matmul
        react, violations = self._react, self._violations
        # the compiled evaluation (check_kernel), when the buffers are the ones it reads
        compiled = check_kernel.compiled()
        evaluate = None if compiled is None or not p or Z.ndim != 3 else compiled["evaluate"]
        n_check = self._n_check
        tmax = np.asarray(self.robot.winch.torque_max, float)
        tau_sat = np.zeros(self.m)

        def check(k: int, t: float, q_meas: np.ndarray, dq_est: np.ndarray,
                  T_meas: np.ndarray, tau: np.ndarray, tau_applied: np.ndarray,
                  tick_ns: int) -> np.ndarray:
            if self.state:                                # not running: the reaction
                return react(k, t, q_meas, dq_est, T_meas)
            a = win[0]
            j = k - a + R if a <= k < win[1] else k % R     # the plan's row (row(k))
            if own:
                est_update(q_meas, dq_est, T_meas, P[j])
            # the command as the drive can apply it (the torque monitor sees a saturated
            # command all the same; the motor monitor compares it with the applied one)
            np.minimum(tau, tmax, out=tau_sat)
            np.maximum(tau_sat, -tmax, out=tau_sat)
            if evaluate is not None:                      # every monitor (module docs)
                low = evaluate(Z[j], f, r, T_meas, q_meas, dq_est, x, tau_sat, tau_applied,
                               c_rest, dq_ref, S, z, y, n_check)
            else:
                if p:
                    matmul(Z[j], f, out=r)
                concat((T_meas, q_meas, dq_est, x, r, tau_sat, tau_applied, c_rest, dq_ref,
                        one), out=z)
                matmul(S, z, out=y)                       # every monitor (module docs)
                low = y_check.min()
            if self._first:              # no previous tick: no jump, no winch model yet
                self._first = False
                c[3 * self.m:4 * self.m] = 0.0
                return tau
            if self._e_stop:
                return self._trip(k, t, "e_stop", "input", "the emergency stop was pressed",
                                  q_meas, dq_est, T_meas)
            if tick_ns > overrun_ns:
                self._overrun(k, t, tick_ns)
                if self.state:
                    return react(k, t, q_meas, dq_est, T_meas)
            if low >= 0.0:
                if self._counters:
                    self._counters.clear()
                return tau
            return violations(k, t, q_meas, dq_est, T_meas, tau)

        return check

    def _overrun(self, k: int, t: float, tick_ns: int) -> None:
        s = self.settings
        if t - self._last_overrun >= 1.0 or s.overrun_action == "stop":   # one a second
            self._last_overrun = t
            self._event(t, "overrun", "controller", f"tick took {tick_ns / 1e3:.0f} us of "
                        f"CPU (limit {s.overrun * 1e6:.0f} us)")
        if s.overrun_action == "stop":
            zs = self._zs
            self._trip(k, t, "overrun", "controller", "tick overrun", self._z[zs["q"]],
                       self._z[zs["dq"]], self._z[zs["T"]])

    def _violations(self, k: int, t: float, q_meas: np.ndarray, dq_est: np.ndarray,
                    T_meas: np.ndarray, tau: np.ndarray) -> np.ndarray:
        bad = np.flatnonzero(self._y_check < 0.0)
        seen = set()
        for row in bad.tolist():
            i = int(self._row_owner[row])
            mon = self.monitors[i]
            ch = (row - mon.rows.start) % len(mon.channels)
            key = (i, ch)
            seen.add(key)
            count = self._counters.get(key, 0) + 1
            self._counters[key] = count
            if count >= mon.hold:
                detail = self._detail(mon, ch, row)
                return self._trip(k, t, mon.name, mon.channels[ch], detail, q_meas, dq_est,
                                  T_meas, cable=ch if mon.name in self._cable_faults else None)
        for key in [k_ for k_ in self._counters if k_ not in seen]:
            del self._counters[key]
        return tau

    def _detail(self, mon: Monitor, ch: int, row: int) -> str:
        """The trip's message, from its monitor's declaration."""
        spec = self._specs[mon.name]
        if spec.detail is None:
            return mon.name
        z = {k: self._z[sl] for k, sl in self._zs.items()}
        z["e"] = self._carry[3 * self.m:4 * self.m]
        z["dt"] = np.asarray(self.dt)
        return spec.detail(z, ch, self.settings)

    # ----------------------------------------------------------------------------------
    def _event(self, t: float, kind: str, source: str, detail: str) -> None:
        self.events.append({"t": float(t), "kind": kind, "source": source, "detail": detail,
                            "state": STATES[self.state]})

    def _trip(self, k: int, t: float, kind: str, source: str, detail: str,
              q_meas: np.ndarray, dq_est: np.ndarray, T_meas: np.ndarray,
              cable: int | None = None) -> np.ndarray:
        self.state = PROTECTIVE_STOP
        self.trip_time = float(t)
        self._event(t, kind, source, detail)
        # the diagnosis: which fault class explains the trip, on which cable
        # (safety/diagnosis.py); the reaction leaves that channel out
        z = {name: self._z[sl] for name, sl in self._zs.items()}
        d = diagnose(kind, z, self._carry[3 * self.m:4 * self.m], self.settings,
                     self.robot.cable_names, self._torque_max, self.dt,
                     encoder_step=self.settings.encoder_step)
        self.diagnosis = d
        self._event(t, "diagnosis", "supervisor" if d.cable is None else
                    self.robot.cable_names[d.cable], d.detail)
        if d.cable is not None:
            self._verdict(d.verdict, d.cable)
        elif d.kind == "unexplained":
            self._blame(t, kind, cable, dq_est)
        for j in np.flatnonzero(~self.usable | self.bad_encoder | self.bad_cell).tolist():
            self.estimator.ignore(j)
        est = self.estimator
        x = est.x
        n = self.n
        th, dth = x[:n].copy(), x[n:].copy()
        own = self.robot
        # the acceleration the trusted tensions give, M^-1 (J_c^T T - N) (eqs. 12, 16)
        T = np.where(self.usable, T_meas, 0.0)
        ddth = pin.aba(own.model, own.model.createData(), th, dth,
                       own.cable_jacobian(th).T @ T)
        self.reaction = StopController(own, self.settings, self.dt, self._winch,
                                       self._omega, est, self.controller.coulomb_velocity)
        mode = self.reaction.engage(k, self.usable, th, dth, ddth, q_meas,
                                    self.bad_encoder, self.bad_cell)
        self.state = SAFE_HOLD if mode == "hold" else DESCENT
        names = self.robot.cable_names
        out = [c for c, u in zip(names, self.usable, strict=True) if not u]
        enc = [c for c, b in zip(names, self.bad_encoder, strict=True) if b]
        cell = [c for c, b in zip(names, self.bad_cell, strict=True) if b]
        self._event(t, "state", "supervisor",
                    f"{'stop and hold' if mode == 'hold' else 'controlled descent'}"
                    f"{' without ' + ', '.join(out) if out else ''}"
                    f"{'; by torque, without the encoder of ' + ', '.join(enc) if enc else ''}"
                    f"{'; without the load cell of ' + ', '.join(cell) if cell else ''}")
        return self.reaction.tick(k, q_meas, dq_est, T_meas)

    def _blame(self, t: float, monitor: str, cable: int | None,
               dq_est: np.ndarray) -> None:
        """No signature explains the trip: the cable its monitor names, or, for a monitor
        that names none (a residual), the encoder whose own check is violated the most
        now relative to its threshold, is classified by that monitor's verdict. The
        winch-model check is not used to blame: the other winches' models go wrong with
        the estimate."""
        if cable is None:
            y = self._y_check
            worst = 0.0
            for mon in self.monitors:
                if mon.name not in self._blamers:
                    continue
                const = self._S[mon.rows, -1]
                rel = -y[mon.rows] / np.maximum(np.abs(const), 1e-12)
                i = int(np.argmax(rel))
                if rel[i] > worst:
                    worst, cable, monitor = float(rel[i]), i % len(mon.channels), mon.name
            if cable is not None:
                self._event(t, "blame", self.robot.cable_names[cable],
                            f"its {monitor.replace('_', ' ')} check disagrees the most")
        if cable is not None:
            self._classify(monitor, cable, dq_est)

    def _classify(self, monitor: str, j: int, dq_est: np.ndarray) -> None:
        """What failed on channel j, from the monitor that names it: a cable that cannot
        pull any more (broken, or its motor lost: left out of the reaction), or a sensor
        that cannot be trusted (the winch still pulls, without it)."""
        verdict = self._specs[monitor].verdict if monitor in self._specs else ""
        if verdict == "frozen_or_runaway":
            commanded = abs(float(self.controller.dq_d_est[j]))
            verdict = "bad_encoder" if abs(float(dq_est[j])) < 0.5 * commanded else "unusable"
        self._verdict(verdict, j)

    def _verdict(self, verdict: str, j: int) -> None:
        """Apply a verdict (:data:`~mbcdr_pin.variants.VERDICTS`) to channel j."""
        if verdict == "unusable":
            self.usable[j] = False            # reads no tension: broken (or a dead cell)
        elif verdict == "bad_encoder":
            self.bad_encoder[j] = True
        elif verdict == "bad_cell":
            self.bad_cell[j] = True

    def _react(self, k: int, t: float, q_meas: np.ndarray, dq_est: np.ndarray,
               T_meas: np.ndarray) -> np.ndarray:
        assert self.reaction is not None
        tau = self.reaction.tick(k, q_meas, dq_est, T_meas)
        if self.state != STOPPED:
            dth = self.estimator.dtheta
            if float(np.max(np.abs(dth))) < self.settings.rest_speed:
                self._rest_ticks += 1
                if self._rest_ticks * self.dt >= REST_HOLD:
                    self.state = STOPPED
                    self.stop_time = float(t)
                    unit = "/".join(sorted(set(self.settings.joint_units))) or "rad"
                    self._event(t, "state", "supervisor",
                                f"at rest: every joint slower than "
                                f"{self.settings.rest_speed:g} {unit}/s for "
                                f"{REST_HOLD * 1e3:.0f} ms")
            else:
                self._rest_ticks = 0
        return tau

    def describe(self) -> dict[str, Any]:
        return {"settings": self.settings.describe(), "events": list(self.events),
                "trip_time_s": self.trip_time, "stop_time_s": self.stop_time,
                "final_state": STATES[self.state],
                "usable": self.usable.tolist(), "bad_encoder": self.bad_encoder.tolist(),
                "bad_load_cell": self.bad_cell.tolist(),
                "reaction": None if self.reaction is None else self.reaction.describe(),
                "diagnosis": None if self.diagnosis is None else
                self.diagnosis.describe(self.robot.cable_names),
                "own_estimator": self._own_estimator}
