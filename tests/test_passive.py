"""The passive joints (end stops, joint damping, the leg's elastic moments): physics checked
against closed forms, hand-computed numbers, an energy balance and the equation of motion.

Every expected number here is computed outside the code under test: the contact's closed
forms from the linear spring-damper, the leg's moments by hand from the published
coefficients (docs/passive_joints.md), the energies from Pinocchio directly.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import problems
import pytest
from conftest import ROOT

from mbcdr_pin.config import load_yaml, parse_config
from mbcdr_pin.exceptions import ConfigError
from mbcdr_pin.model.robot import CableRobot
from mbcdr_pin.plan.reference import build_reference
from mbcdr_pin.sim.plant import Plant

MODELS = ROOT / "tests" / "models"


def robot_with(yaml_name: str, passive: dict | None = None, **top) -> CableRobot:
    """A model of tests/models (or the shipped files) with its joints_passive section
    replaced by ``passive`` (None: the file's own)."""
    path = (MODELS / yaml_name) if (MODELS / yaml_name).is_file() else ROOT / yaml_name
    raw = dict(load_yaml(path))
    if passive is not None:
        raw["joints_passive"] = passive
    raw.update(top)
    return CableRobot.from_config(parse_config(raw, path))


def free_plant(robot: CableRobot, **kw) -> Plant:
    """A plant with every cable broken: the chain moves under gravity and its passive
    moments alone."""
    p = Plant(robot, **kw)
    for j in range(robot.n_cables):
        p.set_cable_broken(j)
    return p


def inertia_1dof(robot: CableRobot) -> float:
    """The pendulum's inertia about its joint, from Pinocchio's CRBA (constant for n = 1)."""
    return float(pin.crba(robot.model, robot.model.createData(), robot.home)[0, 0])


# --------------------------------------------------------------------------------------
# A pendulum swinging onto its end stop: the linear spring-damper contact
# --------------------------------------------------------------------------------------
def _swing_into_stop(robot: CableRobot, v0: float, dt: float = 2e-6
                     ) -> tuple[float, float]:
    """(largest penetration [rad], speed when it leaves the stop [rad/s]) of the swing
    that reaches the upper stop at speed v0."""
    p = free_plant(robot, dt=dt)
    upper = float(robot.upper[0])
    th0 = upper - 1e-3
    p.reset(p.pack([th0], [v0], np.zeros(3), np.zeros(3)))
    peak = 0.0
    for _ in range(int(1.0 / dt)):
        p.step()
        th, dth = float(p.theta[0]), float(p.dtheta[0])
        peak = max(peak, th - upper)
        if th < upper - 1e-4 and dth < 0:
            return peak, dth
    raise AssertionError("the pendulum never left the stop")


@pytest.fixture(scope="module")
def pendulum_flat():
    """pendulum_3c with gravity along its joint axis: no gravity torque, so the contact is
    the linear spring-damper of the stop alone (transition 1e-6 rad: negligible)."""
    return lambda passive: robot_with("pendulum_3c.yaml", passive, gravity=[0.0, -9.81, 0.0])


def test_undamped_stop_penetration_from_energy(pendulum_flat):
    k, v0 = 2000.0, 1.5
    robot = pendulum_flat({"stiffness": k, "damping": 0.0, "transition": 1e-6})
    I = inertia_1dof(robot)
    peak, v_out = _swing_into_stop(robot, v0)
    # 1/2 I v0^2 = 1/2 k d^2  ->  d = v0 sqrt(I / k); elastic: leaves at -v0
    assert peak == pytest.approx(v0 * math.sqrt(I / k), rel=2e-3)
    assert v_out == pytest.approx(-v0, rel=2e-3)


def test_damped_stop_rebound_matches_restitution(pendulum_flat):
    k, zeta, v0 = 2000.0, 0.3, 1.5
    I = inertia_1dof(pendulum_flat({}))
    c = 2.0 * zeta * math.sqrt(k * I)
    robot = pendulum_flat({"stiffness": k, "damping": c, "transition": 1e-6})
    peak, v_out = _swing_into_stop(robot, v0)
    # I d'' + c d' + k d = 0, d(0) = 0, d'(0) = v0: d = v0/wd e^(-zeta w t) sin(wd t);
    # the contact ends at t = pi/wd with d' = -v0 exp(-zeta pi / sqrt(1 - zeta^2));
    # the peak at wd t = arccos(zeta): d = v0/w exp(-zeta arccos(zeta) / sqrt(1-zeta^2))
    w = math.sqrt(k / I)
    s = math.sqrt(1.0 - zeta * zeta)
    assert v_out == pytest.approx(-v0 * math.exp(-zeta * math.pi / s), rel=3e-3)
    assert peak == pytest.approx(v0 / w * math.exp(-zeta * math.acos(zeta) / s), rel=3e-3)


def test_stop_is_zero_inside_the_limits_and_smooth(pendulum_flat):
    robot = pendulum_flat({"stiffness": 1000.0, "damping": 0.0, "transition": 0.02})
    pj = robot.passive
    up = float(robot.upper[0])
    for th in np.linspace(robot.lower[0], up, 7):
        assert pj.torque(np.array([th]), np.array([0.7]))[0] == 0.0
    # half way through the transition: s(1/2) = 1/8 (10 - 7.5 + 1.5) = 1/2
    assert pj.torque(np.array([up + 0.01]), np.zeros(1))[0] == pytest.approx(-0.5 * 1000 * 0.01)
    # beyond it: the linear spring, -k d
    assert pj.torque(np.array([up + 0.05]), np.zeros(1))[0] == pytest.approx(-1000 * 0.05)
    # the stiffness d tau/d theta is continuous at both ends of the transition
    h = 1e-7
    for at, slope in ((up, 0.0), (up + 0.02, -1000.0)):
        lo = (pj.torque(np.array([at]), np.zeros(1))[0]
              - pj.torque(np.array([at - h]), np.zeros(1))[0]) / h
        hi = (pj.torque(np.array([at + h]), np.zeros(1))[0]
              - pj.torque(np.array([at]), np.zeros(1))[0]) / h
        assert lo == pytest.approx(slope, abs=1e-2) and hi == pytest.approx(slope, abs=1e-2)


# --------------------------------------------------------------------------------------
# The leg's passive elastic moments (Riener and Edrich 1999) at tabulated angles
# --------------------------------------------------------------------------------------
# Computed by hand from the published coefficients (docs/passive_joints.md), in the
# paper's degrees, ankle plantarflexion positive (phi_A = -dorsiflexion), then mapped to
# our signs (tau_hip = M_H, tau_knee = M_K, tau_ankle = -M_A). For hip 20, knee 40,
# dorsiflexion 10 (phi_A = -10):
#   M_H = exp(1.4655 - 0.136 - 1.5) - exp(1.3403 - 0.904 + 0.61) + 8.072
#       = 0.843237 - 2.847130 + 8.072 = 6.068107
#   M_K = exp(1.8 + 0.46 - 1.408 + 0.434) - exp(-3.971 + 0.004 + 1.98 - 0.256) - 4.82
#         + exp(2.22 - 6.0) = 3.618342 - 0.106144 - 4.82 + 0.022823 = -1.284979
#   M_A = exp(2.1016 + 0.843 - 0.704) - exp(-7.9763 - 1.949 + 0.032) - 1.792
#       = 9.399248 - 0.000051 - 1.792 = 7.607198  ->  tau_ankle = -7.607198
# (the table's other rows are the same arithmetic; values to 6 decimals)
LEG_TABLE = [
    # hip, knee, ankle [deg, ours]   tau_hip, tau_knee, tau_ankle [N m]
    ((0.0, 0.0, 0.0), (8.581518, 10.418124, -6.386903)),
    ((20.0, 40.0, 10.0), (6.068146, -1.285032, -7.606918)),
    ((-10.0, 5.0, -20.0), (14.568418, 1.129433, 0.421370)),
    ((60.0, 90.0, 15.0), (4.992199, -3.710906, -4.150302)),
]


@pytest.mark.parametrize("angles, expected", LEG_TABLE)
def test_leg_passive_moments_match_the_published_table(angles, expected):
    robot = problems.generic_robot("leg_6c")         # the roles switch them on
    tau = robot.passive.torque(np.radians(angles), np.zeros(3))
    np.testing.assert_allclose(tau, expected, atol=2e-4)


def test_leg_moments_only_through_the_roles():
    leg = problems.generic_robot("leg_6c")
    no_roles = robot_with("leg_6c.yaml", None, roles={})
    off = robot_with("leg_6c.yaml", {"leg": False})
    th = np.radians([20.0, 40.0, 10.0])
    assert np.abs(leg.passive.torque(th, np.zeros(3))).max() > 1.0
    np.testing.assert_array_equal(no_roles.passive.torque(th, np.zeros(3)), 0.0)
    np.testing.assert_array_equal(off.passive.torque(th, np.zeros(3)), 0.0)
    half = robot_with("leg_6c.yaml", {"leg_scale": 0.5})
    np.testing.assert_allclose(half.passive.torque(th, np.zeros(3)),
                               0.5 * np.array([6.068146, -1.285032, -7.606918]), atol=1e-4)


# --------------------------------------------------------------------------------------
# Energy balance with passive forces, cables removed
# --------------------------------------------------------------------------------------
def _smooth(u):
    u = np.clip(u, 0.0, 1.0)
    return u ** 3 * (10 - 15 * u + 6 * u ** 2)


def _stop_potential(d, k, w):
    """int_0^d k s(x/w) x dx by quadrature (the stop's law, docs/passive_joints.md)."""
    if d <= 0.0:
        return 0.0
    x = np.linspace(0.0, d, 4001)
    return float(np.trapezoid(k * _smooth(x / w) * x, x))


@pytest.mark.slow
def test_energy_lost_equals_damping_work_non_leg():
    k, b, w = 3000.0, 0.4, 0.02
    robot = robot_with("planar_2r.yaml", {"stiffness": k, "damping_ratio": 0.4,
                                          "transition": w, "joint_damping": b})
    model, data = robot.model, robot.model.createData()
    c = robot.passive.damping                        # from the damping ratio, per joint
    lo, hi = robot.lower, robot.upper
    dt = 5e-5
    p = free_plant(robot, dt=dt, coulomb=0.0, viscous=0.0)
    th0 = np.array([1.0, -1.0])
    p.reset(p.pack(th0, np.array([2.5, -3.0]), np.zeros(robot.n_cables),
                   np.zeros(robot.n_cables)))

    def energy(th, dth):
        e = pin.computeKineticEnergy(model, data, th, dth) + \
            pin.computePotentialEnergy(model, data, th)
        for i in range(2):
            e += _stop_potential(th[i] - hi[i], k, w) + _stop_potential(lo[i] - th[i], k, w)
        return float(e)

    def power(th, dth):                              # the dampers' power, >= 0
        s = _smooth((th - hi) / w) * (th > hi) + _smooth((lo - th) / w) * (th < lo)
        return float(np.sum((b + c * s) * dth * dth))

    e0 = energy(th0, p.dtheta.copy())
    work, prev, hit = 0.0, power(th0, p.dtheta.copy()), False
    for _ in range(int(0.6 / dt)):
        p.step()
        th, dth = p.theta.copy(), p.dtheta.copy()
        hit |= bool(np.any(th > hi) or np.any(th < lo))
        now = power(th, dth)
        work += 0.5 * dt * (prev + now)
        prev = now
    lost = e0 - energy(p.theta.copy(), p.dtheta.copy())
    assert hit                                       # the stops were engaged
    assert work > 0.5                                # and the dampers took real energy
    assert lost == pytest.approx(work, rel=2e-3)


# --------------------------------------------------------------------------------------
# The plant's equation of motion, with the passive moments, from a logged run
# --------------------------------------------------------------------------------------
def _riener_edrich(theta):
    """The leg's moments in our signs (hip, knee, ankle [rad]), typed from the paper."""
    h, k, a = np.degrees(theta)
    a = -a
    mh = math.exp(1.4655 - 0.0034 * k - 0.0750 * h) \
        - math.exp(1.3403 - 0.0226 * k + 0.0305 * h) + 8.072
    mk = math.exp(1.800 - 0.0460 * a - 0.0352 * k + 0.0217 * h) \
        - math.exp(-3.971 - 0.0004 * a + 0.0495 * k - 0.0128 * h) - 4.820 \
        + math.exp(2.220 - 0.150 * k)
    ma = math.exp(2.1016 - 0.0843 * a - 0.0176 * k) \
        - math.exp(-7.9763 + 0.1949 * a + 0.0008 * k) - 1.792
    return np.array([mh, mk, -ma])


@pytest.mark.slow
def test_logged_run_obeys_the_equation_of_motion_with_passive_moments():
    from mbcdr_pin.sim.options import merge_options
    from mbcdr_pin.sim.scenarios import run_scenario

    robot = problems.generic_robot("leg_6c")
    options = merge_options(robot, "nominal", {"duration": 0.3})
    res = run_scenario(robot, options)[0].result
    a = res.arrays
    th, dth, T = (np.asarray(a[k], float) for k in ("theta", "dtheta", "T"))
    h = float(np.median(np.diff(np.asarray(a["t"], float))))
    own = CableRobot.from_files(None, MODELS / "leg_6c.yaml")
    data = own.model.createData()
    with_p, without_p, scale = [], [], []
    for k in range(5, th.shape[0] - 5, 7):
        dd = (dth[k + 1] - dth[k - 1]) / (2 * h)          # central difference
        M = pin.crba(own.model, data, th[k])
        M = np.triu(M) + np.triu(M, 1).T
        N = pin.nonLinearEffects(own.model, data, th[k], dth[k])
        U = own.cable_jacobian(th[k]).T @ T[k]
        lhs = M @ dd + N
        with_p.append(np.abs(lhs - U - _riener_edrich(th[k])).max())
        without_p.append(np.abs(lhs - U).max())
        scale.append(np.abs(U).max())
    assert max(with_p) < 0.03 * max(scale)
    assert min(without_p) > 10 * max(with_p)         # the passive moments are in the plant


# --------------------------------------------------------------------------------------
# Who knows them: the reference's joint torque, the scenario
# --------------------------------------------------------------------------------------
def test_reference_torque_subtracts_the_known_passive_moments():
    known = problems.generic_robot("leg_6c")
    unknown = known.with_passive_known(False)
    traj = problems.leg_gait(known)
    t = np.linspace(0.0, 2.5, 11)
    r1, r0 = build_reference(known, traj, t), build_reference(unknown, traj, t)
    for k in range(t.size):
        np.testing.assert_allclose(r0.U[k] - r1.U[k], _riener_edrich(r1.theta[k]),
                                   atol=1e-9)
    config_unknown = robot_with("leg_6c.yaml", {"known_to_controller": False})
    np.testing.assert_allclose(build_reference(config_unknown, traj, t).U, r0.U, atol=1e-12)


@pytest.mark.slow
def test_unknown_passive_moments_degrade_tracking():
    from mbcdr_pin.report.metrics import summarize
    from mbcdr_pin.sim.options import merge_options
    from mbcdr_pin.sim.scenarios import run_scenario

    robot = problems.generic_robot("leg_6c")
    out = {}
    for sc in ("nominal", "passive-unknown"):
        res = run_scenario(robot, merge_options(robot, sc, {"duration": 0.5}))[0].result
        out[sc] = summarize(res)["rms_error_theta_rad"]
    assert out["passive-unknown"] > 3 * out["nominal"]


# --------------------------------------------------------------------------------------
# The compiled kernel agrees with the reference beyond the stops, and the cable file
# --------------------------------------------------------------------------------------
def test_kernels_agree_in_the_stops():
    from mbcdr_pin.sim import plant_kernel

    if plant_kernel.compiled() is None:
        pytest.skip(plant_kernel.numba_status())
    robot = robot_with("leg_6c.yaml", {"joint_damping": 0.3})
    fast, ref = Plant(robot, kernel="numba"), Plant(robot, kernel="reference")
    m = robot.n_cables
    for th in (robot.upper + np.array([0.004, 0.03, 0.0]),
               robot.lower - np.array([0.0, 0.006, 0.05])):
        x = fast.pack(th, np.array([0.5, -1.0, 2.0]), np.zeros(m), np.zeros(m))
        np.testing.assert_allclose(fast.derivative(x), ref.derivative(x), rtol=1e-12,
                                   atol=1e-9)


@pytest.mark.parametrize("section, where", [
    ({"stifness": 1.0}, "joints_passive.stifness"),
    ({"stiffness": -1.0}, "joints_passive.stiffness"),
    ({"damping": 1.0, "damping_ratio": 0.5}, "joints_passive.damping_ratio"),
    ({"joints": {"nope": {"stiffness": 1.0}}}, "joints_passive.joints.nope"),
    ({"joints": {"swing": {"leg": True}}}, "joints_passive.joints.swing.leg"),
    ({"leg": True}, "joints_passive.leg"),
    ({"known_to_controller": "yes"}, "joints_passive.known_to_controller"),
])
def test_bad_sections_are_refused(section, where):
    with pytest.raises(ConfigError) as err:
        robot_with("pendulum_3c.yaml", section)
    assert where in str(err.value)


def test_per_joint_overrides():
    robot = robot_with("planar_2r.yaml", {"stiffness": 500.0, "damping": 2.0, "joints": {
        "elbow": {"stiffness": 800.0, "offset": 0.1, "end_stops": True},
        "shoulder": {"end_stops": False}}})
    pj = robot.passive
    np.testing.assert_array_equal(pj.stiffness, [0.0, 800.0])
    np.testing.assert_array_equal(pj.damping, [0.0, 2.0])
    np.testing.assert_allclose(pj.upper, robot.upper + [0.0, 0.1])
    th = robot.upper + 0.5
    assert pj.torque(th, np.zeros(2))[0] == 0.0
    assert pj.torque(th, np.zeros(2))[1] == pytest.approx(-800.0 * 0.4)
