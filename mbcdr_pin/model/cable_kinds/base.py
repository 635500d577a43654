r"""A cable as a sequence of points: the exit point, the guides, the attachment.

Cable j runs through the points :math:`p_0 = A_j` (the winch exit, fixed in the world),
the guides :math:`p_1 .. p_{K-1}` and the attachment :math:`p_K = B_j`, each fixed on a
body of the chain (or in the world). Its length is the sum of its segments (eq. R1 of
``docs/routing.md``),

.. math:: \rho_j = \sum_{k=0}^{K-1} \|p_k - p_{k+1}\|,

and with :math:`\hat u_k = (p_k - p_{k+1}) / \|p_k - p_{k+1}\|` (toward the winch) and
the point Jacobians :math:`J_{p_k}` (Pinocchio's frame Jacobians, LOCAL_WORLD_ALIGNED,
linear part), its row of the cable Jacobian :math:`J_c = -\partial\rho/\partial\theta`
(eq. R2) is

.. math:: (J_c)_j = \sum_k \hat u_k^T (J_{p_{k+1}} - J_{p_k}).

A segment whose two points ride on one body keeps its length: it adds nothing to
:math:`J_c` (nor to :math:`\dot J_c\dot\theta`). One straight segment is eq. (2) and
eqs. (13)-(17).

A kind of cable is one file in this package that subclasses :class:`Cable` and
registers itself (:func:`register`); :func:`kind_for` picks the kind of a cable file's
entry.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pinocchio as pin

from ...config import CableConfig

__all__ = ["Cable", "CablePoint", "kind_for", "kinds", "register"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class CablePoint:
    """One point of a cable.

    Attributes:
        joint: the Pinocchio joint whose body carries the point (0: the world).
        frame: its operational frame in the robot's model (None: a fixed world point).
        local: the point in the joint's frame [m] (in the world when ``joint`` is 0 and
            ``frame`` is None).
        link: the link (or frame) named in the cable file, None for the winch exit.
        key: the cable file's key of the point, for messages.
    """

    joint: int
    frame: int | None
    local: np.ndarray
    link: str | None
    key: str


_KINDS: dict[str, type[Cable]] = {}


def register(cls: type[Cable]) -> type[Cable]:
    """Declare a kind of cable (a class decorator): its :attr:`Cable.kind` names it."""
    if cls.kind in _KINDS:
        raise ValueError(f"cable kind '{cls.kind}' is declared twice")
    _KINDS[cls.kind] = cls
    return cls


def kinds() -> dict[str, type[Cable]]:
    """The declared kinds of cable, by name."""
    return dict(_KINDS)


def kind_for(cfg: CableConfig) -> type[Cable]:
    """The kind of cable a cable file's entry describes (the first that accepts it)."""
    for cls in _KINDS.values():
        if cls.accepts(cfg):
            return cls
    raise ValueError(f"no cable kind accepts cable '{cfg.name}'")  # pragma: no cover


