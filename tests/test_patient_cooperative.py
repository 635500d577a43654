"""Patient-cooperative control: the active patient in the plant, the momentum observer,
the impedance controller and the summary's measures (docs/patient.md).

The expected values are computed outside the code under test: the observer's step
response from its first-order law, the energy from Pinocchio and the powers of the
logged torques, the deviation from the task's own samples, transparency against the
same patient's run with the robot removed.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import ROOT

from mbcdr_pin.config import load_yaml, parse_config
from mbcdr_pin.config.patient_section import PatientConfig
from mbcdr_pin.exceptions import ConfigError
from mbcdr_pin.model.robot import CableRobot
from mbcdr_pin.plan.task import task_trajectory
from mbcdr_pin.report.metrics import failed_checks, summarize
from mbcdr_pin.sim.active_patient import ActivePatient, intent_trajectory
from mbcdr_pin.sim.options import merge_options
from mbcdr_pin.sim.plant import Plant
from mbcdr_pin.sim.scenarios import run_scenario

MODELS = ROOT / "tests" / "models"
LEG = ROOT / "cables.yaml"
ARM = MODELS / "arm2_6c.yaml"
#: The impedance at high stiffness: the spring-damper, the reference's torque fed
#: forward, the winches holding the cables at the reference (docs/patient.md).
HIGH = {"stiffness": 200.0, "damping": 4.0, "feedforward": 1.0, "guidance": 1.0}


def robot_with(path, patient: dict | None = None) -> CableRobot:
    raw = dict(load_yaml(path))
    if patient is not None:
        raw["patient"] = patient
    return CableRobot.from_config(parse_config(raw, path))


def run(robot: CableRobot, scenario: str, controller: str | None = None,
        gains: dict | None = None, duration: float | None = None):
    cli: dict = {"duration": duration}
    if controller is not None:
        cli["controller"] = controller
    if gains:
        cli["gains"] = gains
    (sr,) = run_scenario(robot, merge_options(robot, scenario, cli))
    return sr


def rms(x: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean(np.asarray(x) ** 2, axis=0))


# --------------------------------------------------------------------------------------
# The patient: section
# --------------------------------------------------------------------------------------
def test_patient_section_defaults_and_errors():
    robot = robot_with(LEG, {"intent": "stiff-knee", "strength": 0.5, "delay": 0.08})
    cfg = robot.config.patient
    assert (cfg.intent, cfg.strength, cfg.delay, cfg.file) == ("stiff-knee", 0.5, 0.08, None)
    assert robot_with(LEG).config.patient == PatientConfig()
    for bad in ({"strength": 1.5}, {"delay": -0.01}, {"omega": 0.0}, {"speed": 1.0},
                {"intent": "missing/file.csv"}):
        with pytest.raises(ConfigError, match="patient"):
            robot_with(LEG, bad)


def test_stiff_knee_halves_the_knee_flexion_only(leg):
    task = task_trajectory(leg)
    cfg = PatientConfig(intent="stiff-knee")
    intent = intent_trajectory(leg, task, cfg)
    t = np.linspace(0.0, task.span, 500, endpoint=False)
    a, b = task.trajectory.evaluate(t)[0], intent.evaluate(t)[0]
    knee = leg.joint_names.index(leg.config.roles["knee"])
    span_a = np.ptp(a[:, knee])
    span_b = np.ptp(b[:, knee])
    assert span_b == pytest.approx(0.5 * span_a, rel=1e-3)
    assert b[:, knee].min() == pytest.approx(a[:, knee].min(), abs=1e-4)
    others = [i for i in range(leg.n_dof) if i != knee]
    np.testing.assert_allclose(b[:, others], a[:, others], atol=1e-4)


def test_a_deviation_needs_its_role():
    robot = robot_with(ARM, {"intent": "stiff-knee"})
    with pytest.raises(ConfigError, match="knee"):
        intent_trajectory(robot, task_trajectory(robot), robot.config.patient)


def test_the_patient_sees_its_past_through_the_delay(leg):
    """A recorded ramp read back at t - delay, linearly interpolated."""
    task = task_trajectory(leg)
    p = ActivePatient(leg, task.trajectory, PatientConfig(delay=0.05), 5e-4, 1.0)
    for k in range(200):
        t = 1e-3 * k
        p.record(t, np.full(leg.n_dof, 2.0 * t), np.full(leg.n_dof, 2.0))
    x = p.delayed_state(0.1234 - 0.05)
    np.testing.assert_allclose(x[:leg.n_dof], 2.0 * 0.0734, atol=1e-12)
    p.record(0.0, np.zeros(leg.n_dof), np.zeros(leg.n_dof))     # a new run
    np.testing.assert_allclose(p.delayed_state(0.5)[:leg.n_dof], 0.0)


# --------------------------------------------------------------------------------------
# The momentum observer against a known external torque, and the energy balance
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("path", [ARM, LEG])
def test_momentum_observer_step_response(path):
    """The limb alone (cables broken), held near a posture by a known torque, under an
    unknown torque step: the residual follows r = step (1 - exp(-K_O t)), the
    observer's first-order law."""
    from mbcdr_pin.estimation.momentum_observer import MomentumObserver

    robot = CableRobot.from_files(None, path)
    theta0 = 0.5 * (robot.lower + robot.upper)
    # about 2 rad/s^2 on each joint, alternating in sign: the limb stays off its stops
    step = 2.0 * np.diag(robot.mass_matrix(theta0)) * (-1.0) ** np.arange(robot.n_dof)
    t_on = 0.05
    hold = robot.gravity_torque(theta0)               # known: holds the limb near theta0
    plant = Plant(robot, kernel="reference",
                  tau_ext=lambda t: hold + step if t >= t_on else hold)
    for j in range(robot.n_cables):
        plant.set_cable_broken(j)
    plant.reset(plant.pack(theta0))
    dt, K_O = 1e-3, 40.0
    obs = MomentumObserver(robot, dt, K_O)
    obs.reset(plant.theta.copy(), plant.dtheta.copy())
    out = []
    for k in range(1, 200):
        plant.advance(2)
        th, dth = plant.theta.copy(), plant.dtheta.copy()
        known = hold + robot.passive.torque(th, dth)
        out.append((k * dt, obs.update(th, dth, known).copy()))
    for t, r in out:
        expect = step * (1.0 - np.exp(-K_O * (t - t_on))) if t >= t_on else 0 * step
        assert np.all(np.abs(r - expect) <= 0.03 * np.abs(step)), (t, r, expect)


