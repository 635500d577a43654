r"""Tension distribution: the cable tensions that produce given generalized forces.

Eq. (20) of the paper, corrected (PAPER_NOTES item 3): the structure matrix is the
*transposed* cable Jacobian, :math:`W = J_c^T` (n × m), so that

.. math::

    \min_T \; \tfrac12 \|T - c\|^2
    \quad \text{s.t.} \quad W T = U, \quad t_{\min} \le T \le t_{\max},

with :math:`c = 0` (objective ``"min_norm"``, :math:`\min T^T T`) or
:math:`c = T_{ref} = (t_{\min} + t_{\max}) / 2` (objective ``"mid_range"``).
The lower bound is positive (PAPER_NOTES item 7): a cable can only pull.

:class:`TensionSolver` owns one ProxSuite dense QP, built once, and warm starts it from
the previous solution at each call. It never trusts the QP status alone: each answer is
verified (box and :math:`\|W T - U\|`), and when the check fails, feasibility is decided
exactly, by the null-space interval (m − n = 1) or by bounded least squares
(:func:`closest_admissible`) followed by a small exact active-set QP (m − n > 1).
The solver never raises on infeasibility: it returns ``status == "infeasible"`` with the
admissible tensions of least violation.

For one degree of redundancy (m − n = 1, the paper's three joints and four cables) the
problem is one-dimensional, :math:`T = T_0 + \lambda \nu` with :math:`W \nu = 0`, and
the closed form (``method="closed_form"``) solves it exactly in a few microseconds.
"""

from __future__ import annotations

import math
import operator
import time
from dataclasses import dataclass

import numpy as np
import proxsuite
from scipy.optimize import linprog, lsq_linear

from mbcdr_pin.exceptions import ConfigError, ModelError

__all__ = [
    "METHODS",
    "OBJECTIVES",
    "TensionResult",
    "TensionSolver",
    "closest_admissible",
    "force_closure",
    "nullspace_interval",
    "tension_margin_lp",
    "tension_margins",
]

#: Objectives of the tension distribution: ``min_norm`` minimises :math:`T^T T`,
#: ``mid_range`` minimises :math:`\|T - (t_{\min} + t_{\max})/2\|^2`.
OBJECTIVES = ("min_norm", "mid_range")

#: Solution methods of :class:`TensionSolver`.
METHODS = ("proxsuite", "closed_form", "auto")

_PROXQP = proxsuite.proxqp
_SOLVED = _PROXQP.QPSolverOutput.PROXQP_SOLVED
_WARM = _PROXQP.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
_COLD = _PROXQP.InitialGuess.NO_INITIAL_GUESS

#: Relative size under which a singular value, or a cofactor null vector, counts as zero.
_RANK_TOL = 1e-12


@dataclass(slots=True)
class TensionResult:
    r"""Cable tensions returned by :meth:`TensionSolver.solve`.

    Attributes:
        T: (m,) cable tensions [N], always inside the box ``t_min <= T <= t_max``.
        status: ``"optimal"`` or ``"infeasible"``.
        residual: :math:`\|W T - U\|` for the returned ``T`` [N·m]; for an infeasible
            instance, the least violation of eq. (20) that admissible tensions can reach.
        margin: :math:`\min_j \min(T_j - t_{\min,j},\; t_{\max,j} - T_j)` [N]; negative
            would mean out of bounds, which never happens for a returned ``T``.
        solve_time_s: wall time of the call [s].
        iterations: ProxSuite iterations (0 for the closed form).
        solver: which path produced ``T``: ``"proxsuite"``, ``"closed_form"``, or
            ``"fallback"`` (an exact method decided, because the QP answer failed
            verification or W is rank-deficient).
    """

    T: np.ndarray
    status: str
    residual: float
    margin: float
    solve_time_s: float
    iterations: int
    solver: str = "proxsuite"

    @property
    def feasible(self) -> bool:
        """Whether the tensions satisfy :math:`W T = U` inside the box (``status == "optimal"``)."""
        return self.status == "optimal"


