"""The scenario presets (data, from their declarations in the registry): what each
``mbcdr run --scenario NAME`` runs and requires (:mod:`mbcdr_pin.sim.scenarios` runs
them; the options merge reads them)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ..variants import SCENARIOS as SCENARIO_REGISTRY
from ..variants import ScenarioSpec
from .checks import Checks

__all__ = ["SCENARIOS", "Scenario", "resolve_scenario", "scenario_from", "scenario_names"]


@dataclass(frozen=True)
class Scenario:
    """A scenario preset.

    Attributes:
        name: the preset's name (``mbcdr run --scenario NAME``).
        description: one line.
        cycles: duration in task periods (used when ``duration`` is None).
        duration: duration [s], overrides ``cycles``.
        offset_start: start at rest off the reference (:func:`convergence_offset`).
        mass_factors: one run per factor; the plant's masses and inertias are scaled,
            the controller's model is not.
        pulse: a joint torque pulse (:func:`disturbance_pulse`).
        encoder: Encoder settings of the preset (resolution, noise_std, cutoff_hz, seed).
        load_cell: LoadCell settings of the preset (noise_std, bias, cutoff_hz,
            resolution, seed).
        checks: what its runs must satisfy.
        fault: the fault it injects (:mod:`mbcdr_pin.sim.faults`), or None.
        passive_known: False: the planner and the controller do not know the passive
            joint moments (the plant applies them either way).
        patient: the limb is an active patient (the cable file's ``patient:``,
            :mod:`mbcdr_pin.sim.active_patient`).
        cables: False: the robot is removed (every cable broken, every motor off from
            the start): the limb alone.
    """

    name: str
    description: str
    cycles: float = 3.0
    duration: float | None = None
    offset_start: bool = False
    mass_factors: tuple[float, ...] = (1.0,)
    pulse: bool = False
    encoder: Mapping[str, Any] = field(default_factory=dict)
    load_cell: Mapping[str, Any] = field(default_factory=dict)
    checks: Checks = Checks()
    fault: str | None = None
    passive_known: bool = True
    patient: bool = False
    cables: bool = True


def scenario_from(spec: ScenarioSpec) -> Scenario:
    """The preset of a scenario's declaration (:data:`~mbcdr_pin.variants.SCENARIOS`)."""
    return Scenario(spec.name, spec.help, cycles=spec.cycles, duration=spec.duration,
                    offset_start=spec.offset_start, mass_factors=tuple(spec.mass_factors),
                    pulse=spec.pulse, encoder=dict(spec.encoder),
                    load_cell=dict(spec.load_cell), checks=Checks(**spec.checks),
                    fault=spec.fault, passive_known=spec.passive_known,
                    patient=spec.patient, cables=spec.cables)


#: The presets declared when this module was imported (:mod:`mbcdr_pin.sim.scenario_kinds`
#: and :mod:`mbcdr_pin.sim.fault_kinds`); :func:`resolve_scenario` also finds the ones
#: registered later.
SCENARIOS: dict[str, Scenario] = {spec.name: scenario_from(spec)
                                  for spec in SCENARIO_REGISTRY}


def resolve_scenario(name_or_scenario: str | Scenario) -> Scenario:
    """The preset of that name (or the Scenario itself)."""
    if isinstance(name_or_scenario, Scenario):
        return name_or_scenario
    if name_or_scenario in SCENARIOS:
        return SCENARIOS[name_or_scenario]
    return scenario_from(SCENARIO_REGISTRY.get(name_or_scenario))


def scenario_names() -> Sequence[str]:
    """The preset names, for ``--scenario`` choices."""
    return tuple(dict.fromkeys([*SCENARIOS, *SCENARIO_REGISTRY.names()]))
