"""The reference trajectory (sections 2.2 and 4): normative gait, IK, splines, eqs. (6)-(9)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import FIXTURES, ROOT

from mbcdr_pin import CableRobot, ConfigError, TrajectoryError
from mbcdr_pin.plan.gait import GaitSpec, gait_task_path, gait_trajectory, normative_gait_angles
from mbcdr_pin.plan.ik import solve_ik
from mbcdr_pin.plan.joint_trajectory import JointTrajectory
from mbcdr_pin.plan.reference import build_reference
from mbcdr_pin.plan.task_path import TaskPath, motion_plane, task_path_from_angles
from mbcdr_pin.plan.trajectory_io import (
    load_joint_csv,
    load_task_csv,
    load_trajectory,
    save_joint_csv,
)

DEG = np.pi / 180.0


@pytest.fixture(scope="module")
def gait(leg) -> JointTrajectory:
    return gait_trajectory(leg)


@pytest.fixture(scope="module")
def ref(leg, gait):
    """The default reference at 1 kHz over 0.5 s and at t +- h (for finite differences)."""
    h = 1e-4
    t = np.linspace(0.0, 2.5, 41)[:-1] + 0.0123
    return h, t, [build_reference(leg, gait, t + d) for d in (-h, 0.0, h)]


def _pitch_of_leg(theta: np.ndarray) -> np.ndarray:
    """The foot's absolute pitch (toes up) of the shipped leg: hip - knee + ankle."""
    return theta[:, 0] - theta[:, 1] + theta[:, 2]


def _write_foot_csv(path, t, xz, pitch, cols=("x", "z")):
    rows = [f"t,{cols[0]},{cols[1]},pitch"]
    rows += [",".join(repr(float(v)) for v in r) for r in zip(t, *xz.T, pitch, strict=True)]
    path.write_text("\n".join(rows) + "\n")
    return path


# --------------------------------------------------------------------------------------
# Normative gait
# --------------------------------------------------------------------------------------
def _deg(phase) -> np.ndarray:
    return normative_gait_angles(np.asarray(phase, float)) / DEG


def test_normative_curves_hit_textbook_keypoints():
    # Perry & Burnfield (2010), Winter (2009): the values quoted in the issue
    s = np.linspace(0.0, 1.0, 2001)[:-1]
    hip, knee, ankle = _deg(s).T
    tol = 2.0
    assert abs(_deg(0.0)[0, 0] - 30.0) < tol  # hip +30 at heel strike
    assert abs(_deg(0.5)[0, 0] + 10.0) < tol  # hip -10 near 50 %
    assert abs(hip.min() + 10.0) < tol and 0.44 < s[hip.argmin()] < 0.55
    early = (s > 0.08) & (s < 0.22)
    assert 15.0 - tol < knee[early].max() < 20.0 + tol and 0.12 < s[early][knee[early].argmax()]
    swing = (s > 0.6) & (s < 0.8)
    assert 60.0 - tol < knee[swing].max() < 65.0 + tol
    assert 0.67 < s[swing][knee[swing].argmax()] < 0.75
    assert -tol < _deg(0.0)[0, 1] < 5.0 + tol and -tol < _deg(0.4)[0, 1] < 5.0 + tol
    assert abs(_deg(0.45)[0, 2] - 10.0) < tol  # ankle dorsiflexion near 45 %
    late = (s > 0.55) & (s < 0.7)
    assert -20.0 - tol < ankle[late].min() < -15.0 + tol
    assert 0.58 < s[late][ankle[late].argmin()] < 0.67
    assert abs(_deg(0.0)[0, 2]) < tol
    # physiological: the knee never hyperextends, every angle within the shipped limits
    assert knee.min() > 2.0
    assert -30 < hip.min() and hip.max() < 40 and -25 < ankle.min() and ankle.max() < 15


