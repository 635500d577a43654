r"""Closed forms of the tension distribution for one degree of redundancy (m − n = 1).

Every solution of eq. (20), corrected (:math:`W T = U`, W = J_cᵀ, docs/paper_corrections.md,
item 3), is :math:`T = T_0 + \lambda \nu` with :math:`W \nu = 0`. The box gives an
interval for λ, and the objective :math:`\tfrac12\|T - c\|^2` is a convex parabola in λ,
so clipping its vertex into the interval is exact. Plain Python floats: at m = 4 that is
several times faster than numpy calls (the control loop's budget is a few microseconds).
"""

from __future__ import annotations

import math
import operator
from typing import Final

import numpy as np

from ..exceptions import ModelError

__all__ = ["INFEASIBLE", "RANK_DEFICIENT", "ClosedForm", "box_margin", "gcross4", "interval",
           "line_svd", "nullspace_interval", "residual"]

#: Relative size under which a singular value, or a cofactor null vector, counts as zero.
RANK_TOL: Final = 1e-12

#: Outcomes of :meth:`ClosedForm.solve` that are not a solution.
INFEASIBLE: Final = "infeasible"
RANK_DEFICIENT: Final = "rank_deficient"

#: A solution ``(T, residual, margin)``, or one of the two outcomes above.
Outcome = tuple[list[float], float, float] | str


def box_margin(T, t_min, t_max) -> float:
    """Smallest distance [N] of a tension to its bounds (negative when out of the box)."""
    return float(min(min(t - a, b - t) for t, a, b in zip(T, t_min, t_max, strict=True)))


def interval(T0, nu, t_min, t_max, slack: float) -> tuple[float, float]:
    """Interval of λ with ``t_min <= T0 + λ nu <= t_max`` (empty: ``lo > hi``).

    Plain Python over the m cables (faster than numpy for m ≈ 4). A cable with
    ``nu_j == 0`` does not constrain λ but must itself lie in its box, up to ``slack`` [N].
    """
    lo = -math.inf
    hi = math.inf
    for t0, v, a, b in zip(T0, nu, t_min, t_max, strict=True):
        if v > 0.0:
            l_j = (a - t0) / v
            h_j = (b - t0) / v
        elif v < 0.0:
            l_j = (b - t0) / v
            h_j = (a - t0) / v
        else:
            if t0 < a - slack or t0 > b + slack:
                return math.inf, -math.inf
            continue
        if l_j > lo:
            lo = l_j
        if h_j < hi:
            hi = h_j
    return lo, hi


def residual(rows: list, u: list, T: list) -> float:
    r""":math:`\|W T - U\|` [N·m] from plain lists (W as rows)."""
    return math.hypot(*[sum(map(operator.mul, row, T)) - ui
                        for row, ui in zip(rows, u, strict=True)])


def gcross4(c0, c1, c2, c3) -> tuple[float, float, float, float]:
    r"""Generalised cross product of four 3-vectors (the columns of a 3 × 4 matrix).

    .. math::

        \nu_k = (-1)^k \det(W \text{ without column } k), \qquad W \nu = 0.

    Two cross products and four dot products, in plain Python floats.
    """
    a0, b0, d0 = c0
    a1, b1, d1 = c1
    a2, b2, d2 = c2
    a3, b3, d3 = c3
    # x = c2 × c3 and y = c0 × c1
    x0 = b2 * d3 - d2 * b3
    x1 = d2 * a3 - a2 * d3
    x2 = a2 * b3 - b2 * a3
    y0 = b0 * d1 - d0 * b1
    y1 = d0 * a1 - a0 * d1
    y2 = a0 * b1 - b0 * a1
    return (a1 * x0 + b1 * x1 + d1 * x2,      # +det(c1, c2, c3)
            -(a0 * x0 + b0 * x1 + d0 * x2),   # -det(c0, c2, c3)
            a3 * y0 + b3 * y1 + d3 * y2,      # +det(c0, c1, c3)
            -(a2 * y0 + b2 * y1 + d2 * y2))   # -det(c0, c1, c2)


