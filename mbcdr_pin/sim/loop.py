r"""The closed loop: a fixed-step plant, a sampled controller, the encoders, a Result.

:func:`simulate` runs the loop of the paper's Fig. 2. At each controller tick
:math:`t_k = k\,\Delta t_c` (default 1 kHz):

1. the encoders read the winch angles and estimate their rates
   (:class:`~mbcdr_pin.sim.sensors.Encoder`; the controller never sees the plant's state);
2. the controller computes the motor torque from the readings and reference sample k
   (its reference rate passes through the encoders' rate filter,
   :meth:`~mbcdr_pin.control.base.Controller.match_rate_filter`);
3. the plant saturates it at ``±torque_max`` and holds it (zero-order hold) for
   :math:`\Delta t_c / \Delta t_p` plant steps (default 0.5 ms, velocity Verlet,
   :mod:`mbcdr_pin.sim.plant`);
4. the tick is recorded (:class:`~mbcdr_pin.sim.recorder.Recorder`): the state, the
   plant's exact tensions, the attachment points and the end effector at :math:`t_k`,
   with what the controller computed from them;
5. every :data:`GUARD_EVERY` ticks, and whenever the recorder's buffer is full, the
   :class:`DivergenceGuard` looks at the rows just recorded: a non-finite value, a
   tension beyond :data:`TENSION_LIMIT_FACTOR` × t_max or a speed beyond a physical
   bound stops the run. The result then ends at the last sound tick and says
   ``diverged: true`` with the time;
6. a full buffer (:data:`~mbcdr_pin.sim.result_file.CHUNK_ROWS` ticks) is flushed, once
   checked: to memory, or with ``record_to`` appended to the result file
   (:mod:`mbcdr_pin.sim.result_file`), so that a run of any length holds one buffer of
   rows.

This module holds only the loop; the metrics (:mod:`mbcdr_pin.report.metrics`) and the
output files (:mod:`mbcdr_pin.report.outputs`) sit above it.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np

from ..config import validators
from ..control.base import Controller
from ..estimation.noise import SensorNoise
from ..exceptions import ConfigError
from ..model.robot import CableRobot
from ..safety.supervisor import Supervisor
from .faults import Fault, inject
from .fields import CONVERGENCE_TOL, SLACK_TENSION
from .plant import Plant
from .recorder import Recorder, RecordLayout
from .result import Result
from .result_file import CHUNK_ROWS, FileSink, MemorySink, ResultSink
from .run_meta import RunMeta
from .sensors import Encoder, LoadCell

__all__ = ["CONVERGENCE_TOL", "GUARD_EVERY", "LOOP_SPLIT", "TENSION_LIMIT_FACTOR",
           "DivergenceGuard", "LoopParts", "simulate"]

#: The parts of the loop's in-loop split (``loop_split_us_median`` of the run record),
#: in the order the summary prints them.
LOOP_SPLIT: Final = ("controller", "supervisor", "plant", "sensors", "recorder")
#: Below the overrun limit less this, a tick's wall time stands for its CPU time [ns].
CPU_CLOCK_MARGIN_NS: Final = 10_000
#: The guard looks at the recorded rows this often [ticks].
GUARD_EVERY: Final = 10
#: A tension above this many times the cable's t_max is not physical: the run diverged.
TENSION_LIMIT_FACTOR: Final = 10.0
#: Joint speeds above this are not physical for a limb or an arm [rad/s or m/s].
JOINT_SPEED_LIMIT: Final = 100.0
#: Winch speeds above this are not physical (about 100,000 rpm) [rad/s].
WINCH_SPEED_LIMIT: Final = 1.0e4


@dataclass
class DivergenceGuard:
    """Decides, from recorded rows, whether the simulation has diverged.

    Attributes:
        tension_limit: (m,) tensions above this are not physical [N].
        joint_speed_limit, winch_speed_limit: speeds above these are not physical.
        index: the first bad tick, once found.
        cause: a one-line reason, once found.
    """

    tension_limit: np.ndarray
    joint_speed_limit: float = JOINT_SPEED_LIMIT
    winch_speed_limit: float = WINCH_SPEED_LIMIT
    index: int | None = None
    cause: str = ""

    def check(self, rec: Recorder, start: int, stop: int) -> bool:
        """Ticks [start, stop) of ``rec`` (still in its buffer): True (and ``index``,
        ``cause`` set) if bad."""
        block = rec.block(start, stop)
        T = rec.view(block, "T")
        dth = rec.view(block, "dtheta")
        dq = rec.view(block, "dq")
        finite = np.asarray(np.isfinite(block).all(axis=1))
        over_T = np.asarray((T > self.tension_limit).any(axis=1))
        over_v = (np.abs(dth) > self.joint_speed_limit).any(axis=1) | \
            (np.abs(dq) > self.winch_speed_limit).any(axis=1)
        bad = ~finite | over_T | over_v
        if not bad.any():
            return False
        i = int(np.argmax(bad))
        self.index = start + i
        if not finite[i]:
            names = [name for name in rec.columns if not np.all(np.isfinite(
                rec.view(block[i:i + 1], name)))]
            self.cause = f"non-finite {', '.join(names)}"
        elif over_T[i]:
            j = int(np.argmax(T[i] / self.tension_limit))
            self.cause = (f"cable {j} tension {T[i, j]:.4g} N is beyond "
                          f"{TENSION_LIMIT_FACTOR:g} x t_max")
        else:
            self.cause = "a joint or winch speed beyond its physical bound"
        return True


def _check_steps(duration: Any, dt_control: Any, plant: Plant) -> tuple[float, float, int]:
    duration = validators.positive(duration, "duration", unit="s")
    dt_control = validators.positive(dt_control, "dt_control", unit="s")
    ratio = dt_control / plant.dt
    nsub = int(round(ratio))
    if nsub < 1 or abs(ratio - nsub) > 1e-6 * ratio:
        raise ConfigError(f"dt_control ({dt_control:g} s) must be an integer multiple of "
                          f"dt_plant ({plant.dt:g} s)", key="dt_plant", value=plant.dt)
    return duration, dt_control, nsub


def _check_reference(reference: Any, controller: Controller, K: int, dt_control: float,
                     duration: float) -> float:
    """The checks of the reference; returns its first tick's time t0 (tick k is at
    t0 + k dt_control: no array of the ticks, a long session has millions)."""
    t_ref = np.asarray(reference.t, dtype=float)
    n_ref = len(reference) if hasattr(reference, "__len__") else t_ref.size
    if n_ref < K:
        raise ConfigError(f"the reference has {n_ref} samples, the run needs {K} "
                          f"({duration:g} s at {dt_control:g} s)", key="reference",
                          value=n_ref)
    rows = min(K, t_ref.size)                 # a cyclic reference holds one period
    ticks = t_ref[0] + dt_control * np.arange(rows)
    if not np.allclose(t_ref[:rows], ticks, rtol=0.0, atol=1e-9 + 1e-12 * duration):
        raise ConfigError("the reference must be sampled at the controller ticks "
                          "(t[k] = t[0] + k dt_control)", key="reference")
    if controller.n_ticks < K:
        raise ConfigError("the controller's reference is shorter than the run",
                          key="reference", value=controller.n_ticks)
    return float(t_ref[0])


@dataclass(frozen=True)
class LoopParts:
    """The optional parts of a closed loop (:func:`simulate`).

    Attributes:
        encoder: the encoders (default: ideal, rate filter at its default cutoff). They
            start from the first reading and x0's winch rates, the run's declared
            initial condition.
        load_cell: the load cells, one per cable (default: ideal). They start settled on
            the plant's first tensions.
        supervisor: the safety supervisor (:mod:`mbcdr_pin.safety`), or None. It checks
            every tick within the tick's timing and may replace the controller's torque
            by its reaction's.
        faults: faults to inject (:mod:`mbcdr_pin.sim.faults`), each at the first tick at
            or after its time, before the sensors read it.
        progress: show a tqdm progress bar on stderr.
        meta: extra metadata (scenario name, ...) merged into ``Result.meta``.
        record_to: None (default): the Result is held in memory. A path: the ticks are
            streamed to this HDF5 result file (:mod:`mbcdr_pin.sim.result_file`) as the
            run goes, under a temporary name renamed into place at the end (an
            exception, Ctrl-C included, removes it), and the Result reads the file
            lazily.
        chunk_rows: the recorder's buffer [ticks], also the file's chunk length.
        probe: writes further columns each tick after the row
            (:class:`~mbcdr_pin.sim.active_patient.InteractionProbe`: ``columns``, a
            tuple of (name, width), and ``write(rec, k, t, plant, observed,
            controller)``), or None.
    """

    encoder: Encoder | None = None
    load_cell: LoadCell | None = None
    supervisor: Supervisor | None = None
    faults: Sequence[Fault] = ()
    progress: bool = False
    meta: Mapping[str, Any] | None = None
    record_to: str | Path | None = None
    chunk_rows: int = CHUNK_ROWS
    probe: Any = None


@dataclass(frozen=True)
class _Loop:
    """Everything :func:`_run` needs, checked by :func:`simulate`."""

    robot: CableRobot
    reference: Any
    controller: Controller
    plant: Plant
    encoder: Encoder
    load_cell: LoadCell
    supervisor: Supervisor | None
    faults: Sequence[Fault]
    progress: bool
    meta: Mapping[str, Any] | None
    K: int
    t0: float
    nsub: int
    x0: np.ndarray
    duration: float
    dt_control: float
    probe: Any = None


def simulate(robot: CableRobot, reference: Any, controller: Controller, plant: Plant, *,
             duration: float, dt_control: float = 1e-3, x0: np.ndarray | None = None,
             parts: LoopParts | None = None) -> Result:
    r"""Run the closed loop for ``duration`` seconds and record every controller tick.

    Args:
        robot: the controller's robot (names, bounds, anchors and files for the metadata).
        reference: the reference sampled at the ticks, ``reference.t[k] = k dt_control``,
            with at least ``round(duration / dt_control) + 1`` samples.
        controller: the controller (reset before the run).
        plant: the plant; ``dt_control`` must be an integer multiple of its step.
        duration: simulated time [s] (> 0). Ticks at 0, dt_control, ..., duration.
        dt_control: controller period [s] (default 1 ms).
        x0: initial state ``[theta, dtheta, q, dq]`` (default: on the reference, the
            winches at the controller's compensated q_d(0), dq_d(0)).
        parts: the sensors, the supervisor, the faults, the metadata and where the
            ticks go (:class:`LoopParts`; default: ideal sensors, no supervisor, no
            fault, in memory).

    Returns:
        A :class:`~mbcdr_pin.sim.result.Result` with the fields of
        :data:`~mbcdr_pin.sim.result.FIELDS` at the ticks run (all of them, or up to the
        last sound tick when the run diverged: ``meta.diverged``,
        ``meta.diverged_at_s``, ``meta.divergence``, :class:`~mbcdr_pin.sim.run_meta.
        RunMeta`).
    """
    parts = LoopParts() if parts is None else parts
    duration, dt_control, nsub = _check_steps(duration, dt_control, plant)
    K = int(round(duration / dt_control)) + 1
    n, m = robot.n_dof, robot.n_cables
    if plant.n != n or plant.m != m or controller.m != m:
        raise ConfigError("robot, plant and controller disagree on n and m", key="plant")
    t0 = _check_reference(reference, controller, K, dt_control, duration)
    if x0 is None:
        q0, dq0, _ = controller.desired(0)
        x0 = plant.pack(reference.theta[0], reference.dtheta[0], q0, dq0)
    x0 = np.asarray(x0, dtype=float)
    encoder = parts.encoder if parts.encoder is not None else Encoder(m)
    if encoder.m != m:
        raise ConfigError(f"the encoder has {encoder.m} channels, the robot {m} cables",
                          key="encoder")
    load_cell = parts.load_cell if parts.load_cell is not None else LoadCell(m)
    if load_cell.m != m:
        raise ConfigError(f"the load cells have {load_cell.m} channels, the robot {m} "
                          "cables", key="load_cell")

    estimator = getattr(controller, "estimator", None)
    labels = {"joint_names": list(robot.joint_names), "cable_names": list(robot.cable_names)}
    sink: ResultSink = MemorySink() if parts.record_to is None else \
        FileSink(parts.record_to, parts.chunk_rows, labels=labels)
    loop = _Loop(robot, reference, controller, plant, encoder, load_cell, parts.supervisor,
                 parts.faults, parts.progress, parts.meta, K, t0, nsub, x0, duration,
                 dt_control, parts.probe)
    layout = RecordLayout(K, n, m, end_effector=robot.end_effector is not None,
                          estimate=estimator is not None, guides=len(robot.guide_cables),
                          extras=() if parts.probe is None else tuple(parts.probe.columns))
    try:
        return _run(loop, Recorder(layout, t0=t0, dt=dt_control, reference=reference,
                                   sink=sink, chunk_rows=parts.chunk_rows))
    except BaseException:
        sink.discard()
        raise


def _run(loop: _Loop, rec: Recorder) -> Result:
    """The loop of :func:`simulate` (arguments checked), recording into ``rec``."""
    robot, controller, plant = loop.robot, loop.controller, loop.plant
    encoder, load_cell, supervisor = loop.encoder, loop.load_cell, loop.supervisor
    faults, progress, meta = loop.faults, loop.progress, loop.meta
    probe = loop.probe
    K, t0, nsub, x0 = loop.K, loop.t0, loop.nsub, loop.x0
    dt_control = loop.dt_control
    n, m = robot.n_dof, robot.n_cables
    guard = DivergenceGuard(TENSION_LIMIT_FACTOR * np.asarray(robot.t_max, float))
    controller.match_sensors(SensorNoise(encoder.step, encoder.noise_std, load_cell.noise_std,
                                         load_cell.resolution))
    controller.match_rate_filter(dt_control, encoder.cutoff_hz)
    controller.reset()
    pending = sorted(faults, key=lambda f: f.time)
    injected: list[dict[str, Any]] = []
    plant.reset(x0, t0=t0)
    encoder.reset(plant.q, dt_control, dq0=x0[2 * n + m:])
    load_cell.reset(plant.observe()[0], dt_control)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=K, file=sys.stderr, unit="tick", desc="simulate",
                   mininterval=0.25)
    clock = time.perf_counter_ns
    cpu = time.thread_time_ns
    tick = controller.tick
    measure = encoder.measure
    weigh = load_cell.measure
    start = controller.start
    set_torque = plant.set_torque
    observe = plant.observe
    advance = plant.advance
    record = rec.record
    guide_points = plant.guide_points if rec.guides else None
    task_q = controller.task_q
    z = plant.z
    checked = 0
    done = K
    tick_ns, supervisor_ns, safety_codes, status = rec.tick_ns, rec.supervisor_ns, \
        rec.safety, rec.status
    split = rec.split_ns
    cpu_exact_ns = math.inf if supervisor is None else \
        float(supervisor.settings.overrun) * 1e9 - CPU_CLOCK_MARGIN_NS
    rec.prepare()                             # the result file's datasets, before the clock
    wall0 = time.perf_counter()
    t_end = clock()
    for k in range(K):
        i = k - rec.offset                    # the tick's row in the recorder's buffer
        tk = t0 + k * dt_control              # the tick's time
        while pending and tk - t0 >= pending[0].time - 1e-9:
            fault = pending.pop(0)
            inject(fault, plant, encoder, load_cell, supervisor)
            injected.append({**fault.describe(), "injected_s": tk - t0})
        obs = observe()                       # the plant's state at t_k (not the torque)
        s1 = clock()
        q_meas, dq_est = measure(plant.q)
        T_meas = weigh(obs[0])
        if k == 0:                            # the first readings (not timed)
            if supervisor is not None:
                supervisor.reset(q_meas, dq_est, T_meas, plant.tau)
            start(q_meas, dq_est, T_meas)
            s1 = clock()
        c0 = clock()
        if supervisor is None:
            tau = tick(k, tk, q_meas, dq_est, T_meas)
            c1 = c2 = clock()
            source: Any = controller
        else:
            # the overrun monitor reads the tick's CPU time: on a shared machine the wall
            # clock also counts the time the process waits for a core
            p0 = cpu()
            if supervisor.state == 0:           # running: the controller is in charge
                tau = tick(k, tk, q_meas, dq_est, T_meas)
            c1 = clock()
            # a tick's CPU time is at most its wall time: within the limit (less a margin
            # for the clock reads) the wall time decides the same, without a second
            # reading of the CPU clock (a system call)
            busy = c1 - c0
            tau = supervisor.check(k, tk - t0, q_meas, dq_est, T_meas, tau,
                                   plant.tau, busy if busy < cpu_exact_ns else cpu() - p0)
            c2 = clock()
            supervisor_ns[i] = c2 - c1
            safety_codes[i] = supervisor.state
            source = controller if supervisor.reaction is None else supervisor.reaction
        tick_ns[i] = c2 - c0
        tau_sat = set_torque(tau)
        r0 = clock()
        record(k, z, q_meas, tau_sat, obs, source, T_meas, task_q(k),
               guide_points() if guide_points is not None else None)
        if probe is not None:
            probe.write(rec, k, tk, plant, obs, controller)
        status[i] = controller.status
        full = k + 1 - rec.offset >= rec.capacity          # rec.full(k)
        if k + 1 - checked >= GUARD_EVERY or k + 1 == K or full:
            if guard.check(rec, checked, k + 1):
                done = guard.index if guard.index is not None else k
                break
            checked = k + 1
        if full and k + 1 < K:               # checked: hand the buffer to the sink
            rec.flush(k + 1)
            i = k - rec.offset               # the flush emptied the buffer: a spare row
        r1 = clock()
        if k + 1 < K:
            advance(nsub)                     # the sub-steps, and the next observation
        if bar is not None and k % 100 == 99:
            bar.update(100)
        t_plant = t_end
        t_end = clock()
        row = split[i]        # (after a flush, a spare row: that tick is not counted)
        row[0] = c1 - c0                      # the controller (SPLIT's order)
        row[1] = (s1 - t_plant) + (r0 - c2) + (t_end - r1)
        row[2] = c0 - s1
        row[3] = r1 - r0
        row[4] = t_end - t_plant              # the whole tick
    wall = time.perf_counter() - wall0
    if bar is not None:
        bar.update(max(0, done - bar.n))
        bar.close()

    rec.flush(done)
    sink = rec.sink
    # the medians read one column at a time and sort it in place (a long session's
    # columns are tens of MB each)
    tick_ns = sink.column("tick_ns")
    tick_us = float(np.median(tick_ns if tick_ns.size else rec.tick_ns[:1],
                              overwrite_input=True)) / 1e3
    del tick_ns
    info = _metadata(loop, tick_us, done, wall)
    split_us: dict[str, float | None] = rec.split_medians_us()
    info["load_cell"] = load_cell.describe()
    info["controller_events"] = controller.events()
    info["faults"] = injected + [{**f.describe(), "injected_s": None} for f in pending]
    if supervisor is not None:
        info["safety"] = supervisor.describe()
        running_ticks = sink.column("safety_state") == 0
        if running_ticks.size:
            running = sink.column("supervisor_ns")[running_ticks]
        else:
            running = rec.supervisor_ns[:1][rec.safety[:1] == 0]
        del running_ticks
        info["supervisor_us_median"] = \
            float(np.median(running, overwrite_input=True)) / 1e3 if running.size else None
        del running
    split_us["supervisor"] = info.get("supervisor_us_median")
    info["loop_split_us_median"] = {name: split_us.get(name) for name in LOOP_SPLIT}
    info["loop_us_per_plant_step"] = wall / (done * loop.nsub) * 1e6 if done else None
    tick_med = split_us.get("tick")
    info["loop_us_per_plant_step_median"] = None if tick_med is None else tick_med / loop.nsub
    if guard.index is not None:
        info.update({"diverged": True, "diverged_at_s": (t0 + guard.index * dt_control) - t0,
                     "divergence": guard.cause})
    if meta:
        info.update(meta)
    run_meta = RunMeta.from_dict(info)
    return Result(arrays=sink.finish(run_meta), meta=run_meta)


def robot_record(robot: CableRobot) -> dict[str, Any]:
    """The robot's part of a run's record (:class:`~mbcdr_pin.sim.run_meta.RunMeta`):
    names, bounds, anchors, end effector and the files; a simulation and a device
    session write it alike."""
    return {
        "scenario": None,
        "joint_names": list(robot.joint_names),
        "cable_names": list(robot.cable_names),
        "t_min": np.asarray(robot.t_min).tolist(),
        "t_max": np.asarray(robot.t_max).tolist(),
        "torque_max": np.asarray(robot.winch.torque_max).tolist(),
        "anchors": np.asarray(robot.anchors).tolist(),
        "guide_cables": list(robot.guide_cables) if robot.guide_cables else None,
        "end_effector": robot.end_effector,
        "urdf": str(robot.urdf_path),
        "cables": None if robot.config.file is None else str(robot.config.file),
    }


def _metadata(loop: _Loop, tick_us: float, done: int, wall: float) -> dict[str, Any]:
    robot, controller, plant, encoder = loop.robot, loop.controller, loop.plant, loop.encoder
    x0, duration, dt_control = loop.x0, loop.duration, loop.dt_control
    sim_time = done * dt_control
    return {
        **robot_record(robot),
        "controller": controller.describe(),
        "dt_control": dt_control,
        "dt_plant": plant.dt,
        "integrator": plant.integrator,
        "duration": duration,
        "encoder": encoder.describe(),
        "x0": x0.tolist(),
        "controller_tick_us_median": tick_us,
        "wall_time_s": wall,
        "realtime_factor": sim_time / wall if wall > 0 else float("inf"),
        "convergence_tol_rad": CONVERGENCE_TOL,
        "slack_tension_n": SLACK_TENSION,
        "diverged": False,
        "diverged_at_s": None,
    }
