"""Published distributions of adult height, weight and BMI by sex (data only).

Source: Fryar CD, Gu Q, Afful J, Carroll MD, Ogden CL. *Anthropometric reference data
for children and adults: United States, August 2021-August 2023.* National Center for
Health Statistics, Vital Health Stat 3(50), 2025, https://doi.org/10.15620/cdc/174595.
Measured (not self-reported) in the National Health and Nutrition Examination Survey
(NHANES), adults aged 20 and over, weighted to the civilian noninstitutionalized U.S.
population; pregnant women are excluded from weight and BMI. Table 7 (standing height
[cm]), Table 3 (weight [kg]) and Table 10 (BMI [kg/m^2]): the weighted mean and the 5th,
10th, 15th, 25th, 50th, 75th, 85th, 90th and 95th percentiles, "20 and older" rows.

:mod:`mbcdr_pin.studies.patient_population` samples patients from these: the height from
a normal law with the published mean and the spread of the published 5th-95th
percentiles, the BMI from a log-normal law with the published median and spread, and
the mass as BMI x height^2 (BMI is nearly independent of height, which is what it is
built for; the published weight percentiles check the result, ``tests/
test_patient_population.py``).
"""

from __future__ import annotations

from typing import Final

#: The percentiles of the tables, in order.
PERCENTILES: Final = (5, 10, 15, 25, 50, 75, 85, 90, 95)

SOURCE: Final = ("Fryar CD, Gu Q, Afful J, Carroll MD, Ogden CL. Anthropometric reference "
                 "data for children and adults: United States, August 2021-August 2023. "
                 "Vital Health Stat 3(50), NCHS, 2025, Tables 3, 7 and 10 (adults aged 20 "
                 "and over), doi:10.15620/cdc/174595")

#: Table 7: standing height [cm], adults aged 20 and over.
HEIGHT_CM: Final = {
    "male": {"n": 2690, "mean": 175.1, "sem": 0.3,
             "percentiles": (162.2, 165.2, 167.5, 170.0, 175.2, 180.1, 183.0, 184.8, 187.2)},
    "female": {"n": 3307, "mean": 161.2, "sem": 0.2,
               "percentiles": (149.6, 152.0, 153.9, 156.4, 161.2, 166.1, 168.6, 170.4,
                               172.5)},
}

#: Table 3: weight [kg], adults aged 20 and over (pregnant women excluded).
WEIGHT_KG: Final = {
    "male": {"n": 2688, "mean": 90.3, "sem": 0.9,
             "percentiles": (60.9, 66.6, 70.0, 75.4, 86.6, 100.6, 111.0, 118.8, 131.8)},
    "female": {"n": 3254, "mean": 77.9, "sem": 0.8,
               "percentiles": (50.7, 54.7, 57.8, 62.6, 73.5, 89.2, 99.9, 107.2, 119.2)},
}

#: Table 10: body mass index [kg/m^2], adults aged 20 and over (pregnant women excluded).
BMI: Final = {
    "male": {"n": 2680, "mean": 29.4, "sem": 0.3,
             "percentiles": (20.9, 22.3, 23.4, 24.9, 28.2, 32.6, 35.1, 37.8, 42.1)},
    "female": {"n": 3249, "mean": 30.0, "sem": 0.3,
               "percentiles": (19.7, 21.5, 22.4, 24.1, 28.3, 34.4, 38.4, 40.9, 44.9)},
}
