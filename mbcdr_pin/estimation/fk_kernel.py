r"""The forward-kinematics estimator's quasi-Newton tick as a compiled kernel (Numba).

:func:`quasi_newton` is the fast path of :class:`~mbcdr_pin.estimation.
forward_kinematics.ForwardKinematicsEstimator`'s update, every cable taut and a
pseudo-inverse given: the stretch filter and :math:`\rho^\star` (one matrix H), the
prediction :math:`w = F x`, the lengths :math:`\rho(\hat\theta^-)` (eq. 2) from the chain's
kinematics (:func:`~mbcdr_pin.model.chain_kernel.chain_fk`, the attachment points
:math:`B_j = R_i p_j + t_i`), the step :math:`J_c^{+}(\rho - \rho^\star)` and, when it is
short, :math:`x = w + G\,\Delta`; the same operations as the numpy form, in one call. A
long step, or a slack cable, returns a code with the buffers as the numpy form leaves
them at that point, and the numpy form goes on from there.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..model import chain_kernel
from ..model.jit import compile_kernels

__all__ = ["DONE", "LONG_STEP", "PARTS", "SLACK", "compiled", "pack", "quasi_newton",
           "quasi_newton_packed"]

#: Codes of :func:`quasi_newton`: the estimate is written; the step is long (``th`` holds
#: the prediction plus the step); a cable reads less than the taut tension.
DONE, LONG_STEP, SLACK = 0, 1, 2


def quasi_newton(T_meas, q_meas, H, z, out, T_prev, F, x, w, pinv, jf, ji, wk, X, J, cab,
                 rho, f, step, G, th, limits):
    """One tick (module docs). ``out = [delta, rho*]``; ``cab`` (m, 7): each cable's
    joint, its attachment point in that joint's frame and its anchor; ``limits =
    [EXACT_STEP^2, TAUT_TENSION]``."""
    m = T_meas.shape[0]
    n2 = x.shape[0]
    n = n2 // 2
    nz = z.shape[0]
    # z = [delta_{k-1}, T_k, T_{k-1}, q_k, 1]; [delta_k; rho*_k] = H z
    for i in range(m):
        z[i] = out[i]
        z[m + i] = T_meas[i]
        z[2 * m + i] = T_prev[i]
        z[3 * m + i] = q_meas[i]
    z[nz - 1] = 1.0
    for r in range(out.shape[0]):
        s = 0.0
        for c in range(nz):
            s += H[r, c] * z[c]
        out[r] = s
    taut = True
    for i in range(m):
        T_prev[i] = T_meas[i]
        if T_meas[i] < limits[1]:
            taut = False
    for r in range(n2):
        s = 0.0
        for c in range(n2):
            s += F[r, c] * x[c]
        w[r] = s                                    # the prediction
    if not taut:
        return SLACK
    chain_fk(w, jf, ji, wk, X, J)                   # the placements at the prediction
    for j in range(m):
        jid = int(cab[j, 0])
        px = cab[j, 1]
        py = cab[j, 2]
        pz = cab[j, 3]
        dx = cab[j, 4] - (X[jid, 0] * px + X[jid, 3] * py + X[jid, 6] * pz + X[jid, 9])
        dy = cab[j, 5] - (X[jid, 1] * px + X[jid, 4] * py + X[jid, 7] * pz + X[jid, 10])
        dz = cab[j, 6] - (X[jid, 2] * px + X[jid, 5] * py + X[jid, 8] * pz + X[jid, 11])
        rho[j] = math.sqrt(dx * dx + dy * dy + dz * dz)    # eq. (2)
        f[j] = rho[j] - out[m + j]
    ss = 0.0
    for r in range(n):
        s = 0.0
        for c in range(m):
            s += pinv[r, c] * f[c]
        step[r] = s                                 # J_c step = rho - rho*
        ss += s * s
    if ss > limits[0]:
        for r in range(n):
            th[r] = w[r] + step[r]
        return LONG_STEP
    for r in range(n2):
        s = 0.0
        for c in range(n):
            s += G[r, c] * step[c]
        x[r] = s + w[r]                             # x = F x + G step
    return DONE


#: The parts of the estimator's one float buffer, in order (:func:`pack`).
PARTS = ("H", "z", "out", "T_prev", "F", "x", "w", "jf", "wk", "X", "J", "cab", "rho", "f",
         "step", "G", "th", "limits")


def pack(parts: dict[str, np.ndarray], ji: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                  dict[str, np.ndarray]]:
    """One float buffer E holding ``parts`` (each copied in), the integers EI that locate
    them (``[n, m, rows of H, columns of H, offsets, ji]``), and a view of E per part:
    Numba's dispatcher pays for every array argument, so the tick passes five."""
    sizes = {k: int(np.asarray(parts[k]).size) for k in PARTS}
    offsets = np.cumsum([0] + [sizes[k] for k in PARTS])
    E = np.zeros(int(offsets[-1]))
    views = {}
    for k, o in zip(PARTS, offsets[:-1], strict=True):
        a = np.asarray(parts[k], dtype=float)
        v = E[int(o):int(o) + a.size].reshape(a.shape)
        v[...] = a
        views[k] = v
    n, m = parts["x"].shape[0] // 2, parts["T_prev"].shape[0]
    EI = np.concatenate([[n, m, *parts["H"].shape], offsets[:-1], ji.reshape(-1)]
                        ).astype(np.int64)
    return E, EI, views


