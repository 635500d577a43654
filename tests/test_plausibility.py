"""Do a device's first readings fit the model (``mbcdr_pin.estimation.plausibility``)?

The readings are made here from a posture: tensions that hold the limb at rest (a
bounded least-squares problem solved with SciPy, not the package's tension solver) and
the encoder angles that the cable lengths and those tensions' stretch give (eq. 7). The
right model finds the posture back with nothing left over; another robot with as many
winches, a shifted encoder or wrong tensions are named.
"""

from __future__ import annotations

import numpy as np
import pytest
from problems import generic_robot, leg_robot
from scipy.optimize import lsq_linear

from mbcdr_pin.estimation.plausibility import LENGTH_TOL, fit_readings


def _tensions_at_rest(robot, theta):
    """Tensions within the bounds that hold the limb at rest at theta, or None."""
    J = robot.cable_jacobian(theta)
    need = robot.gravity_torque(theta) - robot.passive.torque(theta, np.zeros_like(theta))
    lo = np.asarray(robot.t_min, float) + 5.0
    hi = np.asarray(robot.t_max, float) - 5.0
    T = lsq_linear(J.T, need, bounds=(lo, hi), tol=1e-12).x
    return T if np.abs(J.T @ T - need).max() < 1e-6 else None


def _holdable(robot, rng, k):
    """k postures near home (within 10 % of each joint's range) that the cables hold."""
    span = np.asarray(robot.upper, float) - np.asarray(robot.lower, float)
    out = []
    for _ in range(200):
        th = np.clip(robot.home + rng.uniform(-0.1, 0.1, robot.n_dof) * span,
                     robot.lower, robot.upper)
        if _tensions_at_rest(robot, th) is not None:
            out.append(th)
        if len(out) == k:
            return out
    raise AssertionError(f"no {k} postures near home the cables hold at rest")


def _readings_at_rest(robot, theta):
    T = _tensions_at_rest(robot, theta)
    assert T is not None                                 # the posture can be held at rest
    w = robot.winch
    q = (robot.cable_lengths(theta) - np.asarray(w.rho0) - T / np.asarray(robot.stiffness)) \
        / np.asarray(w.r)
    return q, T


def _robot(name):
    return leg_robot() if name == "leg" else generic_robot(name)


@pytest.mark.parametrize("name", ["leg", "arm2_6c", "leg4_abduction", "pendulum_3c"])
def test_the_right_model_fits_its_own_readings(name, rng):
    robot = _robot(name)
    for th in _holdable(robot, rng, 3):
        q, T = _readings_at_rest(robot, th)
        guess = th + rng.uniform(-0.05, 0.05, th.shape)   # the reference's start, near it
        fit = fit_readings(robot, q, T, guess)
        np.testing.assert_allclose(fit.theta, th, atol=1e-7)
        assert np.abs(fit.length_error).max() < 1e-9
        assert np.abs(fit.statics_error).max() < 1e-6
        assert fit.problems(list(robot.cable_names), list(robot.joint_names)) == []


def test_a_shifted_encoder_is_named_as_lengths_no_posture_explains(rng):
    robot = generic_robot("arm2_6c")                     # m - n = 4: four residual directions
    (th,) = _holdable(robot, rng, 1)
    q, T = _readings_at_rest(robot, th)
    q[2] += 0.02 / robot.winch.r[2]                       # 20 mm of cable on winch 2
    fit = fit_readings(robot, q, T, th)
    (problem,) = [p for p in fit.problems(list(robot.cable_names), list(robot.joint_names))
                  if "cable lengths" in p]
    assert np.abs(fit.length_error).max() > LENGTH_TOL
    assert "mm off at the best fit" in problem


def test_tensions_that_cannot_hold_the_limb_are_named(rng):
    robot = leg_robot()
    (th,) = _holdable(robot, rng, 1)
    q, T = _readings_at_rest(robot, th)
    problems = fit_readings(robot, q, 3.0 * T, th).problems(list(robot.cable_names),
                                                              list(robot.joint_names))
    assert any("do not hold the limb at rest" in p for p in problems), problems
    assert any(j in p for p in problems for j in robot.joint_names)


@pytest.mark.parametrize("device, model", [("arm2_6c", "leg4_abduction"),
                                           ("leg4_abduction", "arm2_6c")])
def test_another_robot_with_as_many_winches_does_not_fit(device, model, rng):
    dev, mod = generic_robot(device), generic_robot(model)
    assert dev.n_cables == mod.n_cables
    q, T = _readings_at_rest(dev, dev.home)
    problems = fit_readings(mod, q, T, mod.home).problems(list(mod.cable_names),
                                                          list(mod.joint_names))
    assert problems
