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

__all__ = ["DONE", "LONG_STEP", "SLACK", "compiled", "quasi_newton"]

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
            {"chain_fk": chain_kernel.chain_fk, "quasi_newton": quasi_newton},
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
