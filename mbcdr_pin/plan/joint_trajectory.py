r"""The joint-space reference: a C² cubic spline :math:`\theta_d(t)` through samples.

:class:`JointTrajectory` is what every task becomes (the excursion, the gait, a file),
and what :func:`~mbcdr_pin.plan.reference.build_reference` turns into cable and winch
space. Its first and second derivatives are exact derivatives of one C² curve.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Final

import numpy as np
from scipy.interpolate import CubicSpline

from ..exceptions import TrajectoryError

if TYPE_CHECKING:
    from ..model.robot import CableRobot

__all__ = ["JointTrajectory", "as_times", "check_joint_limits", "check_samples_in_limits",
           "closed"]


def as_times(t: np.ndarray, what: str = "t") -> np.ndarray:
    """1-D, finite, strictly increasing times [s]; TrajectoryError naming the sample."""
    tt = np.asarray(t, dtype=float)
    if tt.ndim != 1 or tt.size == 0:
        raise TrajectoryError(f"{what} must be a non-empty 1-D array, got shape {tt.shape}")
    bad = np.flatnonzero(~np.isfinite(tt))
    if bad.size:
        raise TrajectoryError(f"{what} is not finite at sample {bad[0] + 1}", row=None)
    back = np.flatnonzero(np.diff(tt) <= 0.0)
    if back.size:
        k = int(back[0]) + 1
        raise TrajectoryError(f"time does not increase at sample {k + 1} "
                              f"(t = {tt[k]:.6g} s after {tt[k - 1]:.6g} s)", time=float(tt[k]))
    return tt



def check_samples_in_limits(robot: CableRobot, t: np.ndarray, theta: np.ndarray, *,
                             what: str, file: str | Path | None = None,
                             rows: bool = False) -> None:
    lo, hi = robot.lower - 1e-12, robot.upper + 1e-12
    bad = np.argwhere((theta < lo) | (theta > hi))
    if bad.size:
        k, i = (int(v) for v in bad[0])
        raise TrajectoryError(
            f"{what}: {robot.joint_names[i]} = {theta[k, i]:.6g} rad "
            f"({np.degrees(theta[k, i]):.2f} deg) is outside its limits "
            f"[{np.degrees(robot.lower[i]):.2f}, {np.degrees(robot.upper[i]):.2f}] deg",
            time=float(t[k]), row=k + 1 if rows else None, file=file)


_CLOSE_TOL: Final = 1e-6  # [rad] periodic data: last row within this of the first


class JointTrajectory:
    r"""A C² cubic spline :math:`\theta_d(t)` through joint samples; periodic or not.

    * **Periodic** (``periodic=True``): the last sample closes the cycle and must equal
      the first (within 1e-6 rad; it is then set equal). ``scipy`` ``CubicSpline`` with
      ``bc_type="periodic"``: :math:`\theta, \dot\theta, \ddot\theta` are continuous
      across the wrap; :meth:`evaluate` wraps any time into the cycle.
    * **Not periodic**: ``bc_type="clamped"`` by default, zero joint velocity at both
      ends, so that holding the end value outside ``[t0, t0 + duration]`` (zero rates)
      keeps :math:`\dot\theta_d` continuous (:math:`\ddot\theta_d` jumps there).
      ``bc_type="not-a-knot"`` follows the data's own end slopes instead (then
      :math:`\dot\theta_d` jumps to zero at the ends).

    Args:
        t: knot times (K,) [s], strictly increasing, K >= 2 (>= 3 if periodic).
        theta: joint angles at the knots (K, n) [rad].
        periodic: whether the samples close one cycle.
        joint_names: the names of the n columns (default ``q0``, ``q1``, ...).
        bc_type: boundary condition of a non-periodic spline, ``"clamped"`` or
            ``"not-a-knot"``.

    Attributes:
        t: the knots' times (a copy) [s].
        theta: the knots (a copy).
        period: the cycle [s] or ``None``.
        duration: ``t[-1] - t[0]`` [s].
        t0: ``t[0]`` [s].
        n_dof: the number of joints.
        joint_names: the names of the columns.
        periodic: whether the spline closes one cycle.
    """

    def __init__(self, t: np.ndarray, theta: np.ndarray, periodic: bool,
                 joint_names: Sequence[str] | None = None, bc_type: str = "clamped") -> None:
        tt = as_times(t)
        th = np.array(theta, dtype=float)
        if th.ndim == 1:
            th = th[:, None]
        if th.ndim != 2 or th.shape[0] != tt.size:
            raise TrajectoryError(f"theta must be ({tt.size}, n), got {np.shape(theta)}")
        bad = np.flatnonzero(~np.all(np.isfinite(th), axis=1))
        if bad.size:
            raise TrajectoryError(f"theta is not finite at sample {bad[0] + 1}",
                                  time=float(tt[bad[0]]))
        n = th.shape[1]
        names = tuple(f"q{i}" for i in range(n)) if joint_names is None \
            else tuple(joint_names)
        if len(names) != n:
            raise TrajectoryError(f"{len(names)} joint names for {n} columns")
        if periodic:
            if tt.size < 3:
                raise TrajectoryError("a periodic trajectory needs at least 3 samples "
                                      "(the last one repeats the first)")
            gap = float(np.max(np.abs(th[-1] - th[0])))
            if gap > _CLOSE_TOL:
                raise TrajectoryError(
                    f"a periodic trajectory must end where it starts: the last sample "
                    f"differs from the first by {gap:.3g} rad", time=float(tt[-1]),
                    row=tt.size)
            th[-1] = th[0]
            spline = CubicSpline(tt, th, axis=0, bc_type="periodic")
        else:
            if tt.size < 2:
                raise TrajectoryError("a trajectory needs at least 2 samples")
            if bc_type not in ("clamped", "not-a-knot"):
                raise TrajectoryError(f"bc_type must be 'clamped' or 'not-a-knot', got "
                                      f"{bc_type!r}")
            spline = CubicSpline(tt, th, axis=0, bc_type=bc_type)
        self.t = tt
        self.theta = th
        self.periodic = bool(periodic)
        self.bc_type = "periodic" if periodic else bc_type
        self.joint_names = names
        self.n_dof = n
        self.t0 = float(tt[0])
        self.duration = float(tt[-1] - tt[0])
        self.period: float | None = self.duration if periodic else None
        self._spline = spline
        self._d1 = spline.derivative(1)
        self._d2 = spline.derivative(2)

    def __repr__(self) -> str:
        kind = f"periodic, period {self.period:g} s" if self.periodic else \
            f"{self.bc_type}, duration {self.duration:g} s"
        return (f"JointTrajectory({len(self.t)} knots, {kind}, "
                f"joints {', '.join(self.joint_names)})")

    def shifted(self, dt: float) -> JointTrajectory:
        """The same motion ``dt`` seconds later (knots at ``t + dt``)."""
        bc = "clamped" if self.periodic else self.bc_type
        return JointTrajectory(self.t + dt, self.theta, periodic=self.periodic,
                               joint_names=self.joint_names, bc_type=bc)

    def evaluate(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r""":math:`\theta_d, \dot\theta_d, \ddot\theta_d` at times t.

        Args:
            t: times [s], any shape.

        Returns:
            Three arrays of shape ``t.shape + (n,)`` [rad], [rad/s], [rad/s²]: (K, n)
            for K times, (n,) for a scalar. A periodic trajectory wraps t into
            ``[t0, t0 + period)``; a non-periodic one holds its first (last) value with
            zero rates before (after) its time span.
        """
        tt = np.asarray(t, dtype=float)
        if self.periodic:
            assert self.period is not None
            tau = self.t0 + np.mod(tt - self.t0, self.period)
            return self._spline(tau), self._d1(tau), self._d2(tau)
        t_end = self.t0 + self.duration
        tau = np.clip(tt, self.t0, t_end)
        theta, dtheta, ddtheta = self._spline(tau), self._d1(tau), self._d2(tau)
        outside = (tt < self.t0) | (tt > t_end)
        if np.any(outside):
            dtheta[outside] = 0.0
            ddtheta[outside] = 0.0
        return theta, dtheta, ddtheta


def check_joint_limits(robot: CableRobot, traj: JointTrajectory, *,
                       file: str | Path | None = None, per_interval: int = 16) -> None:
    """Raise if the spline (not only its knots) leaves the joint limits.

    A cubic spline can overshoot between knots that lie inside the limits but close to
    them. The spline is sampled ``per_interval`` times per knot interval.

    Raises:
        TrajectoryError: naming the time, the joint, and the knot rows around it.
    """
    if traj.n_dof != robot.n_dof:
        raise TrajectoryError(f"the trajectory has {traj.n_dof} joints, the robot "
                              f"{robot.n_dof}", file=file)
    s = np.arange(per_interval) / per_interval
    tau = (traj.t[:-1, None] + np.diff(traj.t)[:, None] * s[None, :]).ravel()
    tau = np.append(tau, traj.t[-1])
    theta = traj._spline(tau)
    lo, hi = robot.lower - 1e-9, robot.upper + 1e-9
    bad = np.argwhere((theta < lo) | (theta > hi))
    if bad.size:
        k, i = (int(v) for v in bad[0])
        row = int(np.searchsorted(traj.t, tau[k], side="right"))
        raise TrajectoryError(
            f"the spline between rows {row} and {min(row + 1, len(traj.t))} overshoots "
            f"the limits of {robot.joint_names[i]}: {np.degrees(theta[k, i]):.3f} deg "
            f"outside [{np.degrees(robot.lower[i]):.2f}, {np.degrees(robot.upper[i]):.2f}]"
            " deg (move the samples away from the limit or sample more densely)",
            time=float(tau[k]), file=file)


def closed(t: np.ndarray, theta: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Append the wrap sample (t0 + period, theta[0]) to one period of samples."""
    return np.append(t, t[0] + period), np.vstack([theta, theta[:1]])


