r"""Sliding-mode control in winch-angle space (section 3.2), with the paper's sign errors
corrected.

Plant (eq. 18 first line, eq. 10 with the sign decision of :mod:`mbcdr_pin.sim.plant`):
:math:`I_m\ddot q = \tau - f(\dot q) + R T` (the tension unwinds the drum). With

.. math::
    e = q - q_d, \qquad \dot e = \dot q - \dot q_d, \qquad s = \dot e + \lambda e
    \qquad \text{(eqs. 21, 23; } q_d, \lambda \in \mathbb{R}^m\text{)}

(:math:`q_d` and :math:`\lambda` are of size m: docs/paper_corrections.md, item 4)

eq. (22) reads :math:`\ddot e = I_m^{-1}(\tau - f + RT) - \ddot q_d`. Setting
:math:`\dot s = \ddot e + \lambda\dot e = 0` (eq. 24) gives the equivalent control
(eq. 25 corrected, docs/paper_corrections.md, item 5; the tension term has our eq. (10) sign)

.. math:: \tau_{eq} = I_m(\ddot q_d - \lambda\dot e) + f(\dot q) - R T_d

and the reaching law enters with the sign that makes :math:`\dot s = -K\,\mathrm{sw}(s) -
\beta s` (eqs. 26, 28 and 33 corrected, docs/paper_corrections.md, item 6):

.. math:: \tau = I_m(\ddot q_d - \lambda\dot e - K\,\mathrm{sw}(s) - \beta s) + f(\dot q)
          - R T_d.

Then :math:`\dot s = -K\,\mathrm{sw}(s) - \beta s + I_m^{-1} R (T - T_d)`, and with
:math:`V = \tfrac12 s^T s` (eq. 29), :math:`\dot V = -K\|s\|_1 - \beta\|s\|^2` (eq. 31)
up to the tension mismatch :math:`R(T - T_d)/I_m`, which K and β must dominate.

``switching="sign"`` is eq. (27), :math:`\mathrm{sign}(0) = 0`. ``switching="sat"``
(default) is the boundary layer :math:`\mathrm{sat}(s/\varphi)`
(docs/paper_corrections.md, item 8): in a loop sampled every :math:`\Delta t`, one tick
of :math:`-K\,\mathrm{sign}(s)` moves s by about :math:`K\Delta t`, so a layer thinner
than that chatters between its edges. The default :math:`\varphi = 1.5 K \Delta t`.

``law="paper"`` keeps the printed signs of eqs. (25) and (28),
:math:`\tau = I_m(\ddot q_d + \lambda\dot e + K\,\mathrm{sw}(s) + \beta s) + f - R T_d`,
for the regression test only: it gives :math:`\dot s = 2\lambda\dot e + K\,\mathrm{sw}(s)
+ \beta s`, which drives s away from zero (``tests/test_control.py``). (The sign of the
tension term is the subject of the eq. (10) decision, tested by the plant's energy test.)

Default gains: :func:`~mbcdr_pin.control.gains.model_gains` computes them from the model
(the winch inertia, the drum rate, the cable stiffness and the reflected link inertia);
its docstring gives the rule and its derivation. Why each gain matters:

* :math:`\lambda`: on the surface e decays as :math:`e^{-\lambda t}`. A faster surface
  does not converge sooner: the winch error cannot fall below the convergence tolerance
  before the limb itself is on its reference, because the cable stretch couples them,
  and the limb moves only as fast as the cable tensions allow; a surface that outruns
  the limb slackens cables in the transient.
* K: the switching term must dominate the tension mismatch :math:`R(T - T_d)/I_m`; too
  small a K lets a mismatch drag the winches off.
* :math:`\varphi = 1.5 K \Delta t`: in a loop sampled every Δt one tick of
  :math:`-K\,\mathrm{sign}(s)` moves s by about K Δt, so a layer thinner than that
  chatters between its edges. Inside the layer :math:`\dot s = -(K/\varphi + \beta)s`,
  a pole of 0.67 per tick, inside the sampled loop's stability limit (2 per tick) with
  room for the rate filter's lag.
* β > 0 (the paper asks for it); a larger β speeds the reaching little and adds
  chattering.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..config.sections import LAWS, SWITCHING
from ..exceptions import ConfigError
from ..model.robot import CableRobot
from ..model.winch import COULOMB_VELOCITY
from ..tension import TensionSolver
from .base import Controller
from .gains import SMCGains, default_smc_gains

__all__ = ["SlidingModeController"]


class SlidingModeController(Controller):
    """Sliding-mode control of the winch angles (eqs. 21-33, corrected).

    Args:
        robot: the controller's (nominal) model.
        reference: the reference sampled at the ticks (:class:`~mbcdr_pin.plan.reference.
            Reference`).
        gains: :class:`SMCGains` (default :func:`default_smc_gains`).
        switching: ``"sat"`` (boundary layer, default) or ``"sign"`` (eq. 27).
        law: ``"corrected"`` (default) or ``"paper"`` (printed signs, for the regression
            test only).
        stretch_compensation: q_d from :math:`\\rho_d - T_d/k` (see
            :mod:`mbcdr_pin.control.base`).
        tension_solver: the tension solver (default: ``auto``, min norm).
        coulomb_velocity: v_s of the friction model [rad/s].
    """

    name = "smc"

    def __init__(self, robot: CableRobot, reference: Any, gains: SMCGains | None = None, *,
                 switching: str = "sat", law: str = "corrected",
                 stretch_compensation: bool = True,
                 tension_solver: TensionSolver | None = None,
                 coulomb_velocity: float = COULOMB_VELOCITY) -> None:
        if switching not in SWITCHING:
            raise ConfigError(f"must be one of {SWITCHING}", key="controller.switching",
                              value=switching)
        if law not in LAWS:
            raise ConfigError(f"must be one of {LAWS}", key="controller.law", value=law)
        super().__init__(robot, reference, stretch_compensation=stretch_compensation,
                         tension_solver=tension_solver, coulomb_velocity=coulomb_velocity)
        m = self.m
        gains = gains if gains is not None else default_smc_gains(m)
        gains.check(m)
        self.gains = gains
        self.switching = switching
        self.law = law
        lam = np.asarray(gains.lam, float)
        self._lam = lam.copy()
        self._inv_phi = 1.0 / np.asarray(gains.phi, float)
        # tau = A @ [ddq_d, de, sw, s, tanh(dq/v_s), dq, T_d]: one product per tick.
        I = self.inertia
        sgn = 1.0 if law == "corrected" else -1.0
        A = np.zeros((m, 7 * m))
        A[:, 0:m] = np.diag(I)                                  # I ddq_d
        A[:, m:2 * m] = -sgn * np.diag(I * lam)                 # -/+ I lambda de
        A[:, 2 * m:3 * m] = -sgn * np.diag(I * gains.K)         # -/+ I K sw(s)
        A[:, 3 * m:4 * m] = -sgn * np.diag(I * gains.beta)      # -/+ I beta s
        A[:, 4 * m:5 * m] = np.diag(self.coulomb)               # + F_s tanh(dq / v_s)
        A[:, 5 * m:6 * m] = np.diag(self.viscous)               # + F_v dq       (eq. 11)
        A[:, 6 * m:] = -np.diag(self.r)                         # - R T_d
        self._A = A
        # the vector of A, and after it the recorded e, q_d, dq_d: one buffer that one
        # product fills (:meth:`_build_linear`)
        self._v = np.zeros(11 * m)
        v = self._v
        self._v_ddq, self._v_de, self._v_sw = v[:m], v[m:2 * m], v[2 * m:3 * m]
        self._v_s, self._v_tanh, self._v_dq = v[3 * m:4 * m], v[4 * m:5 * m], v[5 * m:6 * m]
        self._v_T = v[6 * m:7 * m]
        self._v_law = v[:7 * m]
        self.s = self._v_s                    # the recorded s is the law's s
        self.T_d = np.zeros(m)                # the tick's solve writes here
        self.ddq_d = self._v_ddq
        self.e, self.q_d, self.dq_d = v[7 * m:8 * m], v[8 * m:9 * m], v[9 * m:10 * m]
        self.dq_d_est = v[10 * m:]
        self._z_law = np.zeros(7 * m)
        self._C_law = self._pack_law(self._q_ref, self._dq_d_est_plan, self._ddq_d, self._dq_d)
        self._build_linear()

    def _build_linear(self) -> None:
        r"""The matrix L of the tick's linear part: with :math:`z = [q, \hat{\dot q}, T_d,
        q_{ref,k}, \hat{\dot q}_{d,k}, \ddot q_{d,k}, \dot q_{d,k}]`, :math:`L z` is the
        law's vector :math:`[\ddot q_d, \dot e, s/\varphi, s, \dot q/v_s, \dot q, T_d]`
        and the recorded :math:`[e, q_d, \dot q_d, \hat{\dot q}_d]`, with :math:`q_d = q_{ref} -
        T_d/(k r)` (stretch compensation, :mod:`mbcdr_pin.control.base`; without it
        :math:`q_d = q_{ref}`, eq. 7), :math:`e = q - q_d` (eq. 21),
        :math:`\dot e = \hat{\dot q} - \hat{\dot q}_d`, :math:`s = \dot e + \lambda e`
        (eq. 23)."""
        m = self.m
        Q, DQ, TD, QR, DQE, DDQ, DQD = range(7)
        ddq, de, sw, s_, th, dq, T, e, qd, dqd, dqe = range(11)
        L = np.zeros((11 * m, 7 * m))
        c = self._inv_kr if self.stretch_compensation else np.zeros(m)

        def put(row: int, col: int, coef: np.ndarray | float) -> None:
            blk = L[row * m:(row + 1) * m, col * m:(col + 1) * m]
            blk[np.diag_indices(m)] += np.broadcast_to(coef, (m,))

        one = np.ones(m)
        put(ddq, DDQ, one)
        put(de, DQ, one)
        put(de, DQE, -one)
        put(e, Q, one)
        put(e, QR, -one)
        put(e, TD, c)
        put(qd, QR, one)
        put(qd, TD, -c)
        put(dqd, DQD, one)
        put(dqe, DQE, one)
        L[s_ * m:(s_ + 1) * m] = L[de * m:(de + 1) * m] + self._lam[:, None] * L[e * m:(e + 1) * m]
        L[sw * m:(sw + 1) * m] = self._inv_phi[:, None] * L[s_ * m:(s_ + 1) * m]
        put(th, DQ, one * self._inv_vs)
        put(dq, DQ, one)
        put(T, TD, one)
        self._L_law = L
        self._tick = self._make_law_tick()

    _TABLES = (*Controller._TABLES, "_C_law")

    @staticmethod
    def _pack_law(q_ref: np.ndarray, dq_d_est: np.ndarray, ddq_d: np.ndarray,
              dq_d: np.ndarray) -> np.ndarray:
        """The per-tick inputs of L, one row per table row."""
        return np.hstack([q_ref, dq_d_est, ddq_d, dq_d])

    def match_rate_filter(self, dt: float, cutoff_hz: float | None) -> None:
        super().match_rate_filter(dt, cutoff_hz)
        P = self.period
        self._C_law[:P] = self._pack_law(self._q_ref[:P], self._dq_d_est_plan[:P],
                                     self._ddq_d[:P], self._dq_d[:P])

    def _window_rates(self, win: dict[str, np.ndarray], ticks: np.ndarray,
                      rates0: dict[str, np.ndarray]) -> None:
        super()._window_rates(win, ticks, rates0)
        win["_C_law"] = self._pack_law(win["_q_ref"], win["_dq_d_est_plan"], win["_ddq_d"],
                                   win["_dq_d"])

    def _tables_changed(self) -> None:
        self._tick = self._make_law_tick()

    def _make_law_tick(self) -> Any:
        """The tick as a closure over its buffers (an attribute lookup costs ~40 ns)."""
        solve_into, W, U, C = self.solver.solve_into, self._W, self._U, self._C_law
        T_d, z, L, v, A, tau = self.T_d, self._z_law, self._L_law, self._v, self._A, self.tau
        sw, th, s, law = self._v_sw, self._v_tanh, self._v_s, self._v_law
        sat = self.switching == "sat"
        concat, matmul = np.concatenate, np.matmul
        minimum, maximum, sign, tanh = np.minimum, np.maximum, np.sign, np.tanh
        win, P = self._win, self.period

        def tick(k: int, q_meas: np.ndarray, dq_est: np.ndarray) -> np.ndarray:
            a = win[0]
            k = k - a + P if a <= k < win[1] else k % P     # the tick's row (self.row)
            self.status = 0 if solve_into(W[k], U[k], T_d) else 1   # eq. (20), corrected
            concat((q_meas, dq_est, T_d, C[k]), out=z)
            matmul(L, z, out=v)                             # eqs. (21), (23), the ff
            if sat:
                minimum(sw, 1.0, out=sw)                    # item 8 of the corrections
                maximum(sw, -1.0, out=sw)
            else:
                sign(s, out=sw)                             # eq. (27), sign(0) = 0
            tanh(th, out=th)                                # eq. (11), smoothed sign
            return matmul(A, law, out=tau)                  # eqs. (25), (26), (28), (32)

        return tick

    def tick(self, k: int, t: float, q_meas: np.ndarray, dq_est: np.ndarray,
             T_meas: np.ndarray | None = None) -> np.ndarray:
        """tau = I_m (ddq_d - lambda de - K sw(s) - beta s) + f(dq) - R T_d (eq. 28 corr.).

        One tension solve, then one product gives every linear term (:meth:`_build_linear`)
        and a second the torque."""
        return self._tick(k, q_meas, dq_est)

    def describe(self) -> dict[str, Any]:
        d = super().describe()
        d.update({"switching": self.switching, "law": self.law,
                  "gains": self.gains.as_dict()})
        return d
