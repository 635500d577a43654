r"""Patients drawn from a published adult population (``mbcdr sweep --population N``).

The distributions are those of :mod:`mbcdr_pin.model.anthropometry_population` (NHANES,
adults aged 20 and over, by sex; the source is cited there). For each patient, with a
seeded :class:`numpy.random.Generator`:

* the sex, with equal probability among ``sexes``;
* the height, through its published percentiles: a standard normal draw z is mapped to
  the height by the piecewise-linear curve through the points :math:`(z_p, H_p)`,
  :math:`z_p = \Phi^{-1}(p)` for the published percentiles p = 5, 10, ..., 95 (beyond
  them, the end segments continue), so that the draw has the published percentiles;
* the BMI in the same way, in logarithm (:math:`\ln B` against :math:`z_p`), drawn
  independently of the height: BMI is nearly independent of height, which is what it is
  built for;
* the mass :math:`M = B H^2`. The published weight percentiles, which the draw does not
  use, check the result (``tests/test_patient_population.py``).

Height and mass are clipped to the ranges the patient model accepts
(:data:`~mbcdr_pin.model.anthropometry_data.HEIGHT_RANGE`, ``MASS_RANGE``) and rounded
as NHANES measures them (0.1 cm, 0.1 kg). A draw that repeats a patient already drawn
is drawn again, so that the N patients are distinct (a row of ``sweep.csv`` is named by
height, mass and sex). The same N, seed and sexes give the same patients, which is what
``--resume`` needs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from ..exceptions import ConfigError
from ..model.anthropometry_data import HEIGHT_RANGE, MASS_RANGE, SEXES
from ..model.anthropometry_population import BMI, HEIGHT_CM, PERCENTILES, SOURCE
from .patients import Patient

__all__ = ["MAX_POPULATION", "SOURCE", "distribution", "patient_population"]

#: Most patients a population may have.
MAX_POPULATION = 100_000


def _z_points() -> list[float]:
    from statistics import NormalDist

    return [NormalDist().inv_cdf(p / 100.0) for p in PERCENTILES]


def _curve(z: float, zs: Sequence[float], values: Sequence[float]) -> float:
    """The piecewise-linear curve through (zs, values) at z, its end segments continued."""
    i = 1
    while i < len(zs) - 1 and z > zs[i]:
        i += 1
    z0, z1, v0, v1 = zs[i - 1], zs[i], values[i - 1], values[i]
    return v0 + (v1 - v0) * (z - z0) / (z1 - z0)


def distribution(sex: str) -> dict[str, list[float]]:
    """The curves of one sex: the z of the published percentiles, the heights [m] and
    the logarithms of the BMI [kg/m^2] there."""
    if sex not in SEXES:
        raise ConfigError(f"must be one of {', '.join(SEXES)}", key="sex", value=sex)
    heights: tuple[float, ...] = HEIGHT_CM[sex]["percentiles"]  # type: ignore[assignment]
    bmis: tuple[float, ...] = BMI[sex]["percentiles"]  # type: ignore[assignment]
    return {"z": _z_points(), "height_m": [v / 100.0 for v in heights],
            "log_bmi": [math.log(v) for v in bmis]}


def patient_population(n: int, seed: int = 0,
                       sexes: Sequence[str] = SEXES) -> list[Patient]:
    """``n`` distinct patients drawn from the published population (module docs).

    Args:
        n: how many, 1 to 100,000.
        seed: the seed of the generator.
        sexes: the sexes to draw from (default both, with equal probability).
    """
    import numpy as np

    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_POPULATION:
        raise ConfigError(f"must be an integer in [1, {MAX_POPULATION}]", key="--population",
                          value=n)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError("must be an integer >= 0", key="--seed", value=seed)
    sexes = tuple(dict.fromkeys(sexes))
    laws = {s: distribution(s) for s in sexes}
    if not laws:
        raise ConfigError("no sex to draw from", key="--sexes", value=sexes)
    rng = np.random.default_rng(seed)
    out: list[Patient] = []
    seen: set[tuple[str, str, str]] = set()
    draws = 0
    while len(out) < n:
        draws += 1
        if draws > 20 * n + 1000:   # cannot happen with these laws; never loop forever
            raise ConfigError("could not draw that many distinct patients",
                              key="--population", value=n)
        sex = sexes[int(rng.integers(len(sexes)))]
        law = laws[sex]
        z_height, z_bmi = (float(v) for v in rng.standard_normal(2))
        height = _curve(z_height, law["z"], law["height_m"])
        bmi = math.exp(_curve(z_bmi, law["z"], law["log_bmi"]))
        height = round(min(max(height, HEIGHT_RANGE[0]), HEIGHT_RANGE[1]), 3)
        mass = round(min(max(bmi * height**2, MASS_RANGE[0]), MASS_RANGE[1]), 1)
        patient = Patient(height, mass, sex)
        if patient.key in seen:
            continue
        seen.add(patient.key)
        out.append(patient)
    return out
