r"""Joint-space impedance through the tension planner, closed around the load cells.

The joint torque asked for each tick is a virtual spring-damper around the reference
(``docs/patient.md``, "The impedance mode"; Hogan 1985),

.. math::
    U^\star = K(\theta_d - \hat\theta) + D(\dot\theta_d - \hat{\dot\theta})
    + \gamma_g\, g(\hat\theta) + \gamma_u U_d,

(K, D the same on every joint; :math:`U_d` the planned torque of the reference),
realised through the tension QP and the winch loop on the load cells of
:class:`~mbcdr_pin.control.torque_mode.TorqueModeController`: at K = D = γ = 0 the
tensions lie in the null space of :math:`J_c^T` (the cables taut, no net joint torque):
the mode is **transparent**. With the guidance σ > 0 the winches hold the cables at the
virtual posture :math:`\hat\theta + \sigma(\theta_d - \hat\theta)`.

**Assist as needed** (:class:`~mbcdr_pin.control.torque_mode.AssistAsNeeded`): with a
cyclic reference, at the end of each cycle c the stiffness of every joint adapts to the
cycle's RMS joint error :math:`e_c = \mathrm{rms}(\theta_d - \hat\theta)`,
:math:`K_{c+1} = f K_c + g\, e_c`. With f < 1 a patient who walks the reference is given
less and less guidance; one who does not keeps the stiffness at about g e / (1 - f).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..estimation.momentum_observer import DEFAULT_OBSERVER_GAIN
from ..exceptions import ConfigError
from ..model.robot import CableRobot
from ..model.winch import COULOMB_VELOCITY
from ..tension import TensionSolver
from .gains import PDGains, ScalarSettings
from .torque_mode import STIFFNESS_MAX, TorqueModeController

__all__ = ["STIFFNESS_MAX", "ImpedanceController", "ImpedanceGains", "default_damping"]


@dataclass(frozen=True)
class ImpedanceGains(ScalarSettings):
    """The virtual spring-damper and the supports (module docs).

    Attributes:
        stiffness: K [N m/rad or N/m], >= 0. damping: D [N m s/rad or N s/m], >= 0.
        gravity_support: γ_g [-] in [0, 1]. feedforward: γ_u [-] in [0, 1].
        guidance: σ [-] in [0, 1], the share of the way from the estimate to the
            reference at which the winches hold the cables (module docs, step 4).
        observer_gain: the momentum observer's K_O [1/s].
        aan_forgetting, aan_gain: the assist-as-needed rule's forgetting factor f [-] in
            [0, 1] and error gain g [N m/rad per rad] (module docs; g = 0 with f = 1:
            the stiffness stays as set).
    """

    stiffness: float = 0.0
    damping: float = 0.0
    gravity_support: float = 0.0
    feedforward: float = 0.0
    observer_gain: float = DEFAULT_OBSERVER_GAIN
    guidance: float = 0.0
    aan_forgetting: float = 1.0
    aan_gain: float = 0.0

    KEYS = {"stiffness": "stiffness", "damping": "damping", "guidance": "guidance",
            "aan_forgetting": "aan_forgetting", "aan_gain": "aan_gain",
            "gravity_support": "gravity_support", "feedforward": "feedforward",
            "observer_gain": "observer_gain"}

    def check(self) -> None:
        for yk, a in self.KEYS.items():
            v = getattr(self, a)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v >= 0):
                raise ConfigError("must be finite and >= 0", key=f"controller.{yk}", value=v)
        for yk in ("gravity_support", "feedforward", "guidance", "aan_forgetting"):
            if getattr(self, yk) > 1.0:
                raise ConfigError("must be in [0, 1]", key=f"controller.{yk}",
                                  value=getattr(self, yk))


def default_damping(robot: CableRobot, stiffness: float) -> float:
    r"""The damping that makes the impedance critically damped on the lightest joint:
    :math:`D = 2\sqrt{K I_{\min}}`, with :math:`I_{\min} = \min_i 1/(M^{-1})_{ii}` at
    home, the smallest inertia a joint shows with the others free [N m s/rad or N s/m].
    The heavier joints are then underdamped (ζ = √(I_min/I_i)) but damped: a stiffness
    alone, undamped, rings on the light distal joints within the sampled loop (on the
    shipped leg at 50 N m/rad its ankle reached 5 rad/s and the supervisor stopped it)."""
    if not stiffness > 0.0:
        return 0.0
    M = robot.mass_matrix(robot.home)
    inertia = 1.0 / np.diag(np.linalg.inv(M))
    return float(2.0 * np.sqrt(stiffness * float(np.min(inertia))))


class ImpedanceController(TorqueModeController):
    """Joint-space impedance through the tension QP, on the load cells (module docs).

    Args:
        robot: the controller's (nominal) model.
        reference: the reference sampled at the ticks.
        gains: :class:`ImpedanceGains`.
        winch: the winch loop's PD gains (:class:`~mbcdr_pin.control.gains.PDGains`).
        stretch_compensation, tension_solver, coulomb_velocity: as
            :class:`~mbcdr_pin.control.base.Controller`.

    Attributes:
        tau_int, tau_obs, observer: as :class:`~mbcdr_pin.control.torque_mode.
            TorqueModeController`.
        stiffness_now: the stiffness in force (n,) [N m/rad]: the set one, adapted cycle
            by cycle by the assist-as-needed rule.
    """

    name = "impedance"

    def __init__(self, robot: CableRobot, reference: Any, gains: ImpedanceGains,
                 winch: PDGains, *, stretch_compensation: bool = True,
                 tension_solver: TensionSolver | None = None,
                 coulomb_velocity: float = COULOMB_VELOCITY) -> None:
        gains.check()
        super().__init__(robot, reference, gains, winch,
                         np.full(robot.n_dof, float(gains.stiffness)),
                         stretch_compensation=stretch_compensation,
                         tension_solver=tension_solver, coulomb_velocity=coulomb_velocity)

    def guidance_torque(self, j: int, theta: np.ndarray, dtheta: np.ndarray,
                        own: CableRobot, out: np.ndarray) -> None:
        """K (θ_d − θ) + D (θ̇_d − θ̇) (module docs)."""
        np.multiply(self._theta_d[j] - theta, self.stiffness_now, out=out)
        out += self.gains.damping * (self._dtheta_d[j] - dtheta)

    def virtual_share(self) -> float:
        return float(self.gains.guidance)
