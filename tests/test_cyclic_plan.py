"""Constant-memory plans: a cyclic reference (one period, repeated) against the same
reference evaluated at every tick, and the window that holds what is not periodic.

The full reference is built by direct evaluation of the trajectory at every tick (no
tiling, no wrap), and the controller's filters are checked against the tick-by-tick
:class:`RateFilter` (not the vectorised one the tables use)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from problems import generic_robot, leg_robot

import mbcdr_pin.sim.scenarios as scenarios
from mbcdr_pin.control.smc_reentry import ReentrySMC
from mbcdr_pin.estimation.rate_filter import RateFilter, settle_ticks
from mbcdr_pin.plan.reference import build_reference, sampled_reference
from mbcdr_pin.plan.task import task_trajectory
from mbcdr_pin.sim.options import merge_options
from mbcdr_pin.sim.scenarios import make_controller, run_scenario

TABLES = ("_W", "_U", "_q_ref", "_dq_ref", "_ddq_ref", "T_plan", "_dq_d", "_ddq_d",
          "_dq_d_est_plan", "_X_r", "_P")


def direct_reference(robot, traj, K, dt):
    """The reference at every tick, evaluated directly (what the cyclic one stands for)."""
    ref = build_reference(robot, traj, traj.t0 + np.arange(K) * dt)
    return replace(ref, t=np.arange(K) * dt)


@pytest.mark.parametrize("settle", [1, 5, 100])
def test_settle_ticks_is_the_shortest_forgetting_time(settle):
    """(1 - alpha)^L < 2^-60 at L = settle_ticks(alpha), not two ticks earlier."""
    alpha = 1.0 - 2.0 ** (-60.0 / settle) * 0.999 if settle > 1 else 1.0
    L = settle_ticks(alpha)
    if alpha < 1.0:
        assert (1.0 - alpha) ** L < 2.0 ** -60
        assert (1.0 - alpha) ** (L - 2) >= 2.0 ** -60
    else:
        assert L == 1


@pytest.mark.slow
def test_sampled_reference_of_a_periodic_task_holds_one_period():
    robot = generic_robot("planar_2r")
    traj = task_trajectory(robot).trajectory
    dt = 1e-3
    P = int(round(traj.period / dt))
    short, long = (sampled_reference(robot, traj, c * P + 7, dt) for c in (3, 300))
    assert short.cyclic and long.cyclic
    assert short.rows == long.rows == P
    assert len(long) == 300 * P + 7
    full = direct_reference(robot, traj, 3 * P + 7, dt)
    for name in ("theta", "dtheta", "ddtheta", "q", "dq", "ddq", "U", "W"):
        np.testing.assert_allclose(short.take(name, 0, 3 * P + 7), getattr(full, name),
                                   rtol=0, atol=1e-9)


def _pair(name, periods=3, extra=11):
    robot = leg_robot() if name == "leg" else generic_robot(name)
    opts = merge_options(robot, "nominal")
    traj = task_trajectory(robot).trajectory
    dt = opts.dt_control
    P = int(round(traj.period / dt))
    K = periods * P + extra
    cyc = sampled_reference(robot, traj, K, dt)
    assert cyc.cyclic and cyc.rows == P
    ctrls = [make_controller(robot, r, opts, "smc-reentry")
             for r in (cyc, direct_reference(robot, traj, K, dt))]
    for c in ctrls:
        assert isinstance(c, ReentrySMC)
        c.match_rate_filter(dt, opts.encoder.cutoff_hz)
        c.reset()
    return robot, opts, ctrls, K, P


def _scale(a):
    return 1e-9 * max(1.0, float(np.max(np.abs(a))))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["planar_2r", "leg"])
def test_cyclic_tables_equal_the_whole_run_tables(name):
    """Every tick reads the same plan from one period as from the whole run, before and
    after a re-plan that starts in the third period."""
    robot, opts, (cyc, full), K, P = _pair(name)
    assert cyc.T_plan.shape[0] < 2 * P and full.T_plan.shape[0] >= K

    def compare(k0):
        # from tick k0 (the tables answer for the ticks to come) to the end, the last two
        # ticks aside: the whole run's stretch rates are one-sided there, the cyclic ones
        # central (the task goes on after the run)
        for t in TABLES:
            a, b = cyc.table(t, k0, K - 2), full.table(t, k0, K - 2)
            np.testing.assert_allclose(a, b, rtol=0, atol=_scale(b), err_msg=t)

    compare(0)
    # a re-plan from an estimate off the task, in the third period
    k = 2 * P + 3
    n = robot.n_dof
    for c in (cyc, full):
        q, dq, T = c.desired(k)
        c.estimator.initialise(q + 2e-3, dq, T, c.table("_X_r", k, k + 1)[0, :n] + 0.01)
        c._replan(k, T, dq)
    assert cyc.reentries[0].duration == full.reentries[0].duration
    compare(k)
    assert cyc.T_plan.shape[0] < 2 * P + math.ceil(3.0 / opts.dt_control)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["arm2_6c", "leg"])
def test_window_rates_continue_the_filter_to_the_end(name):
    """After a re-plan the matched filters' outputs, window and table alike, are the
    filter run tick by tick from the re-plan to the end of the run (RateFilter.update)."""
    robot, opts, (cyc, _), K, P = _pair(name, periods=3)
    k = P + 5
    q, dq, T = cyc.desired(k)
    n = robot.n_dof
    cyc.estimator.initialise(q + 1e-3, dq, T, cyc.table("_X_r", k, k + 1)[0, :n] + 5e-3)
    rate0 = dq + 0.3                                  # the encoders' rate at the re-plan
    cyc._replan(k, T, rate0)
    q_plan = cyc.table("_q_ref", k, K) - cyc.table("T_plan", k, K) * cyc._inv_kr
    f = RateFilter(robot.n_cables, opts.dt_control, opts.encoder.cutoff_hz)
    f.reset(q_plan[0], rate0)
    want = [rate0.copy()] + [f.update(x).copy() for x in q_plan[1:]]
    got = cyc.table("_dq_d_est_plan", k, K)
    np.testing.assert_allclose(got, np.array(want), rtol=0, atol=1e-9)
    assert cyc._win[1] < K                           # the window closed before the end


@pytest.mark.slow
def test_a_run_on_one_period_equals_the_run_on_every_tick(monkeypatch):
    """The closed loop (smc-reentry, re-planned at the start, supervisor on) on the cyclic
    reference against the same run on the reference evaluated at every tick."""
    robot = generic_robot("planar_2r")
    span = task_trajectory(robot).span
    opts = merge_options(robot, "convergence", {"duration": 3.2 * span})
    cyc = run_scenario(robot, opts, controller="smc-reentry")[0].result
    monkeypatch.setattr(scenarios, "sampled_reference",
                        lambda r, traj, K, dt: direct_reference(r, traj, K, dt))
    full = run_scenario(robot, opts, controller="smc-reentry")[0].result
    assert len(cyc.meta["controller_events"]) >= 1
    assert cyc.meta["controller_events"] == full.meta["controller_events"]
    for name in ("theta", "q", "tau", "T", "q_d", "q_task", "theta_d"):
        # the last two ticks aside (the stretch rates at the run's end, above)
        a, b = cyc.arrays[name][:-2], full.arrays[name][:-2]
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-9 * max(1.0, np.abs(b).max()),
                                   err_msg=name)


@pytest.mark.slow
def test_plan_memory_does_not_grow_with_the_run():
    """The controller's tables for 30 periods are those for 3 (one period and a window)."""
    robot = generic_robot("arm2_6c")
    opts = merge_options(robot, "nominal")
    traj = task_trajectory(robot).trajectory
    dt = opts.dt_control
    P = int(round(traj.period / dt))
    sizes = []
    for periods in (3, 30):
        c = make_controller(robot, sampled_reference(robot, traj, periods * P, dt), opts)
        c.match_rate_filter(dt, opts.encoder.cutoff_hz)
        c.reset()
        sizes.append(sum(getattr(c, t).nbytes for t in c._TABLES) + c.q_task.nbytes)
    assert sizes[0] == sizes[1]


