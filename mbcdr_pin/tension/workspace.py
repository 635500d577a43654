"""The ProxSuite workspace of the tension QP: built once, updated and warm-started.

The QP is :math:`\\min \\tfrac12 T^T H T + g^T T` s.t. :math:`W T = U`, :math:`t_{\\min}
\\le T \\le t_{\\max}` with H = I and g = −c. H and g never change: each solve updates
only A = W and b = U (the habit of upkie's ``ProxQPWorkspace``). It reports what ProxSuite
returned; :class:`~mbcdr_pin.tension.solver.TensionSolver` checks the answer.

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
"""

from __future__ import annotations

import numpy as np
import proxsuite

__all__ = ["ProxQPWorkspace"]

_PROXQP = proxsuite.proxqp
_SOLVED = _PROXQP.QPSolverOutput.PROXQP_SOLVED
_WARM = _PROXQP.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
_COLD = _PROXQP.InitialGuess.NO_INITIAL_GUESS


class ProxQPWorkspace:
    """One ProxSuite dense QP with box constraints for n joints and m cables.

    Args:
        n, m: joints (equality rows) and cables (variables).
        c: (m,) the objective's centre [N].
        t_min, t_max: (m,) the box [N].
        eps_abs: ProxSuite's absolute tolerance.
        max_iter, max_iter_in: ProxSuite's outer and inner iteration caps (they bound
            the time of a solve).
    """

    def __init__(self, n: int, m: int, c: np.ndarray, t_min: np.ndarray, t_max: np.ndarray,
                 *, eps_abs: float, max_iter: int, max_iter_in: int) -> None:
        self.t_min = np.asarray(t_min, float)
        self.t_max = np.asarray(t_max, float)
        self._H = np.eye(m)
        self._g = -np.asarray(c, float)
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

    @property
    def results(self) -> object:
        """ProxSuite's results of the last solve (x, y, z, info), for inspection."""
        return self._qp.results

    def reset(self) -> None:
        """Drop the warm start: the next solve initialises the QP afresh."""
        self._initialized = False
        self._cold = True

    def invalidate(self) -> None:
        """The last answer was garbage: start the next solve cold."""
        self._cold = True

    def solve(self, W: np.ndarray, U: np.ndarray) -> tuple[list[float], bool, int]:
        """Update A = W, b = U and solve; returns ``(T, solved, iterations)`` (T a list)."""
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
        return results.x.tolist(), results.info.status == _SOLVED, int(results.info.iter)
