"""The wrench-feasible workspace (``mbcdr workspace``, ``mbcdr_pin.analysis.workspace``)
against an independent static check: a linear program on W T = G(θ) with the tension
bounds, built here from CableRobot's plain API (structure matrix, gravity torque,
inverse dynamics) and SciPy's ``linprog``, at random grid points."""

from __future__ import annotations

import csv
import subprocess
import sys

import numpy as np
import pytest
from problems import MODELS, generic_robot
from scipy.optimize import linprog

from mbcdr_pin.analysis.workspace import workspace_map
from mbcdr_pin.exceptions import ConfigError
from mbcdr_pin.plan.reference import build_reference
from mbcdr_pin.plan.task import task_trajectory


def lp_margin(W: np.ndarray, U: np.ndarray, t_min: np.ndarray, t_max: np.ndarray) -> float:
    """max delta s.t. W T = U, t_min + delta <= T <= t_max - delta (variables T, delta)."""
    n, m = W.shape
    c = np.zeros(m + 1)
    c[-1] = -1.0
    A_ub = np.vstack([np.hstack([-np.eye(m), np.ones((m, 1))]),
                      np.hstack([np.eye(m), np.ones((m, 1))])])
    b_ub = np.concatenate([-t_min, t_max])
    res = linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=np.hstack([W, np.zeros((n, 1))]), b_eq=U,
                  bounds=[(None, None)] * (m + 1), method="highs")
    assert res.status == 0
    return float(res.x[-1])


def lp_feasible(W: np.ndarray, U: np.ndarray, t_min: np.ndarray, t_max: np.ndarray) -> bool:
    """Some T in [t_min, t_max] with W T = U."""
    res = linprog(np.zeros(W.shape[1]), A_eq=W, b_eq=U, bounds=list(zip(t_min, t_max)),
                  method="highs")
    return res.status == 0


def _reference(robot, n=40):
    task = task_trajectory(robot)
    return build_reference(robot, task.trajectory, np.arange(n) * task.span / n)


def _check_points(robot, ws, rng, theta_of, U_of, k=12):
    names = list(robot.joint_names)
    i0, i1 = names.index(ws.joints[0]), names.index(ws.joints[1])
    hits = 0
    for _ in range(k):
        a, b = rng.integers(ws.axes[0].size), rng.integers(ws.axes[1].size)
        values = []
        for th in theta_of():
            th = th.copy()
            th[i0], th[i1] = ws.axes[0][a], ws.axes[1][b]
            W = robot.structure_matrix(th)
            U = U_of(th)
            values.append(lp_margin(W, U, robot.t_min, robot.t_max))
            assert lp_feasible(W, U, robot.t_min, robot.t_max) == (values[-1] >= -1e-9)
        assert ws.margin[a, b] == pytest.approx(min(values), abs=1e-6)
        hits += ws.margin[a, b] >= 0
    return hits


def test_leg_workspace_with_the_ankle_fixed_matches_the_lp(leg, rng):
    ws = workspace_map(leg, ["hip", "knee"], grid=15, fixed={"ankle": 0.1})
    assert ws.margin.shape == (15, 15) and ws.along == ()
    np.testing.assert_allclose(ws.axes[0][[0, -1]], [leg.lower[0], leg.upper[0]])

    def theta():
        th = leg.home.copy()
        th[2] = 0.1
        return [th]

    _check_points(leg, ws, rng, theta, leg.gravity_torque)
    assert 0.05 < ws.feasible_fraction < 0.95  # both kinds of region are on the map


@pytest.mark.slow
def test_leg_workspace_along_the_motion_is_the_worst_case(leg, rng):
    ref = _reference(leg, 30)
    ws = workspace_map(leg, ["hip", "knee"], grid=9, reference=ref)
    assert ws.along == ("ankle",)
    # the contexts: every sample of this short reference (fewer than MAX_CONTEXTS)
    _check_points(leg, ws, rng, lambda: list(ref.theta), leg.gravity_torque, k=4)
    # the motion's own samples
    for k in rng.choice(ref.t.size, 5, replace=False):
        th = ref.theta[k]
        assert ws.path_margin is not None
        assert ws.path_margin[k] == pytest.approx(lp_margin(
            leg.structure_matrix(th), leg.gravity_torque(th), leg.t_min, leg.t_max),
            abs=1e-6)


def test_dynamic_workspace_uses_the_motions_rates(leg, rng):
    ref = _reference(leg, 20)
    ws = workspace_map(leg, ["hip", "knee"], grid=7, fixed={"ankle": 0.0}, reference=ref,
                       speed=True)
    names = list(leg.joint_names)
    a, b = 3, 2
    values = []
    for k in range(ref.t.size):
        th = leg.home.copy()
        th[names.index("hip")], th[names.index("knee")] = ws.axes[0][a], ws.axes[1][b]
        U = leg.inverse_dynamics(th, ref.dtheta[k], ref.ddtheta[k])
        values.append(lp_margin(leg.structure_matrix(th), U, leg.t_min, leg.t_max))
    assert ws.margin[a, b] == pytest.approx(min(values), abs=1e-6)


@pytest.mark.parametrize("name", ["planar_2r", "arm2_6c"])
def test_generic_workspace_matches_the_lp(name, rng):
    robot = generic_robot(name)
    ws = workspace_map(robot, list(robot.joint_names), grid=11)
    assert ws.along == () and ws.path is None
    _check_points(robot, ws, rng, lambda: [robot.home.copy()], robot.gravity_torque, k=8)


def test_workspace_refuses_bad_requests(leg):
    with pytest.raises(ConfigError, match="two different"):
        workspace_map(leg, ["hip", "hip"])
    with pytest.raises(ConfigError, match="not a driven joint"):
        workspace_map(leg, ["hip", "elbow"])
    with pytest.raises(ConfigError, match="limits"):
        workspace_map(leg, ["hip", "knee"], fixed={"ankle": 3.0})
    with pytest.raises(ConfigError, match="cannot be fixed"):
        workspace_map(leg, ["hip", "knee"], fixed={"knee": 0.0})
    with pytest.raises(ConfigError, match="need a motion"):
        workspace_map(leg, ["hip", "knee"])  # the ankle along a motion that is not given


def _mbcdr(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mbcdr_pin.cli", *args],
                          capture_output=True, text=True, timeout=300)


@pytest.mark.slow
def test_cli_workspace_writes_the_picture_and_the_csv(tmp_path):
    out = tmp_path / "ws"
    res = _mbcdr("workspace", "--cables", str(MODELS / "planar_2r.yaml"), "--joints",
                 "shoulder,elbow", "--grid", "11", "--out", str(out))
    assert res.returncode == 0, res.stdout + res.stderr
    png = (out / "workspace.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    with (out / "workspace.csv").open() as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["shoulder[rad]", "elbow[rad]", "margin[N]", "feasible"]
    assert len(rows) == 1 + 11 * 11
    assert {r[3] for r in rows[1:]} <= {"0", "1"}
    for r in rows[1:]:
        assert (float(r[2]) >= 0) == (r[3] == "1")
    bad = _mbcdr("workspace", "--joints", "hip", "--out", str(out))
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "--joints" in bad.stderr