def patient_alone_energy(robot: CableRobot, cfg: PatientConfig, steps: int) -> dict:
    """The limb alone (every cable broken) with an active patient, ``steps`` plant steps
    of the reference kernel: the change of its kinetic plus potential energy
    (Pinocchio's), the work of the patient's and the passive moments' torques (the
    trapezoidal rule on the torques at each step), the patient's absolute work, and the
    spastic reflex's work (``ActivePatient.tau_reflex``)."""
    task = task_trajectory(robot)
    patient = ActivePatient(robot, intent_trajectory(robot, task, cfg), cfg, 5e-4, 1.0)
    plant = Plant(robot, kernel="reference", tau_ext=patient)
    for j in range(robot.n_cables):
        plant.set_cable_broken(j)
    th0, dth0, _ = task.trajectory.evaluate(0.0)
    plant.reset(plant.pack(th0, dth0))
    model, data = robot.model.copy(), robot.model.createData()

    def energy(th, dth):
        return pin.computeKineticEnergy(model, data, th, dth) + \
            pin.computePotentialEnergy(model, data, th)

    def power(tau, th, dth):
        return float((tau + robot.passive.torque(th, dth)) @ dth)

    th, dth = plant.theta.copy(), plant.dtheta.copy()
    e0, work, p_prev = energy(th, dth), 0.0, power(patient(plant.t).copy(), th, dth)
    work_patient, reflex_work = 0.0, 0.0
    for _ in range(steps):
        tau = patient(plant.t + plant.dt).copy()   # what the step applies at its end
        reflex = patient.tau_reflex.copy()
        plant.step()
        th, dth = plant.theta.copy(), plant.dtheta.copy()
        p = power(tau, th, dth)
        work += 0.5 * plant.dt * (p + p_prev)
        work_patient += plant.dt * abs(float(tau @ dth))
        reflex_work += plant.dt * float(reflex @ dth)
        p_prev = p
    return {"energy_change": energy(th, dth) - e0, "work": work,
            "patient_work": work_patient, "reflex_work": reflex_work}


