"""``e-stop``: the emergency stop is pressed (the supervisor's input)."""

from __future__ import annotations

from typing import Any

from ...variants import FAULTS, SCENARIOS, FaultSpec, FaultTargets, ScenarioSpec

__all__ = ["FAULT"]


def inject(fault: Any, at: FaultTargets) -> None:
    if at.supervisor is not None:
        at.supervisor.e_stop()


FAULT = FAULTS.register(FaultSpec(
    name="e-stop", help="the emergency stop is pressed", target="supervisor",
    on_a_cable=False, monitors=("e_stop",), inject=inject, strike="half_period", order=6))
SCENARIOS.register(ScenarioSpec(
    name="e-stop", help="the emergency stop, half way through the first cycle",
    fault="e-stop", cycles=1.0,
    checks={"converge": False, "transient_slack": True, "fault": True,
            "detect_within": 0.002, "rest_within": 0.5}, order=16))
