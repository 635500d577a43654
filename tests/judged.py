"""What a fault run's report must say, judged from its logged arrays (shared by the
tests of the fault reports, test_fault_reports.py, and of the supervisor on the leg,
test_safety.py): the diagnosis names the injected fault, and the judged final state is
recomputed here from the arrays, with the definitions of docs/safety.md."""

from __future__ import annotations

from typing import Any

import numpy as np

from mbcdr_pin.report.metrics import failed_checks
from mbcdr_pin.sim.checks import Checks
from mbcdr_pin.sim.result import Result

__all__ = ["FAULT_CHECKS", "check_fault_report", "judge"]

#: A fault scenario's checks (the lines a disagreement adds are looked for in them).
FAULT_CHECKS = Checks(converge=False, transient_slack=True, fault=True)
#: At rest: every joint slower than this [rad/s], for REST_FOR [s] at least to the end.
REST_SPEED, REST_FOR = 0.05, 0.05


def judge(res: Result, t0: float) -> str:
    """The judged state after ``t0`` [s], from the arrays alone."""
    a, meta = res.arrays, res.meta
    settings = meta.safety["settings"]
    t = a["t"]
    after = t >= t0 - 1e-9
    lo, hi = np.array(settings["rom_lower"]), np.array(settings["rom_upper"])
    th = a["theta"][after]
    if np.any((th < lo) | (th > hi)):
        return "beyond_range"
    if np.any(a["T"][after] > np.array(meta.t_max) * (1 + 1e-9)):
        return "over_t_max"
    if meta.safety["trip_time_s"] is None:
        return "running"
    fast = np.flatnonzero(after & (np.abs(a["dtheta"]).max(axis=1) >= REST_SPEED))
    k = int(np.argmax(after)) if fast.size == 0 else int(fast[-1]) + 1
    at_rest = k < t.size and t[-1] - t[k] >= REST_FOR - 1e-9
    return "stopped" if at_rest else "moving"


def check_fault_report(res: Result, s: dict[str, Any], kind: str) -> None:
    """The diagnosis names the injected ``kind`` and its cable; the summary's final state
    is the one judged from the arrays; a disagreement with the supervisor's claim is a
    failure line naming it."""
    fault = res.meta.injected_faults[0]
    assert fault["kind"] == kind
    d = s["diagnosis"]
    assert d is not None, f"{kind}: not detected"
    assert (d["kind"], d["cable"]) == (kind, fault.get("cable")), d
    events = res.meta.safety["events"]
    assert any(e["kind"] == "diagnosis" and e["detail"] == d["detail"] for e in events)
    judged = judge(res, s["fault_time_s"])
    assert s["final_state"] == judged
    claimed = res.meta.safety["final_state"]
    assert s["state_agrees"] == (judged == claimed == "stopped" or (
        judged == "moving" and claimed in ("protective_stop", "safe_hold",
                                           "controlled_descent")))
    assert (s["state_agrees"] is False) == any(
        x.startswith(f"the supervisor reports {claimed}, but")
        for x in failed_checks(s, FAULT_CHECKS))
