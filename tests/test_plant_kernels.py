"""The plant's kernels and fault hooks (mbcdr_pin/sim/plant.py, "Hot path", "Faults").

The compiled kernel (Numba, the optional ``fast`` extra; CI installs it with the test
extra) must reproduce the reference kernel, the form the physics tests of
``test_plant.py`` were written against, to 1e-12 over whole runs on every shipped and
generic model, in the open loop and in the closed loop. The fault hooks are checked
against the physics they stand for: a broken cable is a cable that is not there, a
disabled motor without a brake is a motor commanded to zero, and the energy bookkeeping
of a break closes.
"""

from __future__ import annotations

import math

import numpy as np
import problems
import pytest
from conftest import ROOT, cable, robot_from

from mbcdr_pin.exceptions import ConfigError
from mbcdr_pin.model.winch import COULOMB_VELOCITY
from mbcdr_pin.sim import plant_kernel
from mbcdr_pin.sim.plant import KERNELS, Plant, static_pretension

#: The kernels that run here (the reference always; Numba's where installed).
HERE = ["reference"] + (["numba"] if plant_kernel.compiled() is not None else [])
TOL = 1e-12


def needs_numba() -> None:
    pytest.importorskip("numba")
    if plant_kernel.compiled() is None:
        pytest.fail(f"Numba is installed but the kernels do not compile: "
                    f"{plant_kernel.numba_status()}")


def pendulum3(brake: str = "fail-safe"):
    """The 1-DOF pendulum with three cables: left, right and below, attached 0.8 m down;
    ``brake``: the winches' brake on a motor loss (``none``: the drums free-wheel)."""
    cables = [cable("left", [-1.0, 0.0, -0.8], "link", [0.0, 0.0, -0.8]),
              cable("right", [1.0, 0.0, -0.8], "link", [0.0, 0.0, -0.8]),
              cable("down", [0.0, 0.0, -2.0], "link", [0.0, 0.0, -0.8])]
    for c in cables:
        c["winch"]["brake"] = brake
    return robot_from(ROOT / "urdf" / "pendulum.urdf", ["joint"], cables)


def _start(robot):
    """A posture off home with its static pretension, and joint rates that move it."""
    theta = robot.home + 0.03 * (robot.upper - robot.lower)
    q0, T0, status = static_pretension(robot, theta)
    assert status == "optimal"
    return theta, 0.3 * np.ones(robot.n_dof), q0, T0


def _open_loop(robot, kernel: str, *, integrator: str = "verlet", dt: float = 5e-4,
               ticks: int = 200) -> np.ndarray:
    """Held torques that change every other step (a 1 kHz controller's), seeded around
    the pretension, an external joint torque, and what observe() returns, every tick."""
    theta, dtheta, q0, T0 = _start(robot)
    p = Plant(robot, dt=dt, integrator=integrator, kernel=kernel,
              tau_ext=lambda t: np.full(robot.n_dof, 0.3 * math.sin(20.0 * t)))
    assert p.kernel == kernel
    p.reset(p.pack(theta, dtheta, q0, np.zeros(robot.n_cables)), tau=-p.r * T0)
    rng = np.random.default_rng(1)
    rows = []
    for _ in range(ticks):
        p.set_torque(-p.r * T0 * (1.0 + 0.3 * rng.standard_normal(robot.n_cables)))
        T, B, ee = p.observe()
        rows.append(np.concatenate([p.x, T, B.ravel(), [] if ee is None else ee]))
        p.step()
        p.step()
    return np.array(rows)


def _blocks(robot) -> list[slice]:
    """The quantities of a row of :func:`_open_loop`: theta, dtheta, q, dq, T, B, ee."""
    n, m = robot.n_dof, robot.n_cables
    edges = np.cumsum([0, n, n, m, m, m, 3 * m, 3])
    return [slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]


def _assert_close(actual: np.ndarray, desired: np.ndarray, tol: float,
                  blocks: list[slice] | None = None) -> None:
    """Each quantity (a block of columns) within ``tol`` of its scale: its largest
    magnitude over the run (at least 1)."""
    worst = 0.0
    for b in blocks or [slice(0, desired.shape[1])]:
        if desired[:, b].size:
            scale = max(float(np.abs(desired[:, b]).max()), 1.0)
            worst = max(worst, float(np.abs(actual[:, b] - desired[:, b]).max()) / scale)
    assert worst <= tol, f"largest relative difference {worst:.2e}"