def _bounds_vector(value, m: int, key: str) -> np.ndarray:
    """Broadcast a scalar or an (m,) sequence of bounds [N] to a float (m,) array."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{key} must be a number or a sequence of {m} numbers [N]",
                          key=key, value=value) from exc
    if arr.ndim == 0:
        arr = np.full(m, float(arr))
    if arr.shape != (m,):
        raise ConfigError(f"{key} must hold one bound per cable: shape ({m},), "
                          f"not {arr.shape}", key=key, value=value)
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        j = int(bad[0])
        raise ConfigError(f"{key} of cable {j} must be finite [N]", key=f"{key}[{j}]",
                          value=float(arr[j]))
    return arr


def _margin(T, t_min, t_max) -> float:
    """Smallest distance [N] of a tension to its bounds (negative when out of the box)."""
    return float(min(min(t - a, b - t) for t, a, b in zip(T, t_min, t_max, strict=True)))


def _interval(T0, nu, t_min, t_max, slack: float) -> tuple[float, float]:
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


def _residual(rows: list, u: list, T: list) -> float:
    r""":math:`\|W T - U\|` [N·m] from plain lists (W as rows)."""
    return math.hypot(*[sum(map(operator.mul, row, T)) - ui
                        for row, ui in zip(rows, u, strict=True)])


def _gcross4(c0, c1, c2, c3) -> tuple[float, float, float, float]:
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


def _line_svd(W: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Min-norm solution ``T_p = W⁺ U`` and unit null vector of an n × (n+1) matrix.

    Returns ``None`` when W is rank-deficient (its null space is then not a line). The
    null vector is oriented so that its entries sum to a non-negative number.
    """
    u_mat, s, vt = np.linalg.svd(W)
    if s[0] == 0.0 or s[-1] <= _RANK_TOL * s[0]:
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
    line = _line_svd(W, U)
    if line is None:
        raise ModelError("W is rank-deficient: its null space is not a single line")
    T_p, nu = line
    lam_lo, lam_hi = _interval(T_p.tolist(), nu.tolist(), lo_b.tolist(), hi_b.tolist(), 0.0)
    return T_p, nu, float(lam_lo), float(lam_hi)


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
        line = _line_svd(W, np.zeros(n))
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
    rank = int(np.sum(s > _RANK_TOL * s[0])) if s.size and s[0] > 0 else 0
    if rank < m:
        nu = vt[-1].copy()
        return False, (-nu if nu.sum() < 0 else nu)
    return False, np.zeros(m)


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


