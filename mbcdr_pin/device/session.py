r"""A control session: the estimator, the controller and the supervisor against a device.

:func:`run_session` is what ``mbcdr control`` runs. It takes a planned run
(:func:`~mbcdr_pin.sim.scenarios.plan_scenario`: the same controller, reference and
supervisor as ``mbcdr run``; its plant is not used) and drives the device at the control
rate over the wire protocol (``docs/protocol.md``):

1. **Connect**: it sends ``HOLD`` commands until the device's first valid sensor datagram
   (the device learns the controller's address from them); that datagram is tick 0.
   **Do the readings fit the model?** Before any ``RUN``, the posture that best explains
   them must leave the cable lengths and the statics of the limb at rest within their
   tolerances (:mod:`mbcdr_pin.estimation.plausibility`): another robot with as many
   winches is refused there (the device is told to stop, nothing is written), not
   driven.
2. **Each tick**: wait for the next sensor datagram (sleep, then spin from
   :data:`~mbcdr_pin.device.realtime.DEFAULT_SPIN_NS` before it is due), validate it,
   run the controller's tick and the supervisor's check on its readings, send the
   command (``RUN`` and the efforts), then record the tick. Datagrams are taken one at
   a time, in order; the sensor datagram's sequence number gives the tick. A lost
   datagram's tick is still run, before the next one, on the last readings carried on
   at their rates (its command is not sent: the device held the previous one), so that
   the controller's filters and the supervisor's one-tick checks keep their period.
   **A held command is made up for**: each datagram says which command each drive
   applied over the last tick (``applied``); when it is not the one the controller meant
   (that tick's command was lost, or never sent), the next command adds the difference,
   the impulse the drum missed (``compensate_held``).
3. **The link monitor**: no fresh sensor datagram for the link timeout → the supervisor
   trips (:meth:`~mbcdr_pin.safety.supervisor.Supervisor.link_lost`) and every command
   from then on is ``PROTECTIVE_STOP``; the device brakes (or its own watchdog does, if
   the link stays down). The controller is not run any more (its estimate stays where
   it was); the session records the readings until the device has reported its brakes
   on for :data:`STOPPED_TICKS` ticks (or has sent nothing for 2 s), then fails its
   check.
4. **The end**: at ``duration``, or Ctrl-C (a ``PROTECTIVE_STOP`` is sent, the files are
   written whole): the last commands ask the device to hold (``HOLD``).

**Timing.** The latency of a tick is the time from the sensor datagram's arrival (the
kernel's receive stamp, ``SO_TIMESTAMPNS``) to its command's send; a tick whose command
left later than ``deadline`` after its datagram arrived (default half a tick: the
emulator's command window), or whose datagram was lost, misses its deadline. The loop
allocates no array: the messages, the recorder's rows and the latency histogram are
preallocated; the garbage collector is frozen and off (:class:`~mbcdr_pin.device.
realtime.Realtime`); the rows go to the result file through another process
(:class:`~mbcdr_pin.device.writer.ProcessWriter`).

**What the result file holds.** The controller side never sees the plant. ``theta``
and ``dtheta`` are the estimator's (the same as ``theta_hat``, ``dtheta_hat``); ``q``
and ``q_meas`` are the device's ``position``; ``dq`` its ``velocity``; ``T`` and
``T_meas`` its ``tension``; ``tau`` the command sent (clipped to ±torque_max); ``attach``
and ``ee`` are the estimate's kinematics. The emulator's ``truth.npz`` holds the plant's
own state for a comparison.
"""

from __future__ import annotations

import contextlib
import math
import signal
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

import numpy as np

from ..exceptions import ConfigError, RefusedError
from .link import Address, UdpLink
from .protocol import CommandMessage, DeviceStatus, Mode, SensorMessage
from .realtime import DEFAULT_SPIN_NS, Realtime, now_ns, wait_until
from .validator import Validator

if TYPE_CHECKING:
    from ..sim.result import Result
    from ..sim.scenarios import PlannedRun

