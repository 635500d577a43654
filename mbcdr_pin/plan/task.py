"""The task of a run: the motion named by the cable file's ``task:`` section, or a file.

=================  =========================================================================
``excursion``      the default when the file has no ``task:``
                   (:func:`~mbcdr_pin.plan.excursion.excursion_trajectory`)
``gait``           the leg's normative gait (:func:`~mbcdr_pin.plan.gait.gait_trajectory`);
                   needs ``roles``
``trajectory``     a recorded or planned motion: an OpenSim ``.mot``/``.sto``, a C3D, a
                   joint CSV (with or without units), or a task CSV (t,x,z,pitch)
=================  =========================================================================

``--trajectory FILE`` on the command line replaces the section (then only the command
line's preparation flags apply). A joint file is read (:mod:`~mbcdr_pin.plan.
motion_files`), its columns mapped to the joints (:mod:`~mbcdr_pin.plan.motion_map`; the
leg's built-in maps: :mod:`~mbcdr_pin.plan.gait_models`) and prepared
(:mod:`~mbcdr_pin.plan.motion_prep`): a recorded motion (``.mot``, ``.sto``, ``.c3d``, a
CSV whose header carries units, or any file read through a map) is filtered at 6 Hz and
resampled at the control period by default; a plain joint CSV (``t,<joints>`` in SI) is
a planned motion, its rows the spline's knots, not filtered unless asked. ``speed`` and
``repeat`` apply to every task. A file's own times are rebased to start at 0 (a note
says so), so that ``check``, ``run`` and ``view`` all see the same samples.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

import numpy as np

from ..config.leg_roles import LEG_ROLES
from ..config.sections import DEFAULT_PERIOD, EXCURSION_AMPLITUDE, MotionOptions, TaskConfig
from ..exceptions import ConfigError, TrajectoryError
from .joint_trajectory import JointTrajectory

if TYPE_CHECKING:
    from ..model.robot import CableRobot
    from .motion_files import MotionTable
    from .motion_map import ColumnMap
    from .motion_prep import Align

#: The control period the prepared samples default to when the cable file sets none [s]
#: (the default ``dt_control`` of :class:`~mbcdr_pin.sim.options.RunOptions`).
DEFAULT_RESAMPLE_DT: Final = 1e-3
#: The suffixes of recorded motions (filtered and resampled by default).
RECORDED_SUFFIXES: Final = (".mot", ".sto", ".c3d")

__all__ = ["Task", "task_trajectory"]


@dataclass(frozen=True)
class Task:
    """A resolved task: its trajectory, what it is, and notes for the user.

    Attributes:
        trajectory: the joint trajectory, starting at t = 0.
        kind: ``excursion``, ``gait``, ``trajectory`` or ``python`` (given in Python).
        source: the file, or a short description of a built-in motion.
        notes: lines to print (the default excursion used, times rebased).
        file: the trajectory file, if any; sha256: its SHA-256.
        speed: the time scale applied [-]. repeat: the cycles a run plays (``None``: the
            scenario's). cycles: the whole cycles in one period of the trajectory.
        gait_roles: ``{role: joint}`` when the task is a gait cycle of a leg whose cable
            file sets the roles (the clinical figures are drawn then), else ``None``.
        preparation: what was done to a file's samples (JSON-ready).
    """

    trajectory: JointTrajectory
    kind: str
    source: str
    notes: tuple[str, ...] = ()
    file: Path | None = None
    sha256: str | None = None
    speed: float = 1.0
    repeat: int | None = None
    cycles: int = 1
    gait_roles: Mapping[str, str] | None = None
    preparation: Mapping[str, Any] = field(default_factory=dict)

    @property
    def span(self) -> float:
        """One period of a periodic task, else its duration [s]."""
        traj = self.trajectory
        return traj.period if traj.period is not None else traj.duration

    def describe(self) -> dict[str, Any]:
        """JSON-ready, for the Result's metadata and the provenance of ``summary.json``."""
        traj = self.trajectory
        out: dict[str, Any] = {"kind": self.kind, "source": self.source,
                               "file": None if self.file is None else str(self.file),
                               "sha256": self.sha256, "periodic": traj.periodic,
                               "span_s": self.span, "cycles": self.cycles,
                               "speed": self.speed, "repeat": self.repeat}
        if self.gait_roles:
            out["gait_roles"] = dict(self.gait_roles)
        if self.preparation:
            out["preparation"] = dict(self.preparation)
        return out


def task_trajectory(robot: CableRobot, trajectory: str | Path | JointTrajectory | None = None,
                    task: TaskConfig | None = None, motion: MotionOptions | None = None,
                    dt_control: float | None = None) -> Task:
    """Resolve the task: ``trajectory`` (a file or a JointTrajectory) if given, else the
    cable file's ``task:`` (``task``, default the robot's), else the default excursion.

    Args:
        robot: the robot.
        trajectory: a file or a JointTrajectory that replaces the cable file's task.
        task: the task section (default: the robot's cable file's).
        motion: the command line's preparation options; they override the section's
            (which do not apply to a ``trajectory`` given here).
        dt_control: the control period the recorded samples are resampled at [s]
            (default: the cable file's ``simulation.dt_control``, else 1 ms).
    """
    from .excursion import excursion_trajectory

    cfg = robot.config.task if task is None else task
    given = motion if motion is not None else MotionOptions()
    opts = given if trajectory is not None else given.over(cfg.motion)
    if dt_control is None:
        dt_control = robot.config.simulation.dt_control or DEFAULT_RESAMPLE_DT
    if isinstance(trajectory, JointTrajectory):
        _no_file_options(opts, "a JointTrajectory given in Python")
        return _finish(robot, _rebased(trajectory, "python", "a JointTrajectory given in "
                                       "Python"), opts)
    if trajectory is not None:
        return _finish(robot, _from_file(robot, Path(trajectory), opts, dt_control), opts)
    if cfg.type == "trajectory":
        assert cfg.file is not None
        return _finish(robot, _from_file(robot, cfg.file, opts, dt_control), opts)
    _no_file_options(opts, f"the task type '{cfg.type}'")
    period = cfg.period if cfg.period is not None else DEFAULT_PERIOD
    if cfg.type == "gait":
        from .gait import GaitSpec, gait_trajectory

        amp = cfg.amplitude if cfg.amplitude is not None else 1.0
        traj = gait_trajectory(robot, GaitSpec(period=period, amplitude=amp))
        return _finish(robot, Task(traj, "gait", f"normative gait, period {period:g} s, "
                                   f"amplitude {amp:g}", gait_roles=_roles(robot)), opts)
    amp = cfg.amplitude if cfg.amplitude is not None else EXCURSION_AMPLITUDE
    traj = excursion_trajectory(robot, amp, period)
    what = (f"excursion around home, ±{100 * amp:g} % of each joint's range, period "
            f"{period:g} s")
    notes = () if cfg.explicit else (
        f"no task: in the cable file: the default {what} (set task: to choose the motion)",)
    return _finish(robot, Task(traj, "excursion", what, notes), opts)


def _roles(robot: CableRobot) -> dict[str, str] | None:
    roles = robot.config.roles
    return {r: roles[r] for r in LEG_ROLES} if all(r in roles for r in LEG_ROLES) else None


def _no_file_options(opts: MotionOptions, what: str) -> None:
    from ..config.sections import FILE_MOTION_KEYS

    for name in opts.given():
        if name in FILE_MOTION_KEYS or name == "filter_hz":
            flag = "--no-filter/--filter-hz" if name == "filter_hz" else \
                f"--{name.replace('_', '-')}"
            raise ConfigError(f"prepares a trajectory file; the task is {what} (give "
                              "--trajectory FILE)", key=flag, value=getattr(opts, name))


def _finish(robot: CableRobot, task: Task, opts: MotionOptions) -> Task:
    """Apply ``speed`` (unless the file's preparation did) and ``repeat``."""
    from dataclasses import replace

    from .motion_prep import time_scaled

    speed = 1.0 if opts.speed is None else float(opts.speed)
    notes = list(task.notes)
    if speed != task.speed:  # not yet applied
        before = task.span
        task = replace(task, trajectory=time_scaled(task.trajectory, speed / task.speed),
                       speed=speed)
        what = "one cycle" if task.trajectory.periodic else "the motion"
        notes.append(f"speed x{speed:g}: {what} takes {task.span:.3f} s instead of "
                     f"{before:.3f} s")
    if opts.repeat is not None:
        if not task.trajectory.periodic:
            raise ConfigError("repeats a cycle; this motion is not one (its ends differ)",
                              key="--repeat", value=opts.repeat)
        notes.append(f"repeat: a run plays {opts.repeat} cycle{'s' if opts.repeat > 1 else ''}"
                     f" ({opts.repeat * task.span:.3f} s)")
    return replace(task, repeat=opts.repeat, notes=tuple(notes))


def _from_file(robot: CableRobot, path: Path, opts: MotionOptions, dt_control: float) -> Task:
    """Read, map and prepare a trajectory file (module docs)."""
    from .motion_files import file_sha256, has_units, read_motion
    from .motion_prep import DEFAULT_CUTOFF_HZ, PrepSettings, prepare_motion
    from .trajectory_io import _is_task_header, _read_table, load_task_csv

    suffix = path.suffix.lower()
    if not path.is_file():
        raise TrajectoryError("file not found", file=path)
    digest = file_sha256(path)
    recorded = suffix in RECORDED_SUFFIXES
    if not recorded:
        table = _read_table(path)
        if _is_task_header(table.header):
            for name in opts.given():
                if name not in ("speed", "repeat"):
                    raise ConfigError("does not apply to a task CSV (t,x,z,pitch), which the "
                                      "IK solves as it is", key=f"--{name.replace('_', '-')}",
                                      value=getattr(opts, name))
            return _rebased(load_task_csv(path, robot), "trajectory", str(path),
                            file=path.resolve(), sha256=digest)
        recorded = has_units(table.header) or opts.map is not None
    try:
        motion = read_motion(path)
    except ImportError as exc:  # the optional C3D reader: one line with the install command
        raise TrajectoryError(str(exc), file=path) from None
    cmap, notes = _column_map(robot, motion, opts)
    theta, more = map_motion_checked(motion, cmap, robot)
    notes += more
    default_hz = DEFAULT_CUTOFF_HZ if recorded else None
    filter_hz = default_hz if opts.filter_hz is None else \
        (None if opts.filter_hz is False else float(opts.filter_hz))
    settings = PrepSettings(filter_hz=filter_hz,
                            cycle=opts.cycle if opts.cycle is not None else "auto",
                            speed=1.0 if opts.speed is None else float(opts.speed),
                            out_of_range=opts.out_of_range or "refuse",
                            resample_dt=dt_control if recorded else None)
    prep = prepare_motion(robot, motion.t, theta, settings, align=_align(robot), file=path)
    info = {"format": motion.format, "map": cmap.describe(), "map_name": cmap.name,
            **prep.info}
    if opts.side is not None:
        info["side"] = opts.side
    roles = _roles(robot) if prep.periodic else None
    task = _rebased(prep.trajectory, "trajectory", str(path))
    return Task(task.trajectory, task.kind, task.source, (*notes, *prep.notes, *task.notes),
                file=path.resolve(), sha256=digest, speed=settings.speed, cycles=prep.cycles,
                gait_roles=roles, preparation=info)


def map_motion_checked(motion: MotionTable, cmap: ColumnMap,
                       robot: CableRobot) -> tuple[np.ndarray, list[str]]:
    """:func:`~mbcdr_pin.plan.motion_map.map_motion`, plus a note naming the columns it
    leaves unused."""
    from .motion_map import map_motion

    theta, notes = map_motion(motion, cmap, robot)
    used = {c for _, c, _ in cmap.entries}
    unused = [n for n in motion.names if n not in used]
    if unused:
        shown = ", ".join(unused[:6]) + (f", ... ({len(unused)} in all)" if len(unused) > 6
                                         else "")
        notes.append(f"columns not used: {shown}")
    return theta, notes


def _column_map(robot: CableRobot, motion: MotionTable,
                opts: MotionOptions) -> tuple[ColumnMap, list[str]]:
    """The map: ``opts.map``, else the joints' own columns, else a built-in map."""
    from .motion_map import identity_map, parse_map_entries

    joints = robot.joint_names
    if isinstance(opts.map, Mapping):
        if opts.side is not None:
            raise ConfigError("goes with a built-in map (--map gait2392 ...)", key="--side",
                              value=opts.side)
        cmap = parse_map_entries(opts.map, joints)
        return cmap, [f"map: {cmap.text()}"]
    side = opts.side or "right"
    if isinstance(opts.map, str):
        from .gait_models import builtin_map

        cmap = builtin_map(opts.map, side, robot.config.roles)
        return cmap, [f"map: {cmap.name}: {cmap.text()}"]
    ident = identity_map(motion, joints)
    if ident is not None:
        if opts.side is not None:
            raise ConfigError("goes with a built-in map (--map gait2392 ...); the file's "
                              "columns are the joints' names", key="--side", value=opts.side)
        return ident, []
    from .gait_models import guess_builtin_map

    guess = guess_builtin_map(motion, side, robot.config.roles)
    if guess is not None:
        return guess[0], [f"map: {guess[1]}"]
    missing = [j for j in joints if j not in motion.names]
    shown = ", ".join(motion.names[:12]) + (", ..." if len(motion.names) > 12 else "")
    hint = "" if _roles(robot) else " (the built-in maps of the gait models need roles:)"
    raise TrajectoryError(f"the columns ({shown}) do not name every driven joint: missing "
                          f"{', '.join(missing)}; map them with --map "
                          f"{joints[0]}=COLUMN,... or task.map{hint}", file=motion.file)


def _align(robot: CableRobot) -> Align | None:
    """The leg's heel-strike start of a gait cycle, when the cable file sets the roles."""
    roles = _roles(robot)
    if roles is None:
        return None
    from .gait_events import heel_strike_offset

    idx = [robot.joint_names.index(roles[r]) for r in LEG_ROLES]

    def align(t: np.ndarray, theta: np.ndarray, period: float) -> tuple[float, str]:
        offset, corr = heel_strike_offset(t, theta, period, idx)
        return offset, f"heel strike (by the normative curves, correlation {corr:.2f})"

    return align


def _rebased(traj: JointTrajectory, kind: str, source: str, **kw: Any) -> Task:
    if traj.t0 == 0.0:
        return Task(traj, kind, source, **kw)
    t0 = traj.t0
    return Task(traj.shifted(-t0), kind, source,
                (f"the trajectory starts at t = {t0:g} s: its times are rebased to start "
                 "at 0",), **kw)
