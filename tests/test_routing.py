"""Cables routed over several links (docs/routing.md): the cable file, the lengths and
J_c against independent computations, the plant's physics with routed cables.

The routed models are ``tests/models/arm2_routed.yaml`` (a biarticular cable over two
guides on the upper arm) and ``tests/models/leg5_routed.yaml`` (the leg's back cable over
a guide on the thigh to the shank).
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pinocchio as pin
import pytest
import yaml
from conftest import random_configs
from problems import MODELS

from mbcdr_pin import CableRobot
from mbcdr_pin.config import load_config, parse_config
from mbcdr_pin.config.schema import MAX_GUIDES
from mbcdr_pin.exceptions import ConfigError
from mbcdr_pin.model.cable_kinds import RoutedCable, StraightCable, kinds
from mbcdr_pin.sim.plant import Plant, static_pretension

ARM = MODELS / "arm2_routed.yaml"
LEG = MODELS / "leg5_routed.yaml"
#: the biarticular cable of the arm
BI = 6


def _raw(path) -> dict:
    return yaml.safe_load(path.read_text())


def _robot(raw: dict, base=MODELS) -> CableRobot:
    return CableRobot.from_config(parse_config(raw, None, base=base))


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


@pytest.fixture(scope="module")
def arm() -> CableRobot:
    return CableRobot.from_files(None, ARM)


# --------------------------------------------------------------------------------------
# The cable file
# --------------------------------------------------------------------------------------
def test_files_without_route_read_as_before():
    for path in sorted(MODELS.glob("*.yaml")):
        cfg = load_config(path)
        robot = CableRobot.from_config(cfg)
        for c, cab in zip(cfg.cables, robot.cables, strict=True):
            assert isinstance(cab, (RoutedCable if c.route else StraightCable))
            assert cab.n_points == 2 + len(c.route)
        assert robot.routed == any(c.route for c in cfg.cables)
    assert set(kinds()) >= {"straight", "routed"}


def _bad(fn) -> ConfigError:
    raw = _raw(ARM)
    fn(raw["cables"][BI])
    with pytest.raises(ConfigError) as e:
        _robot(raw)
    return e.value


def test_route_unknown_link_names_the_key_and_the_links():
    err = _bad(lambda c: c["route"][1].__setitem__("link", "humerus"))
    assert err.key == f"cables[{BI}].route[1].link" and err.value == "humerus"
    assert "upper" in str(err) and "fore" in str(err)   # the valid links are listed
    assert "\n" not in str(err)


def test_route_two_points_at_one_place():
    err = _bad(lambda c: c["route"].insert(1, copy.deepcopy(c["route"][0])))
    assert err.key == f"cables[{BI}].route[1]"
    assert "same place" in str(err)


def test_route_zero_length_segment_at_home():
    # a guide on the upper arm at the elbow's origin, the attachment at the forearm's
    # origin: different links, the same place at home
    def fn(c):
        c["route"] = [{"link": "upper", "point": [0.0, 0.0, 0.5]}]
        c["attachment"] = {"link": "fore", "point": [0.0, 0.0, 0.0]}

    err = _bad(fn)
    assert err.key == f"cables[{BI}].attachment"
    assert "length" in str(err)


def test_route_too_many_guides():
    err = _bad(lambda c: c.__setitem__("route", [
        {"link": "upper", "point": [-0.06, -0.04, 0.05 * (k + 1)]}
        for k in range(MAX_GUIDES + 1)]))
    assert err.key == f"cables[{BI}].route"
    assert str(MAX_GUIDES) in str(err)


@pytest.mark.parametrize("route, key", [
    ([], f"cables[{BI}].route"),
    ("upper", f"cables[{BI}].route"),
    ([{"link": "upper"}], f"cables[{BI}].route[0]"),
    ([{"link": "upper", "point": [0.0, 0.1]}], f"cables[{BI}].route[0].point"),
    ([{"link": "upper", "along": 1.5}], f"cables[{BI}].route[0].along"),
])
def test_route_bad_forms(route, key):
    err = _bad(lambda c: c.__setitem__("route", route))
    assert err.key == key


def test_bad_route_exits_2_with_one_line(tmp_path, capsys):
    from mbcdr_pin.cli import main

    raw = _raw(ARM)
    raw["robot"] = str(MODELS / raw["robot"])
    raw["cables"][BI]["route"][0]["link"] = "humerus"
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(raw))
    code = main(["check", "--cables", str(path)])
    err = capsys.readouterr().err
    assert code == 2
    assert f"cables[{BI}].route[0].link" in err and err.count("\n") == 1


# --------------------------------------------------------------------------------------
# Lengths and J_c, independently
# --------------------------------------------------------------------------------------
def _arm_points(theta: np.ndarray) -> np.ndarray:
    """The biarticular cable's points by hand: the shoulder at the origin, both joints
    about y, the elbow 0.5 m up the upper arm (arm2_6c.urdf); the second guide is at
    along 0.97 of the upper arm's 0.5 m."""
    R1, R12 = _ry(theta[0]), _ry(theta[0] + theta[1])
    elbow = R1 @ np.array([0.0, 0.0, 0.5])
    return np.array([[-0.66, -0.04, -0.02],
                     R1 @ np.array([-0.08, -0.04, 0.1]),
                     R1 @ np.array([-0.08, -0.04, 0.485]),
                     elbow + R12 @ np.array([-0.06, -0.04, 0.07])])


