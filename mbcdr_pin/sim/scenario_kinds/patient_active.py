"""``patient-active``: the task with an active patient in the plant (the cable file's
``patient:``, :mod:`mbcdr_pin.sim.active_patient`); three cycles."""

from ...variants import SCENARIOS, ScenarioSpec

SCENARIO = SCENARIOS.register(ScenarioSpec(
    name="patient-active", help="the task with an active patient (the cable file's "
    "patient: section), three cycles", cycles=3.0, patient=True,
    checks={"converge": False}, order=7))
