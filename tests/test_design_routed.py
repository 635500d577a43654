"""Layout design (``mbcdr design``) with routed cables (docs/routing.md): the batched
geometry, guides as design variables, the written file, the frame's refusals.

Every figure of the design is checked against an independent path: the layout written
as a cable file and read back by :class:`CableRobot` (Pinocchio's kinematics, the
cable's segment sums), ``mbcdr check`` (:func:`~mbcdr_pin.analysis.tensionability.
check_reference`: coal's distances, the exact margin) and a linear program written here.
Searches are short (a few samples and generations, seeded).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from problems import MODELS
from test_fault_tolerant_design import independent_single_fault_margin

from mbcdr_pin import CableRobot
from mbcdr_pin.analysis.design import DesignProblem, SearchSettings
from mbcdr_pin.analysis.geometry import interference, limb_capsules, routed_clearances
from mbcdr_pin.analysis.tensionability import check_reference
from mbcdr_pin.cli import main
from mbcdr_pin.config.frame import parse_frame
from mbcdr_pin.config.yamlio import load_yaml
from mbcdr_pin.plan.reference import build_reference, reference_from_samples
from mbcdr_pin.plan.task import task_trajectory
from mbcdr_pin.studies.layout_design import design_file

ROUTED = {"arm2_routed": MODELS / "arm2_routed.yaml", "leg5_routed": MODELS / "leg5_routed.yaml"}

#: What may move in the geometry tests: every routed cable's guides and attachment in
#: wide ranges around their links (so that some candidates run through the limbs).
WIDE = {
    "arm2_routed": {"cables": [{
        "name": "biarticular",
        "anchor": {"box": {"min": [-0.9, -0.2, -0.4], "max": [-0.4, 0.1, 0.3]}},
        "route": [{"point": {"min": [-0.12, -0.08, 0.0], "max": [0.12, 0.08, 0.3]}},
                  {"along": [0.3, 1.0], "offset": {"min": [-0.1, -0.08, -0.05],
                                                   "max": [0.1, 0.08, 0.05]}}],
        "attachment": {"point": {"min": [-0.08, -0.06, 0.02], "max": [0.08, 0.06, 0.3]}}}]},
    "leg5_routed": {"cables": [{
        "name": "hamstring",
        "anchor": {"relative_to": "hip", "box": {"min": [-0.9, 0.0, -0.3],
                                                 "max": [-0.5, 0.1, 0.3]}},
        "route": [{"along": [0.2, 1.0], "offset": {"min": [-0.15, -0.1, -0.05],
                                                   "max": [0.15, 0.1, 0.05]}}],
        "attachment": {"along": [0.1, 0.6], "offset": {"min": [-0.1, -0.05, 0.0],
                                                       "max": [0.1, 0.1, 0.0]}}}]},
}


def _postures(robot: CableRobot, rng, k: int = 16):
    """k postures drawn within the joints' limits (zero rates)."""
    lo, hi = robot.lower, robot.upper
    theta = lo + rng.random((k, robot.n_dof)) * (hi - lo)
    zero = np.zeros_like(theta)
    return reference_from_samples(robot, np.arange(k) * 0.01, theta, zero, zero)


def _fine(robot: CableRobot, k: int = 250):
    task = task_trajectory(robot)
    return build_reference(robot, task.trajectory, np.arange(k) * task.span / k)


def _entry(link: str, along: float, vec: np.ndarray) -> dict:
    v = [float(x) for x in vec]
    return {"link": link, "point": v} if np.isnan(along) else \
        {"link": link, "along": float(along), "offset": v}


def _as_robot(problem: DesignProblem, x: np.ndarray, template: Path, tmp: Path
              ) -> CableRobot:
    """Candidate x written as a cable file at full precision and read back."""
    rel, along, local, _ = problem.decode(x[None, :])
    guides = problem.decode_guides(x[None, :])
    raw = load_yaml(template)
    raw["robot"] = str((template.parent / raw["robot"]).resolve())
    for j, (c, pc) in enumerate(zip(raw["cables"], problem.cables, strict=True)):
        point = [float(v) for v in rel[0, j]]
        rt = pc.rail.relative_to
        c["anchor"] = point if rt is None else {"relative_to": rt, "point": point}
        c["attachment"] = _entry(pc.link, along[0, j], local[0, j])
        if guides[j]:
            c["route"] = [_entry(g["link"], al[0], vec[0])
                          for g, (al, vec) in zip(c["route"], guides[j], strict=True)]
    path = tmp / "candidate.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return CableRobot.from_files(None, path)