def test_normative_curves_are_periodic_and_their_derivatives_are_exact():
    for d in range(3):
        np.testing.assert_allclose(normative_gait_angles(1.0, d), normative_gait_angles(0.0, d),
                                   atol=1e-9)
    s, h = np.linspace(0.0, 1.0, 37), 1e-5
    f = normative_gait_angles
    np.testing.assert_allclose((f(s + h) - f(s - h)) / (2 * h), f(s, 1), atol=1e-6)
    np.testing.assert_allclose((f(s + h, 1) - f(s - h, 1)) / (2 * h), f(s, 2), atol=1e-4)
    # across the wrap, from both sides
    for d in range(3):
        np.testing.assert_allclose(f(1.0 - 1e-9, d), f(1e-9, d), atol=1e-4)


def test_gait_spec_validates_and_scales():
    with pytest.raises(ConfigError, match="period"):
        GaitSpec(period=0.0)
    with pytest.raises(ConfigError, match="samples"):
        GaitSpec(samples=3)
    with pytest.raises(ConfigError, match="amplitude"):
        GaitSpec(amplitude=-1.0)
    spec = GaitSpec(amplitude=0.6, samples=10)
    np.testing.assert_allclose(spec.angles(), 0.6 * normative_gait_angles(np.arange(10) / 10))


# --------------------------------------------------------------------------------------
# Foot path and inverse kinematics
# --------------------------------------------------------------------------------------
def test_sagittal_plane_of_the_leg(leg):
    plane = motion_plane(leg, "ankle")
    np.testing.assert_allclose(plane.axis, [0.0, -1.0, 0.0])
    assert plane.normal_index == 1
    np.testing.assert_allclose(plane.basis.T @ plane.basis, np.eye(2), atol=1e-15)
    thigh = np.linalg.norm(leg.frame_position("knee", leg.home) - plane.origin)
    shank = np.linalg.norm(leg.frame_position("ankle", leg.home)
                           - leg.frame_position("knee", leg.home))
    assert plane.reach == pytest.approx(thigh + shank, abs=1e-12)


def test_foot_pitch_is_the_absolute_foot_angle(leg, rng):
    theta = leg.lower + 0.02 + (leg.upper - leg.lower - 0.04) * rng.random((8, 3))
    theta[:, 1] = np.clip(theta[:, 1], 0.0, 1.5)  # keep the absolute pitch within (-pi, pi)
    theta[:, 0] = np.clip(theta[:, 0], -0.5, 1.5)
    path = task_path_from_angles(leg, np.arange(8.0), theta)
    np.testing.assert_allclose(path.pitch, _pitch_of_leg(theta), atol=1e-12)
    # toes up is positive: dorsiflexing the ankle lifts the toe
    toe0 = leg.frame_position("toe", np.zeros(3))[2]
    assert leg.frame_position("toe", np.array([0.0, 0.0, 0.2]))[2] > toe0 + 0.02


def test_ik_reproduces_the_default_foot_path_inside_the_limits(leg):
    path = gait_task_path(leg)
    theta = solve_ik(leg, path)  # seeded from the middle of the joint ranges
    assert np.all(theta >= leg.lower) and np.all(theta <= leg.upper)
    back = task_path_from_angles(leg, path.t, theta)
    np.testing.assert_allclose(back.position, path.position, atol=1e-9)
    np.testing.assert_allclose(back.pitch, path.pitch, atol=1e-9)
    # the normative angles are the (unique flexed-knee) solution
    np.testing.assert_allclose(theta, GaitSpec().angles(), atol=1e-7)
    # the path is a rehabilitation gait: a closed loop ~0.7 m long, lifted in swing
    stride = np.ptp(path.position[:, 0])
    lift = np.ptp(path.position[:, 2])
    assert 0.5 < stride < 0.9 and 0.1 < lift < 0.25


