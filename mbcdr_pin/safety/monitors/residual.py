r"""``residual``: the forward kinematics' residual (the length mismatch no posture
explains, :math:`Z^T(\rho(\hat\theta^-) - \rho^\star)` with Z a basis of the null space of
W) exceeds ``residual``: an encoder or a load cell disagrees with the others. A robot with
as many cables as joints has none."""

from __future__ import annotations

from typing import Any

import numpy as np

from ...variants import MONITORS, MonitorBlock, MonitorContext, MonitorSpec


def rows(ctx: MonitorContext) -> list[MonitorBlock]:
    p = ctx.p
    if not p:
        return []
    res = np.full(p, ctx.settings.residual)
    ch = tuple(f"null direction {i}" for i in range(p))
    return [MonitorBlock({"r": -np.ones(p)}, res, ch), MonitorBlock({"r": np.ones(p)}, res, ch)]


def detail(z: dict[str, Any], ch: int, s: Any) -> str:
    return f"forward-kinematics residual {z['r'][ch]:.3g} m (limit " \
           f"{s.residual:g} m): an encoder or a load cell disagrees"


MONITOR = MONITORS.register(MonitorSpec(
    name="residual", help="the forward kinematics' residual exceeds its limit", rows=rows,
    detail=detail, order=5))
