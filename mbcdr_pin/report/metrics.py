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
from collections.abc import Mapping
from typing import Any, Final

import numpy as np

from ..sim.loop import CONVERGENCE_TOL
from ..sim.result import SLACK_TENSION, Result
from ..sim.scenarios import Checks

__all__ = ["CONDITIONAL_KEYS", "METRICS", "SUMMARY_KEYS", "Checks", "convergence_index",
           "failed_checks", "steady_window", "summarize"]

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
    "rms_error_theta_rad": "RMS of theta - theta_d over the same ticks [rad or m]",
    "max_error_theta_rad": "max |theta - theta_d| over the same ticks [rad or m]",
    "ee_rms_error_m": "RMS distance of the end effector from its desired path, over the "
                      "same ticks [m] (only with end_effector:)",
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
    "final_state": "the supervisor's last state (running, safe_hold, "
                   "controlled_descent, stopped)",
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
    "infeasible_ticks": "ticks whose tension QP was infeasible (the reference is not "
                        "tensionable there)",
    "first_infeasible_s": "time of the first infeasible tick [s]",
    "torque_max_nm": "max |tau| after saturation [N m]",
    "chattering_nm_per_s": "total variation of the motor torques per second [N m/s]",
    "controller_tick_us_median": "median wall time of one controller tick [us]",
    "realtime_factor": "simulated time over the loop's wall time",
}
SUMMARY_KEYS: Final = tuple(METRICS)
#: Keys present only where they apply: an end effector, a pulse, a re-planning controller.
CONDITIONAL_KEYS: Final = frozenset({
    "ee_rms_error_m", "recovery_time_s", "recovery_time_winch_s", "reentries",
    "reentry_durations_s", "reentry_infeasible", "first_infeasible_reentry", "fault_time_s",
    "fault", "protective_stop_s", "trip_cause", "detection_latency_s", "stop_time_s",
    "max_joint_excursion_beyond_rom_rad", "tension_max_after_fault_n", "final_state",
    "supervisor_us_median", "slack_events_before_fault"})


def convergence_index(err_inf: np.ndarray, tol: float = CONVERGENCE_TOL) -> int | None:
    """First sample from which ``err_inf`` stays below ``tol``; None if the last is not.

    NaN is never below ``tol``: a non-finite error never counts as converged.
    """
    above = np.flatnonzero(~(err_inf < tol))
    if above.size == 0:
        return 0
    if above[-1] == err_inf.size - 1:
        return None
    return int(above[-1] + 1)


def _json(x: Any) -> Any:
    if isinstance(x, (bool, int, str, list, dict)) or x is None:
        return x
    x = float(x)
    return x if math.isfinite(x) else None


