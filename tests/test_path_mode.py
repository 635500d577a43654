"""The path mode (a tunnel around the end effector's path) and the patient's spasticity
(docs/patient.md).

The expectations are computed outside the code under test: the distance to an arc of a
circle from the chain's planar geometry written out here, the force from the stated law
with those numbers, the joint torque through the arm's Jacobian differentiated by hand,
the share outside the tunnel from the logged end effector against a dense path by brute
force, the reflex from numbers picked by hand.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import ROOT

from mbcdr_pin.config import load_yaml, parse_config
from mbcdr_pin.config.patient_section import PatientConfig, SpasticityConfig
from mbcdr_pin.control.gains import model_gains
from mbcdr_pin.control.path import PathController, PathGains, Tunnel
from mbcdr_pin.exceptions import ConfigError
from mbcdr_pin.model.robot import CableRobot
from mbcdr_pin.plan.joint_trajectory import JointTrajectory
from mbcdr_pin.plan.reference import sampled_reference
from mbcdr_pin.plan.task import task_trajectory
from mbcdr_pin.report.metrics import failed_checks, summarize
from mbcdr_pin.sim.active_patient import ActivePatient
from mbcdr_pin.sim.options import merge_options
from mbcdr_pin.sim.scenarios import run_scenario

MODELS = ROOT / "tests" / "models"
LEG = ROOT / "cables.yaml"
ARM = MODELS / "arm2_6c.yaml"
#: arm2_6c's forearm tip: the attachment frame of its cable fore_top, 0.4 m along the
#: forearm (arm2_6c.urdf: upper arm 0.5 m, forearm 0.4 m, both about +y).
ARM_TIP = "cable:fore_top"
L1, L2 = 0.5, 0.4


def robot_with(path, **top) -> CableRobot:
    raw = dict(load_yaml(path))
    raw.update(top)
    return CableRobot.from_config(parse_config(raw, path))


def arm_tip(s: float, e: float) -> np.ndarray:
    """The forearm tip at shoulder s, elbow e: both turn about +y, theta > 0 toward +x."""
    return np.array([L1 * np.sin(s) + L2 * np.sin(s + e), 0.0,
                     L1 * np.cos(s) + L2 * np.cos(s + e)])


def arm_jacobian(s: float, e: float) -> np.ndarray:
    """d tip / d (s, e), differentiated by hand (3, 2)."""
    return np.array([[L1 * np.cos(s) + L2 * np.cos(s + e), L2 * np.cos(s + e)],
                     [0.0, 0.0],
                     [-L1 * np.sin(s) - L2 * np.sin(s + e), -L2 * np.sin(s + e)]])


# --------------------------------------------------------------------------------------
# The tunnel's geometry
# --------------------------------------------------------------------------------------
def test_distance_to_a_straight_path_and_to_a_closed_square():
    line = Tunnel(np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]]), False)
    assert line.distance(np.array([0.7, 0.03, -0.04])) == pytest.approx(0.05)
    np.testing.assert_allclose(line.normal, [0.0, 0.6, -0.8])
    np.testing.assert_allclose(line.tangent, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(line.nearest_point, [0.7, 0.0, 0.0])
    # beyond the open end: the distance to the end point
    assert line.distance(np.array([2.3, 0.4, 0.0])) == pytest.approx(0.5)
    square = Tunnel(np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float), True)
    # near the closing side (0, 1) -> (0, 0), which an open path would not have
    assert square.distance(np.array([-0.1, 0.5, 0.0])) == pytest.approx(0.1)
    np.testing.assert_allclose(square.tangent, [0.0, -1.0, 0.0])
    assert square.distance(np.array([0.5, 0.5, 0.2])) == pytest.approx(np.hypot(0.5, 0.2))


# --------------------------------------------------------------------------------------
# The force law on a hand-made path: an arc of a circle on arm2_6c
# --------------------------------------------------------------------------------------
def arc_controller(**gains) -> tuple[PathController, CableRobot]:
    """The arm's reference sweeps the shoulder from -0.3 to 0.3 rad with the elbow
    straight: its tip moves on an arc of radius L1 + L2 about the shoulder (the origin),
    in the xz-plane, in the direction of growing polar angle atan2(x, z)."""
    robot = robot_with(ARM, end_effector={"frame": ARM_TIP})
    t = np.linspace(0.0, 1.0, 201)
    s = -0.3 + 0.6 * (t - np.sin(2 * np.pi * t) / (2 * np.pi))      # monotonic
    traj = JointTrajectory(t, np.stack([s, np.zeros_like(s)], axis=1), periodic=False)
    ref = sampled_reference(robot, traj, 1001, 1e-3)
    ctrl = PathController(robot, ref, PathGains(**gains), model_gains(robot)[1])
    return ctrl, robot


def test_inside_the_tunnel_the_path_mode_asks_for_nothing():
    ctrl, _ = arc_controller(width=0.02, stiffness=5000.0, damping=100.0)
    assert not ctrl.tunnel.closed
    # shoulder 0, elbow 0.2: the tip at radius sqrt(0.41 + 0.4 cos 0.2) = 0.89556 m,
    # 4.4 mm inside the arc of radius 0.9 m
    theta = np.array([0.0, 0.2])
    r = np.sqrt(L1**2 + L2**2 + 2 * L1 * L2 * np.cos(0.2))
    assert 0.9 - r == pytest.approx(0.00444, abs=1e-5)
    U = ctrl.asked_torque(0, theta, np.array([0.3, -0.5]))
    np.testing.assert_array_equal(U, 0.0)
    assert ctrl.path_distance == pytest.approx(0.9 - r, abs=1e-6)


@pytest.mark.parametrize("dtheta", [(0.0, 0.0), (0.2, 0.5)])
def test_outside_the_tunnel_the_torque_is_jt_of_the_wall_force(dtheta):
    k, b, w = 5000.0, 100.0, 0.02
    ctrl, robot = arc_controller(width=w, stiffness=k, damping=b)
    s, e = -0.25, 0.8
    p = arm_tip(s, e)
    # the tip at radius |p| inside the arc of radius 0.9, at polar angle 0.103 rad
    # (within the arc's -0.3 ... 0.3): the nearest point is 0.9 p / |p|
    assert abs(np.arctan2(p[0], p[2])) < 0.3
    d = 0.9 - np.linalg.norm(p)
    assert d == pytest.approx(0.070131, abs=1e-5)
    n_out = -p / np.linalg.norm(p)                    # from the path toward the tip
    J = arm_jacobian(s, e)
    v = J @ np.array(dtheta)
    push = k * (d - w) + b * (v @ n_out)
    assert push > 0.0
    F = -push * n_out                                 # back toward the path
    U = ctrl.asked_torque(0, np.array([s, e]), np.array(dtheta))
    # the sampled path is a polyline: its normal is the radius at the nearest chord's
    # middle, off the tip's radius by at most half a chord's angle (below 2e-3 rad here)
    tol = 3e-3
    assert np.linalg.norm(ctrl.force) == pytest.approx(push, rel=1e-3)
    assert np.arccos(np.clip(ctrl.force @ F / (np.linalg.norm(F) * np.linalg.norm(
        ctrl.force)), -1.0, 1.0)) <= tol
    np.testing.assert_allclose(U, J.T @ F, atol=tol * np.linalg.norm(F) * np.linalg.norm(J))
    # the force is normal to the path: along the radius, no tangential part
    phi = np.arctan2(p[0], p[2])
    tangent = np.array([np.cos(phi), 0.0, -np.sin(phi)])
    assert abs(ctrl.force @ tangent) <= tol * np.linalg.norm(ctrl.force)
    # Pinocchio's own frame Jacobian agrees with the hand-made one
    Jp = pin.computeFrameJacobian(robot.model, robot.model.createData(), np.array([s, e]),
                                  robot.model.getFrameId(ARM_TIP),
                                  pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
    np.testing.assert_allclose(Jp, J, atol=1e-12)


def test_support_along_the_path_and_the_shared_supports():
    """Inside the tunnel a support of 12 N along the path is J^T (12 t), t the arc's
    tangent in the reference's direction of motion; gravity support adds g(theta)."""
    ctrl, robot = arc_controller(support=12.0, gravity_support=0.5)
    theta = np.array([0.0, 0.2])
    p = arm_tip(*theta)
    phi = np.arctan2(p[0], p[2])
    t_hat = np.array([np.cos(phi), 0.0, -np.sin(phi)])  # growing polar angle
    U = ctrl.asked_torque(0, theta, np.zeros(2))
    expect = arm_jacobian(*theta).T @ (12.0 * t_hat) + 0.5 * robot.gravity_torque(theta)
    # the chord's tangent is off the arc's by at most half a chord's angle (3e-3 rad)
    np.testing.assert_allclose(U, expect, atol=3e-3 * 12.0 * np.linalg.norm(
        arm_jacobian(*theta)))


