"""``passive-unknown``: the nominal task with a planner and a controller that do not know
the passive joint moments (end stops, damping, elastic moments); the plant applies them."""

from ...variants import SCENARIOS, ScenarioSpec

SCENARIO = SCENARIOS.register(ScenarioSpec(
    name="passive-unknown", help="the task, three cycles, with a planner and controller "
    "that do not know the passive joint moments (the plant has them)", cycles=3.0,
    passive_known=False, checks={"converge": False}, order=6))
