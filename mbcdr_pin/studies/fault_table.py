r"""The single-fault table: every cable's break and every winch's motor loss, at moments
spread over the task, with the supervisor on, each judged from its logged arrays.

:func:`fault_table` runs one closed loop per fault (:func:`fault_cases`): the task's
scenario planned once per process (:func:`~mbcdr_pin.job.job_options`,
:func:`~mbcdr_pin.job.plan_job`), then, per fault, a fresh plant and fresh sensors with
that one fault, to the fault plus :data:`~mbcdr_pin.sim.scenarios.FAULT_TAIL`. The
moments are those of ``benchmarks/worst_cable_break.py``:

.. math:: t_i = t_s + \frac{i}{N}\,T_{task}, \qquad i = 0, \dots, N - 1,

with :math:`t_s` = :data:`~mbcdr_pin.sim.fault_presets.SETTLE`.

Each run is judged by :func:`judge_arrays` from the arrays of its Result, never from the
supervisor's own account: the detection time is the first tick at or after the fault
whose recorded ``safety_state`` is not ``running``; the time to rest is the time after
the fault from which every true joint speed stays below the rest speed to the end of the
run; the excursion is the largest distance of a true joint position outside the URDF's
limits after the fault; the peak tension is the largest true tension of any cable after
the fault (a broken cable carries none). A fault is **safe** (:class:`SafeTargets`) when
it is detected within 5 ms, the limb is at rest within 1 s of the fault, no joint is more
than 0.05 rad (or m) beyond its limits and no cable is above its t_max.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

import numpy as np

if TYPE_CHECKING:
    from ..model.robot import CableRobot
    from ..sim.result import Result
    from ..sim.scenarios import PlannedRun

__all__ = ["DEFAULT_KINDS", "DEFAULT_MOMENTS", "FaultCase", "FaultRow", "FaultTable",
           "SafeTargets", "fault_cases", "fault_moments", "fault_table", "judge_arrays",
           "judge_result", "run_case"]

#: The faults of the table, by default: a cable breaks, a winch's motor is lost.
DEFAULT_KINDS: Final = ("cable-break", "motor-loss")
#: Fault moments over the task, by default (as ``benchmarks/worst_cable_break.py``).
DEFAULT_MOMENTS: Final = 20


@dataclass(frozen=True)
class SafeTargets:
    """What a safe fault is.

    Attributes:
        detect_within: the supervisor leaves ``running`` within this of the fault [s].
        rest_within: every joint slower than ``rest_speed`` from this long after the
            fault on [s].
        rest_speed: the speed of a joint at rest [rad/s or m/s].
        rom_tolerance: no joint farther than this beyond its URDF limits [rad or m].
        t_max_factor: no cable above this times its t_max [-].
    """

    detect_within: float = 0.005
    rest_within: float = 1.0
    rest_speed: float = 0.05
    rom_tolerance: float = 0.05
    t_max_factor: float = 1.0


@dataclass(frozen=True)
class FaultCase:
    """One fault: its kind, its cable (winch) and its time [s]."""

    kind: str
    cable: str
    time: float


@dataclass(frozen=True)
class FaultRow:
    """One fault's figures, from its arrays (module docs).

    Attributes:
        kind, cable, time: the fault asked for; ``injected_s``: the tick it struck at.
        detection_s: from the fault to the supervisor's first non-running tick [s]
            (None: never).
        rest_s: from the fault to rest for good [s] (None: still moving at the end).
        excursion: the largest distance beyond the URDF limits after the fault [rad or
            m] (0: inside), ``excursion_joint`` and ``excursion_at_s``.
        peak_tension: the largest tension after the fault [N], ``peak_tension_cable``.
        peak_speed: the largest joint speed after the fault [rad/s or m/s],
            ``peak_speed_joint``.
        safe: every target met; ``failed``: the targets missed, one phrase each.
        final_state: the supervisor's state at the end (for reference only).
    """

    kind: str
    cable: str
    time: float
    injected_s: float
    detection_s: float | None
    rest_s: float | None
    excursion: float
    excursion_joint: str | None
    excursion_at_s: float | None
    peak_tension: float
    peak_tension_cable: str
    peak_speed: float
    peak_speed_joint: str
    safe: bool
    failed: tuple[str, ...] = ()
    final_state: str | None = None

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["failed"] = list(self.failed)
        return d


def _badness(row: FaultRow, targets: SafeTargets) -> tuple[float, ...]:
    """The order of the rows, worst largest: unsafe first; then the excursion beyond the
    tolerance, the time to rest (never = inf), the peak tension, the detection time."""
    rest = math.inf if row.rest_s is None else row.rest_s
    det = math.inf if row.detection_s is None else row.detection_s
    return (0.0 if row.safe else 1.0, row.excursion, rest, row.peak_tension, det)


@dataclass
class FaultTable:
    """The table: one row per fault, in the order of :func:`fault_cases`."""

    model: str
    rows: list[FaultRow]
    targets: SafeTargets
    t_max: float
    moments: int
    period: float
    jobs: int = 1
    notes: list[str] = field(default_factory=list)

    @property
    def n_safe(self) -> int:
        return sum(r.safe for r in self.rows)

    @property
    def all_safe(self) -> bool:
        return all(r.safe for r in self.rows)

    @property
    def worst(self) -> FaultRow:
        """The worst row (:func:`_badness`; the first of equals)."""
        return max(self.rows, key=lambda r: _badness(r, self.targets))

    @property
    def exit_status(self) -> int:
        """0: every fault safe; 1: at least one is not."""
        return 0 if self.all_safe else 1

    def worst_per_column(self) -> dict[str, FaultRow]:
        """The row with the worst figure of each column."""
        inf = math.inf

        def none_inf(v: float | None) -> float:
            return inf if v is None else v

        return {"detection_s": max(self.rows, key=lambda r: none_inf(r.detection_s)),
                "rest_s": max(self.rows, key=lambda r: none_inf(r.rest_s)),
                "excursion": max(self.rows, key=lambda r: r.excursion),
                "peak_tension": max(self.rows, key=lambda r: r.peak_tension),
                "peak_speed": max(self.rows, key=lambda r: r.peak_speed)}

    def verdict(self) -> str:
        """One line: all safe, or the count and the worst fault with its failures."""
        n = len(self.rows)
        if self.all_safe:
            return f"every fault safe ({n} of {n})"
        w = self.worst
        return (f"{n - self.n_safe} of {n} faults not safe; worst: {w.kind} of {w.cable} "
                f"at {w.time:.3f} s: {', '.join(w.failed)}")

    def lines(self) -> list[str]:
        """The printed table."""
        def f(v: float | None, spec: str, none: str = "never") -> str:
            return none if v is None else format(v, spec)

        head = (f"{'fault':<12} {'cable':<14} {'t [s]':>6} {'detect [ms]':>11} "
                f"{'rest [s]':>9} {'beyond ROM [rad|m]':>18} {'T peak [N]':<16} "
                f"{'speed peak [/s]':<16}  verdict")
        out = [head, "-" * len(head)]
        for r in self.rows:
            rom = "0" if r.excursion <= 0 else f"{r.excursion:.3f} {r.excursion_joint}"
            out.append(
                f"{r.kind:<12} {r.cable:<14} {r.time:6.3f} "
                f"{f(None if r.detection_s is None else r.detection_s * 1e3, '.1f'):>11} "
                f"{f(r.rest_s, '.3f', 'moving'):>9} {rom:>18} "
                f"{f'{r.peak_tension:.1f} {r.peak_tension_cable}':<16} "
                f"{f'{r.peak_speed:.2f} {r.peak_speed_joint}':<16}  "
                f"{'safe' if r.safe else 'NOT SAFE: ' + ', '.join(r.failed)}")
        t = self.targets
        tmax = np.atleast_1d(np.asarray(self.t_max, float))
        tmax_text = (f"{tmax[0]:g} N" if np.all(tmax == tmax[0])
                     else f"{tmax.min():g}-{tmax.max():g} N")
        out.append(f"safe: detected <= {t.detect_within * 1e3:g} ms, at rest (every joint "
                   f"< {t.rest_speed:g} rad/s or m/s) <= {t.rest_within:g} s after the "
                   f"fault, <= {t.rom_tolerance:g} rad (or m) beyond the URDF limits, no "
                   f"cable above its t_max ({tmax_text}); the speed peak is reported, "
                   "not judged")
        out.append(f"{self.n_safe} of {len(self.rows)} faults safe")
        return out

    def as_dict(self) -> dict[str, Any]:
        return {"model": self.model, "moments": self.moments, "period_s": self.period,
                "t_max": self.t_max, "targets": asdict(self.targets), "jobs": self.jobs,
                "n_faults": len(self.rows), "n_safe": self.n_safe,
                "verdict": self.verdict(),
                "worst": self.worst.as_dict() if self.rows else None,
                "rows": [r.as_dict() for r in self.rows], "notes": list(self.notes)}

    def to_csv(self, path: str | Path) -> Path:
        import csv

        from ..files import atomic_write_text

        names = [f.name for f in FaultRow.__dataclass_fields__.values()]
        import io

        buf = io.StringIO()
        w = csv.writer(buf)
        w.writerow(names)
        for r in self.rows:
            d = r.as_dict()
            w.writerow(["; ".join(d[k]) if k == "failed" else
                        ("" if d[k] is None else d[k]) for k in names])
        return atomic_write_text(Path(path), buf.getvalue())


# --------------------------------------------------------------------------------------
# The cases
# --------------------------------------------------------------------------------------
def fault_moments(period: float, moments: int, settle: float | None = None) -> list[float]:
    """The fault times [s]: ``settle + i/N * period``, i < N (module docs)."""
    from ..sim.fault_presets import SETTLE

    if moments < 1:
        raise ValueError("moments must be at least 1")
    s = SETTLE if settle is None else float(settle)
    return [round(s + i * period / moments, 9) for i in range(moments)]


def fault_cases(cable_names: Sequence[str], period: float, *, moments: int = DEFAULT_MOMENTS,
                kinds: Sequence[str] = DEFAULT_KINDS) -> list[FaultCase]:
    """Every kind x every cable x every moment, in that order."""
    times = fault_moments(period, moments)
    return [FaultCase(k, c, t) for k in kinds for c in cable_names for t in times]


# --------------------------------------------------------------------------------------
# Judging a run from its arrays
# --------------------------------------------------------------------------------------
def judge_arrays(t: np.ndarray, theta: np.ndarray, dtheta: np.ndarray, T: np.ndarray,
                 safety_state: np.ndarray, t_fault: float, lower: np.ndarray,
                 upper: np.ndarray, t_max: np.ndarray,
                 targets: SafeTargets = SafeTargets()) -> dict[str, Any]:
    """The figures and the verdict of one run from its arrays (module docs); joints and
    cables as indices. ``t_fault`` is the tick the fault struck at."""
    t = np.asarray(t, float)
    after = t >= t_fault - 1e-9
    if not after.any():
        raise ValueError(f"no sample at or after the fault at {t_fault:g} s")
    ta = t[after]
    state = np.asarray(safety_state)[after]
    tripped = np.flatnonzero(state != 0)
    detection = float(ta[tripped[0]] - t_fault) if tripped.size else None
    th = np.asarray(theta, float)[after]
    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    over = np.maximum(th - hi, lo - th)
    k, j = np.unravel_index(int(np.argmax(over)), over.shape)
    excursion = max(float(over[k, j]), 0.0)
    speed = np.abs(np.asarray(dtheta, float)[after])
    moving = np.any(speed >= targets.rest_speed, axis=1)
    if not moving.any():
        rest: float | None = 0.0
    elif moving[-1]:
        rest = None
    else:
        last = int(np.flatnonzero(moving)[-1])
        rest = float(ta[last + 1] - t_fault)
    Ta = np.asarray(T, float)[after]
    kt, jt = np.unravel_index(int(np.argmax(Ta)), Ta.shape)
    ks, js = np.unravel_index(int(np.argmax(speed)), speed.shape)
    over_t = Ta - targets.t_max_factor * np.asarray(t_max, float)
    failed = []
    if detection is None or detection > targets.detect_within + 1e-9:
        failed.append("not detected" if detection is None
                      else f"detected after {detection * 1e3:.1f} ms")
    if rest is None or rest > targets.rest_within + 1e-9:
        failed.append("not at rest" if rest is None else f"at rest after {rest:.3f} s")
    if excursion > targets.rom_tolerance:
        failed.append(f"{excursion:.3f} beyond the range")
    if float(over_t.max()) > 0.0:
        ko, jo = np.unravel_index(int(np.argmax(over_t)), over_t.shape)
        limit = float(Ta[ko, jo] - over_t[ko, jo])
        failed.append(f"{float(Ta[ko, jo]):.1f} N, {float(over_t[ko, jo]):.1f} N above "
                      f"its t_max of {limit:.0f} N")
    return {"detection_s": detection, "rest_s": rest, "excursion": excursion,
            "excursion_joint": int(j) if excursion > 0 else None,
            "excursion_at_s": float(ta[k]) if excursion > 0 else None,
            "peak_tension": float(Ta[kt, jt]), "peak_tension_cable": int(jt),
            "peak_speed": float(speed[ks, js]), "peak_speed_joint": int(js),
            "safe": not failed, "failed": tuple(failed)}


def judge_result(res: Result, case: FaultCase, joint_names: Sequence[str],
                 cable_names: Sequence[str], lower: np.ndarray, upper: np.ndarray,
                 t_max: np.ndarray, targets: SafeTargets = SafeTargets()) -> FaultRow:
    """:func:`judge_arrays` of a fault run's Result, as a :class:`FaultRow`."""
    a = res.arrays
    (fault,) = [f for f in res.meta["faults"] if f["kind"] == case.kind]
    t_fault = fault["injected_s"]
    if t_fault is None:
        raise ValueError(f"the {case.kind} at {case.time:g} s was never injected")
    got = judge_arrays(a["t"], a["theta"], a["dtheta"], a["T"], a["safety_state"],
                       float(t_fault), lower, upper, t_max, targets)
    j = got["excursion_joint"]
    safety = res.meta.get("safety") or {}
    return FaultRow(
        case.kind, case.cable, case.time, float(t_fault), got["detection_s"], got["rest_s"],
        got["excursion"], None if j is None else joint_names[j], got["excursion_at_s"],
        got["peak_tension"], cable_names[got["peak_tension_cable"]], got["peak_speed"],
        joint_names[got["peak_speed_joint"]], got["safe"], got["failed"],
        safety.get("final_state"))


