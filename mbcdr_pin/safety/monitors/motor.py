r"""``motor``: a winch's drive applied a torque other than the one commanded the tick
before (the drive's reported torque, its current, is the plant's applied torque): its
motor lost power or its drive failed.

:math:`|\mathrm{sat}(\tau_{cmd,k-1}) - \tau_{applied,k-1}| \le b`, with the band b the
``motor`` setting (a fraction, 2 % by default) of the winch's torque_max: a drive's
current loop tracks its command to within a few per cent."""

from __future__ import annotations

from typing import Any

import numpy as np

from ...variants import MONITORS, MonitorBlock, MonitorContext, MonitorSpec


def rows(ctx: MonitorContext) -> list[MonitorBlock]:
    one = np.ones(ctx.m)
    band = ctx.settings.motor * np.asarray(ctx.robot.winch.torque_max, float)
    ch = tuple(ctx.robot.cable_names)
    return [MonitorBlock({"cmd_prev": -one, "tau_prev": one}, band, ch),
            MonitorBlock({"cmd_prev": one, "tau_prev": -one}, band, ch)]


def detail(z: dict[str, Any], ch: int, s: Any) -> str:
    return f"drive applied {z['tau_prev'][ch]:.3f} N m of {z['cmd_prev'][ch]:.3f} N m " \
           "commanded: motor or drive lost"


MONITOR = MONITORS.register(MonitorSpec(
    name="motor", help="a winch's drive applies a torque other than the one commanded "
    "(motor power lost)", rows=rows, detail=detail, names_cable=True, verdict="unusable",
    order=0.5))
