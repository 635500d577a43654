r"""Body-segment parameters of the human leg from de Leva (1996), Table 4.

This module holds the one copy of the table in the package. Everything else (the
patient URDF, the limb capsules, the tests) reads it from here.

Reference:
    de Leva P. (1996) "Adjustments to Zatsiorsky-Seluyanov's segment inertia
    parameters", *Journal of Biomechanics* 29(9):1223-1230, Table 4 (upper part, the
    segment definitions by joint centres and the heel/toe tip).

The rows used here (upper part of Table 4), with the male / female reference lengths:

* thigh: hip joint centre -> knee joint centre, 422.2 / 368.5 mm;
* shank (de Leva's "leg"): knee joint centre -> lateral malleolus, 434.0 / 432.3 mm;
* foot: heel (pternion) -> tip of the longest toe (acropodion), 258.1 / 228.3 mm.

Reference subjects: male stature 1741 mm and mass 73.0 kg; female 1735 mm and 61.9 kg.
Lengths scale with stature and masses with body mass:

.. math::

    L = \frac{L_\text{ref}}{H_\text{ref}} H, \qquad m = f_m M, \qquad
    I_{kk} = m (r_k L)^2 .

Pitfalls (read before using the table):

1. **The foot CoM is measured from the heel**, along the heel -> toe tip line, not from
   the ankle. Its position relative to the ankle joint therefore needs the position of
   the heel in the foot frame (``heel_setback`` and ``ankle_height`` below), which de
   Leva does not give.
2. **"Sagittal r" is not the flexion axis.** de Leva's *sagittal* radius of gyration is
   about the sagittal (antero-posterior) axis; flexion-extension in the sagittal plane
   turns about the medio-lateral axis, which is de Leva's *transverse* radius. The
   inertia about the joint axis (``Iyy`` here) uses ``r_trans``. For the thigh and the
   shank this is the usual reading; for the foot, whose long axis is antero-posterior,
   the sagittal column is taken about the vertical axis (the larger value, consistent
   with a foot that is wider than it is high) and the transverse column about the
   medio-lateral axis. Some public code maps the foot the other way round (Gurchiek's
   ``deleva.m``); the two differ by about 10 % in the foot's ``Iyy``.
3. The shank row ends at the lateral malleolus. de Leva also gives a knee joint centre
   -> ankle joint centre row (lower part of Table 4: 440.3 / 438.6 mm, CoM 43.95 /
   43.52 %); do not mix the two rows (the female numbers first given to this module
   did: 432.3 mm with 43.52 % and r = 26.7 / 26.3 / 9.2 %, which belong to the
   ankle-joint-centre row; the published lateral-malleolus row is 44.16 % and
   r = 27.1 / 26.7 / 9.3 %).

Estimates that are **not** in de Leva (documented choices, not measurements):

* ankle height (floor to the ankle joint centre) ``0.039 H`` and foot width ``0.055 H``:
  Winter D. A. (2009) *Biomechanics and Motor Control of Human Movement*, 4th ed.,
  Fig. 4.1 (segment lengths as fractions of height H);
* heel setback (the heel lies this far behind the ankle joint centre, along the foot)
  ``0.20 L_foot``: from the OpenSim gait2392 model, whose calcaneus origin (the heel)
  sits 48.8 mm behind the ankle (talus) centre for a foot of about 0.24-0.27 m;
* foot CoM height: half-way between the ankle joint centre and the sole;
* half the distance between the hip joint centres ``0.05 H`` (0.175 m between the
  joint centres of a 1.75 m subject; Bell et al. (1990) place each centre 14 % of the
  inter-ASIS distance medial of its ASIS, i.e. about 0.17-0.18 m apart for an adult
  male);
* segment densities (for the mass-equivalent cylinder radius of the visual and
  collision geometry): thigh 1050, shank 1090, foot 1100 kg/m^3, Winter (2009)
  Table 4.1 (after Dempster 1955).

Segment frames (the package-wide convention, see :mod:`mbcdr_pin.model.patient`): x forward,
y left, z up in the neutral standing posture; each frame sits at the segment's proximal
joint centre; thigh and shank point along -z; the foot frame sits at the ankle joint
centre with the heel -> toe line along +x at height ``-ankle_height``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Real

import numpy as np
import numpy.typing as npt

from ..exceptions import ConfigError
from .anthropometry_data import (
    ANKLE_HEIGHT_FRAC,
    DE_LEVA_1996,
    FOOT_COM_HEIGHT_FRAC,
    FOOT_WIDTH_FRAC,
    HEEL_SETBACK_FRAC,
    HEIGHT_RANGE,
    HIP_HALF_WIDTH_FRAC,
    MASS_RANGE,
    REFERENCE_SUBJECTS,
    SEGMENT_DENSITY,
    SEXES,
    SegmentRow,
)


def _frozen(a: npt.ArrayLike) -> np.ndarray:
    out = np.array(a, dtype=float)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class SegmentParameters:
    """Inertial parameters of one segment of one patient, in its segment frame.

    Attributes:
        name: ``"thigh"``, ``"shank"`` or ``"foot"``.
        length: segment length [m] (foot: heel to toe tip).
        mass: segment mass [kg].
        com: CoM position in the segment frame [m], shape (3,), read-only.
        inertia: inertia tensor about the CoM in the segment frame [kg m^2], shape
            (3, 3), diagonal, read-only. ``inertia[1, 1]`` is about the flexion axis.
    """

    name: str
    length: float
    mass: float
    com: np.ndarray
    inertia: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "com", _frozen(self.com))
        object.__setattr__(self, "inertia", _frozen(self.inertia))


@dataclass(frozen=True, eq=False)
class LegParameters:
    """The three segments of one patient's leg and the estimates that place them.

    Attributes:
        height: body height H [m].
        mass: body mass [kg].
        sex: ``"female"`` or ``"male"``.
        thigh: hip -> knee segment.
        shank: knee -> ankle segment.
        foot: heel -> toe tip segment, frame at the ankle joint centre.
        ankle_height: floor -> ankle joint centre [m] (estimate, ``0.039 H``).
        heel_setback: heel behind the ankle joint centre along the foot [m]
            (estimate, ``0.20 L_foot``).
        foot_width: [m] (estimate, ``0.055 H``), for the foot's geometry only.
        hip_half_width: half the distance between the hip joint centres [m]
            (estimate, ``0.05 H``).
    """

    height: float
    mass: float
    sex: str
    thigh: SegmentParameters
    shank: SegmentParameters
    foot: SegmentParameters
    ankle_height: float
    heel_setback: float
    foot_width: float
    hip_half_width: float

    @property
    def segments(self) -> tuple[SegmentParameters, SegmentParameters, SegmentParameters]:
        """``(thigh, shank, foot)``, proximal to distal."""
        return (self.thigh, self.shank, self.foot)

    @property
    def total_mass(self) -> float:
        """Mass of the whole leg [kg]."""
        return self.thigh.mass + self.shank.mass + self.foot.mass


def _check_range(key: str, value: object, bounds: tuple[float, float], unit: str) -> float:
    lo, hi = bounds
    if isinstance(value, bool) or not isinstance(value, Real):
        raise ConfigError(f"must be a number in [{lo}, {hi}] {unit}", key=key, value=value)
    x = float(value)
    if not lo <= x <= hi:  # also rejects NaN
        raise ConfigError(f"must be within [{lo}, {hi}] {unit}", key=key, value=value)
    return x


def check_sex(sex: object) -> str:
    """Return ``sex`` if it is ``"female"`` or ``"male"``; raise :class:`ConfigError`."""
    if sex not in SEXES:
        raise ConfigError(f"must be one of {', '.join(SEXES)}", key="sex", value=sex)
    return str(sex)


def check_subject(height: object, mass: object, sex: object) -> tuple[float, float, str]:
    """Validate a patient's height [m], body mass [kg] and sex; return them typed.

    Raises:
        ConfigError: naming the key (``height``, ``mass`` or ``sex``) and the value.
    """
    return (_check_range("height", height, HEIGHT_RANGE, "m"),
            _check_range("mass", mass, MASS_RANGE, "kg"),
            check_sex(sex))


def _limb_inertia(m: float, length: float, row: SegmentRow) -> np.ndarray:
    """Thigh and shank: long axis z, flexion axis y (``r_trans``), x antero-posterior."""
    return np.diag([m * (row.r_sag * length) ** 2,
                    m * (row.r_trans * length) ** 2,
                    m * (row.r_long * length) ** 2])


def _foot_inertia(m: float, length: float, row: SegmentRow) -> np.ndarray:
    """Foot: long axis x, flexion axis y (``r_trans``), z vertical (``r_sag``)."""
    return np.diag([m * (row.r_long * length) ** 2,
                    m * (row.r_trans * length) ** 2,
                    m * (row.r_sag * length) ** 2])


def leg_parameters(height: float, mass: float, sex: str) -> LegParameters:
    r"""Scale de Leva (1996) Table 4 to one patient.

    Args:
        height: body height H [m], in [1.0, 2.3].
        mass: body mass M [kg], in [20, 250].
        sex: ``"female"`` or ``"male"`` (the column of the table).

    Returns:
        The thigh, shank and foot in their segment frames (see the module docstring),
        with the ankle height, heel setback, foot width and hip half width.

    Raises:
        ConfigError: a value is out of range (the error names ``height``, ``mass`` or
            ``sex`` and carries the value).

    Thigh and shank (frame at the proximal joint, pointing along -z):

    .. math::

        c = (0, 0, -f_c L), \qquad
        I = m\,\mathrm{diag}\big((r_s L)^2, (r_t L)^2, (r_l L)^2\big).

    Foot (frame at the ankle joint centre, heel at :math:`(-s, 0, -h_a)`):

    .. math::

        c = (-s + f_c L, 0, -\tfrac12 h_a), \qquad
        I = m\,\mathrm{diag}\big((r_l L)^2, (r_t L)^2, (r_s L)^2\big).
    """
    height, mass, sex = check_subject(height, mass, sex)
    ref = REFERENCE_SUBJECTS[sex]
    rows = DE_LEVA_1996[sex]

    def scaled(name: str) -> tuple[SegmentRow, float, float]:
        row = rows[name]
        return row, row.length_ref / ref.stature * height, row.mass_frac * mass

    row, length, m = scaled("thigh")
    thigh = SegmentParameters("thigh", length, m, np.array([0.0, 0.0, -row.com_frac * length]),
                              _limb_inertia(m, length, row))
    row, length, m = scaled("shank")
    shank = SegmentParameters("shank", length, m, np.array([0.0, 0.0, -row.com_frac * length]),
                              _limb_inertia(m, length, row))

    ankle_height = ANKLE_HEIGHT_FRAC * height
    row, length, m = scaled("foot")
    heel_setback = HEEL_SETBACK_FRAC * length
    # Pitfall 1: de Leva's foot CoM is measured from the heel, not from the ankle.
    foot_com = np.array([-heel_setback + row.com_frac * length, 0.0,
                         -FOOT_COM_HEIGHT_FRAC * ankle_height])
    foot = SegmentParameters("foot", length, m, foot_com, _foot_inertia(m, length, row))

    return LegParameters(height=height, mass=mass, sex=sex, thigh=thigh, shank=shank,
                         foot=foot, ankle_height=ankle_height, heel_setback=heel_setback,
                         foot_width=FOOT_WIDTH_FRAC * height,
                         hip_half_width=HIP_HALF_WIDTH_FRAC * height)


def cylinder_radius(segment: SegmentParameters) -> float:
    r"""Radius [m] of the cylinder of the segment's length, mass and density.

    .. math:: r = \sqrt{m / (\rho \pi L)}

    with the segment density :math:`\rho` of :data:`SEGMENT_DENSITY`. An estimate for
    the visual and collision geometry, not for the dynamics (which use the table).
    """
    rho = SEGMENT_DENSITY[segment.name]
    return math.sqrt(segment.mass / (rho * math.pi * segment.length))
