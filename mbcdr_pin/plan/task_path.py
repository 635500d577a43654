r"""A task-space path of a planar chain's frame: in-plane position plus pitch.

**The plane of motion** is the plane normal to the joints' common axis :math:`a`: the
world axis of the first joint at the home posture (the shipped leg turns about
:math:`a = -y`; example-robot-data's human about :math:`+z`). The *pitch* is the
rotation of the frame about :math:`a`, measured from its orientation at
:math:`\theta = 0`. Two position coordinates plus the pitch are three task coordinates;
:func:`~mbcdr_pin.plan.ik.solve_ik` turns a :class:`TaskPath` into joint angles.

The frame is the cable file's ``end_effector`` when it is set, else the frame of the last
driven joint.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import pairwise
from typing import TYPE_CHECKING, Final

import numpy as np
import pinocchio as pin

from ..exceptions import ModelError, TrajectoryError
from .joint_trajectory import as_times

if TYPE_CHECKING:
    from ..model.robot import CableRobot

__all__ = ["MotionPlane", "TaskPath", "motion_plane", "task_frame", "task_path_from_angles"]

_WORLD_AXES: Final = "xyz"


@dataclass(frozen=True, eq=False)
class MotionPlane:
    r"""The plane of motion of a planar chain, seen from one of its frames.

    Attributes:
        axis: unit world axis a of the first joint at the home posture [-]; every joint
            turns about it (or slides in the plane).
        basis: (3, 2) orthonormal world vectors spanning the plane [-].
        normal_index: 0, 1 or 2 when a is the world x, y or z axis (up to sign), else
            ``None``. A task CSV names the two other world axes.
        origin: the first joint's origin in the world (fixed) [m].
        reach: the largest in-plane distance from ``origin`` to the frame [m] (the sum of
            the in-plane segment lengths of the chain).
        frame: the frame's name; ``frame_id`` its Pinocchio index.
        rotation0: the frame's world rotation at :math:`\theta = 0` (pitch 0) [-].
    """

    axis: np.ndarray
    basis: np.ndarray
    normal_index: int | None
    origin: np.ndarray
    reach: float
    frame: str
    frame_id: int
    rotation0: np.ndarray

    def pitch(self, rotation: np.ndarray) -> float:
        r""":math:`\phi = a\cdot\log_3(R R_0^T)` in (-pi, pi] [rad]."""
        return float(self.axis @ pin.log3(rotation @ self.rotation0.T))


def task_frame(robot: CableRobot, frame: str | None = None) -> str:
    """The frame a task path moves: ``frame``, else the cable file's ``end_effector``,
    else the frame of the last driven joint."""
    if frame is not None:
        return frame
    return robot.end_effector if robot.end_effector is not None else robot.joint_names[-1]


def _frame_id(robot: CableRobot, frame: str | None) -> int:
    frame = task_frame(robot, frame)
    if not robot.model.existFrame(frame):
        known = sorted({f.name for f in robot.model.frames} - {"universe"})
        raise ModelError(f"unknown frame '{frame}' (the model has: {', '.join(known)})")
    return int(robot.model.getFrameId(frame))


def motion_plane(robot: CableRobot, frame: str | None = None) -> MotionPlane:
    """The plane normal to the common joint axis, computed from the model at home.

    Raises:
        ModelError: an unknown frame, a first joint that does not rotate, or joints
            whose axes are not parallel (the chain is not planar).
    """
    model = robot.model
    frame = task_frame(robot, frame)
    fid = _frame_id(robot, frame)
    data = model.createData()
    pin.computeJointJacobians(model, data, robot.home)
    pin.updateFramePlacements(model, data)
    J = data.J if data.J.ndim == 2 else data.J.reshape(6, 1)  # eigenpy: 1-D when n = 1
    omega = J[3:, :]  # world joint axes (angular parts of the motion subspaces)
    a = omega[:, 0].copy()
    if np.linalg.norm(a) < 0.5:
        raise ModelError(f"the first joint '{robot.joint_names[0]}' does not rotate: no "
                         "plane of motion")
    a /= np.linalg.norm(a)
    for k in range(1, robot.n_dof):
        w = omega[:, k]
        if np.linalg.norm(np.cross(w, a)) > 1e-9 or (np.linalg.norm(w) < 0.5
                                                      and abs(J[:3, k] @ a) > 1e-9):
            raise ModelError(f"joint '{robot.joint_names[k]}' does not move in the plane "
                             f"normal to {np.round(a, 6).tolist()}: the chain is not planar")
    i = int(np.argmax(np.abs(a)))
    normal_index = i if abs(abs(a[i]) - 1.0) < 1e-9 else None
    # in-plane basis: Gram-Schmidt on the world axis least aligned with a
    e1 = np.eye(3)[int(np.argmin(np.abs(a)))]
    e1 = e1 - (e1 @ a) * a
    e1 /= np.linalg.norm(e1)
    basis = np.column_stack([e1, np.cross(a, e1)])
    # reach: in-plane lengths of the chain first joint -> ... -> frame
    jid = int(model.frames[fid].parentJoint)
    chain = [int(j) for j in model.supports[jid] if j > 0]
    points = [data.oMi[j].translation for j in chain] + [data.oMf[fid].translation]
    reach = float(sum(np.linalg.norm(basis.T @ (q - p)) for p, q in pairwise(points)))
    origin = data.oMi[chain[0]].translation.copy() if chain else np.zeros(3)
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    return MotionPlane(axis=a, basis=basis, normal_index=normal_index, origin=origin,
                         reach=reach, frame=frame, frame_id=fid,
                         rotation0=data.oMf[fid].rotation.copy())


@dataclass(frozen=True, eq=False)
class TaskPath:
    """A task-space path of a frame: in-plane position and pitch.

    For a periodic path the samples cover one period without repeating the first one:
    ``t[-1] < t[0] + period``; the path closes from the last sample back to the first.

    Attributes:
        t: sample times (K,) [s], strictly increasing.
        position: the frame's origin in the world (K, 3) [m]. Only its in-plane part
            is a target; the out-of-plane coordinate is fixed by the model.
        pitch: the frame's rotation about the joint axis (K,) [rad] (see
            :class:`MotionPlane`).
        period: the cycle duration [s], or ``None`` if the path is not periodic.
        frame: the name of the model frame that follows the path.
    """

    t: np.ndarray
    position: np.ndarray
    pitch: np.ndarray
    period: float | None
    frame: str

    def __post_init__(self) -> None:
        t = as_times(self.t)
        k = t.size
        pos = np.asarray(self.position, dtype=float)
        pitch = np.asarray(self.pitch, dtype=float)
        if pos.shape != (k, 3) or pitch.shape != (k,):
            raise TrajectoryError(f"position must be ({k}, 3) and pitch ({k},), got "
                                  f"{pos.shape} and {pitch.shape}")
        for name, arr in (("position", pos), ("pitch", pitch)):
            bad = np.flatnonzero(~np.all(np.isfinite(arr.reshape(k, -1)), axis=1))
            if bad.size:
                raise TrajectoryError(f"{name} is not finite at sample {bad[0] + 1}",
                                      time=float(t[bad[0]]))
        if self.period is not None:
            if not (math.isfinite(self.period) and self.period > t[-1] - t[0]):
                raise TrajectoryError(f"period {self.period!r} s must exceed the sampled "
                                      f"span {t[-1] - t[0]:.6g} s (do not repeat the first "
                                      "sample at the end)")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "position", pos)
        object.__setattr__(self, "pitch", pitch)

    def __len__(self) -> int:
        return int(self.t.size)


def task_path_from_angles(robot: CableRobot, t: np.ndarray, theta: np.ndarray,
                          frame: str | None = None, period: float | None = None) -> TaskPath:
    """The task path traced by joint angles, by forward kinematics of the model.

    Args:
        robot: the cable robot (only its Pinocchio model is used).
        t: sample times (K,) [s].
        theta: joint angles (K, n) [rad].
        frame: the frame (default :func:`task_frame`).
        period: the cycle duration [s] when the samples cover one period (the first
            sample not repeated), else ``None``.

    Returns:
        The path; the pitch is unwrapped along the samples (continuous).
    """
    frame = task_frame(robot, frame)
    plane = motion_plane(robot, frame)
    tt = as_times(t)
    th = np.asarray(theta, dtype=float)
    if th.shape != (tt.size, robot.n_dof):
        raise TrajectoryError(f"theta must be ({tt.size}, {robot.n_dof}), got {th.shape}")
    model = robot.model
    data = model.createData()
    pos = np.empty((tt.size, 3))
    pitch = np.empty(tt.size)
    for k in range(tt.size):
        pin.framesForwardKinematics(model, data, th[k])
        oMf = data.oMf[plane.frame_id]
        pos[k] = oMf.translation
        pitch[k] = plane.pitch(oMf.rotation)
    return TaskPath(t=tt, position=pos, pitch=np.unwrap(pitch), period=period, frame=frame)


