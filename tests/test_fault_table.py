"""The single-fault table (``mbcdr faults``, :mod:`mbcdr_pin.studies.fault_table`).

The judge is checked on hand-made arrays whose figures are known by construction; the
table on a pendulum whose answer is known: ``pendulum_3c`` keeps force closure when its
``back_high`` cable breaks (``front_low`` and ``back_low`` still pull against each other
about the one joint), so the supervisor stops and holds it: detected in a tick or two
(the load cell reads 0), at rest well within 1 s, inside the range, no cable above t_max.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from problems import MODELS

from mbcdr_pin.cli import main
from mbcdr_pin.studies import fault_table as ft

PENDULUM = MODELS / "pendulum_3c.yaml"


def arrays(dt=1e-3, end=3.0):
    """One joint, two cables: the limb moves at 1 rad/s from the fault (1.0 s) to
    1.5 s, then stops; the supervisor trips 3 ms after the fault."""
    t = np.arange(int(round(end / dt)) + 1) * dt
    dtheta = np.where((t >= 1.0 - 1e-9) & (t < 1.5 - 1e-9), 1.0, 0.0)[:, None]
    theta = 0.5 + np.cumsum(dtheta[:, 0]) * dt
    state = np.where(t >= 1.003 - 1e-9, 3, 0)
    T = np.full((t.size, 2), 100.0)
    return t, theta[:, None], dtheta, T, state


def test_the_judge_reads_the_figures_of_hand_made_arrays():
    t, theta, dtheta, T, state = arrays()
    T[2200, 1] = 250.0
    got = ft.judge_arrays(t, theta, dtheta, T, state, 1.0, np.array([-1.0]),
                          np.array([2.0]), np.array([300.0, 300.0]))
    assert got["detection_s"] == pytest.approx(0.003)
    assert got["rest_s"] == pytest.approx(0.5)            # the first still sample
    assert got["excursion"] == 0.0 and got["excursion_joint"] is None
    assert got["peak_tension"] == 250.0 and got["peak_tension_cable"] == 1
    assert got["peak_speed"] == 1.0
    assert got["safe"] and got["failed"] == ()


def test_the_judge_names_every_target_missed():
    t, theta, dtheta, T, state = arrays()
    # the joint ends at 1.0 rad: an upper limit of 0.9 leaves it 0.1 beyond
    dtheta[2500:] = 0.2                                    # still moving at the end
    T[1800, 0] = 301.0
    state = np.where(t >= 1.006 - 1e-9, 3, 0)             # 6 ms to detect
    got = ft.judge_arrays(t, theta, dtheta, T, state, 1.0, np.array([-1.0]),
                          np.array([0.9]), np.array([300.0, 300.0]))
    assert got["detection_s"] == pytest.approx(0.006)
    assert got["rest_s"] is None
    assert got["excursion"] == pytest.approx(1.0 - 0.9, abs=2e-3)
    assert not got["safe"]
    f = got["failed"]
    assert len(f) == 4 and f[0] == "detected after 6.0 ms" and f[1] == "not at rest"
    assert f[2].endswith("beyond the range")
    assert f[3] == "301.0 N, 1.0 N above its t_max of 300 N"   # the peak, and by how much


def test_no_trip_is_not_detected():
    t, theta, dtheta, T, state = arrays()
    got = ft.judge_arrays(t, theta, dtheta, T, 0 * state, 1.0, np.array([-1.0]),
                          np.array([2.0]), np.array([300.0, 300.0]))
    assert got["detection_s"] is None and "not detected" in got["failed"]


def test_the_moments_are_the_benchmarks():
    assert ft.fault_moments(2.5, 4) == [0.2, 0.825, 1.45, 2.075]
    cases = ft.fault_cases(["a", "b"], 2.5, moments=2)
    assert [(c.kind, c.cable, c.time) for c in cases] == [
        ("cable-break", "a", 0.2), ("cable-break", "a", 1.45), ("cable-break", "b", 0.2),
        ("cable-break", "b", 1.45), ("motor-loss", "a", 0.2), ("motor-loss", "a", 1.45),
        ("motor-loss", "b", 0.2), ("motor-loss", "b", 1.45)]


@pytest.mark.slow
def test_a_pendulum_that_keeps_closure_is_safe_and_the_cli_says_so(tmp_path, capsys):
    out = tmp_path / "table.json"
    code = main(["faults", "--cables", str(PENDULUM), "--cable", "back_high", "--kind",
                 "cable-break", "--times", "0.5", "--jobs", "1", "--json", str(out)])
    assert code == 0, capsys.readouterr()
    table = json.loads(out.read_text())
    (row,) = table["rows"]
    assert row["safe"] and table["n_safe"] == 1
    assert 0.0 < row["detection_s"] <= 0.005
    assert row["rest_s"] is not None and row["rest_s"] < 1.0
    assert row["excursion"] == 0.0 and row["peak_tension"] <= table["t_max"]
    assert row["final_state"] == "stopped"
    assert "every fault safe (1 of 1)" in capsys.readouterr().out


@pytest.mark.slow
def test_an_unsafe_fault_exits_1_with_one_line_naming_it(monkeypatch, capsys):
    class Strict(ft.SafeTargets):          # no supervisor detects a fault in 0 s
        def __init__(self) -> None:
            super().__init__(detect_within=0.0)

    monkeypatch.setattr(ft, "SafeTargets", Strict)
    code = main(["faults", "--cables", str(PENDULUM), "--cable", "back_high", "--kind",
                 "cable-break", "--times", "0.5", "--jobs", "1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1
    assert len(err) == 1 and "cable-break of back_high at 0.500 s" in err[0] \
        and "detected after" in err[0]


@pytest.mark.parametrize("argv,key", [
    (["--cable", "nowhere"], "--cable"),
    (["--times", "-1"], "--times"),
    (["--moments", "0"], "--moments"),
])
def test_bad_input_exits_2_with_one_line(argv, key, capsys):
    code = main(["faults", "--cables", str(PENDULUM), *argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and key in err[0], err
