r"""The numbers of a run (``summary.json``) and the checks that decide its exit status.

:func:`summarize` reduces a :class:`~mbcdr_pin.sim.result.Result` to flat numbers; every
one is defined in :data:`METRICS` (the README's table is built from the same text).
:func:`failed_checks` compares them with what the scenario allows and returns the causes
of failure, one line each: a run exits 0 only when the list is empty.

Errors are true-state errors (``q - q_d`` from the plant's winch angles, ``theta -
theta_d``), not the encoders' view, so that quantisation and noise neither hide nor fake
convergence. A non-finite error never counts as converged; a run that diverged reports
``diverged: true`` and no figure derived from the non-finite part.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from typing import Any, Final

import numpy as np

from ..exceptions import ResultError
from ..safety.states import REST_HOLD, STATES
from ..sim.checks import Checks
from ..sim.fields import CONVERGENCE_TOL, SLACK_TENSION
from ..sim.result import Block, Result

__all__ = ["AGREES", "CONDITIONAL_KEYS", "EPISODE_GAP", "JUDGED_STATES", "METRICS",
           "SUMMARY_KEYS", "Checks", "convergence_index", "episode_events", "failed_checks",
           "interaction_measures", "judged_state", "positive_work", "steady_window",
           "summarize", "tunnel_width"]

#: Every key of ``summary.json``, with its definition.
METRICS: Final = {
    "diverged": "the run stopped on a non-finite value, a tension beyond 10 x t_max or "
                "a speed beyond its physical bound (true/false)",
    "diverged_at_s": "time of the first unsound tick [s] (null if the run did not diverge)",
    "convergence_time_s": "first time from which max_j |q_j - q_d,j| stays below 1e-3 rad "
                          "to the end of the run, q_d the task's winch reference (never a "
                          "controller's re-planned one) [s]; null if the last tick is "
                          "above (not converged)",
    "convergence_time_joint_s": "the same for max_i |theta_i - theta_d,i| < 1e-3 rad, "
                                "theta_d the task's reference [s]",
    "rms_error_q_rad": "RMS of q - q_d over the ticks after convergence, or over the "
                       "steady-state window when the run converges after the window "
                       "starts or not at all [rad]",
    "max_error_q_rad": "max |q - q_d| over the same ticks [rad]",
    "max_error_q_cable": "the cable of that largest winch error",
    "rms_error_theta_rad": "RMS of theta - theta_d over the same ticks [rad or m]",
    "max_error_theta_rad": "max |theta - theta_d| over the same ticks [rad or m]",
    "ee_rms_error_m": "RMS distance of the end effector from its desired path, over the "
                      "same ticks [m] (only with end_effector:)",
    "interaction_torque_rms_nm": "RMS of the cables' true joint torque J_c(theta)^T T "
                                 "over the run, one value per joint [N m or N] (with a "
                                 "patient or an observer)",
    "interaction_torque_rms_per_cycle_nm": "the same per whole task period, one list per "
                                           "cycle [N m or N]",
    "patient_work_j": "the patient's positive work, the sum over the joints of the "
                      "integral of max(0, tau_patient,i dtheta_i) [J] (with a patient)",
    "robot_work_j": "the robot's positive work, the same with the cables' joint torque "
                    "[J] (with a patient or an observer)",
    "patient_work_per_cycle_j": "the patient's positive work per whole task period [J]",
    "robot_work_per_cycle_j": "the robot's positive work per whole task period [J]",
    "rms_error_intent_rad": "RMS of theta - theta_intent over the run, one value per "
                            "joint [rad or m] (with a patient)",
    "rms_error_reference_rad": "RMS of theta - theta_d over the run, one value per joint "
                               "[rad or m] (with a patient)",
    "guidance_per_cycle": "the impedance's stiffness per joint at the end of each cycle, "
                          "as the assist-as-needed rule set it [N m/rad or N/m] (with the "
                          "rule on)",
    "outside_tunnel_share": "the share of the run's ticks on which the end effector is "
                            "outside the path mode's tunnel, its true distance to the path "
                            "above the tunnel's width [-] (with the path mode)",
    "outside_tunnel_share_per_cycle": "the same per whole task period [-]",
    "rms_error_intent_per_cycle_rad": "the RMS error against the intent per whole task "
                                      "period, one list per cycle [rad or m]",
    "rms_error_reference_per_cycle_rad": "the RMS error against the reference per whole "
                                         "task period [rad or m]",
    "steady_window_s": "the steady-state window [start, end] [s]: the run's last task "
                       "period when the run lasts two periods or more, else its second "
                       "half",
    "steady_rms_error_theta_rad": "RMS of theta - theta_d over the steady-state window "
                                  "[rad or m]",
    "steady_max_error_theta_rad": "max |theta - theta_d| over the steady-state window "
                                  "[rad or m]",
    "steady_rms_error_q_rad": "RMS of q - q_d over the steady-state window [rad]",
    "transient_window_s": "the transient [start, end] [s]: from the start (the pulse's "
                          "start with a disturbance) to the joint-space convergence (the "
                          "recovery); to the end of the run if the state never gets back; "
                          "null if it never left the tolerance",
    "peak_accel_rad_s2": "per joint, max |d2theta/dt2| over the transient (central "
                         "differences of the recorded joint rates at the ticks) [rad/s^2 "
                         "or m/s^2]; null without a transient",
    "peak_jerk_rad_s3": "per joint, max |d3theta/dt3| over the transient (differences of "
                        "the same) [rad/s^3 or m/s^3]",
    "peak_accel_reference_rad_s2": "per joint, the task reference's own max "
                                   "|d2theta_d/dt2| over the same window, for comparison",
    "recovery_time_s": "with a disturbance: from the end of the pulse until max_i "
                       "|theta_i - theta_d,i| stays below 1e-3 rad [s] (0 if it already "
                       "is; null without a pulse or if it never gets back)",
    "recovery_time_winch_s": "the same in winch space, max_j |q_j - q_d,j| [s]",
    "reentries": "re-entries the controller planned (smc-reentry)",
    "reentry_durations_s": "their durations D [s]",
    "reentry_planners": "the planner each one used: min-time, or quintic (the planner "
                        "chosen, or the fallback of a failed or late min-time plan; "
                        "events.jsonl says why)",
    "reentry_plan_wall_s": "the wall time each plan took [s] (this machine's, with the "
                           "fallback's quintic; not deterministic)",
    "convergence_time_counted_s": "convergence_time_s plus the wall time of the plans "
                                  "made before the run's clock started (a start "
                                  "re-entry: the leg held at rest while it is planned) "
                                  "[s]; not deterministic",
    "reentry_infeasible": "re-entries whose tension margin could not be kept at any "
                          "duration up to 2 s (then the run fails its checks)",
    "first_infeasible_reentry": "the first of them: its start t0_s, the best margin_n "
                                "found and the required_margin_n (null if none)",
    "fault_time_s": "when the first injected fault struck [s] (fault scenarios; for "
                    "overspeed, when a joint first ran faster than its limit)",
    "fault": "the fault: kind, cable and size",
    "protective_stop_s": "when the supervisor tripped [s] (null if it did not)",
    "trip_cause": "the monitor that tripped, its channel and what it read",
    "detection_latency_s": "from the fault to the trip [s] (null if not detected)",
    "stop_time_s": "from the fault (or the trip, without a fault) until every joint speed "
                   "stays below the rest speed, 0.05 rad/s, to the end of the run [s]; null "
                   "if the limb is not at rest by then",
    "max_joint_excursion_beyond_rom_rad": "after the fault (the trip without one), the "
                                          "largest distance of a joint outside the "
                                          "range of motion [rad or m]; 0 inside",
    "tension_max_after_fault_n": "the largest actual tension after the fault [N]",
    "slack_events_before_fault": "slack ticks before the fault (a fault scenario checks "
                                 "these; after it the reaction is in charge)",
    "final_state": "what the limb did after the fault (the trip without one), judged "
                   "from the logged arrays: beyond_range (a joint left its range of "
                   "motion), else over_t_max (a cable above its t_max), else running (no "
                   "trip), stopped (at rest to the end of the run, for 50 ms at least) "
                   "or moving",
    "supervisor_state": "the supervisor's last state (running, protective_stop, "
                        "safe_hold, controlled_descent, stopped)",
    "state_agrees": "whether the supervisor's last state agrees with the judged one "
                    "(stopped with stopped, running with running, a reaction under way "
                    "with moving); a run whose states disagree fails its checks",
    "diagnosis": "the fault class the supervisor blamed at its trip, its cable and why "
                 "(kind, cable, detail; null if it did not trip)",
    "at_rest_s": "the time from which every joint speed stays below the rest speed to "
                 "the end of the run [s] (null if never)",
    "rom_excursion": "after the fault, the joint that left its range of motion the "
                     "most: joint, by (its largest distance outside), unit, start_s "
                     "(when it first left), peak_s, lower and upper (the range); null "
                     "inside",
    "over_t_max_after_fault": "after the fault, the cable the most above its t_max: "
                              "cable, peak_n, t_max_n, start_s (its first tick above), "
                              "peak_s; null if none",
    "moving_at_end": "when the limb is not at rest by the end of the run: the fastest "
                     "joint at the last tick, its speed, unit and time t_s",
    "supervisor_us_median": "median wall time of the supervisor's check while running "
                            "[us] (the reaction's ticks excluded)",
    "tension_min_n": "smallest actual cable tension of the run [N]",
    "tension_max_n": "largest actual cable tension of the run [N]",
    "slack_events": "ticks with any actual tension below 1 N",
    "slack_events_after_convergence": "the same after convergence (the whole run if not "
                                      "converged)",
    "first_slack_s": "time of the first slack tick [s] (null without slack)",
    "first_slack_cable": "the cable slack at that tick",
    "over_t_max_ticks": "ticks with any actual tension above its t_max",
    "first_over_t_max_cable": "the first cable above its t_max",
    "first_over_t_max_s": "the time of the first tick above t_max [s] (null if none)",
    "tension_max_cable": "the cable of the largest actual tension",
    "infeasible_ticks": "ticks whose tension QP was infeasible (the reference is not "
                        "tensionable there)",
    "first_infeasible_s": "time of the first infeasible tick [s]",
    "torque_max_nm": "max |tau| after saturation [N m]",
    "chattering_nm_per_s": "total variation of the motor torques per second [N m/s]",
    "controller_tick_us_median": "median wall time of one controller tick, the "
                                 "supervisor's check included [us]",
    "realtime_factor": "simulated time over the loop's wall time",
    # the in-loop split: the median wall time per tick of each part of the loop [us]
    "split_controller_us_median": "in the loop, the controller alone, per tick [us]",
    "split_supervisor_us_median": "in the loop, the supervisor's check while running, per "
                                  "tick [us] (null without a supervisor)",
    "split_plant_us_median": "in the loop, the plant: the torque's hold, the sub-steps and "
                             "the observation, per tick [us]",
    "split_sensors_us_median": "in the loop, the encoders and the load cells, per tick [us]",
    "split_recorder_us_median": "in the loop, the recorder: the row, the divergence guard, "
                                "per tick [us]",
    "loop_us_per_plant_step": "the loop's wall time per plant step [us] (to hold beside "
                              "a simulator's step, bench_plant_vs_mujoco.py)",
    "loop_us_per_plant_step_median": "the median wall time of one whole tick per plant "
                                     "step [us]: the loop's cost without the ticks a "
                                     "shared machine preempted",
}
SUMMARY_KEYS: Final = tuple(METRICS)
#: Keys present only where they apply: an end effector, a pulse, a re-planning controller,
#: a record that has the loop's split.
CONDITIONAL_KEYS: Final = frozenset({
    "interaction_torque_rms_nm", "interaction_torque_rms_per_cycle_nm", "patient_work_j",
    "robot_work_j", "patient_work_per_cycle_j", "robot_work_per_cycle_j",
    "rms_error_intent_rad", "rms_error_reference_rad", "rms_error_intent_per_cycle_rad",
    "rms_error_reference_per_cycle_rad", "guidance_per_cycle", "outside_tunnel_share",
    "outside_tunnel_share_per_cycle",
    "ee_rms_error_m", "recovery_time_s", "recovery_time_winch_s", "reentries",
    "reentry_durations_s", "reentry_planners", "reentry_plan_wall_s",
    "convergence_time_counted_s", "reentry_infeasible", "first_infeasible_reentry",
    "fault_time_s",
    "fault", "protective_stop_s", "trip_cause", "detection_latency_s", "stop_time_s",
    "max_joint_excursion_beyond_rom_rad", "tension_max_after_fault_n", "final_state",
    "supervisor_us_median", "slack_events_before_fault", "supervisor_state", "state_agrees",
    "diagnosis", "at_rest_s", "rom_excursion", "over_t_max_after_fault", "moving_at_end",
    "split_controller_us_median", "split_supervisor_us_median", "split_plant_us_median",
    "split_sensors_us_median", "split_recorder_us_median", "loop_us_per_plant_step",
    "loop_us_per_plant_step_median"})
#: The summary's keys of the in-loop split, by part (sim.loop.LOOP_SPLIT's names).
SPLIT_KEYS: Final = {part: f"split_{part}_us_median" for part in
                     ("controller", "supervisor", "plant", "sensors", "recorder")}


def convergence_index(err_inf: np.ndarray, tol: float = CONVERGENCE_TOL) -> int | None:
    """First sample from which ``err_inf`` stays below ``tol``; None if the last is not.

    NaN is never below ``tol``: a non-finite error never counts as converged.
    """
    return _converged(_last(~(np.asarray(err_inf) < tol), 0, None), int(np.size(err_inf)))


def _given(value: Any, default: Any) -> Any:
    """``value``, or ``default`` when it is None (a record without that fact)."""
    return default if value is None else value


def _json(x: Any) -> Any:
    if isinstance(x, (bool, int, str, list, dict)) or x is None:
        return x
    x = float(x)
    return x if math.isfinite(x) else None


def summarize(result: Result, *, block_rows: int | None = None) -> dict[str, Any]:
    """Flat, JSON-ready numbers of one run (keys and definitions: :data:`METRICS`).

    Every reduction runs block by block over the Result's rows (:meth:`~mbcdr_pin.sim.
    result.Result.blocks`; ``block_rows`` rows at a time, default the Result's own
    blocks: a result file's chunks, or every row of arrays held in memory), in a few
    passes: the memory is a block's, whatever the run's length, and the numbers do not
    depend on the blocks (to rounding in the sums; the differences use the rows either
    side of a block)."""
    meta = result.meta
    K = result.n_samples
    arrays = result.arrays
    blocks = _Blocks(result, block_rows)
    m = result.shape("T")[1]
    cables = list(meta.cable_names or [f"cable {j}" for j in range(m)])
    tol = float(_given(meta.convergence_tol_rad, CONVERGENCE_TOL))
    q_ref = "q_task" if "q_task" in arrays else "q_d"   # the task's reference
    slack_n = float(_given(meta.slack_tension_n, SLACK_TENSION))
    t_max = np.broadcast_to(np.asarray(_given(meta.t_max, np.inf), float), (m,))
    safety = meta.safety or {}
    settings = safety.get("settings") or {}
    faults = meta.injected_faults
    overspeed = bool(safety) and bool(faults) and faults[0]["kind"] == "overspeed" \
        and "joint_speed" in settings
    speed = np.asarray(settings.get("joint_speed", np.inf), float)

    # pass 1: per-tick conditions and whole-run extremes
    p = _Pass1()
    for blk in blocks(["t", "q", q_ref, "theta", "theta_d", "T", "status", "tau",
                       "dtheta"], halo_lo=1):
        a = blk.start
        t, T, tau = blk.core("t"), blk.core("T"), blk.data["tau"]
        eq_inf = _row_max_abs(blk.core("q") - blk.core(q_ref))
        eth_inf = _row_max_abs(blk.core("theta") - blk.core("theta_d"))
        p.last_above_q = _last(~(eq_inf < tol), a, p.last_above_q)
        p.last_above_th = _last(~(eth_inf < tol), a, p.last_above_th)
        slack = np.any(T < slack_n, axis=1)
        over = np.any(T > t_max * (1.0 + 1e-9), axis=1)
        infeasible = np.asarray(blk.core("status")) != 0
        p.slack += int(np.count_nonzero(slack))
        p.over += int(np.count_nonzero(over))
        p.infeasible += int(np.count_nonzero(infeasible))
        if p.first_slack is None and slack.any():
            k = int(np.argmax(slack))
            p.first_slack = (float(t[k]), cables[int(np.argmin(T[k]))])
        if p.first_over is None and over.any():
            k = int(np.argmax(over))
            p.first_over = cables[int(np.argmax(T[k] - t_max))]
            p.first_over_s = float(t[k])
        if p.first_infeasible is None and infeasible.any():
            p.first_infeasible = float(t[int(np.argmax(infeasible))])
        if T.size:
            p.T_min = min(p.T_min, float(T.min()))
            if float(T.max()) > p.T_max:
                p.T_max = float(T.max())
                p.T_max_cable = cables[int(np.argmax(T) % m)]
        core_tau = blk.core("tau")
        if core_tau.size:
            p.tau_max = max(p.tau_max, float(np.max(np.abs(core_tau))))
        p.variation += float(np.sum(np.abs(np.diff(tau, axis=0))))  # rows lo .. stop
        if overspeed and p.first_overspeed is None:
            fast = np.any(np.abs(blk.core("dtheta")) > speed, axis=1)
            if fast.any():
                p.first_overspeed = float(t[int(np.argmax(fast))])
    t_first = float(result.read("t", 0, 1)[0]) if K else 0.0
    t_last = float(result.read("t", K - 1, K)[0]) if K else 0.0
    i0 = _converged(p.last_above_q, K) if K else None
    j0 = _converged(p.last_above_th, K) if K else None
    w0, w1 = _steady(blocks, K, t_first, t_last, meta.period)
    sl0 = i0 if i0 is not None and i0 <= w0 else w0

    # pass 2: the errors after convergence and over the steady-state window
    after, steady = _Sums(), _Sums()
    q_col = np.full(m, -np.inf)           # per cable, max |q - q_d| after convergence
    has_ee = "ee" in arrays and "ee_d" in arrays
    for blk in blocks(["q", q_ref, "theta", "theta_d", "ee", "ee_d"], start=min(sl0, w0)):
        eq = blk.core("q") - blk.core(q_ref)
        eth = blk.core("theta") - blk.core("theta_d")
        dee = np.linalg.norm(blk.core("ee") - blk.core("ee_d"), axis=1) if has_ee else None
        for sums, k0 in ((after, sl0), (steady, w0)):
            c = slice(max(0, k0 - blk.start), None)
            sums.add("q", eq[c])
            if sums is after and eq[c].size:
                q_col = np.maximum(q_col, np.max(np.abs(eq[c]), axis=0))
            sums.add("theta", eth[c])
            if dee is not None:
                sums.add("ee", dee[c])
    span = t_last - t_first
    out: dict[str, Any] = {
        "diverged": bool(meta.diverged),
        "diverged_at_s": meta.diverged_at_s,
        "convergence_time_s": None if i0 is None else _time(result, i0) - t_first,
        "convergence_time_joint_s": None if j0 is None else _time(result, j0) - t_first,
        "rms_error_q_rad": after.rms("q"),
        "max_error_q_rad": after.amax("q"),
        "max_error_q_cable": cables[int(np.argmax(q_col))]
        if m and np.isfinite(q_col).any() else None,
        "rms_error_theta_rad": after.rms("theta"),
        "max_error_theta_rad": after.amax("theta"),
    }
    if has_ee:
        out["ee_rms_error_m"] = after.rms("ee")
    out.update(interaction_measures(result))
    guidance = [e["stiffness"] for e in meta.controller_events if e.get("kind") == "guidance"]
    if guidance:
        out["guidance_per_cycle"] = guidance
    out.update({
        "steady_window_s": [_time(result, w0), _time(result, w1 - 1)] if w1 > w0 else None,
        "steady_rms_error_theta_rad": steady.rms("theta"),
        "steady_max_error_theta_rad": steady.amax("theta"),
        "steady_rms_error_q_rad": steady.rms("q"),
    })
    out.update(_transient(result, blocks, p, j0, K))
    events = [e for e in meta.controller_events if e.get("kind") == "reentry"]
    ctrl = meta.controller if isinstance(meta.controller, Mapping) else {}
    # a re-planning controller says so (result files written before it did: by name)
    if events or ctrl.get("replans", meta.controller_name == "smc-reentry"):
        out["reentries"] = len(events)
        out["reentry_durations_s"] = [float(e["duration_s"]) for e in events]
        if events:
            out["reentry_planners"] = [str(e.get("planner", "quintic")) for e in events]
            listed = list(ctrl.get("reentry_plan_wall_s") or [])
            walls = [listed[i] if i < len(listed) else None for i in range(len(events))]
            out["reentry_plan_wall_s"] = [None if w is None else float(w) for w in walls]
            before = sum(float(w) for e, w in zip(events, walls, strict=True)
                         if w is not None and float(e["t0_s"]) <= t_first + 1e-12)
            conv = out.get("convergence_time_s")
            out["convergence_time_counted_s"] = None if conv is None else conv + before
        out["reentry_infeasible"] = sum(1 for e in events if not e.get("feasible", True))
        bad = next((e for e in events if not e.get("feasible", True)), None)
        out["first_infeasible_reentry"] = None if bad is None else {
            "t0_s": bad["t0_s"], "margin_n": bad["margin_n"],
            "required_margin_n": bad["required_margin_n"]}
    out.update(_safety(result, blocks, p, K, slack_n))
    slack_after = p.slack if i0 is None or i0 == 0 else \
        _count_slack(blocks, i0, K, slack_n)
    out.update({
        "tension_min_n": p.T_min if K and m else float("nan"),
        "tension_max_n": p.T_max if K and m else float("nan"),
        "slack_events": p.slack,
        "slack_events_after_convergence": slack_after,
        "first_slack_s": None if p.first_slack is None else p.first_slack[0],
        "first_slack_cable": None if p.first_slack is None else p.first_slack[1],
        "over_t_max_ticks": p.over,
        "first_over_t_max_cable": p.first_over,
        "first_over_t_max_s": p.first_over_s,
        "tension_max_cable": p.T_max_cable,
        "infeasible_ticks": p.infeasible,
        "first_infeasible_s": p.first_infeasible,
        "torque_max_nm": p.tau_max if K and result.shape("tau")[1] else float("nan"),
        "chattering_nm_per_s": p.variation / span if span > 0 else 0.0,
        "controller_tick_us_median": float(_given(meta.controller_tick_us_median,
                                                  float("nan"))),
        "realtime_factor": float(_given(meta.realtime_factor, float("nan"))),
    })
    if meta.loop_split_us_median is not None:     # not in a record older than the split
        out.update({f"split_{part}_us_median": value
                    for part, value in meta.loop_split_us_median.items()})
        out["loop_us_per_plant_step"] = meta.loop_us_per_plant_step
        out["loop_us_per_plant_step_median"] = meta.loop_us_per_plant_step_median
    order = {k: i for i, k in enumerate(SUMMARY_KEYS)}
    return {k: _json(out[k]) for k in sorted(out, key=lambda k: order.get(k, len(order)))}


# --------------------------------------------------------------------------------------
# Block-wise reductions
# --------------------------------------------------------------------------------------
class _Blocks:
    """Reads a Result's fields block by block (the fields it has of those asked for)."""

    def __init__(self, result: Result, rows: int | None) -> None:
        self.result = result
        self.rows = rows

    def __call__(self, names: list[str], start: int = 0, stop: int | None = None, *,
                 halo_lo: int = 0, halo: int = 0) -> Iterator[Block]:
        for blk in self.result.blocks(names, start, stop, size=self.rows,
                                      halo=max(halo_lo, halo)):
            if halo_lo > halo:     # trim the leading rows past the right halo
                hi = min(self.result.n_samples, blk.stop + halo)
                blk.data.update({k: v[:hi - blk.lo] for k, v in blk.data.items()})
            yield blk


class _Pass1:
    """What the first pass over the rows finds."""

    def __init__(self) -> None:
        self.last_above_q: int | None = None
        self.last_above_th: int | None = None
        self.slack = self.over = self.infeasible = 0
        self.first_slack: tuple[float, str] | None = None
        self.first_over: str | None = None
        self.first_over_s: float | None = None
        self.T_max_cable: str | None = None
        self.first_infeasible: float | None = None
        self.first_overspeed: float | None = None
        self.T_min, self.T_max, self.tau_max = math.inf, -math.inf, -math.inf
        self.variation = 0.0


class _Sums:
    """Sums of squares, counts and largest magnitudes, by name."""

    def __init__(self) -> None:
        self.sq: dict[str, float] = {}
        self.n: dict[str, int] = {}
        self.max: dict[str, float] = {}

    def add(self, name: str, x: np.ndarray) -> None:
        self.sq[name] = self.sq.get(name, 0.0) + float(np.sum(x * x))
        self.n[name] = self.n.get(name, 0) + int(x.size)
        if x.size:
            self.max[name] = max(self.max.get(name, -math.inf), float(np.max(np.abs(x))))

    def rms(self, name: str) -> float:
        n = self.n.get(name, 0)
        return math.sqrt(self.sq[name] / n) if n else float("nan")

    def amax(self, name: str) -> float:
        return self.max.get(name, float("nan"))


def _row_max_abs(x: np.ndarray) -> np.ndarray:
    return np.max(np.abs(x), axis=1) if x.shape[0] and x.shape[1] else np.zeros(x.shape[0])


def _last(mask: np.ndarray, offset: int, last: int | None) -> int | None:
    """The last True of ``mask`` (rows from ``offset``), else ``last``."""
    idx = np.flatnonzero(mask)
    return offset + int(idx[-1]) if idx.size else last


def _converged(last_above: int | None, K: int, start: int = 0) -> int | None:
    """:func:`convergence_index` of rows [start, K) from the last row above the
    tolerance (an absolute index): 0 if none is above, None if the last row is."""
    if last_above is None or last_above < start:
        return 0
    if last_above == K - 1:
        return None
    return last_above + 1 - start


def _time(result: Result, k: int) -> float:
    return float(result.read("t", k, k + 1)[0])


def _search(blocks: _Blocks, values: list[float]) -> list[int]:
    """``numpy.searchsorted(t, values)`` (left) on the rows' times, block by block."""
    out: list[int | None] = [None] * len(values)
    for blk in blocks(["t"]):
        t = blk.core("t")
        for i, v in enumerate(values):
            if out[i] is None and t.size and t[-1] >= v:
                out[i] = blk.start + int(np.searchsorted(t, v))
        if all(o is not None for o in out):
            break
    K = blocks.result.n_samples
    return [K if o is None else o for o in out]


def _steady(blocks: _Blocks, K: int, t_first: float, t_last: float,
            period: Any) -> tuple[int, int]:
    """:func:`steady_window` of the rows, block by block."""
    if K == 0:
        return 0, 0
    return _search(blocks, [_steady_start(t_first, t_last, period) - 1e-9])[0], K


def _steady_start(t_first: float, t_last: float, period: Any) -> float:
    """The steady-state window's start time: one task period before the end when the run
    lasts at least two, else half way."""
    span = t_last - t_first
    p = float(period) if isinstance(period, (int, float)) and period and period > 0 else None
    return t_last - p if p is not None and span >= 2.0 * p else t_first + 0.5 * span


def _count_slack(blocks: _Blocks, start: int, stop: int, slack_n: float) -> int:
    n = 0
    for blk in blocks(["T"], start, stop):
        n += int(np.count_nonzero(np.any(blk.core("T") < slack_n, axis=1)))
    return n


def _gradient(f: np.ndarray, t: np.ndarray) -> np.ndarray:
    """d f / d t along axis 0 (``numpy.gradient(f, t, axis=0)``'s central differences for
    uneven spacing inside, one-sided ones at the ends), with one formula whatever the
    spacing, so that a row's value depends only on its neighbours."""
    out = np.empty(f.shape, dtype=float)
    dx = np.diff(t)
    out[0] = (f[1] - f[0]) / dx[0]
    out[-1] = (f[-1] - f[-2]) / dx[-1]
    if f.shape[0] > 2:
        shape = (-1,) + (1,) * (f.ndim - 1)
        dx1, dx2 = dx[:-1].reshape(shape), dx[1:].reshape(shape)
        a = -dx2 / (dx1 * (dx1 + dx2))
        b = (dx2 - dx1) / (dx1 * dx2)
        c = dx1 / (dx2 * (dx1 + dx2))
        out[1:-1] = a * f[:-2] + b * f[1:-1] + c * f[2:]
    return out


#: The supervisor's states, with the judged states (:func:`judged_state`) that agree with
#: each: a reaction still under way agrees with a limb still moving inside its range and
#: its tension limits, ``stopped`` only with one at rest.
AGREES: Final = {"running": ("running",), "stopped": ("stopped",),
                 "protective_stop": ("moving",), "safe_hold": ("moving",),
                 "controlled_descent": ("moving",)}
#: The judged states, best first.
JUDGED_STATES: Final = ("running", "stopped", "moving", "over_t_max", "beyond_range")


def joint_units(meta: Any, n: int) -> list[str]:
    """Each joint's unit, ``rad`` or ``m`` (from the record's joint kinds)."""
    kinds = list(getattr(meta, "joint_kinds", ()) or ())
    return ["m" if i < len(kinds) and kinds[i] == "prismatic" else "rad" for i in range(n)]


def judged_state(tripped: bool, beyond: bool, over: bool, at_rest: bool) -> str:
    """What the limb did after the fault (the trip without one), from the logged arrays:
    ``beyond_range`` (a joint left its range of motion), else ``over_t_max`` (a cable
    above its t_max), else ``running`` (no trip), ``stopped`` (every joint slower than
    the rest speed from some tick to the end, for REST_HOLD at least) or ``moving``."""
    if beyond:
        return "beyond_range"
    if over:
        return "over_t_max"
    if not tripped:
        return "running"
    return "stopped" if at_rest else "moving"


def _safety(result: Result, blocks: _Blocks, p: _Pass1, K: int,
            slack_n: float) -> dict[str, Any]:
    """The supervisor's figures (:data:`METRICS`), from the true state and its events."""
    meta = result.meta
    safety = meta.safety
    if not safety:
        return {}
    faults = meta.injected_faults
    trip = safety.get("trip_time_s")
    claimed = safety.get("final_state")
    out: dict[str, Any] = {"final_state": claimed, "supervisor_state": claimed,
                           "state_agrees": None, "protective_stop_s": trip,
                           "diagnosis": safety.get("diagnosis"),
                           "supervisor_us_median": meta.supervisor_us_median}
    first = next((e for e in safety.get("events") or [] if e.get("kind") not in
                  ("state", "overrun", "diagnosis", "blame")), None)
    out["trip_cause"] = None if first is None else \
        f"{first['kind']} ({first['source']}): {first['detail']}"
    t0 = None
    settings = safety.get("settings") or {}
    if faults:
        f = faults[0]
        t0 = float(f["injected_s"])
        if f["kind"] == "overspeed" and "joint_speed" in settings:
            # the fault is the whole motion: it strikes when a joint first runs faster
            # than its limit (the true speed)
            t0 = p.first_overspeed if p.first_overspeed is not None else \
                (None if trip is None else float(trip))
        out["fault_time_s"] = t0
        out["fault"] = {"kind": f["kind"], "cable": f.get("cable"), "size": f.get("size")}
        out["detection_latency_s"] = None if trip is None or t0 is None else \
            max(0.0, float(trip) - t0)
    elif trip is not None:
        t0 = float(trip)
    if t0 is None or K == 0:
        out["final_state"] = "running" if trip is None else claimed
        out["state_agrees"] = claimed in (None, "running") if trip is None else None
        return out
    k0 = _search(blocks, [t0 - 1e-9])[0]
    a = _after(result, blocks, k0, K, settings)
    m = result.shape("T")[1]
    cables = list(meta.cable_names or [f"cable {j}" for j in range(m)])
    joints = list(meta.joint_names or [f"joint {i}" for i in range(a.n)])
    units = joint_units(meta, a.n)
    after = K > k0
    out["max_joint_excursion_beyond_rom_rad"] = max(0.0, a.beyond) if after else 0.0
    out["tension_max_after_fault_n"] = a.T_after if after else None
    out["slack_events_before_fault"] = _count_slack(blocks, 0, k0, slack_n)
    if a.last_moving is None:
        k_rest: int | None = k0
    elif a.last_moving == K - 1:
        k_rest = None
    else:
        k_rest = a.last_moving + 1
    t_last = _time(result, K - 1)
    out["stop_time_s"] = None if k_rest is None else \
        (0.0 if a.last_moving is None else _time(result, k_rest) - t0)
    out["at_rest_s"] = None if k_rest is None else _time(result, k_rest)
    i = int(np.argmax(a.exc_peak))
    out["rom_excursion"] = None if not after or a.exc_peak[i] <= 0.0 else {
        "joint": joints[i], "by": float(a.exc_peak[i]), "unit": units[i],
        "start_s": a.exc_start[i], "peak_s": a.exc_peak_s[i],
        "lower": float(a.lo[i]), "upper": float(a.hi[i])}
    t_max = np.broadcast_to(np.asarray(_given(meta.t_max, np.inf), float), (m,))
    over = a.T_peak - t_max
    j = int(np.argmax(over)) if m else 0
    out["over_t_max_after_fault"] = None if not after or not m or over[j] <= 1e-9 * \
        t_max[j] else {"cable": cables[j], "peak_n": float(a.T_peak[j]),
                       "t_max_n": float(t_max[j]), "start_s": a.T_start[j],
                       "peak_s": a.T_peak_s[j]}
    w = int(np.argmax(np.abs(a.end_speed))) if a.n else 0
    out["moving_at_end"] = None if k_rest is not None or not a.n else {
        "joint": joints[w], "speed": float(a.end_speed[w]), "unit": f"{units[w]}/s",
        "t_s": t_last}
    at_rest = k_rest is not None and t_last - _time(result, k_rest) >= REST_HOLD - 1e-9
    judged = judged_state(trip is not None, out["rom_excursion"] is not None,
                          out["over_t_max_after_fault"] is not None, at_rest)
    out["final_state"] = judged
    out["state_agrees"] = None if claimed is None else judged in AGREES.get(claimed, ())
    return out


class _After:
    """What the rows after the fault show (:func:`_after`)."""

    def __init__(self, n: int, m: int, lo: np.ndarray, hi: np.ndarray) -> None:
        self.n, self.lo, self.hi = n, lo, hi
        self.beyond = self.T_after = -math.inf
        self.last_moving: int | None = None
        self.exc_peak = np.zeros(n)
        self.exc_peak_s: list[float | None] = [None] * n
        self.exc_start: list[float | None] = [None] * n
        self.T_peak = np.full(m, -np.inf)
        self.T_peak_s: list[float | None] = [None] * m
        self.T_start: list[float | None] = [None] * m
        self.end_speed = np.zeros(n)


def _after(result: Result, blocks: _Blocks, k0: int, K: int,
           settings: Mapping[str, Any]) -> _After:
    """One pass over the rows [k0, K): the excursions beyond the range of motion and
    above t_max (per joint and cable: the first tick, the peak and its time), the last
    tick any joint moves, the joint speeds of the last tick."""
    meta = result.meta
    n, m = result.shape("theta")[1], result.shape("T")[1]
    lo = np.asarray(settings.get("rom_lower", np.full(n, -np.inf)), float)
    hi = np.asarray(settings.get("rom_upper", np.full(n, np.inf)), float)
    t_max = np.broadcast_to(np.asarray(_given(meta.t_max, np.inf), float), (m,))
    rest = float(settings.get("rest_speed", 0.05))
    a = _After(n, m, lo, hi)
    for blk in blocks(["t", "theta", "T", "dtheta"], k0, K):
        t, th, T, dth = blk.core("t"), blk.core("theta"), blk.core("T"), blk.core("dtheta")
        if not t.size:
            continue
        exc = np.maximum(lo - th, th - hi)
        if exc.size:
            a.beyond = max(a.beyond, float(np.max(exc)))
            for i in range(n):
                k = int(np.argmax(exc[:, i]))
                if exc[k, i] > a.exc_peak[i]:
                    a.exc_peak[i], a.exc_peak_s[i] = float(exc[k, i]), float(t[k])
                if a.exc_start[i] is None and exc[k, i] > 0.0:
                    a.exc_start[i] = float(t[int(np.argmax(exc[:, i] > 0.0))])
        if T.size:
            a.T_after = max(a.T_after, float(np.max(T)))
            for j in range(m):
                k = int(np.argmax(T[:, j]))
                if T[k, j] > a.T_peak[j]:
                    a.T_peak[j], a.T_peak_s[j] = float(T[k, j]), float(t[k])
                high = T[:, j] > t_max[j] * (1.0 + 1e-9)
                if a.T_start[j] is None and high.any():
                    a.T_start[j] = float(t[int(np.argmax(high))])
        moving = np.max(np.abs(dth), axis=1) >= rest if dth.size else np.zeros(t.size, bool)
        a.last_moving = _last(moving, blk.start, a.last_moving)
        if dth.size:
            a.end_speed = dth[-1].astype(float)
    return a


#: Two episodes of one joint (or cable) less than this apart are one [s] (the events): a
#: limb that swings about a limit is one excursion, not one per swing.
EPISODE_GAP: Final = 0.05


def episode_events(result: Result) -> list[dict[str, Any]]:
    """The episodes of a run that its logged arrays show (``events.jsonl``, beside the
    fault and the supervisor's events), in time order, with the keys of
    :data:`~mbcdr_pin.report.outputs.EVENT_KEYS`:

    * ``rom_excursion``: a joint (``source``) outside the supervisor's range of motion
      from ``t`` to ``t_end`` (its last tick outside), ``peak`` its largest distance
      outside [``unit``];
    * ``over_t_max``: a cable above its t_max from ``t`` to ``t_end``, ``peak`` its
      largest tension [N];
    * ``at_rest``: the moment from which every joint stays slower than the rest speed to
      the end of the run, after the fault (the trip without one); none if never.

    Ticks less than :data:`EPISODE_GAP` apart belong to one episode. ``state`` is the
    supervisor's state at ``t``. Empty without the supervisor's record."""
    meta = result.meta
    safety = meta.safety
    K = result.n_samples
    if not safety or K == 0:
        return []
    settings = safety.get("settings") or {}
    n, m = result.shape("theta")[1], result.shape("T")[1]
    joints = list(meta.joint_names or [f"joint {i}" for i in range(n)])
    cables = list(meta.cable_names or [f"cable {j}" for j in range(m)])
    units = joint_units(meta, n)
    lo = np.asarray(settings.get("rom_lower", np.full(n, -np.inf)), float)
    hi = np.asarray(settings.get("rom_upper", np.full(n, np.inf)), float)
    t_max = np.broadcast_to(np.asarray(_given(meta.t_max, np.inf), float), (m,))
    rest = float(settings.get("rest_speed", 0.05))
    has_state = "safety_state" in result.arrays
    blocks = _Blocks(result, None)
    open_: dict[tuple[str, int], dict[str, Any]] = {}
    done: list[dict[str, Any]] = []

    def track(kind: str, i: int, t: np.ndarray, over: np.ndarray, value: np.ndarray,
              codes: np.ndarray | None) -> None:
        for k in np.flatnonzero(over).tolist():
            tk, v = float(t[k]), float(value[k])
            ep = open_.get((kind, i))
            if ep is not None and tk - ep["t_end"] <= EPISODE_GAP + 1e-12:
                ep["t_end"], ep["peak"] = tk, max(ep["peak"], v)
                continue
            if ep is not None:
                done.append(ep)
            open_[(kind, i)] = {"t": tk, "t_end": tk, "kind": kind, "i": i, "peak": v,
                                "state": None if codes is None else int(codes[k])}

    last_moving: int | None = None
    t0 = None
    faults = meta.injected_faults
    if faults and faults[0].get("injected_s") is not None and faults[0]["kind"] != "overspeed":
        t0 = float(faults[0]["injected_s"])
    elif safety.get("trip_time_s") is not None:
        t0 = float(safety["trip_time_s"])
    names = ["t", "theta", "T", "dtheta"] + (["safety_state"] if has_state else [])
    for blk in blocks(names):
        t, th, T, dth = blk.core("t"), blk.core("theta"), blk.core("T"), blk.core("dtheta")
        codes = blk.core("safety_state") if has_state else None
        if th.size:
            exc = np.maximum(lo - th, th - hi)
            for i in range(n):
                track("rom_excursion", i, t, exc[:, i] > 0.0, exc[:, i], codes)
        if T.size:
            for j in range(m):
                track("over_t_max", j, t, T[:, j] > t_max[j] * (1.0 + 1e-9), T[:, j], codes)
        if t0 is not None and dth.size:
            moving = (np.max(np.abs(dth), axis=1) >= rest) & (t >= t0 - 1e-9)
            last_moving = _last(moving, blk.start, last_moving)
    done += open_.values()
    out: list[dict[str, Any]] = []
    for ep in done:
        i = ep["i"]
        state = None if ep["state"] is None else STATES[ep["state"]] \
            if 0 <= ep["state"] < len(STATES) else None
        if ep["kind"] == "rom_excursion":
            u = units[i]
            out.append({"t": ep["t"], "kind": "rom_excursion", "source": joints[i],
                        "detail": f"joint {joints[i]} outside its range of motion "
                                  f"[{lo[i]:.4f}, {hi[i]:.4f}] {u}, by up to "
                                  f"{ep['peak']:.4g} {u}",
                        "state": state, "t_end": ep["t_end"], "peak": ep["peak"],
                        "unit": u})
        else:
            out.append({"t": ep["t"], "kind": "over_t_max", "source": cables[i],
                        "detail": f"cable {cables[i]} above its t_max of {t_max[i]:.1f} N, "
                                  f"up to {ep['peak']:.1f} N",
                        "state": state, "t_end": ep["t_end"], "peak": ep["peak"],
                        "unit": "N"})
    if t0 is not None and last_moving != K - 1:
        k = _search(blocks, [t0 - 1e-9])[0] if last_moving is None else last_moving + 1
        if k < K:
            tk = _time(result, k)
            code = int(result.read("safety_state", k, k + 1)[0]) if has_state else None
            out.append({"t": tk, "kind": "at_rest", "source": "logged arrays",
                        "detail": f"every joint slower than {rest:g} "
                                  f"{'/'.join(sorted(set(units)))}/s from here to the end "
                                  "of the run",
                        "state": None if code is None else STATES[code], "t_end": None,
                        "peak": None, "unit": None})
    out.sort(key=lambda e: e["t"])
    return out


def steady_window(t: np.ndarray, period: Any) -> tuple[int, int]:
    """The steady-state window's ticks [w0, w1) (:data:`METRICS`): the last task period
    when the run lasts at least two, else the run's second half."""
    K = int(t.size)
    if K == 0:
        return 0, 0
    start = _steady_start(float(t[0]), float(t[-1]), period)
    return int(np.searchsorted(t, start - 1e-9)), K


def _transient(result: Result, blocks: _Blocks, p: _Pass1, j0: int | None,
               K: int) -> dict[str, Any]:
    """The transient window, its per-joint peaks, and the recovery after a pulse."""
    meta = result.meta
    out: dict[str, Any] = {}
    pulse = meta.pulse
    k_start, k_end = 0, (K if j0 is None else j0)
    if pulse:
        ks, ke = _search(blocks, [float(pulse["start_s"]) - 1e-9,
                                  float(pulse["end_s"]) - 1e-9])
        r_th = _converged(p.last_above_th, K, ke) if ke < K else None
        r_q = _converged(p.last_above_q, K, ke) if ke < K else None
        t_end = _time(result, min(ke, K - 1))
        out["recovery_time_s"] = None if r_th is None else _time(result, ke + r_th) - t_end
        out["recovery_time_winch_s"] = None if r_q is None else \
            _time(result, ke + r_q) - t_end
        k_start, k_end = ks, (K if r_th is None else ke + r_th)
    if k_end - k_start < 3 or K < 3:
        out.update({"transient_window_s": None, "peak_accel_rad_s2": None,
                    "peak_jerk_rad_s3": None, "peak_accel_reference_rad_s2": None})
        return out
    with_ref = "theta_d" in result.arrays and \
        result.shape("theta_d") == result.shape("theta")
    n = result.shape("theta")[1]
    peak = {"acc": np.full(n, -np.inf), "jerk": np.full(n, -np.inf),
            "acc_d": np.full(n, -np.inf)}
    # the jerk of a row uses the rates two rows either side: a halo of 2 keeps every
    # row's differences those of the whole run
    for blk in blocks(["t", "dtheta", "theta_d"], k_start, k_end, halo=2):
        t = blk.data["t"]
        core = slice(blk.start - blk.lo, blk.stop - blk.lo)
        acc = _gradient(blk.data["dtheta"], t)
        peak["acc"] = np.maximum(peak["acc"], np.max(np.abs(acc[core]), axis=0))
        peak["jerk"] = np.maximum(peak["jerk"],
                                  np.max(np.abs(_gradient(acc, t)[core]), axis=0))
        if with_ref:
            acc_d = _gradient(_gradient(blk.data["theta_d"], t), t)
            peak["acc_d"] = np.maximum(peak["acc_d"], np.max(np.abs(acc_d[core]), axis=0))
    out["transient_window_s"] = [_time(result, k_start), _time(result, k_end - 1)]
    out["peak_accel_rad_s2"] = [_json(v) for v in peak["acc"]]
    out["peak_jerk_rad_s3"] = [_json(v) for v in peak["jerk"]]
    if with_ref:
        out["peak_accel_reference_rad_s2"] = [_json(v) for v in peak["acc_d"]]
    return out


def positive_work(tau: np.ndarray, dtheta: np.ndarray, dt: float) -> float:
    r"""The positive work :math:`\sum_i\int \max(0, \tau_i\dot\theta_i)\,dt` of a joint
    torque over ticks of ``dt`` seconds (rectangle rule) [J]."""
    return float(np.sum(np.maximum(tau * dtheta, 0.0)) * dt)


def interaction_measures(result: Result) -> dict[str, Any]:
    """The patient-cooperative measures (:data:`METRICS`): the interaction torque, the
    patient's and the robot's positive work (per run and per whole task period) and the
    errors against the intent and the reference; empty without ``tau_cables``."""
    arrays = result.arrays
    if "tau_cables" not in arrays or result.n_samples < 2:
        return {}
    t = result.read("t")
    dt = float(t[1] - t[0])
    th, dth = result.read("theta"), result.read("dtheta")
    tc = result.read("tau_cables")
    period = result.meta.period
    cycles: list[slice] = []
    if period:
        for c in range(int((t[-1] - t[0] + dt) / period + 1e-9)):     # the whole cycles
            a, b = np.searchsorted(t - t[0], [c * period - 1e-9, (c + 1) * period - 1e-9])
            cycles.append(slice(int(a), int(b)))
    out: dict[str, Any] = {
        "interaction_torque_rms_nm": np.sqrt(np.mean(tc ** 2, axis=0)).tolist(),
        "interaction_torque_rms_per_cycle_nm": [
            np.sqrt(np.mean(tc[c] ** 2, axis=0)).tolist() for c in cycles],
        "robot_work_j": positive_work(tc, dth, dt),
        "robot_work_per_cycle_j": [positive_work(tc[c], dth[c], dt) for c in cycles],
    }
    if "tau_patient" in arrays:
        tp = result.read("tau_patient")
        out["patient_work_j"] = positive_work(tp, dth, dt)
        out["patient_work_per_cycle_j"] = [positive_work(tp[c], dth[c], dt) for c in cycles]
        for name, field in (("intent", "theta_intent"), ("reference", "theta_d")):
            err = th - result.read(field)
            out[f"rms_error_{name}_rad"] = np.sqrt(np.mean(err ** 2, axis=0)).tolist()
            out[f"rms_error_{name}_per_cycle_rad"] = [
                np.sqrt(np.mean(err[c] ** 2, axis=0)).tolist() for c in cycles]
    width = tunnel_width(result)
    if width is not None:
        outside = result.read("path_distance")[:, 0] > width
        out["outside_tunnel_share"] = float(np.mean(outside))
        out["outside_tunnel_share_per_cycle"] = [float(np.mean(outside[c])) for c in cycles]
    return out


def tunnel_width(result: Result) -> float | None:
    """The path mode's tunnel width [m] when the run logged ``path_distance``, else None."""
    if "path_distance" not in result.arrays:
        return None
    ctrl = result.meta.controller
    tunnel = ctrl.get("tunnel") if isinstance(ctrl, Mapping) else None
    if not isinstance(tunnel, Mapping) or "width_m" not in tunnel:
        raise ResultError("the run has path_distance but its controller states no tunnel "
                          "width (meta.controller.tunnel.width_m)")
    return float(tunnel["width_m"])


def failed_checks(summary: Mapping[str, Any], checks: Checks | None = None) -> list[str]:
    """The reasons a run fails its checks, one line each (empty: every check passed)."""
    checks = Checks() if checks is None else checks
    s = summary
    out = []
    if s.get("diverged"):
        at = s.get("diverged_at_s")
        out.append("the simulation diverged" + ("" if at is None else f" at t = {at:.3f} s"))
        return out
    if s.get("infeasible_ticks"):
        out.append(f"{s['infeasible_ticks']} ticks with an infeasible tension QP, the first "
                   f"at t = {s['first_infeasible_s']:.3f} s (the reference is not "
                   "tensionable there)")
    slack = 0 if not checks.cables else s.get(      # the limb alone: no cable to slacken
        "slack_events_after_convergence" if checks.transient_slack else "slack_events")
    if checks.fault:
        slack = s.get("slack_events_before_fault", 0)   # after it, the reaction's business
    if slack:
        where = ""
        if checks.transient_slack:
            where = " after convergence" if s.get("convergence_time_s") is not None \
                else " (the run did not converge: every tick counts)"
        out.append(f"{slack} slack ticks{where}"
                   f" (a tension below {SLACK_TENSION:g} N), the first at t = "
                   f"{s['first_slack_s']:.3f} s on cable {s['first_slack_cable']}")
    if s.get("over_t_max_ticks"):
        first = s.get("first_over_t_max_s")
        out.append(f"{s['over_t_max_ticks']} ticks with a tension above t_max, the first "
                   + ("" if first is None else f"at t = {first:.3f} s ")
                   + f"on cable {s['first_over_t_max_cable']} (the run's peak "
                   f"{s['tension_max_n']:.1f} N on cable "
                   f"{s.get('tension_max_cable') or s['first_over_t_max_cable']})")
    if s.get("reentry_infeasible"):
        bad = s.get("first_infeasible_reentry") or {}
        best = bad.get("margin_n")
        why = "no duration keeps the limb inside its joint limits" if best is None else \
            f"best margin {best:.1f} N of the {bad.get('required_margin_n', 0.0):.1f} N " \
            "required"
        out.append(f"{s['reentry_infeasible']} re-entries could not keep the tension "
                   f"margin, the first at t = {bad.get('t0_s', float('nan')):.3f} s ({why})")
    out += _safety_checks(s, checks)
    if checks.converge and s.get("convergence_time_s") is None:
        err, cable = s.get("max_error_q_rad"), s.get("max_error_q_cable")
        out.append(f"the winch error did not converge below {CONVERGENCE_TOL:g} rad"
                   + ("" if err is None else f" (max {err:.3g} rad"
                      + ("" if cable is None else f" on cable {cable}")
                      + " over the steady-state window)"))
    return out


def _what(d: Mapping[str, Any] | None) -> str:
    """``motor-loss of heel``: a fault's or a diagnosis's kind and cable."""
    if not d:
        return "nothing"
    return f"{d.get('kind')}" + (f" of {d['cable']}" if d.get("cable") else "")


def _size(x: float) -> str:
    """A distance for a reader: two decimals from 1 on, three significant digits below."""
    return f"{x:.2f}" if abs(x) >= 1.0 else f"{x:.3g}"


def excursion_text(e: Mapping[str, Any]) -> str:
    """``joint knee left its range of motion by 8.70 rad at t = 1.234 s (...)``."""
    unit = e.get("unit", "rad")
    start = e.get("start_s")
    peak = e.get("peak_s")
    return (f"joint {e['joint']} left its range of motion by {_size(e['by'])} {unit}"
            + ("" if start is None else f" at t = {start:.3f} s")
            + " (its largest excursion after the fault"
            + ("" if peak is None else f", at t = {peak:.3f} s")
            + f"; range [{e['lower']:.2f}, {e['upper']:.2f}] {unit})")


def over_text(o: Mapping[str, Any]) -> str:
    """``cable heel rose above its t_max of 300 N at t = ... (peak ... N at t = ...)``."""
    start = o.get("start_s")
    return (f"cable {o['cable']} rose above its t_max of {o['t_max_n']:.0f} N"
            + ("" if start is None else f" at t = {start:.3f} s")
            + f" (peak {o['peak_n']:.1f} N at t = {o['peak_s']:.3f} s)")


def disagreement(s: Mapping[str, Any]) -> str | None:
    """The line naming how the supervisor's last state and the judged one disagree
    (None when they agree, or either is unknown)."""
    claimed, judged = s.get("supervisor_state"), s.get("final_state")
    if s.get("state_agrees") is not False:
        return None
    if judged == "beyond_range" and s.get("rom_excursion"):
        e = s["rom_excursion"]
        what = f"joint {e['joint']} left its range of motion by {_size(e['by'])} " \
               f"{e.get('unit', 'rad')} after the fault"
    elif judged == "over_t_max" and s.get("over_t_max_after_fault"):
        o = s["over_t_max_after_fault"]
        what = f"cable {o['cable']} rose to {o['peak_n']:.1f} N, above its t_max of " \
               f"{o['t_max_n']:.0f} N, after the fault"
    elif judged == "moving":
        mv = s.get("moving_at_end") or {}
        what = "the limb is not at rest by the end of the run" + (
            f": joint {mv['joint']} moves at {abs(mv['speed']):.3f} {mv['unit']} at "
            f"t = {mv['t_s']:.3f} s" if mv else "")
    elif judged == "stopped":
        what = f"the limb has been at rest since t = {s.get('at_rest_s', float('nan')):.3f} s"
    else:
        what = f"the limb is {judged}"
    return f"the supervisor reports {claimed}, but {what} (judged {judged})"


def _safety_checks(s: Mapping[str, Any], checks: Checks) -> list[str]:
    """A fault scenario's requirements, or no protective stop in any other (:class:`Checks`)."""
    if "final_state" not in s:
        return []                                 # the supervisor was off
    out = []
    if not checks.fault:
        if s.get("protective_stop_s") is not None:
            d = s.get("diagnosis")
            out.append(f"protective stop at t = {s['protective_stop_s']:.3f} s: "
                       f"{s.get('trip_cause')}"
                       + (f" (diagnosis: {_what(d)})" if d else ""))
        line = disagreement(s)
        if line:
            out.append(line)
        return out
    fault = s.get("fault")
    t0 = s.get("fault_time_s")
    lat = s.get("detection_latency_s")
    if lat is None:
        out.append(f"the {_what(fault)}" + ("" if t0 is None else f" at t = {t0:.3f} s")
                   + " was not detected")
    elif lat > checks.detect_within + 1e-9:
        out.append(f"the {_what(fault)} was detected {lat * 1e3:.1f} ms after it struck "
                   f"at t = {t0:.3f} s (allowed {checks.detect_within * 1e3:.0f} ms)")
    d = s.get("diagnosis")
    if lat is not None and fault and d and (
            d.get("kind") != fault.get("kind")
            or (fault.get("cable") and d.get("cable") != fault.get("cable"))):
        out.append(f"the supervisor diagnosed {_what(d)}, but the fault was "
                   f"{_what(fault)} ({d.get('detail')})")
    stop = s.get("stop_time_s")
    if stop is None:
        mv = s.get("moving_at_end") or {}
        out.append("the limb is not at rest by the end of the run" + (
            f": joint {mv['joint']} moves at {abs(mv['speed']):.3f} {mv['unit']} at "
            f"t = {mv['t_s']:.3f} s" if mv else ""))
    elif stop > checks.rest_within + 1e-9:
        at = s.get("at_rest_s")
        out.append(f"the limb came to rest {stop:.3f} s after the fault"
                   + ("" if at is None else f", at t = {at:.3f} s")
                   + f" (allowed {checks.rest_within:g} s)")
    exc = s.get("rom_excursion")
    if exc:
        out.append(excursion_text(exc))
    elif (s.get("max_joint_excursion_beyond_rom_rad") or 0.0) > 0.0:   # an older record
        out.append(f"a joint left its range of motion by "
                   f"{s['max_joint_excursion_beyond_rom_rad']:.4f} after the fault")
    line = disagreement(s)
    if line:
        out.append(line)
    return out
