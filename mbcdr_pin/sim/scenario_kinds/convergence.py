"""``convergence``: starts at rest off the reference, the winches pretensioned there; 1 s
(the offset: ``sim.scenarios.convergence_offset``)."""

from ...variants import SCENARIOS, ScenarioSpec

SCENARIO = SCENARIOS.register(ScenarioSpec(
    name="convergence", help="starts at rest off the reference (by default 0.05 rad per "
    "joint; the leg preset: the paper's case), winches pretensioned there; 1 s",
    duration=1.0, offset_start=True, checks={"converge": True, "transient_slack": True},
    order=2))
