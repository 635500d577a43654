"""``mbcdr design --fault-tolerant`` on generic models (a pendulum on four cables, the
two-joint arm) and its refusals.

The single-fault margin is checked against a linear program written here (SciPy's
``linprog`` on the cables left after each removal), never against the margin code it
tests; a layout the command calls fault-tolerant is read back from its file and checked
the same way at every sample of its check. The end-to-end runs stop after a fixed number
of generations, so that they search the same on any machine.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml
from problems import MODELS
from scipy.optimize import linprog

from mbcdr_pin import CableRobot
from mbcdr_pin.analysis.design import DesignProblem, generic_frame, single_fault_margins
from mbcdr_pin.cli import main
from mbcdr_pin.config.resources import default_cables
from mbcdr_pin.config.yamlio import load_yaml
from mbcdr_pin.plan.reference import build_reference
from mbcdr_pin.plan.task import task_trajectory
from mbcdr_pin.tension import vertex_margins

#: The supervisor holds (rather than descends) with at least this margin [N]; written
#: here as the number the docs state.
HOLD = 1.0


def lp_margin(W: np.ndarray, U: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    """max delta s.t. W T = U, lo + delta <= T <= hi - delta (-inf when infeasible)."""
    n, m = W.shape
    c = np.r_[np.zeros(m), -1.0]
    A_ub = np.block([[-np.eye(m), np.ones((m, 1))], [np.eye(m), np.ones((m, 1))]])
    b_ub = np.r_[-lo, hi]
    res = linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=np.hstack([W, np.zeros((n, 1))]), b_eq=U,
                  bounds=[(None, None)] * (m + 1), method="highs")
    return float(-res.fun) if res.status == 0 else -np.inf


def pendulum_4c(tmp: Path, brake: str | None = None) -> Path:
    """The pendulum of ``tests/models/pendulum_3c`` with a fourth cable, a front twin of
    ``back_high``: two cables pull each way, so any one may be lost."""
    raw = load_yaml(MODELS / "pendulum_3c.yaml")
    raw["robot"] = str((MODELS / "pendulum_3c.urdf").resolve())
    twin = copy.deepcopy(raw["cables"][2])
    twin.update(name="front_high", anchor=[0.5, -0.1, 0.1],
                attachment={"link": "rod", "along": 0.5, "offset": [0.03, 0.0, 0.0]})
    raw["cables"].append(twin)
    if brake is not None:
        for c in raw["cables"]:
            c["winch"]["brake"] = brake
    path = tmp / f"pendulum_4c{'' if brake is None else '_' + brake}.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


def _fine(robot: CableRobot, k: int = 250):
    task = task_trajectory(robot)
    return build_reference(robot, task.trajectory, np.arange(k) * task.span / k)


def independent_single_fault_margin(robot: CableRobot, ref) -> float:
    """The worst, over every cable removed and every sample, of the LP margin of the
    others producing the sample's U and the weight at rest, from the robot's own W."""
    worst = np.inf
    m = robot.n_cables
    for k, th in enumerate(ref.theta):
        W = robot.structure_matrix(th)
        for wrench in (ref.U[k], robot.gravity_torque(th)):
            for j in range(m):
                keep = np.delete(np.arange(m), j)
                worst = min(worst, lp_margin(W[:, keep], wrench, robot.t_min[keep],
                                             robot.t_max[keep]))
    return worst


# --------------------------------------------------------------------------------------
# The margins against the LP
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize(("n", "m"), [(1, 3), (2, 4), (3, 5), (1, 4), (2, 5), (3, 6)])
def test_single_fault_margins_match_an_independent_lp(rng, n, m):
    P, K = 2, 5
    W = rng.normal(size=(P, K, n, m)) * 0.1
    U = rng.normal(size=(K, n)) * 3.0
    G = rng.normal(size=(K, n)) * 3.0
    lo, hi = np.full(m, 10.0), np.linspace(200.0, 300.0, m)
    got = single_fault_margins(W, U, G, lo, hi)
    assert got.shape == (P, m, K, 2)
    for p in range(P):
        for j in range(m):
            keep = np.delete(np.arange(m), j)
            for k in range(K):
                for w, wrench in enumerate((U[k], G[k])):
                    ref = lp_margin(W[p, k][:, keep], wrench, lo[keep], hi[keep])
                    if np.isfinite(ref):
                        assert got[p, j, k, w] == pytest.approx(ref, abs=1e-6)
                    else:
                        assert got[p, j, k, w] < 0.0
    if m - n >= 3:                         # some removals stay tensionable
        assert np.any(got > 0)


@pytest.mark.parametrize(("n", "m"), [(2, 3), (1, 4), (2, 5)])
def test_vertex_margins_small_systems_match_an_lp(rng, n, m):
    """r = m - n of 1 and 3: the closed-form solves of the vertex enumeration."""
    W = rng.normal(size=(30, n, m)) * 0.1
    U = rng.normal(size=(30, n)) * 5.0
    lo, hi = np.full(m, 10.0), np.linspace(200.0, 300.0, m)
    ref = np.array([lp_margin(W[k], U[k], lo, hi) for k in range(30)])
    got = vertex_margins(W, U, lo, hi)
    ok = np.isfinite(ref)
    np.testing.assert_allclose(got[ok], ref[ok], atol=1e-6)
    assert np.all(got[~ok] < 0.0)
    assert np.any(ref > 0) and np.any(ref < 0)


def test_the_problem_s_single_fault_margin_is_the_robot_s(tmp_path):
    """DesignProblem's figure for the base layout equals the LP on the robot read from
    the file (its own W = J_c^T, its gravity torque, the reference's U)."""
    for path, positive in ((pendulum_4c(tmp_path), True), (MODELS / "pendulum_3c.yaml",
                                                           False)):
        robot = CableRobot.from_files(None, path)
        ref = _fine(robot, 20)
        problem = DesignProblem([(robot, ref)], generic_frame(robot, ref),
                                fault_tolerant=True)
        ev = problem.evaluate(problem.start(robot)[None, :])
        assert ev.fault_margin is not None
        expect = independent_single_fault_margin(robot, ref)
        assert float(ev.fault_margin[0]) == pytest.approx(expect, abs=1e-6)
        assert (expect >= HOLD) == positive
    # three cables on one joint: losing the only front one leaves two that pull back
    binding, _ = problem.explain(problem.start(robot))
    assert binding.startswith("single fault (without cable front_low")


def test_the_score_ranks_geometry_then_tensionability_then_the_smaller_margin():
    """Lower is better: a layout through the limb loses to any that is not; one whose
    motion is not tensionable loses to any that is, whatever its single-fault margin;
    among tensionable ones, the smaller of the two margins decides."""
    from mbcdr_pin.analysis.design import CONSTRAINTS, Evaluation

    margin = np.array([50.0, 50.0, 5.0, -1.0, -0.5, 80.0])
    fault = np.array([-20.0, 30.0, 40.0, 60.0, 60.0, 90.0])
    viol = {c: np.zeros(6) for c in CONSTRAINTS}
    viol["interference"][5] = 1e-4  # the best margins, but a cable through the limb
    order = np.argsort(Evaluation(margin, viol, fault_margin=fault).score()).tolist()
    assert order == [1, 2, 0, 4, 3, 5]


# --------------------------------------------------------------------------------------
# The command
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("cables", [None, MODELS / "arm_yup.yaml"])
def test_fault_tolerant_refuses_fewer_than_n_plus_2_cables(cables, tmp_path, capsys):
    out = tmp_path / "ft.yaml"
    args = ["design", "-o", str(out), "--fault-tolerant"]
    if cables is not None:
        args += ["--cables", str(cables)]
    robot = CableRobot.from_files(None, cables or default_cables())
    assert robot.n_cables - robot.n_dof == 1
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "refused" in err[0] and "n + 2" in err[0]
    assert f"{robot.n_cables} cables for {robot.n_dof} joints" in err[0]
    assert not out.exists()


def test_verification_options_need_fault_tolerant(tmp_path, capsys):
    out = tmp_path / "x.yaml"
    assert main(["design", "--cables", str(pendulum_4c(tmp_path)), "-o", str(out),
                 "--jobs", "2"]) == 2
    assert "--fault-tolerant" in capsys.readouterr().err
    assert not out.exists()


def test_a_layout_that_cannot_survive_a_fault_is_status_1(tmp_path, capsys):
    """pendulum_3c: one cable pulls forward, two back; without the front one the task
    needs a forward pull. The search reports the single fault as binding and simulates
    no fault."""
    out = tmp_path / "ft.yaml"
    assert main(["design", "--cables", str(MODELS / "pendulum_3c.yaml"), "-o", str(out),
                 "--fault-tolerant", "--samples", "4", "--popsize", "4", "--generations",
                 "3", "--quiet"]) == 1
    cap = capsys.readouterr()
    err = cap.err.strip().splitlines()
    assert len(err) == 1 and "no feasible layout in this frame" in err[0]
    assert "single fault (without cable front_low" in err[0]
    assert "single faults: not simulated" in cap.out
    assert out.exists()


@pytest.mark.slow
def test_the_printed_single_fault_margins_are_the_lp_s(tmp_path, capsys):
    """The margins printed per lost cable are the LP's on the written layout, at the
    check's samples (every 0.01 s)."""
    out = tmp_path / "ft.yaml"
    assert main(["design", "--cables", str(MODELS / "pendulum_3c.yaml"), "-o", str(out),
                 "--fault-tolerant", "--samples", "4", "--popsize", "4", "--generations",
                 "3", "--quiet"]) == 1
    cap = capsys.readouterr()
    robot = CableRobot.from_files(None, out)
    ref = _fine(robot)
    printed = {}
    for line in cap.out.splitlines():
        words = line.split()
        if len(words) == 5 and words[0] == "without" and words[3] == "/":
            printed[words[1]] = (float(words[2]), float(words[4]))
    assert set(printed) == set(robot.cable_names)
    for j, name in enumerate(robot.cable_names):
        keep = np.delete(np.arange(robot.n_cables), j)
        for w, got in enumerate(printed[name]):
            lp = min(lp_margin(robot.structure_matrix(th)[:, keep],
                               ref.U[k] if w == 0 else robot.gravity_torque(th),
                               robot.t_min[keep], robot.t_max[keep])
                     for k, th in enumerate(ref.theta))
            assert got == pytest.approx(lp, abs=0.006)  # printed to 0.01 N
    assert printed["front_low"][0] < HOLD and printed["back_low"][0] > HOLD


@pytest.mark.slow
def test_fault_tolerant_design_end_to_end(tmp_path, capsys):
    """The four-cable pendulum with free-wheeling drums: a fault-tolerant layout, and
    every single fault of the table safe (exit 0); the written layout keeps feasible
    tensions after every removal by the independent LP."""
    out = tmp_path / "ft.yaml"
    status = main(["design", "--cables", str(pendulum_4c(tmp_path, "none")), "-o", str(out),
                   "--fault-tolerant", "--fault-moments", "1", "--samples", "8",
                   "--popsize", "4", "--generations", "5", "--quiet"])
    text = capsys.readouterr().out
    assert status == 0, text[-2000:]
    assert "every fault safe (8 of 8)" in text and "layout: FAULT-TOLERANT" in text
    written = CableRobot.from_files(None, out)
    assert independent_single_fault_margin(written, _fine(written)) >= HOLD - 1e-6
    assert "single faults: 8 of 8 safe" in out.read_text()


@pytest.mark.slow
def test_a_fault_the_table_finds_unsafe_is_status_1(tmp_path, capsys):
    """The same pendulum with the default fail-safe brakes: the static criterion holds
    but a lost motor's braked cable is driven above t_max by the hold (it is left out of
    the hold's tensions, and its brake holds up to t_max r): exit 1, the worst fault
    named. (A reaction that keeps a braked cable below t_max changes this case.)"""
    out = tmp_path / "ft.yaml"
    status = main(["design", "--cables", str(pendulum_4c(tmp_path)), "-o", str(out),
                   "--fault-tolerant", "--fault-moments", "1", "--samples", "8",
                   "--popsize", "4", "--generations", "5", "--quiet"])
    cap = capsys.readouterr()
    err = cap.err.strip().splitlines()
    assert status == 1, cap.out[-2000:]
    assert len(err) == 1 and "not safe under every single fault" in err[0]
    assert "worst: motor-loss of" in err[0]
    written = CableRobot.from_files(None, out)
    assert independent_single_fault_margin(written, _fine(written)) >= HOLD - 1e-6
