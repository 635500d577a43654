"""Re-entry onto the reference: the quintic, the planner's shortest duration, and the
controllers of issue 11 (the SMC with estimation and re-entry, computed torque).

Independent checks: the quintic's boundary conditions and derivatives by finite
differences; the planner's margin by the tension-margin LP (scipy's linprog, not the
closed form the planner uses) at the chosen duration and one tick shorter; the
computed-torque law by Pinocchio's CRBA and nonlinear effects (the controller uses
RNEA); convergence graded against the task's reference.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from problems import generic_robot, leg_robot

from mbcdr_pin.control.ctc import ComputedTorqueController
from mbcdr_pin.control.smc_reentry import ReentrySMC, default_joint_gains
from mbcdr_pin.plan.reentry import plan_reentry, quintic_decay
from mbcdr_pin.plan.reference import sampled_reference
from mbcdr_pin.plan.task import task_trajectory
from mbcdr_pin.report.metrics import failed_checks, summarize
from mbcdr_pin.sim.options import merge_options
from mbcdr_pin.sim.scenarios import (
    SCENARIOS,
    Checks,
    Scenario,
    convergence_offset,
    make_controller,
    run_scenario,
)
from mbcdr_pin.tension.margins import tension_margin_lp


# ----------------------------------------------------------------------------------------
# The quintic
# ----------------------------------------------------------------------------------------
def test_quintic_boundary_conditions_and_derivatives():
    rng = np.random.default_rng(0)
    e0, de0, dde0 = rng.normal(size=(3, 4))
    D = 0.13
    s = np.linspace(0.0, 1.0, 20001)
    e, de, dde = quintic_decay(s, D, e0, de0, dde0)
    np.testing.assert_allclose(e[0], e0, atol=1e-15)
    np.testing.assert_allclose(de[0], de0, atol=1e-12)
    np.testing.assert_allclose(dde[0], dde0, atol=1e-9)
    for x in (e[-1], de[-1], dde[-1]):
        np.testing.assert_allclose(x, 0.0, atol=1e-9)
    h = D * (s[1] - s[0])                       # time step of the samples
    np.testing.assert_allclose(np.gradient(e, h, axis=0)[1:-1], de[1:-1], atol=1e-6)
    np.testing.assert_allclose(np.gradient(de, h, axis=0)[1:-1], dde[1:-1], atol=1e-4)
    e2, de2, dde2 = quintic_decay(np.array([1.5]), D, e0, de0, dde0)   # after: nothing left
    assert not np.any(e2) and not np.any(de2) and not np.any(dde2)


# ----------------------------------------------------------------------------------------
# The planner
# ----------------------------------------------------------------------------------------
def _start(robot):
    task = task_trajectory(robot)
    th0 = task.trajectory.evaluate(np.array([task.trajectory.t0]))[0][0].copy()
    for joint, d in convergence_offset(robot).items():
        th0[robot.joint_names.index(joint)] += d
    return task.trajectory, float(task.trajectory.t0), np.clip(th0, robot.lower, robot.upper)


def _lp_margin(robot, traj, plan, D, dt):
    """The worst tension margin along a re-entry of duration D at its ticks, by the LP."""
    t = plan.t0 + np.arange(0, int(round(D / dt)) + 1) * dt
    th_d, dth_d, ddth_d = traj.evaluate(t)
    e, de, dde = quintic_decay((t - plan.t0) / D, D, plan.e0, plan.de0, plan.dde0)
    data = robot.model.createData()
    worst = math.inf
    for k in range(t.size):
        th = th_d[k] + e[k]
        U = pin.rnea(robot.model, data, th, dth_d[k] + de[k], ddth_d[k] + dde[k])
        W = robot.structure_matrix(th)
        worst = min(worst, tension_margin_lp(W, U, robot.t_min, robot.t_max))
    return worst


@pytest.mark.slow
@pytest.mark.parametrize("name", ["leg", "planar_2r"])
def test_planner_finds_the_shortest_duration_that_keeps_the_margin(name):
    robot = leg_robot() if name == "leg" else generic_robot(name)
    traj, t0, th0 = _start(robot)
    dt, margin = 1e-3, 10.0
    plan = plan_reentry(robot, traj, t0, th0, margin=margin, d_min=0.01, dt=dt)
    assert plan.feasible
    assert plan.duration / dt == pytest.approx(round(plan.duration / dt), abs=1e-9)
    # at D every tick keeps the margin (the LP, independently of the planner's closed form)
    assert _lp_margin(robot, traj, plan, plan.duration, dt) >= margin - 1e-6
    # one tick shorter, some tick does not: D is the shortest
    assert _lp_margin(robot, traj, plan, plan.duration - dt, dt) < margin


@pytest.mark.slow
def test_planner_says_so_when_no_duration_keeps_the_margin():
    robot = leg_robot()
    traj, t0, th0 = _start(robot)
    impossible = float(np.min(robot.t_max - robot.t_min)) / 2 + 1.0   # no T in the box
    plan = plan_reentry(robot, traj, t0, th0, margin=impossible, d_max=0.5)
    assert not plan.feasible
    assert plan.margin < impossible
    # in a run: the controller keeps going on its best plan, and the run fails its checks
    opts = merge_options(robot, "convergence", {"duration": 0.3,
                                                "gains": {"reentry_margin": impossible}})
    s = summarize(run_scenario(robot, opts)[0].result)
    assert s["reentry_infeasible"] == 1
    causes = failed_checks(s, Checks(converge=False, transient_slack=True))
    assert len(causes) == 1 and "could not keep the tension margin" in causes[0]


# ----------------------------------------------------------------------------------------
# The SMC with estimation and re-entry
# ----------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def leg_convergence():
    robot = leg_robot()
    opts = merge_options(robot, "convergence", {"safety": False})  # the controllers alone
    runs = {c: run_scenario(robot, opts, controller=c)[0].result
            for c in ("smc-reentry", "smc")}
    return robot, runs


def test_default_controller_is_smc_reentry():
    assert merge_options(leg_robot(), "nominal").controller == "smc-reentry"


@pytest.mark.slow
def test_leg_convergence_targets(leg_convergence, capsys):
    """Issue 11's targets on the convergence scenario, graded against the task."""
    robot, runs = leg_convergence
    s = summarize(runs["smc-reentry"])
    old = summarize(runs["smc"])
    with capsys.disabled():
        print(f"\nleg convergence, smc-reentry: winch {s['convergence_time_s']} s, joint "
              f"{s['convergence_time_joint_s']} s, slack {s['slack_events']}, tensions "
              f"[{s['tension_min_n']:.1f}, {s['tension_max_n']:.1f}] N, peak accel "
              f"{np.round(s['peak_accel_rad_s2'], 1)}, re-entry "
              f"{s['reentry_durations_s']} s; smc: winch {old['convergence_time_s']} s")
    assert s["convergence_time_joint_s"] <= 0.1
    assert s["convergence_time_s"] <= 0.15
    assert s["slack_events"] == 0
    assert s["tension_min_n"] >= float(np.min(robot.t_min))
    assert s["tension_max_n"] <= float(np.max(robot.t_max))
    assert max(s["peak_accel_rad_s2"]) <= 100.0
    assert s["reentries"] == 1 and s["reentry_infeasible"] == 0
    assert not failed_checks(s)