@pytest.mark.parametrize("path", [ARM, LEG])
def test_energy_balance_with_the_patient_alone(path):
    """The limb alone with an active patient: the change of its kinetic plus potential
    energy equals the patient's work plus the passive moments' work, both integrated
    from the torques at each plant step (trapezoidal rule)."""
    e = patient_alone_energy(CableRobot.from_files(None, path), PatientConfig(), 2000)
    assert e["patient_work"] > 1.0                 # the patient does real work
    assert e["energy_change"] == pytest.approx(e["work"], abs=2e-3 * e["patient_work"])


# --------------------------------------------------------------------------------------
# Closed loop (slow): transparency, the observer, guidance, the passive patient
# --------------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("path", [LEG, ARM])
def test_impedance_at_stiffness_zero_is_transparent(path):
    robot = CableRobot.from_files(None, path)
    alone = run(robot, "patient-alone", duration=2.5)
    active = run(robot, "patient-active", "impedance", {"stiffness": 0.0}, duration=2.5)
    assert not failed_checks(summarize(alone.result), alone.checks)
    s = summarize(active.result)
    assert not failed_checks(s, active.checks)
    a, b = alone.result.arrays, active.result.arrays
    assert np.max(np.degrees(rms(a["theta"] - b["theta"]))) <= 2.0
    assert np.max(rms(b["tau_cables"])) <= 1.0
    assert s["slack_events"] == 0
    assert np.all(b["safety_state"] == 0)          # the supervisor never trips
    # the logged interaction torque is the plant's true J_c(theta)^T T, recomputed here
    Tc = np.array([robot.cable_jacobian(th).T @ T for th, T in
                   zip(b["theta"][::50], b["T"][::50], strict=True)])
    np.testing.assert_allclose(b["tau_cables"][::50], Tc, atol=1e-9)
    np.testing.assert_allclose(s["interaction_torque_rms_nm"], rms(b["tau_cables"]))
    # the estimate from the load cells against that truth
    assert np.max(rms(b["tau_int"] - b["tau_cables"])) <= 0.01
    # the observer's residual against the patient's true torque, filtered by its law
    K_O, dt = 50.0, float(b["t"][1] - b["t"][0])
    tp, f = b["tau_patient"], np.zeros_like(b["tau_patient"])
    for k in range(1, len(tp)):
        f[k] = f[k - 1] + K_O * dt * (tp[k] - f[k - 1])
    assert np.all(rms(b["tau_obs"] - f) <= 0.1 * rms(tp))


@pytest.mark.slow
def test_high_stiffness_guides_a_stiff_knee_patient():
    robot = robot_with(LEG, {"intent": "stiff-knee"})
    knee = robot.joint_names.index(robot.config.roles["knee"])
    alone = run(robot, "patient-alone", duration=2.5).result.arrays
    guided = run(robot, "patient-active", "impedance", HIGH, duration=2.5)
    g = guided.result.arrays
    assert np.degrees(rms(alone["theta"] - alone["theta_d"]))[knee] > 6.0
    assert np.degrees(rms(g["theta"] - g["theta_d"]))[knee] <= 3.0
    s = summarize(guided.result)
    assert not failed_checks(s, guided.checks)
    assert np.all(g["safety_state"] == 0)
    assert s["robot_work_j"] > 0.0 and s["patient_work_j"] > 0.0


