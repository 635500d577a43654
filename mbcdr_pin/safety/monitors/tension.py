"""``tension``: a load cell reads outside [t_min - delta, t_max + delta]."""

from __future__ import annotations

from typing import Any

import numpy as np

from ...variants import MONITORS, MonitorBlock, MonitorContext, MonitorSpec


def rows(ctx: MonitorContext) -> list[MonitorBlock]:
    one = np.ones(ctx.m)
    s = ctx.settings
    ch = tuple(ctx.robot.cable_names)
    return [MonitorBlock({"T": one}, -s.t_low, ch), MonitorBlock({"T": -one}, s.t_high, ch)]


def detail(z: dict[str, Any], ch: int, s: Any) -> str:
    return f"load cell reads {z['T'][ch]:.1f} N, outside [{s.t_low[ch]:.1f}, " \
           f"{s.t_high[ch]:.1f}] N"


MONITOR = MONITORS.register(MonitorSpec(
    name="tension", help="a load cell reads outside [t_min - delta, t_max + delta]",
    rows=rows, detail=detail, names_cable=True, verdict="unusable", order=4))
