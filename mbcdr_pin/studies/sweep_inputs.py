"""The inputs every patient of a sweep shares, checked once before the first patient.

A bad cable file, base URDF (the cable file's ``robot:``), trajectory file (its
``task:``) or design frame would fail every patient alike; checked here first, it is one
refusal (status 2) instead of a failing row per patient (status 1).
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["check_shared_inputs"]

#: Sample step of the reference the default design frame is built from [s].
_FRAME_DT = 0.01


def check_shared_inputs(cables: str | Path | None = None, *, design: bool = False,
                        frame: str | Path | None = None) -> None:
    """Load what every patient uses: the cable file with its base robot, the task
    (its trajectory file), and, for a design, the frame (``frame``, else the default one
    of the base robot).

    Raises:
        MbcdrError: the first bad input (a :class:`~mbcdr_pin.exceptions.ConfigError`
            names the file and key), before any patient runs.
    """
    import numpy as np

    from ..config.resources import default_cables
    from ..model.robot import CableRobot
    from ..plan.task import task_trajectory

    robot = CableRobot.from_files(None, cables or default_cables())
    task = task_trajectory(robot)
    if frame is not None:
        from ..config.frame import load_frame

        load_frame(frame)
    elif design:
        from ..analysis.design import default_frame
        from ..plan.reference import build_reference

        t = np.arange(0.0, task.span, _FRAME_DT) if task.span > 0 else np.zeros(1)
        default_frame(robot, build_reference(robot, task.trajectory, t))
