"""``encoder_jump``: a reading moves farther in one tick than the commanded rate explains."""

from __future__ import annotations

from typing import Any

import numpy as np

from ...variants import MONITORS, MonitorBlock, MonitorContext, MonitorSpec


def rows(ctx: MonitorContext) -> list[MonitorBlock]:
    # the reading's change beyond what the commanded rate explains over the tick
    one = np.ones(ctx.m)
    step = ctx.dt * one
    ch = tuple(ctx.robot.cable_names)
    lim = ctx.settings.encoder_jump
    return [MonitorBlock({"q": -one, "q_prev": one, "dq_d": step}, lim, ch),
            MonitorBlock({"q": one, "q_prev": -one, "dq_d": -step}, lim, ch)]


def detail(z: dict[str, Any], ch: int, s: Any) -> str:
    # the quantity compared with the limit: the reading's change beyond the commanded
    # motion over the tick
    dq = z["q"][ch] - z["q_prev"][ch]
    planned = z["dq_d"][ch] * float(z["dt"])
    return f"reading moved {dq:+.4g} rad in one tick, {dq - planned:+.4g} rad beyond the " \
           f"commanded {planned:+.4g} rad (limit {s.encoder_jump[ch]:.4g} rad)"


MONITOR = MONITORS.register(MonitorSpec(
    name="encoder_jump", help="a reading moves farther in one tick than the commanded rate "
    "explains", rows=rows, detail=detail, names_cable=True, blames=True,
    verdict="bad_encoder", order=1))
