"""Controllers on the analytic pendulum and on decoupled winches integrated exactly: the
reaching law, the closed-loop error dynamics, the corrected signs, the stretch
compensation, the gains' validation."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import ROOT, cable, robot_from

from mbcdr_pin.config.sections import parse_controller
from mbcdr_pin.config.validators import Reader
from mbcdr_pin.control import (
    PDController,
    PDGains,
    SlidingModeController,
    SMCGains,
    default_pd_gains,
    default_smc_gains,
)
from mbcdr_pin.exceptions import ConfigError
from mbcdr_pin.model.winch import COULOMB_VELOCITY
from mbcdr_pin.sim.loop import LoopParts, simulate
from mbcdr_pin.sim.plant import Plant
from mbcdr_pin.sim.sensors import Encoder

DT = 1e-3


def pendulum2(stiffness=5.0e4, coulomb=0.0, viscous=0.0):
    """1-DOF pendulum (m = 1 kg, l_c = 0.5 m), two antagonistic horizontal cables."""
    winch = {"drum_radius": 0.025, "pitch": 0.0025, "ratio": 1.0, "inertia": 5.0e-4,
             "coulomb": coulomb, "viscous": viscous, "torque_max": 10.0}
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
                   parts=LoopParts(encoder=Encoder(2, cutoff_hz=None)))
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
# docs/paper_corrections.md, items 5 and 6: the printed signs diverge, the corrected law converges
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
# Decoupled winches in closed loop, integrated exactly (eqs. 21-33 corrected, and the PD)
#
# The plant here is the winch alone, I_m q'' = tau - F_v q' + r T, with T held at a known
# tension and tau held over each tick (zero-order hold). Over one tick that ODE is linear
# with constant input, so it is integrated in closed form. The tick H is short (50 kHz),
# so the sampled loop follows the continuous closed loop that the paper's law predicts,
# and the analytic solutions of that closed loop are the reference.
# --------------------------------------------------------------------------------------
H = 2e-5               # tick of the closed-loop checks [s]
F_V = 1e-2             # viscous winch friction [N m s/rad]: F_v / I_m = 20 1/s
T_MID = 155.0          # the mid-range tension of [10, 300] N [N]
SMC = {"lam": 40.0, "K": 4000.0, "beta": 10.0, "phi": 6.0}
E0 = np.array([0.05, -0.03])          # initial winch errors [rad]
S0 = np.array([60.0, -40.0])          # initial sliding variables [rad/s], outside phi


def held_reference(robot, n, amp=(0.3, -0.2), freq=3.0, theta0=0.0):
    """The pendulum held at theta0 (n samples every H) while the winches follow
    q_d = amp sin(2 pi freq t), with its exact rates.

    At theta0 = 0 the two cables are mirror images (W = [w, -w]) and U = 0: the
    mid-range tensions (T_MID, T_MID) satisfy W T = U, so they are the planned ones.
    """
    t = np.arange(n) * H
    w = 2 * math.pi * freq
    a = np.asarray(amp, float)
    q = a * np.sin(w * t)[:, None]
    th = np.array([theta0])
    zero = np.zeros((n, 1))
    return SimpleNamespace(
        t=t, theta=np.full((n, 1), theta0), dtheta=zero, ddtheta=zero,
        rho=robot.winch.rho0 + robot.winch.r * q, drho=np.zeros_like(q),
        ddrho=np.zeros_like(q), q=q, dq=a * w * np.cos(w * t)[:, None],
        ddq=-a * w * w * np.sin(w * t)[:, None],
        U=np.tile(robot.gravity_torque(th), (n, 1)),
        W=np.tile(robot.structure_matrix(th), (n, 1, 1)))


def run_winches(ctrl, ref, q0, dq0, T):
    """Tick ``ctrl`` every H on the winches I_m q'' = tau - F_v q' + r T.

    Returns the errors e = q - q_d and their rates at the ticks (K, m), from the
    reference's own q_d, dq_d. With a = F_v / I_m and b = (tau + r T) / I_m held over a
    tick, q' = b/a + (q'_0 - b/a) exp(-a t) exactly.
    """
    w = ctrl.robot.winch
    a = F_V / w.inertia
    decay = np.exp(-a * H)
    q, dq = np.array(q0, float), np.array(dq0, float)
    Q, DQ = np.empty_like(ref.q), np.empty_like(ref.q)
    for k in range(ref.t.size):
        Q[k], DQ[k] = q, dq
        tau = ctrl.tick(k, ref.t[k], q.copy(), dq.copy())
        v_inf = (tau + w.r * T) / w.inertia / a
        q = q + v_inf * H + (dq - v_inf) * (1.0 - decay) / a
        dq = v_inf + (dq - v_inf) * decay
    return Q - ref.q, DQ - ref.dq


def reaching_solution(t, e0, s0, lam, K, beta, phi):
    r"""e(t), s(t) of :math:`\dot s = -K\,\mathrm{sat}(s/\varphi) - \beta s`,
    :math:`\dot e = s - \lambda e` from :math:`|s_0| > \varphi`, and the time t1 at which
    |s| = phi.

    Outside the layer :math:`s = (s_0 + \sigma K/\beta) e^{-\beta t} - \sigma K/\beta`
    (:math:`\sigma = \mathrm{sign}\,s_0`); inside it :math:`s = \sigma\varphi
    e^{-c(t - t_1)}`, c = K/phi + beta; e is the convolution of s with exp(-lam t).
    """
    sg = math.copysign(1.0, s0)
    a, b = s0 + sg * K / beta, -sg * K / beta
    t1 = math.log((abs(s0) + K / beta) / (phi + K / beta)) / beta

    def e_out(tt):
        return (e0 * np.exp(-lam * tt) + a * (np.exp(-beta * tt) - np.exp(-lam * tt))
                / (lam - beta) + b * (1.0 - np.exp(-lam * tt)) / lam)

    c = K / phi + beta
    e1 = float(e_out(np.array(t1)))
    u = np.maximum(t - t1, 0.0)
    e_in = e1 * np.exp(-lam * u) + sg * phi * (np.exp(-c * u) - np.exp(-lam * u)) / (lam - c)
    s = np.where(t < t1, a * np.exp(-beta * t) + b, sg * phi * np.exp(-c * u))
    return np.where(t < t1, e_out(t), e_in), s, t1


@pytest.mark.slow
def test_smc_closed_loop_is_the_reaching_law():
    # eqs. (26), (28) corrected: with T = T_d the closed loop is s' = -K sat(s/phi) - beta
    # s. Outside the layer V = s^2 / 2 falls at V' = -K |s| - beta s^2 (eq. 31) and s
    # reaches phi by (|s0| - phi) / K; inside it e'' + (lam + c) e' + lam c e = 0, c =
    # K/phi + beta (poles -lam and -c).
    robot = pendulum2(viscous=F_V)
    ref = held_reference(robot, 6001)
    g = SMCGains.uniform(2, **SMC)
    ctrl = SlidingModeController(robot, ref, g, stretch_compensation=False)
    e, de = run_winches(ctrl, ref, ref.q[0] + E0, ref.dq[0] + S0 - g.lam * E0,
                        np.full(2, T_MID))
    np.testing.assert_allclose(ctrl.T_d, T_MID, rtol=1e-9)    # the planned tensions
    s = de + g.lam * e
    t = ref.t
    lam, K, beta, phi = SMC["lam"], SMC["K"], SMC["beta"], SMC["phi"]
    for j in range(2):
        e_an, s_an, t1 = reaching_solution(t, E0[j], S0[j], lam, K, beta, phi)
        outside = np.abs(s[:, j]) > phi
        k1 = int(np.argmin(outside))                      # first tick inside the layer
        assert not outside[k1:].any()                     # and it stays inside
        assert abs(t[k1] - t1) <= 2 * H
        assert t[k1] <= (abs(S0[j]) - phi) / K + H
        V = 0.5 * s[:k1 + 1, j] ** 2
        assert np.all(np.diff(V) < 0.0)                   # eq. (31), every tick
        s_mid = 0.5 * (s[1:k1, j] + s[:k1 - 1, j])
        np.testing.assert_allclose(np.diff(V[:k1]) / H, -K * np.abs(s_mid) - beta * s_mid**2,
                                   rtol=2e-3)
        np.testing.assert_allclose(s[:, j], s_an, atol=2e-3 * abs(S0[j]))
        np.testing.assert_allclose(e[:, j], e_an, atol=1e-2 * abs(E0[j]))
        # on the surface, once the fast pole has died out, e decays at the rate lam
        late = t > 0.05
        slope = np.polyfit(t[late], np.log(np.abs(e[late, j])), 1)[0]
        assert slope == pytest.approx(-lam, rel=1e-2)
    V = 0.5 * np.sum(s * s, axis=1)
    k_all = int(np.argmin(np.all(np.abs(s) > phi, axis=1)))
    assert np.all(np.diff(V[:k_all + 1]) < 0.0)


@pytest.mark.slow
def test_smc_sign_switching_reaches_in_finite_time_and_chatters_by_one_tick():
    # eq. (27): with sign(s), s' = -K sign(s) - beta s reaches s = 0 at
    # t1 = ln(1 + beta |s0| / K) / beta < |s0| / K; the sampled loop then chatters by
    # about K H, and e decays as exp(-lam t) up to that chattering, |s|/lam.
    robot = pendulum2(viscous=F_V)
    ref = held_reference(robot, 4001)
    g = SMCGains.uniform(2, **SMC)
    ctrl = SlidingModeController(robot, ref, g, switching="sign", stretch_compensation=False)
    e, de = run_winches(ctrl, ref, ref.q[0] + E0, ref.dq[0] + S0 - g.lam * E0,
                        np.full(2, T_MID))
    s = de + g.lam * e
    t = ref.t
    lam, K, beta = SMC["lam"], SMC["K"], SMC["beta"]
    for j in range(2):
        t1 = math.log(1.0 + beta * abs(S0[j]) / K) / beta
        k1 = int(np.argmax(np.sign(s[:, j]) != np.sign(S0[j])))   # first crossing
        assert abs(t[k1] - t1) <= 2 * H and t[k1] < abs(S0[j]) / K
        assert np.all(np.diff(0.5 * s[:k1, j] ** 2) < 0.0)
        band = np.abs(s[k1:, j]).max()
        assert 0.1 * K * H < band <= 1.5 * K * H          # it does chatter, by one tick
        decay = e[k1, j] * np.exp(-lam * (t[k1:] - t[k1]))
        assert np.all(np.abs(e[k1:, j] - decay) <= band / lam)


@pytest.mark.parametrize("switching", ["sat", "sign"])
def test_printed_reaching_law_drives_s_away(switching):
    # docs/paper_corrections.md, item 6: the printed signs give
    # s' = 2 lam e' + K sw(s) + beta s. From a small error inside the layer, V = s^2 / 2
    # grows every tick.
    robot = pendulum2(viscous=F_V)
    ref = held_reference(robot, 1001)
    g = SMCGains.uniform(2, **SMC)
    ctrl = SlidingModeController(robot, ref, g, law="paper", switching=switching,
                                 stretch_compensation=False)
    e0 = np.array([0.01, -0.01])
    e, de = run_winches(ctrl, ref, ref.q[0] + e0, ref.dq[0], np.full(2, T_MID))
    V = 0.5 * np.sum((de + g.lam * e) ** 2, axis=1)
    assert np.all(np.diff(V) > 0.0)
    assert V[-1] > 1e4 * V[0]
    assert np.all(np.abs(e[-1]) > 10 * np.abs(e0))


def pd_solution(t, e0, de0, inertia, kp, kd):
    """e(t) of I e'' + kd e' + kp e = 0: c1 exp(p1 t) + c2 exp(p2 t) (distinct roots)."""
    p = np.roots([inertia, kd, kp]).astype(complex)
    c = np.linalg.solve(np.array([[1.0, 1.0], p]), np.array([e0, de0], complex))
    return (c[0] * np.exp(p[0] * t) + c[1] * np.exp(p[1] * t)).real


