"""The leg's scenario presets, switched on by ``roles:`` in the cable file.

With the roles set, ``convergence`` starts the paper's way, 0.05 rad off at the hip and
the knee, and ``disturbance`` pushes the knee (5 N m flexion for 0.2 s in mid-swing, at
75 % of the first cycle). A ``scenarios:`` section in the cable file overrides both.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Final

from ..config.sections import DisturbanceConfig

__all__ = ["LEG_CABLE_BREAK", "leg_cable_break", "leg_convergence_offset", "leg_disturbance"]

#: The paper's convergence case: the leg starts this far off at the hip and the knee [rad].
PAPER_OFFSET: Final = 0.05

#: The worst cable break of the shipped leg on its gait: (cable, phase of the cycle; the
#: break time is phase x period), found by ``benchmarks/worst_cable_break.py``, which
#: breaks each of the 4 cables at 20 times of the 2.5 s cycle (0.2 s + i/20 of it), runs
#: each to 1.5 s after its break, and ranks them by the largest joint excursion beyond
#: the range of motion, then the later stop, then the peak tension (the script prints
#: the figures of each break). The worst is the heel at 1.7 s (phase 0.68). The phase is
#: the quotient 1.7 / 2.5: no float times 2.5 is 1.7 exactly, and its product (within an
#: ulp) strikes at the 1.700 s tick, as the search's run did.
LEG_CABLE_BREAK: tuple[str, float] | None = ("heel", 1.7 / 2.5)


def leg_convergence_offset(roles: Mapping[str, str]) -> dict[str, float] | None:
    """{hip joint: 0.05, knee joint: 0.05} when the roles name them, else None."""
    if "hip" in roles and "knee" in roles:
        return {roles["hip"]: PAPER_OFFSET, roles["knee"]: PAPER_OFFSET}
    return None


def leg_disturbance(roles: Mapping[str, str]) -> DisturbanceConfig | None:
    """A 5 N m knee-flexion pulse of 0.2 s centred at 75 % of the cycle (mid-swing)."""
    if "knee" in roles:
        return DisturbanceConfig(joint=roles["knee"], torque=5.0, phase=0.75, length=0.2)
    return None


def leg_cable_break(roles: Mapping[str, str],
                    cables: tuple[str, ...]) -> tuple[str, float] | None:
    """The leg's worst cable break (cable, phase), when the roles are set and the cable
    file has that cable; else None (the generic default applies)."""
    if "hip" in roles and LEG_CABLE_BREAK is not None and LEG_CABLE_BREAK[0] in cables:
        return LEG_CABLE_BREAK
    return None