def test_default_trajectory_round_trip_to_normative_angles(leg, gait):
    assert gait.periodic and gait.period == pytest.approx(2.5)
    assert gait.joint_names == leg.joint_names
    s = np.linspace(0.0, 1.0, 1001)[:-1]  # knots and points between them
    theta, _, _ = gait.evaluate(2.5 * s)
    np.testing.assert_allclose(theta, normative_gait_angles(s), atol=1e-6)
    np.testing.assert_allclose(gait.theta[:-1], GaitSpec().angles(), atol=1e-8)


def test_period_scales_the_rates(leg, gait):
    fast = gait_trajectory(leg, GaitSpec(period=2.0))
    s = np.linspace(0.0, 1.0, 23)
    a, b = gait.evaluate(2.5 * s), fast.evaluate(2.0 * s)
    np.testing.assert_allclose(b[0], a[0], atol=1e-12)
    np.testing.assert_allclose(b[1], a[1] * 2.5 / 2.0, atol=1e-10)
    np.testing.assert_allclose(b[2], a[2] * (2.5 / 2.0) ** 2, atol=1e-8)
    # and the spline rates are the normative curve's own (d/dt = d/ds / period)
    np.testing.assert_allclose(a[1], normative_gait_angles(s, 1) / 2.5, atol=2e-4)


def test_ik_names_the_time_of_an_unreachable_sample(leg):
    path = gait_task_path(leg, GaitSpec(samples=10))
    pos = path.position.copy()
    pos[4] = [2.0, pos[4, 1], 0.98]  # 2 m in front of the hip
    bad = TaskPath(t=path.t, position=pos, pitch=path.pitch, period=path.period, frame="ankle")
    with pytest.raises(TrajectoryError, match="out of reach") as info:
        solve_ik(leg, bad)
    assert info.value.time == pytest.approx(path.t[4])
    assert "t = 1.0000 s" in str(info.value)


def test_ik_names_the_joint_limit_a_sample_needs(leg):
    path = gait_task_path(leg, GaitSpec(samples=10))
    pitch = path.pitch.copy()
    pitch[3] += 40 * DEG  # reachable position, but the ankle would need > 25 deg
    bad = TaskPath(t=path.t, position=path.position, pitch=pitch, period=2.5, frame="ankle")
    with pytest.raises(TrajectoryError, match="outside its limits") as info:
        solve_ik(leg, bad, theta0=GaitSpec().angles()[0])
    assert "ankle" in str(info.value) and info.value.time == pytest.approx(path.t[3])


def test_human_urdf_turning_about_z(tmp_path):
    human = CableRobot.from_files(None, ROOT / "urdf" / "human_left_leg.yaml")
    plane = motion_plane(human, "left_ankle_Z")
    np.testing.assert_allclose(np.abs(plane.axis), [0.0, 0.0, 1.0], atol=1e-12)
    assert plane.normal_index == 2
    spec = GaitSpec(samples=60)
    traj = gait_trajectory(human, spec, frame="left_ankle_Z")
    np.testing.assert_allclose(traj.theta[:-1], spec.angles(), atol=1e-7)
    path = gait_task_path(human, spec, frame="left_ankle_Z")
    assert np.ptp(path.position[:, 2]) < 1e-12  # the foot stays in its plane (z const)
    assert np.ptp(path.position[:, 0]) > 0.4  # and strides along x
    np.testing.assert_allclose(path.pitch, _pitch_of_leg(spec.angles()), atol=1e-12)
    # a y-up model's foot CSV names x and y
    t = np.append(path.t, spec.period)
    xy = np.vstack([path.position[:, :2], path.position[:1, :2]])
    f = _write_foot_csv(tmp_path / "human.csv", t, xy, np.append(path.pitch, path.pitch[0]),
                        cols=("x", "y"))
    back = load_task_csv(f, human, frame="left_ankle_Z")
    np.testing.assert_allclose(back.theta, traj.theta, atol=1e-7)


