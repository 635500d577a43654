r"""A baseline: PD on the winch angles plus the same feedforward as the SMC.

.. math::
    \tau = I_m\ddot q_d + f(\dot q) - R T_d - K_p e - K_d \dot e,
    \qquad e = q - q_d

(eq. 10 with the sign decision of :mod:`mbcdr_pin.plant`; the feedforward, including
the stretch compensation, is :class:`~mbcdr_pin.control.base.Controller`'s). It shows
what the sliding-mode terms add on the same scenarios.

Default gains (:func:`default_pd_gains`): the winch alone, :math:`I_m\ddot e = -K_p e -
K_d\dot e`, critically damped at :math:`\omega` = 150 rad/s:
:math:`K_p = I_m\omega^2` (11.25 N m/rad at :math:`I_m` = 5e-4 kg m²) and
:math:`K_d = 2 I_m\omega` (0.15 N m s/rad), a textbook servo design. For comparison, the
SMC's linear part inside its boundary layer is :math:`K_p = I_m\lambda(K/\varphi+\beta)`
= 13.5 N m/rad, :math:`K_d = I_m(\lambda + K/\varphi + \beta)` = 0.36 N m s/rad at the
SMC defaults. Measured on the ``convergence`` case: this PD converges in 0.56 s with 119
slack ticks; a PD with the SMC's linear gains in 0.24 s, but saturating the motors
(10 N m) with 82 slack ticks; the SMC in 0.22 s with none (its switching term bounds the
reaching torque).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..config import check_mapping
from ..exceptions import ConfigError
from ..model import CableRobot
from ..plant import COULOMB_VELOCITY
from ..tension import TensionSolver
from .base import Controller
from .smc import _gain_vector

__all__ = ["PDController", "PDGains", "default_pd_gains"]


@dataclass(frozen=True)
class PDGains:
    """PD gains per winch (size m).

    Attributes:
        kp: stiffness [N m/rad] (> 0).
        kd: damping [N m s/rad] (>= 0).
    """

    kp: np.ndarray
    kd: np.ndarray

    KEYS = {"kp": "kp", "kd": "kd"}

    @classmethod
    def from_mapping(cls, raw: Mapping[str, Any] | None, *, m: int,
                     file: str | Path | None = None, key: str = "controller",
                     defaults: PDGains | None = None, ignore: Sequence[str] = ()) -> PDGains:
        """Validate ``kp``, ``kd`` (a number or m numbers) from a mapping.

        Raises:
            ConfigError: naming e.g. ``controller.kp``.
        """
        raw = check_mapping(raw, (*cls.KEYS, *ignore), file=file, key=key)
        base = defaults if defaults is not None else default_pd_gains(np.full(m, 5e-4))
        kp = _gain_vector(raw["kp"], m, f"{key}.kp", file, positive=True) if "kp" in raw \
            else base.kp
        kd = _gain_vector(raw["kd"], m, f"{key}.kd", file, positive=False) if "kd" in raw \
            else base.kd
        return cls(np.array(kp, float), np.array(kd, float))

    def check(self, m: int, key: str = "controller") -> None:
        for yk in ("kp", "kd"):
            v = np.asarray(getattr(self, yk))
            if v.shape != (m,):
                raise ConfigError(f"expected {m} values (one per winch), got shape {v.shape}",
                                  key=f"{key}.{yk}", value=v.tolist())

    def as_dict(self) -> dict[str, list[float]]:
        return {"kp": np.asarray(self.kp).tolist(), "kd": np.asarray(self.kd).tolist()}


def default_pd_gains(inertia: np.ndarray, omega: float = 150.0) -> PDGains:
    """Critically damped winch at ``omega`` [rad/s]: kp = I w², kd = 2 I w."""
    inertia = np.asarray(inertia, dtype=float)
    if not (math.isfinite(omega) and omega > 0):
        raise ConfigError("must be > 0 [rad/s]", key="omega", value=omega)
    return PDGains(inertia * omega**2, 2.0 * inertia * omega)


class PDController(Controller):
    """PD on the winch angles plus the SMC's feedforward (module docs).

    Args:
        robot, reference, stretch_compensation, tension_solver, coulomb_velocity: as for
            :class:`~mbcdr_pin.control.base.Controller`.
        gains: :class:`PDGains` (default :func:`default_pd_gains` of the robot's winches).
    """

    name = "pd"

    def __init__(self, robot: CableRobot, reference: Any, gains: PDGains | None = None, *,
                 stretch_compensation: bool = True,
                 tension_solver: TensionSolver | None = None,
                 coulomb_velocity: float = COULOMB_VELOCITY) -> None:
        super().__init__(robot, reference, stretch_compensation=stretch_compensation,
                         tension_solver=tension_solver, coulomb_velocity=coulomb_velocity)
        m = self.m
        gains = gains if gains is not None else default_pd_gains(self.inertia)
        gains.check(m)
        self.gains = gains
        # tau = A @ [ddq_d, e, de, f, T_d]
        A = np.zeros((m, 5 * m))
        A[:, :m] = np.diag(self.inertia)
        A[:, m:2 * m] = -np.diag(gains.kp)
        A[:, 2 * m:3 * m] = -np.diag(gains.kd)
        A[:, 3 * m:4 * m] = np.eye(m)
        A[:, 4 * m:] = -np.diag(self.r)
        self._A = A
        self._v = np.zeros(5 * m)
        v = self._v
        self.ddq_d, self.e, self._de = v[:m], v[m:2 * m], v[2 * m:3 * m]
        self._f, self.T_d = v[3 * m:4 * m], v[4 * m:]

    def tick(self, k: int, t: float, q_meas: np.ndarray, dq_est: np.ndarray) -> np.ndarray:
        """tau = I_m ddq_d + f(dq) - R T_d - kp e - kd de."""
        self._feedforward(k)
        np.subtract(q_meas, self.q_d, out=self.e)
        np.subtract(dq_est, self.dq_d_est, out=self._de)
        self.friction(dq_est, self._f)
        return np.matmul(self._A, self._v, out=self.tau)

    def describe(self) -> dict[str, Any]:
        d = super().describe()
        d["gains"] = self.gains.as_dict()
        return d
