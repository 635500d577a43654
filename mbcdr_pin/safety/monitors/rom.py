"""``rom``: a joint's estimate leaves the patient's range of motion."""

from __future__ import annotations

from typing import Any

import numpy as np

from ...variants import MONITORS, MonitorBlock, MonitorContext, MonitorSpec


def rows(ctx: MonitorContext) -> list[MonitorBlock]:
    n, s = ctx.n, ctx.settings
    sel = np.hstack([np.eye(n), np.zeros((n, n))])
    ch = tuple(ctx.robot.joint_names)
    return [MonitorBlock({"x": sel}, -s.rom_lower, ch), MonitorBlock({"x": -sel}, s.rom_upper, ch)]


def detail(z: dict[str, Any], ch: int, s: Any) -> str:
    unit = s.joint_units[ch] if ch < len(s.joint_units) else "rad"
    return f"estimate {z['x'][ch]:.4f} {unit}, outside its range of motion " \
           f"[{s.rom_lower[ch]:.4f}, {s.rom_upper[ch]:.4f}] {unit}"


MONITOR = MONITORS.register(MonitorSpec(
    name="rom", help="a joint's estimate leaves the range of motion", rows=rows,
    detail=detail, order=6))
