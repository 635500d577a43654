"""Patients drawn from the published adult population (mbcdr sweep --population N).

The draw uses the published height and BMI percentiles (NHANES 2021-2023, adults aged 20
and over); the published *weight* percentiles, which it does not use, check the joint
law of height and mass that it implies.
"""

from __future__ import annotations

import numpy as np
import pytest

from mbcdr_pin.exceptions import ConfigError
from mbcdr_pin.model.anthropometry_data import HEIGHT_RANGE, MASS_RANGE
from mbcdr_pin.model.anthropometry_population import BMI, HEIGHT_CM, PERCENTILES, WEIGHT_KG
from mbcdr_pin.studies.patient_population import patient_population


@pytest.fixture(scope="module")
def many():
    return patient_population(20_000, seed=11)


@pytest.mark.slow
@pytest.mark.parametrize("sex", ["female", "male"])
def test_draw_has_the_published_percentiles(many, sex):
    h = np.array([p.height for p in many if p.sex == sex]) * 100.0     # [cm]
    m = np.array([p.mass for p in many if p.sex == sex])
    assert 9_000 < h.size < 11_000                                      # equal odds
    np.testing.assert_allclose(np.percentile(h, PERCENTILES), HEIGHT_CM[sex]["percentiles"],
                               atol=0.5)
    np.testing.assert_allclose(np.percentile(m / (h / 100.0) ** 2, PERCENTILES),
                               BMI[sex]["percentiles"], rtol=0.015)
    # the weight, not used by the draw: its published percentiles (10th-90th) and mean
    # follow from height and BMI to within 2.5 %
    inner = slice(1, -1)
    np.testing.assert_allclose(np.percentile(m, PERCENTILES)[inner],
                               np.array(WEIGHT_KG[sex]["percentiles"])[inner], rtol=0.025)
    assert m.mean() == pytest.approx(WEIGHT_KG[sex]["mean"], rel=0.01)


def test_draw_is_seeded_distinct_and_inside_the_accepted_ranges(many):
    assert patient_population(30, seed=5) == patient_population(30, seed=5)
    assert patient_population(30, seed=5) != patient_population(30, seed=6)
    assert len({p.key for p in many}) == len(many)
    h = np.array([p.height for p in many])
    m = np.array([p.mass for p in many])
    assert HEIGHT_RANGE[0] <= h.min() and h.max() <= HEIGHT_RANGE[1]
    assert MASS_RANGE[0] <= m.min() and m.max() <= MASS_RANGE[1]
    assert np.all(np.round(h, 3) == h) and np.all(np.round(m, 1) == m)   # 0.1 cm, 0.1 kg
    women = patient_population(50, seed=1, sexes=("female",))
    assert {p.sex for p in women} == {"female"}
    # a longer draw starts with the shorter one (the same stream): --resume finds its rows
    assert patient_population(60, seed=5)[:30] == patient_population(30, seed=5)


@pytest.mark.parametrize("n, seed, sexes, key", [
    (0, 0, ("male",), "--population"), (10**6, 0, ("male",), "--population"),
    (True, 0, ("male",), "--population"), (5, -1, ("male",), "--seed"),
    (5, 0, ("robot",), "sex"), (5, 0, (), "--sexes")])
def test_bad_requests_are_refused(n, seed, sexes, key):
    with pytest.raises(ConfigError) as ei:
        patient_population(n, seed, sexes)
    assert ei.value.key == key