def test_lengths_against_a_hand_computation(arm, rng):
    for th in random_configs(arm, rng, 20):
        P = _arm_points(th)
        expected = sum(np.linalg.norm(P[k + 1] - P[k]) for k in range(3))
        assert abs(arm.cable_lengths(th)[BI] - expected) < 1e-14
        np.testing.assert_allclose(arm.cable_points(th)[BI], P, atol=1e-15)
        np.testing.assert_allclose(arm.attachment_points(th)[BI], P[-1], atol=1e-15)


def test_biarticular_row_against_the_moment_arms(arm, rng):
    # the row is the moment of the cable's pulls about each joint's axis (both along y):
    # about the elbow only the last segment pulls on the forearm; about the shoulder the
    # two pulls of the last segment (on the forearm and on the second guide) cancel, as
    # they lie on one line, and the segment between the guides is inside the upper arm,
    # so the first segment's pull on the first guide is all that is left
    for th in random_configs(arm, rng, 10):
        P = _arm_points(th)
        u_first = (P[0] - P[1]) / np.linalg.norm(P[0] - P[1])
        u_last = (P[2] - P[3]) / np.linalg.norm(P[2] - P[3])
        elbow = _ry(th[0]) @ np.array([0.0, 0.0, 0.5])
        y = np.array([0.0, 1.0, 0.0])
        shoulder = np.cross(P[1], u_first) @ y
        elbow_arm = np.cross(P[3] - elbow, u_last) @ y
        row = arm.cable_jacobian(th)[BI]
        assert abs(row[0] - shoulder) < 1e-13
        assert abs(row[1] - elbow_arm) < 1e-13
        assert abs(row[1]) > 1e-3                       # it is biarticular


@pytest.mark.parametrize("path", [ARM, LEG])
def test_jacobian_against_central_differences(path, rng):
    robot = CableRobot.from_files(None, path)
    h = 1e-6
    for th in random_configs(robot, rng, 8):
        J = robot.cable_jacobian(th)
        fd = np.zeros_like(J)
        for i in range(robot.n_dof):
            e = np.zeros(robot.n_dof)
            e[i] = h
            fd[:, i] = -(robot.cable_lengths(th + e) - robot.cable_lengths(th - e)) / (2 * h)
        np.testing.assert_allclose(J, fd, atol=1e-8)


