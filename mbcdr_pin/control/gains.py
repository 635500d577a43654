r"""Controller gains: the containers, and the default gains computed from the model.

:func:`model_gains` is the rule by which every model gets its default gains (the
derivation is in its docstring). YAML (``controller:``) and the command line override
single gains; those values arrive here validated (:mod:`mbcdr_pin.config.sections`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..exceptions import ConfigError

if TYPE_CHECKING:
    from ..model.robot import CableRobot

__all__ = ["PDGains", "SMCGains", "default_pd_gains", "default_smc_gains", "model_gains"]


def _frozen(a: Any) -> np.ndarray:
    out = np.array(a, dtype=float)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class SMCGains:
    r"""Sliding-mode gains, one value per winch (size m).

    Attributes:
        lam: :math:`\lambda` [1/s], slope of the sliding surface (> 0).
        K: switching gain [rad/s²] (> 0).
        beta: linear reaching gain :math:`\beta` [1/s] (>= 0).
        phi: boundary-layer width :math:`\varphi` [rad/s] (> 0; unused by ``sign``).
    """

    lam: np.ndarray
    K: np.ndarray
    beta: np.ndarray
    phi: np.ndarray

    #: YAML keys of the ``controller:`` section and the attribute each one sets.
    KEYS = {"lambda": "lam", "K": "K", "beta": "beta", "phi": "phi"}

    def __post_init__(self) -> None:
        for attr in ("lam", "K", "beta", "phi"):
            object.__setattr__(self, attr, _frozen(getattr(self, attr)))

    @classmethod
    def uniform(cls, m: int, *, lam: float = 40.0, K: float = 4000.0, beta: float = 10.0,
                phi: float = 6.0) -> SMCGains:
        """The same gains on every winch."""
        return cls(np.full(m, float(lam)), np.full(m, float(K)), np.full(m, float(beta)),
                   np.full(m, float(phi)))

    def with_values(self, values: Mapping[str, np.ndarray]) -> SMCGains:
        """A copy with the gains named by their YAML keys replaced (validated arrays)."""
        kw = {attr: values.get(yk, getattr(self, attr)) for yk, attr in self.KEYS.items()}
        return SMCGains(**kw)

    def check(self, m: int, key: str = "controller") -> None:
        """Raise ConfigError unless every gain has m finite entries of the right sign."""
        for yk, attr in self.KEYS.items():
            v = np.asarray(getattr(self, attr))
            if v.shape != (m,):
                raise ConfigError(f"expected {m} values (one per winch), got shape {v.shape}",
                                  key=f"{key}.{yk}", value=v.tolist())
            bad = ~np.isfinite(v) | ((v < 0) if yk == "beta" else (v <= 0))
            if np.any(bad):
                raise ConfigError("must be finite and " + (">= 0" if yk == "beta" else "> 0"),
                                  key=f"{key}.{yk}", value=v.tolist())

    def as_dict(self) -> dict[str, list[float]]:
        """JSON-ready gains, with the YAML key names."""
        return {yk: np.asarray(getattr(self, attr)).tolist() for yk, attr in self.KEYS.items()}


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

    def __post_init__(self) -> None:
        object.__setattr__(self, "kp", _frozen(self.kp))
        object.__setattr__(self, "kd", _frozen(self.kd))

    def with_values(self, values: Mapping[str, np.ndarray]) -> PDGains:
        """A copy with ``kp`` and/or ``kd`` replaced (validated arrays)."""
        return PDGains(values.get("kp", self.kp), values.get("kd", self.kd))

    def check(self, m: int, key: str = "controller") -> None:
        for yk in ("kp", "kd"):
            v = np.asarray(getattr(self, yk))
            if v.shape != (m,):
                raise ConfigError(f"expected {m} values (one per winch), got shape {v.shape}",
                                  key=f"{key}.{yk}", value=v.tolist())
            bad = ~np.isfinite(v) | ((v < 0) if yk == "kd" else (v <= 0))
            if np.any(bad):
                raise ConfigError("must be finite and " + (">= 0" if yk == "kd" else "> 0"),
                                  key=f"{key}.{yk}", value=v.tolist())

    def as_dict(self) -> dict[str, list[float]]:
        return {"kp": np.asarray(self.kp).tolist(), "kd": np.asarray(self.kd).tolist()}


def default_smc_gains(m: int, dt_control: float = 1e-3) -> SMCGains:
    r"""The fixed gains of the first release, for m winches: λ = 40 1/s, K = 4000 rad/s²,
    β = 10 1/s, :math:`\varphi = 1.5 K \Delta t` (6 rad/s at 1 kHz)."""
    K = 4000.0
    return SMCGains.uniform(m, lam=40.0, K=K, beta=10.0, phi=1.5 * K * dt_control)


def default_pd_gains(inertia: np.ndarray, omega: float = 150.0) -> PDGains:
    """Critically damped winch at ``omega`` [rad/s]: kp = I w², kd = 2 I w."""
    inertia = np.asarray(inertia, dtype=float)
    if not (math.isfinite(omega) and omega > 0):
        raise ConfigError("must be > 0 [rad/s]", key="omega", value=omega)
    return PDGains(inertia * omega**2, 2.0 * inertia * omega)


def model_gains(robot: CableRobot, dt_control: float = 1e-3) -> tuple[SMCGains, PDGains]:
    """The default SMC and PD gains of ``robot`` at the control period ``dt_control``."""
    m = robot.n_cables
    return default_smc_gains(m, dt_control), default_pd_gains(robot.winch.inertia)
