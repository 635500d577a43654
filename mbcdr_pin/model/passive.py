r"""The passive joint moments τ_passive(θ, θ̇): end stops, joint damping, elastic terms.

Every driven joint i carries

* an **end stop** at each limit, a spring and damper in the form of OpenSim's
  ``CoordinateLimitForce`` (``docs/passive_joints.md``): beyond the upper stop
  :math:`\bar\theta_i` (the URDF limit plus ``offset``), with the penetration
  :math:`\delta = \theta_i - \bar\theta_i > 0` and the C2-continuous step
  :math:`s(u) = u^3(10 - 15u + 6u^2)` for :math:`u = \delta / w < 1` (1 beyond),

  .. math:: \tau_i = -s(\delta/w)\,(k\,\delta + c\,\dot\theta_i)

  (the lower stop mirrors it): zero inside the stops, the stiffness and the damping
  phased in over the transition width w, then a linear spring and damper;
* **viscous joint damping** :math:`-b_i\dot\theta_i` over the whole range;
* for the leg, the **elastic moments** of its passive structures
  (:mod:`~mbcdr_pin.model.leg_passive`), written generically as exponential terms
  :math:`\tau_i \mathrel{+}= a\exp(c_0 + c\cdot\theta)` and constants.

The stops' potential energy is :meth:`PassiveJoints.stop_energy`; the damping's power
:meth:`PassiveJoints.dissipation`. The plant always applies τ_passive (the physical
device); the planner and the controllers include it only when the cable file says they
know it (``joints_passive.known_to_controller``, :meth:`~mbcdr_pin.model.robot.
CableRobot.passive_torque`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any, Final

import numpy as np

from ..config.passive_section import PassiveJointsConfig

__all__ = ["DEFAULTS", "PACK_COLUMNS", "PassiveJoints", "build_passive_joints",
           "smooth_step"]

#: Defaults by joint kind (``docs/passive_joints.md`` gives their reasons): the stops'
#: stiffness [N m/rad or N/m], damping ratio [-], transition width [rad or m], offset
#: beyond the URDF limit [rad or m], and the viscous joint damping [N m s/rad or N s/m].
DEFAULTS: Final = {
    "revolute": {"stiffness": 1.0e4, "damping_ratio": 0.5, "transition": 0.01,
                 "offset": 0.0, "joint_damping": 0.0},
    "prismatic": {"stiffness": 1.0e5, "damping_ratio": 0.5, "transition": 0.001,
                  "offset": 0.0, "joint_damping": 0.0},
}

#: Per-joint columns of the packed array the compiled plant reads (:meth:`PassiveJoints.
#: packed`); the exponential terms follow as rows ``[joint, a, c0, slopes (n)]``.
PACK_COLUMNS: Final = ("lower", "upper", "k", "c", "width", "viscous", "bias", "unused")


def smooth_step(u: np.ndarray | float) -> np.ndarray:
    """The C2 step of the stops, :math:`u^3(10 - 15u + 6u^2)` on [0, 1], 0 below, 1 above."""
    x = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    return x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)


@dataclass(frozen=True, eq=False)
class PassiveJoints:
    """The passive joint moments of a chain of n joints (module docs).

    Attributes:
        lower, upper: where the stops begin (n,) [rad or m].
        stiffness: the stops' k (n,) [N m/rad or N/m] (0: no stop at that joint).
        damping: the stops' c (n,) [N m s/rad or N s/m].
        transition: the stops' transition width w (n,) [rad or m].
        viscous: the joint damping b (n,) [N m s/rad or N s/m].
        terms: the exponential terms (E, 3 + n): ``[joint, a [N m], c0, slopes [1/rad]]``.
        bias: constant moments (n,) [N m].
        known_to_controller: the planner and the controllers include these moments.
    """

    lower: np.ndarray
    upper: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    transition: np.ndarray
    viscous: np.ndarray
    terms: np.ndarray
    bias: np.ndarray
    known_to_controller: bool = True

    @property
    def n(self) -> int:
        return int(self.lower.size)

    def torque(self, theta: np.ndarray, dtheta: np.ndarray) -> np.ndarray:
        r"""τ_passive(θ, θ̇) (n,) [N m or N]: stops, joint damping, elastic terms."""
        th = np.asarray(theta, dtype=float)
        dth = np.asarray(dtheta, dtype=float)
        tau = self.bias - self.viscous * dth
        k, c, w = self.stiffness, self.damping, self.transition
        up = th - self.upper
        s = np.where(up > 0.0, smooth_step(up / w), 0.0)
        tau = tau - s * (k * up + c * dth)
        lo = self.lower - th
        s = np.where(lo > 0.0, smooth_step(lo / w), 0.0)
        tau = tau + s * (k * lo - c * dth)
        if self.terms.size:
            idx = self.terms[:, 0].astype(int)
            val = self.terms[:, 1] * np.exp(self.terms[:, 2] + self.terms[:, 3:] @ th)
            np.add.at(tau, idx, val)
        return tau

    def stop_energy(self, theta: np.ndarray) -> float:
        r"""The potential energy of the stops' springs [J]: per penetration δ,
        :math:`\int_0^\delta k\,s(x/w)\,x\,dx = k\delta^2 u^3(2 - \tfrac52 u +
        \tfrac67 u^2)` for :math:`u = \delta/w < 1`, :math:`k(\tfrac12\delta^2 -
        \tfrac17 w^2)` beyond."""
        th = np.asarray(theta, dtype=float)
        out = 0.0
        for d in (th - self.upper, self.lower - th):
            d = np.maximum(d, 0.0)
            u = d / self.transition
            inside = self.stiffness * d * d * u ** 3 * (2.0 - 2.5 * u + (6.0 / 7.0) * u * u)
            beyond = self.stiffness * (0.5 * d * d - self.transition ** 2 / 7.0)
            out += float(np.sum(np.where(u < 1.0, inside, beyond)))
        return out

    def dissipation(self, theta: np.ndarray, dtheta: np.ndarray) -> float:
        r"""The power the joint damping and the stops' dampers take out [W] (≥ 0):
        :math:`\sum_i (b_i + c_i s_i)\dot\theta_i^2`."""
        th = np.asarray(theta, dtype=float)
        dth = np.asarray(dtheta, dtype=float)
        s = np.zeros_like(th)
        for d in (th - self.upper, self.lower - th):
            s += np.where(d > 0.0, smooth_step(d / self.transition), 0.0)
        return float(np.sum((self.viscous + self.damping * s) * dth * dth))

    def packed(self) -> np.ndarray:
        """The array the compiled plant reads: n rows of :data:`PACK_COLUMNS`, then the
        exponential terms, ``max(8, 3 + n)`` columns."""
        n, E = self.n, self.terms.shape[0]
        out = np.zeros((n + E, max(len(PACK_COLUMNS), 3 + n)))
        out[:n, 0] = self.lower
        out[:n, 1] = self.upper
        out[:n, 2] = self.stiffness
        out[:n, 3] = self.damping
        out[:n, 4] = self.transition
        out[:n, 5] = self.viscous
        out[:n, 6] = self.bias
        out[n:, :3 + n] = self.terms
        return out

    def known(self, flag: bool) -> PassiveJoints:
        """The same moments, with ``known_to_controller = flag``."""
        return replace(self, known_to_controller=bool(flag))

    def describe(self) -> dict[str, Any]:
        """JSON-ready, for the provenance."""
        return {"lower": self.lower.tolist(), "upper": self.upper.tolist(),
                "stiffness": self.stiffness.tolist(), "damping": self.damping.tolist(),
                "transition": self.transition.tolist(), "viscous": self.viscous.tolist(),
                "elastic_terms": int(self.terms.shape[0]),
                "known_to_controller": self.known_to_controller}


def build_passive_joints(cfg: PassiveJointsConfig, joints: Sequence[str],
                         kinds: Sequence[str], lower: np.ndarray, upper: np.ndarray,
                         inertia: np.ndarray, roles: Mapping[str, str] | None = None
                         ) -> PassiveJoints:
    r"""The passive moments a cable file's ``joints_passive`` section describes.

    Args:
        cfg: the validated section.
        joints: the driven joints' names (n).
        kinds: ``"revolute"`` or ``"prismatic"`` per joint.
        lower, upper: the URDF limits (n,) [rad or m].
        inertia: each joint's effective inertia at home (n,) [kg m^2 or kg],
            :math:`1/(M^{-1})_{ii}`: the damping ratio's reference.
        roles: the leg roles; with them (and ``leg`` not false) the leg's elastic
            moments are added.
    """
    n = len(joints)
    vals = {name: np.zeros(n) for name in DEFAULTS["revolute"]}
    on = np.ones(n, dtype=bool)
    damping = np.zeros(n)
    for i, name in enumerate(joints):
        given = {**cfg.values, **cfg.joints.get(name, {})}
        for key, default in DEFAULTS[kinds[i]].items():
            vals[key][i] = float(given.get(key, default))
        on[i] = bool(given.get("end_stops", True))
        if "damping" in given and "damping_ratio" not in cfg.joints.get(name, {}):
            damping[i] = float(given["damping"])
        else:
            damping[i] = 2.0 * vals["damping_ratio"][i] * math.sqrt(
                vals["stiffness"][i] * float(inertia[i]))
    k = np.where(on, vals["stiffness"], 0.0)
    terms = np.zeros((0, 3 + n))
    bias = np.zeros(n)
    if roles and cfg.leg is not False:
        from .leg_passive import leg_passive_terms

        terms, bias = leg_passive_terms(roles, joints, 1.0 if cfg.leg_scale is None
                                        else cfg.leg_scale)
    return PassiveJoints(lower=np.asarray(lower, float) - vals["offset"],
                         upper=np.asarray(upper, float) + vals["offset"], stiffness=k,
                         damping=np.where(on, damping, 0.0), transition=vals["transition"],
                         viscous=vals["joint_damping"], terms=terms, bias=bias,
                         known_to_controller=cfg.known_to_controller)
