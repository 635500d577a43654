"""Layout design (``mbcdr design``, ``mbcdr_pin.analysis.design``) on the leg and on a
generic 2-link arm.

Every figure of the design is checked against an independent path: the candidate
written as a cable file and read back by :class:`CableRobot` (its own kinematics, W =
J_cᵀ), coal's segment distances (:func:`~mbcdr_pin.analysis.geometry.interference`,
:func:`~mbcdr_pin.analysis.geometry.segment_distance`) and the tension margin's linear
program (:func:`~mbcdr_pin.tension.tension_margin_lp`). Searches are short (a few
seconds, few samples); ``benchmarks/bench_design.py`` measures the real target.
"""

from __future__ import annotations

import itertools
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from problems import MODELS

from mbcdr_pin import CableRobot
from mbcdr_pin.analysis.design import DesignProblem, SearchSettings, default_frame, generic_frame
from mbcdr_pin.analysis.geometry import (
    interference,
    limb_capsules,
    segment_distance,
    segment_distances,
)
from mbcdr_pin.analysis.tensionability import check_reference
from mbcdr_pin.config.frame import parse_frame
from mbcdr_pin.config.resources import default_cables
from mbcdr_pin.config.yamlio import load_yaml
from mbcdr_pin.plan.reference import build_reference
from mbcdr_pin.plan.task import task_trajectory
from mbcdr_pin.studies.layout_design import design_file
from mbcdr_pin.tension import tension_margin_lp, tension_margins, vertex_margins

ROOT = Path(__file__).resolve().parents[1]

#: Anchors (from the hip) of a deliberately poor leg layout: the thigh cable above and in
#: front, the foot cables crossed under the foot.
POOR_LEG = {"thigh_back": [0.3, 0.0, 0.5], "shank_front": [0.2, 0.0, -0.3],
            "toe": [-0.6, 0.0, -0.9], "heel": [0.6, 0.0, -0.9]}


def _mbcdr(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mbcdr_pin.cli", *args],
                          capture_output=True, text=True, timeout=300)


def _fine(robot: CableRobot):
    task = task_trajectory(robot)
    return task, build_reference(robot, task.trajectory, np.arange(250) * task.span / 250)


@pytest.fixture(scope="module")
def poor_leg(tmp_path_factory) -> Path:
    raw = load_yaml(default_cables())
    raw["robot"] = str((ROOT / "urdf" / "lower_limb.urdf").resolve())
    for c in raw["cables"]:
        c["anchor"] = {"relative_to": "hip", "point": POOR_LEG[c["name"]]}
    path = tmp_path_factory.mktemp("poor") / "poor_leg.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def poor_arm(tmp_path_factory) -> Path:
    """CASPR's 2R arm with its anchors pulled in and lifted: not tensionable."""
    raw = load_yaml(MODELS / "planar_2r.yaml")
    raw["robot"] = str((MODELS / "planar_2r.urdf").resolve())
    for c in raw["cables"]:
        a = np.asarray(c["anchor"], float)
        c["anchor"] = [float(0.3 * a[0]), float(a[1]), float(a[2] + 0.4)]
    path = tmp_path_factory.mktemp("poor") / "poor_arm.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


# --------------------------------------------------------------------------------------
# The batched pieces against independent ones
# --------------------------------------------------------------------------------------
def test_batched_segment_distances_match_coal(rng):
    P = rng.normal(size=(200, 4, 3))
    P[:20, 1] = P[:20, 0]  # degenerate segments: points
    P[20:40, 3] = P[20:40, 2]
    P[40:60, 3] = P[40:60, 2] + 2.0 * (P[40:60, 1] - P[40:60, 0])  # parallel
    d = segment_distances(P[:, 0], P[:, 1], P[:, 2], P[:, 3])
    ref = np.array([segment_distance(*p) for p in P])
    np.testing.assert_allclose(d, ref, atol=1e-9)


@pytest.mark.parametrize(("n", "m"), [(2, 4), (1, 3), (3, 5), (2, 6)])
def test_vertex_margins_match_the_lp(rng, n, m):
    W = rng.normal(size=(40, n, m)) * 0.1
    U = rng.normal(size=(40, n)) * 5.0
    t_min, t_max = np.full(m, 10.0), np.linspace(200.0, 300.0, m)
    lp = np.array([tension_margin_lp(W[k], U[k], t_min, t_max) for k in range(40)])
    np.testing.assert_allclose(vertex_margins(W, U, t_min, t_max), lp, atol=1e-7)
    np.testing.assert_allclose(tension_margins(W, U, t_min, t_max), lp, atol=1e-7)
    assert np.any(lp > 0) and np.any(lp < 0)


