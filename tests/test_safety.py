"""The safety supervisor (issue 12): monitors, faults, the state machine, the events.

Every fault scenario is a simulated run on a model; its figures come from the true state
(:mod:`mbcdr_pin.report.metrics`), not from the supervisor's view. The monitors are also
fed readings directly, one at a time, to show that each trips on its own signal.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest
from judged import check_fault_report
from problems import MODELS, generic_robot, leg_robot

from mbcdr_pin import CableRobot
from mbcdr_pin.report.metrics import failed_checks, summarize
from mbcdr_pin.report.outputs import EVENT_KEYS, events_jsonl, write_outputs
from mbcdr_pin.safety import STATES, Supervisor, resolve_settings
from mbcdr_pin.sim.options import merge_options
from mbcdr_pin.sim.scenarios import SCENARIOS, make_controller, run_scenario
from mbcdr_pin.variants import FAULTS

# one xdist worker runs this module (make test: --dist loadgroup): its leg_faults fixture
# simulates every fault once, which each worker that ran one of its tests would repeat
pytestmark = pytest.mark.xdist_group("safety")

LEG_6C = MODELS / "leg_6c.yaml"


def fault_run(robot: CableRobot, scenario: str, **fault):
    opts = merge_options(robot, scenario, {"fault": fault} if fault else None)
    (run,) = run_scenario(robot, opts)
    return run.result, summarize(run.result), run.checks


@pytest.fixture(scope="module")
def leg():
    return leg_robot()


@pytest.fixture(scope="module")
def leg_faults(leg):
    return {spec.name: fault_run(leg, spec.name) for spec in FAULTS    # every built-in
            if not spec.name.startswith("test-")}


# ----------------------------------------------------------------------------------------
# Each fault is detected, by the monitor that watches its signal
# ----------------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("scenario,monitors,within", [
    ("cable-break", {"tension"}, 0.005),
    ("encoder-freeze", {"encoder_frozen", "joint_speed", "encoder_jump", "residual"}, 0.010),
    ("encoder-glitch", {"encoder_jump"}, 0.010),
    ("load-cell-bias", {"residual", "winch_model"}, 0.05),
    ("motor-loss", {"motor", "encoder_frozen", "encoder_jump", "winch_model", "winch_speed",
                    "tension"},
     0.010),
    ("e-stop", {"e_stop"}, 0.001),
])
def test_each_fault_is_detected_by_its_monitor(leg_faults, scenario, monitors, within,
                                               capsys):
    res, s, _ = leg_faults[scenario]
    first = next(e for e in res.meta["safety"]["events"]
                 if e["kind"] not in ("state", "overrun", "blame", "diagnosis"))
    with capsys.disabled():
        print(f"\n{scenario}: {first['kind']} ({first['source']}) after "
              f"{s['detection_latency_s'] * 1e3:.1f} ms, at rest "
              f"{s['stop_time_s']} s later, beyond the range of motion by "
              f"{s['max_joint_excursion_beyond_rom_rad']:.4f}, peak tension after "
              f"{s['tension_max_after_fault_n']:.1f} N, {s['final_state']}")
    assert first["kind"] in monitors
    assert s["detection_latency_s"] <= within + 1e-9
    assert s["protective_stop_s"] >= s["fault_time_s"] - 1e-9     # never before the fault


@pytest.mark.slow
@pytest.mark.parametrize("kind", [s.name for s in FAULTS if not s.name.startswith("test-")])
def test_the_diagnosis_names_the_injected_fault_on_the_leg(leg_faults, kind):
    """The supervisor's diagnosis names every built-in fault and its cable, and the
    summary's final state is the one the logged arrays show (tests/judged.py)."""
    res, s, _ = leg_faults[kind]
    check_fault_report(res, s, kind)


def test_overspeed_trips_the_speed_monitor(leg_faults):
    res, s, _ = leg_faults["overspeed"]
    first = next(e for e in res.meta["safety"]["events"] if e["kind"] not in
                 ("state", "overrun", "blame", "diagnosis"))
    assert first["kind"] == "joint_speed"
    # the trip happens once a joint is faster than its limit (the true speed at the trip)
    limits = np.array(res.meta["safety"]["settings"]["joint_speed"])
    a = res.arrays
    k = int(np.searchsorted(a["t"], s["protective_stop_s"] - 1e-9))
    assert np.any(np.abs(a["dtheta"][k - 5:k + 1]) > 0.95 * limits)
    assert s["supervisor_state"] == "stopped"


