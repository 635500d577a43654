"""``disturbance``: a joint torque pulse in the first cycle; two cycles (the pulse:
``sim.scenarios.disturbance_pulse``)."""

from ...variants import SCENARIOS, ScenarioSpec

SCENARIO = SCENARIOS.register(ScenarioSpec(
    name="disturbance", help="a joint torque pulse of 0.2 s in the first cycle",
    cycles=2.0, pulse=True, checks={"converge": True, "transient_slack": True}, order=4))