def test_the_path_mode_needs_an_end_effector_and_valid_settings(tmp_path):
    robot = CableRobot.from_files(None, ARM)        # no end_effector
    t = np.linspace(0.0, 1.0, 11)
    traj = JointTrajectory(t, np.zeros((11, 2)) + robot.home, periodic=False)
    ref = sampled_reference(robot, traj, 101, 1e-3)
    with pytest.raises(ConfigError, match="end_effector"):
        PathController(robot, ref, PathGains(), model_gains(robot)[1])
    with pytest.raises(ConfigError) as err:
        PathGains(feedforward=2.0).check()
    assert err.value.key == "controller.feedforward"


# --------------------------------------------------------------------------------------
# Closed loop: the leg with an active patient, and arm2_6c
# --------------------------------------------------------------------------------------
def dense_path(robot: CableRobot, frame: str) -> np.ndarray:
    """The task's end-effector path at 4000 samples over a period, by Pinocchio."""
    task = task_trajectory(robot)
    t = np.linspace(0.0, task.span, 4000, endpoint=False)
    th = task.trajectory.evaluate(t)[0]
    model, data = robot.model, robot.model.createData()
    fid = model.getFrameId(frame)
    out = np.empty((len(t), 3))
    for k, q in enumerate(th):
        pin.framesForwardKinematics(model, data, q)
        out[k] = data.oMf[fid].translation
    return out