def _as_robot(problem: DesignProblem, x: np.ndarray, template: Path, tmp: Path
              ) -> CableRobot:
    """The candidate x written as a cable file (full precision) and read back."""
    rel, along, local, _ = problem.decode(x[None, :])
    raw = load_yaml(template)
    for j, (c, pc) in enumerate(zip(raw["cables"], problem.cables, strict=True)):
        point = [float(v) for v in rel[0, j]]
        rt = pc.rail.relative_to
        c["anchor"] = point if rt is None else {"relative_to": rt, "point": point}
        vec = [float(v) for v in local[0, j]]
        c["attachment"] = ({"link": pc.link, "point": vec} if np.isnan(along[0, j]) else
                           {"link": pc.link, "along": float(along[0, j]), "offset": vec})
    path = tmp / "candidate.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return CableRobot.from_files(None, path)


@pytest.mark.slow
@pytest.mark.parametrize("which", ["leg", "arm"])
def test_evaluation_matches_the_robot_and_coal(which, poor_leg, poor_arm, tmp_path, rng):
    """Margins, interference and crossings of random candidates, against the cable file
    read back (CableRobot's W, the LP-free exact margin), coal's distances."""
    base = poor_leg if which == "leg" else poor_arm
    robot = CableRobot.from_files(None, base)
    task = task_trajectory(robot)
    ref = build_reference(robot, task.trajectory, np.arange(12) * task.span / 12)
    problem = DesignProblem([(robot, ref)], default_frame(robot, ref))
    X = rng.random((6, problem.dim))
    ev = problem.evaluate(X, detail=True)
    assert ev.detail is not None
    caps = limb_capsules(robot)
    for p in range(X.shape[0]):
        other = _as_robot(problem, X[p], base, tmp_path)
        W = np.stack([other.structure_matrix(th) for th in ref.theta])
        margins = tension_margins(W, ref.U, other.t_min, other.t_max)
        np.testing.assert_allclose(ev.detail["margin"][p], margins, atol=1e-8)
        own = other.clone()
        for k, th in enumerate(ref.theta):
            hits = {c for c, _ in interference(own, th, caps)}
            batched = {other.cable_names[j] for j in range(other.n_cables)
                       if ev.detail["interference"][p, k, j].sum() > 0}
            assert batched == hits
            B, A = other.attachment_points(th), other.anchors
            for i, j in itertools.combinations(range(other.n_cables), 2):
                # the clearance: coal's distance less the two cables' radii
                d = segment_distance(B[i], A[i], B[j], A[j]) - 0.5 * (
                    other.config.cables[i].diameter + other.config.cables[j].diameter)
                depth = ev.detail["crossing"].get((i, j))
                expected = max(0.0, problem.frame.cable_clearance - d)
                assert depth is not None
                assert depth[p, k] == pytest.approx(expected, abs=1e-9)


# --------------------------------------------------------------------------------------
# The search
# --------------------------------------------------------------------------------------
@pytest.mark.slow
def test_design_makes_a_poor_leg_layout_feasible(poor_leg, tmp_path):
    robot = CableRobot.from_files(None, poor_leg)
    task, fine = _fine(robot)
    before = check_reference(robot, fine)
    assert not before.ok and before.margin.min() < -100.0
    out = tmp_path / "designed.yaml"
    outcome = design_file(robot, task, out, samples=40, search=SearchSettings(time_limit=4.0))
    assert outcome.feasible, outcome.message
    # independently: the written file, read back, passes the check
    written = CableRobot.from_files(None, out)
    report = check_reference(written, _fine(written)[1])
    assert report.ok
    assert report.margin.min() == pytest.approx(outcome.margin, abs=1e-9)
    assert report.margin.min() > 20.0
    text = out.read_text()
    for word in ("seed 0", "evaluations", " s,", "margin"):
        assert word in text.split("\nrobot:")[0]
    # no two cables closer than the clearance (coal), anchors above the floor
    B_all = [written.attachment_points(th) for th in fine.theta[::10]]
    for B in B_all:
        for i, j in itertools.combinations(range(4), 2):
            assert segment_distance(B[i], written.anchors[i], B[j],
                                    written.anchors[j]) >= 0.02 - 1e-9
    assert not report.below_floor