# --------------------------------------------------------------------------------------
# Splines
# --------------------------------------------------------------------------------------
def test_spline_rates_against_finite_differences(gait, rng):
    t = rng.uniform(-3.0, 6.0, 50)
    h = 1e-5
    th_p, d_p, _ = gait.evaluate(t + h)
    th_m, d_m, _ = gait.evaluate(t - h)
    _, dth, ddth = gait.evaluate(t)
    np.testing.assert_allclose((th_p - th_m) / (2 * h), dth, atol=1e-7)
    np.testing.assert_allclose((d_p - d_m) / (2 * h), ddth, atol=1e-5)
    # periodic: wraps, and theta, dtheta, ddtheta are continuous across the wrap
    for a, b in zip(gait.evaluate(t), gait.evaluate(t + 2 * 2.5), strict=True):
        np.testing.assert_allclose(a, b, atol=1e-12)
    for a, b in zip(gait.evaluate(2.5 - 1e-9), gait.evaluate(0.0), strict=True):
        np.testing.assert_allclose(a, b, atol=1e-5)


def test_non_periodic_spline_is_clamped_and_holds_its_ends(rng):
    t = np.array([1.0, 1.4, 2.0, 2.5, 3.0])
    theta = rng.uniform(-0.5, 0.5, (5, 3))
    traj = JointTrajectory(t, theta, periodic=False)
    assert traj.period is None and traj.t0 == 1.0 and traj.duration == 2.0
    th, dth, ddth = traj.evaluate(t)
    np.testing.assert_allclose(th, theta, atol=1e-14)
    np.testing.assert_allclose(dth[[0, -1]], 0.0, atol=1e-12)  # clamped
    th, dth, ddth = traj.evaluate(np.array([0.0, 0.99, 3.01, 9.0]))
    np.testing.assert_allclose(th, theta[[0, 0, -1, -1]], atol=1e-14)
    assert not np.any(dth) and not np.any(ddth)
    th1, dth1, _ = traj.evaluate(2.2)  # a scalar time gives (n,) arrays
    assert th1.shape == (3,)
    h = 1e-6
    np.testing.assert_allclose((traj.evaluate(2.2 + h)[0] - traj.evaluate(2.2 - h)[0]) / (2 * h),
                               dth1, atol=1e-6)
    nak = JointTrajectory(t, theta, periodic=False, bc_type="not-a-knot")
    assert np.max(np.abs(nak.evaluate(1.0)[1])) > 1e-3


def test_periodic_spline_must_close():
    t = np.linspace(0.0, 1.0, 5)
    theta = np.column_stack([np.sin(2 * np.pi * t), np.cos(2 * np.pi * t)])
    theta[-1, 1] += 0.01
    with pytest.raises(TrajectoryError, match="end where it starts"):
        JointTrajectory(t, theta, periodic=True)


# --------------------------------------------------------------------------------------
# Cable and winch space, eqs. (6)-(9), (12), (16)
# --------------------------------------------------------------------------------------
def test_cable_rates_are_exact_derivatives_of_the_lengths(ref):
    h, _, (rm, r0, rp) = ref
    fd1 = (rp.rho - rm.rho) / (2 * h)
    fd2 = (rp.rho - 2 * r0.rho + rm.rho) / h**2
    scale1, scale2 = np.abs(r0.drho).max(), np.abs(r0.ddrho).max()
    assert scale1 > 1e-3 and scale2 > 1e-3  # the cables do move
    np.testing.assert_allclose(r0.drho, fd1, atol=1e-6 * scale1)
    np.testing.assert_allclose(r0.ddrho, fd2, atol=1e-4 * scale2)
    np.testing.assert_allclose(r0.ddrho, (rp.drho - rm.drho) / (2 * h), atol=1e-5 * scale2)


