"""``motor-loss``: the winch's motor gives no torque from its time on (the plant's
:meth:`~mbcdr_pin.sim.plant.Plant.set_motor_enabled`)."""

from __future__ import annotations

from typing import Any

from ...variants import FAULTS, SCENARIOS, FaultSpec, FaultTargets, ScenarioSpec

__all__ = ["FAULT"]


def inject(fault: Any, at: FaultTargets) -> None:
    at.plant.set_motor_enabled(fault.cable, False)


FAULT = FAULTS.register(FaultSpec(
    name="motor-loss", help="the winch's motor gives no torque", target="plant",
    monitors=("motor", "encoder_jump", "encoder_frozen", "tension", "winch_model"),
    inject=inject,
    strike="peak_tension", leg_worst_case=True, order=5))
SCENARIOS.register(ScenarioSpec(
    name="motor-loss", help="a winch motor gives no torque", fault="motor-loss", cycles=1.0,
    checks={"converge": False, "transient_slack": True, "fault": True}, order=15))