__all__ = ["DEFAULT_CONNECT_TIMEOUT", "HIST_US", "HeldCommand", "SessionOptions", "SessionResult",
           "percentile_us", "run_session"]

#: How long the session waits for the device's first sensor datagram [s].
DEFAULT_CONNECT_TIMEOUT: Final = 30.0
#: The latency histogram's bins: 1 us each up to this, the last one open [us].
HIST_US: Final = 20_000
#: After a link trip, the session ends once the device has reported its brakes on in this
#: many sensor datagrams (its stop recorded), or when it sends nothing for LOST_WAIT_NS.
STOPPED_TICKS: Final = 100
LOST_WAIT_NS: Final = 2_000_000_000
#: Commands the session keeps by seq, to know the one a winch says it applied (a power of
#: two): a second at 1 kHz, longer than any drive's watchdog holds a lost command.
RING: Final = 1024
#: The fields of a device session's result file that are estimates (module docs).
ESTIMATED: Final = ("theta", "dtheta", "theta_hat", "dtheta_hat", "attach", "ee")
#: The fields that are the device's readings.
MEASURED: Final = ("q", "q_meas", "dq", "T", "T_meas")


@dataclass(frozen=True)
class SessionOptions:
    """How a session runs.

    Attributes:
        device: the device's address.
        bind: the controller's address (port 0: any free port).
        duration: the session's length [s] (ticks at 0, dt, ..., duration).
        link_timeout: the link monitor's timeout [s] (None: the monitor's default).
        deadline: a command later than this after its datagram misses its deadline [s]
            (None: half a tick).
        connect_timeout: the wait for the device's first datagram [s].
        realtime: the process's real-time settings.
        spin_ns: the spinning stretch before a datagram is due [ns].
        fit_check: refuse a device whose first readings the model cannot explain
            (:mod:`mbcdr_pin.estimation.plausibility`; ``--force`` turns it off).
        compensate_held: a tick after one whose command the drive did not apply (a lost
            command, or a lost sensor datagram whose tick sent none) adds the missed
            impulse, the intended effort less the applied one, to its command (module
            docs, "Each tick").
    """

    device: Address
    bind: Address = ("127.0.0.1", 0)
    duration: float = 10.0
    link_timeout: float | None = None
    deadline: float | None = None
    connect_timeout: float = DEFAULT_CONNECT_TIMEOUT
    realtime: Realtime = field(default_factory=Realtime)
    spin_ns: int = DEFAULT_SPIN_NS
    fit_check: bool = True
    compensate_held: bool = True


@dataclass
class SessionResult:
    """What a session did.

    Attributes:
        result: the Result (its file, read lazily).
        stats: the session's figures (the summary's device keys, :func:`run_session`).
        histogram: (HIST_US + 1,) ticks per latency microsecond (the last bin: more).
        interrupted: it ended on Ctrl-C.
        link_lost: the link monitor tripped.
    """

    result: Result
    stats: dict[str, Any]
    histogram: np.ndarray
    interrupted: bool = False
    link_lost: bool = False


def percentile_us(hist: np.ndarray, q: float) -> float | None:
    """The q-th percentile [us] of a histogram of 1-us bins (the bin's upper edge)."""
    total = int(hist.sum())
    if total == 0:
        return None
    rank = max(1, int(math.ceil(q / 100.0 * total)))
    return float(np.searchsorted(np.cumsum(hist), rank) + 1)


def _estimate_of(run: PlannedRun) -> Any:
    est = getattr(run.controller, "estimator", None)
    if est is None and run.supervisor is not None:
        est = run.supervisor.estimator
    return est