@pytest.mark.slow
@pytest.mark.parametrize("scenario", ["nominal", "noise", "mass-mismatch"])
@pytest.mark.parametrize("model", ["leg", "planar_2r"])
def test_no_false_alarm_over_three_cycles(scenario, model):
    robot = leg_robot() if model == "leg" else generic_robot(model)
    for run in run_scenario(robot, scenario):
        safety = run.result.meta["safety"]
        stops = [e for e in safety["events"] if e["kind"] != "overrun"]
        assert stops == [], stops
        assert safety["final_state"] == "running"
        assert np.all(run.result.arrays["safety_state"] == 0)
        assert run.result.duration >= 3 * run.result.meta["period"] - 1e-9


# ----------------------------------------------------------------------------------------
# Targets (issue 12) as properties of the runs
# ----------------------------------------------------------------------------------------
def test_cable_break_is_detected_within_5_ms(leg_faults):
    res, s, _ = leg_faults["cable-break"]
    assert s["detection_latency_s"] <= 0.005
    assert s["fault"]["cable"] == "heel"          # the worst case of the search (preset)


@pytest.mark.xfail(strict=True, reason=(
    "not met: on the shipped leg (m - n = 1) a broken heel cable leaves one direction of "
    "the chain that no remaining cable can pull against; the winches brake where they "
    "were, and the limb is not at rest within 1 s inside its range (heel at 68 % of the "
    "cycle; mbcdr faults gives the figures of every single fault). Remove this mark when "
    "it passes."))
def test_cable_break_leg_at_rest_within_1_s_inside_the_range(leg_faults):
    res, s, _ = leg_faults["cable-break"]
    assert s["stop_time_s"] is not None and s["stop_time_s"] <= 1.0
    assert s["max_joint_excursion_beyond_rom_rad"] == 0.0
    assert s["tension_max_after_fault_n"] <= float(np.max(res.meta["t_max"]))


def test_encoder_freeze_detected_within_10_ms(leg_faults):
    _, s, _ = leg_faults["encoder-freeze"]
    assert s["detection_latency_s"] <= 0.010


def test_e_stop_to_rest_within_half_a_second(leg_faults):
    res, s, checks = leg_faults["e-stop"]
    assert s["detection_latency_s"] == pytest.approx(0.0, abs=1e-9)
    assert s["stop_time_s"] <= 0.5
    assert s["max_joint_excursion_beyond_rom_rad"] == 0.0
    assert s["final_state"] == "stopped"
    assert not failed_checks(s, checks)


@pytest.mark.slow
def test_six_cable_leg_holds_after_a_cable_break():
    """m - n = 3: losing the heel cable keeps force closure; the supervisor stops the leg
    and holds it, within 0.02 rad of the posture it chose."""
    robot = CableRobot.from_files(None, LEG_6C)
    assert robot.n_cables - robot.n_dof == 3
    res, s, _ = fault_run(robot, "cable-break", cable="heel")
    assert s["detection_latency_s"] <= 0.005
    assert s["final_state"] == "stopped"
    states = [e["state"] for e in res.meta["safety"]["events"] if e["kind"] == "state"]
    assert states[0] == "safe_hold"
    a = res.arrays
    hold = np.array(res.meta["safety"]["reaction"]["theta_hold"])
    k = int(np.searchsorted(a["t"], s["fault_time_s"] + s["stop_time_s"]))
    assert float(np.max(np.abs(a["theta"][k:] - hold))) <= 0.02
    assert s["tension_max_after_fault_n"] <= float(np.max(robot.t_max))


@pytest.mark.slow
def test_cable_break_on_a_two_joint_arm(capsys):
    robot = generic_robot("arm2_6c")
    res, s, _ = fault_run(robot, "cable-break")
    with capsys.disabled():
        print(f"\narm2_6c cable-break of {s['fault']['cable']}: detected after "
              f"{s['detection_latency_s'] * 1e3:.1f} ms, {s['final_state']}, at rest "
              f"{s['stop_time_s']} s later")
    assert s["detection_latency_s"] <= 0.005
    assert s["final_state"] in ("stopped", "safe_hold", "controlled_descent")
    assert s["tension_max_after_fault_n"] <= float(np.max(robot.t_max))


# ----------------------------------------------------------------------------------------
# The state machine and the events file
# ----------------------------------------------------------------------------------------
def _states(res):
    codes = res.arrays["safety_state"]
    changes = [int(codes[0])] + [int(c) for i, c in enumerate(codes[1:], 1)
                                 if c != codes[i - 1]]
    return [STATES[c] for c in changes]


def test_state_machine_transitions(leg_faults):
    assert _states(leg_faults["e-stop"][0]) == ["running", "safe_hold", "stopped"]
    assert _states(leg_faults["cable-break"][0])[:2] == ["running", "controlled_descent"]
    for res, _, _ in leg_faults.values():
        seq = _states(res)
        order = {"running": 0, "protective_stop": 1, "safe_hold": 2,
                 "controlled_descent": 2, "stopped": 3}
        assert all(order[a] < order[b] for a, b in zip(seq, seq[1:], strict=False))
        events = res.meta["safety"]["events"]
        trip = next(e for e in events
                    if e["kind"] not in ("state", "overrun", "blame", "diagnosis"))
        assert trip["state"] == "protective_stop"