@pytest.mark.slow
def test_high_stiffness_tracks_a_passive_limb_like_the_smc(leg):
    smc = run(leg, "nominal", "smc", duration=2.5).result.arrays
    imp = run(leg, "nominal", "impedance", HIGH, duration=2.5).result.arrays
    e_smc = np.sqrt(np.mean((smc["theta"] - smc["theta_d"]) ** 2))
    e_imp = np.sqrt(np.mean((imp["theta"] - imp["theta_d"]) ** 2))
    assert e_imp <= 2.0 * e_smc
    assert np.all(imp["safety_state"] == 0)


@pytest.mark.slow
def test_a_stiffness_alone_is_damped_by_default():
    """--stiffness without --damping: critical damping on the lightest joint, whose
    inertia with the others free is 1/(M^-1)_ii (the ankle); the undamped spring rang
    there, 5 rad/s, and the supervisor stopped the run. An explicit 0 stays 0."""
    robot = CableRobot.from_files(None, LEG)
    sr = run(robot, "patient-active", "impedance", {"stiffness": 50.0}, duration=1.0)
    s = summarize(sr.result)
    assert not failed_checks(s, sr.checks)
    assert np.all(sr.result.arrays["safety_state"] == 0)
    M = robot.mass_matrix(robot.home)
    lightest = min(1.0 / np.linalg.inv(M)[i, i] for i in range(robot.n_dof))
    damping = sr.result.meta.controller["gains"]["damping"]
    assert damping == pytest.approx(2.0 * np.sqrt(50.0 * lightest))
    undamped = run(robot, "patient-active", "impedance", {"stiffness": 50.0, "damping": 0.0},
                   duration=0.05)
    assert undamped.result.meta.controller["gains"]["damping"] == 0.0


def test_patient_cycle_figure_averages_the_cycles():
    """Synthetic arrays of two whole cycles: the power panel is the cycle's own power
    (the mean of two equal cycles), the error panels the logged differences."""
    from mbcdr_pin.sim.result import Result
    from mbcdr_pin.viz.patient_figures import fig_patient_cycle

    period, dt = 2.0, 1e-3
    t = np.arange(0.0, 2 * period, dt)
    w = 2 * np.pi / period
    theta = np.stack([np.sin(w * t), 0.5 * np.cos(w * t)], axis=1)
    dtheta = np.stack([w * np.cos(w * t), -0.5 * w * np.sin(w * t)], axis=1)
    tau_p = np.stack([np.cos(w * t), np.ones_like(t)], axis=1)
    arrays = {"t": t, "theta": theta, "dtheta": dtheta, "theta_d": theta - 0.01,
              "theta_intent": theta + 0.02, "tau_patient": tau_p,
              "tau_cables": 0.1 * tau_p}
    fig = fig_patient_cycle(Result(arrays, {"period": period, "joint_names": ["a", "b"]}))
    ax_power, ax_err = fig.axes[1], fig.axes[2]
    x = ax_power.lines[0].get_xdata() / 100.0 * period
    expect = w * np.cos(w * x) ** 2 - 0.5 * w * np.sin(w * x)     # tau_p . dtheta
    np.testing.assert_allclose(ax_power.lines[0].get_ydata(), expect, atol=0.02 * w)
    np.testing.assert_allclose(ax_power.lines[1].get_ydata(), 0.1 * expect, atol=0.002 * w)
    np.testing.assert_allclose(ax_err.lines[0].get_ydata(), np.degrees(0.01))
    np.testing.assert_allclose(ax_err.lines[1].get_ydata(), np.degrees(-0.02))


