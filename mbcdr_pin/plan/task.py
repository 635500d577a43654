"""The task of a run: the motion named by the cable file's ``task:`` section, or a file.

=================  =========================================================================
``excursion``      the default when the file has no ``task:``
                   (:func:`~mbcdr_pin.plan.excursion.excursion_trajectory`)
``gait``           the leg's normative gait (:func:`~mbcdr_pin.plan.gait.gait_trajectory`);
                   needs ``roles``
``trajectory``     a joint or task CSV (:func:`~mbcdr_pin.plan.trajectory_io.load_trajectory`)
=================  =========================================================================

``--trajectory FILE`` on the command line overrides the section. A file's own times are
rebased to start at 0 (a note says so), so that ``check``, ``run`` and ``view`` all see
the same samples.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from ..config.sections import DEFAULT_PERIOD, EXCURSION_AMPLITUDE, TaskConfig
from .joint_trajectory import JointTrajectory

if TYPE_CHECKING:
    from ..model.robot import CableRobot

__all__ = ["Task", "task_trajectory"]


@dataclass(frozen=True)
class Task:
    """A resolved task: its trajectory, what it is, and notes for the user.

    Attributes:
        trajectory: the joint trajectory, starting at t = 0.
        kind: ``excursion``, ``gait``, ``trajectory`` or ``python`` (given in Python).
        source: the file, or a short description of a built-in motion.
        notes: lines to print (the default excursion used, times rebased).
    """

    trajectory: JointTrajectory
    kind: str
    source: str
    notes: tuple[str, ...] = ()

    @property
    def span(self) -> float:
        """One period of a periodic task, else its duration [s]."""
        traj = self.trajectory
        return traj.period if traj.period is not None else traj.duration


def task_trajectory(robot: CableRobot, trajectory: str | Path | JointTrajectory | None = None,
                    task: TaskConfig | None = None) -> Task:
    """Resolve the task: ``trajectory`` (a file or a JointTrajectory) if given, else the
    cable file's ``task:`` (``task``, default the robot's), else the default excursion."""
    from .excursion import excursion_trajectory

    if isinstance(trajectory, JointTrajectory):
        return _rebased(trajectory, "python", "a JointTrajectory given in Python")
    if trajectory is not None:
        return _from_file(robot, Path(trajectory))
    cfg = robot.config.task if task is None else task
    if cfg.type == "trajectory":
        assert cfg.file is not None
        return _from_file(robot, cfg.file)
    period = cfg.period if cfg.period is not None else DEFAULT_PERIOD
    if cfg.type == "gait":
        from .gait import GaitSpec, gait_trajectory

        amp = cfg.amplitude if cfg.amplitude is not None else 1.0
        traj = gait_trajectory(robot, GaitSpec(period=period, amplitude=amp))
        return Task(traj, "gait", f"normative gait, period {period:g} s, amplitude {amp:g}")
    amp = cfg.amplitude if cfg.amplitude is not None else EXCURSION_AMPLITUDE
    traj = excursion_trajectory(robot, amp, period)
    what = (f"excursion around home, ±{100 * amp:g} % of each joint's range, period "
            f"{period:g} s")
    notes = () if cfg.explicit else (
        f"no task: in the cable file: the default {what} (set task: to choose the motion)",)
    return Task(traj, "excursion", what, notes)


def _from_file(robot: CableRobot, path: Path) -> Task:
    from .trajectory_io import load_trajectory

    return _rebased(load_trajectory(path, robot), "trajectory", str(path))


def _rebased(traj: JointTrajectory, kind: str, source: str) -> Task:
    if traj.t0 == 0.0:
        return Task(traj, kind, source)
    t0 = traj.t0
    return Task(traj.shifted(-t0), kind, source,
                (f"the trajectory starts at t = {t0:g} s: its times are rebased to start "
                 "at 0",))
