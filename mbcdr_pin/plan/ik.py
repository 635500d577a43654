r"""Inverse kinematics of a task path: damped least squares inside the joint limits.

For each sample of a :class:`~mbcdr_pin.plan.task_path.TaskPath`, the joint angles that put
the frame on the in-plane position and pitch, warm-started from the previous sample.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..exceptions import TrajectoryError
from .task_path import MotionPlane, TaskPath, motion_plane

if TYPE_CHECKING:
    from ..model.robot import CableRobot

__all__ = ["solve_ik"]


def _wrap(angle: float) -> float:
    """An angle in [-pi, pi) [rad]."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _ik_sample(model: pin.Model, data: pin.Data, plane: MotionPlane, target: np.ndarray,
               pitch_d: float, theta: np.ndarray, lower: np.ndarray, upper: np.ndarray,
               tol: float, max_iter: int, damping: float, max_step: float,
               clip: bool) -> tuple[np.ndarray, float]:
    """Damped least squares from ``theta``; returns (theta, final error norm)."""
    fid, B, a = plane.frame_id, plane.basis, plane.axis
    th = theta.copy()
    e = np.empty(3)
    J = np.empty((3, th.size))
    eye = np.eye(3)
    frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for _ in range(max_iter):
        pin.computeJointJacobians(model, data, th)
        pin.updateFramePlacement(model, data, fid)
        oMf = data.oMf[fid]
        e[:2] = B.T @ (target - oMf.translation)  # position error in the plane [m]
        e[2] = _wrap(pitch_d - plane.pitch(oMf.rotation))  # rotation about a [rad]
        err = float(np.sqrt(e @ e))
        if abs(e[0]) <= tol and abs(e[1]) <= tol and abs(e[2]) <= tol:
            return th, err
        J6 = pin.getFrameJacobian(model, data, fid, frame)
        J[:2] = B.T @ J6[:3]
        J[2] = a @ J6[3:]
        # damping lambda^2 = |e|^2 / 2 + damping^2 (Sugihara 2011): damped far from the
        # target and near singularities, Gauss-Newton (quadratic) close to it
        lam2 = 0.5 * err * err + damping * damping
        step = J.T @ np.linalg.solve(J @ J.T + lam2 * eye, e)
        norm = float(np.max(np.abs(step)))
        if norm > max_step:
            step *= max_step / norm
        th += step
        if clip:
            np.clip(th, lower, upper, out=th)
    return th, err


def solve_ik(robot: CableRobot, path: TaskPath, theta0: np.ndarray | None = None, *,
             tol: float = 1e-10, max_iter: int = 100, damping: float = 1e-4,
             max_step: float = 0.3) -> np.ndarray:
    r"""Joint angles that put the frame on the path, inside the joint limits.

    For each sample, damped least squares on the task error
    :math:`e = [B^T(p_d - p(\theta));\ \phi_d - \phi(\theta)]` (the position error
    projected into the sagittal plane, 2 components, and the rotation error about the
    axis a, 1 component) with the task Jacobian
    :math:`J = [B^T J_v;\ a^T J_\omega]` of the frame (``LOCAL_WORLD_ALIGNED``):

    .. math:: \Delta\theta = J^T (J J^T + \lambda^2 I)^{-1} e, \qquad
              \lambda^2 = \tfrac12\|e\|^2 + \lambda_0^2,

    then :math:`\theta \leftarrow \mathrm{clip}(\theta + \Delta\theta, \theta_{min},
    \theta_{max})`. Each sample starts from the previous solution (warm start); the
    first from ``theta0``. A sample that does not converge from there is retried from
    the home posture and from the middle of the joint ranges.

    Args:
        robot: the cable robot (``model``, ``lower``, ``upper``, ``home``).
        path: the task path; ``path.frame`` is the controlled frame.
        theta0: the start of the first sample (n,) [rad]; it selects the branch (elbow
            up or down). ``None``: the middle of the joint ranges.
        tol: convergence tolerance on each error component [m] and [rad].
        max_iter: iterations per sample and start.
        damping: the damping floor :math:`\lambda_0` [-].
        max_step: the largest joint change per iteration [rad].

    Returns:
        (K, n) joint angles [rad], every one inside ``[robot.lower, robot.upper]``.

    Raises:
        TrajectoryError: naming the time of the first sample that is out of reach, that
            needs a joint outside its limits, or that does not converge.
    """
    plane = motion_plane(robot, path.frame)
    model = robot.model
    data = model.createData()
    lower, upper = robot.lower.astype(float), robot.upper.astype(float)
    mid = 0.5 * (lower + upper)
    if theta0 is None:
        start = mid.copy()
    else:
        start = np.asarray(theta0, dtype=float)
        if start.shape != (robot.n_dof,) or not np.all(np.isfinite(start)):
            raise TrajectoryError(f"theta0 must be a finite ({robot.n_dof},) array")
    start = np.clip(start, lower, upper)
    out = np.empty((len(path), robot.n_dof))
    prev = start
    for k in range(len(path)):
        target, pitch_d = path.position[k], float(path.pitch[k])
        best = None
        for seed in (prev, robot.home, mid):
            th, err = _ik_sample(model, data, plane, target, pitch_d,
                                 np.clip(seed, lower, upper), lower, upper, tol, max_iter,
                                 damping, max_step, clip=True)
            if best is None or err < best[1]:
                best = (th, err)
            if err <= math.sqrt(3.0) * tol:
                break
        else:
            assert best is not None
            fail = _diagnose(robot, model, data, plane, target, pitch_d, best[0], tol,
                             max_iter, damping, max_step, best[1])
            raise TrajectoryError(fail, time=float(path.t[k]))
        assert best is not None
        out[k] = best[0]
        prev = best[0]
    return out


def _diagnose(robot: CableRobot, model: pin.Model, data: pin.Data, plane: MotionPlane,
              target: np.ndarray, pitch_d: float, theta: np.ndarray, tol: float,
              max_iter: int, damping: float, max_step: float, err: float) -> str:
    """Why a sample failed: out of reach, a joint limit, or no convergence."""
    where = (f"target {np.round(target, 4).tolist()} m, pitch "
             f"{np.degrees(pitch_d):.2f} deg")
    dist = float(np.linalg.norm(plane.basis.T @ (target - plane.origin)))
    if dist > plane.reach + 1e-9:
        return (f"out of reach: {where} is {dist:.4f} m from joint "
                f"'{robot.joint_names[0]}' in the plane; the chain reaches {plane.reach:.4f} m")
    free, ferr = _ik_sample(model, data, plane, target, pitch_d, theta, robot.lower,
                            robot.upper, tol, 4 * max_iter, damping, max_step, clip=False)
    if ferr <= math.sqrt(3.0) * tol:
        out = [f"{robot.joint_names[i]} = {np.degrees(free[i]):.2f} deg (limits "
               f"[{np.degrees(robot.lower[i]):.2f}, {np.degrees(robot.upper[i]):.2f}])"
               for i in range(robot.n_dof)
               if free[i] < robot.lower[i] or free[i] > robot.upper[i]]
        return f"{where} needs a joint outside its limits: {', '.join(out)}"
    return f"out of reach within the joint limits: {where} (IK residual {err:.3g})"