def run_session(run: PlannedRun, opts: SessionOptions, record_to: str | Path,
                notify: Callable[[str], None] | None = None,
                on_connect: Callable[[Address], None] | None = None) -> SessionResult:
    """Drive the device of ``opts`` with ``run``'s controller and supervisor (module docs)
    and record every tick to ``record_to`` (a result file). ``notify`` is told when tick
    0's command is out; ``on_connect`` gets the controller's own address once the device
    answered.

    Raises:
        RefusedError: no valid sensor datagram within ``connect_timeout``, or first
            readings the model cannot explain (``fit_check``): nothing is written; or
            the device has another number of winches.
    """
    from ..sim.recorder import Recorder, RecordLayout
    from ..sim.result import Result
    from ..sim.run_meta import RunMeta
    from .writer import ProcessWriter

    robot, ctrl, sup, ref = run.robot, run.controller, run.supervisor, run.reference
    n, m = robot.n_dof, robot.n_cables
    dt = float(run.dt_control)
    duration = float(opts.duration)
    if not 0.0 < duration <= run.duration + 1e-9:
        raise ConfigError(f"the session's duration must be in (0, {run.duration:g}] s",
                          key="--duration", value=duration)
    K = int(round(duration / dt)) + 1
    link_timeout = opts.link_timeout if opts.link_timeout is not None else (
        sup.link_timeout() if sup is not None else 0.02)
    if not link_timeout > dt:
        raise ConfigError(f"the link timeout must be longer than a tick ({dt * 1e3:g} ms)",
                          key="--link-timeout", value=link_timeout)
    deadline_ns = int(round((opts.deadline if opts.deadline is not None else 0.5 * dt) * 1e9))
    link = UdpLink(opts.bind, opts.device, timestamps=True)
    sensor, cmd = SensorMessage(m), CommandMessage(m)
    gate = Validator(sensor)
    est = _estimate_of(run)
    ctrl.match_rate_filter(dt, run.encoder.cutoff_hz)
    ctrl.reset()
    t0 = float(np.asarray(ref.t)[0])
    layout = RecordLayout(K, n, m, end_effector=robot.end_effector is not None,
                          estimate=getattr(ctrl, "estimator", None) is not None)
    rec = Recorder(layout, t0=t0, dt=dt, reference=ref)
    labels = {"joint_names": list(robot.joint_names), "cable_names": list(robot.cable_names)}
    writer = ProcessWriter(rec, record_to, labels)   # forked before the loop's first tick
    loop = _Loop(run, opts, link, sensor, cmd, gate, rec, writer, est, K, t0, dt,
                 link_timeout, deadline_ns)
    try:
        _connect(link, gate, cmd, opts.connect_timeout)    # Ctrl-C here: nothing written
        if opts.fit_check:
            try:
                _check_fit(run, sensor, opts)
            except RefusedError:
                loop.stop_device(Mode.PROTECTIVE_STOP)     # brakes on; nothing written
                raise
        loop.prime()
        try:
            if on_connect is not None:
                on_connect(link.address)
            if notify is not None:
                loop.on_started = lambda: notify(
                    f"device {opts.device[0]}:{opts.device[1]} answered; session of "
                    f"{duration:g} s from {link.address[0]}:{link.address[1]}")
            opts.realtime.enter()
            try:
                loop.run()
            finally:
                opts.realtime.leave()
        except KeyboardInterrupt:
            loop.interrupted = True
            if loop.done == 0:                  # before the first tick: nothing to write
                loop.stop_device(Mode.PROTECTIVE_STOP)
                raise
        with _no_interrupt():                   # the files are written whole
            loop.stop_device(Mode.PROTECTIVE_STOP if loop.interrupted or loop.link_lost
                             else Mode.HOLD)
            writer.hand(loop.done)
            run_meta = RunMeta.from_dict(loop.metadata())
            arrays = writer.finish(run_meta)
    except BaseException:
        writer.discard()
        raise
    finally:
        link.close()
    result = Result(arrays=arrays, meta=run_meta)
    return SessionResult(result, loop.stats(), loop.hist, loop.interrupted, loop.link_lost)