def run_path(robot: CableRobot, gains: dict | None = None, duration: float = 2.0):
    cli: dict = {"duration": duration, "controller": "path"}
    if gains:
        cli["gains"] = gains
    (sr,) = run_scenario(robot, merge_options(robot, "patient-active", cli))
    return sr


@pytest.mark.slow
@pytest.mark.parametrize("which", ["leg", "arm"])
def test_path_mode_keeps_the_end_effector_in_the_tunnel(which):
    if which == "leg":
        robot, frame = CableRobot.from_files(None, LEG), "ankle"
    else:
        robot, frame = robot_with(ARM, end_effector={"frame": ARM_TIP}), ARM_TIP
    sr = run_path(robot)
    a = sr.result.arrays
    s = summarize(sr.result)
    assert not failed_checks(s, sr.checks)
    assert np.all(a["safety_state"] == 0)          # the supervisor trips nothing
    assert s["slack_events"] == 0
    # the logged distance against the logged end effector and a dense path, by brute force
    path = dense_path(robot, frame)
    ee = a["ee"][::25]
    brute = np.min(np.linalg.norm(ee[:, None, :] - path[None, :, :], axis=2), axis=1)
    np.testing.assert_allclose(a["path_distance"][::25, 0], brute, atol=1e-3)
    width = 0.02                                   # the default tunnel_width
    share = float(np.mean(a["path_distance"][:, 0] > width))
    assert s["outside_tunnel_share"] == pytest.approx(share)
    assert s["outside_tunnel_share"] <= 0.1        # within the tunnel for most of the cycle
    # inside the tunnel the robot only holds the cables taut: little interaction torque
    assert np.max(s["interaction_torque_rms_nm"]) <= 1.5


@pytest.mark.slow
def test_the_wall_pushes_a_stiff_knee_patient_back_toward_the_path():
    """A stiff-knee patient's ankle leaves the normal path in swing; with the path mode
    the largest excursion beyond the tunnel is smaller than the same patient's alone."""
    robot = robot_with(LEG, patient={"intent": "stiff-knee"})
    path = dense_path(robot, "ankle")
    (alone,) = run_scenario(robot, merge_options(robot, "patient-alone", {"duration": 2.5}))
    guided = run_path(robot, duration=2.5)                 # the default tunnel

    def excursion(arrays):
        ee = arrays["ee"][::10]
        d = np.min(np.linalg.norm(ee[:, None, :] - path[None, :, :], axis=2), axis=1)
        return np.maximum(d - 0.02, 0.0)

    e_alone, e_guided = excursion(alone.result.arrays), excursion(guided.result.arrays)
    assert e_alone.max() > 0.01                      # the patient alone leaves the tunnel
    assert e_guided.max() < 0.5 * e_alone.max()
    assert np.all(guided.result.arrays["safety_state"] == 0)


# --------------------------------------------------------------------------------------
# Spasticity
# --------------------------------------------------------------------------------------
def test_spasticity_section_and_its_errors():
    robot = robot_with(LEG, patient={"spasticity": {"joints": ["knee"], "gain": 0.8}})
    sp = robot.config.patient.spasticity
    assert sp == SpasticityConfig(joints=("knee",), gain=0.8)
    arm = robot_with(ARM, patient={"spasticity": {"joints": ["elbow"],
                                                  "direction": "negative"}})
    assert arm.config.patient.spasticity.direction == "negative"
    for bad, key in (({"joints": ["knee"], "gian": 1.0}, "patient.spasticity.gian"),
                     ({"joints": ["toe"]}, "patient.spasticity.joints[0]"),
                     ({"gain": 1.0}, "patient.spasticity.joints"),
                     ({"joints": ["knee"], "threshold": -1.0}, "patient.spasticity.threshold"),
                     ({"joints": ["knee"], "direction": "up"}, "patient.spasticity.direction")):
        with pytest.raises(ConfigError) as err:
            robot_with(LEG, patient={"spasticity": bad})
        assert err.value.key == key


