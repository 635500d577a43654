r"""The time-optimal re-entry bound (``benchmarks/min_reentry_time.py``).

* Its CasADi dynamics against Pinocchio at seeded random states: the RNEA torques
  (eq. 12), the mass matrix as their derivative in :math:`\ddot\theta`, the cable lengths
  (eq. 2) and :math:`J_c = -\partial\rho/\partial\theta` (eq. 17), on the shipped leg and on
  non-leg models (a prismatic joint, a non-planar chain, locked joints).
* Its transcription on a problem solved by hand: a unit double integrator driven by two
  opposed "cables" in [0, 1] (so :math:`|\ddot\theta| \le 1`), from rest at 0 onto a
  target moving at constant speed c from 1. In the error
  :math:`e = \theta - (1 + c t)`, :math:`\ddot e = u`, from :math:`(-1, -c)` to rest at 0,
  the minimum time is bang-bang, :math:`u = +1` for :math:`t_2 + c` then :math:`-1` for
  :math:`t_2 = \sqrt{1 + c^2/2}`, so :math:`t_f^* = 2\sqrt{1 + c^2/2} + c`.
"""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from problems import generic_robot, leg_robot

ca = pytest.importorskip("casadi")

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "min_reentry_time.py"
_spec = importlib.util.spec_from_file_location("min_reentry_time", SCRIPT)
assert _spec is not None and _spec.loader is not None
mrt = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = mrt  # its dataclasses look their module up
_spec.loader.exec_module(mrt)

MODELS = ("leg", "prismatic_revolute", "leg4_abduction", "arm5_locked3")


def _robot(name: str):
    return leg_robot() if name == "leg" else generic_robot(name)


@pytest.mark.parametrize("name", MODELS)
def test_casadi_dynamics_match_pinocchio(name):
    robot = _robot(name)
    dyn = mrt.ChainDynamics.from_robot(robot)
    model, data = robot.model, robot.model.createData()
    rng = np.random.default_rng(3)
    n = robot.n_dof
    a_sym = ca.SX.sym("a", n)
    q_sym, v_sym = ca.SX.sym("q", n), ca.SX.sym("v", n)
    mass = ca.Function("M", [q_sym, v_sym],
                       [ca.jacobian(dyn.rnea(q_sym, v_sym, a_sym), a_sym)])
    for _ in range(5):
        q = robot.lower + (robot.upper - robot.lower) * rng.random(n)
        v, a = rng.uniform(-3, 3, n), rng.uniform(-20, 20, n)
        tau = np.asarray(dyn.inverse_dynamics(q, v, a)).ravel()
        assert np.allclose(tau, pin.rnea(model, data, q, v, a), rtol=0, atol=1e-10)
        assert np.allclose(np.asarray(mass(q, v)), robot.mass_matrix(q), rtol=0, atol=1e-10)
        assert np.allclose(np.asarray(dyn.lengths(q)).ravel(), robot.cable_lengths(q),
                           rtol=0, atol=1e-12)
        Jc = np.asarray(dyn.jacobian(q)).reshape(robot.n_cables, n)
        assert np.allclose(Jc, robot.cable_jacobian(q), rtol=0, atol=1e-10)
        # the residual vanishes on the motion that Pinocchio's forward dynamics gives
        T = rng.uniform(robot.t_min, robot.t_max)
        dd = pin.aba(model, data, q, v, robot.cable_jacobian(q).T @ T)
        res = np.asarray(dyn.residual(q, v, dd, T)).ravel()
        assert np.max(np.abs(res)) < 1e-9


def test_script_check_reports_agreement():
    robot = generic_robot("prismatic_revolute")
    check = mrt.check_against_pinocchio(robot, mrt.ChainDynamics.from_robot(robot), samples=3)
    assert check["relative"] < mrt.CHECK_TOL
    # and a wrong model is caught: the inertias of the CasADi side doubled
    wrong = robot.model.copy()
    for i in range(1, wrong.njoints):
        Y = wrong.inertias[i]
        wrong.inertias[i] = pin.Inertia(2.0 * Y.mass, Y.lever, 2.0 * Y.inertia)
    bad = mrt.ChainDynamics(wrong, tuple(robot._cable_frames), robot.anchors)
    assert mrt.check_against_pinocchio(robot, bad, samples=3)["relative"] > 1e-3


def test_chain_refuses_a_free_flyer():
    model = pin.Model()
    model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    with pytest.raises(ValueError, match="only 1-DOF joints"):
        mrt.ChainDynamics(model)


@pytest.mark.parametrize("c", [0.0, 0.5])
def test_double_integrator_minimum_time(c):
    q, v, a = ca.SX.sym("q", 1), ca.SX.sym("v", 1), ca.SX.sym("a", 1)
    T = ca.SX.sym("T", 2)
    residual = ca.Function("r", [q, v, a, T], [a - (T[0] - T[1])])
    tf = ca.SX.sym("tf")
    theta_end = ca.Function("th", [tf], [1.0 + c * tf])
    dtheta_end = ca.Function("dth", [tf], [ca.SX(c)])
    N, D = 20, 3.0
    P = 2 * N + 1
    # the guess: the cubic from rest at 0 to the target's position and speed at D
    t = np.linspace(0.0, D, P)
    x1, v1 = 1.0 + c * D, c
    b, a3 = (3 * x1 - v1 * D) / D**2, (v1 * D - 2 * x1) / D**3
    u = 2 * b + 6 * a3 * t
    u_mid = u[1::2]
    guess = mrt.Guess(theta=(b * t**2 + a3 * t**3)[:, None],
                      dtheta=(2 * b * t + 3 * a3 * t**2)[:, None], ddtheta=u[:, None],
                      T=np.stack([0.5 + 0.5 * u_mid, 0.5 - 0.5 * u_mid], axis=1), tf=D)
    inf = np.array([np.inf])
    sol = mrt.solve_min_time(residual, np.zeros(1), np.zeros(1), theta_end, dtheta_end,
                             -inf, inf, np.zeros(2), np.ones(2), guess, N, tf_max=10.0)
    assert sol.success, sol.status
    expected = 2.0 * math.sqrt(1.0 + 0.5 * c * c) + c
    # The tensions are constant per interval and Hermite-Simpson is exact on a double
    # integrator, so every candidate is a true motion: never faster than the optimum.
    # c = 0: the switch falls on the middle node and the optimum is found exactly; else it
    # lies inside an interval, and the interval that holds it costs a little time.
    assert sol.tf >= expected * (1 - 1e-7)  # IPOPT relaxes bounds by 1e-8
    assert sol.tf == pytest.approx(expected, rel=1e-7 if c == 0.0 else 1e-2)
    u = sol.T[:, 0] - sol.T[:, 1]
    assert np.all(np.abs(u) <= 1.0 + 1e-7)  # IPOPT relaxes bounds by 1e-8
    assert u[0] == pytest.approx(1.0, abs=1e-6) and u[-1] == pytest.approx(-1.0, abs=1e-6)
    # the motion ends on the target
    assert sol.theta[-1, 0] == pytest.approx(1.0 + c * sol.tf, abs=1e-8)
    assert sol.dtheta[-1, 0] == pytest.approx(c, abs=1e-8)
