"""The sensors' per-tick arithmetic as compiled kernels (Numba).

:func:`encoder_update` is :class:`~mbcdr_pin.sim.sensors.Encoder`'s sample after the
reading (an ideal reading is the true angle) with its rate filter
(:class:`~mbcdr_pin.estimation.rate_filter.RateFilter`'s update: the backward
difference, then the first-order low-pass), and :func:`load_cell_update` an ideal or
band-limited load cell's (:class:`~mbcdr_pin.sim.sensors.LoadCell`, without bias, noise
or quantisation); the same operations as the numpy forms, one call each.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..model.jit import compile_kernels

__all__ = ["compiled", "encoder_update", "load_cell_update"]


def encoder_update(q_true, ideal, q_meas, prev, rate, v, inv_dt, alpha):
    """The reading (``q_true`` when ``ideal``; else ``q_meas`` holds it already) and the
    filtered rate, written into ``rate``."""
    for j in range(q_meas.shape[0]):
        if ideal:
            q_meas[j] = q_true[j]
        x = q_meas[j]
        d = (x - prev[j]) * inv_dt                  # backward difference
        prev[j] = x
        d = (d - rate[j]) * alpha
        v[j] = d
        rate[j] = rate[j] + d                       # first-order low-pass


def load_cell_update(T_true, y, out, alpha):
    """``y += alpha (T - y)`` (``y = T`` at alpha = 1) and the reading ``out = y``."""
    for j in range(y.shape[0]):
        if alpha == 1.0:
            y[j] = T_true[j]
        else:
            y[j] = y[j] + (T_true[j] - y[j]) * alpha
        out[j] = y[j]


_COMPILED: dict[str, Any] | None = None
_TRIED = False


def compiled() -> dict[str, Any] | None:
    """The kernels compiled by Numba, or None without it (once per process)."""
    global _COMPILED, _TRIED
    if not _TRIED:
        _TRIED = True
        _COMPILED = compile_kernels({"encoder_update": encoder_update,
                                     "load_cell_update": load_cell_update},
                                    warm_up=_warm_up, what="sensor kernels")
    return _COMPILED


def _warm_up(k: dict[str, Any]) -> None:
    v = np.zeros(2)
    k["encoder_update"](v, True, v.copy(), v.copy(), v.copy(), v.copy(), 1e3, 0.5)
    k["load_cell_update"](v, v.copy(), v.copy(), 1.0)
