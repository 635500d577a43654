r"""Tensionability against the speed of a motion, and the cable that limits it.

Playing a motion F times as fast, :math:`\theta_F(t) = \theta(Ft)`, scales its rates:
:math:`\dot\theta_F = F\dot\theta`, :math:`\ddot\theta_F = F^2\ddot\theta`, so at the
same postures the joint torques are

.. math:: U_F = M(\theta)\,F^2\ddot\theta + F^2\,C(\theta, \dot\theta)\dot\theta + g(\theta)
          = g(\theta) + F^2\,(U_1 - g(\theta)),

while W = J_cᵀ depends on the posture only. Gravity stays; the inertial part grows with
F². A motion that is not tensionable as recorded (running, for example) may be at a
lower speed, and one that is may not be at a higher one. :func:`largest_feasible_speed`
finds the largest factor at which every sample's exact tension margin
(:func:`~mbcdr_pin.tension.tension_margins`) is non-negative: it builds the reference
(:func:`~mbcdr_pin.plan.reference.build_reference`) at each candidate factor, at the same
postures (the same phases of the motion), on a grid of :data:`GRID` steps below the
factor asked, from the top down, then bisects between the largest feasible grid factor
and the infeasible one above it, to :data:`SPEED_TOL`. The margin need not be monotone
in F (slow motions lean on gravity alone), hence the grid first; the factor found is
feasible, and the next grid factor above it is not.

:func:`limiting_cables` names the cables whose bounds set a sample's margin: the
maximum-margin tensions (an LP) put them at :math:`t_{\min} + \delta` or
:math:`t_{\max} - \delta`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Final

import numpy as np
from scipy.optimize import linprog

from ..plan.motion_prep import time_scaled
from ..plan.reference import build_reference
from ..tension import tension_margins

if TYPE_CHECKING:
    from ..model.robot import CableRobot
    from ..plan.joint_trajectory import JointTrajectory
    from ..plan.task import Task
    from .tensionability import CheckReport

__all__ = ["GRID", "MAX_SAMPLES", "QUASI_STATIC", "SAFE_FRACTION", "SPEED_TOL", "CheckDetails",
           "SpeedLimit", "check_details", "largest_feasible_speed", "limiting_cables",
           "margin_at_speed"]

#: Grid steps of the speed factor below the one asked [-].
GRID: Final = 20
#: Bisection tolerance on the speed factor [-].
SPEED_TOL: Final = 1e-3
#: The factor that stands for "as slow as one likes" (gravity alone, to 1e-6 N m) [-].
QUASI_STATIC: Final = 1e-3
#: ``mbcdr check`` also names the largest speed that keeps this fraction of the smallest
#: tension range t_max - t_min as margin (at the exact limit the margin is 0, and a run's
#: tracking errors then touch t_min or t_max) [-].
SAFE_FRACTION: Final = 0.05
#: Most samples of one factor when sampling at a step.
MAX_SAMPLES: Final = 20_000


@dataclass(frozen=True)
class SpeedLimit:
    """What :func:`largest_feasible_speed` found (factors relative to the motion given).

    Attributes:
        factor: the largest feasible factor found, or ``None`` when even the
            quasi-static motion is not tensionable.
        margin: the worst margin at ``factor`` [N] (at the quasi-static limit when
            ``factor`` is ``None``).
        worst_t: the time of the worst sample at ``factor`` [s] (at that speed).
        evaluations: references built.
    """

    factor: float | None
    margin: float
    worst_t: float
    evaluations: int


def margin_at_speed(robot: CableRobot, traj: JointTrajectory, t: np.ndarray | float,
                    factor: float) -> tuple[float, float]:
    """The worst tension margin [N] of ``traj`` played ``factor`` times as fast, and the
    time of that sample (at that speed) [s].

    ``t``: the times of the motion as given whose postures are checked (they become
    ``t / factor``); or a step [s]: the faster motion is sampled at that step over its
    span, as ``mbcdr check --dt`` samples it (at most :data:`MAX_SAMPLES` samples).
    """
    fast = time_scaled(traj, factor)
    if np.ndim(t) == 0:
        span = fast.period if fast.period is not None else fast.duration
        n = min(max(1, int(math.ceil(span / float(t) - 1e-9))), MAX_SAMPLES)
        tt = fast.t0 + np.arange(n) * (float(t) if n < MAX_SAMPLES else span / n)
    else:
        tt = traj.t0 + (np.asarray(t, float) - traj.t0) / factor
    ref = build_reference(robot, fast, tt)
    m = tension_margins(ref.W, ref.U, robot.t_min, robot.t_max)
    k = int(np.argmin(m))
    return float(m[k]), float(tt[k])


def largest_feasible_speed(robot: CableRobot, traj: JointTrajectory, t: np.ndarray | float,
                           *, hi: float = 1.0, grid: int = GRID, tol: float = SPEED_TOL,
                           need: float = 0.0) -> SpeedLimit:
    """The largest factor in (0, hi] at which ``traj`` is tensionable (module docs).

    Args:
        robot: the robot.
        traj: the motion as given (factor 1).
        t: the sample times of the motion as given [s] (the same postures at every
            factor), or a sample step [s] (each factor sampled as ``mbcdr check`` would
            sample it, see :func:`margin_at_speed`).
        hi: the largest factor tried.
        grid: grid steps in (0, hi].
        tol: the bisection's tolerance on the factor.
        need: the margin a factor must keep to count as feasible [N] (0: tensionable).
    """
    evals = 0

    def margin(f: float) -> tuple[float, float]:
        nonlocal evals
        evals += 1
        return margin_at_speed(robot, traj, t, f)

    m_hi, t_hi = margin(hi)
    if m_hi >= need:
        return SpeedLimit(hi, m_hi, t_hi, evals)
    upper = hi
    lower: float | None = None
    found = (m_hi, t_hi)
    for j in range(grid - 1, 0, -1):
        f = hi * j / grid
        m, tw = margin(f)
        if m >= need:
            lower, found = f, (m, tw)
            break
        upper = f
    if lower is None:
        f = min(QUASI_STATIC, upper / 2.0)
        m, tw = margin(f)
        if m < need:
            return SpeedLimit(None, m, tw, evals)
        lower, found = f, (m, tw)
    while upper - lower > tol:
        mid = 0.5 * (lower + upper)
        m, tw = margin(mid)
        if m >= need:
            lower, found = mid, (m, tw)
        else:
            upper = mid
    return SpeedLimit(lower, found[0], found[1], evals)


def limiting_cables(W: np.ndarray, U: np.ndarray, t_min: np.ndarray, t_max: np.ndarray,
                    tol: float = 1e-6) -> tuple[np.ndarray, list[int], list[int], float]:
    r"""The maximum-margin tensions of one sample and the cables at their bounds.

    Solves :math:`\max \delta` s.t. :math:`W T = U`,
    :math:`t_{\min} + \delta \le T \le t_{\max} - \delta` (the margin may be negative).

    Returns:
        ``(T, low, high, delta)``: the tensions (m,) [N], the cables at
        :math:`t_{\min} + \delta` (a lower margin would slacken them), those at
        :math:`t_{\max} - \delta`, and the margin [N]. Empty lists and NaN tensions when
        no tension produces U at all.
    """
    W = np.asarray(W, float)
    n, m = W.shape
    lo = np.broadcast_to(np.asarray(t_min, float), (m,))
    up = np.broadcast_to(np.asarray(t_max, float), (m,))
    c = np.zeros(m + 1)
    c[-1] = -1.0
    a_ub = np.block([[-np.eye(m), np.ones((m, 1))], [np.eye(m), np.ones((m, 1))]])
    b_ub = np.concatenate([-lo, up])
    a_eq = np.hstack([W, np.zeros((n, 1))])
    res = linprog(c, A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=np.asarray(U, float),
                  bounds=[(None, None)] * (m + 1), method="highs")
    if res.status != 0:
        return np.full(m, np.nan), [], [], -math.inf
    T, delta = res.x[:m], float(res.x[-1])
    scale = tol * max(1.0, float(np.max(up)))
    low = [j for j in range(m) if T[j] - (lo[j] + delta) <= scale]
    high = [j for j in range(m) if (up[j] - delta) - T[j] <= scale]
    return T, low, high, delta


# --------------------------------------------------------------------------------------
# What ``mbcdr check`` prints beyond the per-sample table
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class CheckDetails:
    """The per-cycle margins, the worst sample in words, and the speed verdict.

    Attributes:
        lines: lines to print after the table.
        cause: what to add to the failure line (the limiting cables, the speed), or "".
        speed: the speed search (``None`` when the motion is tensionable as given, or
            fails for another reason than the tensions).
    """

    lines: tuple[str, ...]
    cause: str
    speed: SpeedLimit | None


def _angle(robot: CableRobot, i: int, v: float) -> str:
    return f"{robot.joint_names[i]} {math.degrees(v):.1f} deg" \
        if robot.joint_kinds[i] != "prismatic" else f"{robot.joint_names[i]} {v:.4f} m"


def _file_time(task: Task, t: float) -> float | None:
    """The time in the trajectory file of a time of the task [s], when it has one."""
    cyc = task.preparation.get("cycle") if task.preparation else None
    if task.file is None or not isinstance(cyc, dict):
        return None
    t0, t1 = float(cyc["t0_s"]), float(cyc["t1_s"])
    tf = float(cyc.get("start_s", t0)) + t * task.speed
    return tf - (t1 - t0) if tf > t1 + 1e-12 else tf


def _reported(robot: CableRobot, task: Task, dt: float, limit: SpeedLimit,
              need: float = 0.0) -> float:
    """The factor found, as an absolute ``--speed`` rounded down to 3 decimals (checked:
    the rounded speed keeps the margin, else the unrounded one is given)."""
    assert limit.factor is not None
    best = math.floor(limit.factor * task.speed * 1000.0) / 1000.0
    if best > 0.0 and margin_at_speed(robot, task.trajectory, dt,
                                      best / task.speed)[0] >= need:
        return best
    return limit.factor * task.speed


def check_details(robot: CableRobot, task: Task, report: CheckReport,
                  dt: float) -> CheckDetails:
    """The lines ``mbcdr check`` prints after its table (the module docs' figures); ``dt``
    is the check's sample step [s] (each speed tried is sampled at it)."""
    lines: list[str] = []
    m, t = report.margin, report.t
    cycles = max(1, task.cycles) if task.trajectory.periodic else 1
    length = task.span / cycles
    per = []
    for c in range(cycles):
        sel = np.flatnonzero((t >= c * length - 1e-12) & (t < (c + 1) * length - 1e-12))
        if sel.size:
            k = int(sel[np.argmin(m[sel])])
            per.append(f"{c + 1}: {m[k]:.2f} N (t = {t[k]:.3f} s)")
    lines.append("margin per cycle   " + ("; ".join(per) if len(per) <= 4 else
                                          "; ".join(per[:4]) + f"; ... ({len(per)} cycles)"))
    w = report.worst
    where = f"t = {t[w]:.3f} s"
    tf = _file_time(task, float(t[w]))
    if tf is not None and abs(tf - t[w]) > 1e-9:
        where += f" ({tf:.3f} s in the file)"
    angles = ", ".join(_angle(robot, i, float(v)) for i, v in enumerate(report.theta[w])) \
        if report.theta is not None else ""
    ref = build_reference(robot, task.trajectory, np.array([t[w]]))
    _, low, high, delta = limiting_cables(ref.W[0], ref.U[0], robot.t_min, robot.t_max)
    names = robot.cable_names
    parts = []
    if low:
        parts.append(", ".join(names[j] for j in low) +
                     (" at t_min + margin" if delta >= 0 else " would go slack"))
    if high:
        parts.append(", ".join(names[j] for j in high) +
                     (" at t_max - margin" if delta >= 0 else " beyond t_max"))
    limited = "; ".join(parts) if parts else "no tension produces the torques"
    lines.append(f"worst posture      {where}: {angles}")
    lines.append(f"limiting cables    {limited} (margin {m[w]:.2f} N)")
    cause = f" (cable {limited})" if not report.feasible.all() else ""
    speed = None
    if not report.feasible.all():
        speed = largest_feasible_speed(robot, task.trajectory, dt)
        if speed.factor is None:
            lines.append("speed              not tensionable at any --speed of the grid, nor "
                         f"as slowly as gravity alone (margin {speed.margin:.2f} N)")
            cause += "; no --speed helps (gravity alone fails)"
        else:
            best = _reported(robot, task, dt, speed)
            safe_need = SAFE_FRACTION * float(np.min(robot.t_max - robot.t_min))
            safe = largest_feasible_speed(robot, task.trajectory, dt, hi=speed.factor,
                                          need=safe_need)
            keeps = ""
            if safe.factor is not None:
                fs = _reported(robot, task, dt, safe, need=safe_need)
                keeps = f"; --speed {fs:g} keeps a margin of {safe_need:.1f} N"
            lines.append(f"speed              not tensionable at --speed {task.speed:g}; the "
                         f"largest feasible --speed is {best:g} (grid and bisection on the "
                         f"exact tension margin, which is about 0 there){keeps}")
            cause += f"; the largest feasible --speed is {best:g}{keeps}"
    else:
        lines.append(f"speed              tensionable at --speed {task.speed:g}")
    return CheckDetails(tuple(lines), cause, speed)
