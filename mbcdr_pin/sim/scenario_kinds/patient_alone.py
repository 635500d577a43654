"""``patient-alone``: the active patient with the robot removed (every cable broken and
every motor off from the start), the passive joint moments on: the patient's own motion,
the reference of the transparency check; three cycles."""

from ...variants import SCENARIOS, ScenarioSpec

SCENARIO = SCENARIOS.register(ScenarioSpec(
    name="patient-alone", help="the active patient alone, the robot removed (cables "
    "broken, motors off): the patient's own motion", cycles=3.0, patient=True,
    cables=False, checks={"converge": False, "cables": False}, order=8))
