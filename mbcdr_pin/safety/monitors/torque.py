"""``torque``: a commanded motor torque is at +-torque_max (saturated)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ...variants import MONITORS, MonitorBlock, MonitorContext, MonitorSpec


def rows(ctx: MonitorContext) -> list[MonitorBlock]:
    one = np.ones(ctx.m)
    tmax = np.asarray(ctx.robot.winch.torque_max, float) * (1.0 - 1e-9)
    ch = tuple(ctx.robot.cable_names)
    return [MonitorBlock({"tau": -one}, tmax, ch), MonitorBlock({"tau": one}, tmax, ch)]


def detail(z: dict[str, Any], ch: int, s: Any) -> str:
    lim = f"±{s.torque_max[ch]:g} N m" if ch < len(s.torque_max) else "its motor's limit"
    return f"commanded torque {z['tau'][ch]:+.3f} N m, at {lim} (saturated)"


MONITOR = MONITORS.register(MonitorSpec(
    name="torque", help="a commanded motor torque is saturated", rows=rows, detail=detail,
    order=9))
