"""``mass-mismatch``: the plant's masses and inertias at +20 % and -20 % (two runs), the
controller keeps the nominal model."""

from ...variants import SCENARIOS, ScenarioSpec

SCENARIO = SCENARIOS.register(ScenarioSpec(
    name="mass-mismatch", help="plant masses and inertias +20 % and -20 % (two runs), "
    "controller nominal", cycles=3.0, mass_factors=(1.2, 0.8), checks={"converge": False},
    order=3))
