"""``encoder_frozen``: a winch's estimated rate is ``frozen_rate`` off its commanded rate
through the encoders' filter (a reading that stopped while its winch is driven, or a
winch that runs away)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ...variants import MONITORS, MonitorBlock, MonitorContext, MonitorSpec


def rows(ctx: MonitorContext) -> list[MonitorBlock]:
    one = np.ones(ctx.m)
    fr = np.full(ctx.m, ctx.settings.frozen_rate)
    ch = tuple(ctx.robot.cable_names)
    return [MonitorBlock({"dq": -one, "dq_d": one}, fr, ch),
            MonitorBlock({"dq": one, "dq_d": -one}, fr, ch)]


def detail(z: dict[str, Any], ch: int, s: Any) -> str:
    d = z["dq"][ch] - z["dq_d"][ch]
    return f"estimated rate {d:+.3f} rad/s off the commanded {z['dq_d'][ch]:+.3f} rad/s " \
           f"(limit {s.frozen_rate:g} rad/s): the reading stopped, or the winch runs away"


MONITOR = MONITORS.register(MonitorSpec(
    name="encoder_frozen", help="a winch's estimated rate is off its commanded rate",
    rows=rows, detail=detail, names_cable=True, blames=True, verdict="frozen_or_runaway",
    order=2))
