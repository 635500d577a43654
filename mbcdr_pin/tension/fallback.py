r"""Exact fallbacks of the tension distribution, for when the QP's answer fails its check.

* :func:`closest_admissible`: the admissible tensions of least violation of eq. (20),
  by bounded-variable least squares; it decides feasibility.
* :func:`active_set_qp`: an exact primal active-set method from an admissible start, for
  m − n > 1 where m is small.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import lsq_linear

__all__ = ["active_set_qp", "closest_admissible"]


def closest_admissible(W, U, t_min, t_max) -> np.ndarray:
    r"""Admissible tensions of least violation of eq. (20).

    .. math::

        T^\star = \arg\min_{t_{\min} \le T \le t_{\max}} \|W T - U\|

    Bounded-variable least squares (Stark and Parker's BVLS, ``scipy.optimize.lsq_linear``)
    with a capped number of iterations. When :math:`W T = U` has admissible solutions this
    returns one of them (not necessarily the optimal one for the QP objective).

    Args:
        W: (n, m) structure matrix [m].
        U: (n,) generalized forces [N·m].
        t_min: (m,) or scalar lower bounds [N].
        t_max: (m,) or scalar upper bounds [N], above t_min.

    Returns:
        (m,) tensions [N], inside the box.
    """
    W = np.asarray(W, dtype=float)
    m = W.shape[1]
    lo = np.broadcast_to(np.asarray(t_min, dtype=float), (m,))
    hi = np.broadcast_to(np.asarray(t_max, dtype=float), (m,))
    res = lsq_linear(W, np.asarray(U, dtype=float), bounds=(lo, hi), method="bvls",
                     max_iter=10 * m + 10)
    return np.clip(res.x, lo, hi)


def active_set_qp(W: np.ndarray, c: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                   T: np.ndarray, max_iter: int) -> tuple[np.ndarray, bool]:
    r"""Exact primal active-set method, from an admissible start.

    .. math::

        \min_T \tfrac12 \|T - c\|^2 \quad \text{s.t.} \quad
        W T = W T_{start}, \; lo \le T \le hi

    Steps stay in the null space of the free columns of W, so the residual of eq. (20)
    never changes; each iteration adds a blocking bound or drops the bound whose
    multiplier has the wrong sign (sign convention of :class:`TensionSolver`). Used as the
    exact fallback when m − n > 1, where m is small.

    Returns:
        ``(T, converged)``.
    """
    T = np.clip(T, lo, hi)
    m = T.size
    at_lo = np.zeros(m, dtype=bool)
    at_hi = np.zeros(m, dtype=bool)
    scale = 1.0 + float(np.abs(c).max()) + float(np.abs(T).max())
    for _ in range(max_iter):
        free = ~(at_lo | at_hi)
        F = np.flatnonzero(free)
        d = c[F] - T[F]
        if F.size:
            wf = W[:, F]
            p = d - np.linalg.pinv(wf, rcond=1e-12) @ (wf @ d)
        else:
            p = d[:0]
        if float(np.abs(p).max(initial=0.0)) <= 1e-12 * scale:
            # Optimum on the working set: multipliers of T - c + W^T y + z = 0, z_F = 0.
            if F.size:
                y = np.linalg.lstsq(W[:, F].T, d, rcond=None)[0]
            else:
                y = np.zeros(W.shape[0])
            z = c - T - W.T @ y
            wrong = np.where(at_lo, z, 0.0) - np.where(at_hi, z, 0.0)    # > 0 is wrong
            j = int(np.argmax(wrong))
            if wrong[j] <= 1e-10 * scale:
                return T, True
            at_lo[j] = at_hi[j] = False
            continue
        # Longest step along p that keeps the free tensions in their box.
        alpha = 1.0
        block = -1
        upper = False
        for i, (k, pk) in enumerate(zip(F, p, strict=True)):
            if pk < 0.0:
                a = (lo[k] - T[k]) / pk
                if a < alpha:
                    alpha, block, upper = a, i, False
            elif pk > 0.0:
                a = (hi[k] - T[k]) / pk
                if a < alpha:
                    alpha, block, upper = a, i, True
        T[F] += max(alpha, 0.0) * p
        if block >= 0:
            k = F[block]
            if upper:
                T[k] = hi[k]
                at_hi[k] = True
            else:
                T[k] = lo[k]
                at_lo[k] = True
        np.clip(T, lo, hi, out=T)
    return T, False
