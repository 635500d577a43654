"""The straight cable: from the winch exit A_j to one attachment B_j (eq. 2).

Two points, one segment. :class:`~mbcdr_pin.model.robot.CableRobot` computes the straight
cables of a robot all at once (its vectorised pass, eqs. 13-17); :class:`StraightCable`
gives the same numbers through the general segment sum of
:class:`~mbcdr_pin.model.cable_kinds.base.Cable`.
"""

from __future__ import annotations

from ...config import CableConfig
from .base import Cable, register

__all__ = ["StraightCable"]


@register
class StraightCable(Cable):
    """A cable without ``route:`` (:class:`~mbcdr_pin.model.cable_kinds.base.Cable`)."""

    kind = "straight"

    @classmethod
    def accepts(cls, cfg: CableConfig) -> bool:
        return not cfg.route
