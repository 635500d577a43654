"""``cable-break``: the cable carries no tension from its time on (the plant's
:meth:`~mbcdr_pin.sim.plant.Plant.set_cable_broken`)."""

from __future__ import annotations

from typing import Any

from ...variants import FAULTS, SCENARIOS, FaultSpec, FaultTargets, ScenarioSpec

__all__ = ["FAULT"]


def inject(fault: Any, at: FaultTargets) -> None:
    at.plant.set_cable_broken(fault.cable)


FAULT = FAULTS.register(FaultSpec(
    name="cable-break", help="the cable carries no tension from its time on",
    target="plant", monitors=("tension",), inject=inject, strike="peak_tension",
    leg_worst_case=True, order=1))
SCENARIOS.register(ScenarioSpec(
    name="cable-break", help="a cable breaks (by default the worst case of the task); the "
    "supervisor stops the limb", fault="cable-break", cycles=1.0,
    checks={"converge": False, "transient_slack": True, "fault": True,
            "detect_within": 0.005}, order=11))