def test_winch_reference_is_differentiated_exactly(ref):
    # eqs. (8), (9): dq_d and ddq_d are the time derivatives of q_d (finite differences of
    # the reference at t +- h), not finite differences of sampled data themselves.
    h, _, (rm, r0, rp) = ref
    scale1, scale2 = np.abs(r0.dq).max(), np.abs(r0.ddq).max()
    assert scale1 > 0.1 and scale2 > 0.1  # the winches do turn
    np.testing.assert_allclose(r0.dq, (rp.q - rm.q) / (2 * h), atol=1e-6 * scale1)
    np.testing.assert_allclose(r0.ddq, (rp.q - 2 * r0.q + rm.q) / h**2, atol=1e-4 * scale2)
    np.testing.assert_allclose(r0.ddq, (rp.dq - rm.dq) / (2 * h), atol=1e-5 * scale2)


def test_winch_reference_pays_out_the_anchor_to_attachment_distance(leg, ref):
    # eqs. (2), (3), (7): at the reference's q_d the winch has paid out rho0 + r q_d, which
    # must be the distance from the anchor A_j (the cable file's point, relative to its
    # frame at home) to the attachment frame's world position B_j(theta_d).
    _, _, (_, r0, _) = ref
    w = leg.winch
    anchors = []
    for cab in leg.config.cables:
        spec = cab.anchor
        origin = np.zeros(3) if spec.relative_to is None else \
            leg.frame_position(spec.relative_to, leg.home)
        anchors.append(origin + np.asarray(spec.point, float))
    for k in (0, 5, 17, 31, 39):
        for j, name in enumerate(leg.cable_names):
            B = leg.frame_position(f"cable:{name}", r0.theta[k])
            assert w.rho0[j] + w.r[j] * r0.q[k, j] == pytest.approx(
                float(np.linalg.norm(anchors[j] - B)), abs=1e-12)


def test_reference_dynamics_structure_matrix_and_foot(leg, gait, ref):
    _, t, (_, r0, _) = ref
    th, dth, ddth = gait.evaluate(t)
    np.testing.assert_allclose(r0.theta, th, atol=0)
    for k in (0, 7, 23, 39):
        np.testing.assert_allclose(r0.U[k], leg.inverse_dynamics(th[k], dth[k], ddth[k]),
                                   atol=1e-9)
        np.testing.assert_allclose(r0.W[k], leg.cable_jacobian(th[k]).T, atol=1e-12)
        np.testing.assert_allclose(r0.rho[k], leg.cable_lengths(th[k]), atol=1e-12)
        np.testing.assert_allclose(r0.ee[k], leg.frame_position("ankle", th[k]), atol=1e-12)
    assert np.abs(r0.U).max() > 1.0  # gravity alone needs N m


# --------------------------------------------------------------------------------------
# Files
# --------------------------------------------------------------------------------------
def test_joint_csv_round_trip(leg, gait, tmp_path, rng):
    t = rng.uniform(-1.0, 4.0, 300)
    path = save_joint_csv(tmp_path / "gait.csv", gait)
    assert path.read_text().splitlines()[0] == "t,hip,knee,ankle"
    back = load_joint_csv(path, leg)
    assert back.periodic and back.period == pytest.approx(gait.period, abs=1e-15)
    for a, b in zip(gait.evaluate(t), back.evaluate(t), strict=True):
        np.testing.assert_allclose(b, a, atol=1e-9)
    # a non-periodic pair of arrays, columns in another order
    tk = np.array([0.0, 0.4, 1.0, 1.7])
    th = np.array([[0.1, 0.2, 0.0], [0.3, 0.6, 0.1], [0.2, 0.4, -0.1], [0.0, 0.1, 0.05]])
    save_joint_csv(tmp_path / "open.csv", (tk, th[:, [2, 0, 1]]), ["ankle", "hip", "knee"])
    open_ = load_trajectory(tmp_path / "open.csv", leg)
    ref_ = JointTrajectory(tk, th, periodic=False)
    assert not open_.periodic
    for a, b in zip(ref_.evaluate(t), open_.evaluate(t), strict=True):
        np.testing.assert_allclose(b, a, atol=1e-12)
    assert load_trajectory(FIXTURES / "traj_joint_ok.csv", leg).duration == 1.5