@pytest.mark.parametrize("gains", ["default", "omega150", "underdamped"])
def test_pd_closed_loop_is_the_second_order_error_ode(gains):
    # With T = T_d and the friction compensated, the PD leaves I_m e'' + kd e' + kp e = 0.
    # Its default gains are critically damped: e = (e0 + (e0' + w e0) t) exp(-w t),
    # w = sqrt(kp / I_m), which never crosses zero from e0, e0' of one sign.
    robot = pendulum2(viscous=F_V)
    ref = held_reference(robot, 2001)
    inertia = robot.winch.inertia
    g = {"default": None, "omega150": default_pd_gains(inertia, omega=150.0),
         "underdamped": PDGains(np.array([11.0, 12.0]), np.array([0.1, 0.2]))}[gains]
    ctrl = PDController(robot, ref, g, stretch_compensation=False)
    de0 = np.array([2.0, -1.0])
    e, _ = run_winches(ctrl, ref, ref.q[0] + E0, ref.dq[0] + de0, np.full(2, T_MID))
    t = ref.t
    for j in range(2):
        kp, kd = ctrl.gains.kp[j], ctrl.gains.kd[j]
        if gains == "underdamped":
            expected = pd_solution(t, E0[j], de0[j], inertia[j], kp, kd)
        else:
            w = 150.0 if gains == "omega150" else math.sqrt(kp / inertia[j])
            expected = (E0[j] + (de0[j] + w * E0[j]) * t) * np.exp(-w * t)
            assert np.all(np.sign(e[:, j]) == np.sign(E0[j]))       # no overshoot
        np.testing.assert_allclose(e[:, j], expected, atol=2e-3 * abs(E0[j]))
    if gains == "underdamped":                            # winch 0 rings: it overshoots
        assert np.any(np.sign(e[:, 0]) != np.sign(E0[0]))