# --------------------------------------------------------------------------------------
# Running
# --------------------------------------------------------------------------------------
@dataclass
class _Planned:
    """One process's planned scenario, reused by every fault it runs."""

    robot: CableRobot
    run: PlannedRun
    period: float
    dt_plant: float
    integrator: str
    encoder: dict[str, Any]
    load_cell: dict[str, Any]


def _plan(robot: CableRobot, last_time: float,
          options: Mapping[str, Any] | None) -> _Planned:
    """The task's fault scenario planned long enough for a fault at ``last_time``."""
    from ..job import job_options, plan_job
    from ..plan.task import task_trajectory
    from ..sim.scenarios import FAULT_TAIL

    task = task_trajectory(robot)
    given = {**(options or {}), "scenario": "cable-break",
             "fault": {"cable": robot.cable_names[0], "time": float(last_time)}}
    merged = job_options(robot, given)
    if not merged.safety or not robot.config.safety.enabled:
        from ..exceptions import RefusedError

        raise RefusedError("the fault table needs the supervisor: the cable file's "
                           "safety.enabled is false")
    plan = plan_job(robot, merged, task)
    (run,) = plan.runs
    assert abs(run.duration - (last_time + FAULT_TAIL)) < 1e-6 or run.duration > last_time
    o = plan.options
    return _Planned(robot, run, task.span, o.dt_plant, o.integrator,
                    o.encoder.as_kwargs(), o.load_cell.as_kwargs())


