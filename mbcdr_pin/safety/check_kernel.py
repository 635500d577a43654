"""The supervisor's per-tick evaluation of its monitors as a compiled kernel (Numba).

:func:`evaluate` is the arithmetic of :class:`~mbcdr_pin.safety.supervisor.Supervisor`'s
check while running: the forward-kinematics residual :math:`r = Z_k f` (p rows), the
vector z of the tick's readings and carried state, every monitor's rows and the carry at
once, :math:`y = S z`, and the smallest of the monitors' rows, in one call instead of
four numpy calls and a concatenation. What the supervisor decides from y is unchanged:
it reads the same y, computed with the same products (to rounding).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..model.jit import compile_kernels

__all__ = ["compiled", "evaluate"]


def evaluate(Zj, f, r, T, q, dq, x, tau, tau_applied, c_rest, dq_ref, S, z, y, n_check):
    """Fill r, z and y (the buffers of the supervisor's ``_build_monitors``); returns
    ``min(y[:n_check])`` (NaN when one is NaN, as numpy's; inf without a row)."""
    p = r.shape[0]
    m = T.shape[0]
    for i in range(p):
        s = 0.0
        for c in range(m):
            s += Zj[i, c] * f[c]
        r[i] = s
    # z = [T, q, dq, x_hat, r, tau, tau_prev, q_prev, dq_prev, elc, dq_d, 1]
    o = 0
    for i in range(m):
        z[o + i] = T[i]
    o += m
    for i in range(m):
        z[o + i] = q[i]
    o += m
    for i in range(m):
        z[o + i] = dq[i]
    o += m
    for i in range(x.shape[0]):
        z[o + i] = x[i]
    o += x.shape[0]
    for i in range(p):
        z[o + i] = r[i]
    o += p
    for i in range(m):
        z[o + i] = tau[i]
    o += m
    for i in range(m):
        z[o + i] = tau_applied[i]
    o += m
    for i in range(c_rest.shape[0]):
        z[o + i] = c_rest[i]
    o += c_rest.shape[0]
    for i in range(m):
        z[o + i] = dq_ref[i]
    o += m
    z[o] = 1.0
    nz = z.shape[0]
    low = np.inf
    nan = False
    for row in range(S.shape[0]):
        s = 0.0
        for c in range(nz):
            s += S[row, c] * z[c]
        y[row] = s
        if row < n_check:
            if s < low:
                low = s
            elif s != s:                            # numpy's min propagates a NaN
                nan = True
    return np.nan if nan else low


_COMPILED: dict[str, Any] | None = None
_TRIED = False


def compiled() -> dict[str, Any] | None:
    """The kernel compiled by Numba, or None without it (once per process)."""
    global _COMPILED, _TRIED
    if not _TRIED:
        _TRIED = True
        _COMPILED = compile_kernels({"evaluate": evaluate}, warm_up=_warm_up,
                                    what="supervisor kernel")
    return _COMPILED


def _warm_up(k: dict[str, Any]) -> None:
    m, n, p = 2, 1, 1
    nz = 9 * m + 2 * n + p + 1
    v = np.zeros(m)
    y = np.zeros(5 + 4 * m)
    k["evaluate"](np.zeros((p, m)), v, np.zeros(p), v, v, v, np.zeros(2 * n), v, v,
                  y[5 + m:], v, np.zeros((y.size, nz)), np.zeros(nz), y, 5)
