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
        self._v = np.zeros(7 * m)
        v = self._v
        self._v_ddq, self._v_de, self._v_sw = v[:m], v[m:2 * m], v[2 * m:3 * m]
        self._v_s, self._v_tanh, self._v_dq = v[3 * m:4 * m], v[4 * m:5 * m], v[5 * m:6 * m]
        self._v_T = v[6 * m:]
        self.s = self._v_s                    # the recorded s is the law's s
        self.T_d = self._v_T
        self.ddq_d = self._v_ddq

    def tick(self, k: int, t: float, q_meas: np.ndarray, dq_est: np.ndarray,
             T_meas: np.ndarray | None = None) -> np.ndarray:
        """tau = I_m (ddq_d - lambda de - K sw(s) - beta s) + f(dq) - R T_d (eq. 28 corr.)."""
        self._feedforward(k)                                # T_d, q_d, dq_d, ddq_d
        return self._law(q_meas, dq_est)

    def _law(self, q_meas: np.ndarray, dq_est: np.ndarray) -> np.ndarray:
        """The law of eq. (28) on the tick's q_d, dq_d_est and the vector's ddq_d and
        tension slots (:attr:`_v_ddq`, :attr:`_v_T`)."""
        e, de, s, sw = self.e, self._v_de, self._v_s, self._v_sw
        np.subtract(q_meas, self.q_d, out=e)                # eq. (21)
        np.subtract(dq_est, self.dq_d_est, out=de)
        np.multiply(e, self._lam, out=s)
        np.add(s, de, out=s)                                # eq. (23)
        if self.switching == "sat":
            np.multiply(s, self._inv_phi, out=sw)
            np.minimum(sw, 1.0, out=sw)                     # item 8 of the corrections: sat(s/phi)
            np.maximum(sw, -1.0, out=sw)
        else:
            np.sign(s, out=sw)                              # eq. (27), sign(0) = 0
        th = self._v_tanh                                   # eq. (11), smoothed sign
        np.multiply(dq_est, self._inv_vs, out=th)
        np.tanh(th, out=th)
        np.copyto(self._v_dq, dq_est)
        return np.matmul(self._A, self._v, out=self.tau)    # eqs. (25), (26), (28), (32)

    def describe(self) -> dict[str, Any]:
        d = super().describe()
        d.update({"switching": self.switching, "law": self.law,
                  "gains": self.gains.as_dict()})
        return d
