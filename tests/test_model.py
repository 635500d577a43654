"""CableRobot against analytic pendulums and finite differences."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import ROOT, SPARE, cable, random_configs, robot_from

from mbcdr_pin.config import drum_rate
from mbcdr_pin.config.resources import example_robot_data_path

G = 9.81


# --------------------------------------------------------------------------------------
# Single pendulum: M = m l_c^2 + I,  N = m g l_c sin(theta)
# --------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def pendulum():
    return robot_from(ROOT / "urdf" / "pendulum.urdf", ["joint"],
                      [cable("c", [1.0, 0.0, 0.5], "link", [0.0, 0.0, -0.8]), SPARE])


@pytest.mark.parametrize("theta,dtheta", [(0.0, 0.0), (0.3, 1.0), (-1.1, -2.0), (2.5, 0.7)])
def test_single_pendulum_dynamics(pendulum, theta, dtheta):
    m, lc, inertia = 1.0, 0.5, 0.02
    M = pendulum.mass_matrix(np.array([theta]))
    N = pendulum.nonlinear_effects(np.array([theta]), np.array([dtheta]))
    assert M[0, 0] == pytest.approx(m * lc**2 + inertia, abs=1e-12)
    assert N[0] == pytest.approx(m * G * lc * math.sin(theta), abs=1e-12)
    U = pendulum.inverse_dynamics(np.array([theta]), np.array([dtheta]), np.array([0.7]))
    assert U[0] == pytest.approx((m * lc**2 + inertia) * 0.7 + m * G * lc * math.sin(theta),
                                 abs=1e-12)


def test_pendulum_two_cables_one_dof():
    # n = 1 with m = 2: the one-pass Jacobian must still be (m, n)
    p2 = robot_from(ROOT / "urdf" / "pendulum.urdf", ["joint"],
                    [cable("a", [1.0, 0.0, 0.5], "link", [0.0, 0.0, -0.8]),
                     cable("b", [-1.0, 0.0, 0.5], "link", [0.0, 0.0, -0.8])])
    d = 0.8
    for theta in (0.0, 0.5):
        s, c = math.sin(theta), math.cos(theta)
        expected = [d * (ax * c + 0.5 * s) / math.hypot(ax - d * s, 0.5 + d * c)
                    for ax in (1.0, -1.0)]
        np.testing.assert_allclose(p2.cable_jacobian(np.array([theta]))[:, 0], expected,
                                   atol=1e-12)


@pytest.mark.parametrize("theta", [-1.2, -0.4, 0.0, 0.35, 1.3])
def test_pendulum_one_cable_analytic(pendulum, theta):
    # B(theta) = d (sin, 0, -cos);  rho^2 = (ax - d s)^2 + (az + d c)^2
    # J_c = -d rho/d theta = d (ax cos + az sin) / rho
    ax, az, d = 1.0, 0.5, 0.8
    s, c = math.sin(theta), math.cos(theta)
    rho = math.hypot(ax - d * s, az + d * c)
    jc = d * (ax * c + az * s) / rho
    th = np.array([theta])
    assert pendulum.cable_lengths(th)[0] == pytest.approx(rho, abs=1e-12)
    assert pendulum.cable_jacobian(th)[0, 0] == pytest.approx(jc, abs=1e-12)
    B = pendulum.attachment_points(th)[0]
    np.testing.assert_allclose(B, [d * s, 0.0, -d * c], atol=1e-12)


# --------------------------------------------------------------------------------------
# Double pendulum (example-robot-data, upright links about x): closed form, to 1e-9
# --------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def double_pendulum():
    urdf = example_robot_data_path(
        "double_pendulum_description/urdf/double_pendulum_simple.urdf")
    return robot_from(urdf, ["joint1", "joint2"],
                      [cable("a", [0.0, 0.3, 0.3], "link2", [0.0, 0.0, 0.2]),
                       cable("b", [0.0, -0.3, 0.3], "link2", [0.0, 0.0, 0.2]),
                       cable("c", [0.0, 0.0, 0.6], "link1", [0.0, 0.0, 0.05])])


def _double_pendulum_closed_form(q, dq):
    m1, m2, l1, lc1, lc2 = 0.2, 0.3, 0.1, 0.05, 0.1
    i1, i2 = 0.000177083, 0.001015625  # Ixx about each CoM
    c2, s2 = math.cos(q[1]), math.sin(q[1])
    M = np.array([
        [i1 + i2 + m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2),
         i2 + m2 * (lc2**2 + l1 * lc2 * c2)],
        [i2 + m2 * (lc2**2 + l1 * lc2 * c2), i2 + m2 * lc2**2]])
    h = -m2 * l1 * lc2 * s2
    coriolis = np.array([h * (2 * dq[0] * dq[1] + dq[1] ** 2), -h * dq[0] ** 2])
    # upright links, z up: V = m1 g lc1 cos q1 + m2 g (l1 cos q1 + lc2 cos q12)
    g1 = -(m1 * lc1 + m2 * l1) * G * math.sin(q[0]) - m2 * lc2 * G * math.sin(q[0] + q[1])
    g2 = -m2 * lc2 * G * math.sin(q[0] + q[1])
    return M, coriolis + np.array([g1, g2])


def test_double_pendulum_closed_form(double_pendulum, rng):
    for _ in range(20):
        q = rng.uniform(-math.pi, math.pi, 2)
        dq = rng.uniform(-3.0, 3.0, 2)
        M_ref, N_ref = _double_pendulum_closed_form(q, dq)
        np.testing.assert_allclose(double_pendulum.mass_matrix(q), M_ref, atol=1e-9)
        np.testing.assert_allclose(double_pendulum.nonlinear_effects(q, dq), N_ref, atol=1e-9)
        st = double_pendulum.update(q, dq)  # the one-pass path gives the same M and N
        np.testing.assert_allclose(st.M, M_ref, atol=1e-9)
        np.testing.assert_allclose(st.N, N_ref, atol=1e-9)


# --------------------------------------------------------------------------------------
# Lower limb: finite differences, power balance, one-pass consistency
# --------------------------------------------------------------------------------------
def test_cable_jacobian_finite_differences(leg, rng):
    h = 1e-6
    for theta in random_configs(leg, rng, 50):
        J = leg.cable_jacobian(theta)
        J_fd = np.zeros_like(J)
        for k in range(leg.n_dof):
            e = np.zeros(leg.n_dof)
            e[k] = h
            J_fd[:, k] = -(leg.cable_lengths(theta + e) - leg.cable_lengths(theta - e)) / (2 * h)
        err = np.linalg.norm(J - J_fd) / np.linalg.norm(J_fd)
        assert err < 1e-6


def test_jacobian_derivative_finite_differences(leg, rng):
    h = 1e-6
    for theta in random_configs(leg, rng, 20):
        dtheta = rng.uniform(-3.0, 3.0, leg.n_dof)
        dJ_fd = (leg.cable_jacobian(theta + h * dtheta) - leg.cable_jacobian(theta - h * dtheta)) \
            / (2 * h)
        expected = dJ_fd @ dtheta
        got = leg.jacobian_derivative_times_velocity(theta, dtheta)
        np.testing.assert_allclose(got, expected, rtol=1e-5, atol=1e-7)
        # and the second derivative of rho along a straight joint path
        rho = [leg.cable_lengths(theta + s * h * 100 * dtheta) for s in (-1, 0, 1)]
        ddrho_fd = (rho[0] - 2 * rho[1] + rho[2]) / (h * 100) ** 2
        np.testing.assert_allclose(-got, ddrho_fd, rtol=1e-3, atol=1e-5)


def test_power_balance(leg, rng):
    # U^T dtheta = -T^T drho, with drho from finite differences of the lengths
    h = 1e-6
    for theta in random_configs(leg, rng, 20):
        dtheta = rng.uniform(-2.0, 2.0, leg.n_dof)
        T = rng.uniform(10.0, 300.0, leg.n_cables)
        U = leg.structure_matrix(theta) @ T
        drho = (leg.cable_lengths(theta + h * dtheta) - leg.cable_lengths(theta - h * dtheta)) \
            / (2 * h)
        assert U @ dtheta == pytest.approx(-(T @ drho), rel=1e-6, abs=1e-8)


def test_structure_matrix_is_the_transposed_jacobian(leg, rng):
    """docs/paper_corrections.md, item 3 (eq. 20 reads J_c T = U): U = J_c^T T = W T,
    checked against Pinocchio's RNEA with the cable forces T_j u_j applied at B_j as
    external forces."""
    import pinocchio as pin

    model, data = leg.model, leg.data
    zero = np.zeros(leg.n_dof)
    for theta in random_configs(leg, rng, 10):
        T = rng.uniform(10.0, 300.0, leg.n_cables)
        B = leg.attachment_points(theta)
        u = leg.cable_directions(theta)
        pin.forwardKinematics(model, data, theta)
        fext = [pin.Force.Zero() for _ in range(model.njoints)]
        for j in range(leg.n_cables):
            i = int(leg.cable_joints[j])
            R, p = data.oMi[i].rotation, data.oMi[i].translation
            f = R.T @ (T[j] * u[j])
            fext[i] += pin.Force(f, np.cross(R.T @ (B[j] - p), f))
        g = pin.rnea(model, data, theta, zero, zero)
        U = g - pin.rnea(model, data, theta, zero, zero, fext)
        W = leg.structure_matrix(theta)
        assert W.shape == (leg.n_dof, leg.n_cables)
        np.testing.assert_allclose(W @ T, U, rtol=1e-10, atol=1e-9)


def test_one_pass_matches_plain_api(leg, rng):
    for theta in random_configs(leg, rng, 10):
        dtheta = rng.uniform(-2.0, 2.0, leg.n_dof)
        st = leg.update(theta, dtheta)
        rho, J, M, N = st.rho.copy(), st.J_c.copy(), st.M.copy(), st.N.copy()
        np.testing.assert_allclose(rho, leg.cable_lengths(theta), atol=1e-14)
        np.testing.assert_allclose(J, leg.cable_jacobian(theta), atol=1e-14)
        np.testing.assert_allclose(M, leg.mass_matrix(theta), atol=1e-12)
        np.testing.assert_allclose(M, M.T, atol=0.0)
        assert np.all(np.linalg.eigvalsh(M) > 0.0)
        np.testing.assert_allclose(N, leg.nonlinear_effects(theta, dtheta), atol=1e-12)
        ddtheta = rng.uniform(-5.0, 5.0, leg.n_dof)
        np.testing.assert_allclose(leg.inverse_dynamics(theta, dtheta, ddtheta),
                                   M @ ddtheta + N, atol=1e-10)


def test_cable_directions_and_anchors(leg, rng):
    for theta in random_configs(leg, rng, 5):
        B = leg.attachment_points(theta)
        u = leg.cable_directions(theta)
        rho = leg.cable_lengths(theta)
        np.testing.assert_allclose(B + rho[:, None] * u, leg.anchors, atol=1e-12)


# --------------------------------------------------------------------------------------
# Winch model: eqs. (3), (4) corrected, (7)-(9)
# --------------------------------------------------------------------------------------
def helix_length_per_radian(e: float, p: float, turns: int = 10,
                            samples: int = 200_001) -> float:
    """Arc length of a sampled helix of radius e and pitch p, per radian of drum turn."""
    phi = np.linspace(0.0, turns * 2 * math.pi, samples)
    helix = np.stack([e * np.cos(phi), e * np.sin(phi), p * phi / (2 * math.pi)], axis=1)
    return float(np.sum(np.linalg.norm(np.diff(helix, axis=0), axis=1)) / phi[-1])


def test_drum_rate_matches_sampled_helix():
    # docs/paper_corrections.md, item 1: r = kappa sqrt(e^2 + (p / 2 pi)^2), not
    # sqrt(e^2 + p^2 / 2 pi).
    e, p, kappa = 0.025, 0.003, 0.5
    length_per_rad = helix_length_per_radian(e, p)
    assert drum_rate(e, p, kappa) == pytest.approx(kappa * length_per_rad, rel=1e-8)
    paper = kappa * math.sqrt(e**2 + p**2 / (2 * math.pi))  # eq. (4) as printed
    assert abs(paper - kappa * length_per_rad) > 1e-4 * kappa * length_per_rad


def anchor_in_world(robot, j: int) -> np.ndarray:
    """A_j from the cable file: its point, plus the origin of its ``relative_to`` frame
    at the home posture."""
    spec = robot.config.cables[j].anchor
    origin = np.zeros(3) if spec.relative_to is None else \
        robot.frame_position(spec.relative_to, robot.home)
    return origin + np.asarray(spec.point, float)


def cable_distance(robot, j: int, theta: np.ndarray) -> float:
    """|A_j - B_j(theta)| from the attachment frame's world position (eq. 2)."""
    name = robot.cable_names[j]
    return float(np.linalg.norm(anchor_in_world(robot, j)
                                - robot.frame_position(f"cable:{name}", theta)))