# --------------------------------------------------------------------------------------
# The batched geometry against CableRobot and mbcdr check
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("model", sorted(ROUTED))
def test_batched_lengths_and_W_at_the_base_layout_are_the_robot_s(model, rng):
    robot = CableRobot.from_files(None, ROUTED[model])
    assert robot.routed
    ref = _postures(robot, rng)
    problem = DesignProblem([(robot, ref)], parse_frame({}))  # every item fixed
    assert problem.dim == 0
    rho, W = problem.cable_geometry(np.zeros((1, 0)))
    for k, th in enumerate(ref.theta):
        np.testing.assert_allclose(rho[0, k], robot.cable_lengths(th), rtol=0, atol=1e-12)
        np.testing.assert_allclose(W[0, k], robot.structure_matrix(th), rtol=0, atol=1e-12)
        np.testing.assert_allclose(W[0, k].T, robot.cable_jacobian(th), rtol=0, atol=1e-12)


@pytest.mark.parametrize("model", sorted(ROUTED))
def test_batched_geometry_of_moved_guides_is_the_written_robot_s(model, rng, tmp_path):
    """Random candidates whose guides, attachment and anchor move: lengths, W, the
    interference per segment and the cable-cable clearance per pair of segments, against
    the candidate written as a file and read back (Pinocchio; coal's distances)."""
    robot = CableRobot.from_files(None, ROUTED[model])
    ref = _postures(robot, rng, 10)
    problem = DesignProblem([(robot, ref)], parse_frame({**WIDE[model], "cable_clearance":
                                                         0.05}))
    X = rng.random((6, problem.dim))
    ev = problem.evaluate(X, detail=True)
    assert ev.detail is not None
    rho, W = problem.cable_geometry(X)
    hits_seen = 0
    for p in range(X.shape[0]):
        other = _as_robot(problem, X[p], ROUTED[model], tmp_path)
        own = other.clone()
        caps = limb_capsules(other)
        clear = routed_clearances(other.clone(), ref.theta)
        for k, th in enumerate(ref.theta):
            np.testing.assert_allclose(rho[p, k], other.cable_lengths(th), atol=1e-12)
            np.testing.assert_allclose(W[p, k], other.structure_matrix(th), atol=1e-12)
            hits = set(interference(own, th, caps))
            batched = {(other.cable_names[j], caps[i].name)
                       for j in range(other.n_cables) for i in range(len(caps))
                       if ev.detail["interference"][p, k, j, i] > 0}
            assert batched == hits
            hits_seen += len(hits)
        for c, (i, j) in enumerate(clear.pairs):
            depth = ev.detail["crossing"].get((i, j))
            if depth is None:  # exempt by the design (a shared fixed anchor or cuff)
                continue
            expected = np.maximum(0.0, 0.05 - clear.clearance[:, c])
            np.testing.assert_allclose(depth[p], expected, atol=1e-9)
    assert hits_seen > 0  # the ranges are wide enough to test the interference


@pytest.mark.parametrize("model", sorted(ROUTED))
def test_batched_margin_at_the_base_layout_is_mbcdr_check_s(model):
    robot = CableRobot.from_files(None, ROUTED[model])
    ref = _fine(robot, 120)
    problem = DesignProblem([(robot, ref)], parse_frame({}))
    ev = problem.evaluate(np.zeros((1, 0)))
    report = check_reference(robot, ref)
    assert float(ev.margin[0]) == pytest.approx(float(report.margin.min()), abs=1e-9)
    assert ev.violations["interference"][0] == 0.0 and not any(report.interference)


def test_single_fault_margin_of_a_routed_layout_is_the_lp_s():
    """--fault-tolerant's figure on the routed leg (five cables, three joints) equals a
    linear program on the robot's own W."""
    robot = CableRobot.from_files(None, ROUTED["leg5_routed"])
    ref = _fine(robot, 20)
    problem = DesignProblem([(robot, ref)], parse_frame({}), fault_tolerant=True)
    ev = problem.evaluate(np.zeros((1, 0)))
    assert ev.fault_margin is not None
    expect = independent_single_fault_margin(robot, ref)
    assert float(ev.fault_margin[0]) == pytest.approx(expect, abs=1e-6)


