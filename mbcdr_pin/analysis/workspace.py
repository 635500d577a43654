r"""The wrench-feasible workspace of a layout over two joints (``mbcdr workspace``).

In the manner of CASPR's wrench-feasible workspace: a posture θ is **wrench-feasible**
when tensions inside the bounds hold the limb there against gravity,
:math:`W(\theta) T = G(\theta)` with :math:`t_{\min} \le T \le t_{\max}` (W = J_cᵀ,
eq. 16; G the generalized gravity, the U of eq. 12 at rest). The map gives, over a grid
of two joints, the static **tension margin** (the largest δ with tensions inside
:math:`[t_{\min} + \delta, t_{\max} - \delta]`, :func:`~mbcdr_pin.tension.tension_margins`,
exact): feasible where it is ≥ 0.

The other joints are either **fixed** (a value each) or **taken along the motion**: then
a grid point's margin is the worst over the motion's samples of the other joints'
values (the point is feasible for every posture the motion gives them). With
``speed=True`` the motion's velocities and accelerations count too: at each grid point
the worst over the motion's samples k of the margin for
:math:`U = M(\theta)\ddot\theta_k + C(\theta, \dot\theta_k)\dot\theta_k + G(\theta)`
(a dynamic variant: the grid posture passed at the motion's speeds).

The motion's own path is evaluated at its samples with the same rule (the fixed joints
at their values, the others at the sample's): ``path_margin``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np
import pinocchio as pin

from ..exceptions import ConfigError
from ..model.robot import CableRobot
from ..plan.reference import Reference
from ..tension import tension_margins

__all__ = ["MAX_CONTEXTS", "WorkspaceMap", "static_margins", "workspace_map"]

#: The motion's samples taken for the joints along the motion (evenly spaced) at most.
MAX_CONTEXTS: Final = 50
#: Postures evaluated per batch (bounds the memory).
_BATCH: Final = 20_000


@dataclass(frozen=True, eq=False)
class WorkspaceMap:
    """A workspace map over two joints.

    Attributes:
        joints: the two grid joints.
        axes: their grid values (G0,), (G1,) [rad or m].
        margin: (G0, G1) tension margin [N]: ``margin[i, j]`` at
            ``(axes[0][i], axes[1][j])``; feasible where >= 0.
        fixed: joint -> value of the fixed joints.
        along: the joints taken along the motion (worst case).
        speed: whether the motion's velocities and accelerations count.
        path: (K, 2) the motion's values of the two joints, or None.
        path_t: (K,) their times [s], or None.
        path_margin: (K,) the margin at the motion's own samples [N], or None.
        kinds: "revolute" or "prismatic" for each grid joint.
    """

    joints: tuple[str, str]
    axes: tuple[np.ndarray, np.ndarray]
    margin: np.ndarray
    fixed: Mapping[str, float]
    along: tuple[str, ...]
    speed: bool
    path: np.ndarray | None
    path_t: np.ndarray | None
    path_margin: np.ndarray | None
    kinds: tuple[str, str]
    t_min: float
    t_max: float

    @property
    def feasible(self) -> np.ndarray:
        return self.margin >= 0.0

    @property
    def feasible_fraction(self) -> float:
        return float(np.mean(self.feasible))

    @property
    def path_ok(self) -> bool:
        """Every sample of the motion is feasible (True without a motion)."""
        return self.path_margin is None or bool(np.all(self.path_margin >= 0.0))

    def rows(self) -> list[tuple[float, float, float]]:
        """(value 0, value 1, margin) for every grid point, the first joint outermost."""
        a0, a1 = self.axes
        return [(float(a0[i]), float(a1[j]), float(self.margin[i, j]))
                for i in range(a0.size) for j in range(a1.size)]


def static_margins(robot: CableRobot, theta: np.ndarray, dtheta: np.ndarray | None = None,
                   ddtheta: np.ndarray | None = None) -> np.ndarray:
    """The tension margin [N] at postures theta (N, n): U = G(θ), or with dtheta and
    ddtheta U = M θ̈ + C θ̇ + G (RNEA), and W = J_cᵀ (on the robot's own clone)."""
    own = robot.clone()
    model, data = own.model, own.data
    N, n, m = theta.shape[0], robot.n_dof, robot.n_cables
    out = np.empty(N)
    zero = np.zeros(n)
    for s in range(0, N, _BATCH):
        e = min(N, s + _BATCH)
        W = np.empty((e - s, n, m))
        U = np.empty((e - s, n))
        for i, k in enumerate(range(s, e)):
            W[i] = own.update(theta[k]).J_c.T
            if dtheta is None:
                U[i] = pin.computeGeneralizedGravity(model, data, theta[k])
            else:
                U[i] = pin.rnea(model, data, theta[k], dtheta[k],
                                zero if ddtheta is None else ddtheta[k])
        out[s:e] = tension_margins(W, U, robot.t_min, robot.t_max)
    return out


def workspace_map(robot: CableRobot, joints: Sequence[str], *, grid: int | Sequence[int] = 61,
                  fixed: Mapping[str, float] | None = None,
                  reference: Reference | None = None, speed: bool = False) -> WorkspaceMap:
    """The tension margin over a grid of two joints (see the module docstring).

    Args:
        robot: the robot and its layout.
        joints: the two grid joints (driven joints of the robot).
        grid: points per joint over its limits (one number or two).
        fixed: values [rad or m] of other joints; joints neither on the grid nor fixed
            are taken along the motion (then ``reference`` is needed).
        reference: the motion (its theta, dtheta, ddtheta); its path is drawn on the map.
        speed: the motion's velocities and accelerations count (needs ``reference``).

    Raises:
        ConfigError: an unknown or repeated joint, a fixed value outside its limits, or a
            joint to take along the motion without a motion.
    """
    fixed = dict(fixed or {})
    names = list(robot.joint_names)
    if len(joints) != 2 or len(set(joints)) != 2:
        raise ConfigError("name two different driven joints", key="--joints",
                          value=",".join(joints))
    for j in joints:
        if j not in names:
            raise ConfigError(f"not a driven joint (joints: {', '.join(names)})",
                              key="--joints", value=j)
    for j, v in fixed.items():
        if j not in names:
            raise ConfigError(f"not a driven joint (joints: {', '.join(names)})",
                              key="--fix", value=j)
        if j in joints:
            raise ConfigError("a grid joint cannot be fixed", key="--fix", value=j)
        i = names.index(j)
        if not robot.lower[i] - 1e-12 <= v <= robot.upper[i] + 1e-12:
            raise ConfigError(f"outside the joint's limits [{robot.lower[i]:.6g}, "
                              f"{robot.upper[i]:.6g}]", key="--fix", value=f"{j}={v:g}")
    along = tuple(j for j in names if j not in joints and j not in fixed)
    if (along or speed) and reference is None:
        raise ConfigError("joints taken along the motion (or --speed) need a motion",
                          key="--fix", value=",".join(along))
    g0, g1 = (grid, grid) if isinstance(grid, int) else tuple(grid)
    i0, i1 = names.index(joints[0]), names.index(joints[1])
    axes = (np.linspace(robot.lower[i0], robot.upper[i0], int(g0)),
            np.linspace(robot.lower[i1], robot.upper[i1], int(g1)))
    base = robot.home.copy()
    for j, v in fixed.items():
        base[names.index(j)] = v
    # the contexts: the other joints' values (and the rates) the grid point is taken with
    if reference is not None and (along or speed):
        K = reference.t.size
        pick = np.unique(np.linspace(0, K - 1, min(K, MAX_CONTEXTS)).round().astype(int))
        ctx = np.repeat(base[None, :], pick.size, axis=0)
        for j in along:
            ctx[:, names.index(j)] = reference.theta[pick, names.index(j)]
        ctx_d = reference.dtheta[pick] if speed else None
        ctx_dd = reference.ddtheta[pick] if speed else None
    else:
        ctx, ctx_d, ctx_dd = base[None, :], None, None
    C = ctx.shape[0]
    A0, A1 = np.meshgrid(axes[0], axes[1], indexing="ij")
    th = np.repeat(ctx[None, :, :], A0.size, axis=0)  # (G, C, n)
    th[:, :, i0] = A0.reshape(-1, 1)
    th[:, :, i1] = A1.reshape(-1, 1)
    flat = th.reshape(-1, robot.n_dof)
    if speed:
        assert ctx_d is not None and ctx_dd is not None
        d = np.broadcast_to(ctx_d[None], th.shape).reshape(-1, robot.n_dof)
        dd = np.broadcast_to(ctx_dd[None], th.shape).reshape(-1, robot.n_dof)
        marg = static_margins(robot, flat, d, dd)
    else:
        marg = static_margins(robot, flat)
    margin = marg.reshape(A0.size, C).min(axis=1).reshape(A0.shape)
    path = path_t = path_margin = None
    if reference is not None:
        pth = reference.theta.copy()
        for j, v in fixed.items():
            pth[:, names.index(j)] = v
        path = reference.theta[:, [i0, i1]].copy()
        path_t = reference.t.copy()
        path_margin = (static_margins(robot, pth, reference.dtheta, reference.ddtheta)
                       if speed else static_margins(robot, pth))
    return WorkspaceMap(joints=(joints[0], joints[1]), axes=axes, margin=margin,
                        fixed=fixed, along=along, speed=speed, path=path, path_t=path_t,
                        path_margin=path_margin,
                        kinds=(robot.joint_kinds[i0], robot.joint_kinds[i1]),
                        t_min=float(np.min(robot.t_min)), t_max=float(np.max(robot.t_max)))