# --------------------------------------------------------------------------------------
# The compiled kernel against the reference
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["leg", *problems.MODEL_NAMES])
def test_compiled_derivative_matches_reference(name):
    # One evaluation: the two kernels differ only in the order of the floating-point
    # operations, so they agree to a few units of rounding, slack cables included.
    needs_numba()
    robot = problems.leg_robot() if name == "leg" else problems.generic_robot(name)
    ref, fast = Plant(robot, kernel="reference"), Plant(robot, kernel="numba")
    rng = np.random.default_rng(3)
    n, m = robot.n_dof, robot.n_cables
    slack = taut = 0
    for _ in range(50):
        th = robot.lower + (robot.upper - robot.lower) * rng.random(n)
        q = (robot.cable_lengths(th) - rng.uniform(-1e-3, 4e-3, m) - ref.rho0) / ref.r
        x = ref.pack(th, rng.uniform(-2, 2, n), q, rng.uniform(-5, 5, m))
        tau = rng.uniform(-5, 5, m)
        a, b = ref.derivative(x, tau=tau), fast.derivative(x, tau=tau)
        # the joint and the winch accelerations, each relative to its largest entry
        _assert_close(b[None], a[None], TOL, [slice(n, 2 * n), slice(2 * n + m, None)])
        np.testing.assert_array_equal(b[:n], a[:n])   # the rates are the state's
        _assert_close(fast.T[None], ref.T[None], TOL)
        slack += int((ref.T == 0).sum())
        taut += int((ref.T > 0).sum())
    assert slack and taut


@pytest.mark.parametrize("name", ["leg", *problems.MODEL_NAMES])
def test_compiled_kernel_matches_reference_over_a_run(name):
    needs_numba()
    robot = problems.leg_robot() if name == "leg" else problems.generic_robot(name)
    # A run: rounding differences grow with the dynamics' sensitivity; over 0.2 s of
    # torques that change every tick they stay below 1e-12 of each quantity's scale.
    # CASPR's literal inertia needs 0.25 ms (README, "Any model"); at 0.5 ms it diverges
    dt = 2.5e-4 if name == "planar_2r_caspr_inertia" else 5e-4
    ref = _open_loop(robot, "reference", dt=dt)
    fast = _open_loop(robot, "numba", dt=dt)
    m = robot.n_cables
    T = ref[:, 2 * (robot.n_dof + m):2 * (robot.n_dof + m) + m]
    assert (T > 0.0).any()
    _assert_close(fast, ref, TOL, _blocks(robot))


@pytest.mark.parametrize("integrator", ["rk4", "euler"])
def test_compiled_kernel_serves_every_integrator(integrator):
    needs_numba()
    robot = problems.generic_robot("leg4_abduction")
    _assert_close(_open_loop(robot, "numba", integrator=integrator),
                  _open_loop(robot, "reference", integrator=integrator), TOL, _blocks(robot))


def test_closed_loop_is_the_same_with_either_kernel():
    needs_numba()
    from mbcdr_pin.config import load_yaml, parse_config
    from mbcdr_pin.model.robot import CableRobot
    from mbcdr_pin.sim.loop import simulate
    from mbcdr_pin.sim.options import merge_options
    from mbcdr_pin.sim.scenarios import make_controller, offset_start, sampled_reference

    # the shipped leg without its passive elastic moments (which hold the limb and keep
    # the cables taut here); its end stops stay
    raw = dict(load_yaml(problems.default_cables()))
    raw["joints_passive"] = {"leg": False}
    robot = CableRobot.from_config(parse_config(raw, problems.default_cables()))
    plant_robot = robot
    # convergence starts off the reference (slack ticks); the SMC of the paper, whose
    # torque is a smooth function of the state (a controller that switches modes on a
    # threshold turns rounding differences into larger ones, whatever the plant)
    options = merge_options(robot, "convergence", {"controller": "smc"})
    dtc, duration = options.dt_control, 0.4
    K = int(round(duration / dtc)) + 1
    ref = sampled_reference(robot, problems.leg_gait(robot), K, dtc)
    x0 = offset_start(robot, ref, options.objective)
    runs = []
    for kernel in ("reference", "numba"):
        plant = Plant(plant_robot, dt=options.dt_plant, kernel=kernel)
        res = simulate(robot, ref, make_controller(robot, ref, options), plant,
                       duration=duration, dt_control=dtc, x0=x0)
        runs.append(res.arrays)
    for key in ("theta", "dtheta", "q", "dq", "T", "tau"):
        _assert_close(runs[1][key], runs[0][key], TOL)
    assert (runs[0]["T"] < 1.0).any()   # the transient goes slack: both branches ran


