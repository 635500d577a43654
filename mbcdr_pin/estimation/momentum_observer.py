r"""The generalized-momentum observer: the joint torque the model does not explain.

De Luca's observer (De Luca & Mattone 2005; Haddadin, De Luca & Albu-Schäffer 2017,
``docs/patient.md``): with the generalized momentum :math:`p = M(\theta)\dot\theta`, the
chain's dynamics :math:`M\ddot\theta + C\dot\theta + g = \tau + \tau_{ext}` read
:math:`\dot p = \tau + C^T\dot\theta - g + \tau_{ext}` (since :math:`\dot M = C + C^T`),
and the residual

.. math::
    r(t) = K_O\Big(p(t) - \int_0^t \big(\tau + C^T\dot\theta - g + r\big)\,ds - p(0)\Big)

obeys :math:`\dot r = K_O(\tau_{ext} - r)`: a first-order filter, at the bandwidth
:math:`K_O` [1/s], of the torque the known torque τ leaves out. Here τ is what the
device knows: the cables' :math:`J_c(\hat\theta)^T T_{meas}` from the load cells plus the
passive moments the controller knows; τ_ext is then the patient's own torque (and any
model error). No acceleration is needed, only the state estimate.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from ..exceptions import ConfigError
from ..model.robot import CableRobot

__all__ = ["DEFAULT_OBSERVER_GAIN", "MomentumObserver"]

#: The default bandwidth K_O of the residual [1/s] (about 8 Hz: the gait's harmonics
#: that carry its torque pass, the encoders' quantisation is filtered).
DEFAULT_OBSERVER_GAIN = 50.0


class MomentumObserver:
    r"""The residual r of the generalized-momentum observer (module docs), sampled.

    Args:
        robot: the model (the observer works on its own clone).
        dt: the sample time [s].
        gain: :math:`K_O` [1/s] (> 0), the same on every joint.

    Attributes:
        r: the residual, the estimated external joint torque (n,) [N m] (a buffer).
    """

    def __init__(self, robot: CableRobot, dt: float, gain: float = DEFAULT_OBSERVER_GAIN
                 ) -> None:
        if not (np.isfinite(gain) and gain > 0):
            raise ConfigError("the observer gain must be > 0 [1/s]", key="observer_gain",
                              value=gain)
        self.robot = robot.clone()
        self.n = robot.n_dof
        self.dt = float(dt)
        self.gain = float(gain)
        self.r = np.zeros(self.n)
        self._integral = np.zeros(self.n)
        self._p0 = np.zeros(self.n)
        self._beta_prev: np.ndarray | None = None

    def _momentum_terms(self, theta: np.ndarray, dtheta: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
        """p = M dtheta and beta = g - C^T dtheta at the state."""
        model, data = self.robot.model, self.robot.data
        M = pin.crba(model, data, theta)
        M = np.triu(M) + np.triu(M, 1).T
        C = pin.computeCoriolisMatrix(model, data, theta, dtheta)
        g = pin.computeGeneralizedGravity(model, data, theta)
        return M @ dtheta, g - C.T @ dtheta

    def reset(self, theta: np.ndarray, dtheta: np.ndarray) -> None:
        """Start at the state (r = 0)."""
        p, _ = self._momentum_terms(np.asarray(theta, float), np.asarray(dtheta, float))
        self._p0[:] = p
        self._integral[:] = 0.0
        self.r[:] = 0.0
        self._beta_prev = None

    def update(self, theta: np.ndarray, dtheta: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """One sample: the state estimate and the known joint torque τ [N m]; returns
        :attr:`r`. The integral is the trapezoidal rule on τ - β, plus r (held)."""
        theta = np.asarray(theta, float)
        dtheta = np.asarray(dtheta, float)
        p, beta = self._momentum_terms(theta, dtheta)
        known = np.asarray(tau, float) - beta
        prev = known if self._beta_prev is None else self._beta_prev
        self._integral += 0.5 * self.dt * (known + prev) + self.dt * self.r
        self._beta_prev = known
        np.multiply(p - self._integral - self._p0, self.gain, out=self.r)
        return self.r

    def describe(self) -> dict[str, Any]:
        return {"kind": "generalized momentum", "gain_1_s": self.gain}
