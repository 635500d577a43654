r"""``mid_range``: :math:`\min \|T - T_{ref}\|^2` with :math:`T_{ref} = (t_{\min} +
t_{\max})/2`, the tensions nearest the middle of their ranges (the most room either way);
the default."""

from __future__ import annotations

from typing import Any

from ...variants import OBJECTIVES, ObjectiveSpec


def centre(t_min: Any, t_max: Any) -> Any:
    return 0.5 * (t_min + t_max)


OBJECTIVE = OBJECTIVES.register(ObjectiveSpec(
    name="mid_range", help="the tensions nearest mid-range, min |T - (t_min + t_max)/2|^2 "
    "(the default)", centre=centre, order=1))