def test_auto_takes_the_compiled_kernel_when_it_can(monkeypatch):
    robot = problems.leg_robot()
    expected = "numba" if plant_kernel.compiled() is not None else "reference"
    assert Plant(robot).kernel == expected
    monkeypatch.setattr(plant_kernel, "compiled", lambda: None)
    monkeypatch.setattr(plant_kernel, "numba_status", lambda: "Numba is not installed")
    assert Plant(robot).kernel == "reference"
    with pytest.raises(ConfigError, match="Numba is not installed") as ei:
        Plant(robot, kernel="numba")
    assert ei.value.key == "kernel"
    with pytest.raises(ConfigError) as ei:
        Plant(robot, kernel="fortran")
    assert ei.value.key == "kernel"
    assert set(KERNELS) == {"numba", "reference"}


# --------------------------------------------------------------------------------------
# A broken cable
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("kernel", HERE)
def test_broken_cable_is_a_cable_that_is_not_there(kernel):
    robot = pendulum3()
    p = Plant(robot, kernel=kernel, damping=0.0)
    th, dth = np.array([0.25]), np.array([0.7])
    q = (robot.cable_lengths(th) - np.array([1e-3, 2e-3, 1.5e-3]) - p.rho0) / p.r
    dq = np.array([0.2, -0.3, 0.1])
    x = p.pack(th, dth, q, dq)
    T_intact = p.tensions(x)
    assert np.all(T_intact > 0)
    p.reset(x, tau=np.array([-1.0, -2.0, -1.5]))
    p.set_cable_broken(1)
    assert p.broken.tolist() == [False, True, False]
    T = p.tensions(x)
    np.testing.assert_array_equal(T[1], 0.0)
    np.testing.assert_array_equal(T[[0, 2]], T_intact[[0, 2]])
    assert p.observe()[0][1] == 0.0
    # eq. (18) with cables 0 and 2 only: M ddtheta + N = J_c[[0, 2]]^T T
    M, N = robot.mass_matrix(th), robot.nonlinear_effects(th, dth)
    J = robot.cable_jacobian(th)
    dx = p.derivative(x, tau=np.array([-1.0, -2.0, -1.5]))
    np.testing.assert_allclose(dx[1], np.linalg.solve(M, J[[0, 2]].T @ T[[0, 2]] - N),
                               rtol=1e-10)
    # the winch of the broken cable feels no cable: I ddq = tau (no friction here)
    np.testing.assert_allclose(dx[2 + 3 + 1], -2.0 / p.inertia[1], rtol=1e-12)
    # the cached Verlet acceleration was re-evaluated without the cable
    fresh = Plant(robot, kernel=kernel, damping=0.0)
    fresh.set_cable_broken(1)
    fresh.reset(x, tau=np.array([-1.0, -2.0, -1.5]))
    p.reset(x, tau=np.array([-1.0, -2.0, -1.5]))
    np.testing.assert_allclose(p._acc, fresh._acc, rtol=1e-13)
    for _ in range(20):
        p.step()
        assert p.observe()[0][1] == 0.0 and p.T[1] == 0.0
    p.set_cable_broken(1, False)                      # mended: it pulls again
    assert not p.broken.any()
    np.testing.assert_array_equal(p.tensions(x), T_intact)
    with pytest.raises(ConfigError):
        p.set_cable_broken(3)


