r"""Properties of a layout along a motion: force closure and the exact tension margin.

The **tension margin** of a sample is the largest :math:`\delta` such that some tensions
with :math:`t_{\min} + \delta \le T \le t_{\max} - \delta` produce the sample's joint
torques, :math:`W T = U` (eqs. 16, 19, 20). It does not depend on the QP's objective, and
it is negative when the sample is infeasible. Feasibility is decided here, never from a
QP status.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy.optimize import linprog

from .closed_form import RANK_TOL, line_svd

#: The tension margin [N] with which the cables still usable after a fault must hold the
#: limb at rest for the supervisor to stop and hold rather than descend
#: (:meth:`~mbcdr_pin.safety.reactions.StopController.can_hold`); a fault-tolerant design
#: asks it of every single fault (:mod:`~mbcdr_pin.analysis.design`).
HOLD_MARGIN = 1.0

__all__ = ["HOLD_MARGIN", "MAX_VERTEX_SETS", "force_closure", "margin_tensions",
           "tension_margin_lp", "tension_margins", "vertex_margins"]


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

    Every solution of :math:`W T = U` is :math:`T = T_p + N\lambda` (N a basis of the
    null space, r = m − n columns), and the margin is the largest
    :math:`\delta` with :math:`\delta \le a_i + b_i\cdot\lambda` for the 2m lines
    :math:`a = (T_p - t_{\min},\ t_{\max} - T_p)`, :math:`b = (N, -N)`:

    * r = 1 (:func:`_pair_margins`): by LP duality the maximum of a concave
      piecewise-linear function of one variable is the smallest crossing of a rising and
      a falling line, an m × m minimum;
    * r ≥ 2 with at most :data:`MAX_VERTEX_SETS` sets of r + 1 lines
      (:func:`vertex_margins`): the maximum is at a vertex where r + 1 lines meet, and
      every candidate vertex's λ gives a lower bound, so the largest is exact;
    * otherwise (and for a rank-deficient W): one LP per sample (:func:`tension_margin_lp`).

    Args:
        W: structure matrices (K, n, m).
        U: joint torques (K, n) [N m].
        t_min, t_max: bounds (m,) [N].
    """
    W = np.asarray(W, float)
    U = np.asarray(U, float)
    K, n, m = W.shape
    t_min = np.broadcast_to(np.asarray(t_min, float), (m,))
    t_max = np.broadcast_to(np.asarray(t_max, float), (m,))
    if m - n != 1:
        if m > n and math.comb(2 * m, m - n + 1) <= MAX_VERTEX_SETS:
            return vertex_margins(W, U, t_min, t_max)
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
    margin = _pair_margins(Tp, nu, t_min, t_max)
    if not np.all(ok):  # rank-deficient W: at most one solution, T_p, if consistent
        resid = np.linalg.norm(np.einsum("knm,km->kn", W, Tp) - U, axis=1)
        single = np.min(np.concatenate([Tp - t_min, t_max - Tp], axis=1), axis=1)
        margin = np.where(ok, margin, np.where(resid < 1e-9 * (1 + np.linalg.norm(U, axis=1)),
                                               single, -np.inf))
    return margin


#: The vertex enumeration of :func:`vertex_margins` is used up to this many sets of
#: r + 1 of the 2m lines (C(2m, r + 1)); beyond, one LP per sample.
MAX_VERTEX_SETS = 1000


def _pair_margins(Tp: np.ndarray, nu: np.ndarray, t_min: np.ndarray,
                  t_max: np.ndarray) -> np.ndarray:
    r"""The margin for one degree of redundancy, from T_p (..., m) and the unit null
    vector nu (..., m) [N].

    Each cable j gives one rising line :math:`\alpha_j + s_j\lambda` and one falling line
    :math:`\beta_j - s_j\lambda` (:math:`s_j = |\nu_j|`; which of its two bounds rises
    depends on the sign of :math:`\nu_j`). By LP duality,
    :math:`\max_\lambda \min_i(\cdot)` is the smallest zero-slope convex combination of
    a rising and a falling line, which is their crossing value
    :math:`(\alpha_j s_l + \beta_l s_j)/(s_j + s_l)`.
    """
    lo, hi = Tp - t_min, t_max - Tp
    pos = nu >= 0.0
    alpha = np.where(pos, lo, hi)  # the rising line's value at lambda = 0
    beta = np.where(pos, hi, lo)   # the falling line's
    s = np.abs(nu)
    sj, sl = s[..., :, None], s[..., None, :]
    den = sj + sl
    with np.errstate(divide="ignore", invalid="ignore"):
        cross = (alpha[..., :, None] * sl + beta[..., None, :] * sj) / den
    # two lines of zero slope: no crossing, each line bounds the margin by its own value
    flat = np.minimum(alpha[..., :, None], beta[..., None, :])
    cross = np.where(den > 1e-300, cross, flat)
    return cross.reshape(*cross.shape[:-2], -1).min(axis=-1)


