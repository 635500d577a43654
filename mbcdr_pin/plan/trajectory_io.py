r"""Trajectory files: joint CSVs and task-path CSVs, read and validated row by row.

* **Joint CSV**: header ``t,<joint names>``, then times [s] and angles [rad] (or [m] for
  a prismatic joint). Columns in any order; every driven joint once.
* **Task CSV**: header ``t,x,z,pitch`` (the two world axes that span the plane of
  motion, see :mod:`~mbcdr_pin.plan.task_path`): the end effector's position [m] and
  pitch [rad], solved into joint angles by the IK.

Every failure is a :class:`~mbcdr_pin.exceptions.TrajectoryError` naming the file, the
1-based data row and the time. A file's own times are kept (``t0`` may be any value):
the tasks rebase them to start at 0 (:func:`~mbcdr_pin.plan.task.task_trajectory`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Final

import numpy as np

from ..exceptions import TrajectoryError
from .ik import solve_ik
from .joint_trajectory import (
    JointTrajectory,
    check_joint_limits,
    check_samples_in_limits,
    closed,
)
from .task_path import MotionPlane, TaskPath, motion_plane, task_frame

if TYPE_CHECKING:
    from ..model.robot import CableRobot

__all__ = ["load_joint_csv", "load_task_csv", "load_trajectory", "save_joint_csv"]

_WORLD_AXES: Final = "xyz"
_COINCIDE_TOL: Final = 1e-9  # [rad] or [m]: first and last rows coincide (autodetect)

@dataclass(frozen=True)
class _Table:
    file: Path
    header: tuple[str, ...]
    header_line: int
    values: np.ndarray  # (K, C)
    lines: tuple[int, ...]  # file line of each data row


def _read_table(path: str | Path) -> _Table:
    """A comma-separated table: one header, then rows of finite numbers.

    Blank lines and lines starting with ``#`` are skipped (not counted as rows).
    """
    file = Path(path)
    if not file.is_file():
        raise TrajectoryError("file not found", file=file)
    try:
        text = file.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise TrajectoryError(f"cannot read the file: {exc}", file=file) from exc
    header: tuple[str, ...] | None = None
    header_line = 0
    rows: list[list[float]] = []
    lines: list[int] = []
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        fields = [f.strip() for f in line.split(",")]
        if header is None:
            if len(fields) == 1 and (";" in line or "\t" in line):
                sep = "';'" if ";" in line else "tabs"
                raise TrajectoryError(f"line {lineno}: the columns are separated by {sep}; "
                                      "this reader takes comma-separated values", file=file)
            header, header_line = tuple(fields), lineno
            continue
        row = len(rows) + 1
        if len(fields) != len(header):
            raise TrajectoryError(f"line {lineno}: {len(fields)} values, the header has "
                                  f"{len(header)}", row=row, file=file)
        values: list[float] = []
        for name, f in zip(header, fields, strict=True):
            time = values[0] if values and math.isfinite(values[0]) else None
            try:
                v = float(f)
            except ValueError:
                raise TrajectoryError(f"line {lineno}: {name} = {f!r} is not a number",
                                      row=row, file=file, time=time) from None
            if not math.isfinite(v):
                raise TrajectoryError(f"line {lineno}: {name} = {f} is not finite", row=row,
                                      file=file, time=time)
            values.append(v)
        rows.append(values)
        lines.append(lineno)
    if header is None:
        raise TrajectoryError("empty file: no header", file=file)
    if not rows:
        raise TrajectoryError(f"line {header_line} (header) is followed by no data rows",
                              file=file)
    table = _Table(file=file, header=header, header_line=header_line,
                   values=np.array(rows, dtype=float), lines=tuple(lines))
    t = table.values[:, 0]
    back = np.flatnonzero(np.diff(t) <= 0.0)
    if back.size:
        k = int(back[0]) + 1
        raise TrajectoryError(f"line {table.lines[k]}: time does not increase "
                              f"(t = {t[k]:.6g} s after {t[k - 1]:.6g} s)", row=k + 1,
                              file=file, time=float(t[k]))
    return table


def _header_error(table: _Table, reason: str) -> TrajectoryError:
    return TrajectoryError(f"line {table.header_line} (header) "
                           f"'{','.join(table.header)}': {reason}", file=table.file)


def _coincide(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.max(np.abs(a - b)) <= _COINCIDE_TOL)


def load_joint_csv(path: str | Path, robot: CableRobot, periodic: bool | None = None,
                   bc_type: str = "clamped") -> JointTrajectory:
    """Read a joint-space trajectory: header ``t,<joint names>``, then [s] and [rad].

    The joint columns may come in any order; every joint of the robot must appear once.
    Rows are knots of a C² spline (:class:`JointTrajectory`).

    Args:
        path: the CSV file.
        robot: the robot, for the joint names and limits.
        periodic: ``None`` detects a cycle (the last row's angles equal the first's within
            1e-9 rad); ``True`` requires it (within 1e-6 rad); ``False`` never wraps.
        bc_type: boundary condition when not periodic (see :class:`JointTrajectory`).

    Raises:
        TrajectoryError: naming the file and the 1-based data row (and the time) of a
            bad header, a non-number, a NaN or infinity, a time that does not increase,
            or an angle outside the joint limits (also between knots).
    """
    table = _read_table(path)
    head = table.header
    if head[0].lower() != "t":
        raise _header_error(table, "the first column must be 't' [s]")
    names = head[1:]
    dup = sorted({nm for nm in names if names.count(nm) > 1})
    unknown = [nm for nm in names if nm not in robot.joint_names]
    missing = [nm for nm in robot.joint_names if nm not in names]
    if dup or unknown or missing:
        parts = ([f"duplicate {', '.join(dup)}"] if dup else []) + \
            ([f"unknown {', '.join(unknown)}"] if unknown else []) + \
            ([f"missing {', '.join(missing)}"] if missing else [])
        raise _header_error(table, "; ".join(parts) + " (expected "
                            f"'t,{','.join(robot.joint_names)}')")
    order = [names.index(nm) + 1 for nm in robot.joint_names]
    t = table.values[:, 0]
    theta = table.values[:, order]
    check_samples_in_limits(robot, t, theta, what="angle out of limits", file=table.file,
                             rows=True)
    if periodic is None:
        periodic = len(t) >= 3 and _coincide(theta[0], theta[-1])
    if not periodic and len(t) < 2:
        raise TrajectoryError("a trajectory needs at least 2 data rows", file=table.file)
    try:
        traj = JointTrajectory(t, theta, periodic=bool(periodic),
                               joint_names=robot.joint_names, bc_type=bc_type)
    except TrajectoryError as exc:
        raise TrajectoryError(exc.reason, time=exc.time, row=exc.row,
                              file=table.file) from exc
    check_joint_limits(robot, traj, file=table.file)
    return traj


def _task_columns(plane: MotionPlane) -> tuple[str, str] | None:
    if plane.normal_index is None:
        return None
    cols = [c for i, c in enumerate(_WORLD_AXES) if i != plane.normal_index]
    return cols[0], cols[1]


def _is_task_header(header: Sequence[str]) -> bool:
    rest = {h.lower() for h in header[1:]}
    return len(header) == 4 and "pitch" in rest and len(rest & set(_WORLD_AXES)) == 2


def load_task_csv(path: str | Path, robot: CableRobot, frame: str | None = None,
                  periodic: bool | None = None, theta0: np.ndarray | None = None,
                  bc_type: str = "clamped") -> JointTrajectory:
    """Read a task-space path and solve it into a joint trajectory.

    Header ``t,x,z,pitch``: time [s], the world coordinates of the frame's origin
    in the plane of motion [m], and its pitch about the joint axis [rad] (see
    :class:`MotionPlane`; on the shipped leg: toes up positive, 0 with the sole
    flat). The two position columns are the world axes that span the plane:
    ``x,z`` when the joints turn about y (the shipped z-up leg), ``x,y`` when they turn
    about z (example-robot-data's y-up human), ``y,z`` about x. The out-of-plane
    coordinate is fixed by the model. A model whose joint axis is not a world axis
    cannot use this format: build a :class:`TaskPath` in Python instead.

    Args:
        path: the CSV file.
        robot: the robot.
        frame: the frame that follows the path.
        periodic: ``None`` detects a cycle (last row equal to the first within 1e-9);
            then the last row is dropped and the path closes onto the first.
        theta0: start of the IK at the first row (see :func:`solve_ik`).
        bc_type: boundary condition when not periodic (see :class:`JointTrajectory`).

    Raises:
        TrajectoryError: naming the file and row: a bad header, a bad number, a time
            that does not increase, a sample out of reach or needing a joint outside
            its limits.
    """
    table = _read_table(path)
    frame = task_frame(robot, frame)
    plane = motion_plane(robot, frame)
    cols = _task_columns(plane)
    if cols is None:
        raise TrajectoryError(
            f"a task CSV needs a plane of motion spanned by two world axes; the joints of "
            f"this model turn about {np.round(plane.axis, 6).tolist()}: build a TaskPath "
            "in Python instead", file=table.file)
    head = tuple(h.lower() for h in table.header)
    expected = ("t", cols[0], cols[1], "pitch")
    if len(head) != 4 or head[0] != "t" or set(head) != set(expected):
        raise _header_error(table, f"expected '{','.join(expected)}' (the joints turn "
                                   f"about {np.round(plane.axis, 6).tolist()})")
    idx = [head.index(c) for c in expected]
    vals = table.values[:, idx]
    t = vals[:, 0]
    k_rows = len(t)
    if periodic is None:
        periodic = k_rows >= 3 and _coincide(vals[0, 1:], vals[-1, 1:])
    if periodic:
        if k_rows < 3:
            raise TrajectoryError("a periodic task path needs at least 3 rows (the last "
                                  "one repeats the first)", file=table.file)
        if not _coincide(vals[0, 1:], vals[-1, 1:]):
            raise TrajectoryError("a periodic task path must end where it starts",
                                  row=k_rows, time=float(t[-1]), file=table.file)
    elif k_rows < 2:
        raise TrajectoryError("a trajectory needs at least 2 data rows", file=table.file)
    # the out-of-plane coordinate is the model's (fixed for a planar chain)
    home = robot.frame_position(frame, robot.home)
    position = np.tile(home, (k_rows, 1))
    position[:, [_WORLD_AXES.index(cols[0]), _WORLD_AXES.index(cols[1])]] = vals[:, 1:3]
    n_use = k_rows - 1 if periodic else k_rows
    period = float(t[-1] - t[0]) if periodic else None
    tpath = TaskPath(t=t[:n_use], position=position[:n_use], pitch=vals[:n_use, 3],
                     period=period, frame=frame)
    try:
        theta = solve_ik(robot, tpath, theta0=theta0)
    except TrajectoryError as exc:
        assert exc.time is not None
        row = int(np.searchsorted(t, exc.time)) + 1
        raise TrajectoryError(f"line {table.lines[row - 1]}: {exc.reason}", time=exc.time,
                              row=row, file=table.file) from exc
    if periodic:
        assert period is not None
        tk, th = closed(tpath.t, theta, period)
        traj = JointTrajectory(tk, th, periodic=True, joint_names=robot.joint_names)
    else:
        traj = JointTrajectory(t, theta, periodic=False, joint_names=robot.joint_names,
                               bc_type=bc_type)
    check_joint_limits(robot, traj, file=table.file)
    return traj


def load_trajectory(path: str | Path, robot: CableRobot, *, frame: str | None = None,
                    periodic: bool | None = None) -> JointTrajectory:
    """Read a joint CSV or a task CSV, told apart by the header.

    A header of ``t``, two of ``x``, ``y``, ``z`` and ``pitch`` is a task path
    (:func:`load_task_csv`); anything else is read as a joint CSV
    (:func:`load_joint_csv`), whose header errors then name the expected joints.
    """
    table = _read_table(path)
    if _is_task_header(table.header):
        return load_task_csv(path, robot, frame=frame, periodic=periodic)
    return load_joint_csv(path, robot, periodic=periodic)


def save_joint_csv(path: str | Path,
                   traj: JointTrajectory | tuple[np.ndarray, np.ndarray],
                   joint_names: Sequence[str] | None = None) -> Path:
    """Write a joint-space trajectory as ``t,<joint names>`` [s], [rad].

    A :class:`JointTrajectory` is written as its knots, a periodic one with its closing
    row (equal to the first), so that :func:`load_joint_csv` rebuilds the same spline
    (a non-periodic one with the loader's ``bc_type``). Numbers are written with
    ``repr`` (shortest exact round trip).

    Args:
        path: the file to write (its folder must exist).
        traj: a trajectory, or a pair ``(t (K,), theta (K, n))`` of arrays.
        joint_names: the column names; default the trajectory's names (required for a
            pair of arrays).

    Returns:
        The path written.
    """
    if isinstance(traj, JointTrajectory):
        t, theta = traj.t, traj.theta
        names = tuple(joint_names) if joint_names is not None else traj.joint_names
    else:
        t, theta = (np.asarray(a, dtype=float) for a in traj)
        if joint_names is None:
            raise TrajectoryError("joint_names is required with a pair of arrays")
        names = tuple(joint_names)
        theta = theta.reshape(len(t), -1)
    if theta.shape != (len(t), len(names)):
        raise TrajectoryError(f"{len(names)} joint names for theta of shape {theta.shape}")
    out = Path(path)
    lines = [",".join(("t", *names))]
    lines += [",".join(repr(float(v)) for v in (tk, *row))
              for tk, row in zip(t, theta, strict=True)]
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return out