def summarize(result: Result) -> dict[str, Any]:
    """Flat, JSON-ready numbers of one run (keys and definitions: :data:`METRICS`)."""
    a, meta = result.arrays, result.meta
    t = a["t"]
    cables = list(meta.get("cable_names") or [f"cable {j}" for j in range(a["T"].shape[1])])
    tol = float(meta.get("convergence_tol_rad", CONVERGENCE_TOL))
    eq = a["q"] - (a["q_task"] if "q_task" in a else a["q_d"])   # the task's reference
    eth_all = a["theta"] - a["theta_d"]
    eq_inf = np.max(np.abs(eq), axis=1) if t.size else np.zeros(0)
    eth_inf = np.max(np.abs(eth_all), axis=1) if t.size else np.zeros(0)
    i0 = convergence_index(eq_inf, tol) if t.size else None
    j0 = convergence_index(eth_inf, tol) if t.size else None
    w0, w1 = steady_window(t, meta.get("period"))
    steady = slice(w0, w1)
    sl = slice(i0, None) if i0 is not None and i0 <= w0 else steady
    T = a["T"]
    slack = np.any(T < float(meta.get("slack_tension_n", SLACK_TENSION)), axis=1)
    t_max = np.broadcast_to(np.asarray(meta.get("t_max", np.inf), float), T.shape[1:])
    over = np.any(T > t_max * (1.0 + 1e-9), axis=1)
    infeasible = np.asarray(a["status"]) != 0
    tau = a["tau"]
    span = float(t[-1] - t[0]) if t.size else 0.0

    def rms(x: np.ndarray) -> float:
        return float(np.sqrt(np.mean(x * x))) if x.size else float("nan")

    def amax(x: np.ndarray) -> float:
        return float(np.max(np.abs(x))) if x.size else float("nan")

    def first(mask: np.ndarray) -> tuple[float | None, int | None]:
        k = np.flatnonzero(mask)
        return (None, None) if k.size == 0 else (float(t[k[0]]), int(k[0]))

    t_slack, k_slack = first(slack)
    _, k_over = first(over)
    t_inf, _ = first(infeasible)
    out: dict[str, Any] = {
        "diverged": bool(meta.get("diverged", False)),
        "diverged_at_s": meta.get("diverged_at_s"),
        "convergence_time_s": None if i0 is None else float(t[i0] - t[0]),
        "convergence_time_joint_s": None if j0 is None else float(t[j0] - t[0]),
        "rms_error_q_rad": rms(eq[sl]),
        "max_error_q_rad": amax(eq[sl]),
        "rms_error_theta_rad": rms(eth_all[sl]),
        "max_error_theta_rad": amax(eth_all[sl]),
    }
    if "ee" in a and "ee_d" in a:
        out["ee_rms_error_m"] = rms(np.linalg.norm(a["ee"][sl] - a["ee_d"][sl], axis=1))
    out.update({
        "steady_window_s": [float(t[w0]), float(t[w1 - 1])] if w1 > w0 else None,
        "steady_rms_error_theta_rad": rms(eth_all[steady]),
        "steady_max_error_theta_rad": amax(eth_all[steady]),
        "steady_rms_error_q_rad": rms(eq[steady]),
    })
    out.update(_transient(a, meta, eth_inf, eq_inf, j0, tol))
    events = [e for e in meta.get("controller_events") or [] if e.get("kind") == "reentry"]
    if events or str((meta.get("controller") or {}).get("name", "")) == "smc-reentry":
        out["reentries"] = len(events)
        out["reentry_durations_s"] = [float(e["duration_s"]) for e in events]
        out["reentry_infeasible"] = sum(1 for e in events if not e.get("feasible", True))
        bad = next((e for e in events if not e.get("feasible", True)), None)
        out["first_infeasible_reentry"] = None if bad is None else {
            "t0_s": bad["t0_s"], "margin_n": bad["margin_n"],
            "required_margin_n": bad["required_margin_n"]}
    out.update(_safety(a, meta))
    out.update({
        "tension_min_n": float(T.min()) if T.size else float("nan"),
        "tension_max_n": float(T.max()) if T.size else float("nan"),
        "slack_events": int(np.count_nonzero(slack)),
        "slack_events_after_convergence": int(np.count_nonzero(
            slack[slice(0 if i0 is None else i0, None)])),
        "first_slack_s": t_slack,
        "first_slack_cable": None if k_slack is None else cables[int(np.argmin(T[k_slack]))],
        "over_t_max_ticks": int(np.count_nonzero(over)),
        "first_over_t_max_cable": None if k_over is None
        else cables[int(np.argmax(T[k_over] - t_max))],
        "infeasible_ticks": int(np.count_nonzero(infeasible)),
        "first_infeasible_s": t_inf,
        "torque_max_nm": amax(tau),
        "chattering_nm_per_s": float(np.sum(np.abs(np.diff(tau, axis=0)))) / span
        if span > 0 else 0.0,
        "controller_tick_us_median": float(meta.get("controller_tick_us_median",
                                                    float("nan"))),
        "realtime_factor": float(meta.get("realtime_factor", float("nan"))),
    })
    order = {k: i for i, k in enumerate(SUMMARY_KEYS)}
    return {k: _json(out[k]) for k in sorted(out, key=lambda k: order.get(k, len(order)))}


