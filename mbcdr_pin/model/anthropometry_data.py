"""de Leva (1996) Table 4 and the estimates that place the segments: data only.

See :mod:`mbcdr_pin.model.anthropometry` for the reference, the pitfalls and the scaling.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Final

SEXES: Final = ("female", "male")
SEGMENTS: Final = ("thigh", "shank", "foot")

HEIGHT_RANGE: Final = (1.0, 2.3)  # [m] accepted stature
MASS_RANGE: Final = (20.0, 250.0)  # [kg] accepted body mass

# Estimates not in de Leva (see the module docstring for the sources).
ANKLE_HEIGHT_FRAC: Final = 0.039  # [H] floor -> ankle joint centre, Winter (2009) Fig. 4.1
FOOT_WIDTH_FRAC: Final = 0.055  # [H] Winter (2009) Fig. 4.1
HEEL_SETBACK_FRAC: Final = 0.20  # [L_foot] heel behind the ankle centre, gait2392 estimate
FOOT_COM_HEIGHT_FRAC: Final = 0.5  # [ankle_height] foot CoM below the ankle centre
HIP_HALF_WIDTH_FRAC: Final = 0.05  # [H] half the distance between the hip joint centres
SEGMENT_DENSITY: Final = MappingProxyType(  # [kg/m^3] Winter (2009) Table 4.1
    {"thigh": 1050.0, "shank": 1090.0, "foot": 1100.0}
)


@dataclass(frozen=True)
class ReferenceSubject:
    """The subject a column of de Leva's table was measured on.

    Attributes:
        stature: body height [m].
        mass: body mass [kg].
    """

    stature: float
    mass: float


@dataclass(frozen=True)
class SegmentRow:
    """One row of de Leva (1996) Table 4, for one segment and one sex.

    Attributes:
        name: ``"thigh"``, ``"shank"`` or ``"foot"``.
        length_ref: segment length of the reference subject [m].
        mass_frac: segment mass over body mass [-].
        com_frac: CoM distance from the proximal endpoint over the segment length [-]
            (foot: from the heel, along heel -> toe tip).
        r_sag: radius of gyration about the sagittal (antero-posterior) axis over the
            segment length [-] (foot: about the vertical axis, see the module notes).
        r_trans: radius of gyration about the transverse (medio-lateral) axis, the
            flexion axis, over the segment length [-].
        r_long: radius of gyration about the segment's long axis over its length [-].
    """

    name: str
    length_ref: float
    mass_frac: float
    com_frac: float
    r_sag: float
    r_trans: float
    r_long: float


def _row(name: str, length_mm: float, mass_pct: float, com_pct: float, r_sag_pct: float,
         r_trans_pct: float, r_long_pct: float) -> SegmentRow:
    """A table row from the paper's units (mm and %) to SI and fractions."""
    return SegmentRow(name, length_mm / 1000.0, mass_pct / 100.0, com_pct / 100.0,
                      r_sag_pct / 100.0, r_trans_pct / 100.0, r_long_pct / 100.0)


#: de Leva (1996) Table 4 in the paper's units: length [mm], mass [%], CoM [%],
#: radii of gyration sagittal / transverse / longitudinal [%].
DE_LEVA_1996: Final = MappingProxyType({
    "male": MappingProxyType({
        "thigh": _row("thigh", 422.2, 14.16, 40.95, 32.9, 32.9, 14.9),
        "shank": _row("shank", 434.0, 4.33, 44.59, 25.5, 24.9, 10.3),
        "foot": _row("foot", 258.1, 1.37, 44.15, 25.7, 24.5, 12.4),
    }),
    "female": MappingProxyType({
        "thigh": _row("thigh", 368.5, 14.78, 36.12, 36.9, 36.4, 16.2),
        "shank": _row("shank", 432.3, 4.81, 44.16, 27.1, 26.7, 9.3),
        "foot": _row("foot", 228.3, 1.29, 40.14, 29.9, 27.9, 13.9),
    }),
})

#: The reference subjects of de Leva (1996) Table 4.
REFERENCE_SUBJECTS: Final = MappingProxyType({
    "male": ReferenceSubject(stature=1.741, mass=73.0),
    "female": ReferenceSubject(stature=1.735, mass=61.9),
})