def test_patient_cycle_figure_draws_the_tunnel_of_a_path_run():
    """A path run's distance to the path: d = 0.03 m for the first quarter of each cycle
    and 0.01 m after, against a 0.02 m tunnel: the panel's mean distance is those values,
    and the title states 25 % of the run outside."""
    from mbcdr_pin.sim.result import Result
    from mbcdr_pin.viz.patient_figures import fig_patient_cycle

    period, dt = 2.0, 1e-3
    t = np.arange(0.0, 2 * period, dt)
    z = np.zeros((t.size, 1))
    d = np.where(np.mod(t, period) < 0.25 * period, 0.03, 0.01)[:, None]
    arrays = {"t": t, "theta": z, "dtheta": z, "theta_d": z, "theta_intent": z,
              "tau_patient": z, "tau_cables": z, "path_distance": d}
    meta = {"period": period, "joint_names": ["a"],
            "controller": {"name": "path", "tunnel": {"width_m": 0.02}}}
    fig = fig_patient_cycle(Result(arrays, meta))
    ax = fig.axes[3]
    x = ax.lines[0].get_xdata()
    y = ax.lines[0].get_ydata()
    np.testing.assert_allclose(y[x < 24.0], 30.0)
    np.testing.assert_allclose(y[x > 26.0], 10.0)
    assert "25.0 % of the run" in ax.get_title()
    no_path = fig_patient_cycle(Result({k: v for k, v in arrays.items()
                                        if k != "path_distance"}, meta))
    assert len(no_path.axes) == 3


def test_summary_positive_work_and_interaction_rms():
    """tau = sin(w t) against dtheta = sin(w t) on one joint and -sin on the other: the
    first does the work integral of sin^2 = period / 2 per cycle, the second none
    (positive work only); the RMS of sin is 1 / sqrt(2)."""
    from mbcdr_pin.report.metrics import interaction_measures
    from mbcdr_pin.sim.result import Result

    period, dt = 2.0, 1e-3
    t = np.arange(0.0, 3 * period, dt)
    s = np.sin(2 * np.pi * t / period)
    tau = np.stack([s, s], axis=1)
    dtheta = np.stack([s, -s], axis=1)
    zeros = np.zeros_like(tau)
    arrays = {"t": t, "theta": zeros, "dtheta": dtheta, "theta_d": zeros,
              "theta_intent": zeros, "tau_patient": tau, "tau_cables": 2.0 * tau}
    m = interaction_measures(Result(arrays, {"period": period}))
    assert m["patient_work_j"] == pytest.approx(3 * period / 2, rel=1e-3)
    assert m["robot_work_j"] == pytest.approx(3 * period, rel=1e-3)
    np.testing.assert_allclose(m["patient_work_per_cycle_j"], period / 2, rtol=1e-3)
    np.testing.assert_allclose(m["interaction_torque_rms_nm"], 2 / np.sqrt(2), rtol=1e-3)
    assert len(m["interaction_torque_rms_per_cycle_nm"]) == 3


@pytest.mark.slow
def test_assist_as_needed_lowers_the_guidance_of_a_patient_who_walks_the_reference():
    """K = f K + g e cycle by cycle: with the intent the reference itself, the errors stay
    small and the stiffness falls over 10 cycles (a faster gait keeps the test short)."""
    raw = dict(load_yaml(LEG))
    raw["task"] = {"type": "gait", "period": 1.25}
    robot = CableRobot.from_config(parse_config(raw, LEG))
    gains = {"stiffness": 100.0, "damping": 2.0, "aan_forgetting": 0.8, "aan_gain": 1000.0}
    sr = run(robot, "patient-active", "impedance", gains, duration=12.5)
    events = [e for e in sr.result.meta.controller_events if e["kind"] == "guidance"]
    assert [e["cycle"] for e in events] == list(range(1, 11))
    K = np.array([[100.0] * robot.n_dof] + [e["stiffness"] for e in events])
    assert np.all(np.diff(K, axis=0) < 0.0)
    assert np.all(K[-1] < 0.5 * K[0])
    assert summarize(sr.result)["guidance_per_cycle"] == [e["stiffness"] for e in events]
    assert np.all(sr.result.arrays["safety_state"] == 0)
