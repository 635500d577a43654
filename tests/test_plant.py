"""The plant (elastic one-way cables, winches, leg) and the encoders: physics, not shapes.

The energy tests are the proof of the eq. (10) sign decision (mbcdr_pin/plant.py): with
the motor off (a constant torque, whose potential -tau^T q is included), no damping and
no friction, the total energy is conserved; with the paper's printed sign it is not.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import ROOT, WINCH, cable, robot_from

from mbcdr_pin.exceptions import ConfigError
from mbcdr_pin.model.winch import COULOMB_VELOCITY
from mbcdr_pin.sim.plant import Plant, static_pretension
from mbcdr_pin.sim.sensors import Encoder, RateFilter
from mbcdr_pin.tension import TensionSolver

K_CABLE = 5.0e4
R = math.sqrt(WINCH["drum_radius"] ** 2 + (WINCH["pitch"] / (2 * math.pi)) ** 2)


# --------------------------------------------------------------------------------------
# Fixtures
# --------------------------------------------------------------------------------------
def pendulum2(**over):
    """The 1-DOF pendulum (m = 1 kg, l_c = 0.5 m) with two antagonistic horizontal cables
    attached 0.8 m down the link, anchored 1 m to either side."""
    return robot_from(ROOT / "urdf" / "pendulum.urdf", ["joint"],
                      [cable("left", [-1.0, 0.0, -0.8], "link", [0.0, 0.0, -0.8], **over),
                       cable("right", [1.0, 0.0, -0.8], "link", [0.0, 0.0, -0.8], **over)])


@pytest.fixture(scope="module")
def pend():
    return pendulum2()


# A fixed four-cable layout for the lower limb (anchors relative to the hip, points in the
# link frames), so that the leg's energy test does not depend on the shipped cables.yaml.
# Under constant motor torques each cable pulls with a constant force; for this layout the
# hanging leg is then a stable equilibrium (not for every layout: constant forces can
# destabilise a posture that gravity alone would hold).
_LEG_CABLES = [
    ("thigh_front", [0.5, 0.0, 0.3], "thigh", [0.06, 0.0, -0.25]),
    ("shank_back", [-0.5, 0.0, 0.2], "shank", [-0.05, 0.0, -0.2]),
    ("foot_front", [0.6, 0.0, -0.7], "foot", [0.15, 0.0, -0.03]),
    ("foot_back", [-0.4, 0.0, -0.1], "foot", [-0.05, 0.0, -0.05]),
]


def leg_fixed_layout():
    cables = []
    for name, anchor, link, point in _LEG_CABLES:
        c = cable(name, [0, 0, 0], link, point)
        c["anchor"] = {"relative_to": "hip", "point": anchor}
        c["bounds"] = {"t_min": 10.0, "t_max": 300.0}
        cables.append(c)
    # the swing passes the knee's extension limit: its end stop (a damper) is off here, so
    # that the energy is conserved (tests/test_passive.py checks the stops' energy)
    return robot_from(ROOT / "urdf" / "lower_limb.urdf", ["hip", "knee", "ankle"], cables,
                      joints_passive={"end_stops": False})


def run_energy(robot, theta0, dtheta0, T0, *, duration=5.0, winch_law="corrected",
               dt=None, integrator="verlet", every=5):
    """Motor at the constant torque -r T0 (T0: the tensions it holds at the start); cables
    stretched by T0/k at theta0, winch rates matching the joint rates (no cable rate).

    Returns (relative drift, peak kinetic energy [J], min tension [N]); the drift is
    max_t |E(t) - E(0)| divided by the peak of the kinetic energy (leg + winches), the
    energy that the motion exchanges (not an arbitrary potential offset).
    """
    kw = {} if dt is None else {"dt": dt}
    p = Plant(robot, damping=0.0, coulomb=0.0, viscous=0.0, winch_law=winch_law,
              integrator=integrator, **kw)
    rho = robot.cable_lengths(theta0)
    J = robot.cable_jacobian(theta0)
    q0 = (rho - T0 / p.k - p.rho0) / p.r
    dq0 = -(J @ dtheta0) / p.r
    tau = -p.r * T0
    p.reset(p.pack(theta0, dtheta0, q0, dq0), tau=tau)
    e0 = p.energy(p.x, tau)
    drift, kmax, tmin = 0.0, 0.0, np.inf
    steps = int(round(duration / p.dt))
    with np.errstate(all="ignore"):
        for i in range(steps):
            p.step()
            if i % every == 0:
                x = p.x
                terms = p.energy_terms(x, tau)
                e = sum(terms.values())
                if not math.isfinite(e):
                    return math.inf, kmax, tmin
                drift = max(drift, abs(e - e0))
                kmax = max(kmax, terms["chain_kinetic"] + terms["winch_kinetic"])
                tmin = min(tmin, float(p.tensions(x).min()))
    return drift / kmax, kmax, tmin


# --------------------------------------------------------------------------------------
# Energy: the proof of the eq. (10) sign decision
# --------------------------------------------------------------------------------------
@pytest.mark.slow
def test_energy_conserved_pendulum(pend):
    rel, kmax, tmin = run_energy(pend, np.array([0.3]), np.zeros(1), np.array([50.0, 50.0]))
    assert kmax > 0.2          # it swings: m g l_c (1 - cos 0.3) = 0.22 J at the bottom
    assert tmin > 10.0         # both cables stay taut: the elastic path is exercised
    assert rel < 1e-4, f"relative energy drift {rel:.2e}"


@pytest.mark.slow
def test_energy_conserved_leg():
    leg = leg_fixed_layout()
    theta0 = np.zeros(3)
    solver = TensionSolver(3, 4, leg.t_min, leg.t_max, method="auto", objective="min_norm")
    T0 = solver.solve(leg.cable_jacobian(theta0).T.copy(), leg.gravity_torque(theta0)).T
    rel, kmax, tmin = run_energy(leg, theta0, 0.3 * np.array([1.0, -1.0, 1.0]), T0)
    assert kmax > 0.1 and tmin > 0.0
    assert rel < 1e-4, f"relative energy drift {rel:.2e}"


def test_energy_not_conserved_with_paper_sign(pend):
    # The paper's eq. (10) as printed, I q'' = tau - f - R T: the tension winds the drum
    # in, the stretch grows, and energy is created at the rate 2 T^T R dq.
    rel, _, _ = run_energy(pend, np.array([0.3]), np.zeros(1), np.array([50.0, 50.0]),
                           duration=0.5, winch_law="paper")
    assert rel > 1.0


@pytest.mark.slow
def test_verlet_is_second_order(pend):
    # Same swing at h and h/2 against an RK4 reference at 10 us: error ratio ~ 4.
    def final(integrator, dt):
        p = Plant(pend, dt=dt, integrator=integrator, damping=0.0, coulomb=0.0, viscous=0.0)
        T0 = np.array([50.0, 50.0])
        q0 = (pend.cable_lengths(np.array([0.3])) - T0 / p.k - p.rho0) / p.r
        p.reset(p.pack([0.3], [0.0], q0, [0.0, 0.0]), tau=-p.r * T0)
        for _ in range(int(round(0.2 / dt))):
            p.step()
        return p.x.copy()

    ref = final("rk4", 1e-5)
    e1 = np.abs(final("verlet", 5e-4) - ref)[0]
    e2 = np.abs(final("verlet", 2.5e-4) - ref)[0]
    assert 3.0 < e1 / e2 < 5.0          # measured 3.73 (3.95 at the next halving)


# --------------------------------------------------------------------------------------
# Cable law, winch law, leg law
# --------------------------------------------------------------------------------------
def test_one_way_cable_law():
    robot = pendulum2(cable={"stiffness": K_CABLE, "damping": 100.0})
    p = Plant(robot)
    th = np.array([0.2])
    rho = robot.cable_lengths(th)
    J = robot.cable_jacobian(th)
    # Cable 0 stretched by 1 mm and lengthening (rate +0.01 m/s): k d + c d'.
    # Cable 1 stretched by 1 mm but shortening fast (rate -1 m/s): max(0, .) = 0.
    dth = np.array([0.0])
    q = (rho - 1e-3 - p.rho0) / p.r
    dq = np.array([-0.01, 1.0]) / p.r
    T = p.tensions(p.pack(th, dth, q, dq))
    assert T[0] == pytest.approx(K_CABLE * 1e-3 + 100.0 * 0.01, rel=1e-9)
    assert T[1] == 0.0
    # A slack cable (stretch -1 mm) does not push, even when its damper would pull.
    q = (rho + 1e-3 - p.rho0) / p.r
    T = p.tensions(p.pack(th, dth, q, -np.array([1.0, 1.0]) / p.r))
    np.testing.assert_array_equal(T, [0.0, 0.0])
    # The rate includes the joint motion: rate = -J_c dtheta - r dq.
    q = (rho - 1e-3 - p.rho0) / p.r
    dth = np.array([0.5])
    T = p.tensions(p.pack(th, dth, q, np.zeros(2)))
    np.testing.assert_allclose(T, K_CABLE * 1e-3 + 100.0 * (-(J @ dth)), rtol=1e-9)


def test_holding_a_cable_takes_negative_torque(pend):
    # Corrected eq. (10): I q'' = tau - f + R T. At rest with tension T0 and tau = -r T0,
    # the winch does not accelerate; with the paper's sign it accelerates by -2 r T0 / I.
    th = np.array([0.0])
    T0 = np.array([40.0, 40.0])
    for law, expected in (("corrected", 0.0), ("paper", -2 * R * 40.0 / WINCH["inertia"])):
        p = Plant(pend, winch_law=law, damping=0.0)
        q = (pend.cable_lengths(th) - T0 / p.k - p.rho0) / p.r
        dx = p.derivative(p.pack(th, [0.0], q, [0.0, 0.0]), tau=-p.r * T0)
        np.testing.assert_allclose(dx[2 + 2:], expected, atol=1e-6)


def test_leg_dynamics_is_eq18(pend):
    # ddtheta = M^-1 (J_c^T T + tau_ext - N), with N from Pinocchio.
    tau_ext = np.array([0.7])
    p = Plant(pend, tau_ext=lambda t: tau_ext, damping=0.0)
    th, dth = np.array([0.4]), np.array([-1.3])
    q = (pend.cable_lengths(th) - np.array([2e-3, 1e-3]) - p.rho0) / p.r
    x = p.pack(th, dth, q, np.array([3.0, -2.0]))
    T = p.tensions(x)
    M = pend.mass_matrix(th)
    N = pend.nonlinear_effects(th, dth)
    J = pend.cable_jacobian(th)
    expected = np.linalg.solve(M, J.T @ T + tau_ext - N)
    dx = p.derivative(x, tau=np.zeros(2))
    np.testing.assert_allclose(dx[0], dth, atol=0)
    np.testing.assert_allclose(dx[1], expected, rtol=1e-10)
    # and the winch: I q'' = tau - f(dq) + r T, f = 0 here
    np.testing.assert_allclose(dx[4:], (p.r * T) / p.inertia, rtol=1e-10)


def test_winch_is_second_order_eq18(pend):
    """docs/paper_corrections.md, item 2: eq. (18) reads I_m q' where eq. (10) has I_m q''.
    The winch is a double integrator: with slack cables and no friction, a constant torque gives
    q(t) = q0 + tau t^2 / (2 I_m) (a first-order I_m q' = tau would give q0 + tau t / I_m).
    """
    p = Plant(pend, damping=0.0, coulomb=0.0, viscous=0.0)
    th = np.array([0.0])
    q0 = (pend.cable_lengths(th) - p.rho0) / p.r + 1.0  # 25 mm paid out: both cables slack
    x0 = p.pack(th, [0.0], q0, [0.0, 0.0])
    dx = p.derivative(x0, tau=np.array([0.01, -0.02]))
    np.testing.assert_allclose(dx[2:4], 0.0, atol=0)  # q' is the state's rate, not tau/I
    np.testing.assert_allclose(dx[4:], np.array([0.01, -0.02]) / p.inertia, rtol=1e-12)
    p.reset(x0)
    tau = np.array([-0.002, -0.003])  # reels in by less than the 25 mm slack in 0.1 s
    p.set_torque(tau)
    steps = 200
    for _ in range(steps):
        p.step()
    t = steps * p.dt
    np.testing.assert_allclose(p.q, q0 + 0.5 * tau / p.inertia * t**2, rtol=1e-9)
    assert np.all(p.tensions(p.x) == 0.0)


def test_smoothed_coulomb_friction(pend):
    fs, fv = 0.02, 0.001
    p = Plant(pend, coulomb=fs, viscous=fv, damping=0.0)
    th = np.array([0.0])
    q = (pend.cable_lengths(th) + 0.01 - p.rho0) / p.r       # both slack: T = 0
    for dq in (-5.0, -0.05, 0.0, 0.05, 5.0):
        dx = p.derivative(p.pack(th, [0.0], q, [dq, dq]), tau=np.zeros(2))
        f = fs * math.tanh(dq / COULOMB_VELOCITY) + fv * dq
        np.testing.assert_allclose(dx[4:], -f / p.inertia, rtol=1e-12, atol=1e-15)
    # Far from zero speed it is Coulomb + viscous (eq. 11) to 1e-12.
    dx = p.derivative(p.pack(th, [0.0], q, [5.0, -5.0]), tau=np.zeros(2))
    np.testing.assert_allclose(dx[4:] * p.inertia, [-(fs + fv * 5), fs + fv * 5], rtol=1e-12)


def test_torque_saturates(pend):
    p = Plant(pend)
    p.reset(p.pack([0.0], [0.0], [0.0, 0.0], [0.0, 0.0]))
    out = p.set_torque(np.array([25.0, -3.0]))
    np.testing.assert_array_equal(out, [10.0, -3.0])
    out = p.set_torque(np.array([-11.0, 0.5]))
    np.testing.assert_array_equal(out, [-10.0, 0.5])


def test_torque_change_between_steps_is_exact(pend):
    # The cached Verlet acceleration is corrected for a new torque exactly.
    p = Plant(pend, damping=0.0)
    th = np.array([0.1])
    q = (pend.cable_lengths(th) - 1e-3 - p.rho0) / p.r
    x = p.pack(th, [0.2], q, [1.0, -1.0])
    p.reset(x, tau=np.array([-1.0, -1.0]))
    p.set_torque(np.array([-2.0, 0.5]))
    fresh = Plant(pend, damping=0.0)
    fresh.reset(x, tau=np.array([-2.0, 0.5]))
    np.testing.assert_allclose(p._acc, fresh._acc, rtol=1e-13, atol=1e-12)


def test_observe_matches_tensions(pend):
    p = Plant(pend)
    th = np.array([0.25])
    q = (pend.cable_lengths(th) - np.array([1e-3, 2e-3]) - p.rho0) / p.r
    p.reset(p.pack(th, [0.3], q, [0.5, -0.5]), tau=-p.r * np.array([50.0, 100.0]))
    for _ in range(7):
        p.step()
        T, B, _ = p.observe()
        np.testing.assert_allclose(T, p.tensions(p.x), rtol=1e-12)
        np.testing.assert_allclose(B, pend.attachment_points(p.theta), atol=1e-14)


def test_scaled_robot_scales_mass_and_gravity(pend):
    heavy = pend.scaled(1.2)
    th = np.array([0.7])
    np.testing.assert_allclose(heavy.mass_matrix(th), 1.2 * pend.mass_matrix(th), rtol=1e-12)
    np.testing.assert_allclose(heavy.gravity_torque(th), 1.2 * pend.gravity_torque(th),
                               rtol=1e-12)
    np.testing.assert_allclose(heavy.cable_jacobian(th), pend.cable_jacobian(th), rtol=0)
    assert pend.mass_matrix(th)[0, 0] == pytest.approx(0.27, abs=1e-12)   # untouched
    with pytest.raises(ConfigError):
        pend.scaled(-1.0)


def test_static_pretension_is_an_equilibrium(pend):
    th = np.array([0.3])
    q0, T0, status = static_pretension(pend, th)
    assert status == "optimal"
    p = Plant(pend)
    x = p.pack(th, [0.0], q0, [0.0, 0.0])
    np.testing.assert_allclose(p.tensions(x), T0, rtol=1e-9)
    dx = p.derivative(x, tau=-p.r * T0)
    np.testing.assert_allclose(dx, 0.0, atol=1e-9)


def test_bad_plant_arguments(pend):
    with pytest.raises(ConfigError) as ei:
        Plant(pend, dt=-1e-3)
    assert ei.value.key == "simulation.dt_plant"
    with pytest.raises(ConfigError) as ei:
        Plant(pend, integrator="leapfrog")
    assert ei.value.key == "simulation.integrator"


# --------------------------------------------------------------------------------------
# Encoders
# --------------------------------------------------------------------------------------
def test_encoder_quantises_and_adds_seeded_noise():
    enc = Encoder(4, resolution=4096)
    step = 2 * math.pi / 4096
    q = np.array([0.1, -0.2, 1.234567, 3.0])
    enc.reset(q, 1e-3)
    qm, _ = enc.measure(q)
    np.testing.assert_allclose(qm / step, np.rint(q / step), atol=1e-9)
    assert np.max(np.abs(qm - q)) <= step / 2 + 1e-15

    noisy = Encoder(1, noise_std=1e-3, seed=7, cutoff_hz=None)
    noisy.reset(np.zeros(1), 1e-3)
    samples = np.array([noisy.measure(np.zeros(1))[0][0] for _ in range(4001)][1:])
    assert np.std(samples) == pytest.approx(1e-3, rel=0.05)
    again = Encoder(1, noise_std=1e-3, seed=7, cutoff_hz=None)
    again.reset(np.zeros(1), 1e-3)
    assert [again.measure(np.zeros(1))[0][0] for _ in range(4001)][1:] == list(samples)


def test_encoder_rate_is_filtered_difference_of_readings():
    dt, fc = 1e-3, 100.0
    enc = Encoder(1, cutoff_hz=fc)
    enc.reset(np.zeros(1), dt)
    assert enc.measure(np.zeros(1))[1][0] == 0.0        # the first call: the reset values
    alpha = 1 - math.exp(-2 * math.pi * fc * dt)
    v_hat, prev = 0.0, 0.0
    for k in range(1, 200):
        q = np.array([0.5 * (k * dt) ** 2 * 40.0])        # constant acceleration 40
        _, dq = enc.measure(q)
        v_hat += alpha * ((q[0] - prev) / dt - v_hat)
        prev = q[0]
        assert dq[0] == pytest.approx(v_hat, rel=1e-12, abs=1e-12)
    # Its lag: for a ramp of rate 40 t, the estimate trails by about 40 (dt/2 + 1/alpha')
    t = 199 * dt
    assert 40 * t - dq[0] == pytest.approx(40 * (dt / 2 + dt * (1 - alpha) / alpha), rel=1e-3)


def test_matched_rate_filter_removes_the_lag_bias():
    # Filtering q and q_d alike: the error rate of two identical signals is exactly zero,
    # whatever their acceleration (the unmatched error would be ddq * lag).
    dt = 1e-3
    a, b = RateFilter(1, dt, 250.0), RateFilter(1, dt, 250.0)
    a.reset(np.zeros(1), np.zeros(1))
    b.reset(np.zeros(1), np.zeros(1))
    for k in range(1, 100):
        x = np.array([np.sin(30 * k * dt) * 2.0])
        assert a.update(x)[0] - b.update(x)[0] == 0.0


def test_encoder_bad_settings():
    with pytest.raises(ConfigError) as ei:
        Encoder(4, resolution=0)
    assert ei.value.key == "simulation.encoder.resolution"
    with pytest.raises(ConfigError) as ei:
        Encoder(4, noise_std=-1.0)
    assert ei.value.key == "simulation.encoder.noise_std"
    with pytest.raises(ConfigError) as ei:
        Encoder(4, cutoff_hz=0.0)
    assert ei.value.key == "simulation.encoder.cutoff_hz"