def test_fault_tolerant_design_of_a_routed_leg_names_its_single_fault(tmp_path, capsys):
    """``--fault-tolerant`` on the routed leg: a short search does not find a layout that
    survives every single fault; exit 1 names the cable whose loss binds, the routed
    layout is written all the same, and no fault is simulated."""
    out = tmp_path / "ft.yaml"
    status = main(["design", "--cables", str(ROUTED["leg5_routed"]), "-o", str(out),
                   "--fault-tolerant", "--samples", "4", "--popsize", "4", "--generations",
                   "2", "--fault-moments", "1", "--quiet"])
    cap = capsys.readouterr()
    err = cap.err.strip().splitlines()
    assert status == 1 and len(err) == 1 and "single fault (without cable" in err[0], err
    assert "single faults: not simulated" in cap.out
    assert CableRobot.from_files(None, out).routed


# --------------------------------------------------------------------------------------
# Guides as design variables, the written file
# --------------------------------------------------------------------------------------
GUIDE_ALONG = (0.6, 0.95)
GUIDE_LO, GUIDE_HI = [-0.13, 0.04, 0.0], [-0.11, 0.06, 0.0]


def test_a_free_guide_moves_within_its_range_and_is_written_there(tmp_path):
    base = ROUTED["leg5_routed"]
    frame = tmp_path / "frame.yaml"
    frame.write_text(yaml.safe_dump({"cables": [{"name": "hamstring", "route": [
        {"along": list(GUIDE_ALONG), "offset": {"min": GUIDE_LO, "max": GUIDE_HI}}]}]}))
    from mbcdr_pin.config.frame import load_frame

    robot = CableRobot.from_files(None, base)
    out = tmp_path / "designed.yaml"
    outcome = design_file(robot, task_trajectory(robot), out, frame=load_frame(frame),
                          samples=8, search=SearchSettings(seed=3, popsize=4, maxiter=3,
                                                           start=False))
    res = outcome.result
    assert res.parameters == 3  # along, offset x, offset y
    j = res.names.index("hamstring")
    guide = load_yaml(out)["cables"][j]["route"][0]
    assert guide["link"] == "thigh"
    assert GUIDE_ALONG[0] <= guide["along"] <= GUIDE_ALONG[1]
    assert np.all(np.asarray(guide["offset"]) >= np.asarray(GUIDE_LO) - 1e-12)
    assert np.all(np.asarray(guide["offset"]) <= np.asarray(GUIDE_HI) + 1e-12)
    assert res.routes[j] == [guide]
    # it moved from the base file's guide, and the others are as the base file has them
    assert guide != load_yaml(base)["cables"][j]["route"][0]
    for c_new, c_old in zip(load_yaml(out)["cables"], load_yaml(base)["cables"],
                            strict=True):
        if c_old["name"] != "hamstring":
            assert c_new["anchor"] == c_old["anchor"]
            assert c_new["attachment"] == c_old["attachment"]
    # the written file, read back and checked, has the design's margin
    written = CableRobot.from_files(None, out)
    report = check_reference(written, _fine(written))
    assert float(report.margin.min()) == pytest.approx(outcome.margin, abs=1e-9)
    # the search's own figure, before the file's 6 decimals
    assert res.margin == pytest.approx(outcome.margin, abs=1e-3)


@pytest.mark.slow
def test_a_free_guide_alone_is_searched_to_the_best_corner_of_its_range(tmp_path, capsys):
    """Only the hamstring's guide moves. The fixed shank_front and toe run exactly the
    frame's 20 mm clearance plus the search's 2 mm safety margin apart: every candidate
    then violated that by 6e-9 m alike, the search stopped after one generation, and the
    layout reported was a random one. The best guide of this range sits at its corner
    (along 0.6, offset x -0.13 m; found by hand with mbcdr check): the search must reach
    that corner's margin, which check computes here on the written corner."""
    base = ROUTED["leg5_routed"]
    frame = tmp_path / "frame.yaml"
    frame.write_text(yaml.safe_dump({"relative_to": "hip", "cables": [{
        "name": "hamstring", "route": [{"along": [0.6, 0.95], "offset": {
            "min": [-0.13, 0.04, 0.0], "max": [-0.11, 0.06, 0.0]}}]}]}))
    out = tmp_path / "designed.yaml"
    code = main(["design", "--cables", str(base), "--frame", str(frame), "--time-limit",
                 "30", "-o", str(out), "--quiet"])
    text = capsys.readouterr().out
    assert code == 0, text
    raw = load_yaml(base)
    j = [c["name"] for c in raw["cables"]].index("hamstring")
    raw["robot"] = str((Path(base).parent / raw["robot"]).resolve())
    raw["cables"][j]["route"] = [{"link": "thigh", "along": 0.6,
                                  "offset": [-0.13, 0.05, 0.0]}]
    corner = tmp_path / "corner.yaml"
    corner.write_text(yaml.safe_dump(raw))
    robot = CableRobot.from_files(None, corner)
    corner_margin = float(check_reference(robot, _fine(robot)).margin.min())
    designed = CableRobot.from_files(None, out)
    margin = float(check_reference(designed, _fine(designed)).margin.min())
    assert margin >= corner_margin - 0.05, (margin, corner_margin)


