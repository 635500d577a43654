r"""The device emulator: the simulated plant served over the wire protocol, at 1 kHz.

:class:`Emulator` is what ``mbcdr emulator`` runs. It holds the plant, the encoders, the
load cells and the faults of a planned run (:func:`~mbcdr_pin.sim.scenarios.
plan_scenario`: the same as ``mbcdr run`` for the same robot and scenario), and behaves
as a drive would. Each tick of its own clock (``dt_control``, monotonic, sleep-then-spin
to the tick):

1. it samples the plant (encoders, load cells) and sends a sensor datagram to the
   controller (the sender of the first valid command, or the given peer);
2. it waits for the command that answers that datagram (``ack`` = its ``seq``) until
   its window has passed (default :data:`COMMAND_WINDOW` of the tick); a command that
   comes later, or not at all, leaves the last valid one in force for this tick (counted
   as ``late``);
3. its watchdog, armed by the first ``RUN`` command (before it the plant is braked
   anyway): no valid command for ``watchdog`` [s] (default :data:`DEFAULT_WATCHDOG`) →
   motors off, brakes on, status bit ``WATCHDOG``, mode ``IDLE``, latched for the rest
   of the session;
4. it steps the plant over the tick under the command's mode: ``RUN`` applies the
   efforts (zero-order hold, as ``mbcdr run`` does); ``HOLD``, ``PROTECTIVE_STOP``,
   ``ESTOP`` and ``IDLE`` brake every winch (:meth:`Emulator._brake`: each drum is held
   at its angle, so each cable keeps its length while the limb moves on the elastic
   cables).

So the command of tick k acts over [t_k, t_k+1) exactly as in the in-process loop when
it arrives within the window: a session on loopback reproduces ``mbcdr run``.

The plant stays at the run's initial state, braked, until the first ``RUN`` command:
that instant is the session's time 0 (the faults' and ``link_drop``'s times count from
it). :class:`LinkFaults` damages the link: each datagram, either way, is lost with
probability ``loss``; every datagram is lost during ``drop``; the sensor datagrams leave
``delay`` late; one in ``reorder`` swaps places with the next. The random draws are
seeded. A fault of the supervisor's input (``e-stop``) sets the ``ESTOP_INPUT`` bit.
"""

from __future__ import annotations

import collections
import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

import numpy as np

from ..exceptions import ConfigError
from .link import Address, UdpLink
from .protocol import CommandMessage, DeviceStatus, Mode, SensorMessage, WinchStatus
from .realtime import DEFAULT_SPIN_NS, now_ns, wait_until
from .validator import Validator

if TYPE_CHECKING:
    from ..sim.scenarios import PlannedRun

__all__ = ["COMMAND_WINDOW", "DEFAULT_WATCHDOG", "Emulator", "EmulatorReport", "LinkFaults"]

#: The device's watchdog: no valid command for this long → motors off, brakes on [s].
DEFAULT_WATCHDOG: Final = 0.05
#: The share of a tick the device waits for its command before it holds the last one.
COMMAND_WINDOW: Final = 0.5
#: Rows of one block of the truth record.
_BLOCK: Final = 4096


@dataclass(frozen=True)
class LinkFaults:
    """What the emulator does to the link (module docs).

    Attributes:
        loss: the probability that a datagram (either way) is lost, in [0, 1).
        drop: ``(t0, duration)`` [s]: every datagram is lost in [t0, t0 + duration) of
            the session's time, or None.
        delay: each sensor datagram leaves this late [s] (>= 0).
        reorder: the probability that a sensor datagram is held back and sent after the
            next one, in [0, 1).
        seed: the seed of the draws.
    """

    loss: float = 0.0
    drop: tuple[float, float] | None = None
    delay: float = 0.0
    reorder: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("loss", "reorder"):
            v = getattr(self, name)
            if not 0.0 <= v < 1.0:
                raise ConfigError("must be a probability in [0, 1)", key=f"--{name}",
                                  value=v)
        if not 0.0 <= self.delay < 1.0:
            raise ConfigError("must be in [0, 1) s", key="--delay", value=self.delay)
        if self.drop is not None and not (self.drop[0] >= 0.0 and self.drop[1] > 0.0):
            raise ConfigError("expected T0,DURATION with T0 >= 0 and DURATION > 0 [s]",
                              key="--link-drop", value=self.drop)

    def describe(self) -> dict[str, Any]:
        return {"loss": self.loss, "drop": None if self.drop is None else list(self.drop),
                "delay_s": self.delay, "reorder": self.reorder, "seed": self.seed}


