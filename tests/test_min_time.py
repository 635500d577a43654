"""The near time-optimal re-entry (``mbcdr_pin/plan/min_time.py``) and its place in the
default controller: fallback, events, the damping lead, the residual monitor's floor.

Independent checks: the plan's tension margin by the tension-margin LP (scipy's linprog,
not the exact margins the planner checks with), its boundary conditions and its joint
accelerations by finite differences of the offset it returns, the damping lead against
a tension ramp worked by hand, the monitor's rows against the noise model's sigma.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from problems import generic_robot

from mbcdr_pin.control.smc_reentry import (
    ACCEL_SHARE,
    ReentrySMC,
    tension_accel_limit,
)
from mbcdr_pin.plan.min_time import plan_min_time
from mbcdr_pin.plan.reentry import plan_reentry
from mbcdr_pin.plan.reference import sampled_reference
from mbcdr_pin.plan.task import task_trajectory
from mbcdr_pin.report.metrics import summarize
from mbcdr_pin.report.outputs import events_jsonl
from mbcdr_pin.safety.monitors.residual import rows
from mbcdr_pin.safety.settings import RESIDUAL_SIGMAS, resolve_settings
from mbcdr_pin.sim.options import merge_options
from mbcdr_pin.sim.scenarios import convergence_offset, run_scenario
from mbcdr_pin.tension.margins import tension_margin_lp
from mbcdr_pin.variants import MonitorContext

DT = 1e-3
#: On the generic models the quintic is held back by the 100 rad/s² comfort bound, not
#: by the tensions; with a looser bound the tensions limit both, which is the case the
#: planner is for.
ACCEL = 1000.0


def _start(robot):
    traj = task_trajectory(robot).trajectory
    th0 = traj.evaluate(np.array([traj.t0]))[0][0].copy()
    for joint, d in convergence_offset(robot).items():
        th0[robot.joint_names.index(joint)] += d
    return traj, float(traj.t0), np.clip(th0, robot.lower, robot.upper)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["planar_2r", "arm5_locked3"])
def test_min_time_plan_is_shorter_and_keeps_its_margin(name, capsys):
    robot = generic_robot(name)
    traj, t0, th0 = _start(robot)
    n = robot.n_dof
    margin = 0.05 * float(np.min(robot.t_max - robot.t_min))
    quintic = plan_reentry(robot, traj, t0, th0, margin=margin, dt=DT, accel_max=ACCEL)
    plan = plan_min_time(robot.clone(), traj.evaluate, t0, th0, np.zeros(n), np.zeros(n),
                         margin=margin, dt=DT, d_max=quintic.duration,
                         accel_max=ACCEL_SHARE * ACCEL,
                         tension_accel=tension_accel_limit(robot, robot.t_max))
    assert plan is not None
    with capsys.disabled():
        print(f"\n{name}: min-time re-entry {plan.duration:.3f} s, quintic "
              f"{quintic.duration:.3f} s (margin {margin:.1f} N)")
    assert plan.duration < quintic.duration
    assert plan.duration / DT == pytest.approx(round(plan.duration / DT), abs=1e-9)
    # every tick keeps the margin, by the LP (not the planner's exact margins)
    t = t0 + np.arange(int(round(plan.duration / DT)) + 1) * DT
    th_d, dth_d, ddth_d = traj.evaluate(t)
    e, de, dde = plan.offset(t)
    data = robot.model.createData()
    worst = math.inf
    for k in range(t.size):
        th = th_d[k] + e[k]
        U = pin.rnea(robot.model, data, th, dth_d[k] + de[k], ddth_d[k] + dde[k])
        worst = min(worst, tension_margin_lp(robot.structure_matrix(th), U, robot.t_min,
                                             robot.t_max))
    assert worst >= margin - 1e-6
    # boundary conditions by finite differences of the offset: from the state at rest
    # with zero added jerk, onto the task with its acceleration
    h = 1e-5
    ee = plan.offset(t0 + np.array([0.0, h, 2 * h, 3 * h]))[0]
    np.testing.assert_allclose(ee[0], th0 - th_d[0], atol=1e-12)
    np.testing.assert_allclose((ee[1] - ee[0]) / h, -dth_d[0], atol=1e-3)
    d2 = (ee[2] - 2 * ee[1] + ee[0]) / h ** 2
    np.testing.assert_allclose(d2, -ddth_d[0], atol=0.05 * max(1.0, np.abs(ddth_d[0]).max()))
    tail = plan.offset(plan.t_end + np.array([-2 * h, -h, 0.0, DT]))[0]
    assert np.abs(tail).max() < 1e-9
    # the joint accelerations by differences, at most the planner's share (a little over
    # between its samples)
    fine = t0 + np.arange(0.0, plan.duration, 1e-4)
    pos = traj.evaluate(fine)[0] + plan.offset(fine)[0]
    acc = np.diff(pos, 2, axis=0) / 1e-8
    task_acc = np.abs(traj.evaluate(fine)[2]).max(axis=0)
    assert np.all(np.abs(acc).max(axis=0) <= 1.1 * np.maximum(ACCEL_SHARE * ACCEL, task_acc))


@pytest.mark.slow
def test_a_failed_plan_falls_back_to_the_quintic_and_says_so(monkeypatch):
    def broken(*args, **kwargs):
        raise ValueError("the LP solver is unavailable")

    monkeypatch.setattr("mbcdr_pin.control.smc_reentry.plan_min_time", broken)
    robot = generic_robot("planar_2r")
    opts = merge_options(robot, "convergence", {"duration": 0.2})
    res = run_scenario(robot, opts, controller="smc-reentry")[0].result
    (ev,) = res.meta.controller_events
    assert ev["planner"] == "quintic" and "failed" in ev["fallback"]
    s = summarize(res)
    assert s["reentry_planners"] == ["quintic"]
    (wall,) = s["reentry_plan_wall_s"]
    assert wall > 0.0
    assert s["convergence_time_counted_s"] == pytest.approx(s["convergence_time_s"] + wall)
    line = [x for x in events_jsonl(res).splitlines() if '"reentry"' in x]
    assert len(line) == 1 and "fallback to the quintic" in line[0] and "failed" in line[0]


@pytest.mark.slow
def test_the_quintic_planner_alone_is_a_choice():
    robot = generic_robot("planar_2r")
    opts = merge_options(robot, "convergence", {"duration": 0.15,
                                                "gains": {"reentry_planner": "quintic"}})
    res = run_scenario(robot, opts, controller="smc-reentry")[0].result
    (ev,) = res.meta.controller_events
    assert ev["planner"] == "quintic" and "fallback" not in ev
    assert res.meta.controller["reentry_planner"] == "quintic"


def test_damping_lead_of_a_tension_ramp():
    """T rising at a constant rate Tdot: the stretch that gives it through k d + c d' is
    (T - (c/k) Tdot)/k, so the winch pays out (c/k) Tdot/(k r) more and its rate is
    unchanged (the ramp has no second derivative)."""
    robot = generic_robot("planar_2r")
    traj = task_trajectory(robot).trajectory
    ref = sampled_reference(robot, traj, 200, DT)
    ctrl = ReentrySMC(robot, ref)
    m = robot.n_cables
    rate = np.linspace(100.0, 400.0, m)                        # N/s per cable
    T = 50.0 + np.arange(20)[:, None] * DT * rate
    q, dq = np.zeros((20, m)), np.zeros((20, m))
    lead_q, lead_dq = ctrl._damping_lead(q, dq, T)
    k, c, r = robot.stiffness, robot.damping, robot.winch.r
    np.testing.assert_allclose(lead_q, np.broadcast_to((c / k) * rate / (k * r), (20, m)),
                               rtol=1e-9)
    np.testing.assert_allclose(lead_dq, 0.0, atol=1e-9)


def test_residual_limit_is_never_below_the_length_noise():
    robot = generic_robot("arm2_6c")
    base = resolve_settings(robot, dt=DT, task_speed=np.ones(robot.n_dof), encoder_step=None)
    noisy = resolve_settings(robot, dt=DT, task_speed=np.ones(robot.n_dof),
                             encoder_step=None, length_std=1e-4)
    n, m = robot.n_dof, robot.n_cables
    for st, limit in ((base, base.residual), (noisy, max(base.residual,
                                                         RESIDUAL_SIGMAS * 1e-4))):
        blocks = rows(MonitorContext(robot, st, DT, n, m, m - n))
        assert len(blocks) == 2
        for b in blocks:
            np.testing.assert_allclose(b.const, limit)
    assert RESIDUAL_SIGMAS * 1e-4 > base.residual             # the floor did act
