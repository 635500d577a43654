"""``encoder-glitch``: the winch's encoder reading jumps by ``size`` rad, counts lost
(:meth:`~mbcdr_pin.sim.sensors.Encoder.glitch`; 0.1 rad is 65 counts of 4096)."""

from __future__ import annotations

from typing import Any

from ...registry import Key
from ...variants import FAULTS, SCENARIOS, FaultSpec, FaultTargets, ScenarioSpec

__all__ = ["FAULT"]

SIZE = Key("size", "float", default=0.1, unit="rad", range=(-1e4, 1e4),
           help="the jump of the reading")


def inject(fault: Any, at: FaultTargets) -> None:
    at.encoder.glitch(fault.cable, SIZE.default if fault.size is None else fault.size)


FAULT = FAULTS.register(FaultSpec(
    name="encoder-glitch", help="the winch's encoder reading jumps (counts lost)",
    target="encoder", size=SIZE, monitors=("encoder_jump",), inject=inject,
    strike="peak_rate", size_format="{:g} rad", order=3))
SCENARIOS.register(ScenarioSpec(
    name="encoder-glitch", help="a winch encoder loses counts: its reading jumps",
    fault="encoder-glitch", cycles=1.0,
    checks={"converge": False, "transient_slack": True, "fault": True}, order=13))