def run_case(planned: _Planned, case: FaultCase,
             targets: SafeTargets = SafeTargets()) -> FaultRow:
    """Run one fault on a planned scenario (fresh plant and sensors) and judge it."""
    from ..sim.faults import Fault
    from ..sim.plant import Plant
    from ..sim.scenarios import FAULT_TAIL, run_planned
    from ..sim.sensors import Encoder, LoadCell

    robot, base = planned.robot, planned.run
    j = robot.cable_names.index(case.cable)
    fault = Fault(case.kind, float(case.time), j, case.cable)
    info = {**base.info, "scenario": case.kind, "run": case.kind}
    run = replace(base, plant=Plant(base.plant.robot, dt=planned.dt_plant,
                                    integrator=planned.integrator),
                  encoder=Encoder(robot.n_cables, **planned.encoder),
                  load_cell=LoadCell(robot.n_cables, **planned.load_cell),
                  faults=[fault], duration=float(case.time) + FAULT_TAIL, info=info,
                  progress=False)
    with np.errstate(all="ignore"):
        res = run_planned(run).result
    return judge_result(res, case, robot.joint_names, robot.cable_names, robot.lower,
                        robot.upper, robot.t_max, targets)


_WORKER: dict[str, Any] = {}


def _init_worker(urdf: str, cables: str, last_time: float,
                 options: Mapping[str, Any] | None) -> None:
    from ..model.robot import CableRobot

    robot = CableRobot.from_files(urdf, cables)
    _WORKER["planned"] = _plan(robot, last_time, options)


