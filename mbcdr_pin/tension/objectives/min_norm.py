r"""``min_norm``: :math:`\min T^T T`, the smallest tensions that produce the torques
(:math:`c = 0`)."""

from __future__ import annotations

from typing import Any

from ...variants import OBJECTIVES, ObjectiveSpec


def centre(t_min: Any, t_max: Any) -> Any:
    return 0.0 * t_min


OBJECTIVE = OBJECTIVES.register(ObjectiveSpec(
    name="min_norm", help="the smallest tensions, min T^T T (c = 0)", centre=centre,
    order=2))