def test_events_file_schema(leg_faults, tmp_path):
    res, s, _ = leg_faults["cable-break"]
    paths = write_outputs(tmp_path, res, s)
    lines = paths["events"].read_text().splitlines()
    assert lines == events_jsonl(res).splitlines()
    rows = [json.loads(line) for line in lines]
    assert rows and all(tuple(r) == EVENT_KEYS for r in rows)
    assert all(isinstance(r["t"], float) and math.isfinite(r["t"]) for r in rows)
    assert [r["t"] for r in rows] == sorted(r["t"] for r in rows)
    assert all(r["state"] in STATES for r in rows)
    assert rows[0]["kind"] == "fault:cable-break"
    assert rows[0]["t"] == pytest.approx(s["fault_time_s"])


# ----------------------------------------------------------------------------------------
# Each monitor, fed directly
# ----------------------------------------------------------------------------------------
class Bench:
    """A supervisor on the leg's SMC at rest on its reference, fed readings by hand."""

    def __init__(self, robot, **settings_overrides):
        opts = merge_options(robot, "nominal")
        from mbcdr_pin.plan.reference import sampled_reference
        from mbcdr_pin.plan.task import task_trajectory

        ref = sampled_reference(robot, task_trajectory(robot).trajectory, 200, 1e-3)
        self.ctrl = make_controller(robot, ref, opts, "smc-reentry")
        self.ctrl.match_rate_filter(1e-3, opts.encoder.cutoff_hz)
        self.ctrl.reset()
        speed = np.abs(ref.dtheta).max(axis=0)
        self.settings = replace(resolve_settings(robot, dt=1e-3, task_speed=speed,
                                                 encoder_step=None), **settings_overrides)
        from mbcdr_pin.control.gains import model_gains

        smc, pd = model_gains(robot, 1e-3)
        self.sup = Supervisor(robot, self.settings, self.ctrl, 1e-3, pd, float(smc.lam[0]))
        q, dq, T = self.ctrl.desired(0)
        self.q, self.dq, self.T = q, dq, T
        self.tau = -robot.winch.r * T
        self.ctrl.start(q, dq, T)
        self.sup.reset(q, dq, T, self.tau)
        self.k = 0

    def tick(self, q=None, dq=None, T=None, tau=None, tick_ns=20_000):
        """One tick at the reference sample k (optionally altered readings)."""
        k = self.k
        qk, dqk, Tk = self.ctrl.desired(k)
        q = qk if q is None else q
        dq = dqk if dq is None else dq
        T = Tk if T is None else T
        cmd = self.ctrl.tick(k, k * 1e-3, q, dq, T).copy()
        cmd = cmd if tau is None else tau
        self.sup.check(k, k * 1e-3, q, dq, T, cmd, self.tau, tick_ns)
        self.k += 1
        return self.sup


@pytest.mark.parametrize("model", ["leg", "arm2_6c"])
@pytest.mark.parametrize("monitor", ["tension", "winch_speed", "torque", "encoder_jump",
                                     "overrun"])
def test_each_monitor_trips_on_its_signal(model, monitor):
    robot = leg_robot() if model == "leg" else generic_robot(model)
    # a winch rate far off the command is also what the frozen-encoder and winch-model
    # checks see: they are set aside so that the speed check is the one tested
    # the bench applies the torque of its first tick throughout, which the motor check
    # would see as a drive that does not follow its command: it is set aside
    b = Bench(robot, motor=1e9, **({"frozen_rate": 1e9, "winch_model": 1e9}
                                   if monitor == "winch_speed" else {}))
    for _ in range(5):
        b.tick()
    assert b.sup.state_name == "running"
    m = robot.n_cables
    k = b.k
    q, dq, T = b.ctrl.desired(k)
    for _ in range(60):
        q, dq, T = b.ctrl.desired(b.k)
        if monitor == "tension":
            T = T.copy()
            T[0] = 0.0
            sup = b.tick(T=T)
        elif monitor == "winch_speed":
            dq = dq.copy()
            dq[1] = 2.0 * b.settings.winch_speed[1]
            sup = b.tick(dq=dq)
        elif monitor == "torque":
            sup = b.tick(tau=np.full(m, float(np.max(robot.winch.torque_max))))
        elif monitor == "encoder_jump":
            q = q.copy()
            q[2] += 10.0 * b.settings.encoder_jump[2]
            sup = b.tick(q=q)
        else:
            sup = b.tick(tick_ns=int(5e6))                    # 5 ms of CPU in a 1 ms tick
        if monitor == "overrun":
            break
        if sup.state_name != "running":
            break
    kinds = [e["kind"] for e in b.sup.events]
    assert monitor in kinds
    if monitor == "overrun":                       # warn only, by default
        assert b.sup.state_name == "running"
    else:
        assert b.sup.state_name != "running"
        hold = b.settings.holds.get(monitor if monitor != "winch_speed" else "winch_speed")
        assert b.k - k <= int(math.ceil(hold / 1e-3 - 1e-9)) + 2