def quasi_newton_packed(T_meas, q_meas, pinv, E, EI):
    """:func:`quasi_newton` on the parts of E that EI locates (:func:`pack`)."""
    n = EI[0]
    m = EI[1]
    hr = EI[2]
    hc = EI[3]
    o = EI[4:4 + 18]
    H = E[o[0]:o[0] + hr * hc].reshape((hr, hc))
    z = E[o[1]:o[1] + hc]
    out = E[o[2]:o[2] + 2 * m]
    T_prev = E[o[3]:o[3] + m]
    F = E[o[4]:o[4] + 4 * n * n].reshape((2 * n, 2 * n))
    x = E[o[5]:o[5] + 2 * n]
    w = E[o[6]:o[6] + 2 * n]
    jf = E[o[7]:o[7] + n * chain_kernel.JF_COLUMNS].reshape((n, chain_kernel.JF_COLUMNS))
    wk = E[o[8]:o[8] + n * chain_kernel.WK_COLUMNS].reshape((n, chain_kernel.WK_COLUMNS))
    X = E[o[9]:o[10]].reshape((-1, 12))
    J = E[o[10]:o[10] + 6 * n].reshape((6, n))
    cab = E[o[11]:o[11] + 7 * m].reshape((m, 7))
    rho = E[o[12]:o[12] + m]
    f = E[o[13]:o[13] + m]
    step = E[o[14]:o[14] + n]
    G = E[o[15]:o[15] + 2 * n * n].reshape((2 * n, n))
    th = E[o[16]:o[16] + n]
    limits = E[o[17]:o[17] + 2]
    ji = EI[4 + 18:4 + 18 + 2 * n].reshape((n, 2))
    return quasi_newton(T_meas, q_meas, H, z, out, T_prev, F, x, w, pinv, jf, ji, wk, X, J,
                        cab, rho, f, step, G, th, limits)


def cable_table(robot: Any) -> np.ndarray:
    """``cab`` of :func:`quasi_newton` for a robot: (m, 7) [joint, p_j (3), A_j (3)]."""
    model = robot.model
    m = robot.n_cables
    cab = np.zeros((m, 7))
    for j, fid in enumerate(robot.cable_frames):
        fr = model.frames[fid]
        cab[j, 0] = fr.parentJoint
        cab[j, 1:4] = fr.placement.translation
        cab[j, 4:7] = np.asarray(robot.anchors[j], float)
    return cab


_COMPILED: dict[str, Any] | None = None
_TRIED = False


def compiled() -> dict[str, Any] | None:
    """The kernel compiled by Numba, or None without it (once per process)."""
    global _COMPILED, _TRIED
    if not _TRIED:
        _TRIED = True
        _COMPILED = compile_kernels(
            {"chain_fk": chain_kernel.chain_fk, "quasi_newton": quasi_newton,
             "quasi_newton_packed": quasi_newton_packed},
            warm_up=_warm_up, what="estimator kernel")
    return _COMPILED


def chain_fk(Q, jf, ji, wk, X, J):  # pragma: no cover - replaced by the compiled kernel
    chain_kernel.chain_fk(Q, jf, ji, wk, X, J)


def _warm_up(k: dict[str, Any]) -> None:
    n, m = 1, 2
    jf = np.zeros((n, chain_kernel.JF_COLUMNS))
    jf[0, 2] = 1.0
    jf[0, 3:12] = np.eye(3).reshape(9)
    ji = np.zeros((n, 2), dtype=np.int64)
    ji[0, 0] = -1
    cab = np.zeros((m, 7))
    cab[:, 0] = 1.0
    cab[:, 4] = 1.0
    k["quasi_newton"](np.ones(m) * 50.0, np.zeros(m), np.zeros((2 * m, 4 * m + 1)),
                      np.zeros(4 * m + 1), np.zeros(2 * m), np.zeros(m), np.eye(2 * n),
                      np.zeros(2 * n), np.zeros(2 * n), np.zeros((n, m)), jf, ji,
                      np.zeros((n, chain_kernel.WK_COLUMNS)), np.zeros((n + 1, 12)),
                      np.zeros((6, n)), cab, np.zeros(m), np.zeros(m), np.zeros(n),
                      np.zeros((2 * n, n)), np.zeros(n), np.array([1e-6, 2.0]))
    parts = {"H": np.zeros((2 * m, 4 * m + 1)), "z": np.zeros(4 * m + 1),
             "out": np.zeros(2 * m), "T_prev": np.zeros(m), "F": np.eye(2 * n),
             "x": np.zeros(2 * n), "w": np.zeros(2 * n), "jf": jf,
             "wk": np.zeros((n, chain_kernel.WK_COLUMNS)), "X": np.zeros((n + 1, 12)),
             "J": np.zeros((6, n)), "cab": cab, "rho": np.zeros(m), "f": np.zeros(m),
             "step": np.zeros(n), "G": np.zeros((2 * n, n)), "th": np.zeros(n),
             "limits": np.array([1e-6, 2.0])}
    E, EI, _ = pack(parts, ji)
    k["quasi_newton_packed"](np.ones(m) * 50.0, np.zeros(m), np.zeros((n, m)), E, EI)
