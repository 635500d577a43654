"""Tensionability check and the shipped layout (sections 3 and 4 of the paper)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import FIXTURES, ROOT, SPARE, cable, robot_from

from mbcdr_pin.analysis.geometry import (
    Capsule,
    interference,
    limb_capsules,
    segment_distances,
)
from mbcdr_pin.analysis.tensionability import check_reference
from mbcdr_pin.plan.gait import gait_trajectory
from mbcdr_pin.plan.reference import build_reference
from mbcdr_pin.tension import TensionSolver, tension_margin_lp, tension_margins


@pytest.fixture(scope="module")
def gait(leg):
    traj = gait_trajectory(leg)
    return traj, build_reference(leg, traj, np.arange(0.0, traj.period, 0.01))


def test_shipped_layout_is_tensionable_over_the_gait(leg, gait):
    """Acceptance: every sample feasible with t_min = 10 N, t_max <= 300 N, margin >= 5 N,
    and no cable-limb interference."""
    assert np.all(leg.t_min == 10.0) and np.all(leg.t_max <= 300.0)
    report = check_reference(leg, gait[1])
    assert report.ok, report.table()
    assert np.all(report.feasible)
    assert report.margin.min() >= 5.0
    assert not any(report.interference)
    assert np.all(report.force_closure)


@pytest.mark.slow
def test_tension_margin_matches_lp_and_decides_feasibility(rng):
    t_min, t_max = np.full(4, 10.0), np.full(4, 300.0)
    W = rng.normal(size=(60, 3, 4)) * 0.1
    U = rng.normal(size=(60, 3)) * 5.0
    closed = tension_margins(W, U, t_min, t_max)
    lp = np.array([tension_margin_lp(W[k], U[k], t_min, t_max) for k in range(60)])
    np.testing.assert_allclose(closed, lp, atol=1e-7)
    assert np.any(closed < 0) and np.any(closed > 0)
    solver = TensionSolver(3, 4, t_min, t_max, method="proxsuite")
    for k in range(60):
        res = solver.solve(W[k], U[k])
        if closed[k] > 1e-6:
            assert res.feasible
            # the margin is the best achievable: no solution does better
            assert res.margin <= closed[k] + 1e-6
        elif closed[k] < -1e-6:
            assert not res.feasible


@pytest.mark.slow
def test_tensions_are_continuous_along_the_gait(leg):
    traj = gait_trajectory(leg)
    ref = build_reference(leg, traj, np.arange(0.0, traj.period, 1e-3))
    solver = TensionSolver(leg.n_dof, leg.n_cables, leg.t_min, leg.t_max)
    T = np.array([solver.solve(ref.W[k], ref.U[k]).T for k in range(len(ref))])
    jumps = np.abs(np.diff(T, axis=0)).max()
    assert jumps < 3.0, f"largest jump between 1 ms samples: {jumps:.2f} N"


def test_segment_distances_against_brute_force(rng):
    s = np.linspace(0.0, 1.0, 401)
    for _ in range(30):
        p0, p1, q0, q1 = rng.normal(size=(4, 3))
        P = p0 + s[:, None] * (p1 - p0)
        Q = q0 + s[:, None] * (q1 - q0)
        brute = np.min(np.linalg.norm(P[:, None, :] - Q[None, :, :], axis=2))
        d = float(segment_distances(p0, p1, q0, q1))
        assert d <= brute + 1e-12
        assert d == pytest.approx(brute, abs=5e-3)


def test_capsules_come_from_the_collision_cylinders(leg):
    caps = {c.name.split("_")[0]: c for c in limb_capsules(leg)}
    thigh = caps["thigh"]
    # thigh cylinder: along the segment, centred at mid-thigh, of the URDF's radius
    L = np.linalg.norm(leg.frame_position("knee", np.zeros(3))
                       - leg.frame_position("hip", np.zeros(3)))
    assert np.linalg.norm(thigh.p1 - thigh.p0) == pytest.approx(L, rel=1e-9)
    assert 0.05 < thigh.radius < 0.12


def test_interference_is_detected():
    # pendulum link along -z (cylinder); a cable from a left anchor to a point on the
    # far side of the link passes through it, one from the near side does not
    urdf = ROOT / "urdf" / "pendulum.urdf"
    through = robot_from(urdf, ["joint"], [cable("c", [-1.0, 0.0, -0.5], "link",
                                                 [0.3, 0.0, -0.9]), SPARE])
    clear = robot_from(urdf, ["joint"], [cable("c", [1.0, 0.0, -0.5], "link",
                                               [0.3, 0.0, -0.9]), SPARE])
    cap = Capsule("rod", 1, np.array([0.0, 0.0, -0.2]), np.array([0.0, 0.0, -0.8]), 0.05)
    assert interference(through, np.zeros(1), [cap]) == [("c", "rod")]
    assert interference(clear, np.zeros(1), [cap]) == []
    # a cable attached on the rod's surface and leaving outward: its own link does not count
    own = robot_from(urdf, ["joint"], [cable("c", [1.0, 0.0, -0.5], "link",
                                             [0.05, 0.0, -0.5]), SPARE])
    assert interference(own, np.zeros(1), [cap]) == []
    # the same attachment with the cable running back through the rod does count
    back = robot_from(urdf, ["joint"], [cable("c", [-1.0, 0.0, -0.5], "link",
                                              [0.05, 0.0, -0.5]), SPARE])
    assert interference(back, np.zeros(1), [cap]) == [("c", "rod")]


def _mbcdr(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mbcdr_pin.cli", *args], capture_output=True,
                          text=True, timeout=120)


@pytest.mark.slow
def test_cli_check_exit_status(tmp_path):
    ok = _mbcdr("check", "--json", str(tmp_path / "check.json"))
    assert ok.returncode == 0, ok.stdout + ok.stderr
    assert "FEASIBLE" in ok.stdout and "NOT FEASIBLE" not in ok.stdout
    data = json.loads((tmp_path / "check.json").read_text())
    assert data["summary"]["ok"] is True
    assert len(data["samples"]) == data["summary"]["samples"] > 100

    bad = _mbcdr("check", "--cables", str(FIXTURES / "infeasible_cables.yaml"))
    assert bad.returncode == 1, bad.stdout + bad.stderr
    assert "NOT FEASIBLE" in bad.stdout

    missing = _mbcdr("check", "--cables", str(tmp_path / "nope.yaml"))
    assert missing.returncode == 2
    assert missing.stderr.count("\n") == 1 and "nope.yaml" in missing.stderr
    assert "Traceback" not in missing.stderr