@contextlib.contextmanager
def _no_interrupt() -> Iterator[None]:
    """Ctrl-C is ignored inside (main thread only): the session's last files are whole."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def _connect(link: UdpLink, gate: Validator, cmd: CommandMessage, timeout: float) -> None:
    """Send HOLD every 10 ms until a valid sensor datagram comes (it stays in the gate)."""
    cmd.mode = int(Mode.HOLD)
    cmd.effort[:] = 0.0
    end = now_ns() + int(timeout * 1e9)
    while now_ns() < end:
        cmd.advance()
        cmd.stamp_ns = now_ns()
        link.send(cmd.encode())
        if link.wait(0.01):
            while True:
                got = link.recv_into(gate.buffer)
                if got is None:
                    break
                if gate.submit(got):
                    return
    counts = {k: v for k, v in gate.counts().items() if v}
    raise RefusedError(f"no valid sensor datagram from {link.peer[0]}:{link.peer[1]} "  # type: ignore[index]
                       f"within {timeout:g} s"
                       + (f" (rejected: {counts})" if gate.rejected else "")
                       + ": is the device (mbcdr emulator) running at that address, "
                       f"with the same robot? (this cable file has {len(cmd.effort)} "
                       "winches: a device with another number discards the commands, "
                       "never learns this address and never answers)")


class HeldCommand:
    """What the drives missed while they held a command (module docs, "Each tick").

    The efforts meant since the last sent command, that one included, and how many ticks
    they cover (a lost sensor datagram's tick adds its own effort, unsent): over all of
    them the drive held one command, the one the next datagram's ``applied`` names. No
    allocation per tick."""

    def __init__(self, m: int) -> None:
        self.owed = np.zeros(m)
        self.ticks = 0
        self._comp = np.zeros(m)

    def compensation(self, applied: np.ndarray, known: np.ndarray) -> np.ndarray:
        """The impulse per tick to add to the next command: the efforts meant less the
        held one over those ticks, 0 on a winch whose applied command is not known (a
        buffer, overwritten by the next call)."""
        c = self._comp
        np.multiply(applied, self.ticks, out=c)
        np.subtract(self.owed, c, out=c)
        np.multiply(c, known, out=c)
        return c

    def meant(self, effort: np.ndarray, sent: bool) -> None:
        """The tick's effort: sent (the drive should apply it from now on), or not (its
        datagram was lost: the drive keeps what it held)."""
        if sent:
            np.copyto(self.owed, effort)
            self.ticks = 1
        else:
            np.add(self.owed, effort, out=self.owed)
            self.ticks += 1


def _check_fit(run: PlannedRun, sensor: SensorMessage, opts: SessionOptions) -> None:
    """Refuse a device whose first readings the model cannot explain (module docs)."""
    from ..estimation.plausibility import fit_readings

    robot = run.robot
    fit = fit_readings(robot, sensor.position, sensor.tension,
                       np.asarray(run.reference.theta[0], float))
    problems = fit.problems(list(robot.cable_names), list(robot.joint_names),
                            joint_units=["m" if kind == "prismatic" else "rad"
                                         for kind in robot.joint_kinds])
    if problems:
        raise RefusedError(f"the first readings of {opts.device[0]}:{opts.device[1]} do not "
                           f"fit the model of {robot.config.file or 'the cable file'}: "
                           + "; ".join(problems) + ". Is the device running this robot, "
                           "at rest? (--force drives it anyway)")


class _Loop:
    """The session's loop and its counters (:func:`run_session`)."""

    def __init__(self, run: PlannedRun, opts: SessionOptions, link: UdpLink,
                 sensor: SensorMessage, cmd: CommandMessage, gate: Validator, rec: Any,
                 writer: Any, est: Any, K: int, t0: float, dt: float, link_timeout: float,
                 deadline_ns: int) -> None:
        self.plan, self.opts, self.link = run, opts, link
        self.sensor, self.cmd, self.gate = sensor, cmd, gate
        self.rec, self.writer, self.est = rec, writer, est
        self.K, self.t0, self.dt = K, t0, dt
        self.link_timeout = link_timeout
        self.deadline_ns = deadline_ns
        self.hist = np.zeros(HIST_US + 1, dtype=np.int64)
        self.wake = np.zeros(HIST_US + 1, dtype=np.int64)   # its part before the loop has it
        self.done = 0                  # ticks recorded
        self.sent = 0
        self.misses = 0
        self.lost_ticks = 0
        self.watchdog_trips = 0
        self.interrupted = False
        self.link_lost = False
        self.link_trip: dict[str, float] | None = None
        self.device_modes: dict[str, int] = {}
        self.wall = 0.0
        self.on_started: Callable[[], None] | None = None
        self.compute_ns = np.zeros(0, dtype=np.int64)
        self.supervisor_ns = np.zeros(0, dtype=np.int64)

    # ----------------------------------------------------------------------------------
    def prime(self) -> None:
        """Start the supervisor and the controller on the readings of the connection: the
        device holds its plant still until the first RUN command, so they are tick 0's
        (their set-up, the supervisor's bases along the plan included, is not timed)."""
        sensor, sup, ctrl = self.sensor, self.plan.supervisor, self.plan.controller
        q, dq, T = (sensor.position.copy(), sensor.velocity.copy(), sensor.tension.copy())
        if sup is not None:
            sup.reset(q, dq, T, sensor.effort.copy())
        ctrl.start(q, dq, T)

    def stop_device(self, mode: Mode) -> None:
        """Send ``mode`` (a stop or a hold) a few times: the last commands of the session."""
        cmd = self.cmd
        cmd.mode = int(mode)
        cmd.effort[:] = 0.0
        for _ in range(3):
            cmd.advance()
            cmd.stamp_ns = now_ns()
            self.link.send(cmd.encode())

    def run(self) -> None:  # noqa: C901 - the hot loop, in one piece on purpose
        run, rec, writer = self.plan, self.rec, self.writer
        robot, ctrl, sup = run.robot, run.controller, run.supervisor
        sensor, cmd, gate, link = self.sensor, self.cmd, self.gate, self.link
        sock = link.sock
        n, m, K, dt, t0 = robot.n_dof, robot.n_cables, self.K, self.dt, self.t0
        dt_ns = int(round(dt * 1e9))
        spin_ns = self.opts.spin_ns
        timeout_ns = int(round(self.link_timeout * 1e9))
        deadline_ns = self.deadline_ns
        hist, top, wake = self.hist, HIST_US, self.wake
        torque_max = np.asarray(robot.winch.torque_max, float) * np.ones(m)
        neg_torque_max = -torque_max
        q_meas, dq_est, T_meas, effort = np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m)

        def carry_on() -> None:
            """The readings one tick on, for a datagram that did not come: the angles at
            their rates, the rest held."""
            q_meas[:] += dt * dq_est

        tau_sat = np.zeros(m)
        z = np.zeros(2 * (n + m))
        est = self.est = _estimate_of(run)    # after prime(): start() may make it anew
        no_estimate = np.full(2 * n, np.nan)
        has_ee = robot.end_effector is not None
        ee_name = str(robot.end_effector)
        tick, record, task_q = ctrl.tick, rec.record, ctrl.task_q
        clock, cpu, wall_ns = now_ns, time.thread_time_ns, time.time_ns
        watchdog_bit, brake_bit = int(DeviceStatus.WATCHDOG), int(DeviceStatus.BRAKE)
        estop_bit = int(DeviceStatus.ESTOP_INPUT)
        RUN, STOP = int(Mode.RUN), int(Mode.PROTECTIVE_STOP)
        compute = np.zeros(K, dtype=np.int64)
        supervising = np.zeros(K, dtype=np.int64)
        self.compute_ns, self.supervisor_ns = compute, supervising

        # the commands sent, by seq (the last RING of them): the effort each winch applied
        # is compared with the command its datagram says it applied (``applied``), which is
        # an earlier one after a lost command; one the session does not know is a zero
        sent_seq = np.zeros(RING, dtype=np.int64)
        sent_effort = np.zeros((RING, m))
        applied_cmd = np.zeros(m)
        applied = sensor.applied
        slot_mask = RING - 1
        same = np.zeros(m, dtype=bool)
        compensate = self.opts.compensate_held
        held = HeldCommand(m)
        known = np.zeros(m, dtype=bool)   # the applied command is one the session sent
        held_ok = [False]             # the last tick was the controller's, in RUN

        def take() -> None:
            np.copyto(q_meas, sensor.position)
            np.copyto(dq_est, sensor.velocity)
            np.copyto(T_meas, sensor.tension)
            np.copyto(effort, sensor.effort)
            last = cmd.seq
            np.equal(applied, last, out=same)
            if same.all() and sent_seq[last & slot_mask] == last:
                np.copyto(applied_cmd, sent_effort[last & slot_mask])   # the usual tick
                known[:] = True
                return
            for j in range(m):
                a = int(applied[j])
                slot = a & slot_mask
                known[j] = bool(a) and sent_seq[slot] == a
                applied_cmd[j] = sent_effort[slot, j] if known[j] else 0.0

        def step(k: int, send: bool, arrival_rt: int) -> None:
            """Tick k on the readings held; its command sent when ``send``."""
            i = k - rec.offset
            tk = t0 + k * dt
            p0 = cpu()
            c0 = clock()
            mode = RUN
            tau = ctrl.tau
            if self.link_lost:                 # the device stops: no controller any more
                mode = STOP
                source: Any = ctrl
                c1 = clock()
            elif sup is None:
                tau = tick(k, tk, q_meas, dq_est, T_meas)
                source = ctrl
                c1 = clock()
            else:
                if sup.state == 0:
                    tau = tick(k, tk, q_meas, dq_est, T_meas)
                c1 = clock()
                sup.commanded(applied_cmd)
                tau = sup.check(k, tk - t0, q_meas, dq_est, T_meas, tau, effort, cpu() - p0)
                source = ctrl if sup.reaction is None else sup.reaction
            if send and compensate and mode == RUN and source is ctrl and held_ok[0]:
                # the impulse the drive missed since the last sent command: it applied the
                # command ``applied`` names over those ticks, not the ones meant (a lost
                # command, or lost sensor datagrams whose ticks sent none); added to this
                # command, on the winches whose applied command the session knows
                np.add(tau, held.compensation(applied_cmd, known), out=tau_sat)
                np.minimum(tau_sat, torque_max, out=tau_sat)
            else:
                np.minimum(tau, torque_max, out=tau_sat)
            np.maximum(tau_sat, neg_torque_max, out=tau_sat)
            if mode == STOP:
                tau_sat[:] = 0.0
            held.meant(tau_sat, send)
            held_ok[0] = mode == RUN and source is ctrl
            if send:
                cmd.effort[:] = tau_sat
                cmd.mode = mode
                cmd.ack = sensor.seq
                slot = cmd.advance() & slot_mask
                sent_seq[slot] = cmd.seq
                sent_effort[slot] = tau_sat
                cmd.stamp_ns = clock()
                datagram = cmd.encode()
                # the command is out when the kernel has it (on loopback the send call
                # goes on to deliver it to the device, which is the device's time)
                lat = wall_ns() - arrival_rt
                link.send(datagram)
                self.sent += 1
                us = lat // 1000
                hist[us if 0 <= us < top else top] += 1
                if lat > deadline_ns:
                    self.misses += 1
            c2 = clock()
            compute[k] = c2 - c0
            supervising[k] = c2 - c1
            # the record (after the command: it does not delay it)
            x = est.x if est is not None else no_estimate
            z[:n] = x[:n]
            z[n:n + m] = q_meas
            z[n + m:2 * n + m] = x[n:]
            z[2 * n + m:] = dq_est
            theta = x[:n]
            B = robot.attachment_points(theta)
            ee = robot.frame_position(ee_name, theta) if has_ee else None
            record(k, z, q_meas, tau_sat, (T_meas, B, ee), source, T_meas, task_q(k))
            rec.status[i] = ctrl.status
            rec.tick_ns[i] = c2 - c0
            rec.supervisor_ns[i] = c2 - c1
            rec.safety[i] = 0 if sup is None else sup.state
            self.done = k + 1
            if rec.full(k) and k + 1 < K:
                writer.hand(k + 1)

        # tick 0: the next datagram, answered at once (the device starts on it)
        start_wall = time.perf_counter()
        while True:
            if not wait_until(sock, clock() + timeout_ns, spin_ns):
                raise RefusedError("the device stopped sending after it answered")
            stamp = 0
            while True:
                r = link.recv_stamped(gate.buffer)
                if r is None:
                    break
                if gate.submit(r[0]):
                    stamp = r[1]
            if stamp:
                break
        arrival = clock() - (wall_ns() - stamp)
        seq0 = sensor.seq
        take()
        self._status(sensor.status, 0)
        step(0, True, stamp)
        if self.on_started is not None:
            self.on_started()                         # told once tick 0's command is out
        k_last = 0
        started = False
        braked = 0                                 # datagrams with the brakes on, after a trip
        due = arrival + dt_ns                      # when the next datagram is expected
        while k_last + 1 < K:
            # wait for the next datagram: sleep, spin around when it is due, then sleep
            # again until the link monitor's deadline
            limit = arrival + timeout_ns if not self.link_lost else clock() + dt_ns
            got = wait_until(sock, min(due + spin_ns, limit), spin_ns, due - spin_ns)
            if not got:
                got = wait_until(sock, limit, 0)
            if not got:
                now = clock()
                if self.link_lost and now - arrival >= LOST_WAIT_NS:
                    break                          # the device does not come back
                if not self.link_lost and now - arrival >= timeout_ns:
                    self._trip(now, arrival, k_last)
                if self.link_lost:                 # keep asking the device to stop
                    self.stop_device(Mode.PROTECTIVE_STOP)
                continue
            fresh = False
            stamp = 0
            while True:
                r = link.recv_stamped(gate.buffer)
                if r is None:
                    break
                if gate.submit(r[0]):
                    fresh, stamp = True, r[1]
                    break                      # one at a time, in order
            if not fresh:
                continue                          # only rejected datagrams: nothing changed
            waited = wall_ns() - stamp                # kernel stamp -> the loop has it
            arrival = clock() - waited
            us = waited // 1000
            wake[us if 0 <= us < top else top] += 1
            if not started:
                if sensor.mode != RUN:         # tick 0's command not applied yet: again
                    cmd.ack = sensor.seq
                    slot = cmd.advance() & slot_mask
                    sent_seq[slot] = cmd.seq
                    sent_effort[slot] = cmd.effort
                    cmd.stamp_ns = clock()
                    link.send(cmd.encode())
                    continue
                started = True                 # the device ran one tick on tick 0's command
                seq0 = (sensor.seq - 1) & 0xFFFFFFFF
            k = (sensor.seq - seq0) & 0xFFFFFFFF
            due = arrival + dt_ns
            if k >= K:
                k = K - 1
                if k <= k_last:
                    break
            for j in range(k_last + 1, k):         # lost datagrams: their ticks, unsent,
                self.lost_ticks += 1                # on readings carried on at their rates
                self.misses += 1
                if not self.link_lost:
                    carry_on()
                step(j, False, stamp)
            self._status(sensor.status, k)
            take()
            if sup is not None and sensor.status & estop_bit:
                sup.e_stop()
            if self.link_lost and sensor.status & brake_bit:
                braked += 1
                if sup is not None:
                    sup.device_stopped(k * dt)
            if sensor.status & watchdog_bit and not self._wd:
                self.watchdog_trips += 1
            self._wd = bool(sensor.status & watchdog_bit)
            step(k, True, stamp)
            k_last = k
            if braked >= STOPPED_TICKS:
                break                              # stopped, and recorded so for a while
        self.wall = time.perf_counter() - start_wall

    _wd = False

    def _status(self, status: int, k: int) -> None:
        if k == 0:
            self._wd = bool(status & DeviceStatus.WATCHDOG)
            self.watchdog_trips += int(self._wd)

    def _trip(self, now: int, arrival: int, k_last: int) -> None:
        self.link_lost = True
        age = (now - arrival) * 1e-9
        t = k_last * self.dt + age
        self.link_trip = {"t_s": t, "silent_ms": age * 1e3,
                          "timeout_ms": self.link_timeout * 1e3}
        sup = self.plan.supervisor
        if sup is not None:
            sup.link_lost(t, age)
        self.stop_device(Mode.PROTECTIVE_STOP)

    # ----------------------------------------------------------------------------------
    def stats(self) -> dict[str, Any]:
        counts = self.gate.counts()
        return {
            "ticks": self.done,
            "commands_sent": self.sent,
            "deadline_misses": self.misses,
            "latency_us_p50": percentile_us(self.hist, 50.0),
            "latency_us_p99": percentile_us(self.hist, 99.0),
            "latency_us_p999": percentile_us(self.hist, 99.9),
            "latency_us_max": None if not self.hist.any() else
            float(np.flatnonzero(self.hist)[-1] + 1),
            "wake_us_p50": percentile_us(self.wake, 50.0),
            "wake_us_p99": percentile_us(self.wake, 99.0),
            "compute_us_p50": float(np.median(self.compute_ns[:self.done])) / 1e3
            if self.done else None,
            "compute_us_p99": float(np.percentile(self.compute_ns[:self.done], 99)) / 1e3
            if self.done else None,
            "packets_lost": int(counts["lost"]),
            "packets_rejected": int(self.gate.rejected),
            "rejected_by_class": {k: v for k, v in counts.items()
                                  if k not in ("accepted", "lost")},
            "watchdog_trips": self.watchdog_trips,
            "link_lost": self.link_lost,
            "link_trip": self.link_trip,
            "writer_stalls": self.writer.stalls,
            "kernel_stamps": self.link.kernel_stamps,
        }

    def metadata(self) -> dict[str, Any]:
        from ..sim.fields import CONVERGENCE_TOL, SLACK_TENSION
        from ..sim.loop import robot_record

        run = self.plan
        robot, ctrl, sup = run.robot, run.controller, run.supervisor
        done = self.done
        compute = self.compute_ns[:done]
        tick_us = float(np.median(compute)) / 1e3 if done else 0.0
        info: dict[str, Any] = {
            **robot_record(robot),
            "controller": ctrl.describe(),
            "dt_control": self.dt,
            "dt_plant": None,
            "integrator": None,
            "duration": (self.K - 1) * self.dt,
            "encoder": run.encoder.describe(),
            "load_cell": run.load_cell.describe(),
            "x0": None,
            "controller_tick_us_median": tick_us,
            "wall_time_s": self.wall,
            "realtime_factor": done * self.dt / self.wall if self.wall > 0 else None,
            "convergence_tol_rad": CONVERGENCE_TOL,
            "slack_tension_n": SLACK_TENSION,
            "diverged": False,
            "diverged_at_s": None,
            "controller_events": ctrl.events(),
            "faults": [],
        }
        info.update(run.info)
        info["faults"] = []
        if sup is not None:
            info["safety"] = sup.describe()
            info["supervisor_us_median"] = float(np.median(self.supervisor_ns[:done])) / 1e3 \
                if done else None
        opts = self.opts
        info["device"] = {
            "address": f"{opts.device[0]}:{opts.device[1]}",
            "bind": f"{self.link.address[0]}:{self.link.address[1]}",
            "link_timeout_s": self.link_timeout,
            "deadline_s": self.deadline_ns * 1e-9,
            "realtime": opts.realtime.describe(),
            "estimated_fields": list(ESTIMATED),
            "measured_fields": list(MEASURED),
            "interrupted": self.interrupted,
            "planned_faults": [f.describe() for f in run.faults],
            **self.stats(),
        }
        return info
