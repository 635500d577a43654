r"""The controllers' ticks after the estimate, as compiled kernels (Numba).

:func:`reentry_finish` is the part of :class:`~mbcdr_pin.control.smc_reentry.ReentrySMC`'s
tick after the estimate (its ``finish``): the joint feedback
:math:`U = U_r + K_\theta e_\theta + D_\theta \dot e_\theta`, the tension solve of eq.
(20) (the closed form of :mod:`mbcdr_pin.tension.kernels`), the one linear map L of every
term of the law, the switching and friction functions and the torque :math:`A B`, with
the same operations as the numpy form, in one call instead of a dozen. When the solve is
not the closed form's (infeasible, rank deficient) it returns the code and leaves the
torque alone: the numpy form then runs the tick.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..model.jit import compile_kernels
from ..tension import kernels as tension_kernels

__all__ = ["PARTS", "compiled", "pack", "reentry_finish", "reentry_finish_packed"]


def reentry_finish(j, q, dq, Tm, x, X_r, G, U_r, W_r, C, L, A, cst, ex, dU, T_d, z, B, tau,
                   sat):
    """The tick at table row j from the readings q, dq, Tm and the estimate x (the
    buffers of :meth:`~mbcdr_pin.control.smc_reentry.ReentrySMC._build_fused`); 0 when
    it wrote ``tau``, else the tension kernel's code."""
    n = G.shape[0]
    m = q.shape[0]
    for i in range(2 * n):
        ex[i] = X_r[j, i] - x[i]
    for r in range(n):
        s = 0.0
        for c in range(2 * n):
            s += G[r, c] * ex[c]
        dU[r] = s + U_r[j, r]                       # U_r + K e + D de
    code = solve_3x4(W_r[j], dU, cst, T_d)          # eq. (20), corrected
    if code != 0:
        return code
    # z = [q, dq, T_meas, T_d, C_j (5m), B's last 2m (the previous delta, v)]
    for i in range(m):
        z[i] = q[i]
        z[m + i] = dq[i]
        z[2 * m + i] = Tm[i]
        z[3 * m + i] = T_d[i]
    for i in range(5 * m):
        z[4 * m + i] = C[j, i]
    for i in range(2 * m):
        z[9 * m + i] = B[11 * m + i]
    for r in range(L.shape[0]):
        s = 0.0
        for c in range(L.shape[1]):
            s += L[r, c] * z[c]
        B[r] = s
    for i in range(m):
        if sat:                                     # sat(s / phi)
            v = B[2 * m + i]
            if v > 1.0:
                v = 1.0
            if v < -1.0:
                v = -1.0
            B[2 * m + i] = v
        else:                                       # eq. (27), sign(0) = 0
            v = B[3 * m + i]
            B[2 * m + i] = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else v)
        B[4 * m + i] = math.tanh(B[4 * m + i])      # eq. (11), smoothed sign
    for r in range(m):
        s = 0.0
        for c in range(A.shape[1]):
            s += A[r, c] * B[c]
        tau[r] = s                                  # eqs. (25), (28), -R T_meas
    return 0


#: The parts of the controller's one float buffer, in order (:func:`pack`).
PARTS = ("G", "L", "A", "cst", "ex", "dU", "T_d", "z", "B", "tau")


def pack(parts: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray,
                                                dict[str, np.ndarray]]:
    """One float buffer holding ``parts`` (copied in), the integers that locate them
    (``[n, m, rows of L, columns of L, offsets]``) and a view per part: Numba's
    dispatcher pays for every array argument, so the tick passes eleven, not twenty."""
    sizes = [int(np.asarray(parts[k]).size) for k in PARTS]
    offsets = np.cumsum([0, *sizes])
    K = np.zeros(int(offsets[-1]))
    views = {}
    for k, o in zip(PARTS, offsets[:-1], strict=True):
        a = np.asarray(parts[k], dtype=float)
        v = K[int(o):int(o) + a.size].reshape(a.shape)
        v[...] = a
        views[k] = v
    n, m = parts["G"].shape[0], parts["tau"].shape[0]
    KI = np.concatenate([[n, m, *parts["L"].shape], offsets[:-1]]).astype(np.int64)
    return K, KI, views


def reentry_finish_packed(j, q, dq, Tm, x, X_r, U_r, W_r, C, K, KI, sat):
    """:func:`reentry_finish` on the parts of K that KI locates (:func:`pack`)."""
    n = KI[0]
    m = KI[1]
    lr = KI[2]
    lc = KI[3]
    o = KI[4:4 + 10]
    G = K[o[0]:o[0] + 2 * n * n].reshape((n, 2 * n))
    L = K[o[1]:o[1] + lr * lc].reshape((lr, lc))
    A = K[o[2]:o[2] + 7 * m * m].reshape((m, 7 * m))
    cst = K[o[3]:o[4]]
    ex = K[o[4]:o[4] + 2 * n]
    dU = K[o[5]:o[5] + n]
    T_d = K[o[6]:o[6] + m]
    z = K[o[7]:o[7] + lc]
    B = K[o[8]:o[8] + lr]
    tau = K[o[9]:o[9] + m]
    return reentry_finish(j, q, dq, Tm, x, X_r, G, U_r, W_r, C, L, A, cst, ex, dU, T_d, z,
                          B, tau, sat)


_COMPILED: dict[str, Any] | None = None
_TRIED = False


def compiled() -> dict[str, Any] | None:
    """The kernels compiled by Numba, or None without it (once per process)."""
    global _COMPILED, _TRIED
    if not _TRIED:
        _TRIED = True
        tk = tension_kernels.compiled()
        if tk is not None:
            _COMPILED = compile_kernels({"reentry_finish": reentry_finish,
                                         "reentry_finish_packed": reentry_finish_packed},
                                        calls=tk, warm_up=_warm_up,
                                        what="controller kernels")
    return _COMPILED


def solve_3x4(W, U, cst, out):  # pragma: no cover - replaced by the compiled kernel
    return tension_kernels.solve_3x4(W, U, cst, out)


def _warm_up(k: dict[str, Any]) -> None:
    n, m = 3, 4
    W = np.zeros((2, n, m))
    W[:, 0, 0] = W[:, 1, 1] = W[:, 2, 2] = 1.0
    W[:, :, 3] = -1.0
    cst = tension_kernels.constants(np.full(m, 10.0), np.full(m, 300.0), np.full(m, 155.0),
                                    1e-6)
    v = np.zeros(m)
    k["reentry_finish"](1, v, v.copy(), v.copy(), np.zeros(2 * n), np.zeros((2, 2 * n)),
                        np.zeros((n, 2 * n)), np.zeros((2, n)), W, np.zeros((2, 5 * m)),
                        np.zeros((13 * m, 11 * m)), np.zeros((m, 7 * m)), cst,
                        np.zeros(2 * n), np.zeros(n), np.zeros(m), np.zeros(11 * m),
                        np.zeros(13 * m), np.zeros(m), True)
    K, KI, _ = pack({"G": np.zeros((n, 2 * n)), "L": np.zeros((13 * m, 11 * m)),
                     "A": np.zeros((m, 7 * m)), "cst": cst, "ex": np.zeros(2 * n),
                     "dU": np.zeros(n), "T_d": v.copy(), "z": np.zeros(11 * m),
                     "B": np.zeros(13 * m), "tau": v.copy()})
    k["reentry_finish_packed"](1, v, v.copy(), v.copy(), np.zeros(2 * n),
                               np.zeros((2, 2 * n)), np.zeros((2, n)), W,
                               np.zeros((2, 5 * m)), K, KI, True)