@pytest.mark.slow
def test_design_makes_a_poor_arm_layout_feasible(poor_arm, tmp_path):
    robot = CableRobot.from_files(None, poor_arm)
    assert not robot.config.roles  # the generic frame
    task, fine = _fine(robot)
    assert check_reference(robot, fine).margin.min() < 0.0
    outcome = design_file(robot, task, tmp_path / "arm.yaml", samples=30,
                          search=SearchSettings(time_limit=4.0))
    assert outcome.feasible, outcome.message
    written = CableRobot.from_files(None, tmp_path / "arm.yaml")
    report = check_reference(written, _fine(written)[1])
    assert report.ok and report.margin.min() > 5.0
    # the generic frame keeps a planar chain's anchors in its plane (y as the base's)
    np.testing.assert_allclose(written.anchors[:, 1], robot.anchors[:, 1], atol=1e-12)


@pytest.mark.slow
def test_rails_and_ranges_are_respected(poor_leg, tmp_path):
    """A frame of segments, boxes with fixed axes, a fixed cable and attachment ranges:
    the written layout is on its rails and in its ranges (read back from the file)."""
    frame = parse_frame({
        "cable_clearance": 0.02,
        "cables": [
            {"name": "thigh_back", "anchor": {"relative_to": "hip", "segment": [
                [-1.2, 0.0, 0.3], [-0.4, 0.0, -0.6]]},
             "attachment": {"along": [0.5, 0.8], "offset": {"min": [-0.12, 0.0, 0.0],
                                                            "max": [-0.1, 0.0, 0.0]}}},
            {"name": "shank_front", "anchor": {"relative_to": "hip", "box": {
                "min": [0.6, 0.0, -0.9], "max": [1.2, 0.0, -0.3]}}},
            {"name": "toe", "anchor": {"relative_to": "hip", "box": {
                "min": [0.3, 0.0, -0.7], "max": [0.9, 0.0, -0.7]}}},
            {"name": "heel", "anchor": {"relative_to": "hip",
                                        "point": [-0.3, 0.0, -0.46]}},
        ]})
    robot = CableRobot.from_files(None, poor_leg)
    task = task_trajectory(robot)
    out = tmp_path / "railed.yaml"
    outcome = design_file(robot, task, out, frame=frame, samples=20,
                          search=SearchSettings(time_limit=2.0))
    raw = load_yaml(out)
    cab = {c["name"]: c for c in raw["cables"]}
    for name, cf in zip(("thigh_back", "shank_front", "toe"), frame.cables):
        a = np.asarray(cab[name]["anchor"]["point"], float)
        assert cab[name]["anchor"]["relative_to"] == "hip"
        assert cf.anchor is not None and cf.anchor.distance(a) <= 1e-6, name
    toe = np.asarray(cab["toe"]["anchor"]["point"], float)
    assert toe[2] == -0.7 and toe[1] == 0.0  # the box's fixed axes
    assert cab["heel"]["anchor"]["point"] == [-0.3, 0.0, -0.46]
    att = cab["thigh_back"]["attachment"]
    assert 0.5 - 1e-9 <= att["along"] <= 0.8 + 1e-9
    assert -0.12 - 1e-9 <= att["offset"][0] <= -0.1 + 1e-9
    assert att["offset"][1:] == [0.0, 0.0]
    # the fixed attachments stay as the base file has them
    base = load_yaml(poor_leg)
    for name in ("shank_front", "toe", "heel"):
        b = {c["name"]: c for c in base["cables"]}[name]["attachment"]
        assert cab[name]["attachment"] == b
    assert outcome.result.parameters == 3 + 2 + 1  # segment + along + offset x, box, box


@pytest.mark.slow
def test_an_impossible_frame_reports_no_feasible_layout(tmp_path):
    """Every anchor on one short rail above the hip: no cable pulls down, and the
    motion cannot be tensionable; status 1, one line naming the binding constraint."""
    frame = tmp_path / "frame.yaml"
    rail = {"relative_to": "hip", "box": {"min": [-0.05, 0.0, 0.6], "max": [0.05, 0.0, 0.7]}}
    frame.write_text(yaml.safe_dump({"cables": [
        {"name": n, "anchor": rail} for n in ("thigh_back", "shank_front", "toe", "heel")]}))
    out = tmp_path / "impossible.yaml"
    res = _mbcdr("design", "--frame", str(frame), "-o", str(out), "--time-limit", "1.5",
                 "--samples", "20")  # no progress lines off a terminal
    assert res.returncode == 1, res.stdout + res.stderr
    assert res.stderr.count("\n") == 1
    assert "no feasible layout in this frame" in res.stderr
    assert "best worst-case margin" in res.stderr and "binding constraint:" in res.stderr
    assert out.is_file() and "NO FEASIBLE LAYOUT" in out.read_text()


