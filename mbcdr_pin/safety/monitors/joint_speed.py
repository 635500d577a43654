"""``joint_speed``: a joint's estimated speed exceeds its limit."""

from __future__ import annotations

from typing import Any

import numpy as np

from ...variants import MONITORS, MonitorBlock, MonitorContext, MonitorSpec


def rows(ctx: MonitorContext) -> list[MonitorBlock]:
    n, s = ctx.n, ctx.settings
    sel = np.hstack([np.zeros((n, n)), np.eye(n)])
    ch = tuple(ctx.robot.joint_names)
    return [MonitorBlock({"x": -sel}, s.joint_speed, ch),
            MonitorBlock({"x": sel}, s.joint_speed, ch)]


def detail(z: dict[str, Any], ch: int, s: Any) -> str:
    n = len(s.joint_speed)
    unit = s.joint_units[ch] if ch < len(s.joint_units) else "rad"
    return f"estimated speed {z['x'][n + ch]:+.3f} {unit}/s, limit " \
           f"{s.joint_speed[ch]:.3f} {unit}/s"


MONITOR = MONITORS.register(MonitorSpec(
    name="joint_speed", help="a joint's estimated speed exceeds its limit", rows=rows,
    detail=detail, order=7))