def _work(args: tuple[FaultCase, SafeTargets]) -> FaultRow:
    return run_case(_WORKER["planned"], *args)


def fault_table(robot: CableRobot, *, moments: int = DEFAULT_MOMENTS,
                kinds: Sequence[str] = DEFAULT_KINDS, cables: Sequence[str] | None = None,
                times: Sequence[float] | None = None, jobs: int = 1,
                targets: SafeTargets = SafeTargets(),
                options: Mapping[str, Any] | None = None) -> FaultTable:
    """Every single fault on ``robot``'s task, judged (module docs).

    Args:
        robot: the robot (its cable file gives the task, the supervisor's settings).
        moments: fault moments over the task (ignored with ``times``).
        kinds: the fault kinds (cable faults of :data:`~mbcdr_pin.variants.FAULTS`).
        cables: the cables (winches) to fail (default: every one).
        times: the fault times [s] instead of the moments.
        jobs: worker processes (1: in this process); the rows are the same either way.
        targets: what a safe fault is.
        options: further run options (:func:`~mbcdr_pin.job.job_options`'s keys).

    Raises:
        ConfigError: an unknown kind or cable, or a kind that acts on no cable.
    """
    from ..exceptions import ConfigError
    from ..plan.task import task_trajectory
    from ..variants import FAULTS

    for k in kinds:
        spec = FAULTS.get(k)                 # an unknown name: ConfigError with the names
        if not spec.on_a_cable or not spec.timed:
            raise ConfigError("the fault table runs faults of one cable at one time",
                              key="--kind", value=k)
    names = list(robot.cable_names if cables is None else cables)
    unknown = [c for c in names if c not in robot.cable_names]
    if unknown:
        raise ConfigError(f"unknown cable: one of {', '.join(robot.cable_names)}",
                          key="--cable", value=unknown[0])
    period = task_trajectory(robot).span
    if times is None:
        cases = fault_cases(names, period, moments=moments, kinds=kinds)
    else:
        cases = [FaultCase(k, c, float(t)) for k in kinds for c in names for t in times]
        moments = len(times)
    if not cases:
        raise ConfigError("no fault to run", key="--cable", value=names)
    last = max(c.time for c in cases)
    work = [(c, targets) for c in cases]
    if jobs <= 1 or len(cases) == 1:
        planned = _plan(robot, last, options)
        rows = [run_case(planned, c, targets) for c in cases]
        jobs = 1
    else:
        urdf, file = str(robot.urdf_path), str(robot.config.file)
        with ProcessPoolExecutor(max_workers=jobs, initializer=_init_worker,
                                 initargs=(urdf, file, last, options)) as pool:
            rows = list(pool.map(_work, work))
    return FaultTable(str(robot.config.file), rows, targets, float(np.max(robot.t_max)),
                      moments, period, jobs)
