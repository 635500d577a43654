"""The scenario presets (data): what each ``mbcdr run --scenario NAME`` runs and
requires (:mod:`mbcdr_pin.sim.scenarios` runs them; the options merge reads them)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ..exceptions import ConfigError
from .checks import Checks

__all__ = ["SCENARIOS", "Scenario", "resolve_scenario", "scenario_names"]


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


SCENARIOS: dict[str, Scenario] = {s.name: s for s in (
    Scenario("nominal", "the task, three cycles, starting on the reference", cycles=3.0),
    Scenario("convergence", "starts at rest off the reference (by default 0.05 rad per joint; "
             "the leg preset: the paper's case), winches pretensioned there; 1 s", duration=1.0,
             offset_start=True, checks=Checks(converge=True, transient_slack=True)),
    Scenario("mass-mismatch", "plant masses and inertias +20 % and -20 % (two runs), "
             "controller nominal", cycles=3.0, mass_factors=(1.2, 0.8),
             checks=Checks(converge=False)),
    Scenario("disturbance", "a joint torque pulse of 0.2 s in the first cycle", cycles=2.0,
             pulse=True, checks=Checks(converge=True, transient_slack=True)),
    Scenario("noise", "encoders of 4096 counts/rev plus noise, rate filter at 50 Hz; load "
             "cells with 0.5 N of noise", cycles=3.0,
             encoder={"resolution": 4096, "noise_std": 0.5 * 2.0 * math.pi / 4096,
                      "cutoff_hz": 50.0, "seed": 1},
             load_cell={"noise_std": 0.5, "seed": 2},
             checks=Checks(converge=False)),
    Scenario("cable-break", "a cable breaks (by default the worst case of the task); the "
             "supervisor stops the limb", fault="cable-break", cycles=1.0,
             checks=Checks(converge=False, transient_slack=True, fault=True,
                           detect_within=0.005)),
    Scenario("encoder-freeze", "a winch encoder freezes", fault="encoder-freeze", cycles=1.0,
             checks=Checks(converge=False, transient_slack=True, fault=True)),
    Scenario("encoder-glitch", "a winch encoder loses counts: its reading jumps",
             fault="encoder-glitch", cycles=1.0,
             checks=Checks(converge=False, transient_slack=True, fault=True)),
    Scenario("load-cell-bias", "a load cell reads 30 N too much", fault="load-cell-bias",
             cycles=1.0,
             checks=Checks(converge=False, transient_slack=True, fault=True,
                           detect_within=0.05)),
    Scenario("motor-loss", "a winch motor gives no torque", fault="motor-loss", cycles=1.0,
             checks=Checks(converge=False, transient_slack=True, fault=True)),
    Scenario("e-stop", "the emergency stop, half way through the first cycle",
             fault="e-stop", cycles=1.0,
             checks=Checks(converge=False, transient_slack=True, fault=True,
                                          detect_within=0.002, rest_within=0.5)),
    Scenario("overspeed", "the task played 1.6 times as fast as prescribed; two cycles",
             fault="overspeed", cycles=2.0,
             checks=Checks(converge=False, transient_slack=True, fault=True,
                           detect_within=1.0)),
)}


def resolve_scenario(name_or_scenario: str | Scenario) -> Scenario:
    """The preset of that name (or the Scenario itself)."""
    if isinstance(name_or_scenario, Scenario):
        return name_or_scenario
    if name_or_scenario not in SCENARIOS:
        raise ConfigError(f"unknown scenario (choose from: {', '.join(SCENARIOS)})",
                          key="--scenario", value=name_or_scenario)
    return SCENARIOS[name_or_scenario]


def scenario_names() -> Sequence[str]:
    """The preset names, for ``--scenario`` choices."""
    return tuple(SCENARIOS)
