"""The leg's scenario presets, switched on by ``roles:`` in the cable file.

With the roles set, ``convergence`` starts the paper's way, 0.05 rad off at the hip and
the knee, and ``disturbance`` pushes the knee (5 N m flexion for 0.2 s in mid-swing, at
75 % of the first cycle). A ``scenarios:`` section in the cable file overrides both.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Final

from ..config.sections import DisturbanceConfig

__all__ = ["leg_convergence_offset", "leg_disturbance"]

#: The paper's convergence case: the leg starts this far off at the hip and the knee [rad].
PAPER_OFFSET: Final = 0.05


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