@pytest.mark.parametrize("path", [ARM, LEG])
def test_jdot_against_differences_of_the_jacobian(path, rng):
    robot = CableRobot.from_files(None, path)
    h = 1e-6
    for th in random_configs(robot, rng, 5):
        v = rng.uniform(-1.5, 1.5, robot.n_dof)
        fd = (robot.cable_jacobian(th + h * v) - robot.cable_jacobian(th - h * v)) @ v / (2 * h)
        np.testing.assert_allclose(robot.jacobian_derivative_times_velocity(th, v), fd,
                                   atol=1e-7)


def test_a_guide_on_the_attachments_own_link_is_a_straight_cable_to_it(rng):
    # routed: anchor -> guide g on the forearm -> attachment b on the forearm; straight:
    # anchor -> g. Same row of J_c; the lengths differ by the constant |g - b|.
    g, b = [0.04, -0.04, 0.3], [-0.06, -0.04, 0.07]
    routed, straight = _raw(ARM), _raw(ARM)
    routed["cables"][BI]["route"] = [{"link": "fore", "point": g}]
    routed["cables"][BI]["attachment"] = {"link": "fore", "point": b}
    del straight["cables"][BI]["route"]
    straight["cables"][BI]["attachment"] = {"link": "fore", "point": g}
    r, s = _robot(routed), _robot(straight)
    gap = float(np.linalg.norm(np.subtract(g, b)))
    for th in random_configs(r, rng, 10):
        np.testing.assert_allclose(r.cable_jacobian(th), s.cable_jacobian(th), atol=1e-15,
                                   rtol=0)
        assert abs(r.cable_lengths(th)[BI] - s.cable_lengths(th)[BI] - gap) < 1e-15
        v = rng.uniform(-1, 1, 2)
        np.testing.assert_allclose(r.jacobian_derivative_times_velocity(th, v),
                                   s.jacobian_derivative_times_velocity(th, v), atol=1e-14)


def test_the_straight_kind_gives_the_robots_numbers(rng):
    # the robot computes straight cables all at once; the Cable type's segment sum
    # (Pinocchio's frame Jacobians) gives the same numbers
    robot = CableRobot.from_files(None, MODELS / "arm2_6c.yaml")
    data = robot.model.createData()
    row = np.zeros(robot.n_dof)
    for th in random_configs(robot, rng, 5):
        pin.computeJointJacobians(robot.model, data, th)
        pin.updateFramePlacements(robot.model, data)
        rho, J = robot.cable_lengths(th), robot.cable_jacobian(th)
        for j, cab in enumerate(robot.cables):
            assert isinstance(cab, StraightCable)
            assert abs(cab.length(data) - rho[j]) < 1e-15
            np.testing.assert_allclose(cab.jacobian_row(robot.model, data, row), J[j],
                                       atol=1e-15)


# --------------------------------------------------------------------------------------
# The plant with routed cables
# --------------------------------------------------------------------------------------
def _held_run(robot: CableRobot, kernel: str, steps: int, offset=(0.15, -0.2),
              rates=(0.4, -0.6), **kw):
    """The arm pretensioned at home + ``offset``, the motors at the pretension's torque,
    released with joint ``rates``; the logged states and tensions, every step."""
    theta = robot.home + np.array(offset)
    q0, T0, status = static_pretension(robot, theta)
    assert status == "optimal"
    p = Plant(robot, kernel=kernel, **kw)
    assert p.kernel == kernel
    tau = -p.r * T0
    dth = np.array(rates)
    p.reset(p.pack(theta, dth, q0, -(robot.cable_jacobian(theta) @ dth) / p.r), tau=tau)
    xs, Ts = [], []
    for _ in range(steps):
        p.step()
        xs.append(p.x.copy())
        Ts.append(p.tensions(p.x))
    return p, tau, np.array(xs), np.array(Ts)


