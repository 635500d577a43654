"""``nominal``: the task, three cycles, starting on the reference."""

from ...variants import SCENARIOS, ScenarioSpec

SCENARIO = SCENARIOS.register(ScenarioSpec(
    name="nominal", help="the task, three cycles, starting on the reference", cycles=3.0,
    order=1))
