r"""The speed factor on the pendulum, where the dynamics are known in closed form.

pendulum_3c (tests/models): M = 0.300758333 kg m², gravity torque
(1.0 * 0.3 + 0.5 * 0.6) * 9.81 * sin(theta) [N m], so that at speed F

.. math:: U_F(\theta) = M F^2 \ddot\theta_1 + 0.6\, g \sin\theta.

The margins are recomputed here by an independent LP on W and the closed-form U.
"""

from __future__ import annotations

import numpy as np
import pytest
from problems import generic_robot
from scipy.optimize import linprog

from mbcdr_pin import JointTrajectory
from mbcdr_pin.analysis.speed_limit import (
    SPEED_TOL,
    largest_feasible_speed,
    limiting_cables,
    margin_at_speed,
)
from mbcdr_pin.plan.motion_prep import time_scaled
from mbcdr_pin.plan.reference import build_reference

M_PEND = 1.0 * 0.3**2 + 1.0 * (3 * 0.03**2 + 0.6**2) / 12 + 0.5 * 0.6**2 + 0.5 * 0.08**2 / 6
G_TORQUE = (1.0 * 0.3 + 0.5 * 0.6) * 9.81
PERIOD = 0.1  # [s]: fast enough not to be tensionable as given


@pytest.fixture(scope="module")
def pendulum():
    return generic_robot("pendulum_3c")


@pytest.fixture(scope="module")
def swing(pendulum) -> JointTrajectory:
    t = np.linspace(0.0, PERIOD, 101)
    theta = 0.2 + 0.35 * np.sin(2 * np.pi * t / PERIOD)
    theta[-1] = theta[0]
    return JointTrajectory(t, theta[:, None], periodic=True, joint_names=pendulum.joint_names)


def _margin_lp(W: np.ndarray, U: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    """max delta s.t. W T = U, lo + delta <= T <= hi - delta (independent of the package)."""
    m = W.shape[1]
    res = linprog(np.r_[np.zeros(m), -1.0],
                  A_ub=np.block([[-np.eye(m), np.ones((m, 1))], [np.eye(m), np.ones((m, 1))]]),
                  b_ub=np.r_[-lo, hi], A_eq=np.c_[W, np.zeros((W.shape[0], 1))], b_eq=U,
                  bounds=[(None, None)] * (m + 1), method="highs")
    return float(res.x[-1]) if res.status == 0 else -np.inf


def test_closed_form_inertia_matches_the_urdf_comment():
    assert M_PEND == pytest.approx(0.300758333, abs=1e-9)


@pytest.mark.parametrize("F", [0.25, 0.6, 1.0, 1.7])
def test_torques_scale_with_the_square_of_the_speed(pendulum, swing, F):
    phases = np.linspace(0.0, 1.0, 40, endpoint=False)
    fast = time_scaled(swing, F)
    ref = build_reference(pendulum, fast, phases * PERIOD / F)
    theta1, _, ddtheta1 = swing.evaluate(phases * PERIOD)
    expected = M_PEND * F**2 * ddtheta1[:, 0] + G_TORQUE * np.sin(theta1[:, 0])
    np.testing.assert_allclose(ref.U[:, 0], expected, rtol=1e-9, atol=1e-9)
    # the same postures at every speed: the structure matrix does not change
    ref1 = build_reference(pendulum, swing, phases * PERIOD)
    np.testing.assert_allclose(ref.W, ref1.W, atol=1e-12)


def _independent_margin(pendulum, swing, F: float, phases: np.ndarray) -> float:
    ref = build_reference(pendulum, swing, phases * PERIOD)  # postures and W at speed 1
    theta1, _, ddtheta1 = swing.evaluate(phases * PERIOD)
    U = M_PEND * F**2 * ddtheta1[:, 0] + G_TORQUE * np.sin(theta1[:, 0])
    return min(_margin_lp(ref.W[k], U[k:k + 1], pendulum.t_min, pendulum.t_max)
               for k in range(phases.size))


def test_margin_at_speed_agrees_with_an_independent_lp(pendulum, swing):
    phases = np.arange(50) / 50
    t = phases * PERIOD
    for F in (0.3, 0.55, 0.9):
        got, _ = margin_at_speed(pendulum, swing, t, F)
        assert got == pytest.approx(_independent_margin(pendulum, swing, F, phases),
                                    abs=1e-6)


@pytest.mark.slow
def test_largest_feasible_speed_by_bisection(pendulum, swing):
    phases = np.arange(25) / 25
    t = phases * PERIOD
    assert margin_at_speed(pendulum, swing, t, 1.0)[0] < 0.0  # not tensionable as given
    limit = largest_feasible_speed(pendulum, swing, t)
    assert limit.factor is not None and 0.3 < limit.factor < 0.9
    assert limit.margin >= 0.0
    # independently: feasible just below, infeasible just above (2 tolerances)
    assert _independent_margin(pendulum, swing, limit.factor, phases) >= -1e-9
    assert _independent_margin(pendulum, swing, limit.factor + 2 * SPEED_TOL, phases) < 0.0
    # the margin falls monotonically here: the limit is where it crosses zero (by a scan)
    grid = np.linspace(0.3, 0.9, 61)
    scan = np.array([_independent_margin(pendulum, swing, f, phases) for f in grid])
    crossing = grid[np.flatnonzero(scan < 0)[0]]
    assert crossing - 0.01 - SPEED_TOL <= limit.factor <= crossing
    # a motion that is tensionable as given needs no search
    slow = largest_feasible_speed(pendulum, time_scaled(swing, 0.2), t / 0.2)
    assert slow.factor == 1.0 and slow.evaluations == 1


def test_limiting_cables_of_a_two_cable_joint():
    # one joint, two opposed cables: T0 - T1 = 50 N m / 1 m; the margin puts T0 at
    # t_max - delta and T1 at t_min + delta: 290 - 2 delta = 50, delta = 120 N
    T, low, high, delta = limiting_cables(np.array([[1.0, -1.0]]), np.array([50.0]),
                                          np.array([10.0, 10.0]), np.array([300.0, 300.0]))
    assert delta == pytest.approx(120.0)
    np.testing.assert_allclose(T, [180.0, 130.0])
    assert low == [1] and high == [0]
    # beyond reach: 300 N m would need T0 - T1 = 300 with both in [10, 300]
    _, low, high, delta = limiting_cables(np.array([[1.0, -1.0]]), np.array([300.0]),
                                          np.array([10.0, 10.0]), np.array([300.0, 300.0]))
    assert delta == pytest.approx(-5.0) and low == [1] and high == [0]