@pytest.mark.slow
def test_convergence_is_graded_against_the_task(leg_convergence):
    """The re-planned reference starts where the leg is: against it the error is small
    from the first tick, against the task it is 0.05 rad. The metric uses the task's."""
    _, runs = leg_convergence
    a = runs["smc-reentry"].arrays
    assert float(np.max(np.abs(a["q"][0] - a["q_d"][0]))) < 1e-3      # shaped: on it
    assert float(np.max(np.abs(a["q"][0] - a["q_task"][0]))) > 1e-2    # task: far off
    assert float(np.max(np.abs(a["theta"][0] - a["theta_d"][0]))) == pytest.approx(0.05)
    s = summarize(runs["smc-reentry"])
    assert s["convergence_time_s"] > 0.05


@pytest.mark.slow
@pytest.mark.parametrize("name", ["planar_2r", "arm5_locked3", "prismatic_revolute"])
def test_reentry_on_other_models(name):
    """Faster and smoother than the paper's SMC, without slack, on models that are not
    the leg; the acceleration stays near the task's own plus the planner's 100 rad/s²."""
    robot = generic_robot(name)
    opts = merge_options(robot, "convergence", {"safety": False})  # the controllers alone
    new = summarize(run_scenario(robot, opts, controller="smc-reentry")[0].result)
    old = summarize(run_scenario(robot, opts, controller="smc")[0].result)
    assert new["slack_events"] == 0
    assert new["reentries"] >= 1 and new["reentry_infeasible"] == 0
    assert new["convergence_time_joint_s"] < old["convergence_time_joint_s"]
    assert max(new["peak_jerk_rad_s3"]) < max(old["peak_jerk_rad_s3"])
    bound = 100.0 + max(new["peak_accel_reference_rad_s2"])
    assert max(new["peak_accel_rad_s2"]) <= 1.15 * bound