@pytest.mark.parametrize("kernel", ["reference", "numba"])
def test_logged_run_obeys_the_dynamics_with_the_routed_jacobian(arm, kernel):
    if kernel == "numba":
        from mbcdr_pin.sim import plant_kernel
        if plant_kernel.compiled() is None:
            pytest.skip(plant_kernel.numba_status())
    p, _, xs, Ts = _held_run(arm, kernel, 400)
    n = arm.n_dof
    th, dth = xs[:, :n], xs[:, n:2 * n]
    assert Ts[:, BI].min() > 0.0          # the routed cable stays taut
    data = arm.model.createData()
    worst, scale = 0.0, 0.0
    for k in range(5, len(xs) - 5, 9):
        dd = (dth[k + 1] - dth[k - 1]) / (2 * p.dt)
        M = pin.crba(arm.model, data, th[k])
        M = np.triu(M) + np.triu(M, 1).T
        N = pin.nonLinearEffects(arm.model, data, th[k], dth[k])
        # the routed cable's generalized force from the hand-computed points
        U = arm.cable_jacobian(th[k]).T @ Ts[k] + arm.passive.torque(th[k], dth[k])
        worst = max(worst, float(np.abs(M @ dd + N - U).max()))
        scale = max(scale, float(np.abs(U).max()))
        # J_c's row of the routed cable, by differences of the hand lengths
        h = 1e-6
        fd = [-(sum(np.linalg.norm(np.diff(_arm_points(th[k] + h * e), axis=0), axis=1))
                - sum(np.linalg.norm(np.diff(_arm_points(th[k] - h * e), axis=0), axis=1)))
              / (2 * h) for e in np.eye(n)]
        np.testing.assert_allclose(arm.cable_jacobian(th[k])[BI], fd, atol=1e-8)
    assert worst < 0.02 * scale, (worst, scale)


def test_energy_is_conserved_with_a_routed_cable():
    # no damping, no friction, constant motor torques: the total energy (with the motors'
    # potential -tau^T q) stays put while the arm swings on its routed cable; the end
    # stops (dampers) are off, as in tests/test_plant.py's leg
    raw = _raw(ARM)
    raw["joints_passive"] = {"end_stops": False}
    arm = _robot(raw)
    p, tau, xs, Ts = _held_run(arm, "reference", 2000, offset=(0.0, 0.0), rates=(0.2, -0.3),
                               damping=0.0, coulomb=0.0, viscous=0.0)
    assert Ts[:, BI].min() > 0.0
    e = np.array([p.energy(x, tau) for x in xs[::10]])
    kin = np.array([p.energy_terms(x, tau)["chain_kinetic"]
                    + p.energy_terms(x, tau)["winch_kinetic"] for x in xs[::10]])
    assert kin.max() > 1e-3
    assert np.abs(e - e[0]).max() < 1e-4 * kin.max()


def test_lengths_and_jacobian_agree_with_mujoco_spatial_tendons():
    pytest.importorskip("mujoco")
    import sys

    sys.path.insert(0, str(MODELS.parents[1] / "benchmarks"))
    from bench_routed_vs_mujoco import compare

    for path in (ARM, LEG):
        res = compare(CableRobot.from_files(None, path), postures=10)
        assert res["lengths_rel"] < 1e-12 and res["J_c_rel"] < 1e-12, res


# --------------------------------------------------------------------------------------
# The playback and the result file
# --------------------------------------------------------------------------------------
def _routed_result(robot: CableRobot, K: int = 101):
    from mbcdr_pin.sim.result import Result, RunMeta

    t = np.linspace(0.0, 1.0, K)
    theta = robot.home + 0.3 * np.sin(2 * np.pi * t)[:, None] * np.array([1.0, -0.8])
    T = 50.0 + 40.0 * np.sin(3.0 * t)[:, None] * np.arange(1, robot.n_cables + 1)
    arrays = {"t": t, "theta": theta, "T": T,
              "attach": np.stack([robot.attachment_points(th) for th in theta]),
              "guides": np.stack([robot.guide_points(th) for th in theta])}
    meta = RunMeta.from_dict({"joint_names": list(robot.joint_names),
                              "cable_names": list(robot.cable_names),
                              "t_min": robot.t_min.tolist(), "t_max": robot.t_max.tolist(),
                              "anchors": robot.anchors.tolist(),
                              "guide_cables": list(robot.guide_cables)})
    return Result(arrays=arrays, meta=meta)