def test_foot_csv_round_trip(leg, gait, tmp_path):
    path = gait_task_path(leg, GaitSpec(samples=100))
    t = np.append(path.t, 2.5)  # the closing row makes it periodic
    xz = np.vstack([path.position[:, [0, 2]], path.position[:1, [0, 2]]])
    pitch = np.append(path.pitch, path.pitch[0])
    f = _write_foot_csv(tmp_path / "foot.csv", t, xz, pitch)
    traj = load_trajectory(f, leg)
    assert traj.periodic and traj.period == pytest.approx(2.5)
    np.testing.assert_allclose(traj.theta[:-1], GaitSpec(samples=100).angles(), atol=1e-7)
    # the same spline as the 200-sample default, to the interpolation error
    s = np.linspace(0.0, 1.0, 77)
    np.testing.assert_allclose(traj.evaluate(2.5 * s)[0], gait.evaluate(2.5 * s)[0], atol=1e-5)
    # the human model's plane is x, y: the header must say so
    with pytest.raises(TrajectoryError, match="header"):
        load_task_csv(f, CableRobot.from_files(None, ROOT / "urdf" / "human_left_leg.yaml"),
                      frame="left_ankle_Z")


@pytest.mark.parametrize(("name", "row", "words"), [
    ("traj_joint_nan.csv", 3, "not finite"),
    ("traj_joint_backwards.csv", 4, "does not increase"),
    ("traj_joint_limits.csv", 2, "knee"),
])
def test_bad_joint_csv_names_file_and_row(leg, name, row, words):
    with pytest.raises(TrajectoryError) as info:
        load_joint_csv(FIXTURES / name, leg)
    msg = str(info.value)
    assert info.value.row == row and f"row {row}" in msg and name in msg and words in msg
    assert "\n" not in msg
    if name != "traj_joint_nan.csv":
        assert info.value.time is not None and "t = " in msg


def test_bad_header_names_the_file_and_line(leg):
    with pytest.raises(TrajectoryError) as info:
        load_trajectory(FIXTURES / "traj_joint_header.csv", leg)
    msg = str(info.value)
    assert "traj_joint_header.csv" in msg and "line 1 (header)" in msg
    assert "knees" in msg and "missing knee" in msg


def test_bad_values_name_row(leg, tmp_path):
    f = tmp_path / "traj_text.csv"
    f.write_text("t,hip,knee,ankle\n0,0.1,0.2,0\n0.5,0.1,abc,0\n")
    with pytest.raises(TrajectoryError, match=r"row 2.*'abc' is not a number") as info:
        load_joint_csv(f, leg)
    assert info.value.time == 0.5
    f.write_text("t,hip,knee,ankle\n0,0.1,0.2,0\n0.5,0.1,0.2\n")
    with pytest.raises(TrajectoryError, match="row 2"):
        load_joint_csv(f, leg)


def test_spline_overshooting_a_limit_between_knots_is_caught(leg, tmp_path):
    up = leg.upper[2]
    f = save_joint_csv(tmp_path / "edge.csv", (np.arange(4.0), np.array(
        [[0.1, 0.2, 0.0], [0.1, 0.2, up], [0.1, 0.2, up], [0.1, 0.2, 0.0]])),
        leg.joint_names)
    with pytest.raises(TrajectoryError, match="overshoots the limits of ankle") as info:
        load_joint_csv(f, leg)
    assert 1.0 < info.value.time < 2.0 and "rows 2 and 3" in str(info.value)


def test_unreachable_foot_csv_names_row_and_time(leg):
    with pytest.raises(TrajectoryError, match="out of reach") as info:
        load_trajectory(FIXTURES / "traj_foot_unreachable.csv", leg)
    msg = str(info.value)
    assert info.value.row == 3 and info.value.time == pytest.approx(0.2)
    assert "traj_foot_unreachable.csv" in msg and "row 3" in msg and "t = 0.2000 s" in msg