@pytest.mark.parametrize("kernel", HERE)
def test_energy_bookkeeping_closes_across_a_break(kernel):
    # No damping, no friction, constant motor torques: the energy is conserved before
    # the break; at the break the energy drops by exactly the broken cable's elastic
    # energy plus its motor's potential (the motor is disabled with it), and it is
    # conserved again after (velocity Verlet: drift far below the 1e-4 of test_plant).
    # The drums have no brake (a brake would take energy out when it engages).
    robot = pendulum3(brake="none")
    p = Plant(robot, kernel=kernel, damping=0.0, coulomb=0.0, viscous=0.0)
    th0, T0 = np.array([0.2]), np.array([40.0, 40.0, 30.0])
    q0 = (robot.cable_lengths(th0) - T0 / p.k - p.rho0) / p.r
    dq0 = -(robot.cable_jacobian(th0) @ np.array([0.5])) / p.r
    tau = -p.r * T0
    p.reset(p.pack(th0, [0.5], q0, dq0), tau=tau)
    for _ in range(1000):
        p.step()
    x = p.x.copy()
    before = sum(p.energy_terms(x, p.tau).values())
    stretch = p.stretch(x)[1]
    assert stretch > 0
    p.set_cable_broken(1)
    p.set_motor_enabled(1, False)
    after = sum(p.energy_terms(x, p.tau).values())
    q1 = x[2 + 1]
    assert before - after == pytest.approx(0.5 * p.k[1] * stretch**2 - tau[1] * q1,
                                           rel=1e-12)
    drift, kmax = 0.0, 0.0
    for i in range(4000):
        p.step()
        if i % 5 == 0:
            terms = p.energy_terms(p.x, p.tau)
            drift = max(drift, abs(sum(terms.values()) - after))
            kmax = max(kmax, terms["chain_kinetic"] + terms["winch_kinetic"])
            assert p.observe()[0][1] == 0.0
    assert kmax > 1.0
    assert drift / kmax < 1e-4, f"relative energy drift {drift / kmax:.2e}"


# --------------------------------------------------------------------------------------
# A disabled motor
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("kernel", HERE)
def test_disabled_motor_winch_feels_only_friction_and_cable(kernel):
    fs, fv = 0.02, 0.001
    robot = pendulum3(brake="none")
    p = Plant(robot, kernel=kernel, coulomb=fs, viscous=fv)
    rng = np.random.default_rng(5)
    p.set_motor_enabled(2, False)
    assert p.motor_enabled.tolist() == [True, True, False]
    for _ in range(10):
        th = rng.uniform(-0.3, 0.3, 1)
        q = (robot.cable_lengths(th) - rng.uniform(5e-4, 3e-3, 3) - p.rho0) / p.r
        dq = rng.uniform(-3.0, 3.0, 3)
        x = p.pack(th, rng.uniform(-1, 1, 1), q, dq)
        cmd = rng.uniform(-10.0, 10.0, 3)
        dx = p.derivative(x, tau=cmd)
        T = p.tensions(x)
        assert np.all(T > 0)
        f = fs * np.tanh(dq / COULOMB_VELOCITY) + fv * dq
        # eq. (10) corrected, without the motor for winch 2: I ddq = -f(dq) + r T
        ddq = dx[2 + 3:]                              # x = [theta, dtheta, q, dq]
        np.testing.assert_allclose(ddq[2], (-f[2] + p.r[2] * T[2]) / p.inertia[2],
                                   rtol=1e-12)
        np.testing.assert_allclose(ddq[:2], (cmd[:2] - f[:2] + p.r[:2] * T[:2])
                                   / p.inertia[:2], rtol=1e-12)


@pytest.mark.parametrize("kernel", HERE)
def test_disabled_motor_is_a_motor_commanded_to_zero(kernel):
    """Without a brake (tests/test_brake.py has the fail-safe brake)."""
    robot = pendulum3(brake="none")
    th0, T0 = np.array([0.1]), np.array([40.0, 40.0, 30.0])
    rng = np.random.default_rng(2)
    cmds = [-Plant(robot).r * T0 * (1 + 0.3 * rng.standard_normal(3)) for _ in range(100)]
    a, b = Plant(robot, kernel=kernel), Plant(robot, kernel=kernel)
    q0 = (robot.cable_lengths(th0) - T0 / a.k - a.rho0) / a.r
    x0 = a.pack(th0, [0.2], q0, [0.0, 0.0, 0.0])
    for p in (a, b):
        p.reset(x0, tau=-p.r * T0)
    a.set_motor_enabled(0, False)                     # disabled between two ticks
    b.set_torque(np.r_[0.0, -b.r[1:] * T0[1:]])
    np.testing.assert_allclose(a._acc, b._acc, rtol=1e-13, atol=1e-12)  # exact correction
    for cmd in cmds:
        held = a.set_torque(cmd)
        assert held[0] == 0.0
        b.set_torque(np.r_[0.0, cmd[1:]])
        for _ in range(2):
            a.step()
            b.step()
    np.testing.assert_array_equal(a.x, b.x)
    a.set_motor_enabled(0, True)
    assert a.tau[0] == 0.0                            # until the next command
    assert a.set_torque(cmds[0])[0] == cmds[0][0]
    with pytest.raises(ConfigError):
        a.set_motor_enabled(-1, False)
