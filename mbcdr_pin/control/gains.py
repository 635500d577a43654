r"""Controller gains: the containers, and the default gains computed from the model.

:func:`model_gains` is the rule by which every model gets its default gains (the
derivation is in its docstring). YAML (``controller:``) and the command line override
single gains; those values arrive here validated (:mod:`mbcdr_pin.config.sections`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, ClassVar, TypeVar

import numpy as np
import scipy.linalg

from ..exceptions import ConfigError

if TYPE_CHECKING:
    from ..model.robot import CableRobot

__all__ = ["PDGains", "SMCGains", "ScalarSettings", "default_pd_gains", "default_smc_gains",
           "limb_modes", "model_gains", "reflected_quantities"]


_S = TypeVar("_S", bound="ScalarSettings")


class ScalarSettings:
    """What a frozen dataclass of scalar controller settings shares: ``KEYS`` maps each
    YAML key to its attribute; :meth:`with_values` replaces the ones given,
    :meth:`as_dict` lists them by key."""

    KEYS: ClassVar[dict[str, str]] = {}

    def with_values(self: _S, values: Mapping[str, Any]) -> _S:
        """A copy with the settings named by their YAML keys replaced."""
        return replace(self, **{a: float(values[k]) for k, a in self.KEYS.items()  # type: ignore[type-var]
                                if k in values})

    def as_dict(self) -> dict[str, float]:
        return {yk: float(getattr(self, a)) for yk, a in self.KEYS.items()}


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


def reflected_quantities(robot: CableRobot) -> dict[str, np.ndarray]:
    r"""The per-winch quantities of :func:`model_gains`, at the home posture (arrays of m).

    ``m_ref`` :math:`= 1/(J_c M^{-1} J_c^T)_{jj}` [kg], the limb's mass reflected along
    cable j (the mass a unit force along the cable accelerates); ``I_L`` :math:`= r^2
    m_{ref}` [kg m²], the same seen at the winch shaft; ``w_w`` :math:`= \sqrt{k r^2/I_m}`
    [rad/s], the winch ringing on its cable against a limb it cannot move; ``w_z``
    :math:`= \sqrt{k/m_{ref}}` [rad/s], the limb ringing on its cable against a held winch.
    """
    I_m = np.asarray(robot.winch.inertia, float)
    r = np.asarray(robot.winch.r, float)
    k = np.asarray(robot.stiffness, float)
    M = robot.mass_matrix(robot.home)
    J = robot.cable_jacobian(robot.home)
    inv_m = np.einsum("jn,nj->j", J, np.linalg.solve(M, J.T))   # (J M^-1 J^T)_jj [1/kg]
    m_ref = 1.0 / np.maximum(inv_m, 1e-300)
    return {"m_ref": m_ref, "I_L": r**2 * m_ref, "w_w": np.sqrt(k * r**2 / I_m),
            "w_z": np.sqrt(k / m_ref)}


def limb_modes(robot: CableRobot, theta: np.ndarray) -> np.ndarray:
    r"""The limb's natural frequencies on its cables, the winches held, at a posture [rad/s]
    (n, ascending).

    With every winch held, a small joint displacement :math:`\delta\theta` stretches the
    cables by :math:`J_c\,\delta\theta` and they pull back with :math:`J_c^T K J_c\,
    \delta\theta` (:math:`K = \mathrm{diag}(k)`): the modes solve the generalized
    eigenproblem :math:`J_c^T K J_c\, v = \omega^2 M v`. Unlike one cable's reflected
    mass (:func:`reflected_quantities`), they count every cable at once, as a winch error
    that stays kinematically compatible (:math:`e \propto J_c\,\delta\theta`) moves
    the limb.
    """
    k = np.asarray(robot.stiffness, float)
    J = robot.cable_jacobian(theta)
    w2 = scipy.linalg.eigh(J.T @ (k[:, None] * J), robot.mass_matrix(theta),
                           eigvals_only=True)
    return np.sqrt(np.maximum(w2, 0.0))


def model_gains(robot: CableRobot, dt_control: float = 1e-3) -> tuple[SMCGains, PDGains]:
    r"""The default SMC and PD gains of ``robot`` at the control period :math:`\Delta t`.

    Every winch gets the same gains, the worst case over the winches: inside the
    boundary layer every winch error then obeys the same linear dynamics, so an error
    that starts kinematically compatible (:math:`e(0) \propto J_c\,\delta\theta`) stays
    compatible and does not turn into internal force (slack or overload). With the
    quantities of :func:`reflected_quantities` and :func:`limb_modes`:

    * **Boundary layer**, :math:`\varphi = 1.5\,K\,\Delta t`: inside it the rate pole is
      :math:`K/\varphi = 1/(1.5\Delta t)`, 0.67 per tick, well inside the sampled loop's
      limit (2 per tick) with room for the hold and the rate filter; a layer thinner than
      :math:`K\Delta t` chatters between its edges.
    * **Surface**, :math:`\lambda = \min(\omega_{L,\min}/\sqrt 6,\ 1/(12\Delta t))`, with
      :math:`\omega_{L,\min}` the limb's lowest mode on its held cables at home
      (:func:`limb_modes`): on the surface the winch error decays as
      :math:`e^{-\lambda t}`, and a compatible error moves the limb along with it; the
      joint torque that accelerates the limb along that exponential is :math:`\lambda^2
      M\,\delta\theta`, against the cables' restoring torque :math:`J_c^T K J_c\,
      \delta\theta`: along the lowest mode a fraction :math:`(\lambda/\omega_L)^2` of it,
      kept at 1/6. The cap keeps the surface eight times slower than the rate pole (a
      light limb). (The rule used to take the heaviest mass reflected along one cable,
      :math:`\omega_z = \sqrt{k/m_{ref}}` of :func:`reflected_quantities`: the same on
      the shipped leg to 0.3 %, but it counts one cable alone, and a biarticular cable,
      whose pull moves the limb in a heavy direction, slowed every winch: on
      ``tests/models/leg5_routed`` λ fell from 39 to 22 1/s.)
    * **Switching gain**, :math:`K = \max(\min(K_\tau, K_T),\ 10 F_s/I_m)`: outside the
      layer each winch accelerates at about K whatever its error, so winches that reach
      their surface at different times move incompatibly, and the stretch turns the
      difference into up to about :math:`I_m K/r` of tension. (a) The motor must hold the
      largest admissible tension and still have the switching torque, with 20 % to
      spare: :math:`K_\tau = 0.8\,(\tau_{\max} - r\,t_{\max})/I_m`. (b) That authority
      must not carry a mid-range planned tension more than two thirds of the way to
      either bound: :math:`K_T = r\,(t_{\max} - t_{\min})/(3 I_m)`. The floor dominates the
      winch's own friction.
    * :math:`\beta` = 10 1/s, not scaled: it only has to be positive, and its torque
      :math:`I_m \beta s` grows with s (scaling it with :math:`\lambda` would grow the
      reaching torque as :math:`\lambda^2`).
    * **PD**, :math:`k_p = I_m\omega^2`, :math:`k_d = 2 I_m\omega`, :math:`\omega =
      \min(0.6\,\omega_{w,\min},\ 1/(3\Delta t))`: against an immobile limb the winch on
      its cable has stiffness :math:`k_p + k r^2` and damping :math:`k_d`, a damping ratio
      :math:`\omega/\sqrt{\omega^2 + \omega_w^2}` (0.51 at :math:`0.6\,\omega_w`); a lighter
      limb moves with the winch and only adds damping to that mode.

    On the shipped leg the rule gives the first release's hand-tuned gains (λ = 40 1/s,
    K = 4000 rad/s², PD at 150 rad/s) to within a fraction of a per cent; the figures
    of both are in the CHANGELOG. The limb's inertia enters through λ only.
    """
    q = reflected_quantities(robot)
    w = robot.winch
    I_m, r = np.asarray(w.inertia, float), np.asarray(w.r, float)
    w_limb = float(limb_modes(robot, robot.home)[0])
    cap = 1.0 / (12.0 * dt_control)
    # a direction no cable holds at home (w_limb 0: J_c^T K J_c singular) bounds nothing:
    # the layout's own checks refuse it (force closure); the cap stands for it here
    lam = min(w_limb / math.sqrt(6.0), cap) if w_limb > 0.0 else cap
    K_torque = 0.8 * (np.asarray(w.torque_max, float) - r * np.asarray(robot.t_max)) / I_m
    K_tension = r * (np.asarray(robot.t_max) - np.asarray(robot.t_min)) / (3.0 * I_m)
    K_friction = 10.0 * np.asarray(w.coulomb, float) / I_m
    K = float(max(np.min(np.minimum(K_torque, K_tension)), np.max(K_friction), 1e-9))
    smc = SMCGains.uniform(robot.n_cables, lam=lam, K=K, beta=10.0, phi=1.5 * K * dt_control)
    omega = min(0.6 * float(np.min(q["w_w"])), 1.0 / (3.0 * dt_control))
    return smc, PDGains(I_m * omega**2, 2.0 * I_m * omega)
