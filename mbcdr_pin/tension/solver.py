r"""Tension distribution: the cable tensions that produce given generalized forces.

Eq. (20) of the paper, corrected (docs/paper_corrections.md, item 3): the structure
matrix is the *transposed* cable Jacobian, :math:`W = J_c^T` (n × m), so that

.. math::

    \min_T \; \tfrac12 \|T - c\|^2
    \quad \text{s.t.} \quad W T = U, \quad t_{\min} \le T \le t_{\max},

with :math:`c = T_{ref} = (t_{\min} + t_{\max}) / 2` (objective ``"mid_range"``, the
default) or :math:`c = 0` (``"min_norm"``, :math:`\min T^T T`): each objective is declared
in :mod:`mbcdr_pin.tension.objectives`.
The lower bound is positive (docs/paper_corrections.md, item 7): a cable can only pull.

:class:`TensionSolver` composes three parts, each in its own module:

* the closed form for one degree of redundancy (:mod:`~mbcdr_pin.tension.closed_form`),
  exact in a few microseconds;
* the ProxSuite workspace (:mod:`~mbcdr_pin.tension.workspace`), built once and
  warm-started, for m − n > 1;
* the exact fallbacks (:mod:`~mbcdr_pin.tension.fallback`), when the QP's answer fails
  its check: the QP status is never trusted alone (box and :math:`\|W T - U\|`).

The solver never raises on infeasibility: it returns ``status == "infeasible"`` with the
admissible tensions of least violation.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import ConfigError
from ..variants import OBJECTIVES as OBJECTIVE_REGISTRY
from . import kernels
from .closed_form import INFEASIBLE, RANK_DEFICIENT, ClosedForm, box_margin, residual
from .fallback import active_set_qp, closest_admissible
from .workspace import ProxQPWorkspace

__all__ = ["METHODS", "TensionResult", "TensionSolver"]



def __getattr__(name: str) -> object:
    if name == "OBJECTIVES":   # the declared objectives (:mod:`mbcdr_pin.tension.objectives`)
        return OBJECTIVE_REGISTRY.names()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

#: Solution methods of :class:`TensionSolver`.
METHODS = ("proxsuite", "closed_form", "auto")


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

    The ProxSuite notes are in :mod:`~mbcdr_pin.tension.workspace`.

    Args:
        n: number of joints (rows of W).
        m: number of cables (columns of W), m ≥ n.
        t_min: (m,) or scalar lower tension bounds [N], > 0 (cables only pull).
        t_max: (m,) or scalar upper tension bounds [N], > t_min.
        objective: a declared objective (:data:`~mbcdr_pin.variants.OBJECTIVES`:
            ``"mid_range"``, ``"min_norm"``); None: the registry's default, ``mid_range``
            (the cable file's and the command line's default too).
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

    def __init__(self, n: int, m: int, t_min, t_max, *, objective: str | None = None,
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
                    "typo, docs/paper_corrections.md, item 7)", key=f"t_min[{j}]",
                    value=float(lo[j]))
            if lo[j] >= hi[j]:
                raise ConfigError(f"t_min of cable {j} ({lo[j]} N) must be below its t_max",
                                  key=f"t_max[{j}]", value=float(hi[j]))
        if objective is None:
            objective = OBJECTIVE_REGISTRY.default
        if objective not in OBJECTIVE_REGISTRY:
            raise ConfigError(f"objective must be one of {OBJECTIVE_REGISTRY.names()}",
                              key="objective", value=objective)
        centre = OBJECTIVE_REGISTRY.get(str(objective)).centre
        assert centre is not None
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
        self._c = np.array(centre(lo, hi), dtype=float).reshape(m)
        self._use_closed_form = method == "closed_form" or (method == "auto" and m == n + 1)
        self._cf = ClosedForm(n, m, lo, hi, self._c, self.feasibility_tol) \
            if m == n + 1 else None
        # Plain-Python copies for the verification (faster than numpy at m = 4).
        self._lo_list = lo.tolist()
        self._hi_list = hi.tolist()
        self._mid_list = self.t_ref.tolist()
        # the compiled closed form of the paper's case (n = 3, m = 4) for solve_into
        self.kernel_constants = kernels.constants(lo, hi, self._c, self.feasibility_tol) \
            if n == 3 and m == 4 else None
        self._kernel_cst = self.kernel_constants
        # looked up at the first solve_into (Numba loads only where a loop runs)
        self._kernel: Any = None
        self._kernel_pending = self._use_closed_form and self._kernel_cst is not None
        self._qp = ProxQPWorkspace(n, m, self._c, lo, hi, eps_abs=eps_abs, max_iter=max_iter,
                                   max_iter_in=max_iter_in)

    def reset(self) -> None:
        """Drop the warm start: the next solve initialises the QP afresh."""
        self._qp.reset()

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

    def solve_into(self, W: np.ndarray, U: np.ndarray, out: np.ndarray) -> bool:
        """:meth:`solve` for a controller's hot path: the same tensions, written into
        ``out`` (m,); returns whether they are feasible (``status == "optimal"``). With
        the closed form it builds no result object and reads no clock (about 1 us of a
        5 us solve); any other case goes through :meth:`solve`."""
        if self._kernel_pending:
            self._kernel_pending = False
            compiled = kernels.compiled()
            self._kernel = None if compiled is None else compiled["solve_3x4"]
        if self._kernel is not None:
            if self._kernel(W, U, self._kernel_cst, out) == 0:
                return True
        elif self._use_closed_form:
            assert self._cf is not None
            r = self._cf.solve(W, U)
            if r is not RANK_DEFICIENT and r is not INFEASIBLE:
                out[:] = r[0]
                return True
        res = self.solve(W, U)
        np.copyto(out, res.T)
        return res.status == "optimal"

    # ------------------------------------------------------------------ QP path
    def _solve_qp(self, W: np.ndarray, U: np.ndarray) -> TensionResult:
        T, solved, iterations = self._qp.solve(W, U)
        # Never trust the status alone: check the box and W T = U ourselves, in plain
        # Python floats (at m = 4 that is several times faster than numpy calls).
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
        res_norm = residual(W.tolist(), u, T)                    # eq. (20): W T = U
        tol = self.feasibility_tol
        primal_ok = violation <= tol and res_norm <= tol * (1.0 + math.hypot(*u))
        if primal_ok and solved:
            return TensionResult(np.array(T), "optimal", res_norm, max(-violation, 0.0),
                                 0.0, iterations, "proxsuite")
        if not primal_ok:
            self._qp.invalidate()       # the QP state is garbage: do not warm start from it
        res = self._closed_form(W, U) if self._cf is not None else self._exact(W, U)
        res.iterations = iterations
        res.solver = "fallback"
        return res

    def _exact(self, W: np.ndarray, U: np.ndarray) -> TensionResult:
        """Decide feasibility exactly, then solve: bounded least squares and active set."""
        lo, hi = self.t_min, self.t_max
        T = closest_admissible(W, U, lo, hi)
        violation = float(np.linalg.norm(W @ T - U))
        if violation <= self.feasibility_tol * (1.0 + float(np.linalg.norm(U))):
            T, _ = active_set_qp(W, self._c, lo, hi, T, max_iter=10 * self.m + 10)
            return self._result(T, W, U, "optimal")
        return self._result(T, W, U, "infeasible")

    def _result(self, T: np.ndarray, W: np.ndarray, U: np.ndarray,
                status: str) -> TensionResult:
        T = np.clip(T, self.t_min, self.t_max)
        return TensionResult(T, status, float(np.linalg.norm(W @ T - U)),
                             box_margin(T.tolist(), self._lo_list, self._hi_list), 0.0, 0,
                             "fallback")

    # ------------------------------------------------------------ closed form
    def _closed_form(self, W: np.ndarray, U: np.ndarray) -> TensionResult:
        """The exact solution for m − n = 1 (:class:`~mbcdr_pin.tension.closed_form.
        ClosedForm`), or an exact fallback when W is not of full rank."""
        assert self._cf is not None
        out = self._cf.solve(W, U)
        if out is RANK_DEFICIENT:
            return self._exact(W, U)
        if out is INFEASIBLE:
            res = self._result(closest_admissible(W, U, self.t_min, self.t_max), W, U,
                               "infeasible")
            res.solver = "closed_form"
            return res
        assert not isinstance(out, str)
        T, res_norm, margin = out
        return TensionResult(np.array(T), "optimal", res_norm, margin, 0.0, 0, "closed_form")
