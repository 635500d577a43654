"""``load-cell-bias``: the cable's load cell reads ``size`` N more
(:meth:`~mbcdr_pin.sim.sensors.LoadCell.add_bias`)."""

from __future__ import annotations

from typing import Any

from ...registry import Key
from ...variants import FAULTS, SCENARIOS, FaultSpec, FaultTargets, ScenarioSpec

__all__ = ["FAULT"]

SIZE = Key("size", "float", default=30.0, unit="N", range=(-1e4, 1e4),
           help="the bias of the reading")


def inject(fault: Any, at: FaultTargets) -> None:
    at.load_cell.add_bias(fault.cable, SIZE.default if fault.size is None else fault.size)


FAULT = FAULTS.register(FaultSpec(
    name="load-cell-bias", help="the cable's load cell reads size N more",
    target="load_cell", size=SIZE, monitors=("winch_model", "residual"), inject=inject,
    strike="peak_tension", leg_worst_case=True, size_format="+{:g} N", order=4))
SCENARIOS.register(ScenarioSpec(
    name="load-cell-bias", help="a load cell reads 30 N too much", fault="load-cell-bias",
    cycles=1.0, checks={"converge": False, "transient_slack": True, "fault": True,
                        "detect_within": 0.05}, order=14))