def test_playback_draws_polylines_through_the_guides_coloured_by_tension(arm):
    from mbcdr_pin.viz.scene import PlaybackScene, frame_indices, meshcat, tension_colors
    from mbcdr_pin.viz.static_html import SceneRecorder

    res = _routed_result(arm)
    scene = PlaybackScene(meshcat.Visualizer(window=SceneRecorder()), arm, res, fps=50)
    clips = {a["path"]: a["clip"] for a in scene.animation().lower()}
    idx = frame_indices(res.arrays["t"], 50)
    R = scene.display.rotation
    name = arm.cable_names[BI]
    pts = [np.stack([arm.cable_points(th)[BI][k] for th in res.arrays["theta"][idx]])
           for k in range(4)]
    for k, path in enumerate([f"/meshcat/cables/{name}", f"/meshcat/cables/{name}~1",
                              f"/meshcat/cables/{name}~2"]):
        tracks = {tr["name"]: np.array([key["value"] for key in tr["keys"]])
                  for tr in clips[path]["tracks"]}
        a, b = pts[k] @ R.T, pts[k + 1] @ R.T
        np.testing.assert_allclose(tracks[".position"], 0.5 * (a + b), atol=1e-5)
        np.testing.assert_allclose(tracks[".scale"][:, 1], np.linalg.norm(a - b, axis=1),
                                   atol=1e-5)
        colour = clips[f"{path}/<object>"]["tracks"][0]
        values = np.array([key["value"] for key in colour["keys"]])
        np.testing.assert_allclose(values, tension_colors(res.arrays["T"][idx, BI],
                                                          arm.t_min[BI], arm.t_max[BI]),
                                   atol=1e-6)
    assert f"/meshcat/cables/{name}~3" not in clips
    assert not any("~" in p for p in clips if arm.cable_names[0] in p)
    scene.build()                                       # the live scene builds too
    scene.show(3)


