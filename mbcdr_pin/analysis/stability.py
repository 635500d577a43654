r"""Can the plant's fixed step resolve the model? The integrator on the linearised plant.

Linearised about a posture with every cable taut, the chain and the winches are one
mechanical system in :math:`x = [\theta; q]`. With the stretch
:math:`\delta = \rho(\theta) - \rho_0 - R q`, :math:`d\delta = -B\,dx`,
:math:`B = [J_c \;\; R]`, the cable forces :math:`F = B^T T` give

.. math::
    \mathcal{M}\ddot x + \mathcal{C}\dot x + \mathcal{K} x = 0, \quad
    \mathcal{M} = \begin{bmatrix} M(\theta) & 0 \\ 0 & I_m \end{bmatrix}, \quad
    \mathcal{K} = B^T \mathrm{diag}(k) B, \quad
    \mathcal{C} = B^T \mathrm{diag}(c) B +
                  \begin{bmatrix} 0 & 0 \\ 0 & F_s / v_s + F_v \end{bmatrix}

(the friction's smoothed sign contributes its slope :math:`F_s/v_s`; gravity and the
geometric stiffness of the pretension are soft next to the cables and are left out).

One step of the plant's integrator on this linear system is a linear map
:math:`z_{k+1} = G(h)\, z_k` (:func:`step_matrix`: velocity Verlet with the damping taken
at the predicted velocity and the acceleration carried over, state :math:`[x, v, a]`;
semi-implicit Euler; RK4). The step h is stable when the spectral radius of
:math:`G(h)` is at most 1. The largest stable step is found by bisection, at several
postures along the reference, and a step is accepted up to :data:`SAFETY` of it. This is
exact for the linearised plant, for each integrator as implemented, damping included (a
light limb on stiff, damped cables is the demanding case: its damping rate, not its
frequency, limits the explicit step).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np

from ..model.robot import CableRobot
from ..model.winch import COULOMB_VELOCITY

__all__ = ["SAFETY", "PlantStability", "largest_stable_step", "linearised_plant",
           "plant_stability", "step_matrix"]

#: A step is accepted up to this fraction of the largest stable one [-].
SAFETY: Final = 0.8
_RHO_TOL: Final = 1e-9


def linearised_plant(robot: CableRobot, theta: np.ndarray,
                     coulomb_velocity: float = COULOMB_VELOCITY
                     ) -> tuple[np.ndarray, np.ndarray]:
    """:math:`(\\mathcal{M}^{-1}\\mathcal{K}, \\mathcal{M}^{-1}\\mathcal{C})` at ``theta``
    (module docs), each (n + m, n + m)."""
    n, m = robot.n_dof, robot.n_cables
    B = np.hstack([robot.cable_jacobian(theta), np.diag(robot.winch.r)])
    Mb = np.zeros((n + m, n + m))
    Mb[:n, :n] = robot.mass_matrix(theta)
    Mb[n:, n:] = np.diag(robot.winch.inertia)
    Kb = B.T @ (robot.stiffness[:, None] * B)
    Cb = B.T @ (robot.damping[:, None] * B)
    Cb[n:, n:] += np.diag(robot.winch.coulomb / coulomb_velocity + robot.winch.viscous)
    return np.linalg.solve(Mb, Kb), np.linalg.solve(Mb, Cb)


def step_matrix(h: float, Ak: np.ndarray, Ac: np.ndarray, integrator: str) -> np.ndarray:
    """One step of ``integrator`` on :math:`\\ddot x = -A_k x - A_c \\dot x` as a matrix."""
    N = Ak.shape[0]
    eye = np.eye(N)
    if integrator == "verlet":
        # x1 = x + h v + h^2/2 a;  a1 = -Ak x1 - Ac (v + h a);  v1 = v + h/2 (a + a1)
        a_x = -Ak
        a_v = -h * Ak - Ac
        a_a = -0.5 * h * h * Ak - h * Ac
        G = np.zeros((3 * N, 3 * N))
        G[:N, :N], G[:N, N:2 * N], G[:N, 2 * N:] = eye, h * eye, 0.5 * h * h * eye
        G[2 * N:, :N], G[2 * N:, N:2 * N], G[2 * N:, 2 * N:] = a_x, a_v, a_a
        G[N:2 * N, :N] = 0.5 * h * a_x
        G[N:2 * N, N:2 * N] = eye + 0.5 * h * a_v
        G[N:2 * N, 2 * N:] = 0.5 * h * eye + 0.5 * h * a_a
        return G
    A = np.block([[np.zeros((N, N)), eye], [-Ak, -Ac]])
    if integrator == "euler":  # v1 = v + h a(x, v); x1 = x + h v1
        v1 = np.hstack([-h * Ak, eye - h * Ac])
        x1 = np.hstack([eye, np.zeros((N, N))]) + h * v1
        return np.vstack([x1, v1])
    if integrator == "rk4":
        hA = h * A
        P = np.eye(2 * N)
        G = np.eye(2 * N)
        for k in range(1, 5):
            P = P @ hA / k
            G = G + P
        return G
    raise ValueError(f"unknown integrator {integrator!r}")


def _stable(h: float, Ak: np.ndarray, Ac: np.ndarray, integrator: str) -> bool:
    rho = float(np.max(np.abs(np.linalg.eigvals(step_matrix(h, Ak, Ac, integrator)))))
    return rho <= 1.0 + _RHO_TOL


def largest_stable_step(Ak: np.ndarray, Ac: np.ndarray, integrator: str) -> float:
    """The largest h [s] with a spectral radius of :func:`step_matrix` at most 1."""
    rate = float(np.max(np.abs(np.linalg.eigvals(np.block(
        [[np.zeros_like(Ak), np.eye(len(Ak))], [-Ak, -Ac]])))))
    if not np.isfinite(rate):
        return 0.0
    if rate <= 0.0:
        return float("inf")
    lo, hi = 0.0, 4.0 / rate
    while _stable(hi, Ak, Ac, integrator) and hi < 1e3:
        lo, hi = hi, 2.0 * hi
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        if _stable(mid, Ak, Ac, integrator):
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-4 * hi:
            break
    return lo


@dataclass(frozen=True)
class PlantStability:
    """The verdict on a plant step.

    Attributes:
        ok: the step is at most :data:`SAFETY` of the largest stable step everywhere.
        h_stable: the largest stable step at the worst posture [s].
        h_max: the largest accepted step, :data:`SAFETY` × ``h_stable`` [s].
        frequency_hz: the highest mode frequency at that posture [Hz].
        dt_plant: the step checked [s].
        integrator: the integrator checked.
    """

    ok: bool
    h_stable: float
    h_max: float
    frequency_hz: float
    dt_plant: float
    integrator: str

    def divisor_step(self, dt_control: float) -> float | None:
        """The largest accepted step that divides ``dt_control`` (None if none does)."""
        if not (self.h_max > 0 and np.isfinite(self.h_max)):
            return None if not self.h_max > 0 else dt_control
        nsub = int(np.ceil(dt_control / self.h_max - 1e-9))
        return dt_control / max(nsub, 1)

    def message(self, dt_control: float) -> str:
        """One line: why the step fails and the largest stable one that divides dt_control."""
        step = self.divisor_step(dt_control)
        advice = (f"use dt_plant <= {self.h_max:.3g} s, e.g. {step:.3g} s = dt_control / "
                  f"{round(dt_control / step)}" if step is not None else
                  "no step resolves it (check the masses and the cable stiffness and damping)")
        return (f"the plant step {self.dt_plant:g} s is not stable with {self.integrator} on "
                f"this model (stiffest cable mode {self.frequency_hz:.4g} Hz, largest stable "
                f"step {self.h_stable:.3g} s): {advice}")


def plant_stability(robot: CableRobot, thetas: np.ndarray, dt_plant: float,
                    integrator: str = "verlet") -> PlantStability:
    """Check ``dt_plant`` for ``integrator`` at the postures ``thetas`` (K, n)."""
    worst, freq = float("inf"), 0.0
    for th in np.atleast_2d(np.asarray(thetas, float)):
        Ak, Ac = linearised_plant(robot, th)
        h = largest_stable_step(Ak, Ac, integrator) if np.all(np.isfinite(Ak)) and \
            np.all(np.isfinite(Ac)) else 0.0
        if h < worst:
            worst = h
            ev = np.linalg.eigvals(Ak) if np.all(np.isfinite(Ak)) else np.array([np.inf])
            freq = float(np.sqrt(np.max(np.abs(ev))) / (2 * np.pi))
    h_max = SAFETY * worst
    return PlantStability(ok=bool(dt_plant <= h_max), h_stable=worst, h_max=h_max,
                          frequency_hz=freq, dt_plant=float(dt_plant), integrator=integrator)
