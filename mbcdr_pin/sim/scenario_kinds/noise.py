"""``noise``: encoders of 4096 counts per revolution plus Gaussian noise of half a count,
rate filter at 50 Hz, load cells with Gaussian noise of 0.5 N; three cycles."""

import math

from ...variants import SCENARIOS, ScenarioSpec

SCENARIO = SCENARIOS.register(ScenarioSpec(
    name="noise", help="encoders of 4096 counts/rev plus noise, rate filter at 50 Hz; load "
    "cells with 0.5 N of noise", cycles=3.0,
    encoder={"resolution": 4096, "noise_std": 0.5 * 2.0 * math.pi / 4096, "cutoff_hz": 50.0,
             "seed": 1},
    load_cell={"noise_std": 0.5, "seed": 2}, checks={"converge": False}, order=5))