@dataclass
class EmulatorReport:
    """What happened in an emulator session (``device.json`` with ``--out``).

    Attributes:
        ticks: device ticks run (from launch); session_ticks: since the first RUN.
        started: a RUN command came; commands: the command validator's counts.
        late: ticks whose own command missed the window (the last one held).
        sensor_sent, sensor_lost: sensor datagrams sent, and lost to the link faults.
        commands_lost: commands lost to the link faults (never validated).
        watchdog_trips: each trip's session time [s] and how long no command came [s].
        overruns: ticks the device itself started late by more than a tick.
        final_mode: the device's mode at the end; braked: its brakes were on.
    """

    ticks: int = 0
    session_ticks: int = 0
    started: bool = False
    commands: dict[str, int] = field(default_factory=dict)
    late: int = 0
    sensor_sent: int = 0
    sensor_lost: int = 0
    commands_lost: int = 0
    watchdog_trips: list[dict[str, float]] = field(default_factory=list)
    overruns: int = 0
    final_mode: str = "IDLE"
    braked: bool = True
    link_faults: dict[str, Any] = field(default_factory=dict)
    watchdog_s: float = DEFAULT_WATCHDOG
    window_s: float = 0.0
    interrupted: bool = False

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


class Emulator:
    """A planned run's plant served as a device (module docs).

    Args:
        run: the planned run (its plant, sensors, faults, initial state and period).
        listen: the address to bind (exactly that one).
        peer: where the sensor datagrams go; None: the sender of the first valid command.
        watchdog: the watchdog time [s].
        link: the link faults.
        duration: stop after this much session time [s]: its ticks times the period,
            which is the wall's time unless the clock slipped (None: run until
            interrupted).
        wait: stop this long after launch if no session started [s] (None: wait).
        record: keep the plant's truth at every session tick (:meth:`truth`).
        window: how long each tick waits for its command [s] (None: :data:`COMMAND_WINDOW`
            of a tick). A longer window than the tick makes the device wait for a late
            controller (its clock slips), which keeps a session on a loaded machine in
            step with the in-process loop; it must stay below the controller's link
            timeout.
        spin_ns: the spinning stretch before each deadline [ns].
    """

    def __init__(self, run: PlannedRun, listen: Address, *, peer: Address | None = None,
                 watchdog: float = DEFAULT_WATCHDOG, link: LinkFaults | None = None,
                 duration: float | None = None, wait: float | None = None,
                 record: bool = False, window: float | None = None,
                 spin_ns: int = DEFAULT_SPIN_NS) -> None:
        if not watchdog > 0.0:
            raise ConfigError("must be > 0 [s]", key="--watchdog", value=watchdog)
        self.run = run
        self.plant = run.plant
        self.encoder, self.load_cell = run.encoder, run.load_cell
        self.faults = sorted(run.faults, key=lambda f: f.time)
        self.dt = float(run.dt_control)
        self.nsub = int(round(self.dt / self.plant.dt))
        self.n, self.m = run.robot.n_dof, run.robot.n_cables
        self.watchdog = float(watchdog)
        self.window = COMMAND_WINDOW * self.dt if window is None else float(window)
        if not 0.0 < self.window < self.watchdog:
            raise ConfigError(f"the command window must be in (0, {self.watchdog * 1e3:g}) "
                              "ms (the watchdog)", key="--window", value=window)
        self.link_faults = LinkFaults() if link is None else link
        self.duration, self.wait = duration, wait
        self.record = record
        self.spin_ns = int(spin_ns)
        self.link = UdpLink(listen, peer)
        self.address = self.link.address
        self.report = EmulatorReport(link_faults=self.link_faults.describe(),
                                     watchdog_s=self.watchdog, window_s=self.window)
        self._blocks: list[np.ndarray] = []
        self._rows = 0

    # ----------------------------------------------------------------------------------
    def _x0(self) -> np.ndarray:
        run = self.run
        if run.x0 is not None:
            return np.asarray(run.x0, float)
        q0, dq0, _ = run.controller.desired(0)
        return self.plant.pack(run.reference.theta[0], run.reference.dtheta[0], q0, dq0)

    def _brake(self, q_held: np.ndarray) -> None:
        """One tick with every drum held at ``q_held`` and the motors off: after each
        plant step the winches' angles and rates are set back (a brake that holds)."""
        plant, n, m = self.plant, self.n, self.m
        for _ in range(self.nsub):
            plant.step()
            x = plant.x
            x[2 * n:2 * n + m] = q_held
            x[2 * n + m:] = 0.0
            plant.reset(x.copy(), t0=plant.t)

    def truth(self) -> dict[str, np.ndarray]:
        """The plant's state at every session tick: ``t`` [s], ``theta``, ``dtheta``,
        ``q``, ``dq``, ``T`` (exact), ``tau`` (applied over the tick), ``mode``."""
        n, m = self.n, self.m
        rows = np.concatenate(self._blocks)[: self._rows] if self._blocks else \
            np.zeros((0, 2 + 2 * n + 4 * m))
        c = np.cumsum([0, 1, n, n, m, m, m, m, 1])
        names = ("t", "theta", "dtheta", "q", "dq", "T", "tau", "mode")
        out = {k: rows[:, c[i]:c[i + 1]] for i, k in enumerate(names)}
        out["t"] = out["t"][:, 0]
        out["mode"] = out["mode"][:, 0].astype(np.int8)
        return out

    def write(self, out: str | Path) -> list[Path]:
        """``truth.npz`` (with ``record``) and ``device.json`` in ``out``."""
        from ..files import atomic_write_text

        folder = Path(out)
        folder.mkdir(parents=True, exist_ok=True)
        files = []
        if self.record:
            path = folder / "truth.npz"
            tmp = folder / ".truth.tmp.npz"
            arrays: dict[str, Any] = {**self.truth(),
                                      "joint_names": np.array(self.run.robot.joint_names),
                                      "cable_names": np.array(self.run.robot.cable_names)}
            np.savez(tmp, **arrays)
            tmp.replace(path)
            files.append(path)
        files.append(atomic_write_text(folder / "device.json",
                                       json.dumps(self.report.to_dict(), indent=1) + "\n"))
        return files

    # ----------------------------------------------------------------------------------
    def serve(self, stop: Callable[[], bool] | None = None) -> EmulatorReport:
        """Run the device until ``duration``, ``wait``, ``stop()`` or Ctrl-C (then
        ``report.interrupted``); the report."""
        try:
            self._serve(stop)
        except KeyboardInterrupt:
            self.report.interrupted = True
        finally:
            self.link.close()
        return self.report

    def _serve(self, stop: Callable[[], bool] | None) -> None:  # noqa: C901 - one loop
        from ..sim.faults import inject
        from ..variants import FAULTS

        plant, encoder, load_cell, rep = self.plant, self.encoder, self.load_cell, \
            self.report
        n, m, nsub = self.n, self.m, self.nsub
        lf = self.link_faults
        rng = np.random.default_rng(lf.seed)
        sock, link = self.link.sock, self.link
        sensor, command = SensorMessage(m), CommandMessage(m)
        gate = Validator(command)
        x0 = self._x0()
        plant.reset(x0, t0=0.0)
        encoder.reset(plant.q, self.dt, dq0=x0[2 * n + m:])
        q_meas, dq_est = encoder.measure(plant.q)        # the reset reading
        T_meas = load_cell.reset(plant.observe()[0], self.dt)
        sensor.position[:], sensor.velocity[:], sensor.tension[:] = q_meas, dq_est, T_meas
        effort = np.zeros(m)
        effort_seq = 0              # the seq of the command whose efforts ``effort`` holds
        applied = 0                 # ... of the one the drives held over the last tick
        torque_max = np.asarray(self.run.robot.winch.torque_max, float) * np.ones(m)
        q_held = plant.q.copy()
        pending = list(self.faults)
        mode = Mode.IDLE
        started, tripped, rejected_since = False, False, False
        estop_input = False
        dt_ns = int(round(self.dt * 1e9))
        window_ns = int(round(self.window * 1e9))
        watchdog_ns = int(round(self.watchdog * 1e9))
        delayed: collections.deque[tuple[int, bytes]] = collections.deque()
        held_back: bytes | None = None
        delay_ns = int(round(lf.delay * 1e9))
        launch = now_ns()
        session0 = 0
        last_valid = launch
        next_tick = launch
        width = 2 + 2 * n + 4 * m

        def session_t() -> float:
            """The device's time since the first RUN (its ticks: a slipped clock's too)."""
            return rep.session_ticks * self.dt if started else -1.0

        def link_down(t: float) -> bool:
            if lf.drop is not None and lf.drop[0] <= t < lf.drop[0] + lf.drop[1]:
                return True
            return lf.loss > 0.0 and rng.random() < lf.loss

        def out(data: bytes | bytearray | memoryview) -> None:
            if delay_ns:
                delayed.append((now_ns() + delay_ns, bytes(data)))
            else:
                link.send(data)

        def release() -> None:
            t = now_ns()
            while delayed and delayed[0][0] <= t:
                link.send(delayed.popleft()[1])

        def receive(seq: int) -> bool:
            """Read every waiting command; True once the one that acks ``seq`` came."""
            nonlocal mode, started, session0, last_valid, rejected_since, q_held, effort_seq
            answered = False
            while True:
                got = link.recv_into(gate.buffer)
                if got is None:
                    return answered
                if link_down(session_t()):
                    rep.commands_lost += 1
                    continue
                if not gate.submit(got):
                    rejected_since = True
                    continue
                last_valid = now_ns()
                if link.peer is None:
                    link.connect(link.sender)  # type: ignore[arg-type]
                if command.ack == seq:
                    answered = True
                if tripped or mode in (Mode.PROTECTIVE_STOP, Mode.ESTOP):
                    if command.mode == Mode.ESTOP and not tripped:
                        mode = Mode.ESTOP
                    continue                          # latched
                new = Mode(command.mode)
                if new == Mode.RUN:
                    np.copyto(effort, command.effort)
                    effort_seq = command.seq
                    if not started:
                        started, session0 = True, now_ns()
                elif mode == Mode.RUN or not started:
                    q_held = plant.q.copy()           # the brakes close where the drums are
                mode = new

        while True:
            now = now_ns()
            if stop is not None and stop():
                break
            if started and self.duration is not None and \
                    rep.session_ticks * self.dt >= self.duration - 1e-9:
                break                                  # the device's time, not the wall's
            if not started and self.wait is not None and now - launch >= self.wait * 1e9:
                break
            if now - next_tick > dt_ns:
                rep.overruns += 1
                next_tick = now                        # the clock slips, it does not race
            tick0 = next_tick
            next_tick += dt_ns
            rep.ticks += 1
            braked = not started or mode != Mode.RUN or tripped
            # 1. the plant at this tick, as the sensors see it
            if started:
                t = plant.t
                while pending and t >= pending[0].time - 1e-9:
                    fault = pending.pop(0)
                    if FAULTS.get(fault.kind).target == "supervisor":
                        estop_input = True            # the hardware e-stop input
                    else:
                        inject(fault, plant, encoder, load_cell, None)
                q_meas, dq_est = encoder.measure(plant.q)
                T_true = plant.observe()[0]
                T_meas = load_cell.measure(T_true)
                np.copyto(sensor.position, q_meas)
                np.copyto(sensor.velocity, dq_est)
                np.copyto(sensor.tension, T_meas)
            np.copyto(sensor.effort, plant.tau)
            sensor.applied[:] = applied
            bits = 0
            if tripped:
                bits |= DeviceStatus.WATCHDOG
            if braked:
                bits |= DeviceStatus.BRAKE
            if estop_input:
                bits |= DeviceStatus.ESTOP_INPUT
            if rejected_since:
                bits |= DeviceStatus.COMMAND_REJECTED
                rejected_since = False
            sensor.status = int(bits)
            sensor.mode = int(Mode.IDLE if tripped else mode)
            ws = np.where(np.abs(effort) > torque_max, int(WinchStatus.SATURATED), 0)
            if braked:
                ws |= int(WinchStatus.BRAKE)
            if plant.motor_enabled is not None and not np.all(plant.motor_enabled):
                ws |= np.where(plant.motor_enabled, 0, int(WinchStatus.DRIVE_FAULT))
            sensor.winch_status[:] = ws
            sensor.advance()
            sensor.stamp_ns = now_ns()
            datagram = sensor.encode()
            seq = sensor.seq
            if link.peer is not None:
                if link_down(session_t()):
                    rep.sensor_lost += 1
                elif held_back is None and lf.reorder > 0.0 and rng.random() < lf.reorder:
                    held_back = bytes(datagram)
                else:
                    out(datagram)
                    if held_back is not None:
                        out(held_back)
                        held_back = None
                    rep.sensor_sent += 1
            # 2. the command of this tick, until the window closes
            window_end = tick0 + window_ns
            answered = receive(seq)
            while not answered and now_ns() < window_end:
                release()
                wake = min(window_end, delayed[0][0]) if delayed else window_end
                if wait_until(sock, wake, self.spin_ns):
                    answered = receive(seq)
            if started and not answered and mode == Mode.RUN and not tripped:
                rep.late += 1
            # 3. the watchdog
            if started and not tripped and now_ns() - last_valid > watchdog_ns:
                tripped = True
                q_held = plant.q.copy()
                rep.watchdog_trips.append({"t_s": session_t(),
                                           "silent_s": (now_ns() - last_valid) * 1e-9})
            # 4. the plant over the tick
            if started:
                run_now = mode == Mode.RUN and not tripped
                if run_now:
                    plant.set_torque(effort)
                else:
                    plant.set_torque(np.zeros(m))
                # the command the drives hold, braked or not (0: none yet): a braked or
                # powerless winch applies none of it, which the motor monitor sees
                applied = effort_seq
                if self.record:
                    self._keep(width, plant, Mode.IDLE if tripped else mode)
                rep.session_ticks += 1
                if run_now:
                    for _ in range(nsub):
                        plant.step()
                else:
                    self._brake(q_held)
            # 5. to the next tick
            while True:
                release()
                t = now_ns()
                if t >= next_tick:
                    break
                wake = min(next_tick, delayed[0][0]) if delayed else next_tick
                left = wake - t
                if left > self.spin_ns:
                    time.sleep((left - self.spin_ns) * 1e-9)
        rep.started = started
        rep.commands = gate.counts()
        rep.final_mode = (Mode.IDLE if tripped else mode).name
        rep.braked = not started or mode != Mode.RUN or tripped

    def _keep(self, width: int, plant: Any, mode: int) -> None:
        """One row of the truth record (the state at the tick, the torque over it)."""
        i = self._rows % _BLOCK
        if i == 0:
            self._blocks.append(np.empty((_BLOCK, width)))
        row = self._blocks[-1][i]
        n, m = self.n, self.m
        row[0] = plant.t
        row[1:1 + n] = plant.theta
        row[1 + n:1 + 2 * n] = plant.dtheta
        row[1 + 2 * n:1 + 2 * n + m] = plant.q
        row[1 + 2 * n + m:1 + 2 * n + 2 * m] = plant.dq
        row[1 + 2 * n + 2 * m:1 + 2 * n + 3 * m] = plant.observe()[0]
        row[1 + 2 * n + 3 * m:1 + 2 * n + 4 * m] = plant.tau
        row[-1] = mode
        self._rows += 1