class Cable(ABC):
    """A cable through :attr:`points` (module docs), from the winch to its attachment.

    Args:
        name: the cable's name.
        points: its points, from the winch exit to the attachment (at least 2).
    """

    #: the kind's name (``straight``, ``routed``, ...)
    kind: ClassVar[str] = ""

    def __init__(self, name: str, points: tuple[CablePoint, ...]) -> None:
        if len(points) < 2:
            raise ValueError("a cable has at least two points")
        self.name = name
        self.points = points
        #: the segments (k, k + 1) whose ends ride on different bodies (the others keep
        #: their length)
        self.moving_segments = tuple(k for k in range(len(points) - 1)
                                     if points[k].joint != points[k + 1].joint)

    @classmethod
    @abstractmethod
    def accepts(cls, cfg: CableConfig) -> bool:
        """Whether this kind describes the cable file's entry ``cfg``."""

    @property
    def n_points(self) -> int:
        return len(self.points)

    @property
    def attachment(self) -> CablePoint:
        """The last point, B_j."""
        return self.points[-1]

    @property
    def joints(self) -> tuple[int, ...]:
        """The joints that carry the points (0: the world), in the points' order."""
        return tuple(p.joint for p in self.points)

    # ----------------------------------------------------------------------------------
    # Geometry, on a Data whose frame placements (and, for the rows, joint Jacobians) are
    # up to date
    # ----------------------------------------------------------------------------------
    def world_points(self, data: pin.Data, out: np.ndarray | None = None) -> np.ndarray:
        """The points in the world (K + 1, 3) [m]."""
        out = np.zeros((self.n_points, 3)) if out is None else out
        for k, p in enumerate(self.points):
            out[k] = p.local if p.frame is None else data.oMf[p.frame].translation
        return out

    def segments(self, data: pin.Data) -> tuple[np.ndarray, np.ndarray]:
        """Each segment's vector :math:`p_k - p_{k+1}` (K, 3) [m] and length (K,) [m]."""
        P = self.world_points(data)
        D = P[:-1] - P[1:]
        return D, np.sqrt(np.einsum("ij,ij->i", D, D))

    def segment_lengths(self, data: pin.Data) -> np.ndarray:
        """Each segment's length (K,) [m]."""
        return self.segments(data)[1]

    def length(self, data: pin.Data) -> float:
        """rho_j [m], eq. (R1)."""
        return float(np.sum(self.segments(data)[1]))

    def length_and_row(self, model: pin.Model, data: pin.Data, out: np.ndarray) -> float:
        """rho_j [m] (eq. R1), and the row (J_c)_j (n,) [m/rad] of eq. (R2) into ``out``;
        ``data`` after ``computeJointJacobians`` and ``updateFramePlacements``. Each
        point's frame Jacobian is taken once."""
        D, s = self.segments(data)
        out[:] = 0.0
        jac: dict[int, np.ndarray] = {}
        for k in self.moving_segments:
            u = D[k] / s[k]
            for i, sign in ((k + 1, 1.0), (k, -1.0)):
                pt = self.points[i]
                if pt.frame is None or pt.joint == 0:
                    continue                      # a point fixed in the world
                Jp = jac.get(i)
                if Jp is None:
                    Jp = jac[i] = pin.getFrameJacobian(model, data, pt.frame, _LWA)[:3]
                out += sign * (u @ Jp)
        return float(np.sum(s))

    def jacobian_row(self, model: pin.Model, data: pin.Data, out: np.ndarray) -> np.ndarray:
        """The row (J_c)_j (n,) [m/rad] of eq. (R2), into ``out`` (:meth:`length_and_row`)."""
        self.length_and_row(model, data, out)
        return out

    def jdot_dtheta(self, model: pin.Model, data: pin.Data) -> float:
        r""":math:`(\dot J_c\dot\theta)_j` [m/s^2] on ``data`` after
        ``forwardKinematics(q, v, 0)`` and ``updateFramePlacements``: minus
        :math:`\ddot\rho_j` at zero joint acceleration, with per segment
        :math:`d = p_k - p_{k+1}`, :math:`s = \|d\|`,
        :math:`\ddot s = \hat u\cdot\ddot d + (\|\dot d\|^2 - \dot s^2)/s`."""
        out = 0.0
        P = self.world_points(data)
        for k in self.moving_segments:
            a, b = self.points[k], self.points[k + 1]
            d = P[k] - P[k + 1]
            s = float(np.linalg.norm(d))
            u = d / s
            va, aa = _velocity_acceleration(model, data, a)
            vb, ab = _velocity_acceleration(model, data, b)
            dd = va - vb
            ds = float(u @ dd)
            out -= float(u @ (aa - ab)) + (float(dd @ dd) - ds * ds) / s
        return out


def _velocity_acceleration(model: pin.Model, data: pin.Data, p: CablePoint
                           ) -> tuple[np.ndarray, np.ndarray]:
    """A point's linear velocity and classical acceleration in the world [m/s, m/s^2]."""
    if p.frame is None or p.joint == 0:
        return np.zeros(3), np.zeros(3)
    v = pin.getFrameVelocity(model, data, p.frame, _LWA).linear
    a = pin.getFrameClassicalAcceleration(model, data, p.frame, _LWA).linear
    return v, a