@pytest.mark.slow
def test_a_frame_with_an_anchor_in_a_keep_out_box_names_it(tmp_path):
    robot = CableRobot.from_files(None, default_cables())
    task = task_trajectory(robot)
    frame = parse_frame({
        "keep_out": [{"relative_to": "hip", "min": [-0.5, -1.0, -0.2],
                      "max": [0.5, 1.0, 0.2]}],
        "cables": [{"name": "thigh_back", "anchor": {"relative_to": "hip",
                                                     "point": [0.0, 0.0, 0.0]}}]})
    outcome = design_file(robot, task, tmp_path / "k.yaml", frame=frame, samples=10,
                          search=SearchSettings(time_limit=1.0))
    assert not outcome.feasible
    assert "keep-out" in outcome.message


def test_the_default_frames(poor_arm):
    leg = CableRobot.from_files(None, default_cables())
    task = task_trajectory(leg)
    ref = build_reference(leg, task.trajectory, np.arange(10) * 0.25)
    frame = default_frame(leg, ref)
    assert "leg" in frame.source
    # the shipped layout's place in the leg frame is its own layout
    problem = DesignProblem([(leg, ref)], frame)
    rel, _, _, _ = problem.decode(problem.start(leg)[None, :])
    hip = leg.frame_position("hip", leg.home)
    np.testing.assert_allclose(rel[0] + hip, leg.anchors, atol=1e-12)
    arm = CableRobot.from_files(None, poor_arm)
    aref = build_reference(arm, task_trajectory(arm).trajectory, np.arange(10) * 0.25)
    gen = default_frame(arm, aref)
    assert gen.source == generic_frame(arm, aref).source
    for c, a in zip(gen.cables, arm.anchors):
        assert c.anchor is not None and c.anchor.distance(a) == 0.0  # the base is inside


@pytest.mark.slow
def test_cli_design_bad_frame_is_status_2(tmp_path):
    frame = tmp_path / "bad.yaml"
    frame.write_text("cables:\n  - name: thigh_back\n    anchor: {box: {min: [0, 0, 0], "
                     "max: [1, 0, -1]}}\n")
    res = _mbcdr("design", "--frame", str(frame), "-o", str(tmp_path / "x.yaml"))
    assert res.returncode == 2
    assert res.stderr.count("\n") == 1
    assert "bad.yaml" in res.stderr and "cables[0].anchor.box.max[2]" in res.stderr
    frame.write_text("cables:\n  - name: nosuch\n")
    res = _mbcdr("design", "--frame", str(frame), "-o", str(tmp_path / "x.yaml"))
    assert res.returncode == 2 and "nosuch" in res.stderr and "cables[0].name" in res.stderr
    res = _mbcdr("design", "-o", str(tmp_path))
    assert res.returncode == 2 and "-o" in res.stderr and res.stderr.count("\n") == 1


def test_the_search_does_not_stop_on_a_population_that_violates_everywhere(rng):
    """Scores of 60 layouts that all violate a constraint by 1-2 mm sit 1e4 above the
    feasible ones, spread by 0.1: SciPy's own test (std <= tol |mean|) calls them
    converged after one generation. The search's test reads the spread within the tier."""
    from mbcdr_pin.analysis.design import Evaluation, _converged

    ones = np.ones(60)
    crossing = Evaluation(margin=30.0 * ones,
                          violations={"crossing": rng.uniform(1e-3, 2e-3, 60)}).score()
    assert np.std(crossing) <= 1e-4 * abs(np.mean(crossing))     # SciPy's test: "converged"
    assert not _converged(crossing, 1e-4)
    spread = Evaluation(margin=30.0 + rng.uniform(0.0, 1.0, 60),
                        violations={"crossing": 0.0 * ones}).score()
    assert not _converged(spread, 1e-4)
    assert _converged(Evaluation(margin=30.0 + 1e-6 * rng.uniform(size=60),
                                 violations={"crossing": 0.0 * ones}).score(), 1e-4)
    mixed = np.concatenate([spread[:30], crossing[30:]])
    assert not _converged(mixed, 1e-4)