def _safety(a: Mapping[str, np.ndarray], meta: Mapping[str, Any]) -> dict[str, Any]:
    """The supervisor's figures (:data:`METRICS`), from the true state and its events."""
    safety = meta.get("safety")
    if not safety:
        return {}
    t = a["t"]
    faults = [f for f in meta.get("faults") or [] if f.get("injected_s") is not None]
    trip = safety.get("trip_time_s")
    out: dict[str, Any] = {"final_state": safety.get("final_state"),
                           "protective_stop_s": trip,
                           "supervisor_us_median": meta.get("supervisor_us_median")}
    first = next((e for e in safety.get("events") or [] if e.get("kind") not in
                  ("state", "overrun")), None)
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
            over = np.flatnonzero(np.any(np.abs(a["dtheta"]) > np.asarray(
                settings["joint_speed"], float), axis=1))
            t0 = float(t[over[0]]) if over.size else (None if trip is None else float(trip))
        out["fault_time_s"] = t0
        out["fault"] = {"kind": f["kind"], "cable": f.get("cable"), "size": f.get("size")}
        out["detection_latency_s"] = None if trip is None or t0 is None else \
            max(0.0, float(trip) - t0)
    elif trip is not None:
        t0 = float(trip)
    if t0 is None or not t.size:
        return out
    k0 = int(np.searchsorted(t, t0 - 1e-9))
    s = settings
    n = a["theta"].shape[1]
    lo = np.asarray(s.get("rom_lower", np.full(n, -np.inf)), float)
    hi = np.asarray(s.get("rom_upper", np.full(n, np.inf)), float)
    th = a["theta"][k0:]
    out["max_joint_excursion_beyond_rom_rad"] = float(max(0.0, float(np.max(
        np.maximum(lo - th, th - hi))))) if th.size else 0.0
    out["tension_max_after_fault_n"] = float(np.max(a["T"][k0:])) if th.size else None
    slack = np.any(a["T"][:k0] < float(meta.get("slack_tension_n", SLACK_TENSION)), axis=1)
    out["slack_events_before_fault"] = int(np.count_nonzero(slack))
    rest = float(s.get("rest_speed", 0.05))
    moving = np.max(np.abs(a["dtheta"][k0:]), axis=1) >= rest
    idx = np.flatnonzero(moving)
    if idx.size == 0:
        out["stop_time_s"] = 0.0
    elif idx[-1] == moving.size - 1:
        out["stop_time_s"] = None
    else:
        out["stop_time_s"] = float(t[k0 + idx[-1] + 1]) - t0
    return out


def steady_window(t: np.ndarray, period: Any) -> tuple[int, int]:
    """The steady-state window's ticks [w0, w1) (:data:`METRICS`): the last task period
    when the run lasts at least two, else the run's second half."""
    K = int(t.size)
    if K == 0:
        return 0, 0
    span = float(t[-1] - t[0])
    p = float(period) if isinstance(period, (int, float)) and period and period > 0 else None
    start = t[-1] - p if p is not None and span >= 2.0 * p else t[0] + 0.5 * span
    return int(np.searchsorted(t, start - 1e-9)), K