def test_preflight_estimates_one_period_of_plan_and_the_whole_file(tmp_path, monkeypatch):
    """The estimate of a periodic task's memory does not grow with the run; its file's
    does, and a run whose file would not fit on the disk is refused."""
    import mbcdr_pin.sim.preflight as pf
    from mbcdr_pin.sim.preflight import file_bytes, preflight

    robot = generic_robot("arm2_6c")
    task = task_trajectory(robot)
    est = {}
    for periods in (10, 100):
        opts = merge_options(robot, "nominal", {"duration": periods * task.span})
        est[periods] = preflight(robot, opts, task, tension=False, streamed=True,
                                 out_dir=tmp_path)
        assert not est[periods].refusals
    assert est[10].memory_bytes == est[100].memory_bytes
    assert file_bytes(robot, 100_001) == 10 * file_bytes(robot, 10_001) - 9 * file_bytes(
        robot, 1)
    # with 10 MB free, a run of 1000 periods is refused for its file
    monkeypatch.setattr(pf, "_free_disk", lambda path: 10 * 2**20)
    ticks = int(round(1000 * task.span / opts.dt_control)) + 1
    assert file_bytes(robot, ticks) > 0.9 * 10 * 2**20
    opts = merge_options(robot, "nominal", {"duration": 1000 * task.span})
    (why,) = preflight(robot, opts, task, tension=False, streamed=True,
                       out_dir=tmp_path / "new").refusals
    assert "free there" in why and f"{1000 * task.span:g} s" in why
