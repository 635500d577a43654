"""Cable-cable clearance, the causes ``mbcdr check`` names, and the worst sample's tensions.

The segment distance is checked against analytic cases (parallel, crossing, skew, an end
point against a segment's interior) and against brute-force sampling of both segments;
the clearance subtracts the cables' radii; a pass-through between two samples is seen;
the check names the cables, the link, the first time and the count, on the leg and on a
non-leg model; the worst sample's tensions are those of its margin (a hand-solved case
and an LP).
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import FIXTURES, ROOT, SPARE, cable, robot_from
from problems import MODELS

from mbcdr_pin.analysis.design import DesignProblem
from mbcdr_pin.analysis.geometry import (
    Capsule,
    cable_clearances,
    segment_distance,
    segment_distances,
)
from mbcdr_pin.analysis.tensionability import check_reference
from mbcdr_pin.config.frame import DesignFrame
from mbcdr_pin.config.schema import CABLE_DIAMETER, parse_config
from mbcdr_pin.config.yamlio import load_yaml
from mbcdr_pin.exceptions import ConfigError
from mbcdr_pin.model.robot import CableRobot
from mbcdr_pin.plan.reference import build_reference
from mbcdr_pin.plan.task import task_trajectory
from mbcdr_pin.tension import tension_margin_lp, tension_margins
from mbcdr_pin.tension.margins import margin_tensions

LEG_TOUCHING = FIXTURES / "leg_touching_cables.yaml"


def _both(p0, p1, q0, q1) -> tuple[float, float]:
    """The closed form's and coal's distance."""
    p0, p1, q0, q1 = (np.asarray(v, float) for v in (p0, p1, q0, q1))
    return float(segment_distances(p0, p1, q0, q1)), segment_distance(p0, p1, q0, q1)


# --------------------------------------------------------------------------------------
# The segment-segment distance
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize(("p0", "p1", "q0", "q1", "expected"), [
    # parallel, overlapping along x, 0.3 apart in z
    ([0, 0, 0], [1, 0, 0], [0.2, 0, 0.3], [1.5, 0, 0.3], 0.3),
    # parallel, not overlapping: end to end, (0.5, 0, 0.4) -> 0.5^2 + 0.4^2
    ([0, 0, 0], [1, 0, 0], [1.5, 0, 0.4], [3, 0, 0.4], np.hypot(0.5, 0.4)),
    # collinear, a gap of 0.25
    ([0, 0, 0], [1, 0, 0], [1.25, 0, 0], [2, 0, 0], 0.25),
    # crossing in a plane: they intersect
    ([-1, 0, 0], [1, 0, 0], [0, -1, 0], [0, 1, 0], 0.0),
    # perpendicular, 0.2 above each other: skew, the common normal's length
    ([-1, 0, 0], [1, 0, 0], [0, -1, 0.2], [0, 1, 0.2], 0.2),
    # skew at 45 degrees, offset 0.05 along z, closest points interior
    ([-1, -1, 0], [1, 1, 0], [1, -1, 0.05], [-1, 1, 0.05], 0.05),
    # the lines cross beyond one segment's end: the end point to the other segment
    ([-1, 0, 0], [1, 0, 0], [0, 0.3, 0], [0, 2, 0], 0.3),
    # a T: an end point on the other segment's interior, 0.1 off
    ([0, 0, 0], [1, 0, 0], [0.5, 0.1, 0], [0.5, 1, 0], 0.1),
    # one segment is a point
    ([0, 0, 0], [1, 0, 0], [0.5, 0.3, 0.4], [0.5, 0.3, 0.4], 0.5),
])
def test_segment_distance_analytic_cases(p0, p1, q0, q1, expected):
    closed, by_coal = _both(p0, p1, q0, q1)
    assert closed == pytest.approx(expected, abs=1e-12)
    assert by_coal == pytest.approx(expected, abs=1e-9)
    # symmetric in the two segments and in each segment's direction
    assert _both(q1, q0, p1, p0)[0] == pytest.approx(expected, abs=1e-12)


@pytest.mark.slow
def test_segment_distance_against_brute_force(rng):
    """Nearly parallel, crossing and skew segments: the exact distance is never above the
    brute-force minimum over 2001 x 2001 sampled points, and within its resolution."""
    s = np.linspace(0.0, 1.0, 2001)
    for trial in range(40):
        p0, p1 = rng.normal(size=(2, 3))
        if trial % 4 == 0:    # nearly parallel
            q0 = p0 + rng.normal(size=3) * 0.3
            q1 = q0 + (p1 - p0) * (1.0 + 1e-4 * rng.normal()) + 1e-4 * rng.normal(size=3)
        else:
            q0, q1 = rng.normal(size=(2, 3))
        P = p0 + s[:, None] * (p1 - p0)
        Q = q0 + s[:, None] * (q1 - q0)
        d2 = (np.sum(P**2, 1)[:, None] + np.sum(Q**2, 1)[None, :] - 2.0 * P @ Q.T)
        brute = float(np.sqrt(max(d2.min(), 0.0)))
        step = max(np.linalg.norm(p1 - p0), np.linalg.norm(q1 - q0)) / 2000
        closed, by_coal = _both(p0, p1, q0, q1)
        assert closed <= brute + 1e-9
        assert closed == pytest.approx(brute, abs=step)
        assert by_coal == pytest.approx(closed, abs=1e-7)


# --------------------------------------------------------------------------------------
# The clearance and a pass-through between samples
# --------------------------------------------------------------------------------------
def test_clearance_subtracts_both_radii():
    # two perpendicular cables 10 mm apart (centre lines), 2 mm and 4 mm thick: 7 mm
    A = np.array([[[1.0, 0.0, 0.0], [0.0, 1.0, 0.01]]])
    B = np.array([[[-1.0, 0.0, 0.0], [0.0, -1.0, 0.01]]])
    cl = cable_clearances(A, B, [0.002, 0.004])
    assert cl.pairs == ((0, 1),)
    assert cl.clearance[0, 0] == pytest.approx(0.010 - 0.001 - 0.002, abs=1e-12)
    assert not cl.contact.any()
    # 2.5 mm apart: 2.5 - 3 = -0.5 mm, a contact
    cl = cable_clearances(A * [1, 1, 0.25], B * [1, 1, 0.25], [0.002, 0.004])
    assert cl.clearance[0, 0] == pytest.approx(-0.0005, abs=1e-12)
    assert cl.contact.all()


def test_a_pass_through_between_samples_is_a_crossing():
    """Cable 1 moves from 3 mm above cable 0 to 3 mm below it in one step: never closer
    than 1 mm of clearance at a sample, but it went through; beyond cable 0's end the
    same motion is not a crossing."""
    z = np.array([0.003, -0.003])
    A = np.zeros((2, 2, 3))
    B = np.zeros((2, 2, 3))
    A[:, 0], B[:, 0] = [1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]
    for k in range(2):
        A[k, 1], B[k, 1] = [0.2, 1.0, z[k]], [0.2, -1.0, z[k]]
    cl = cable_clearances(A, B, [0.002, 0.002])
    np.testing.assert_allclose(cl.clearance[:, 0], [0.001, 0.001], atol=1e-12)
    assert list(cl.crossed[:, 0]) == [False, True]
    assert list(cl.contact[:, 0]) == [False, True]
    # the same motion 0.5 m beyond the end of cable 0 (x = 1.5): the lines cross, the
    # cables do not
    A[:, 1, 0] = B[:, 1, 0] = 1.5
    cl = cable_clearances(A, B, [0.002, 0.002])
    assert not cl.crossed.any() and not cl.contact.any()


def test_cables_sharing_a_cuff_are_exempt():
    A = np.array([[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]])
    B = np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.5, 0.5, 0.5]]])
    cl = cable_clearances(A, B, [0.002] * 3)
    assert list(cl.exempt) == [True, False, False]
    assert np.isinf(cl.clearance[0, 0]) and not cl.contact[:, 0].any()


def test_cable_diameter_key_default_and_validation(tmp_path):
    raw = load_yaml(MODELS / "pendulum_3c.yaml")
    raw["robot"] = str(MODELS / "pendulum_3c.urdf")
    cfg = parse_config(raw, None)
    assert all(c.diameter == CABLE_DIAMETER == 0.002 for c in cfg.cables)
    raw["cables"][1]["cable"]["diameter"] = 0.003
    assert parse_config(raw, None).cables[1].diameter == 0.003
    for bad in (0.0, -0.001, 0.2, "thick"):
        raw["cables"][1]["cable"]["diameter"] = bad
        with pytest.raises(ConfigError, match=r"cables\[1\]\.cable\.diameter"):
            parse_config(raw, None)


# --------------------------------------------------------------------------------------
# The worst sample's tensions: those of the margin
# --------------------------------------------------------------------------------------
def test_margin_tensions_by_hand():
    """Two antagonists on one joint, W = [1, -1] (1 m arms), bounds 10..300 N.
    U = 0: T1 = T2, the margin is largest at the middle, T = 155 N, delta = 145 N.
    U = 20 N m: T1 = T2 + 20, min(T2 - 10, 300 - T1) is largest at T2 = 145 N:
    T = (165, 145) N, delta = 135 N."""
    W = np.array([[1.0, -1.0]])
    T, delta = margin_tensions(W, np.array([0.0]), 10.0, 300.0)
    np.testing.assert_allclose(T, [155.0, 155.0], atol=1e-9)
    assert delta == pytest.approx(145.0, abs=1e-9)
    T, delta = margin_tensions(W, np.array([20.0]), 10.0, 300.0)
    np.testing.assert_allclose(T, [165.0, 145.0], atol=1e-9)
    assert delta == pytest.approx(135.0, abs=1e-9)


@pytest.mark.parametrize(("n", "m"), [(3, 4), (1, 3), (2, 6)])
def test_margin_tensions_attain_the_exact_margin(rng, n, m):
    """The tensions solve W T = U and their own margin is the LP's (an independent
    solver) and the exact margin's; a cable with a zero null-space entry (a flat line)
    included."""
    t_min, t_max = np.full(m, 10.0), np.full(m, 300.0)
    for trial in range(40):
        W = rng.normal(size=(n, m)) * 0.1
        if trial % 10 == 0 and m == n + 1:
            W[:, -1] = 0.0
            W[0, -1] = 0.1  # the last cable alone produces U_0's remainder
        U = rng.normal(size=n) * 3.0
        T, delta = margin_tensions(W, U, t_min, t_max)
        lp = tension_margin_lp(W, U, t_min, t_max)
        assert delta == pytest.approx(lp, abs=1e-6)
        assert delta == pytest.approx(tension_margins(W[None], U[None], t_min,
                                                      t_max)[0], abs=1e-6)
        if np.isfinite(delta):
            np.testing.assert_allclose(W @ T, U, atol=1e-8)
            assert np.min(np.minimum(T - t_min, t_max - T)) == pytest.approx(delta,
                                                                              abs=1e-6)


# --------------------------------------------------------------------------------------
# What the check names: on the leg and on a non-leg model
# --------------------------------------------------------------------------------------
def _gait_check(path):
    robot = CableRobot.from_files(None, path)
    task = task_trajectory(robot, None)
    ref = build_reference(robot, task.trajectory, np.arange(0.0, task.span, 0.01))
    return robot, ref, check_reference(robot, ref)


def test_check_names_touching_cables_on_the_old_leg_layout():
    """The first shipped layout: feasible tensions, but shank_front and toe run through
    each other (a planar layout whose two segments intersect) at every sample."""
    robot, ref, report = _gait_check(LEG_TOUCHING)
    assert report.feasible.all() and not any(report.interference)
    assert not report.ok
    (c,) = report.contacts()
    assert c.cables == ("shank_front", "toe")
    assert c.samples == len(ref.t) and c.first_t == 0.0
    assert c.clearance == pytest.approx(-CABLE_DIAMETER, abs=1e-9)  # distance 0
    causes = report.causes()
    assert causes == [c.words()] and "not tensionable" not in causes[0]
    assert causes[0].startswith("cables shank_front and toe touch at t = 0.000 s (250 "
                                "samples")


def test_worst_sample_prints_the_tensions_of_the_margin():
    """The table's worst-sample tensions are at least t_min + margin and at most
    t_max - margin, one cable at each end (the QP's tensions were not)."""
    robot, ref, report = _gait_check(LEG_TOUCHING)
    s = report.summary()
    T = np.array(s["worst_tensions_n"])
    delta = s["worst_margin_n"]
    lo, hi = T - robot.t_min, robot.t_max - T
    assert np.min(np.minimum(lo, hi)) == pytest.approx(delta, abs=1e-6)
    assert np.min(lo) == pytest.approx(delta, abs=1e-6)
    assert np.min(hi) == pytest.approx(delta, abs=1e-6)
    w = report.worst
    np.testing.assert_allclose(ref.W[w] @ T, ref.U[w], atol=1e-8)
    line = next(x for x in report.table().splitlines() if x.startswith("worst sample"))
    shown = [float(v.split("=")[1]) for v in line.split("T = ")[1].split(" N")[0].split(", ")]
    np.testing.assert_allclose(shown, T, atol=0.051)


def _pendulum(**over) -> CableRobot:
    raw = load_yaml(MODELS / "pendulum_3c.yaml")
    raw["robot"] = str(MODELS / "pendulum_3c.urdf")
    for name, anchor in over.items():
        next(c for c in raw["cables"] if c["name"] == name)["anchor"] = anchor
    return CableRobot.from_config(parse_config(raw, MODELS / "pendulum_3c.yaml"))


def _excursion_check(robot):
    task = task_trajectory(robot, None)
    ref = build_reference(robot, task.trajectory, np.arange(0.0, task.span, 0.01))
    return ref, check_reference(robot, ref)


@pytest.mark.slow
def test_check_names_touching_cables_on_a_pendulum():
    """pendulum_3c with back_high's winch moved low behind the rod: its cable (from the
    rod's middle back) now crosses back_low's in the plane y = 0; the tensions stay
    feasible, so the only cause named is the contact."""
    ref0, ok = _excursion_check(_pendulum())
    assert ok.ok and not ok.contacts()
    ref, report = _excursion_check(_pendulum(back_high=[-0.5, 0.0, -0.75]))
    assert report.feasible.all(), report.table()
    (c,) = report.contacts()
    assert c.cables == ("back_low", "back_high")
    causes = report.causes()
    assert len(causes) == 1 and causes[0].startswith("cables back_low and back_high touch")
    assert f"({c.samples} samples" in causes[0]
    # first time: the first sample whose clearance is negative
    assert report.clearances.pairs == ((0, 1), (0, 2), (1, 2))
    k = int(np.argmax(report.clearances.clearance[:, 2] < 0.0))
    assert c.first_t == pytest.approx(ref.t[k])


def test_check_names_the_cable_and_the_link_it_runs_through():
    """A pendulum cable through its rod (urdf/pendulum.urdf's link capsule): the check
    names the cable, the link and the first time."""
    urdf = ROOT / "urdf" / "pendulum.urdf"
    robot = robot_from(urdf, ["joint"], [cable("c", [-1.0, 0.0, -0.5], "link",
                                               [0.3, 0.0, -0.9]), SPARE])
    ref = build_reference(robot, task_trajectory(robot, None).trajectory,
                          np.arange(0.0, 0.5, 0.1))
    cap = Capsule("rod_geometry", 1, np.array([0.0, 0.0, -0.2]), np.array([0.0, 0.0, -0.8]),
                  0.05, link="link")
    report = check_reference(robot, ref, capsules=[cap])
    hit = [k for k, h in enumerate(report.interference) if h]
    assert hit
    (e,) = report.interferences()
    assert (e.cable, e.link, e.samples) == ("c", "link", len(hit))
    assert e.first_t == pytest.approx(ref.t[hit[0]])
    assert report.causes()[-1].startswith(f"cable c runs through link at t = "
                                          f"{ref.t[hit[0]]:.3f} s")


def _mbcdr(*args: str, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mbcdr_pin.cli", *args], capture_output=True,
                          text=True, timeout=300, cwd=cwd)


@pytest.mark.slow
def test_cli_check_verdict_names_the_touching_cables(tmp_path):
    out = _mbcdr("check", "--cables", str(LEG_TOUCHING), "--json", str(tmp_path / "c.json"))
    assert out.returncode == 1, out.stdout + out.stderr
    assert out.stderr.count("\n") == 1
    assert "cables shank_front and toe touch at t = 0.000 s" in out.stderr
    assert "not tensionable" not in out.stderr
    data = json.loads((tmp_path / "c.json").read_text())["summary"]
    assert data["contacts"][0]["cables"] == ["shank_front", "toe"]
    assert data["feasible_samples"] == data["samples"] == data["contact_samples"]


@pytest.mark.slow
def test_run_refuses_touching_cables_unless_forced(tmp_path):
    args = ("run", "--cables", str(LEG_TOUCHING), "--duration", "0.1", "--no-figures",
            "--no-playback")
    refused = _mbcdr(*args, "--out", str(tmp_path / "a"))
    assert refused.returncode == 2, refused.stdout + refused.stderr
    assert "cables shank_front and toe touch" in refused.stderr
    assert not (tmp_path / "a").exists()
    forced = _mbcdr(*args, "--force", "--out", str(tmp_path / "b"))
    assert forced.returncode == 1, forced.stdout + forced.stderr
    assert "touch" in forced.stderr


# --------------------------------------------------------------------------------------
# The design's constraint
# --------------------------------------------------------------------------------------
@pytest.mark.slow
def test_design_crossing_constraint_counts_the_diameters():
    """A frame that moves nothing: the crossing violation is the mean over samples of
    max(0, clearance_min - (distance - (d_i + d_j)/2)), so thicker cables add exactly
    their extra radii where the constraint is active."""
    robot = _pendulum()
    ref, report = _excursion_check(robot)
    d = report.clearances.clearance + CABLE_DIAMETER  # centre-line distances (K, 3)
    need = float(np.min(d)) + 0.01  # active at some samples
    frame = DesignFrame(cables=(), cable_clearance=need)
    viol = DesignProblem([(robot, ref)], frame).evaluate(np.zeros((1, 0))).violations
    expect = np.maximum(0.0, need - (d - CABLE_DIAMETER)).sum(axis=1).mean()
    assert viol["crossing"][0] == pytest.approx(expect, rel=1e-9, abs=1e-12)
    raw = load_yaml(MODELS / "pendulum_3c.yaml")
    raw["robot"] = str(MODELS / "pendulum_3c.urdf")
    for c in raw["cables"]:
        c["cable"]["diameter"] = 0.006
    thick = CableRobot.from_config(parse_config(raw, None))
    viol = DesignProblem([(thick, ref)], frame).evaluate(np.zeros((1, 0))).violations
    expect = np.maximum(0.0, need - (d - 0.006)).sum(axis=1).mean()
    assert viol["crossing"][0] == pytest.approx(expect, rel=1e-9, abs=1e-12)


# --------------------------------------------------------------------------------------
# The shipped layouts
# --------------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("path", [ROOT / "cables.yaml", ROOT / "urdf" / "human_left_leg.yaml"])
def test_shipped_layouts_are_physically_valid(path):
    """Over the normative gait (every 0.01 s): no cable-limb interference, no two cables
    closer than 5 mm surface to surface (none touching nor passing through), and a
    worst-case tension margin of at least 45 N."""
    robot, ref, report = _gait_check(path)
    assert report.ok, report.table()
    assert report.geometry_note is None and not any(report.interference)
    assert not report.contacts()
    assert report.closest()[1] >= 0.005
    assert report.margin.min() >= 45.0


def test_check_names_a_leg_cable_through_the_thigh():
    """The old leg layout with thigh_back's winch moved in front of the hip: the cable
    from the back of the thigh runs through the thigh to it. Named: the cable, the link
    (the capsule's link, not its geometry's name), the first time and the count."""
    raw = load_yaml(LEG_TOUCHING)
    raw["robot"] = str(ROOT / "urdf" / "lower_limb.urdf")
    raw["cables"][0]["anchor"]["point"] = [1.2, 0.0, -0.2]
    robot = CableRobot.from_config(parse_config(raw, LEG_TOUCHING))
    task = task_trajectory(robot, None)
    ref = build_reference(robot, task.trajectory, np.arange(0.0, task.span, 0.05))
    report = check_reference(robot, ref)
    hit = [k for k, h in enumerate(report.interference) if ("thigh_back", "thigh_0") in h]
    assert hit
    thigh = [e for e in report.interferences() if e.cable == "thigh_back"]
    assert [(e.link, e.samples) for e in thigh if e.link == "thigh"] == [("thigh", len(hit))]
    e = next(e for e in thigh if e.link == "thigh")
    assert e.first_t == pytest.approx(ref.t[hit[0]])
    assert e.words() in report.causes()
