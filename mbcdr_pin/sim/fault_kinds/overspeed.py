"""``overspeed``: (no injection) the task is played ``size`` times faster; its speed
limit is 1.5 times its own, so the supervisor must see it. A slow task's limits leave
it more room (1 rad/s above its own peak at least): there the default factor is the one
that takes the joint nearest its limit 5 % past it
(:func:`~mbcdr_pin.sim.scenarios.overspeed_factor`)."""

from __future__ import annotations

from ...registry import Key
from ...variants import FAULTS, SCENARIOS, FaultSpec, ScenarioSpec

__all__ = ["FAULT"]

SIZE = Key("size", "float", default=1.6, range=(0.0, 10.0), lo_open=True,
           help="the speed factor")

FAULT = FAULTS.register(FaultSpec(
    name="overspeed", help="the task played size times as fast", target="task",
    on_a_cable=False, timed=False, size=SIZE, monitors=("joint_speed", "winch_speed"),
    strike="start", size_format="x{:g}", order=7))
SCENARIOS.register(ScenarioSpec(
    name="overspeed", help="the task played 1.6 times as fast as prescribed (more if that "
    "stays under the speed limits); two cycles",
    fault="overspeed", cycles=2.0,
    checks={"converge": False, "transient_slack": True, "fault": True,
            "detect_within": 1.0}, order=17))
