"""The winch model: cable length to motor angle, eqs. (3), (4) and (7)-(11).

Sign convention: a positive winch angle q pays cable out, so ``rho_free = rho0 + r q``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..config import CableConfig

#: Smoothing velocity v_s of the Coulomb friction's sign, tanh(dq / v_s) [rad/s]; the
#: plant and the controllers' friction model share it (see :mod:`mbcdr_pin.sim.plant`).
COULOMB_VELOCITY = 0.1


@dataclass(frozen=True)
class WinchModel:
    """The m winches as diagonal arrays (stored as vectors).

    Attributes:
        r: cable paid out per radian [m/rad], eq. (4) corrected (R = diag(r)).
        rho0: cable length at q = 0 [m] (the cable lengths at the home posture).
        inertia: I_m [kg m^2].
        coulomb: F_s [N m].
        viscous: F_v [N m s/rad].
        torque_max: motor torque limit [N m].
        brake: (m,) bool, a fail-safe brake engages when the motor loses power.
        brake_torque: the brakes' holding and slipping torque [N m] (0 without one).
        engage_time: from the power loss to the brake's engagement [s].
    """

    r: np.ndarray
    rho0: np.ndarray
    inertia: np.ndarray
    coulomb: np.ndarray
    viscous: np.ndarray
    torque_max: np.ndarray
    brake: np.ndarray | None = None
    brake_torque: np.ndarray | None = None
    engage_time: np.ndarray | None = None

    @classmethod
    def from_cables(cls, cables: Sequence[CableConfig], rho0: np.ndarray) -> WinchModel:
        def col(attr: str) -> np.ndarray:
            return np.array([getattr(c.winch, attr) for c in cables], dtype=float)

        brake = np.array([c.winch.brake == "fail-safe" for c in cables], dtype=bool)
        # the default brake torque holds the cable up to its t_max, and slips above
        torque = np.array([0.0 if not b else (c.winch.brake_torque if c.winch.brake_torque
                                              is not None else c.t_max * c.winch.r)
                           for b, c in zip(brake, cables, strict=True)], dtype=float)
        return cls(r=np.array([c.winch.r for c in cables]), rho0=np.asarray(rho0, float).copy(),
                   inertia=col("inertia"), coulomb=col("coulomb"), viscous=col("viscous"),
                   torque_max=col("torque_max"), brake=brake, brake_torque=torque,
                   engage_time=col("engage_time"))

    @property
    def R(self) -> np.ndarray:
        """R = diag(r_j) [m/rad]."""
        return np.diag(self.r)

    def angles(self, rho: np.ndarray) -> np.ndarray:
        """Eq. (7): q = R^-1 (rho - rho0) [rad]."""
        return (rho - self.rho0) / self.r

    def rates(self, drho: np.ndarray) -> np.ndarray:
        """Eq. (8): dq = R^-1 drho [rad/s]."""
        return drho / self.r

    def accelerations(self, ddrho: np.ndarray) -> np.ndarray:
        """Eq. (9): ddq = R^-1 ddrho [rad/s^2]."""
        return ddrho / self.r

    def paid_out(self, q: np.ndarray) -> np.ndarray:
        """Eq. (3): rho_free = rho0 + R q, the cable paid out by the winch [m]."""
        return self.rho0 + self.r * q

    def friction(self, dq: np.ndarray, sign: np.ndarray | None = None) -> np.ndarray:
        r"""Eq. (11): :math:`f(\dot q) = F_s \,\mathrm{sign}(\dot q) + F_v \dot q` [N m].

        Args:
            dq: winch rates [rad/s].
            sign: optional replacement of sign(dq) (a smoothed sign for the plant).
        """
        s = np.sign(dq) if sign is None else sign
        return self.coulomb * s + self.viscous * dq
