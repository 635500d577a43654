"""``encoder-freeze``: the winch's encoder reports its last reading
(:meth:`~mbcdr_pin.sim.sensors.Encoder.freeze`)."""

from __future__ import annotations

from typing import Any

from ...variants import FAULTS, SCENARIOS, FaultSpec, FaultTargets, ScenarioSpec

__all__ = ["FAULT"]


def inject(fault: Any, at: FaultTargets) -> None:
    at.encoder.freeze(fault.cable)


FAULT = FAULTS.register(FaultSpec(
    name="encoder-freeze", help="the winch's encoder reports its last reading",
    target="encoder", monitors=("encoder_frozen", "encoder_jump", "residual"), inject=inject,
    strike="peak_rate", order=2))
SCENARIOS.register(ScenarioSpec(
    name="encoder-freeze", help="a winch encoder freezes", fault="encoder-freeze", cycles=1.0,
    checks={"converge": False, "transient_slack": True, "fault": True}, order=12))
