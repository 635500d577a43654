"""Normative sagittal joint angles of healthy gait: keypoints only (a data table).

The curves through them are built in :mod:`mbcdr_pin.plan.gait`.
"""

from __future__ import annotations

from types import MappingProxyType
from typing import Final

#: Keypoints of the normative sagittal joint angles over one gait cycle, as
#: ``(phase [0-1), angle [deg])`` from heel strike (0). Approximate values of the mean
#: curves of healthy adults at free speed in Perry J. & Burnfield J. M. (2010), *Gait
#: Analysis: Normal and Pathological Function*, 2nd ed., SLACK, ch. 4-7, and Winter D. A.
#: (2009), *Biomechanics and Motor Control of Human Movement*, 4th ed., Wiley (normal
#: gait data, Appendix A), taken near the gait-phase boundaries of Perry & Burnfield
#: (loading response ~12 %, mid stance ~31 %, terminal stance ~50 %, toe-off ~62 %,
#: initial swing ~73-75 %, mid swing ~87 %). Hip flexion, knee flexion and ankle
#: dorsiflexion are positive (docs/paper_corrections.md, "Signs and units").
GAIT_KEYPOINTS_DEG: Final = MappingProxyType({
    # hip: +30 at heel strike, extends through stance to -10 at the end of terminal
    # stance, back to ~0 at toe-off, flexes to its peak ~35 late in mid swing
    "hip": ((0.00, 30.0), (0.12, 25.0), (0.31, 5.0), (0.50, -10.0), (0.62, 0.0),
            (0.75, 20.0), (0.87, 35.0)),
    # knee: ~5 at heel strike, loading-response peak ~18 near 15 %, ~5 in terminal
    # stance (40 %), ~40 at toe-off, swing peak ~62 near 72 %, ~25 at 87 %, ~5 before
    # the next heel strike
    "knee": ((0.00, 5.0), (0.15, 18.0), (0.40, 5.0), (0.62, 40.0), (0.72, 62.0),
             (0.87, 25.0), (0.95, 5.0)),
    # ankle: 0 at heel strike, ~5 plantarflexion in loading response, ~5 dorsiflexion
    # in mid stance, peak dorsiflexion ~10 near 45 %, peak plantarflexion ~18 at
    # toe-off, back to neutral by mid swing
    "ankle": ((0.00, 0.0), (0.08, -5.0), (0.31, 5.0), (0.45, 10.0), (0.62, -18.0),
              (0.75, -5.0), (0.87, 0.0)),
})

#: Half-width of the normative band drawn around the mean curves [deg]: approximate
#: inter-subject standard deviations of the sagittal angles of healthy adults at free
#: speed, taken as constant over the cycle (Winter 2009, normal gait data, where they
#: range about 4-7 deg at the hip, 5-7 deg at the knee and 3-5 deg at the ankle).
GAIT_BAND_SD_DEG: Final = MappingProxyType({"hip": 5.0, "knee": 6.0, "ankle": 4.0})