@pytest.mark.slow
def test_reentry_starts_on_the_state_and_reaches_the_task():
    """The spliced reference starts at the estimated posture, at rest, and equals the
    task's reference after the re-entry's duration."""
    robot = generic_robot("planar_2r")
    opts = merge_options(robot, "convergence")
    res = run_scenario(robot, opts, controller="smc-reentry")[0].result
    (ev,) = res.meta["controller_events"]
    a = res.arrays
    K = a["t"].size
    ref = sampled_reference(robot, task_trajectory(robot).trajectory, K, opts.dt_control)
    ctrl = make_controller(robot, ref, opts)
    assert isinstance(ctrl, ReentrySMC)
    ctrl.match_rate_filter(opts.dt_control, opts.encoder.cutoff_hz)
    ctrl.reset()
    ctrl.start(a["q_meas"][0], np.zeros(robot.n_cables), a["T_meas"][0])
    n = robot.n_dof
    X_r = ctrl.table("_X_r", 0, K)              # what the controller tracks, tick by tick
    np.testing.assert_allclose(X_r[0, :n], a["theta"][0], atol=1e-9)
    k_end = int(round(ev["duration_s"] / opts.dt_control))
    np.testing.assert_allclose(X_r[k_end + 1:, :n], ref.take("theta", k_end + 1, K), atol=0)
    # and the next run of the same controller starts from the task again
    ctrl.reset()
    np.testing.assert_array_equal(ctrl.table("_X_r", 0, K)[:, :n], ref.take("theta", 0, K))


def test_default_joint_gains_follow_the_winch_surface():
    robot = leg_robot()
    ctrl = make_controller(robot, sampled_reference(robot, task_trajectory(robot).trajectory,
                                                    50, 1e-3), merge_options(robot))
    g = default_joint_gains(robot, ctrl.gains)
    lam = float(np.min(ctrl.gains.lam))
    assert g.omega == pytest.approx(lam)
    assert g.d_min == pytest.approx(4.0 / lam)
    assert g.margin == pytest.approx(0.05 * float(np.min(robot.t_max - robot.t_min)))


@pytest.mark.slow
def test_repeated_runs_are_identical(monkeypatch):
    """The controller re-plans into its own arrays; reset() undoes it: two runs of one
    controller (as mass-mismatch does) from the same off-reference start are identical."""
    robot = generic_robot("planar_2r")
    twice = Scenario("twice", "two identical convergence runs", duration=0.3,
                     offset_start=True, mass_factors=(1.0, 1.0),
                     checks=Checks(converge=False, transient_slack=True))
    monkeypatch.setitem(SCENARIOS, twice.name, twice)
    a, b = run_scenario(robot, merge_options(robot, twice), controller="smc-reentry")
    assert len(a.result.meta["controller_events"]) >= 1
    assert a.result.meta["controller_events"] == b.result.meta["controller_events"]
    np.testing.assert_array_equal(a.result.arrays["tau"], b.result.arrays["tau"])


# ----------------------------------------------------------------------------------------
# Computed torque
# ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["leg", "arm2_6c"])
def test_ctc_tensions_produce_the_computed_torque(name):
    """W(theta_hat) T_d = M(theta_hat) a + N(theta_hat, dtheta_hat), checked with CRBA and
    the nonlinear effects (the controller uses RNEA), at ticks along the task."""
    robot = leg_robot() if name == "leg" else generic_robot(name)
    opts = merge_options(robot, "nominal")
    ref = sampled_reference(robot, task_trajectory(robot).trajectory, 400, opts.dt_control)
    ctrl = make_controller(robot, ref, opts, "ctc")
    assert isinstance(ctrl, ComputedTorqueController)
    ctrl.match_rate_filter(opts.dt_control, opts.encoder.cutoff_hz)
    ctrl.reset()
    rng = np.random.default_rng(1)
    q = np.array([ctrl.desired(k)[0] for k in range(400)]) + 1e-4 * rng.normal(
        size=(400, robot.n_cables))
    T_plan = ctrl.table("T_plan", 0, 400)
    ctrl.start(q[0], np.zeros(robot.n_cables), T_plan[0])
    data = robot.model.createData()
    checked = 0
    for k in range(1, 400):
        ctrl.tick(k, k * 1e-3, q[k], np.zeros(robot.n_cables), T_plan[k])
        if ctrl.status != 0 or k % 40:
            continue
        th, dth = ctrl.estimator.theta.copy(), ctrl.estimator.dtheta.copy()
        M = pin.crba(robot.model, data, th)
        M = np.triu(M) + np.triu(M, 1).T
        N = pin.nonLinearEffects(robot.model, data, th, dth)
        W = robot.structure_matrix(th)
        np.testing.assert_allclose(W @ ctrl.T_d, M @ ctrl._acc + N, rtol=1e-8, atol=1e-8)
        checked += 1
    assert checked >= 5


@pytest.mark.slow
def test_ctc_tracks_the_nominal_task():
    robot = generic_robot("planar_2r")
    s = summarize(run_scenario(robot, "nominal", controller="ctc")[0].result)
    assert not failed_checks(s)
    assert s["rms_error_theta_rad"] < 1e-4