def vertex_margins(W: np.ndarray, U: np.ndarray, t_min: np.ndarray,
                   t_max: np.ndarray, chunk_floats: int = 4_000_000) -> np.ndarray:
    r"""The tension margin of each sample (K,) [N] for any redundancy r = m − n ≥ 1, by
    enumerating the vertices of the LP of :func:`tension_margin_lp` in (λ, δ).

    For every set S of r + 1 of the 2m lines, the point where they meet,
    :math:`a_i + b_i\cdot\lambda = \delta` (i ∈ S), gives
    :math:`g(\lambda_S) = \min_i (a_i + b_i\cdot\lambda_S) \le` margin; the optimum is one
    of these vertices (the lines' slopes ±N have rank r, so the region has vertices),
    hence the margin is the largest :math:`g(\lambda_S)`. Rank-deficient samples are
    solved by the LP. Work is split into chunks of about ``chunk_floats`` numbers.
    """
    W = np.asarray(W, float)
    U = np.asarray(U, float)
    K, n, m = W.shape
    r = m - n
    u_, s, vt = np.linalg.svd(W, full_matrices=True)
    full = s[:, -1] > RANK_TOL * np.maximum(s[:, 0], 1e-300)
    s_safe = np.where(full[:, None], s, 1.0)
    # T_p = V_n S^-1 U_^T U (minimum norm), N = the last r rows of V^T
    coef = np.einsum("kni,kn->ki", u_, U) / s_safe
    Tp = np.einsum("kin,ki->kn", vt[:, :n, :], coef)
    N = vt[:, n:, :].transpose(0, 2, 1)  # (K, m, r)
    a = np.concatenate([Tp - t_min, t_max - Tp], axis=1)  # (K, 2m)
    b = np.concatenate([N, -N], axis=1)  # (K, 2m, r)
    sets = np.array(list(itertools.combinations(range(2 * m), r + 1)))  # (C, r+1)
    C = sets.shape[0]
    out = np.empty(K)
    step = max(1, chunk_floats // (C * (2 * m + (r + 1) ** 2)))
    for k0 in range(0, K, step):
        sl = slice(k0, min(K, k0 + step))
        a_c, b_c = a[sl], b[sl]
        # a_i + b_i . lambda = delta for i in S: less the first line of S, the r x r
        # system (b_i - b_0) . lambda = a_0 - a_i (whose determinant is, up to its sign,
        # that of the (r + 1) x (r + 1) system in (lambda, delta))
        bs, as_ = b_c[:, sets, :], a_c[:, sets]
        D = bs[:, :, 1:, :] - bs[:, :, :1, :]  # (k, C, r, r)
        rhs = as_[:, :, :1] - as_[:, :, 1:]  # (k, C, r)
        lam, good = _solve_small(D, rhs)
        val = np.broadcast_to(a_c[:, None, :], (a_c.shape[0], C, 2 * m)).copy()
        for i in range(r):  # a_i + b_i . lambda, one axis of lambda at a time
            val += lam[:, :, i, None] * b_c[:, None, :, i]
        g = val.min(axis=2)
        out[sl] = np.max(np.where(good, g, -np.inf), axis=1)
    for k in np.flatnonzero(~full):
        out[k] = tension_margin_lp(W[k], U[k], t_min, t_max)
    return out


def _solve_small(D: np.ndarray, rhs: np.ndarray, tol: float = 1e-12
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Solve the batched r x r systems D x = rhs (..., r, r), (..., r): by Cramer's rule
    for r <= 3 (elementwise, no LAPACK call per system), else by LU. Returns x and
    whether |det D| > tol (x is 0 where not)."""
    r = D.shape[-1]
    if r == 1:
        det = D[..., 0, 0]
        good = np.abs(det) > tol
        x = rhs / np.where(good, det, 1.0)[..., None]
    elif r == 2:
        a, b, c, d = D[..., 0, 0], D[..., 0, 1], D[..., 1, 0], D[..., 1, 1]
        det = a * d - b * c
        good = np.abs(det) > tol
        inv = 1.0 / np.where(good, det, 1.0)
        x = np.stack([(d * rhs[..., 0] - b * rhs[..., 1]) * inv,
                      (a * rhs[..., 1] - c * rhs[..., 0]) * inv], axis=-1)
    elif r == 3:
        c0, c1, c2 = D[..., :, 0], D[..., :, 1], D[..., :, 2]
        x12 = np.cross(c1, c2)
        det = np.sum(c0 * x12, axis=-1)
        good = np.abs(det) > tol
        inv = 1.0 / np.where(good, det, 1.0)
        x = np.stack([np.sum(rhs * x12, axis=-1), np.sum(c0 * np.cross(rhs, c2), axis=-1),
                      np.sum(c0 * np.cross(c1, rhs), axis=-1)], axis=-1) * inv[..., None]
    else:
        det = np.linalg.det(D)
        good = np.abs(det) > tol
        x = np.linalg.solve(np.where(good[..., None, None], D, np.eye(r)),
                            rhs[..., None])[..., 0]
    return np.where(good[..., None], x, 0.0), good


def margin_tensions(W: np.ndarray, U: np.ndarray, t_min: np.ndarray,
                    t_max: np.ndarray) -> tuple[np.ndarray, float]:
    r"""The tensions that give one sample its tension margin, and that margin [N].

    The maximiser :math:`T^\star` of :math:`\min_j \min(T_j - t_{\min,j},
    t_{\max,j} - T_j)` over :math:`W T = U`: the tensions of which
    :func:`tension_margins` gives the margin (a QP's tensions, for another objective, in
    general do not have it). For m − n = 1 and W of full rank, the closed form of
    :func:`_pair_margins`: :math:`T^\star = T_p + \lambda^\star\nu` at the crossing
    :math:`\lambda^\star = (\beta_l - \alpha_j)/(s_j + s_l)` of the binding rising
    and falling lines; otherwise the linear program of :func:`tension_margin_lp`. When
    several tensions give the margin (a binding pair of zero slope), one of them.

    Args:
        W: (n, m) structure matrix [m]; U: (n,) joint torques [N m];
        t_min, t_max: bounds (m,) [N].

    Returns:
        ``(T, delta)``: the tensions (m,) [N] (NaN when no tension produces U) and the
        margin [N] (negative when infeasible, ``-inf`` when no tension produces U).
    """
    W = np.asarray(W, float)
    U = np.asarray(U, float)
    n, m = W.shape
    lo_b = np.broadcast_to(np.asarray(t_min, float), (m,))
    hi_b = np.broadcast_to(np.asarray(t_max, float), (m,))
    line = line_svd(W, U) if m == n + 1 else None
    if line is not None:
        Tp, nu = line
        lo, hi = Tp - lo_b, hi_b - Tp
        pos = nu >= 0.0
        alpha, beta, s = np.where(pos, lo, hi), np.where(pos, hi, lo), np.abs(nu)
        den = s[:, None] + s[None, :]
        with np.errstate(divide="ignore", invalid="ignore"):
            cross = (alpha[:, None] * s[None, :] + beta[None, :] * s[:, None]) / den
            lam = (beta[None, :] - alpha[:, None]) / den
        flat = den <= 1e-300
        cross = np.where(flat, np.minimum(alpha[:, None], beta[None, :]), cross)
        lam = np.where(flat, 0.0, lam)
        j, k = np.unravel_index(int(np.argmin(cross)), cross.shape)
        T = Tp + float(lam[j, k]) * nu
        delta = float(np.min(np.minimum(T - lo_b, hi_b - T)))
        # a binding line of zero slope leaves lambda free: then the LP picks it
        if delta >= float(cross[j, k]) - 1e-9 * max(1.0, float(np.max(np.abs(hi_b)))):
            return T, delta
    res = _margin_lp(W, U, lo_b, hi_b)
    if res is None:
        return np.full(m, np.nan), -np.inf
    return res[:m], float(res[-1])


def tension_margin_lp(W: np.ndarray, U: np.ndarray, t_min: np.ndarray,
                      t_max: np.ndarray) -> float:
    """The tension margin of one sample by a linear program (any m >= n) [N]."""
    res = _margin_lp(np.asarray(W, float), np.asarray(U, float), t_min, t_max)
    return -np.inf if res is None else float(res[-1])


def _margin_lp(W: np.ndarray, U: np.ndarray, t_min: np.ndarray,
               t_max: np.ndarray) -> np.ndarray | None:
    """The LP of :func:`tension_margin_lp`: its solution (T, delta), or None."""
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
        return np.asarray(res.x, float)
    return None
