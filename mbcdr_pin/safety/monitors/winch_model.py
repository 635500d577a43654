r"""``winch_model``: a load cell disagrees with its winch's equation (eq. 10),
:math:`T = (I_m\ddot q - \tau + f(\dot q))/r`, filtered: the cell, the motor or the
encoder of that winch is wrong.

The filtered error is the monitor's state (z's ``elc`` block, carried to the next tick):
:math:`e_k = (1 - b) e_{k-1} + b (T_w - T)`, :math:`T_w = (I_m (\dot q - \dot q_{prev})/\Delta t
- \tau_{prev} + F_v \dot q) / r` (eq. 10, Coulomb left out)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ...variants import MONITORS, MonitorBlock, MonitorContext, MonitorSpec


def state(ctx: MonitorContext) -> dict[str, Any]:
    """The coefficients of :math:`e_k` on z."""
    w = ctx.robot.winch
    b = 1.0 - math.exp(-2.0 * math.pi * ctx.settings.winch_model_hz * ctx.dt)
    I_m, r, Fv = np.asarray(w.inertia, float), np.asarray(w.r, float), \
        np.asarray(w.viscous, float)
    one = np.ones(ctx.m)
    return {"elc": (1.0 - b) * one, "dq": b * (I_m / ctx.dt + Fv) / r,
            "dq_prev": -b * I_m / ctx.dt / r, "tau_prev": -b / r, "T": -b * one}


def rows(ctx: MonitorContext) -> list[MonitorBlock]:
    e = state(ctx)
    wm = np.full(ctx.m, ctx.settings.winch_model)
    ch = tuple(ctx.robot.cable_names)
    return [MonitorBlock({k: -v for k, v in e.items()}, wm, ch), MonitorBlock(e, wm, ch)]


def detail(z: dict[str, Any], ch: int, s: Any) -> str:
    e = z["e"][ch]
    return f"load cell {e:+.1f} N off the winch model (filtered; band " \
           f"{s.winch_model:g} N): its cell, motor or encoder is wrong"


MONITOR = MONITORS.register(MonitorSpec(
    name="winch_model", help="a load cell disagrees with its winch's equation (eq. 10), "
    "filtered", rows=rows, detail=detail, state=state, names_cable=True, verdict="bad_cell",
    order=3))
