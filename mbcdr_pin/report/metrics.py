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

__all__ = ["METRICS", "SUMMARY_KEYS", "Checks", "convergence_index", "failed_checks",
           "summarize"]

#: Every key of ``summary.json``, with its definition.
METRICS: Final = {
    "diverged": "the run stopped on a non-finite value, a tension beyond 10 x t_max or "
                "a speed beyond its physical bound (true/false)",
    "diverged_at_s": "time of the first unsound tick [s] (null if the run did not diverge)",
    "convergence_time_s": "first time from which max_j |q_j - q_d,j| stays below 1e-3 rad "
                          "to the end of the run [s]; null if the last tick is above "
                          "(not converged)",
    "convergence_time_joint_s": "the same for max_i |theta_i - theta_d,i| < 1e-3 rad [s]",
    "rms_error_q_rad": "RMS of q - q_d over the ticks after convergence (the whole run if "
                       "not converged) [rad]",
    "max_error_q_rad": "max |q - q_d| over the same ticks [rad]",
    "rms_error_theta_rad": "RMS of theta - theta_d over the same ticks [rad or m]",
    "max_error_theta_rad": "max |theta - theta_d| over the same ticks [rad or m]",
    "ee_rms_error_m": "RMS distance of the end effector from its desired path, over the "
                      "same ticks [m] (only with end_effector:)",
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
    if isinstance(x, (bool, int, str)) or x is None:
        return x
    x = float(x)
    return x if math.isfinite(x) else None


def summarize(result: Result) -> dict[str, Any]:
    """Flat, JSON-ready numbers of one run (keys and definitions: :data:`METRICS`)."""
    a, meta = result.arrays, result.meta
    t = a["t"]
    cables = list(meta.get("cable_names") or [f"cable {j}" for j in range(a["T"].shape[1])])
    tol = float(meta.get("convergence_tol_rad", CONVERGENCE_TOL))
    eq = a["q"] - a["q_d"]
    eth_all = a["theta"] - a["theta_d"]
    i0 = convergence_index(np.max(np.abs(eq), axis=1), tol) if t.size else None
    j0 = convergence_index(np.max(np.abs(eth_all), axis=1), tol) if t.size else None
    sl = slice(0 if i0 is None else i0, None)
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
        "tension_min_n": float(T.min()) if T.size else float("nan"),
        "tension_max_n": float(T.max()) if T.size else float("nan"),
        "slack_events": int(np.count_nonzero(slack)),
        "slack_events_after_convergence": int(np.count_nonzero(slack[sl])),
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
    return {k: _json(v) for k, v in out.items()}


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
    if slack:
        out.append(f"{slack} slack ticks{' after convergence' if checks.transient_slack else ''}"
                   f" (a tension below {SLACK_TENSION:g} N), the first at t = "
                   f"{s['first_slack_s']:.3f} s on cable {s['first_slack_cable']}")
    if s.get("over_t_max_ticks"):
        out.append(f"{s['over_t_max_ticks']} ticks with a tension above t_max (cable "
                   f"{s['first_over_t_max_cable']}, peak {s['tension_max_n']:.1f} N)")
    if checks.converge and s.get("convergence_time_s") is None:
        out.append(f"the winch error did not converge below {CONVERGENCE_TOL:g} rad "
                   f"(max {s.get('max_error_q_rad')} rad)")
    return out
