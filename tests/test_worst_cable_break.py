"""The worst-cable-break search (``benchmarks/worst_cable_break.py``, issue 12).

* Its scoring on arrays made by hand: the excursion beyond the range of motion, the
  stop time (at rest for good, or None), the peak tension, all after the fault only.
* Its ordering: excursion first, then the later stop (not at rest = the latest), then the
  peak tension.
* Its grid: the break times of one cycle after the settling time, each the product of its
  phase and the period (as the leg's preset computes it).
* A tiny search on a non-leg model (``planar_2r``, 2 cables x 2 phases): the worst case
  chosen has the largest excursion of the rows.
"""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from problems import generic_robot

from mbcdr_pin.plan.task import task_trajectory

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "worst_cable_break.py"
_spec = importlib.util.spec_from_file_location("worst_cable_break", SCRIPT)
assert _spec is not None and _spec.loader is not None
wcb = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = wcb
_spec.loader.exec_module(wcb)


def _row(excursion: float, stop: float | None, peak: float, name: str = "") -> dict:
    return {"cable": name, "excursion": excursion, "stop_after_s": stop,
            "peak_tension_after_n": peak}


def test_score_arrays_by_hand():
    t = np.arange(0.0, 2.0001, 0.1)
    K = len(t)
    theta = np.zeros((K, 2))
    dtheta = np.zeros((K, 2))
    T = np.full((K, 3), 50.0)
    lower, upper = [-1.0, -1.0], [1.0, 1.0]
    fault = 0.5
    before = t < fault - 1e-9
    theta[before, 0] = 3.0             # out of range before the fault: not counted
    T[before, 1] = 900.0               # nor this tension
    theta[t > 0.95, 1] = -1.25         # 0.25 beyond the lower bound, from 1.0 s
    theta[np.isclose(t, 1.2), 0] = 1.1  # 0.1 beyond the upper bound
    dtheta[(t >= fault - 1e-9) & (t < 1.45), 1] = 0.2   # moving until 1.4 s
    dtheta[np.isclose(t, 0.9), 0] = -0.06
    T[np.isclose(t, 0.7), 2] = 120.0
    s = wcb.score_arrays(t, theta, dtheta, T, fault, lower, upper)
    assert s["excursion"] == pytest.approx(0.25)
    assert s["excursion_joint"] == 1 and s["excursion_at_s"] == pytest.approx(1.0)
    assert s["stop_after_s"] == pytest.approx(1.5 - fault)   # from the 1.5 s sample on
    assert s["peak_tension_after_n"] == 120.0 and s["peak_tension_cable"] == 2
    # still moving at the end: never at rest
    dtheta[-1, 0] = 0.05
    assert wcb.score_arrays(t, theta, dtheta, T, fault, lower, upper)["stop_after_s"] is None
    # inside the range and at rest throughout
    s = wcb.score_arrays(t, np.zeros((K, 2)), np.zeros((K, 2)), T, fault, lower, upper)
    assert s["excursion"] == 0.0 and s["excursion_joint"] is None
    assert s["stop_after_s"] == 0.0


def test_select_worst_priorities():
    rows = [_row(0.2, 0.1, 500.0, "a"), _row(0.3, 0.05, 10.0, "b")]
    assert wcb.select_worst(rows)["cable"] == "b"             # excursion first
    rows = [_row(0.0, 0.4, 10.0, "a"), _row(0.0, None, 5.0, "b"), _row(0.0, 0.9, 99.0, "c")]
    assert wcb.select_worst(rows)["cable"] == "b"             # not at rest = latest stop
    rows = [_row(0.1, None, 10.0, "a"), _row(0.1, None, 30.0, "b")]
    assert wcb.select_worst(rows)["cable"] == "b"             # then the peak tension
    with pytest.raises(ValueError):
        wcb.select_worst([])


@pytest.mark.parametrize("period", [2.5, 1.3, 0.7])
def test_break_grid_in_the_first_cycle(period):
    grid = wcb.break_grid(period, 20)
    assert len(grid) == 20
    for i, (g, phase, t) in enumerate(grid):
        assert g == i / 20
        assert t == phase * period                          # the preset replays it
        assert math.isclose(t, wcb.SETTLE + g * period, abs_tol=1e-9)
        assert wcb.SETTLE - 1e-12 <= t < wcb.SETTLE + period


@pytest.mark.slow
def test_tiny_search_picks_the_largest_excursion():
    robot = generic_robot("planar_2r")
    period = task_trajectory(robot).span
    rows = [wcb.run_case(robot, cable, t, period=period, grid_phase=g)
            for cable in robot.cable_names[:2] for g, _, t in wcb.break_grid(period, 2)]
    assert len(rows) == 4
    for r in rows:
        assert r["excursion"] >= 0.0 and r["peak_tension_after_n"] > 0.0
        assert r["injected_s"] == pytest.approx(r["time_s"], abs=1e-3)
        assert r["detection_latency_s"] is not None and 0.0 <= r["detection_latency_s"] < 0.1
        assert r["stop_after_s"] is None or r["stop_after_s"] >= 0.0
    worst = wcb.select_worst(rows)
    assert worst in rows
    largest = max(r["excursion"] for r in rows)
    assert worst["excursion"] == largest
    tied = [r for r in rows if r["excursion"] == largest]
    assert wcb.worst_key(worst) == max(wcb.worst_key(r) for r in tied)
