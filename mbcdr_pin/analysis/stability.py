r"""Can the plant's fixed step resolve the model? The stiffest modes against ``dt_plant``.

Linearised about a posture with every cable taut, the chain and the winches are one
mechanical system in :math:`x = [\theta; q]`. With the stretch
:math:`\delta = \rho(\theta) - \rho_0 - R q`, :math:`d\delta = -B\,dx`,
:math:`B = [J_c \;\; R]`, the cable forces :math:`F = B^T T` give

.. math::
    \mathcal{M} = \begin{bmatrix} M(\theta) & 0 \\ 0 & I_m \end{bmatrix}, \qquad
    \mathcal{K} = B^T \mathrm{diag}(k) B, \qquad
    \mathcal{C} = B^T \mathrm{diag}(c) B +
                  \begin{bmatrix} 0 & 0 \\ 0 & F_s / v_s + F_v \end{bmatrix}

(the friction's smoothed sign contributes its slope :math:`F_s/v_s`; gravity and the
geometric stiffness of the pretension are soft next to the cables and are left out). The
eigenvalues :math:`s` of :math:`\dot z = [[0, I], [-\mathcal{M}^{-1}\mathcal{K},
-\mathcal{M}^{-1}\mathcal{C}]] z` are the cable-winch and cable-link modes. An explicit
fixed-step integrator is stable when :math:`h\,|s| \le \kappa` for every mode, with
:math:`\kappa` = 2 for velocity Verlet and semi-implicit Euler (:math:`\omega h < 2`
undamped; :math:`h c/m < 2` for a damper taken explicitly) and 2.78 for RK4. The check
uses :data:`SAFETY` of that bound, at several postures along the reference.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np

from ..model.robot import CableRobot
from ..model.winch import COULOMB_VELOCITY

__all__ = ["SAFETY", "STABILITY_LIMIT", "PlantStability", "mode_rates", "plant_stability"]

#: :math:`\kappa`, the bound of h |s| of each integrator.
STABILITY_LIMIT: Final = {"verlet": 2.0, "euler": 2.0, "rk4": 2.78}
#: The step is accepted up to this fraction of the bound [-].
SAFETY: Final = 0.8


def mode_rates(robot: CableRobot, theta: np.ndarray,
               coulomb_velocity: float = COULOMB_VELOCITY) -> np.ndarray:
    """The eigenvalues s of the linearised chain, cables and winches at ``theta`` (module
    docs), sorted by decreasing magnitude [1/s] (complex)."""
    n, m = robot.n_dof, robot.n_cables
    Jc = robot.cable_jacobian(theta)
    B = np.hstack([Jc, np.diag(robot.winch.r)])
    Mb = np.zeros((n + m, n + m))
    Mb[:n, :n] = robot.mass_matrix(theta)
    Mb[n:, n:] = np.diag(robot.winch.inertia)
    Kb = B.T @ (robot.stiffness[:, None] * B)
    Cb = B.T @ (robot.damping[:, None] * B)
    Cb[n:, n:] += np.diag(robot.winch.coulomb / coulomb_velocity + robot.winch.viscous)
    Minv = np.linalg.inv(Mb)
    A = np.zeros((2 * (n + m), 2 * (n + m)))
    A[:n + m, n + m:] = np.eye(n + m)
    A[n + m:, :n + m] = -Minv @ Kb
    A[n + m:, n + m:] = -Minv @ Cb
    s = np.linalg.eigvals(A)
    return s[np.argsort(-np.abs(s))]


@dataclass(frozen=True)
class PlantStability:
    """The verdict on a plant step.

    Attributes:
        ok: the step is within :data:`SAFETY` of the integrator's bound at every posture.
        fastest: the largest |s| found [1/s].
        frequency_hz: its frequency, Im(s) / 2 pi [Hz] (0 for a real, damped mode).
        h_max: the largest stable step, :data:`SAFETY` × bound / |s| [s].
        dt_plant: the step checked [s].
        integrator: the integrator checked.
    """

    ok: bool
    fastest: float
    frequency_hz: float
    h_max: float
    dt_plant: float
    integrator: str

    def message(self, dt_control: float) -> str:
        """One line: the fastest mode and the largest stable step that divides dt_control."""
        nsub = int(np.ceil(dt_control / self.h_max - 1e-9)) if self.h_max > 0 else 0
        advice = (f"use simulation.dt_plant <= {self.h_max:.3g} s, e.g. "
                  f"{dt_control / nsub:.3g} s (dt_control / {nsub})" if nsub > 0 and
                  np.isfinite(self.h_max) else "no step resolves it")
        kind = (f"{self.frequency_hz:.4g} Hz" if self.frequency_hz > 0 else
                f"a damped rate of {self.fastest:.4g} 1/s")
        return (f"the plant step {self.dt_plant:g} s cannot resolve the stiffest cable mode "
                f"({kind}; {self.integrator} needs h |s| <= {STABILITY_LIMIT[self.integrator]:g}"
                f"): {advice}")


def plant_stability(robot: CableRobot, thetas: np.ndarray, dt_plant: float,
                    integrator: str = "verlet") -> PlantStability:
    """Check ``dt_plant`` against the stiffest mode over the postures ``thetas`` (K, n)."""
    worst = 0j
    for th in np.atleast_2d(np.asarray(thetas, float)):
        s = mode_rates(robot, th)[0]
        if not np.isfinite(s) or abs(s) > abs(worst):
            worst = s
            if not np.isfinite(s):
                break
    fastest = float(abs(worst)) if np.isfinite(worst) else float("inf")
    bound = STABILITY_LIMIT[integrator]
    h_max = SAFETY * bound / fastest if fastest > 0 else float("inf")
    return PlantStability(ok=bool(dt_plant <= h_max), fastest=fastest,
                          frequency_hz=float(abs(np.imag(worst)) / (2 * np.pi))
                          if np.isfinite(worst) else 0.0,
                          h_max=h_max, dt_plant=float(dt_plant), integrator=integrator)
