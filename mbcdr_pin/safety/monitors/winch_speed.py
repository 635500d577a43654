"""``winch_speed``: a winch's estimated speed exceeds its limit."""

from __future__ import annotations

from typing import Any

import numpy as np

from ...variants import MONITORS, MonitorBlock, MonitorContext, MonitorSpec


def rows(ctx: MonitorContext) -> list[MonitorBlock]:
    one = np.ones(ctx.m)
    s = ctx.settings
    ch = tuple(ctx.robot.cable_names)
    return [MonitorBlock({"dq": -one}, s.winch_speed, ch),
            MonitorBlock({"dq": one}, s.winch_speed, ch)]


def detail(z: dict[str, Any], ch: int, s: Any) -> str:
    return f"winch speed {z['dq'][ch]:+.2f} rad/s, limit {s.winch_speed[ch]:.2f} rad/s"


MONITOR = MONITORS.register(MonitorSpec(
    name="winch_speed", help="a winch's estimated speed exceeds its limit", rows=rows,
    detail=detail, order=8))