@pytest.mark.slow
@pytest.mark.parametrize("path", [ARM, LEG])
def test_routed_models_run_track_and_record_every_point(path, tmp_path, capsys):
    from mbcdr_pin.cli import main
    from mbcdr_pin.sim.result import Result

    out = tmp_path / "out"
    code = main(["run", "--cables", str(path), "--duration", "2.5", "--no-playback",
                 "--quiet", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    res = Result.load(out / "result.h5")
    robot = CableRobot.from_files(None, path)
    th = np.asarray(res.arrays["theta"])
    G, B = np.asarray(res.arrays["guides"]), np.asarray(res.arrays["attach"])
    assert tuple(res.meta.guide_cables) == robot.guide_cables
    for k in range(0, th.shape[0], 97):
        np.testing.assert_allclose(G[k], robot.guide_points(th[k]), atol=1e-12)
        np.testing.assert_allclose(B[k], robot.attachment_points(th[k]), atol=1e-12)
    T = np.asarray(res.arrays["T"])
    assert T.min() > 1.0                                 # no slack
    err = th - np.asarray(res.arrays["theta_d"])
    assert float(np.sqrt(np.mean(err[th.shape[0] // 2:] ** 2))) < 1e-4
    if path == LEG:     # issue 22's target for the routed leg: the whole run, every joint
        assert float(np.sqrt(np.mean(err ** 2))) <= 1e-5


def test_design_of_a_routed_file_keeps_its_guides_by_default(tmp_path, capsys):
    """``mbcdr design`` on the routed leg in its default frame (guides fixed): the file
    written has the base file's routes, loads, and ``mbcdr check`` agrees with the
    design's verdict (tests/test_design_routed.py checks the figures)."""
    from mbcdr_pin.cli import main

    out = tmp_path / "x.yaml"
    code = main(["design", "--cables", str(LEG), "-o", str(out), "--samples", "4",
                 "--popsize", "4", "--generations", "1", "--quiet"])
    assert code in (0, 1), capsys.readouterr().err
    base, written = yaml.safe_load(LEG.read_text()), yaml.safe_load(out.read_text())
    assert [c.get("route") for c in written["cables"]] == \
        [c.get("route") for c in base["cables"]]
    assert CableRobot.from_files(None, out).routed
    if code == 0:  # feasible in the frame: the check passes too
        capsys.readouterr()
        assert main(["check", "--cables", str(out)]) == 0


@pytest.mark.slow
def test_live_viewer_plays_a_routed_result(arm):
    import mbcdr_pin.viz.live as live_mod
    from mbcdr_pin.viz.live import LiveViewer
    from mbcdr_pin.viz.scene import PlaybackScene

    res = _routed_result(arm, K=31)
    with LiveViewer() as live:
        scene = PlaybackScene(live.vis, arm, res, fps=50)
        scene.build()
        live_mod.play_live(scene, loop=False)
        cables = live.bridge.tree["meshcat"]["cables"]
        name = arm.cable_names[BI]
        for node_name in (name, f"{name}~1", f"{name}~2"):
            node = cables[node_name]
            assert node.object is not None and node.transform is not None


@pytest.mark.parametrize("route", [
    # a first guide on the fixed base (folded into the winch exit by the compiled pass)
    [{"link": "base", "point": [-0.3, -0.04, 0.05]},
     {"link": "upper", "point": [-0.08, -0.04, 0.1]}],
    # a fixed guide between two moving ones
    [{"link": "upper", "point": [-0.08, -0.04, 0.1]},
     {"link": "base", "point": [-0.3, -0.04, 0.05]},
     {"link": "upper", "along": 0.97, "offset": [-0.08, -0.04, 0.0]}],
], ids=["fixed-first", "fixed-between"])
def test_guides_on_a_fixed_link(route, rng):
    from mbcdr_pin.sim import plant_kernel

    raw = _raw(ARM)
    raw["cables"][BI]["route"] = route
    robot = _robot(raw)
    h = 1e-6
    for th in random_configs(robot, rng, 4):
        fd = np.column_stack([-(robot.cable_lengths(th + h * e) - robot.cable_lengths(th - h * e))
                              / (2 * h) for e in np.eye(robot.n_dof)])
        np.testing.assert_allclose(robot.cable_jacobian(th), fd, atol=1e-8)
        P = robot.cable_points(th)[BI]
        assert abs(robot.cable_lengths(th)[BI]
                   - np.linalg.norm(np.diff(P, axis=0), axis=1).sum()) < 1e-14
    if plant_kernel.compiled() is None:
        pytest.skip(plant_kernel.numba_status())
    ref, fast = Plant(robot, kernel="reference"), Plant(robot, kernel="numba")
    for th in random_configs(robot, rng, 10):
        q = (robot.cable_lengths(th) - rng.uniform(-1e-3, 4e-3, robot.n_cables) - ref.rho0) \
            / ref.r
        x = ref.pack(th, rng.uniform(-2, 2, 2), q, rng.uniform(-5, 5, robot.n_cables))
        tau = rng.uniform(-5, 5, robot.n_cables)
        a, b = ref.derivative(x, tau=tau), fast.derivative(x, tau=tau)
        np.testing.assert_allclose(b, a, rtol=1e-11, atol=1e-11 * np.abs(a).max())
        np.testing.assert_allclose(fast.T, ref.T, rtol=1e-11, atol=1e-9)
