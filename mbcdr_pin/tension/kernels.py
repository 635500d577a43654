"""The closed form of the tension distribution for n = 3, m = 4, as a compiled kernel.

:func:`solve_3x4` is :meth:`~mbcdr_pin.tension.closed_form.ClosedForm.solve` unrolled for
the paper's case (its ``_solve_3x4``), with the same operations in the same order, so
that its tensions are those of the plain-Python form; compiled by Numba
(:func:`compiled`), it costs a fraction of a microsecond instead of several, and the
controllers' compiled ticks call it. :meth:`~mbcdr_pin.tension.solver.TensionSolver.
solve_into` uses it when it is available.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..model.jit import compile_kernels
from .closed_form import RANK_TOL

__all__ = ["OK", "INFEASIBLE", "RANK_DEFICIENT", "compiled", "constants", "solve_3x4"]

#: Return codes of :func:`solve_3x4`.
OK, INFEASIBLE, RANK_DEFICIENT = 0, 1, 2


def constants(t_min: np.ndarray, t_max: np.ndarray, c: np.ndarray,
              feasibility_tol: float) -> np.ndarray:
    """The constants of :func:`solve_3x4`: ``[t_min (4), t_max (4), c (4), tol,
    c is zero]``."""
    c = np.asarray(c, float)
    return np.concatenate([np.asarray(t_min, float), np.asarray(t_max, float), c,
                           [float(feasibility_tol), 1.0 if not np.any(c) else 0.0]])


def solve_3x4(W, U, cst, out):
    """The tensions of ``W T = U`` in the box closest to the centre (``out``, (4,)) and
    :data:`OK`, or :data:`INFEASIBLE` / :data:`RANK_DEFICIENT` (``out`` untouched)."""
    a0 = W[0, 0]
    a1 = W[0, 1]
    a2 = W[0, 2]
    a3 = W[0, 3]
    b0 = W[1, 0]
    b1 = W[1, 1]
    b2 = W[1, 2]
    b3 = W[1, 3]
    d0 = W[2, 0]
    d1 = W[2, 1]
    d2 = W[2, 2]
    d3 = W[2, 3]
    u0 = U[0]
    u1 = U[1]
    u2 = U[2]
    x0 = b2 * d3 - d2 * b3
    x1 = d2 * a3 - a2 * d3
    x2 = a2 * b3 - b2 * a3
    y0 = b0 * d1 - d0 * b1
    y1 = d0 * a1 - a0 * d1
    y2 = a0 * b1 - b0 * a1
    n0 = a1 * x0 + b1 * x1 + d1 * x2
    n1 = -(a0 * x0 + b0 * x1 + d0 * x2)
    n2 = a3 * y0 + b3 * y1 + d3 * y2
    n3 = -(a2 * y0 + b2 * y1 + d2 * y2)
    nn = n0 * n0 + n1 * n1 + n2 * n2 + n3 * n3
    w2 = (a0 * a0 + a1 * a1 + a2 * a2 + a3 * a3 + b0 * b0 + b1 * b1 + b2 * b2 + b3 * b3
          + d0 * d0 + d1 * d1 + d2 * d2 + d3 * d3)
    if nn <= RANK_TOL * RANK_TOL * w2 * w2 * w2:
        return RANK_DEFICIENT
    k = 0
    big = n0 * n0
    if n1 * n1 > big:
        k = 1
        big = n1 * n1
    if n2 * n2 > big:
        k = 2
        big = n2 * n2
    if n3 * n3 > big:
        k = 3
    # the null vector of W with column k replaced by U (gcross4 of those columns)
    c0a, c0b, c0d = (u0, u1, u2) if k == 0 else (a0, b0, d0)
    c1a, c1b, c1d = (u0, u1, u2) if k == 1 else (a1, b1, d1)
    c2a, c2b, c2d = (u0, u1, u2) if k == 2 else (a2, b2, d2)
    c3a, c3b, c3d = (u0, u1, u2) if k == 3 else (a3, b3, d3)
    x0 = c2b * c3d - c2d * c3b
    x1 = c2d * c3a - c2a * c3d
    x2 = c2a * c3b - c2b * c3a
    y0 = c0b * c1d - c0d * c1b
    y1 = c0d * c1a - c0a * c1d
    y2 = c0a * c1b - c0b * c1a
    p0 = c1a * x0 + c1b * x1 + c1d * x2
    p1 = -(c0a * x0 + c0b * x1 + c0d * x2)
    p2 = c3a * y0 + c3b * y1 + c3d * y2
    p3 = -(c2a * y0 + c2b * y1 + c2d * y2)
    nk = n0 if k == 0 else (n1 if k == 1 else (n2 if k == 2 else n3))
    inv = -1.0 / nk
    t0 = 0.0 if k == 0 else p0 * inv
    t1 = 0.0 if k == 1 else p1 * inv
    t2 = 0.0 if k == 2 else p2 * inv
    t3 = 0.0 if k == 3 else p3 * inv
    tol = cst[12]
    # the interval of lambda with t_min <= T0 + lambda nu <= t_max (closed_form.interval)
    lo = -math.inf
    hi = math.inf
    for j in range(4):
        t = t0 if j == 0 else (t1 if j == 1 else (t2 if j == 2 else t3))
        v = n0 if j == 0 else (n1 if j == 1 else (n2 if j == 2 else n3))
        a = cst[j]
        b = cst[4 + j]
        if v > 0.0:
            l_j = (a - t) / v
            h_j = (b - t) / v
        elif v < 0.0:
            l_j = (b - t) / v
            h_j = (a - t) / v
        else:
            if t < a - tol or t > b + tol:
                return INFEASIBLE
            continue
        if l_j > lo:
            lo = l_j
        if h_j < hi:
            hi = h_j
    if lo > hi + tol * math.sqrt(4.0 / nn):
        return INFEASIBLE
    if cst[13] != 0.0:
        lam = -(n0 * t0 + n1 * t1 + n2 * t2 + n3 * t3) / nn
    else:
        lam = (n0 * (cst[8] - t0) + n1 * (cst[9] - t1) + n2 * (cst[10] - t2)
               + n3 * (cst[11] - t3)) / nn
    if lo > hi:
        lam = 0.5 * (lo + hi)
    elif lam < lo:
        lam = lo
    elif lam > hi:
        lam = hi
    t0 += lam * n0
    t1 += lam * n1
    t2 += lam * n2
    t3 += lam * n3
    out[0] = cst[0] if t0 < cst[0] else (cst[4] if t0 > cst[4] else t0)
    out[1] = cst[1] if t1 < cst[1] else (cst[5] if t1 > cst[5] else t1)
    out[2] = cst[2] if t2 < cst[2] else (cst[6] if t2 > cst[6] else t2)
    out[3] = cst[3] if t3 < cst[3] else (cst[7] if t3 > cst[7] else t3)
    return OK


_COMPILED: dict[str, Any] | None = None
_TRIED = False


def compiled() -> dict[str, Any] | None:
    """``{"solve_3x4": ...}`` compiled by Numba, or None without it (once per process)."""
    global _COMPILED, _TRIED
    if not _TRIED:
        _TRIED = True
        _COMPILED = compile_kernels({"solve_3x4": solve_3x4}, warm_up=_warm_up,
                                    what="tension kernel")
    return _COMPILED


def _warm_up(k: dict[str, Any]) -> None:
    W = np.array([[1.0, -1.0, 0.5, 0.0], [0.0, 1.0, -1.0, 0.5], [0.5, 0.0, 1.0, -1.0]])
    out = np.zeros(4)
    k["solve_3x4"](W, np.zeros(3), constants(np.full(4, 10.0), np.full(4, 300.0),
                                             np.full(4, 155.0), 1e-6), out)