def _active_set_qp(W: np.ndarray, c: np.ndarray, lo: np.ndarray, hi: np.ndarray,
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


class TensionSolver:
    r"""Tension distribution of eq. (20), corrected: :math:`W T = U` with W = J_cᵀ.

    .. math::

        \min_T \tfrac12 \|T - c\|^2 \quad \text{s.t.} \quad W T = U, \quad
        t_{\min} \le T \le t_{\max}

    ProxSuite solves it as :math:`\min \tfrac12 T^T H T + g^T T` with H = I and
    g = −c (c = 0 for ``min_norm``, c = (t_min + t_max)/2 for ``mid_range``). Its KKT
    conditions, in the sign convention of the solver and of the tests, are

    .. math::

        T - c + W^T y + z = 0, \qquad z_j \le 0 \text{ only where } T_j = t_{\min,j},
        \qquad z_j \ge 0 \text{ only where } T_j = t_{\max,j}.

    The QP is built once; each :meth:`solve` updates W and U and warm starts from the
    previous result (``WARM_START_WITH_PREVIOUS_RESULT``). The answer is checked; when the
    check fails the next QP starts cold and an exact method decides (see module docs).

    Notes (ProxSuite 0.8.0, measured on 3 × 4 instances):

    - ``WARM_START_WITH_PREVIOUS_RESULT`` takes about 2 iterations (≈ 12 µs) between
      neighbouring instances of a path; ``WARM_START`` with ``solve(x, y, None)`` takes
      about 8 (≈ 36 µs), because the box multipliers cannot be passed: a z of size
      n_in + m is refused, and a z of size 0 crashes the interpreter.
    - ``max_iter`` bounds the *outer* iterations; each runs up to ``max_iter_in`` inner
      ones (``info.iter`` counts those). With the defaults, about 1500 × 10000.
    - Infeasibility is often not reported (``MAX_ITER_REACHED``, box violated), and it is
      falsely reported (``PRIMAL_INFEASIBLE``) on some feasible instances with a nearly
      singular W. After an infeasible solve the warm start is garbage.
    - Without the duality-gap test a bound may be left almost active (2e-6 N off).
    - ``results.x`` is a view into the solver's memory.

    Args:
        n: number of joints (rows of W).
        m: number of cables (columns of W), m ≥ n.
        t_min: (m,) or scalar lower tension bounds [N], > 0 (cables only pull).
        t_max: (m,) or scalar upper tension bounds [N], > t_min.
        objective: ``"min_norm"`` or ``"mid_range"``.
        method: ``"proxsuite"``, ``"closed_form"`` (only m − n = 1), or ``"auto"``
            (closed form when m − n = 1, else ProxSuite).
        eps_abs: ProxSuite absolute tolerance.
        max_iter: ProxSuite outer iterations per solve (bounds the time of a solve).
        max_iter_in: ProxSuite inner iterations per outer iteration.
        feasibility_tol: tolerance of the verification [N]: box violation, and
            :math:`\|W T - U\| \le tol \, (1 + \|U\|)`.

    Raises:
        ConfigError: on a bad size, a bound ``t_min <= 0`` or ``t_min >= t_max``, an
            unknown objective or method, or the closed form with m − n ≠ 1.
    """

    def __init__(self, n: int, m: int, t_min, t_max, *, objective: str = "min_norm",
                 method: str = "proxsuite", eps_abs: float = 1e-9, max_iter: int = 20,
                 max_iter_in: int = 10, feasibility_tol: float = 1e-6) -> None:
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ConfigError("the number of joints n must be an integer >= 1", key="n",
                              value=n)
        if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or m < n:
            raise ConfigError(f"the number of cables m must be an integer >= n = {n} "
                              "(a cable robot needs at least as many cables as joints)",
                              key="m", value=m)
        n, m = int(n), int(m)
        lo = _bounds_vector(t_min, m, "t_min")
        hi = _bounds_vector(t_max, m, "t_max")
        for j in range(m):
            if lo[j] <= 0.0:
                raise ConfigError(
                    f"t_min of cable {j} must be > 0 N: a cable can only pull, and a "
                    "positive lower bound keeps it taut (the paper's t_min = -70 N is a "
                    "typo, PAPER_NOTES item 7)", key=f"t_min[{j}]", value=float(lo[j]))
            if lo[j] >= hi[j]:
                raise ConfigError(f"t_min of cable {j} ({lo[j]} N) must be below its t_max",
                                  key=f"t_max[{j}]", value=float(hi[j]))
        if objective not in OBJECTIVES:
            raise ConfigError(f"objective must be one of {OBJECTIVES}", key="objective",
                              value=objective)
        if method not in METHODS:
            raise ConfigError(f"method must be one of {METHODS}", key="method", value=method)
        if method == "closed_form" and m - n != 1:
            raise ConfigError(f"the closed form needs m - n = 1 (got n = {n}, m = {m}); "
                              "use method='proxsuite' or 'auto'", key="method", value=method)
        if not eps_abs > 0.0:
            raise ConfigError("eps_abs must be > 0", key="eps_abs", value=eps_abs)
        if not feasibility_tol > 0.0:
            raise ConfigError("feasibility_tol must be > 0 [N]", key="feasibility_tol",
                              value=feasibility_tol)
        for key, val in (("max_iter", max_iter), ("max_iter_in", max_iter_in)):
            if isinstance(val, bool) or not isinstance(val, (int, np.integer)) or val < 1:
                raise ConfigError(f"{key} must be an integer >= 1", key=key, value=val)

        self.n = n
        self.m = m
        self.objective = objective
        self.method = method
        self.feasibility_tol = float(feasibility_tol)
        self.t_min = lo
        self.t_max = hi
        self.t_ref = 0.5 * (lo + hi)
        self._c = np.zeros(m) if objective == "min_norm" else self.t_ref.copy()
        self._use_closed_form = method == "closed_form" or (method == "auto" and m == n + 1)
        self._fast_3x4 = n == 3 and m == 4
        # Plain-Python copies for the closed form (faster than numpy at m = 4).
        self._lo_list = lo.tolist()
        self._hi_list = hi.tolist()
        self._c_list = self._c.tolist()
        self._mid_list = self.t_ref.tolist()
        self._c_is_zero = objective == "min_norm"

        # The QP, built once. H and g never change: only A = W and b = U are updated.
        self._H = np.eye(m)
        self._g = -self._c
        self._qp = _PROXQP.dense.QP(m, n, 0, box_constraints=True)
        st = self._qp.settings
        st.eps_abs = float(eps_abs)
        st.eps_rel = 0.0
        st.max_iter = int(max_iter)
        st.max_iter_in = int(max_iter_in)
        st.verbose = False
        # Without a duality-gap test ProxSuite may stop with a bound almost, but not quite,
        # active (measured: T_j = t_min + 2e-6 N against quadprog, pri/dua residuals 1e-10).
        st.check_duality_gap = True
        st.eps_duality_gap_abs = float(eps_abs)
        st.eps_duality_gap_rel = 0.0
        st.initial_guess = _WARM
        # init() happens at the first solve, with a real W: ProxSuite's preconditioner is
        # computed from the matrix given to init() and kept afterwards, and one computed
        # from a placeholder makes warm starts fail (measured: 27 % of random instances).
        self._initialized = False
        self._cold = True

    def reset(self) -> None:
        """Drop the warm start: the next solve initialises the QP afresh."""
        self._initialized = False
        self._cold = True

    def solve(self, W: np.ndarray, U: np.ndarray) -> TensionResult:
        """Distribute the generalized forces U over the cables.

        Args:
            W: (n, m) structure matrix :math:`J_c^T` [m], float64.
            U: (n,) generalized forces [N·m], float64.

        Returns:
            The result; never raises on infeasibility (``status == "infeasible"``).
        """
        t0 = time.perf_counter()
        if self._use_closed_form:
            res = self._closed_form(W, U)
        else:
            res = self._solve_qp(W, U)
        res.solve_time_s = time.perf_counter() - t0
        return res

    # ------------------------------------------------------------------ QP path
    def _solve_qp(self, W: np.ndarray, U: np.ndarray) -> TensionResult:
        qp = self._qp
        if not self._initialized:
            qp.settings.initial_guess = _COLD
            qp.init(self._H, self._g, W, U, None, None, None, self.t_min, self.t_max,
                    compute_preconditioner=True)
            self._initialized = True
        else:
            if self._cold:
                qp.settings.initial_guess = _COLD
            qp.update(A=W, b=U, update_preconditioner=False)
        qp.solve()
        if self._cold:
            qp.settings.initial_guess = _WARM
            self._cold = False
        results = qp.results
        info = results.info
        # Never trust the status alone: check the box and W T = U ourselves, in plain
        # Python floats (at m = 4 that is several times faster than numpy calls).
        T = results.x.tolist()
        lo_b, hi_b, mid = self._lo_list, self._hi_list, self._mid_list
        violation = -math.inf            # largest distance out of the box [N]
        for j in range(self.m):
            t = T[j]
            if t < mid[j]:
                gap = lo_b[j] - t
                if gap > 0.0:
                    T[j] = lo_b[j]
            else:
                gap = t - hi_b[j]
                if gap > 0.0:
                    T[j] = hi_b[j]
            if gap > violation:
                violation = gap
        u = U.tolist()
        residual = _residual(W.tolist(), u, T)                   # eq. (20): W T = U
        tol = self.feasibility_tol
        primal_ok = violation <= tol and residual <= tol * (1.0 + math.hypot(*u))
        if primal_ok and info.status == _SOLVED:
            return TensionResult(np.array(T), "optimal", residual, max(-violation, 0.0),
                                 0.0, info.iter, "proxsuite")
        iterations = info.iter
        if not primal_ok:
            self._cold = True          # the QP state is garbage: do not warm start from it
        res = self._closed_form(W, U) if self.m == self.n + 1 else self._exact(W, U)
        res.iterations = iterations
        res.solver = "fallback"
        return res

    def _exact(self, W: np.ndarray, U: np.ndarray) -> TensionResult:
        """Decide feasibility exactly, then solve: bounded least squares and active set."""
        lo, hi = self.t_min, self.t_max
        T = closest_admissible(W, U, lo, hi)
        violation = float(np.linalg.norm(W @ T - U))
        if violation <= self.feasibility_tol * (1.0 + float(np.linalg.norm(U))):
            T, _ = _active_set_qp(W, self._c, lo, hi, T, max_iter=10 * self.m + 10)
            return self._result(T, W, U, "optimal")
        return self._result(T, W, U, "infeasible")

    def _result(self, T: np.ndarray, W: np.ndarray, U: np.ndarray,
                status: str) -> TensionResult:
        T = np.clip(T, self.t_min, self.t_max)
        return TensionResult(T, status, float(np.linalg.norm(W @ T - U)),
                             _margin(T.tolist(), self._lo_list, self._hi_list), 0.0, 0,
                             "fallback")

    # ------------------------------------------------------------ closed form
    def _closed_form(self, W: np.ndarray, U: np.ndarray) -> TensionResult:
        r"""Exact solution for m − n = 1 along the line ``T0 + λ nu`` (eq. (20), corrected).

        Every solution of W T = U is :math:`T_0 + \lambda \nu`; the box gives an interval
        for λ and the objective :math:`\tfrac12 \|T_0 + \lambda \nu - c\|^2` is a convex
        parabola in λ, so clipping its vertex into the interval is exact. Plain Python
        floats: at m = 4 that is several times faster than numpy calls.
        """
        if self._fast_3x4:
            return self._closed_form_3x4(W, U)
        line = _line_svd(W, U)
        if line is None:
            return self._exact(W, U)                   # rank-deficient W: not a line
        T0 = line[0].tolist()
        nu = line[1].tolist()
        lo_b, hi_b = self._lo_list, self._hi_list
        tol = self.feasibility_tol
        lam_lo, lam_hi = _interval(T0, nu, lo_b, hi_b, tol)
        if lam_lo > lam_hi + tol / max(map(abs, nu)):
            return self._infeasible(W, U)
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
        return TensionResult(np.array(T), "optimal", _residual(W.tolist(), U.tolist(), T),
                             _margin(T, lo_b, hi_b), 0.0, 0, "closed_form")   # W T − U

    def _infeasible(self, W: np.ndarray, U: np.ndarray) -> TensionResult:
        """Result of an instance that the closed form proved infeasible."""
        res = self._result(closest_admissible(W, U, self.t_min, self.t_max), W, U,
                           "infeasible")
        res.solver = "closed_form"
        return res

    def _closed_form_3x4(self, W: np.ndarray, U: np.ndarray) -> TensionResult:
        """:meth:`_closed_form` unrolled for n = 3, m = 4 (the paper's leg), in Python floats."""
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
        if nn <= _RANK_TOL * _RANK_TOL * w2 * w2 * w2:
            return self._exact(W, U)                    # rank-deficient W: not a line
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
        p0, p1, p2, p3 = _gcross4(*cols)
        inv = -1.0 / (n0, n1, n2, n3)[k]
        t0 = 0.0 if k == 0 else p0 * inv
        t1 = 0.0 if k == 1 else p1 * inv
        t2 = 0.0 if k == 2 else p2 * inv
        t3 = 0.0 if k == 3 else p3 * inv
        l0, l1, l2, l3 = self._lo_list
        h0, h1, h2, h3 = self._hi_list
        lam_lo, lam_hi = _interval((t0, t1, t2, t3), (n0, n1, n2, n3), self._lo_list,
                                   self._hi_list, self.feasibility_tol)
        if lam_lo > lam_hi + self.feasibility_tol * math.sqrt(4.0 / nn):
            return self._infeasible(W, U)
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
        return TensionResult(np.array((t0, t1, t2, t3)), "optimal",
                             math.sqrt(r0 * r0 + r1 * r1 + r2 * r2),
                             min(t0 - l0, h0 - t0, t1 - l1, h1 - t1, t2 - l2, h2 - t2,
                                 t3 - l3, h3 - t3),
                             0.0, 0, "closed_form")


# --------------------------------------------------------------------------------------
# Tension margin (a property of the layout, not of the objective)
# --------------------------------------------------------------------------------------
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
