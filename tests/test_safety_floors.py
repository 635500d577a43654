"""The supervisor's derived limits have a floor: never zero, never below what the
nominal task itself needs; every model of ``tests/models/`` runs its nominal task with
the supervisor on and no monitor trips."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
import yaml
from problems import MODEL_NAMES, MODELS

from mbcdr_pin.config.schema import parse_config
from mbcdr_pin.config.yamlio import load_yaml
from mbcdr_pin.model.robot import CableRobot
from mbcdr_pin.plan.reference import build_reference
from mbcdr_pin.plan.task import task_trajectory
from mbcdr_pin.safety import resolve_settings
from mbcdr_pin.safety.settings import NEED_FACTOR

HOME = 0.2  # pendulum_3c's home [rad]


def _pendulum_below() -> dict:
    """pendulum_3c with its third cable from the bob's bottom face to a winch on the rod's
    own line at home, below the bob: at home its moment arm, J_c and the winch speed the
    home-only rule derived are 0."""
    raw = load_yaml(MODELS / "pendulum_3c.yaml")
    raw["robot"] = str(MODELS / "pendulum_3c.urdf")
    below = raw["cables"][2]
    below["name"] = "below"
    # the bob's bottom face is 0.64 m from the pivot, the anchor 1.1 m out along the rod
    # at home (theta > 0 swings the rod toward +x: the rod's direction is (sin, 0, -cos))
    below["attachment"] = {"link": "rod", "point": [0.0, 0.0, -0.64]}
    below["anchor"] = [1.1 * math.sin(HOME), 0.0, -1.1 * math.cos(HOME)]
    return raw


def test_a_cable_with_no_moment_arm_at_home_gets_a_winch_speed_limit():
    robot = CableRobot.from_config(parse_config(_pendulum_below(), None))
    assert np.abs(robot.cable_jacobian(robot.home)[2]).max() < 1e-12
    task = task_trajectory(robot, None)
    ref = build_reference(robot, task.trajectory, np.arange(0.0, task.span, 1e-3))
    peak = np.abs(ref.dtheta).max(axis=0)
    need = np.abs(ref.dq).max(axis=0)
    assert need[2] > 0.5  # the planned winch speed along the task is not small
    # at home alone the bound is 0: only the rate-noise floor, 1e-4 rad per 1 ms tick
    old = resolve_settings(robot, dt=1e-3, task_speed=peak, encoder_step=None)
    assert old.winch_speed[2] == pytest.approx(0.1, abs=1e-9) and old.winch_speed[2] < need[2]
    st = resolve_settings(robot, dt=1e-3, task_speed=peak, encoder_step=None, reference=ref)
    assert np.all(st.winch_speed >= NEED_FACTOR * need - 1e-12)
    # the kinematic bound along the task: the largest |d rho / d theta| of the cable over
    # the task's postures (central differences of its length) times the joint limit
    h = 1e-6
    lever = max(abs(robot.cable_lengths(np.array([th + h]))[2]
                    - robot.cable_lengths(np.array([th - h]))[2]) / (2 * h)
                for th in ref.theta[:, 0])
    limit = st.joint_speed[0]
    r = robot.winch.r[2]
    assert st.winch_speed[2] >= lever * limit / r - 1e-6
    assert np.all(st.joint_speed >= NEED_FACTOR * peak)


def test_a_velocity_limit_below_the_task_does_not_lower_the_joint_speed_limit():
    raw = _pendulum_below()
    robot = CableRobot.from_config(parse_config(raw, None))
    task = task_trajectory(robot, None)
    ref = build_reference(robot, task.trajectory, np.arange(0.0, task.span, 1e-3))
    peak = np.abs(ref.dtheta).max(axis=0)
    robot.model.velocityLimit = 0.5 * peak  # a URDF limit below the task's own speed
    assert np.allclose(robot.model.velocityLimit, 0.5 * peak)
    st = resolve_settings(robot, dt=1e-3, task_speed=peak, encoder_step=None, reference=ref)
    assert st.joint_speed[0] == pytest.approx(NEED_FACTOR * peak[0])


def test_the_range_of_motion_holds_the_task():
    robot = CableRobot.from_config(parse_config(_pendulum_below(), None))
    task = task_trajectory(robot, None)
    ref = build_reference(robot, task.trajectory, np.arange(0.0, task.span, 1e-3))
    st = resolve_settings(robot, dt=1e-3, task_speed=np.abs(ref.dtheta).max(axis=0),
                          encoder_step=None, reference=ref)
    assert np.all(st.rom_lower <= ref.theta.min(axis=0))
    assert np.all(st.rom_upper >= ref.theta.max(axis=0))
    assert np.all(st.rom_lower >= robot.lower) and np.all(st.rom_upper <= robot.upper)


def _run(path, out) -> tuple[int, dict, str]:
    p = subprocess.run([sys.executable, "-m", "mbcdr_pin.cli", "run", "--cables", str(path),
                        "--duration", "2.5", "--no-figures", "--no-playback", "--out",
                        str(out)], capture_output=True, text=True, timeout=900)
    summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json"
                                                                   ).exists() else {}
    return p.returncode, summary, p.stdout + p.stderr


@pytest.mark.slow
@pytest.mark.parametrize("name", [*MODEL_NAMES, "pendulum_below"])
def test_nominal_task_trips_no_monitor(tmp_path, name):
    """One period of each model's nominal task (2.5 s) with the supervisor on."""
    if name == "pendulum_below":
        path = tmp_path / "pendulum_below.yaml"
        path.write_text(yaml.safe_dump(_pendulum_below()))
    else:
        path = MODELS / f"{name}.yaml"
    code, s, text = _run(path, tmp_path / "out")
    assert s, text
    assert s["trip_cause"] is None, s["trip_cause"]
    assert s["protective_stop_s"] is None and s["final_state"] == "running"
    assert code == 0, text
