"""The winches' fail-safe brake in the plant: it holds below its torque, slips above.

A pendulum (``pendulum_3c``) hangs at rest on three cables at its static pretension
(:func:`~mbcdr_pin.sim.plant.static_pretension`), every motor holding :math:`-r_j T_{0j}`.
All three motors then lose power with brakes that engage at once. A drum's brake holds
when its cable's torque :math:`r_j T_{0j}` is below the brake torque B: nothing moves,
the tensions stay at :math:`T_0`. A brake below :math:`r_j T_{0j}` slips: its drum pays
out, and when everything is at rest again the cable's tension is at most B / r (a drum at
rest with a larger load would still slip). Without a brake the drums free-wheel.
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from problems import MODELS

from mbcdr_pin import CableRobot
from mbcdr_pin.exceptions import ConfigError
from mbcdr_pin.sim.plant import KERNELS, Plant, static_pretension

SOURCE = MODELS / "pendulum_3c.yaml"


def pendulum(tmp_path, winches):
    """pendulum_3c with the given extra winch keys per cable."""
    d = yaml.safe_load(SOURCE.read_text())
    d["robot"] = str(MODELS / d["robot"])
    for c, extra in zip(d["cables"], winches, strict=True):
        c["winch"].update(extra)
    f = tmp_path / "pendulum.yaml"
    f.write_text(yaml.safe_dump(d))
    return CableRobot.from_files(None, f)


def hanging(robot):
    theta = robot.home
    q0, T0, _ = static_pretension(robot, theta)
    return theta, q0, T0


def power_loss(robot, kernel, seconds=1.0):
    theta, q0, T0 = hanging(robot)
    plant = Plant(robot, kernel=kernel)
    plant.reset(plant.pack(theta, q=q0), tau=-T0 * robot.winch.r)
    for j in range(robot.n_cables):
        plant.set_motor_enabled(j, False)
    for _ in range(int(round(seconds / plant.dt))):
        plant.step()
    T, _, _ = plant.observe()
    return plant, theta, q0, T0, T.copy()


def kernels():
    from mbcdr_pin.sim import plant_kernel
    return [k for k in KERNELS if k == "reference" or plant_kernel.compiled() is not None]


@pytest.mark.parametrize("kernel", kernels())
def test_brakes_below_their_torque_hold_the_pendulum(tmp_path, kernel):
    base = CableRobot.from_files(None, SOURCE)
    _, _, T0 = hanging(base)
    load = T0 * base.winch.r
    # each brake 1 % above its drum's load: they hold
    robot = pendulum(tmp_path, [{"engage_time": 0.0, "brake_torque": float(1.01 * x)}
                                for x in load])
    plant, theta, q0, T0, T = power_loss(robot, kernel)
    assert np.max(np.abs(plant.theta - theta)) < 1e-6
    assert np.max(np.abs(plant.dtheta)) < 1e-6
    assert np.max(np.abs(plant.q - q0)) < 1e-6
    np.testing.assert_allclose(T, T0, atol=1e-3)


@pytest.mark.parametrize("kernel", kernels())
def test_a_brake_below_its_load_slips_until_its_cable_holds_at_most_b_over_r(tmp_path,
                                                                            kernel):
    base = CableRobot.from_files(None, SOURCE)
    _, _, T0 = hanging(base)
    r = base.winch.r
    weak = 0.99 * T0[0] * r[0]                 # 1 % below the load: it slips
    robot = pendulum(tmp_path, [{"engage_time": 0.0, "brake_torque": float(weak)},
                                {"engage_time": 0.0, "brake_torque": 10.0},
                                {"engage_time": 0.0, "brake_torque": 10.0}])
    plant, theta, q0, T0, T = power_loss(robot, kernel, seconds=2.0)
    assert plant.q[0] - q0[0] > 1e-4           # the weak drum paid out
    np.testing.assert_allclose(plant.q[1:], q0[1:], atol=1e-3)   # the others held
    assert np.max(np.abs(plant.dtheta)) < 1e-3 and np.max(np.abs(plant.dq)) < 1e-3
    assert T[0] <= weak / r[0] + 1e-6          # at rest, the slipping cable holds <= B / r


def test_without_a_brake_the_drums_free_wheel(tmp_path):
    robot = pendulum(tmp_path, [{"brake": "none"}] * 3)
    plant, theta, q0, T0, T = power_loss(robot, "reference", seconds=0.2)
    assert np.all(plant.q - q0 > 0.05)         # every drum paid out its cable
    assert np.all(T < 0.5 * T0)


def test_the_default_brake_engages_after_its_time_and_holds_up_to_t_max(tmp_path):
    robot = CableRobot.from_files(None, SOURCE)
    cfg = robot.config.cables[0].winch
    assert cfg.brake == "fail-safe" and cfg.brake_torque is None
    np.testing.assert_allclose(robot.winch.brake_torque, robot.t_max * robot.winch.r)
    plant, theta, q0, T0, T = power_loss(robot, "reference", seconds=0.005)
    assert not plant.brakes                     # 5 ms: not engaged yet, free-wheeling
    assert np.all(plant.q > q0)


@pytest.mark.parametrize("extra,key", [({"brake": "magnetic"}, "brake"),
                                        ({"brake_torque": -1.0}, "brake_torque"),
                                        ({"brake": "none", "brake_torque": 2.0}, "brake")])
def test_bad_brake_keys_are_refused(tmp_path, extra, key):
    with pytest.raises(ConfigError, match=key):
        pendulum(tmp_path, [extra, {}, {}])
