"""Reports a safety engineer can trust (issue 21, part 5).

* Fabricated records with a known excursion, a known episode above t_max and a known
  moment of rest: the events, the judged state and every failure line are checked
  against the numbers the record was built with (no simulator involved).
* Real fault runs: every built-in fault scenario on the shipped leg and on a non-leg
  arm; the supervisor's diagnosis must name the injected fault (its class and its
  cable), and the judged final state is recomputed here from the logged arrays.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from judged import FAULT_CHECKS, check_fault_report
from problems import generic_robot

from mbcdr_pin.report.metrics import episode_events, failed_checks, summarize
from mbcdr_pin.report.outputs import EVENT_KEYS, events_jsonl
from mbcdr_pin.safety.diagnosis import DIAGNOSES
from mbcdr_pin.sim.options import merge_options
from mbcdr_pin.sim.result import Result
from mbcdr_pin.sim.scenarios import plan_scenario, run_planned
from mbcdr_pin.variants import FAULTS

DT = 1e-3
T_FAULT, T_TRIP = 0.5, 0.502
#: The fabricated excursion: joint "swing" leaves [-1, 1] rad by 0.3 rad sin-shaped over
#: (0.8, 1.2) s, its peak at 1.0 s; cable "front" above its t_max of 100 N over
#: [0.9, 0.95] s, peak 130 N at 0.92 s; the limb at rest from 1.4 s.
EXC_START, EXC_PEAK, EXC_END, EXC_BY = 0.8, 1.0, 1.2, 0.3
OVER_START, OVER_PEAK_T, OVER_END, OVER_PEAK = 0.9, 0.92, 0.95, 130.0
REST = 1.4


def fabricated(*, claimed: str = "stopped", excursion: bool = True, over: bool = True,
               rest: float | None = REST, diagnosis: dict | None = None,
               duration: float = 2.0) -> Result:
    """A record of two joints (``swing`` revolute in [-1, 1] rad, ``slide`` prismatic in
    [0, 0.2] m) and three cables (t_max 100 N), cable ``back`` breaking at T_FAULT; the
    supervisor trips at T_TRIP and claims ``claimed`` at the end."""
    t = np.round(np.arange(0.0, duration + 0.5 * DT, DT), 9)
    K = t.size
    theta = np.zeros((K, 2))
    dtheta = np.zeros((K, 2))
    theta[:, 1] = 0.1
    moving = t < (rest if rest is not None else np.inf)
    dtheta[moving, 0] = 0.2                      # faster than the rest speed, 0.05 rad/s
    if excursion:
        w = (t > EXC_START) & (t < EXC_END)
        theta[w, 0] = 1.0 + EXC_BY * np.sin(np.pi * (t[w] - EXC_START) / (EXC_END - EXC_START))
    T = np.full((K, 3), 50.0)
    T[t >= T_FAULT - 1e-9, 2] = 0.0
    if over:
        w = (t >= OVER_START - 1e-9) & (t <= OVER_END + 1e-9)
        T[w, 0] = OVER_PEAK - 1000.0 * (t[w] - OVER_PEAK_T) ** 2
    code = np.zeros(K, dtype=np.int8)
    code[t >= T_TRIP - 1e-9] = 3                  # controlled descent
    if claimed == "stopped" and rest is not None:
        code[t >= rest + 0.05 - 1e-9] = 4
    zeros = np.zeros((K, 3))
    arrays = {"t": t, "theta": theta, "dtheta": dtheta, "theta_d": theta.copy(),
              "q": zeros, "q_d": zeros, "T": T, "tau": zeros, "status": np.zeros(K, np.int8),
              "safety_state": code}
    events = [{"t": T_TRIP, "kind": "tension", "source": "back",
               "detail": "load cell reads 0.0 N, outside [5.0, 105.0] N",
               "state": "protective_stop"},
              {"t": T_TRIP, "kind": "state", "source": "supervisor",
               "detail": "controlled descent without back", "state": "controlled_descent"}]
    meta = {"joint_names": ["swing", "slide"], "joint_kinds": ["revolute", "prismatic"],
            "cable_names": ["front", "side", "back"], "t_max": [100.0] * 3,
            "t_min": [10.0] * 3, "dt_control": DT, "scenario": "cable-break",
            "faults": [{"kind": "cable-break", "t_s": T_FAULT, "cable": "back",
                        "cable_index": 2, "size": None, "injected_s": T_FAULT}],
            "safety": {"events": events, "trip_time_s": T_TRIP,
                       "stop_time_s": None, "final_state": claimed,
                       "diagnosis": diagnosis or {"kind": "cable-break", "cable": "back",
                                                  "detail": "cable break of back"},
                       "settings": {"rom_lower": [-1.0, 0.0], "rom_upper": [1.0, 0.2],
                                    "rest_speed": 0.05}}}
    return Result(arrays=arrays, meta=meta)


# ----------------------------------------------------------------------------------------
# Fabricated records: the numbers they were built with
# ----------------------------------------------------------------------------------------
def test_events_hold_the_excursion_the_episode_above_t_max_and_the_rest():
    res = fabricated()
    rows = [json.loads(line) for line in events_jsonl(res).splitlines()]
    assert all(tuple(r) == EVENT_KEYS for r in rows)
    assert [r["t"] for r in rows] == sorted(r["t"] for r in rows)
    (exc,) = [r for r in rows if r["kind"] == "rom_excursion"]
    assert exc["source"] == "swing" and exc["unit"] == "rad"
    assert exc["t"] == pytest.approx(EXC_START + DT) and exc["t_end"] == \
        pytest.approx(EXC_END - DT)
    assert exc["peak"] == pytest.approx(EXC_BY, abs=1e-9)
    assert exc["state"] == "controlled_descent"
    (over,) = [r for r in rows if r["kind"] == "over_t_max"]
    assert over["source"] == "front" and over["unit"] == "N"
    assert over["t"] == pytest.approx(OVER_START) and over["t_end"] == pytest.approx(OVER_END)
    assert over["peak"] == pytest.approx(OVER_PEAK)
    (rest,) = [r for r in rows if r["kind"] == "at_rest"]
    assert rest["t"] == pytest.approx(REST)
    assert rows[0]["kind"] == "fault:cable-break" and rows[0]["t"] == T_FAULT
    # the supervisor's own events are kept as they were
    assert [r["kind"] for r in rows if r["t"] == T_TRIP] == ["tension", "state"]


def test_two_swings_past_a_limit_closer_than_the_gap_are_one_excursion():
    res = fabricated(excursion=False, over=False)
    th = res.arrays["theta"]
    t = res.arrays["t"]
    th[(t > 1.0) & (t < 1.02), 0] = 1.1           # out, back in for 20 ms, out again
    th[(t > 1.04) & (t < 1.06), 0] = 1.2
    th[(t > 1.5) & (t < 1.51), 0] = -1.05          # a second excursion, 0.44 s later
    ex = [e for e in episode_events(res) if e["kind"] == "rom_excursion"]
    assert [(e["t"], e["t_end"]) for e in ex] == [
        pytest.approx((1.001, 1.059)), pytest.approx((1.501, 1.509))]
    assert [e["peak"] for e in ex] == [pytest.approx(0.2), pytest.approx(0.05)]


def test_the_judged_state_and_the_failure_lines_name_joint_unit_and_time():
    s = summarize(fabricated(claimed="stopped"))
    assert s["supervisor_state"] == "stopped"
    assert s["final_state"] == "beyond_range" and s["state_agrees"] is False
    exc = s["rom_excursion"]
    assert exc["joint"] == "swing" and exc["unit"] == "rad"
    assert exc["by"] == pytest.approx(EXC_BY, abs=1e-9)
    assert exc["start_s"] == pytest.approx(EXC_START + DT)
    assert exc["peak_s"] == pytest.approx(EXC_PEAK)
    over = s["over_t_max_after_fault"]
    assert over["cable"] == "front" and over["peak_n"] == pytest.approx(OVER_PEAK)
    assert s["at_rest_s"] == pytest.approx(REST)
    assert s["stop_time_s"] == pytest.approx(REST - T_FAULT)
    lines = failed_checks(s, FAULT_CHECKS)
    assert "joint swing left its range of motion by 0.3 rad at t = 0.801 s (its largest " \
           "excursion after the fault, at t = 1.000 s; range [-1.00, 1.00] rad)" in lines
    assert "the supervisor reports stopped, but joint swing left its range of motion by " \
           "0.3 rad after the fault (judged beyond_range)" in lines
    over_line = next(x for x in lines if "above t_max" in x)
    assert "at t = 0.900 s on cable front" in over_line and "130.0 N" in over_line


def test_a_limb_at_rest_inside_its_limits_is_stopped_and_agrees_only_with_stopped():
    s = summarize(fabricated(claimed="stopped", excursion=False, over=False))
    assert s["final_state"] == "stopped" and s["state_agrees"] is True
    assert failed_checks(s, FAULT_CHECKS) == []
    s = summarize(fabricated(claimed="safe_hold", excursion=False, over=False))
    assert s["final_state"] == "stopped" and s["state_agrees"] is False
    assert failed_checks(s, FAULT_CHECKS) == [
        "the supervisor reports safe_hold, but the limb has been at rest since "
        "t = 1.400 s (judged stopped)"]


def test_a_limb_still_moving_names_the_joint_and_its_speed():
    s = summarize(fabricated(claimed="controlled_descent", excursion=False, over=False,
                             rest=None))
    assert s["final_state"] == "moving" and s["state_agrees"] is True
    assert failed_checks(s, FAULT_CHECKS) == [
        "the limb is not at rest by the end of the run: joint swing moves at 0.200 rad/s "
        "at t = 2.000 s"]
    s = summarize(fabricated(claimed="stopped", excursion=False, over=False, rest=None))
    assert s["state_agrees"] is False


def test_a_wrong_diagnosis_fails_and_names_both():
    s = summarize(fabricated(excursion=False, over=False, diagnosis={
        "kind": "encoder-glitch", "cable": "back", "detail": "encoder glitch of back"}))
    assert "the supervisor diagnosed encoder-glitch of back, but the fault was " \
           "cable-break of back (encoder glitch of back)" in failed_checks(s, FAULT_CHECKS)
    s = summarize(fabricated(excursion=False, over=False, diagnosis={
        "kind": "cable-break", "cable": "front", "detail": "cable break of front"}))
    assert any(x.startswith("the supervisor diagnosed cable-break of front, but the fault "
                            "was cable-break of back") for x in failed_checks(s, FAULT_CHECKS))


#: The built-in faults (a test registers its own, named ``test-...``, for a while).
BUILT_IN = [spec.name for spec in FAULTS if not spec.name.startswith("test-")]


def test_every_fault_kind_is_a_class_the_supervisor_can_name():
    assert set(BUILT_IN) <= set(DIAGNOSES)


# ----------------------------------------------------------------------------------------
# Real fault runs: the diagnosis, and the judged state from the logged arrays
# ----------------------------------------------------------------------------------------
#: The run after the fault: long enough for the trip (every built-in fault is detected
#: within 25 ms of its strike), short enough to keep the test fast.
TAIL = 0.06


@pytest.fixture(scope="module")
def arm():
    return generic_robot("arm2_6c")


def fault_run(robot, kind: str) -> Result:
    """The fault scenario ``kind`` as ``mbcdr run --scenario`` runs it (its preset moment
    and cable), to TAIL seconds after its fault; ``overspeed``, whose fault is the whole
    motion, over one cycle of the task it plays."""
    (run,) = plan_scenario(robot, merge_options(robot, kind))
    if run.faults:
        run.duration = run.faults[0].time + TAIL
    else:
        run.duration = min(run.duration, float(run.info["period"]))
    return run_planned(run).result


@pytest.mark.slow
@pytest.mark.parametrize("kind", BUILT_IN)
def test_the_diagnosis_names_the_injected_fault_on_an_arm(arm, kind):
    """Every built-in fault on the two-joint arm of six cables (the leg's runs:
    test_safety.py's); the judged state recomputed from its arrays."""
    res = fault_run(arm, kind)
    check_fault_report(res, summarize(res), kind)