@pytest.mark.parametrize("model", ["leg", "arm2_6c"])
def test_the_motor_monitor_judges_the_command_the_drive_applied(model):
    """A device that lost a command goes on applying an earlier one: compared with the
    supervisor's own last command the drive looks failed; compared with the command the
    device says it applied (``Supervisor.commanded``) it is not, and a winch that then
    applies nothing of that command still trips the monitor, naming its cable."""
    robot = leg_robot() if model == "leg" else generic_robot(model)
    m = robot.n_cables
    tmax = np.asarray(robot.winch.torque_max, float) * np.ones(m)
    step = 5.0 * 0.02 * tmax                     # five times the default band (2 %)

    def run(told: bool, lose_motor: bool = False) -> Supervisor:
        # the other monitors that read the torques are set aside: only the motor's judges
        b = Bench(robot, winch_model=1e9, frozen_rate=1e9)
        held = b.tau.copy()
        for k in range(40):
            q, dq, T = b.ctrl.desired(k)
            b.ctrl.tick(k, k * 1e-3, q, dq, T)
            # from tick 5 on the supervisor commands held + step, which never reaches the
            # drive: it goes on applying the command of tick 4 (held)
            cmd = held if k < 5 else held + step
            applied = held.copy()
            if lose_motor and k >= 20:
                applied[1] = 0.0                 # winch 1's motor lost power
            if told:
                b.sup.commanded(held)
            b.sup.check(k, k * 1e-3, q, dq, T, cmd, applied, 20_000)
            if b.sup.state_name != "running":
                break
        return b.sup

    untold = run(told=False)
    assert untold.state_name != "running" and untold.events[0]["kind"] == "motor"
    told = run(told=True)
    assert told.state_name == "running", told.events
    lost = run(told=True, lose_motor=True)
    assert lost.state_name != "running"
    assert lost.events[0]["kind"] == "motor"
    assert lost.events[0]["source"] == robot.cable_names[1]
    assert lost.trip_time is not None and lost.trip_time >= 0.020


def test_e_stop_input_and_rom(leg):
    b = Bench(leg)
    b.tick()
    b.sup.e_stop()
    b.tick()
    assert [e["kind"] for e in b.sup.events][:1] == ["e_stop"]
    # the range of motion: an estimate outside it trips at once
    b = Bench(leg)
    for _ in range(3):
        b.tick()
    b.sup.estimator.x[0] = b.settings.rom_upper[0] + 0.01
    b.sup.estimator._same_sample = True                  # keep that estimate this tick
    b.tick()
    assert "rom" in [e["kind"] for e in b.sup.events]


def test_safety_section_sets_thresholds(tmp_path):
    import yaml

    from mbcdr_pin.config.resources import default_cables
    from mbcdr_pin.exceptions import ConfigError

    d = yaml.safe_load(default_cables().read_text())
    d["robot"] = str((default_cables().parent / d["robot"]).resolve())
    d["safety"] = {"tension_band": 2.0, "rom": {"knee": [0.0, 1.5]}, "joint_speed": 4.0,
                   "overrun_action": "stop"}
    f = tmp_path / "c.yaml"
    f.write_text(yaml.safe_dump(d))
    robot = CableRobot.from_files(None, f)
    st = resolve_settings(robot, dt=1e-3, task_speed=np.ones(3), encoder_step=None)
    np.testing.assert_allclose(st.t_low, robot.t_min - 2.0)
    assert (st.rom_lower[1], st.rom_upper[1]) == (0.0, 1.5)
    np.testing.assert_allclose(st.joint_speed, 4.0)
    assert st.overrun_action == "stop"
    d["safety"] = {"rom": {"knee": [1.5, 0.0]}}
    f.write_text(yaml.safe_dump(d))
    with pytest.raises(ConfigError, match="safety.rom.knee"):
        CableRobot.from_files(None, f)
    d["safety"] = {"tension_bnd": 2.0}
    f.write_text(yaml.safe_dump(d))
    with pytest.raises(ConfigError, match="tension_bnd"):
        CableRobot.from_files(None, f)


def test_fault_scenarios_are_listed():
    for name in ("cable-break", "encoder-freeze", "encoder-glitch", "load-cell-bias",
                 "motor-loss", "e-stop", "overspeed"):
        assert SCENARIOS[name].fault == name