def _transient(a: Mapping[str, np.ndarray], meta: Mapping[str, Any], eth_inf: np.ndarray,
               eq_inf: np.ndarray, j0: int | None, tol: float) -> dict[str, Any]:
    """The transient window, its per-joint peaks, and the recovery after a pulse."""
    t = a["t"]
    out: dict[str, Any] = {}
    pulse = meta.get("pulse")
    k_start, k_end = 0, (t.size if j0 is None else j0)
    if pulse:
        ks = int(np.searchsorted(t, float(pulse["start_s"]) - 1e-9))
        ke = int(np.searchsorted(t, float(pulse["end_s"]) - 1e-9))
        r_th = convergence_index(eth_inf[ke:], tol) if ke < t.size else None
        r_q = convergence_index(eq_inf[ke:], tol) if ke < t.size else None
        t_end = float(t[min(ke, t.size - 1)])
        out["recovery_time_s"] = None if r_th is None else float(t[ke + r_th]) - t_end
        out["recovery_time_winch_s"] = None if r_q is None else float(t[ke + r_q]) - t_end
        k_start, k_end = ks, (t.size if r_th is None else ke + r_th)
    if k_end - k_start < 3 or t.size < 3:
        out.update({"transient_window_s": None, "peak_accel_rad_s2": None,
                    "peak_jerk_rad_s3": None, "peak_accel_reference_rad_s2": None})
        return out
    acc = np.gradient(a["dtheta"], t, axis=0)
    jerk = np.gradient(acc, t, axis=0)
    w = slice(k_start, k_end)
    out["transient_window_s"] = [float(t[k_start]), float(t[k_end - 1])]
    out["peak_accel_rad_s2"] = [_json(v) for v in np.max(np.abs(acc[w]), axis=0)]
    out["peak_jerk_rad_s3"] = [_json(v) for v in np.max(np.abs(jerk[w]), axis=0)]
    if "theta_d" in a and a["theta_d"].shape == a["theta"].shape:
        acc_d = np.gradient(np.gradient(a["theta_d"], t, axis=0), t, axis=0)
        out["peak_accel_reference_rad_s2"] = [_json(v) for v in
                                              np.max(np.abs(acc_d[w]), axis=0)]
    return out


def failed_checks(summary: Mapping[str, Any], checks: Checks | None = None) -> list[str]:
    """The reasons a run fails its checks, one line each (empty: every check passed)."""
    checks = Checks() if checks is None else checks
    s = summary
    out = []
    if s.get("diverged"):
        out.append(f"the simulation diverged at t = {s.get('diverged_at_s')} s")
        return out
    if s.get("infeasible_ticks"):
        out.append(f"{s['infeasible_ticks']} ticks with an infeasible tension QP, the first "
                   f"at t = {s['first_infeasible_s']:.3f} s (the reference is not "
                   "tensionable there)")
    slack = s.get("slack_events_after_convergence" if checks.transient_slack
                  else "slack_events")
    if checks.fault:
        slack = s.get("slack_events_before_fault", 0)   # after it, the reaction's business
    if slack:
        out.append(f"{slack} slack ticks{' after convergence' if checks.transient_slack else ''}"
                   f" (a tension below {SLACK_TENSION:g} N), the first at t = "
                   f"{s['first_slack_s']:.3f} s on cable {s['first_slack_cable']}")
    if s.get("over_t_max_ticks"):
        out.append(f"{s['over_t_max_ticks']} ticks with a tension above t_max (cable "
                   f"{s['first_over_t_max_cable']}, peak {s['tension_max_n']:.1f} N)")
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
        out.append(f"the winch error did not converge below {CONVERGENCE_TOL:g} rad "
                   f"(max {s.get('max_error_q_rad')} rad)")
    return out


def _safety_checks(s: Mapping[str, Any], checks: Checks) -> list[str]:
    """A fault scenario's requirements, or no protective stop in any other (:class:`Checks`)."""
    if "final_state" not in s:
        return []                                 # the supervisor was off
    out = []
    if not checks.fault:
        if s.get("protective_stop_s") is not None:
            out.append(f"protective stop at t = {s['protective_stop_s']:.3f} s: "
                       f"{s.get('trip_cause')}")
        return out
    lat = s.get("detection_latency_s")
    if lat is None:
        out.append("the fault was not detected")
    elif lat > checks.detect_within + 1e-9:
        out.append(f"the fault was detected {lat * 1e3:.1f} ms after it struck (allowed "
                   f"{checks.detect_within * 1e3:.0f} ms)")
    stop = s.get("stop_time_s")
    if stop is None:
        out.append("the limb is not at rest by the end of the run")
    elif stop > checks.rest_within + 1e-9:
        out.append(f"the limb came to rest {stop:.3f} s after the fault (allowed "
                   f"{checks.rest_within:g} s)")
    exc = s.get("max_joint_excursion_beyond_rom_rad") or 0.0
    if exc > 0.0:
        out.append(f"a joint left its range of motion by {exc:.4f} after the fault")
    return out