def test_bad_keys_of_the_new_sections_exit_2_naming_the_key(tmp_path, capsys):
    from mbcdr_pin.cli import main

    raw = dict(load_yaml(LEG))
    raw["patient"] = {"spasticity": {"joints": ["knee"], "treshold": 1.0}}
    raw["robot"] = str((LEG.parent / raw["robot"]).resolve())
    import yaml

    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(raw))
    for argv, key in ((["run", "--cables", str(bad), "--scenario", "patient-active",
                        "--out", str(tmp_path / "o1")], "patient.spasticity.treshold"),
                      (["run", "--controller", "path", "--tunnel-width", "-1",
                        "--out", str(tmp_path / "o2")], "tunnel")):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and key in err[0], err


def reflex_patient(robot: CableRobot, sp: SpasticityConfig, v: float) -> np.ndarray:
    """A patient of strength 0 (no voluntary torque) whose recorded velocity has been v
    on every joint for 0.2 s: its torque is the reflex alone."""
    task = task_trajectory(robot)
    cfg = PatientConfig(strength=0.0, spasticity=sp)
    p = ActivePatient(robot, task.trajectory, cfg, 5e-4, 1.0)
    for k in range(201):
        t = 1e-3 * k
        p.record(t, robot.home + v * t, np.full(robot.n_dof, v))
    return p(0.2).copy()


@pytest.mark.parametrize(("direction", "v", "expect_knee"), [
    ("both", 0.5, 0.0),               # below the threshold of 1.2 rad/s: nothing
    ("both", 3.0, -1.44),             # -0.8 (3.0 - 1.2)
    ("both", -2.0, 0.64),             # -0.8 (-2.0 + 1.2)
    ("positive", -2.0, 0.0),          # a muscle stretched by positive motion only
    ("negative", -2.0, 0.64),
    ("negative", 3.0, 0.0),
])
def test_the_reflex_at_hand_picked_velocities(leg, direction, v, expect_knee):
    sp = SpasticityConfig(joints=("knee",), threshold=1.2, gain=0.8, delay=0.03,
                          direction=direction)
    tau = reflex_patient(leg, sp, v)
    knee = leg.joint_names.index("knee")
    assert tau[knee] == pytest.approx(expect_knee, abs=1e-12)
    others = [i for i in range(leg.n_dof) if i != knee]
    np.testing.assert_array_equal(tau[others], 0.0)


def test_the_reflex_reads_the_velocity_through_its_delay(leg):
    """Velocity 0 until 0.1 s, then 4 rad/s: at 0.12 s a reflex of delay 0.03 s still
    sees 0 (nothing), at 0.14 s it sees 4 rad/s: -0.5 (4 - 1) = -1.5 N m."""
    sp = SpasticityConfig(joints=("knee",), threshold=1.0, gain=0.5, delay=0.03)
    p = ActivePatient(leg, task_trajectory(leg).trajectory,
                      PatientConfig(strength=0.0, spasticity=sp), 5e-4, 1.0)
    knee = leg.joint_names.index("knee")
    for k in range(151):
        t = 1e-3 * k
        p.record(t, leg.home, np.full(leg.n_dof, 4.0 if t > 0.1 + 1e-9 else 0.0))
    assert p(0.12)[knee] == 0.0
    assert p(0.14)[knee] == pytest.approx(-1.5)


def test_energy_balance_with_a_spastic_patient_alone():
    """The leg alone with a spastic active patient: the change of kinetic plus potential
    energy equals the patient's work (the reflex counted in it) plus the passive
    moments' work; the reflex itself does real (negative) work."""
    from test_patient_cooperative import patient_alone_energy

    robot = robot_with(LEG, patient={"spasticity": {"joints": ["knee", "hip"],
                                                    "threshold": 0.5, "gain": 2.0}})
    e = patient_alone_energy(robot, robot.config.patient, 3000)
    assert e["reflex_work"] < -0.05                # the reflex resists the motion
    assert e["energy_change"] == pytest.approx(e["work"], abs=2e-3 * e["patient_work"])