@pytest.mark.slow
def test_a_short_design_of_the_routed_arm_is_no_worse_than_its_start(tmp_path, capsys):
    """arm2_routed (seven cables on two joints: every margin is a linear program): the
    biarticular cable's winch and second guide move; the layout found is at least as good
    as the base one, and its file loads and passes ``mbcdr check``."""
    base = ROUTED["arm2_routed"]
    frame = tmp_path / "frame.yaml"
    frame.write_text(yaml.safe_dump({"cable_clearance": 0.01, "cables": [{
        "name": "biarticular",
        "anchor": {"box": {"min": [-0.8, -0.04, -0.2], "max": [-0.5, -0.04, 0.1]}},
        "route": [None, {"along": [0.7, 0.97], "offset": [-0.08, -0.04, 0.0]}]}]}))
    out = tmp_path / "arm.yaml"
    robot = CableRobot.from_files(None, base)
    before = check_reference(robot, _fine(robot))
    assert before.ok
    status = main(["design", "--cables", str(base), "--frame", str(frame), "-o", str(out),
                   "--samples", "6", "--popsize", "4", "--generations", "3", "--seed", "2",
                   "--quiet"])
    assert status == 0, capsys.readouterr().err
    written = CableRobot.from_files(None, out)
    assert written.routed and written.n_points == robot.n_points
    after = check_reference(written, _fine(written))
    assert after.ok
    assert after.margin.min() >= before.margin.min() - 1e-3
    raw = load_yaml(out)["cables"][-1]
    assert raw["route"][0] == load_yaml(base)["cables"][-1]["route"][0]  # fixed: as given
    assert 0.7 <= raw["route"][1]["along"] <= 0.97
    capsys.readouterr()
    assert main(["check", "--cables", str(out)]) == 0


# --------------------------------------------------------------------------------------
# Refusals
# --------------------------------------------------------------------------------------
_BIARTICULAR_ALONG = {"along": [0.5, 0.9], "offset": [-0.08, -0.04, 0.0]}


@pytest.mark.parametrize(("entry", "key"), [
    ({"name": "upper_front", "route": [_BIARTICULAR_ALONG]}, "cables[0].route"),
    ({"name": "biarticular", "route": [_BIARTICULAR_ALONG]}, "cables[0].route"),
    ({"name": "biarticular", "route": {"along": 0.5}}, "cables[0].route"),
    ({"name": "biarticular", "route": []}, "cables[0].route"),
    ({"name": "biarticular", "route": [None, {**_BIARTICULAR_ALONG, "link": "fore"}]},
     "cables[0].route[1].link"),
    ({"name": "biarticular", "route": [None, {"along": [0.5, 1.2]}]},
     "cables[0].route[1].along[1]"),
    ({"name": "biarticular", "route": [{"along": 0.5, "point": [0.0, 0.0, 0.1]}, None]},
     "cables[0].route[0]"),
    ({"name": "biarticular", "route": [None, {"along": 0.5, "offset": {
        "min": [0.0, 0.0, 0.0], "max": [-0.1, 0.0, 0.0]}}]}, "cables[0].route[1].offset.max[0]"),
    ({"name": "biarticular", "route": [None, {"along": 0.5, "offst": [0.0, 0.0, 0.0]}]},
     "cables[0].route[1]"),
])
def test_bad_guide_entries_of_the_frame_are_refused(entry, key, tmp_path, capsys):
    frame = tmp_path / "frame.yaml"
    frame.write_text(yaml.safe_dump({"cables": [entry]}))
    out = tmp_path / "out.yaml"
    assert main(["design", "--cables", str(ROUTED["arm2_routed"]), "--frame", str(frame),
                 "-o", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and key in err[0] and "frame.yaml" in err[0], err
    assert not out.exists()