@pytest.mark.parametrize("kind", ["smc", "pd"])
def test_on_the_reference_the_law_is_the_winch_inverse_dynamics(kind):
    # Zero error is invariant: on the reference (e = e' = 0) with T = T_d, the torque
    # must give the winch, I_m q'' = tau - F_s tanh(q'/v_s) - F_v q' + r T (eqs. 10
    # corrected, 11), exactly the reference's acceleration, friction and all.
    robot = pendulum2(coulomb=0.02, viscous=F_V)
    ref = held_reference(robot, 400)
    cls = SlidingModeController if kind == "smc" else PDController
    ctrl = cls(robot, ref, stretch_compensation=False)
    w = robot.winch
    for k in range(0, 400, 7):
        q, dq = ref.q[k], ref.dq[k]
        tau = ctrl.tick(k, ref.t[k], q, dq)
        friction = 0.02 * np.tanh(dq / COULOMB_VELOCITY) + F_V * dq
        ddq = (tau - friction + w.r * T_MID) / w.inertia
        np.testing.assert_allclose(ddq, ref.ddq[k], rtol=0.0, atol=1e-9 * 5e3)


def static_reference(robot, theta0, n=5):
    """The pendulum at rest at theta0: rho, q by the robot's geometry, U its gravity."""
    th = np.array([theta0])
    rho = robot.cable_lengths(th)
    zero = np.zeros((n, robot.n_cables))
    return SimpleNamespace(
        t=np.arange(n) * DT, theta=np.full((n, 1), theta0), dtheta=np.zeros((n, 1)),
        ddtheta=np.zeros((n, 1)), rho=np.tile(rho, (n, 1)), drho=zero, ddrho=zero,
        q=np.tile(robot.winch.angles(rho), (n, 1)), dq=zero, ddq=zero,
        U=np.tile(robot.gravity_torque(th), (n, 1)),
        W=np.tile(robot.structure_matrix(th), (n, 1, 1)))


