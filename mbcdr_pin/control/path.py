r"""Path control: a tunnel around the end effector's path, through the tension planner.

After the Lokomat's path control (Duschau-Wicke et al. 2010) and C-ALEX's force field at
the ankle (Jin, Cui & Agrawal 2015): the robot leaves the limb free inside a tunnel of
half-width w around the path of the end effector, pushes it back only beyond that width,
and may add a constant support along the path (``docs/patient.md``, "The path mode").

**The path** is the reference's end-effector positions :math:`p_d(t)` over the task
(the cable file's ``end_effector`` frame; the leg's ankle): a closed polyline through
one period of a cyclic reference, an open one otherwise (:class:`Tunnel`).

**The distance** is the 3-D distance d from the end effector p to the nearest point c of
that polyline (on a planar chain the end effector and the path lie in the plane of
motion, so it is the in-plane distance; on a chain that is not planar it is still
defined). With :math:`\hat n = (p - c)/d` the outward normal and :math:`\hat t` the
path's unit tangent at c (the direction the reference moves in),

.. math::
    F = -\max\!\big(0,\ k (d - w) + b\, \dot p\cdot\hat n\big)\,\hat n\ [d > w]
        \;+\; s\,\hat t,

a spring-damper on the normal component beyond the width that only pushes toward the
path (a wall never pulls), plus the support s along it. The joint torque is
:math:`U = J_v(\hat\theta)^T F` (:math:`J_v` the frame Jacobian's translational rows in
LOCAL_WORLD_ALIGNED axes, Pinocchio), plus the supports of
:class:`~mbcdr_pin.control.torque_mode.TorqueModeController` (a share of gravity and of
the reference's torque), realised through the tension QP on the load cells as the
impedance mode does. Inside the tunnel without supports the mode is transparent.

**Assist as needed** adapts the wall's stiffness k cycle by cycle,
:math:`k_{c+1} = f k_c + g\, e_c`, with :math:`e_c` the cycle's RMS of
:math:`\max(0, d - w)`, the estimate's excursion beyond the tunnel [m].
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Final

import numpy as np
import pinocchio as pin

from ..estimation.momentum_observer import DEFAULT_OBSERVER_GAIN
from ..exceptions import ConfigError
from ..model.robot import CableRobot
from ..model.winch import COULOMB_VELOCITY
from ..tension import TensionSolver
from .gains import PDGains, ScalarSettings
from .torque_mode import TorqueModeController

__all__ = ["PATH_POINTS_MAX", "PathController", "PathGains", "Tunnel", "path_points"]

#: The most points the sampled path keeps (the reference's rows, thinned evenly): on the
#: shipped gait, 500 points of a foot path about a metre and a half long are 3 mm apart.
PATH_POINTS_MAX: Final = 500
#: Consecutive path points closer than this are one point [m].
_SAME_POINT: Final = 1e-9


class Tunnel:
    r"""The nearest point of a polyline in space (module docs).

    Args:
        points: (N, 3) the path's points in order [m].
        closed: the last point joins the first (a cyclic task).
    """

    def __init__(self, points: np.ndarray, closed: bool) -> None:
        pts = np.array(points, dtype=float).reshape(-1, 3)
        if pts.shape[0] < 1 or not np.all(np.isfinite(pts)):
            raise ConfigError("the path needs finite points", key="end_effector")
        keep = np.ones(len(pts), dtype=bool)           # repeated points are one point
        keep[1:] = np.linalg.norm(np.diff(pts, axis=0), axis=1) > _SAME_POINT
        pts = pts[keep]
        if closed and len(pts) > 1 and np.linalg.norm(pts[-1] - pts[0]) <= _SAME_POINT:
            pts = pts[:-1]
        self.points = pts
        self.closed = bool(closed)
        if len(pts) == 1:                               # a path that stands still
            a, ab = pts, np.zeros((1, 3))
        else:
            b = np.roll(pts, -1, axis=0) if closed else pts[1:]
            a = pts if closed else pts[:-1]
            ab = b - a
        self._a = np.ascontiguousarray(a)
        self._ab = np.ascontiguousarray(ab)
        L2 = np.einsum("ij,ij->i", ab, ab)
        self._inv_L2 = np.divide(1.0, L2, out=np.zeros_like(L2), where=L2 > 0.0)
        L = np.sqrt(L2)
        self._t = np.divide(ab, L[:, None], out=np.zeros_like(ab), where=L[:, None] > 0.0)
        S = len(a)
        self._r = np.zeros((S, 3))
        self._c = np.zeros((S, 3))
        self._u = np.zeros(S)
        self._d2 = np.zeros(S)
        self.normal = np.zeros(3)
        self.tangent = np.zeros(3)
        self.nearest_point = np.zeros(3)

    def distance(self, p: np.ndarray) -> float:
        """The distance from p to the path [m]; :attr:`normal` (p − c)/d (zeros at d = 0),
        :attr:`tangent` and :attr:`nearest_point` c are set (buffers)."""
        r, u = self._r, self._u
        np.subtract(p, self._a, out=r)                      # p - a_i
        np.einsum("ij,ij->i", r, self._ab, out=u)
        u *= self._inv_L2
        np.clip(u, 0.0, 1.0, out=u)                         # c_i = a_i + u_i (b_i - a_i)
        np.multiply(self._ab, u[:, None], out=self._c)
        r -= self._c                                        # p - c_i
        np.einsum("ij,ij->i", r, r, out=self._d2)
        i = int(np.argmin(self._d2))
        d = float(np.sqrt(self._d2[i]))
        if d > 0.0:
            np.multiply(r[i], 1.0 / d, out=self.normal)
        else:
            self.normal[:] = 0.0
        np.copyto(self.tangent, self._t[i])
        np.subtract(p, r[i], out=self.nearest_point)
        return d


def path_points(robot: CableRobot, frame: str, theta: np.ndarray) -> np.ndarray:
    """The frame's world positions (K, 3) [m] at the joint samples theta (K, n)."""
    own = robot.clone()
    fid = own.model.getFrameId(frame)
    out = np.empty((len(theta), 3))
    for k, th in enumerate(np.asarray(theta, float)):
        pin.framesForwardKinematics(own.model, own.data, th)
        out[k] = own.data.oMf[fid].translation
    return out