def test_winch_drum_rate_and_zero_are_the_geometry(leg):
    # r_j: the cable paid out per motor radian, the helix's arc length times kappa
    # (docs/paper_corrections.md, item 1); rho0_j: the cable's length at the home posture,
    # where q = 0.
    w = leg.winch
    for j, cab in enumerate(leg.config.cables):
        d = cab.winch
        assert w.r[j] == pytest.approx(
            d.ratio * helix_length_per_radian(d.drum_radius, d.pitch), rel=1e-8)
        assert w.rho0[j] == pytest.approx(cable_distance(leg, j, leg.home), abs=1e-12)
    # the motors can hold every cable at t_max through the drum (docs/paper_corrections.md, item 7)
    assert np.all(leg.t_max * w.r <= w.torque_max)


def test_winch_angles_pay_out_the_geometric_length(leg, rng):
    # eq. (7) inverted by eq. (3): the angle of a posture pays out exactly the distance
    # from the anchor to the attachment point, and its rates and accelerations (eqs. 8,
    # 9) are the time derivatives of that angle along a joint path (finite differences).
    w = leg.winch
    for theta in random_configs(leg, rng, 10):
        q = w.angles(leg.cable_lengths(theta))
        paid = w.rho0 + w.r * q                  # a positive q pays cable out (eq. 3)
        expected = [cable_distance(leg, j, theta) for j in range(leg.n_cables)]
        np.testing.assert_allclose(paid, expected, atol=1e-12)
        np.testing.assert_allclose(w.paid_out(q), expected, atol=1e-12)
        dtheta = rng.uniform(-2.0, 2.0, leg.n_dof)
        h = 1e-4

        def q_at(s, theta=theta, dtheta=dtheta):
            return w.angles(leg.cable_lengths(theta + s * dtheta))  # theta(s) = theta + s v

        dq = w.rates(leg.cable_rates(theta, dtheta))
        np.testing.assert_allclose(dq, (q_at(h) - q_at(-h)) / (2 * h),
                                   rtol=1e-6, atol=1e-6)
        ddq = w.accelerations(-leg.jacobian_derivative_times_velocity(theta, dtheta))
        np.testing.assert_allclose(ddq, (q_at(h) - 2 * q_at(0.0) + q_at(-h)) / h**2,
                                   rtol=1e-4, atol=1e-3)


def test_summary_mentions_every_joint_and_cable(leg):
    text = leg.summary()
    for name in leg.joint_names + leg.cable_names:
        assert name in text