@pytest.mark.parametrize("kind", ["smc", "pd"])
@pytest.mark.parametrize("compensation", [False, True])
def test_feedforward_minus_r_T_d_holds_a_taut_cable(kind, compensation):
    # The corrected sign of eq. (10): the tension unwinds the drum (I_m q'' = tau - f + r
    # T), so at rest on the reference with T = T_d the law must command tau = -r T_d +
    # f(0) = -r T_d, exactly (Coulomb friction on: f(0) = 0).
    theta0 = 0.3
    robot = pendulum2(coulomb=0.02, viscous=F_V)
    ref = static_reference(robot, theta0)
    cls = SlidingModeController if kind == "smc" else PDController
    ctrl = cls(robot, ref, stretch_compensation=compensation)
    q_d, dq_d, _ = ctrl.desired(2)
    np.testing.assert_array_equal(dq_d, 0.0)
    tau = ctrl.tick(2, 2 * DT, q_d, np.zeros(2)).copy()
    T_d = ctrl.T_d.copy()
    # T_d itself: it balances gravity, m g l_c sin(theta0), and is the mid-range optimum
    # (T_d - c orthogonal to the null space of W; the null space is W's normal).
    W = ref.W[2]
    assert (W @ T_d)[0] == pytest.approx(1.0 * 9.81 * 0.5 * math.sin(theta0), rel=1e-9)
    null = np.array([W[0, 1], -W[0, 0]])
    assert (T_d - T_MID) @ null == pytest.approx(0.0, abs=1e-9)
    assert np.all(T_d > robot.t_min)
    if compensation:
        np.testing.assert_allclose(tau, -robot.winch.r * T_d, rtol=0.0, atol=1e-12)
    else:
        np.testing.assert_array_equal(tau, -robot.winch.r * T_d)
    assert ctrl.tick(3, 3 * DT, q_d, np.zeros(2)) is ctrl.tau   # written into one buffer
    if not compensation:
        return
    # And in the elastic plant: the winches at q_d stretch the cables to T_d, the torque
    # -r T_d holds the drums and T_d holds the pendulum, so nothing moves.
    plant = Plant(robot)
    x0 = plant.pack(np.array([theta0]), np.zeros(1), q_d, np.zeros(2))
    np.testing.assert_allclose(plant.tensions(x0), T_d, rtol=1e-9)
    plant.reset(x0, tau=tau)
    for _ in range(200):                                  # 0.1 s
        plant.step()
    np.testing.assert_allclose(plant.theta, theta0, atol=1e-9)
    np.testing.assert_allclose(plant.q, q_d, atol=1e-9)
    np.testing.assert_allclose(plant.dq, 0.0, atol=1e-6)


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
    np.testing.assert_allclose(ctrl.table("_dq_d", 1, ref.t.size - 1), fd, atol=1e-3)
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


def test_gains_are_sized_by_the_cables_not_the_joints(leg):
    # docs/paper_corrections.md, item 4: q_d and lambda live in winch space (size m), not
    # in joint space (size n): on the leg (n = 3, m = 4) n gains are refused, m accepted
    from mbcdr_pin.plan.gait import gait_trajectory
    from mbcdr_pin.plan.reference import build_reference

    n, m = leg.n_dof, leg.n_cables
    assert (n, m) == (3, 4)
    ref = build_reference(leg, gait_trajectory(leg), np.arange(5) * 1e-3)
    with pytest.raises(ConfigError) as ei:
        SlidingModeController(leg, ref, default_smc_gains(n))
    assert ei.value.key == "controller.lambda"
    with pytest.raises(ConfigError):
        PDController(leg, ref, default_pd_gains(np.full(n, 5e-4)))
    ctrl = SlidingModeController(leg, ref, default_smc_gains(m))
    assert ctrl.s.shape == (m,) and ctrl.q_d.shape == (m,)
    with pytest.raises(ConfigError) as ei:  # the cable file: one per winch, not per joint
        parse_controller(Reader("cables.yaml"), {"lambda": [40.0] * n}, m)
    assert ei.value.key == "controller.lambda"