@dataclass(frozen=True)
class PathGains(ScalarSettings):
    """The tunnel, the support along the path and the shared supports (module docs).

    Attributes:
        width: the tunnel's half-width w [m], >= 0.
        stiffness: the wall's stiffness k [N/m]; damping: its damping b [N s/m].
        support: the force s along the path [N], >= 0.
        gravity_support, feedforward, observer_gain, aan_forgetting: as
            :class:`~mbcdr_pin.control.impedance.ImpedanceGains`.
        aan_gain: the assist-as-needed error gain g [N/m per m].
    """

    width: float = 0.02
    stiffness: float = 5000.0
    damping: float = 100.0
    support: float = 0.0
    gravity_support: float = 0.0
    feedforward: float = 0.0
    observer_gain: float = DEFAULT_OBSERVER_GAIN
    aan_forgetting: float = 1.0
    aan_gain: float = 0.0

    KEYS = {"tunnel_width": "width", "tunnel_stiffness": "stiffness",
            "tunnel_damping": "damping", "path_support": "support",
            "gravity_support": "gravity_support", "feedforward": "feedforward",
            "observer_gain": "observer_gain", "aan_forgetting": "aan_forgetting",
            "aan_gain": "aan_gain"}

    def check(self) -> None:
        for yk, a in self.KEYS.items():
            v = getattr(self, a)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v >= 0):
                raise ConfigError("must be finite and >= 0", key=f"controller.{yk}", value=v)
        for yk in ("gravity_support", "feedforward", "aan_forgetting"):
            if getattr(self, yk) > 1.0:
                raise ConfigError("must be in [0, 1]", key=f"controller.{yk}",
                                  value=getattr(self, yk))


class PathController(TorqueModeController):
    """A tunnel around the end effector's path through the tension QP (module docs).

    Args:
        robot: the controller's (nominal) model; it needs an ``end_effector``.
        reference: the reference sampled at the ticks (its rows give the path).
        gains: :class:`PathGains`.
        winch: the winch loop's PD gains.
        stretch_compensation, tension_solver, coulomb_velocity: as
            :class:`~mbcdr_pin.control.base.Controller`.

    Attributes:
        tunnel: the :class:`Tunnel` of the reference's end-effector path.
        frame: the end-effector frame.
        force: the last force asked for at the end effector (3,) [N].
        path_distance: the estimate's distance to the path at the last tick [m].
    """

    name = "path"

    def __init__(self, robot: CableRobot, reference: Any, gains: PathGains,
                 winch: PDGains, *, stretch_compensation: bool = True,
                 tension_solver: TensionSolver | None = None,
                 coulomb_velocity: float = COULOMB_VELOCITY) -> None:
        if robot.end_effector is None:
            raise ConfigError("the path mode needs the cable file's end_effector "
                              "({frame: NAME}): the frame whose path the tunnel surrounds",
                              key="end_effector")
        gains.check()
        super().__init__(robot, reference, gains, winch, np.array([float(gains.stiffness)]),
                         stretch_compensation=stretch_compensation,
                         tension_solver=tension_solver, coulomb_velocity=coulomb_velocity)
        self.frame = robot.end_effector
        rows = np.asarray(reference.theta, float)[:self.period]
        step = max(1, -(-len(rows) // PATH_POINTS_MAX))
        self.tunnel = Tunnel(path_points(robot, self.frame, rows[::step]), self.cyclic)
        self._fid = self._own.model.getFrameId(self.frame)
        self.force = np.zeros(3)
        self._v = np.zeros(3)
        self._excess = np.zeros(1)
        self.path_distance = 0.0

    def guidance_torque(self, j: int, theta: np.ndarray, dtheta: np.ndarray,
                        own: CableRobot, out: np.ndarray) -> None:
        """U = J_vᵀ F of the tunnel's force (module docs)."""
        g = self.gains
        J = pin.getFrameJacobian(own.model, own.data, self._fid,
                                 pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
        tn = self.tunnel
        d = tn.distance(own.data.oMf[self._fid].translation)
        self.path_distance = d
        F = self.force
        F[:] = 0.0
        if d > g.width:
            np.matmul(J, dtheta, out=self._v)                   # the end effector's velocity
            push = self.stiffness_now[0] * (d - g.width) + g.damping * float(self._v @ tn.normal)
            if push > 0.0:                                      # a wall only pushes
                F -= push * tn.normal
        if g.support:
            F += g.support * tn.tangent
        np.matmul(F, J, out=out)                                # J_v^T F

    def guidance_error(self, j: int, theta: np.ndarray) -> np.ndarray:
        """The estimate's excursion beyond the tunnel, max(0, d − w) [m], from the state
        the controller's model was last updated at (this tick's estimate)."""
        d = self.tunnel.distance(self._own.data.oMf[self._fid].translation)
        self._excess[0] = max(0.0, d - self.gains.width)
        return self._excess

    def describe(self) -> dict[str, Any]:
        d = super().describe()
        d["tunnel"] = {"frame": self.frame, "width_m": float(self.gains.width),
                       "points": int(len(self.tunnel.points)), "closed": self.tunnel.closed}
        return d
