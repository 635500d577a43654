r"""Properties of a layout along a motion: force closure and the exact tension margin.

The **tension margin** of a sample is the largest :math:`\delta` such that some tensions
with :math:`t_{\min} + \delta \le T \le t_{\max} - \delta` produce the sample's joint
torques, :math:`W T = U` (eqs. 16, 19, 20). It does not depend on the QP's objective, and
it is negative when the sample is infeasible. Feasibility is decided here, never from a
QP status.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog

from .closed_form import RANK_TOL, line_svd

__all__ = ["force_closure", "tension_margin_lp", "tension_margins"]


def force_closure(W, tol: float = 1e-9) -> tuple[bool, np.ndarray]:
    r"""Whether the null space of W holds a strictly positive tension vector.

    Force closure (tensionability, section 3.1 of the paper): internal tensions
    :math:`W \nu = 0` with :math:`\nu > 0` exist, so every cable can be kept taut
    whatever U. For m − n = 1 and W of full rank this is: the single null vector has all
    entries of one sign, none zero. Otherwise an LP decides:

    .. math::

        \max_{\nu, s} s \quad \text{s.t.} \quad W \nu = 0,\; \textstyle\sum_j \nu_j = m,
        \; \nu_j \ge s.

    Args:
        W: (n, m) structure matrix, m ≥ n [m].
        tol: smallest entry of the unit null vector that counts as strictly positive.

    Returns:
        ``(ok, nu)``: nu is a unit null vector, with positive entries when ``ok``. When
        the null space is trivial, nu is all zeros.
    """
    W = np.asarray(W, dtype=float)
    n, m = W.shape
    if m == n + 1:
        line = line_svd(W, np.zeros(n))
        if line is not None:
            nu = line[1]                      # unit, entries sum to >= 0
            return bool(np.all(nu > tol)), nu
    # General case (or rank-deficient W): the LP above, variables (nu, s).
    c = np.zeros(m + 1)
    c[-1] = -1.0
    a_eq = np.zeros((n + 1, m + 1))
    a_eq[:n, :m] = W
    a_eq[n, :m] = 1.0
    b_eq = np.zeros(n + 1)
    b_eq[n] = m
    a_ub = np.hstack([-np.eye(m), np.ones((m, 1))])       # s - nu_j <= 0
    res = linprog(c, A_ub=a_ub, b_ub=np.zeros(m), A_eq=a_eq, b_eq=b_eq,
                  bounds=[(None, None)] * m + [(None, 1.0)], method="highs")
    if res.status == 0:
        nu = res.x[:m]
        nu = nu / np.linalg.norm(nu)
        if float(nu.min()) > tol:
            return True, nu
        return False, nu
    # No null vector with entries summing to m: report some null vector, or zeros.
    _, s, vt = np.linalg.svd(W)
    rank = int(np.sum(s > RANK_TOL * s[0])) if s.size and s[0] > 0 else 0
    if rank < m:
        nu = vt[-1].copy()
        return False, (-nu if nu.sum() < 0 else nu)
    return False, np.zeros(m)


def tension_margins(W: np.ndarray, U: np.ndarray, t_min: np.ndarray,
                    t_max: np.ndarray) -> np.ndarray:
    r"""The tension margin of each sample (K,) [N], exactly; negative if infeasible.

    Args:
        W: structure matrices (K, n, m), m − n = 1 for the closed form (else an LP per
            sample, :func:`tension_margin_lp`).
        U: joint torques (K, n) [N m].
        t_min, t_max: bounds (m,) [N].
    """
    W = np.asarray(W, float)
    U = np.asarray(U, float)
    K, n, m = W.shape
    if m - n != 1:
        return np.array([tension_margin_lp(W[k], U[k], t_min, t_max) for k in range(K)])
    # Null vector by cofactors: nu_j = (-1)^j det(W without column j).
    cols = [np.delete(np.arange(m), j) for j in range(m)]
    nu = np.stack([(-1) ** j * np.linalg.det(W[:, :, c]) for j, c in enumerate(cols)], axis=1)
    scale = np.linalg.norm(nu, axis=1)
    ok = scale > 1e-12 * np.maximum(1.0, np.abs(W).max(axis=(1, 2)) ** n)
    nu = nu / np.where(ok, scale, 1.0)[:, None]
    # Minimum-norm particular solution T_p = W^T (W W^T)^-1 U.
    WWt = W @ W.transpose(0, 2, 1) + (~ok)[:, None, None] * np.eye(n)
    Tp = np.einsum("knm,kn->km", W, np.linalg.solve(WWt, U[..., None])[..., 0])
    # Lines delta <= a + b lambda: (T_p + lam nu - t_min) and (t_max - T_p - lam nu).
    a = np.concatenate([Tp - t_min, t_max - Tp], axis=1)  # (K, 2m)
    b = np.concatenate([nu, -nu], axis=1)
    bi, bl = b[:, :, None], b[:, None, :]
    den = bi - bl
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = np.where(np.abs(den) > 1e-15, (a[:, None, :] - a[:, :, None]) / den, 0.0)
    lam = lam.reshape(K, -1)  # candidate maximisers: crossings of two lines
    vals = np.min(a[:, None, :] + b[:, None, :] * lam[:, :, None], axis=2)
    margin = np.max(vals, axis=1)
    if not np.all(ok):  # rank-deficient W: at most one solution, T_p, if consistent
        resid = np.linalg.norm(np.einsum("knm,km->kn", W, Tp) - U, axis=1)
        single = np.min(np.concatenate([Tp - t_min, t_max - Tp], axis=1), axis=1)
        margin = np.where(ok, margin, np.where(resid < 1e-9 * (1 + np.linalg.norm(U, axis=1)),
                                               single, -np.inf))
    return margin


def tension_margin_lp(W: np.ndarray, U: np.ndarray, t_min: np.ndarray,
                      t_max: np.ndarray) -> float:
    """The tension margin of one sample by a linear program (any m >= n) [N]."""
    n, m = W.shape
    # variables (T, delta): maximise delta s.t. W T = U, t_min + delta <= T <= t_max - delta
    c = np.zeros(m + 1)
    c[-1] = -1.0
    A_ub = np.block([[-np.eye(m), np.ones((m, 1))], [np.eye(m), np.ones((m, 1))]])
    b_ub = np.concatenate([-np.asarray(t_min, float), np.asarray(t_max, float)])
    A_eq = np.hstack([W, np.zeros((n, 1))])
    res = linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=U,
                  bounds=[(None, None)] * (m + 1), method="highs",
                  options={"time_limit": 1.0})
    if res.status == 0:
        return float(res.x[-1])
    return -np.inf
