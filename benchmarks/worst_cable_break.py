r"""The worst cable break of a model on its task: every cable at a grid of moments (issue 12).

For the shipped leg (or ``--cables FILE``) and its task (:func:`~mbcdr_pin.plan.task.
task_trajectory`, period ``task.span``), the ``cable-break`` scenario is run for every
cable at ``--phases`` N break moments over one gait cycle after the settling time
(:data:`~mbcdr_pin.sim.fault_presets.SETTLE`, 0.2 s):

.. math::
    t_i = 0.2 + \frac{i}{N}\,\text{period}, \\qquad i = 0, \\dots, N - 1,

so every break falls in the first cycle plus 0.2 s. Each run lasts to its fault plus the
scenario's tail (1.5 s). A case is scored, in this order of priority, by

1. its **excursion**: the largest amount by which a true joint position leaves the
   supervisor's range of motion (``rom_lower`` / ``rom_upper``) at or after the fault,
   over the joints and the time [rad or m]; 0 when it stays inside;
2. its **stop time**: how long after the fault every true joint speed stays below
   :data:`REST_SPEED` (0.05 rad/s) for good; ``None`` (the worst) when a joint still
   moves faster at the end of the run;
3. its **peak tension** after the fault [N] (true tensions, every cable).

The worst case has the largest excursion, ties broken by the later stop (not at rest
counts as the latest), then by the larger peak tension (:func:`select_worst`).

The runs go to a process pool (``--jobs``, default 2: the machine has two cores), each
worker loading the model once. Usage::

    python benchmarks/worst_cable_break.py [--cables FILE] [--phases 20] [--jobs 2]

Prints one JSON object: ``model``, ``cables``, ``phases``, ``period_s``, ``settle_s``,
``rest_speed``, ``rows`` (one per case: ``cable``; ``grid_phase`` = i/N; ``phase``, the
break's fraction of the cycle as :data:`~mbcdr_pin.sim.leg_presets.LEG_CABLE_BREAK` takes
it; ``time_s`` = phase * period, the break time asked for, and ``injected_s``, the
controller tick it struck at; ``excursion``, ``excursion_joint``, ``excursion_at_s``;
``stop_after_s``; ``peak_tension_after_n``, ``peak_tension_cable``;
``detection_latency_s``, the supervisor's trip after the break; ``final_state``, the
supervisor's at the end), ``worst`` (the worst row, plus ``preset``: the (cable, phase)
pair to set as ``LEG_CABLE_BREAK``), ``jobs`` and ``wall_s``. Exits 0.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from mbcdr_pin import CableRobot
from mbcdr_pin.config.resources import default_cables
from mbcdr_pin.plan.task import task_trajectory
from mbcdr_pin.sim.fault_presets import SETTLE
from mbcdr_pin.sim.options import merge_options
from mbcdr_pin.sim.scenarios import run_scenario

__all__ = ["REST_SPEED", "break_grid", "exact_phase", "run_case", "score_arrays",
           "score_result", "search", "select_worst", "worst_key"]

#: Every true joint speed below this is at rest [rad/s or m/s].
REST_SPEED = 0.05


def break_grid(period: float, phases: int,
               settle: float = SETTLE) -> list[tuple[float, float, float]]:
    """The (grid phase i/N, phase, break time [s]) of each case, i < N.

    The nominal break time is ``settle + i/N * period``; ``phase`` is its fraction of the
    cycle (:func:`exact_phase`) and the break time run is ``phase * period``, the product
    that :func:`~mbcdr_pin.sim.fault_presets.default_fault` computes from the preset, so
    that a preset of (cable, phase) replays the case bit for bit."""
    if phases < 1:
        raise ValueError("phases must be at least 1")
    grid = []
    for i in range(phases):
        phase = exact_phase(round(settle + i * period / phases, 9), period)
        grid.append((i / phases, phase, phase * period))
    return grid


def exact_phase(time_s: float, period: float) -> float:
    """A phase with ``phase * period == time_s`` exactly in floating point: ``time /
    period``, else the nearest float to it that multiplies back; else (no float does,
    as for 1.7 s of 2.5 s) the quotient, whose product is within an ulp or two of
    ``time_s`` (the fault is injected at the first tick at or after its time - 1e-9 s).
    """
    phase = time_s / period
    if phase * period == time_s:
        return phase
    lo = hi = phase
    for _ in range(8):
        lo, hi = math.nextafter(lo, -math.inf), math.nextafter(hi, math.inf)
        for p in (lo, hi):
            if p * period == time_s:
                return p
    return phase


def score_arrays(t: np.ndarray, theta: np.ndarray, dtheta: np.ndarray, T: np.ndarray,
                 t_fault: float, rom_lower: Sequence[float], rom_upper: Sequence[float],
                 rest_speed: float = REST_SPEED) -> dict[str, Any]:
    """The figures of one run from its arrays (samples at or after ``t_fault``).

    Returns ``excursion`` (>= 0), ``excursion_joint`` (index, None when 0),
    ``excursion_at_s``, ``stop_after_s`` (None: not at rest by the end),
    ``peak_tension_after_n`` and ``peak_tension_cable`` (index)."""
    t = np.asarray(t, float)
    after = t >= t_fault - 1e-9
    if not after.any():
        raise ValueError(f"no sample at or after the fault at {t_fault:g} s")
    ta = t[after]
    th = np.asarray(theta, float)[after]
    over = np.maximum(th - np.asarray(rom_upper, float), np.asarray(rom_lower, float) - th)
    k, j = np.unravel_index(int(np.argmax(over)), over.shape)
    excursion = max(float(over[k, j]), 0.0)
    moving = np.any(np.abs(np.asarray(dtheta, float)[after]) >= rest_speed, axis=1)
    if not moving.any():
        stop: float | None = 0.0
    elif moving[-1]:
        stop = None
    else:
        last = int(np.flatnonzero(moving)[-1])
        stop = float(ta[last + 1] - t_fault)
    Ta = np.asarray(T, float)[after]
    kt, jt = np.unravel_index(int(np.argmax(Ta)), Ta.shape)
    return {"excursion": excursion,
            "excursion_joint": int(j) if excursion > 0 else None,
            "excursion_at_s": float(ta[k]) if excursion > 0 else None,
            "stop_after_s": stop,
            "peak_tension_after_n": float(Ta[kt, jt]),
            "peak_tension_cable": int(jt)}


def score_result(res: Any, rest_speed: float = REST_SPEED) -> dict[str, Any]:
    """:func:`score_arrays` of a cable-break run's Result, plus the detection latency
    (the supervisor's trip after the fault [s], None if it never tripped) and its
    final state."""
    a, m = res.arrays, res.meta
    (fault,) = [f for f in m["faults"] if f["kind"] == "cable-break"]
    t_fault = fault["injected_s"]
    if t_fault is None:
        raise ValueError("the fault was never injected")
    safety = m.get("safety") or {}
    settings = safety["settings"]
    row = score_arrays(a["t"], a["theta"], a["dtheta"], a["T"], t_fault,
                       settings["rom_lower"], settings["rom_upper"], rest_speed)
    trip = safety.get("trip_time_s")
    row["injected_s"] = float(t_fault)
    row["detection_latency_s"] = None if trip is None else float(trip) - float(t_fault)
    row["final_state"] = safety.get("final_state")
    return row


def run_case(robot: CableRobot, cable: str, time_s: float, *,
             period: float | None = None, grid_phase: float | None = None,
             options: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Run ``cable`` breaking at ``time_s`` (the ``cable-break`` scenario) and score it.

    ``options`` are further run options (:func:`~mbcdr_pin.sim.options.merge_options`).
    """
    if period is None:
        period = task_trajectory(robot).span
    cli = {**(options or {}), "fault": {"cable": cable, "time": float(time_s)}}
    with np.errstate(all="ignore"):
        res = run_scenario(robot, merge_options(robot, "cable-break", cli))[0].result
    row: dict[str, Any] = {"cable": cable, "grid_phase": grid_phase,
                           "phase": float(time_s) / period, "time_s": float(time_s)}
    row.update(score_result(res))
    j, jt = row["excursion_joint"], row["peak_tension_cable"]
    row["excursion_joint"] = None if j is None else robot.joint_names[j]
    row["peak_tension_cable"] = robot.cable_names[jt]
    return row


def worst_key(row: Mapping[str, Any]) -> tuple[float, float, float]:
    """The ordering of the cases: excursion, then stop time (not at rest = inf), then
    peak tension; the largest is the worst."""
    stop = row["stop_after_s"]
    return (float(row["excursion"]), math.inf if stop is None else float(stop),
            float(row["peak_tension_after_n"]))


def select_worst(rows: Iterable[Mapping[str, Any]]) -> Mapping[str, Any]:
    """The worst case of ``rows`` (:func:`worst_key`; the first of equals)."""
    rows = list(rows)
    if not rows:
        raise ValueError("no case to choose from")
    return max(rows, key=worst_key)


# --------------------------------------------------------------------------------------
# The process pool: each worker loads the model once
# --------------------------------------------------------------------------------------
_ROBOT: CableRobot | None = None
_PERIOD: float | None = None


def _load(cables: str | Path | None) -> CableRobot:
    return CableRobot.from_files(None, cables if cables is not None else default_cables())


def _init_worker(cables: str | Path | None) -> None:
    global _ROBOT, _PERIOD
    _ROBOT = _load(cables)
    _PERIOD = task_trajectory(_ROBOT).span


def _worker(case: tuple[str, float, float, float]) -> dict[str, Any]:
    assert _ROBOT is not None
    cable, grid_phase, phase, time_s = case
    row = run_case(_ROBOT, cable, time_s, period=_PERIOD, grid_phase=grid_phase)
    row["phase"] = phase
    return row


def search(cables: str | Path | None = None, *, phases: int = 20, jobs: int = 2,
           cable_names: Sequence[str] | None = None) -> dict[str, Any]:
    """Every cable (or ``cable_names``) x :func:`break_grid`; the rows and the worst case.

    ``jobs`` workers (1: in this process)."""
    wall0 = time.perf_counter()
    robot = _load(cables)
    period = task_trajectory(robot).span
    names = list(robot.cable_names if cable_names is None else cable_names)
    unknown = sorted(set(names) - set(robot.cable_names))
    if unknown:
        raise ValueError(f"unknown cable {unknown[0]!r}: one of {', '.join(robot.cable_names)}")
    grid = break_grid(period, phases)
    cases = [(c, g, p, t) for c in names for g, p, t in grid]
    if jobs <= 1:
        _init_worker(cables)
        rows = [_worker(c) for c in cases]
    else:
        with ProcessPoolExecutor(max_workers=jobs, initializer=_init_worker,
                                 initargs=(cables,)) as pool:
            rows = list(pool.map(_worker, cases))
    worst = dict(select_worst(rows))
    worst["preset"] = [worst["cable"], worst["phase"]]
    return {"model": str(robot.config.file), "cables": names, "phases": phases,
            "period_s": period, "settle_s": SETTLE, "rest_speed": REST_SPEED,
            "rows": rows, "worst": worst, "jobs": jobs,
            "wall_s": round(time.perf_counter() - wall0, 3)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cables", type=Path, default=None,
                    help="cable file (default: the shipped leg)")
    ap.add_argument("--phases", type=int, default=20,
                    help="break moments over one cycle (default 20)")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    args = ap.parse_args(argv)
    out = search(args.cables, phases=args.phases, jobs=args.jobs)
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
