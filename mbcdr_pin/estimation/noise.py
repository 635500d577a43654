r"""The sensors' noise models, from their settings, and the estimator's gain they give.

The settings are the cable file's (``simulation.encoder``, ``simulation.load_cell``) or a
scenario's preset (:mod:`mbcdr_pin.sim.scenario_kinds`); :func:`~mbcdr_pin.sim.loop.
simulate` passes them to the controller (:meth:`~mbcdr_pin.control.base.Controller.
match_sensors`).

**Encoders.** A reading is the angle plus Gaussian noise of ``noise_std``, quantised to
counts of :math:`\Delta = 2\pi/\text{resolution}` (:class:`~mbcdr_pin.sim.sensors.
Encoder`): with the noise dithering the quantiser, its error is white with variance

.. math:: \sigma_q^2 = \sigma_{noise}^2 + \Delta^2/12.

**Load cells.** A reading is the tension plus Gaussian noise of ``noise_std``
:math:`\sigma_T` (and, with a resolution, :math:`+\,\Delta_T^2/12`), white.

**Lengths.** The forward kinematics places the chain on the lengths
:math:`\rho^\star = \rho_0 + r q + \delta` (:mod:`mbcdr_pin.estimation.forward_kinematics`),
:math:`\delta` the load cell's reading over k through the cable's lag,
:math:`\delta_k = a\,\delta_{k-1} + c_0 u_k + c_1 u_{k-1}`, :math:`u = T/k`. Its
stationary variance for white u of variance :math:`s^2` is
:math:`s^2 (c_0^2 + c_1^2 + 2 a c_0 c_1)/(1 - a^2)`, so each length's error has

.. math:: \sigma_\rho^2 = r^2\sigma_q^2 + \frac{c_0^2 + c_1^2 + 2 a c_0 c_1}{1 - a^2}
          \frac{\sigma_T^2}{k^2}.

**Posture.** The least-squares posture :math:`\hat\theta = J_c^{+}(\ldots)` then has the
covariance :math:`R = J_c^{+}\Sigma_\rho J_c^{+T}` (n x n), the measurement noise of
the Kalman filter below.

**Dynamics.** The joint acceleration the measured tensions give,
:math:`a = M^{-1}(W T_{meas} + \tau_p - N)` (eqs. 12, 16), has the load cells' noise
:math:`M^{-1}W\,\Sigma_T\,W^T M^{-T}`, plus what the model does not know: a share
:data:`MODEL_SHARE` of the gravity's acceleration :math:`M^{-1}g(\theta)` per joint (the
mass uncertainty the controller is tested against, :mod:`~mbcdr_pin.sim.scenario_kinds.
mass_mismatch`), as independent white noise.

**The filter.** The state :math:`x = [\theta, \dot\theta]` is predicted through the
dynamics and corrected by the posture:

.. math::
    x^- = F x + B a, \quad F = \begin{bmatrix} I & \Delta t I \\ 0 & I \end{bmatrix},
    \quad B = \begin{bmatrix} \Delta t^2/2\, I \\ \Delta t\, I \end{bmatrix}, \qquad
    x = x^- + K(\hat\theta_{FK} - \theta^-),

with the steady-state Kalman gain K of :math:`Q = B\Sigma_a B^T`, R and :math:`H = [I\ 0]`
(the discrete algebraic Riccati equation), evaluated at the reference's start. Its
posterior covariance P is what :meth:`KalmanGain.describe` records.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Final

import numpy as np
import scipy.linalg

__all__ = ["MODEL_SHARE", "KalmanGain", "SensorNoise", "kalman_gain"]

#: The share of the gravity's joint acceleration the dynamics are trusted to.
MODEL_SHARE: Final = 0.2


@dataclass(frozen=True)
class SensorNoise:
    """The sensors' settings that set the noise (module docs).

    Attributes:
        encoder_step: one count [rad], or None (no quantisation).
        encoder_std: the encoders' Gaussian noise [rad].
        load_cell_std: the load cells' Gaussian noise [N].
        load_cell_step: the load cells' resolution [N], or None.
    """

    encoder_step: float | None = None
    encoder_std: float = 0.0
    load_cell_std: float = 0.0
    load_cell_step: float | None = None

    @property
    def encoder_var(self) -> float:
        """:math:`\\sigma_q^2` [rad²]."""
        q = 0.0 if self.encoder_step is None else self.encoder_step ** 2 / 12.0
        return self.encoder_std ** 2 + q

    @property
    def load_cell_var(self) -> float:
        """:math:`\\sigma_T^2` [N²]."""
        q = 0.0 if self.load_cell_step is None else self.load_cell_step ** 2 / 12.0
        return self.load_cell_std ** 2 + q

    @property
    def ideal(self) -> bool:
        return self.encoder_var == 0.0 and self.load_cell_var == 0.0

    def length_std(self, r: np.ndarray, k: np.ndarray, c: np.ndarray,
                   dt: float) -> np.ndarray:
        """:math:`\\sigma_\\rho` per cable [m] (module docs, "Lengths")."""
        r, k, c = (np.asarray(v, float) for v in (r, k, c))
        tau = c / k
        pos = tau > 0.0
        a = np.where(pos, np.exp(-dt / np.where(pos, tau, 1.0)), 0.0)
        b = np.where(pos, np.where(pos, tau, 0.0) * (1.0 - a) / dt, 0.0)
        c0, c1 = 1.0 - b, b - a
        gain = (c0 * c0 + c1 * c1 + 2.0 * a * c0 * c1) / (1.0 - a * a)
        return np.sqrt(r * r * self.encoder_var + gain * self.load_cell_var / (k * k))

    def describe(self) -> dict[str, Any]:
        return {"encoder_std_rad": math.sqrt(self.encoder_var),
                "load_cell_std_n": math.sqrt(self.load_cell_var)}


@dataclass(frozen=True)
class KalmanGain:
    """The steady-state filter (module docs): gain K (2n, n), posterior covariance P
    (2n, 2n), and the noises it was built from."""

    K: np.ndarray
    P: np.ndarray
    R: np.ndarray
    Q_accel: np.ndarray
    length_std: np.ndarray

    def describe(self) -> dict[str, Any]:
        n = self.R.shape[0]
        return {"kind": "kalman", "gain": self.K.tolist(), "covariance": self.P.tolist(),
                "theta_std": np.sqrt(np.diag(self.P)[:n]).tolist(),
                "dtheta_std": np.sqrt(np.diag(self.P)[n:]).tolist(),
                "posture_noise_std": np.sqrt(np.diag(self.R)).tolist(),
                "accel_noise_std": np.sqrt(np.diag(self.Q_accel)).tolist(),
                "length_std_m": self.length_std.tolist(), "model_share": MODEL_SHARE}


def kalman_gain(noise: SensorNoise, *, dt: float, pinv: np.ndarray, accel_map: np.ndarray,
                gravity_accel: np.ndarray, r: np.ndarray, k: np.ndarray,
                c: np.ndarray) -> KalmanGain:
    """The steady-state gain at one posture (module docs).

    Args:
        noise: the sensors' settings.
        dt: the sample time [s].
        pinv: :math:`J_c^{+}` (n, m) at the posture.
        accel_map: :math:`M^{-1}W` (n, m) at the posture.
        gravity_accel: :math:`M^{-1}g` (n,) at the posture.
        r, k, c: drum rates [m/rad], cable stiffness [N/m] and damping [N s/m] (m,).
    """
    n = pinv.shape[0]
    s_rho = noise.length_std(r, k, c, dt)
    R = pinv @ np.diag(s_rho ** 2) @ pinv.T
    Sa = noise.load_cell_var * accel_map @ accel_map.T \
        + np.diag((MODEL_SHARE * np.asarray(gravity_accel, float)) ** 2)
    eye, zero = np.eye(n), np.zeros((n, n))
    F = np.block([[eye, dt * eye], [zero, eye]])
    B = np.vstack([0.5 * dt * dt * eye, dt * eye])
    H = np.hstack([eye, zero])
    Q = B @ Sa @ B.T
    # a floor of 1e-15 relative keeps the Riccati equation regular (Q has rank n)
    scale = max(float(np.max(np.abs(Q))), float(np.max(np.abs(R))), 1e-30)
    Qr = Q + 1e-15 * scale * np.eye(2 * n)
    Rr = R + 1e-15 * scale * np.eye(n)
    P_prior = scipy.linalg.solve_discrete_are(F.T, H.T, Qr, Rr)
    S = H @ P_prior @ H.T + Rr
    K = np.linalg.solve(S.T, (P_prior @ H.T).T).T
    P = (np.eye(2 * n) - K @ H) @ P_prior
    return KalmanGain(K, 0.5 * (P + P.T), R, Sa, s_rho)