def line_svd(W: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Min-norm solution ``T_p = W⁺ U`` and unit null vector of an n × (n+1) matrix.

    Returns ``None`` when W is rank-deficient (its null space is then not a line). The
    null vector is oriented so that its entries sum to a non-negative number.
    """
    u_mat, s, vt = np.linalg.svd(W)
    if s[0] == 0.0 or s[-1] <= RANK_TOL * s[0]:
        return None
    T_p = vt[:-1].T @ ((u_mat.T @ U) / s)
    nu = vt[-1].copy()
    if nu.sum() < 0.0:
        nu = -nu
    return T_p, nu


def nullspace_interval(W, U, t_min, t_max) -> tuple[np.ndarray, np.ndarray, float, float]:
    r"""Describe every solution of :math:`W T = U` inside the box, for m − n = 1.

    Every solution of eq. (20) is :math:`T = T_p + \lambda \nu` with
    :math:`T_p = W^+ U` (min norm) and :math:`\nu` the unit null vector of W:

    .. math::

        \lambda_{lo} = \max_j \frac{t_j^{\pm} - T_{p,j}}{\nu_j} \le \lambda
        \le \lambda_{hi} = \min_j \frac{t_j^{\mp} - T_{p,j}}{\nu_j}.

    Args:
        W: (n, n+1) structure matrix :math:`J_c^T` [m].
        U: (n,) generalized forces [N·m].
        t_min: (m,) or scalar lower bounds [N].
        t_max: (m,) or scalar upper bounds [N].

    Returns:
        ``(T_p, nu, lam_lo, lam_hi)``: T_p [N], unit nu (entries summing to ≥ 0), and the
        interval [N] of λ. ``lam_lo > lam_hi`` means that no admissible tensions exist.

    Raises:
        ModelError: if W is not n × (n+1), or is rank-deficient (no single null line).
    """
    W = np.asarray(W, dtype=float)
    U = np.asarray(U, dtype=float)
    if W.ndim != 2 or W.shape[1] != W.shape[0] + 1 or U.shape != (W.shape[0],):
        raise ModelError(f"nullspace_interval needs W of shape (n, n+1) and U of shape (n,), "
                         f"got W {W.shape} and U {U.shape}")
    m = W.shape[1]
    lo_b = np.broadcast_to(np.asarray(t_min, dtype=float), (m,))
    hi_b = np.broadcast_to(np.asarray(t_max, dtype=float), (m,))
    line = line_svd(W, U)
    if line is None:
        raise ModelError("W is rank-deficient: its null space is not a single line")
    T_p, nu = line
    lam_lo, lam_hi = interval(T_p.tolist(), nu.tolist(), lo_b.tolist(), hi_b.tolist(), 0.0)
    return T_p, nu, float(lam_lo), float(lam_hi)




class ClosedForm:
    """The exact solution for m − n = 1, with the bounds and objective built in.

    Args:
        n, m: joints and cables (m = n + 1).
        t_min, t_max: (m,) bounds [N].
        c: (m,) the objective's centre (0 for min_norm, the mid-range for mid_range).
        feasibility_tol: tolerance [N] on the interval of λ and on the box.
    """

    def __init__(self, n: int, m: int, t_min: np.ndarray, t_max: np.ndarray,
                 c: np.ndarray, feasibility_tol: float) -> None:
        if m != n + 1:
            raise ModelError(f"the closed form needs m = n + 1 (n = {n}, m = {m})")
        self.feasibility_tol = float(feasibility_tol)
        self._fast_3x4 = n == 3 and m == 4
        self._lo_list = np.asarray(t_min, float).tolist()
        self._hi_list = np.asarray(t_max, float).tolist()
        self._c_list = np.asarray(c, float).tolist()
        self._c_is_zero = not np.any(c)

    def solve(self, W: np.ndarray, U: np.ndarray) -> Outcome:
        r"""Exact solution for m − n = 1 along the line ``T0 + λ nu`` (eq. (20), corrected).

        Every solution of W T = U is :math:`T_0 + \lambda \nu`; the box gives an interval
        for λ and the objective :math:`\tfrac12 \|T_0 + \lambda \nu - c\|^2` is a convex
        parabola in λ, so clipping its vertex into the interval is exact. Plain Python
        floats: at m = 4 that is several times faster than numpy calls.
        """
        if self._fast_3x4:
            return self._solve_3x4(W, U)
        line = line_svd(W, U)
        if line is None:
            return RANK_DEFICIENT                     # W is not of full rank: not a line
        T0 = line[0].tolist()
        nu = line[1].tolist()
        lo_b, hi_b = self._lo_list, self._hi_list
        tol = self.feasibility_tol
        lam_lo, lam_hi = interval(T0, nu, lo_b, hi_b, tol)
        if lam_lo > lam_hi + tol / max(map(abs, nu)):
            return INFEASIBLE
        # Vertex of the parabola: λ* = ν·(c − T0) / ν·ν.
        nn = 0.0
        nc = 0.0
        for t0, v, cj in zip(T0, nu, self._c_list, strict=True):
            nn += v * v
            nc += v * (cj - t0)
        lam = nc / nn
        if lam_lo > lam_hi:
            lam = 0.5 * (lam_lo + lam_hi)     # an empty interval, but within the tolerance
        elif lam < lam_lo:
            lam = lam_lo
        elif lam > lam_hi:
            lam = lam_hi
        T = [min(max(t0 + lam * v, a), b)
             for t0, v, a, b in zip(T0, nu, lo_b, hi_b, strict=True)]
        return T, residual(W.tolist(), U.tolist(), T), box_margin(T, lo_b, hi_b)  # W T − U


    def _solve_3x4(self, W: np.ndarray, U: np.ndarray) -> Outcome:
        """:meth:`solve` unrolled for n = 3, m = 4 (the paper's case), in Python floats."""
        (a0, a1, a2, a3), (b0, b1, b2, b3), (d0, d1, d2, d3) = W.tolist()
        u0, u1, u2 = U.tolist()
        # _gcross4, inlined (a call costs about 0.3 us of the 5 us budget). Null vector
        # by cofactors, nu_k = (-1)^k det(W without column k), from the
        # cross products x = c2 × c3 and y = c0 × c1 of the columns c_j of W.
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
            return RANK_DEFICIENT                      # W is not of full rank: not a line
        # Particular solution with T0_k = 0, k = argmax |nu_k|: the null vector nu' of W
        # with column k replaced by U satisfies W' nu' = 0, so T0 = e_k - nu'/nu_k.
        k = 0
        big = n0 * n0
        if n1 * n1 > big:
            k, big = 1, n1 * n1
        if n2 * n2 > big:
            k, big = 2, n2 * n2
        if n3 * n3 > big:
            k = 3
        cols = [(a0, b0, d0), (a1, b1, d1), (a2, b2, d2), (a3, b3, d3)]
        cols[k] = (u0, u1, u2)
        p0, p1, p2, p3 = gcross4(*cols)
        inv = -1.0 / (n0, n1, n2, n3)[k]
        t0 = 0.0 if k == 0 else p0 * inv
        t1 = 0.0 if k == 1 else p1 * inv
        t2 = 0.0 if k == 2 else p2 * inv
        t3 = 0.0 if k == 3 else p3 * inv
        l0, l1, l2, l3 = self._lo_list
        h0, h1, h2, h3 = self._hi_list
        lam_lo, lam_hi = interval((t0, t1, t2, t3), (n0, n1, n2, n3), self._lo_list,
                                   self._hi_list, self.feasibility_tol)
        if lam_lo > lam_hi + self.feasibility_tol * math.sqrt(4.0 / nn):
            return INFEASIBLE
        # Vertex of the parabola ½‖T0 + λν − c‖²: λ* = ν·(c − T0) / ν·ν.
        if self._c_is_zero:
            lam = -(n0 * t0 + n1 * t1 + n2 * t2 + n3 * t3) / nn
        else:
            c0, c1, c2, c3 = self._c_list
            lam = (n0 * (c0 - t0) + n1 * (c1 - t1) + n2 * (c2 - t2) + n3 * (c3 - t3)) / nn
        if lam_lo > lam_hi:
            lam = 0.5 * (lam_lo + lam_hi)     # an empty interval, but within the tolerance
        elif lam < lam_lo:
            lam = lam_lo
        elif lam > lam_hi:
            lam = lam_hi
        t0 += lam * n0
        t1 += lam * n1
        t2 += lam * n2
        t3 += lam * n3
        t0 = l0 if t0 < l0 else (h0 if t0 > h0 else t0)
        t1 = l1 if t1 < l1 else (h1 if t1 > h1 else t1)
        t2 = l2 if t2 < l2 else (h2 if t2 > h2 else t2)
        t3 = l3 if t3 < l3 else (h3 if t3 > h3 else t3)
        # eq. (20), corrected: the residual W T − U of the returned T
        r0 = a0 * t0 + a1 * t1 + a2 * t2 + a3 * t3 - u0
        r1 = b0 * t0 + b1 * t1 + b2 * t2 + b3 * t3 - u1
        r2 = d0 * t0 + d1 * t1 + d2 * t2 + d3 * t3 - u2
        return ([t0, t1, t2, t3], math.sqrt(r0 * r0 + r1 * r1 + r2 * r2),
                min(t0 - l0, h0 - t0, t1 - l1, h1 - t1, t2 - l2, h2 - t2, t3 - l3, h3 - t3))
