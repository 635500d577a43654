"""Controllers on the analytic pendulum: the reaching law, the corrected signs, the tick's
arithmetic, the stretch compensation, the gains' validation."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import ROOT, cable, robot_from

from mbcdr_pin.control import (
    PDController,
    PDGains,
    SlidingModeController,
    SMCGains,
    default_pd_gains,
    default_smc_gains,
)
from mbcdr_pin.config.sections import parse_controller
from mbcdr_pin.config.validators import Reader
from mbcdr_pin.exceptions import ConfigError
from mbcdr_pin.model.winch import COULOMB_VELOCITY
from mbcdr_pin.sim.loop import simulate
from mbcdr_pin.sim.plant import Plant
from mbcdr_pin.sim.sensors import Encoder

DT = 1e-3


def pendulum2(stiffness=5.0e4, coulomb=0.0):
    """1-DOF pendulum (m = 1 kg, l_c = 0.5 m), two antagonistic horizontal cables."""
    winch = {"drum_radius": 0.025, "pitch": 0.0025, "ratio": 1.0, "inertia": 5.0e-4,
             "coulomb": coulomb, "viscous": 0.0, "torque_max": 10.0}
    over = {"cable": {"stiffness": stiffness, "damping": 0.0}, "winch": winch,
            "bounds": {"t_min": 10.0, "t_max": 300.0}}
    return robot_from(ROOT / "urdf" / "pendulum.urdf", ["joint"],
                      [cable("left", [-1.0, 0.0, -0.8], "link", [0.0, 0.0, -0.8], **over),
                       cable("right", [1.0, 0.0, -0.8], "link", [0.0, 0.0, -0.8], **over)])


def reference(robot, duration, amp=0.2, period=2.0):
    """theta_d = amp sin(2 pi t / period), sampled every tick, with exact winch rates."""
    t = np.arange(int(round(duration / DT)) + 1) * DT
    w = 2 * math.pi / period
    theta = (amp * np.sin(w * t))[:, None]
    dtheta = (amp * w * np.cos(w * t))[:, None]
    ddtheta = (-amp * w * w * np.sin(w * t))[:, None]
    K, m = t.size, robot.n_cables
    rho, drho, ddrho = np.empty((K, m)), np.empty((K, m)), np.empty((K, m))
    U, W = np.empty((K, 1)), np.empty((K, 1, m))
    for k in range(K):
        J = robot.cable_jacobian(theta[k])
        rho[k] = robot.cable_lengths(theta[k])
        W[k] = J.T
        U[k] = robot.inverse_dynamics(theta[k], dtheta[k], ddtheta[k])
        drho[k] = -J @ dtheta[k]
        ddrho[k] = -J @ ddtheta[k] - robot.jacobian_derivative_times_velocity(theta[k],
                                                                              dtheta[k])
    wm = robot.winch
    return SimpleNamespace(t=t, theta=theta, dtheta=dtheta, ddtheta=ddtheta, rho=rho,
                           drho=drho, ddrho=ddrho, q=wm.angles(rho), dq=wm.rates(drho),
                           ddq=wm.accelerations(ddrho), U=U, W=W)


@pytest.fixture(scope="module")
def stiff():
    robot = pendulum2()
    return robot, reference(robot, 0.6)


# --------------------------------------------------------------------------------------
# Reaching (eqs. 26, 29-31): |s| <= phi within |s(0)|/K + one tick, V decreasing
# --------------------------------------------------------------------------------------
def test_reaching_time_and_lyapunov_decrease():
    # Soft cables (2000 N/m) keep the tension mismatch R (T - T_d) / I_m, the disturbance
    # of s' = -K sign(s) - beta s + d, below beta phi. Then outside the layer
    # s' sign(s) <= -K - beta |s| + |d| <= -K, so |s| reaches phi by (|s(0)| - phi) / K,
    # plus one tick for the sampling (the law is re-evaluated only every tick).
    robot = pendulum2(stiffness=2000.0)
    ref = reference(robot, 0.1)
    gains = SMCGains.uniform(2, lam=50.0, K=5000.0, beta=50.0, phi=10.0)
    ctrl = SlidingModeController(robot, ref, gains)
    plant = Plant(robot)
    q0, dq0, _ = ctrl.desired(0)
    dq0 = dq0 + np.array([40.0, -30.0])                 # winches spinning: s(0) ~ 40, -30
    x0 = plant.pack(ref.theta[0], ref.dtheta[0], q0, dq0)
    res = simulate(robot, ref, ctrl, plant, duration=0.1, x0=x0,
                   encoder=Encoder(2, cutoff_hz=None))
    s, T, T_d = res.s, res.T, res.T_d
    phi, K = gains.phi, gains.K
    for j in range(2):
        outside = np.abs(s[:, j]) > phi[j]
        k_reach = int(np.argmin(outside))                # first tick inside the layer
        assert k_reach > 0 and not outside[k_reach]
        d = robot.winch.r[j] * (T[:k_reach, j] - T_d[:k_reach, j]) / robot.winch.inertia[j]
        assert np.max(np.abs(d)) <= gains.beta[j] * phi[j]         # the bound's premise
        bound = abs(s[0, j]) / K[j] + DT
        assert res.t[k_reach] <= bound, (j, res.t[k_reach], bound)
        V = 0.5 * s[:k_reach + 1, j] ** 2
        assert np.all(np.diff(V) < 0.0)                  # eq. (31): V decreases every tick
    V = 0.5 * np.sum(s * s, axis=1)
    both_out = np.all(np.abs(s) > phi, axis=1)
    k_all = int(np.argmin(both_out))
    assert np.all(np.diff(V[:k_all + 1]) < 0.0)


# --------------------------------------------------------------------------------------
# PAPER_NOTES items 5, 6: the printed signs diverge, the corrected law converges
# --------------------------------------------------------------------------------------
def run_law(robot, ref, law, duration=0.5):
    ctrl = SlidingModeController(robot, ref, law=law)
    plant = Plant(robot)
    q0, dq0, _ = ctrl.desired(0)
    x0 = plant.pack(ref.theta[0], ref.dtheta[0], q0 + np.array([0.05, -0.05]), dq0)
    return simulate(robot, ref, ctrl, plant, duration=duration, x0=x0)


def test_corrected_law_converges_paper_law_does_not(stiff):
    robot, ref = stiff
    good = run_law(robot, ref, "corrected")
    err = np.max(np.abs(good.q - good.q_d), axis=1)
    assert err[0] == pytest.approx(0.05, rel=1e-9)
    assert np.all(err[good.t >= 0.25] < 1e-3)
    th_err = np.abs(good.theta - good.theta_d)[good.t >= 0.25]
    assert np.max(th_err) < 1e-3
    bad = run_law(robot, ref, "paper")
    err_bad = np.max(np.abs(bad.q - bad.q_d), axis=1)
    # s' = 2 lambda de + K sw(s) + beta s pushes s away from zero: the error grows
    # until the motor saturates, and it never comes back.
    assert np.max(err_bad) > 1.0
    assert np.all(err_bad[bad.t >= 0.25] > 0.05)
    assert np.max(np.abs(bad.tau)) == pytest.approx(10.0)


# --------------------------------------------------------------------------------------
# The tick's arithmetic (eqs. 21-28 corrected, 27, and the PD)
# --------------------------------------------------------------------------------------
def expected_smc(ctrl, k, q, dq, law, switching):
    g = ctrl.gains
    r, inertia = ctrl.robot.winch.r, ctrl.robot.winch.inertia
    T_d = ctrl.solver.solve(ctrl.reference.W[k], ctrl.reference.U[k]).T
    kr = ctrl.robot.stiffness * r
    q_d = ctrl.reference.q[k] - T_d / kr
    e = q - q_d
    de = dq - ctrl.dq_d_est
    s = de + g.lam * e
    sw = np.clip(s / g.phi, -1, 1) if switching == "sat" else np.sign(s)
    sg = 1.0 if law == "corrected" else -1.0
    f = ctrl.robot.winch.coulomb * np.tanh(dq / COULOMB_VELOCITY) + \
        ctrl.robot.winch.viscous * dq
    return inertia * (ctrl._ddq_d[k] - sg * (g.lam * de + g.K * sw + g.beta * s)) + f - r * T_d


@pytest.mark.parametrize("law", ["corrected", "paper"])
@pytest.mark.parametrize("switching", ["sat", "sign"])
def test_smc_tick_is_the_law(law, switching):
    robot = pendulum2(coulomb=0.02)
    ref = reference(robot, 0.05)
    ctrl = SlidingModeController(robot, ref, default_smc_gains(2), law=law,
                                 switching=switching)
    rng = np.random.default_rng(3)
    for k in (0, 7, 31):
        q = ref.q[k] + rng.normal(0, 0.05, 2)
        dq = ref.dq[k] + rng.normal(0, 3.0, 2)
        tau = ctrl.tick(k, k * DT, q, dq)
        ctrl.solver.reset()
        np.testing.assert_allclose(tau, expected_smc(ctrl, k, q, dq, law, switching),
                                   rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(ctrl.s, (dq - ctrl.dq_d) + ctrl.gains.lam * ctrl.e,
                                   rtol=1e-12)
    assert ctrl.tick(1, DT, q, dq) is ctrl.tau            # written into one buffer


def test_sign_of_zero_is_zero():
    # eq. (27): sign(0) = 0, so on the surface the switching term vanishes exactly.
    robot = pendulum2()
    ref = reference(robot, 0.01)
    ctrl = SlidingModeController(robot, ref, switching="sign")
    ctrl.tick(0, 0.0, np.zeros(2), np.zeros(2))
    q, dq = ctrl.q_d.copy(), ctrl.dq_d.copy()
    ctrl.reset()
    ctrl.tick(0, 0.0, q, dq)
    np.testing.assert_array_equal(ctrl.s, 0.0)
    np.testing.assert_array_equal(ctrl._v_sw, 0.0)


def test_pd_tick_is_the_law():
    robot = pendulum2(coulomb=0.02)
    ref = reference(robot, 0.05)
    g = PDGains(np.array([11.0, 12.0]), np.array([0.1, 0.2]))
    ctrl = PDController(robot, ref, g)
    q = ref.q[3] + np.array([0.01, -0.02])
    dq = ref.dq[3] + np.array([1.0, 2.0])
    tau = ctrl.tick(3, 3 * DT, q, dq)
    w = robot.winch
    T_d = ctrl.T_d.copy()
    e = q - (ref.q[3] - T_d / (robot.stiffness * w.r))
    de = dq - ctrl.dq_d
    f = w.coulomb * np.tanh(dq / COULOMB_VELOCITY) + w.viscous * dq
    np.testing.assert_allclose(tau, w.inertia * ctrl._ddq_d[3] + f - w.r * T_d
                               - g.kp * e - g.kd * de, rtol=1e-12)
    d = default_pd_gains(np.full(2, 5e-4))
    np.testing.assert_allclose(d.kp, 5e-4 * 150.0**2)
    np.testing.assert_allclose(d.kd, 2 * 5e-4 * 150.0)


# --------------------------------------------------------------------------------------
# Feedforward: T_d from the QP, the stretch compensation and its rates
# --------------------------------------------------------------------------------------
def test_feedforward_tensions_and_stretch_compensation(stiff):
    robot, ref = stiff
    ctrl = SlidingModeController(robot, ref)
    kr = robot.stiffness * robot.winch.r
    qd = []
    for k in range(ref.t.size):
        ctrl.tick(k, k * DT, ref.q[k], ref.dq[k])
        # eq. (20) corrected: W T_d = U inside the bounds
        np.testing.assert_allclose(ref.W[k] @ ctrl.T_d, ref.U[k], atol=1e-9)
        assert np.all(ctrl.T_d >= robot.t_min - 1e-9) and np.all(ctrl.T_d <= robot.t_max)
        np.testing.assert_allclose(ctrl.q_d, ref.q[k] - ctrl.T_d / kr, rtol=1e-12)
        qd.append(ctrl.q_d.copy())
    qd = np.array(qd)
    # dq_d is the time derivative of the compensated q_d (central differences agree)
    fd = (qd[2:] - qd[:-2]) / (2 * DT)
    np.testing.assert_allclose(ctrl._dq_d[1:-1], fd, atol=1e-3)
    off = SlidingModeController(robot, ref, stretch_compensation=False)
    off.tick(5, 5 * DT, ref.q[5], ref.dq[5])
    np.testing.assert_allclose(off.q_d, ref.q[5])


def test_matched_rate_filter_is_the_encoders_filter(stiff):
    # The controller filters its q_d with the encoders' filter, computed ahead along the
    # planned q_d: it must equal the filter run tick by tick.
    from mbcdr_pin.sim.sensors import RateFilter

    robot, ref = stiff
    ctrl = SlidingModeController(robot, ref)
    ctrl.match_rate_filter(DT, 250.0)
    ctrl.reset()
    rf = RateFilter(2, DT, 250.0)
    for k in range(ref.t.size):
        ctrl.tick(k, k * DT, ref.q[k], ref.dq[k])
        if k == 0:
            rf.reset(ctrl.q_d, ctrl.dq_d)
        else:
            rf.update(ctrl.q_d)
        np.testing.assert_allclose(ctrl.dq_d_est, rf.rate, rtol=1e-9, atol=1e-9)


def test_stretch_compensation_tracks_the_joint(stiff, capsys):
    robot, ref = stiff
    out = {}
    for comp in (True, False):
        ctrl = SlidingModeController(robot, ref, stretch_compensation=comp)
        plant = Plant(robot)
        res = simulate(robot, ref, ctrl, plant, duration=0.6)
        late = res.t >= 0.3
        out[comp] = float(np.sqrt(np.mean((res.theta - res.theta_d)[late] ** 2)))
    with capsys.disabled():
        print(f"\npendulum RMS joint error: stretch compensation on {out[True]:.2e} rad, "
              f"off {out[False]:.2e} rad")
    assert out[True] < 1e-4
    assert out[True] < 0.1 * out[False]


# --------------------------------------------------------------------------------------
# Gains: validation names the key
# --------------------------------------------------------------------------------------
def test_gains_from_mapping():
    cfg = parse_controller(Reader("cables.yaml"), {"lambda": 40, "K": [1000, 2000, 3000, 4000]},
                           4)
    g = default_smc_gains(4).with_values(cfg.gains)
    np.testing.assert_array_equal(g.lam, [40.0] * 4)
    np.testing.assert_array_equal(g.K, [1000, 2000, 3000, 4000])
    np.testing.assert_array_equal(g.phi, default_smc_gains(4).phi)


@pytest.mark.parametrize("raw,key", [
    ({"lambda": [1.0, 2.0]}, "controller.lambda"),
    ({"K": [1.0, 2.0, 3.0, 4.0, 5.0]}, "controller.K"),
    ({"lambda": -5.0}, "controller.lambda"),
    ({"K": [100.0, -1.0, 100.0, 100.0]}, "controller.K[1]"),
    ({"phi": 0.0}, "controller.phi"),
    ({"beta": "fast"}, "controller.beta"),
    ({"gamma": 1.0}, "controller.gamma"),
    ({"lambda": 1e9}, "controller.lambda"),
    ({"kp": float("nan")}, "controller.kp"),
])
def test_bad_gains_name_the_key(raw, key):
    with pytest.raises(ConfigError) as ei:
        parse_controller(Reader("cables.yaml"), raw, 4)
    assert ei.value.key == key
    assert "cables.yaml" in str(ei.value)


def test_controller_rejects_gains_of_the_wrong_size(stiff):
    robot, ref = stiff
    with pytest.raises(ConfigError) as ei:
        SlidingModeController(robot, ref, default_smc_gains(4))
    assert ei.value.key == "controller.lambda"
    with pytest.raises(ConfigError) as ei:
        SlidingModeController(robot, ref, switching="tanh")
    assert ei.value.key == "controller.switching"
    with pytest.raises(ConfigError) as ei:
        PDController(robot, ref, PDGains(np.ones(3), np.ones(3)))
    assert ei.value.key == "controller.kp"
