r"""The leg's named gait deviations: what an impaired patient walks instead of the task
(the ``patient.intent`` of the cable file; ``docs/patient.md``).

=============  ==============================================================  =======
name           what changes                                                    size
=============  ==============================================================  =======
``stiff-knee`` the knee's flexion above its least value in the cycle is scaled  0.5
               by the size (the share of the flexion kept): the reduced swing
               knee flexion of a stiff-knee gait (Kerrigan et al. 1991)
=============  ==============================================================  =======

A deviation maps one period of the task's joint samples to the deviated samples; it
needs the cable file's ``roles`` (the joint that plays the knee). Generic code asks
:func:`deviation_names` and :func:`deviated_trajectory` and names no joint.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Final

import numpy as np

from ..exceptions import ConfigError
from .joint_trajectory import JointTrajectory, closed

if TYPE_CHECKING:
    from ..model.robot import CableRobot

__all__ = ["DEVIATIONS", "deviated_trajectory", "deviation_names"]

#: Samples per period the deviated trajectory is splined through [-].
SAMPLES: Final = 400


def _stiff_knee(theta: np.ndarray, roles: Mapping[str, int], size: float) -> np.ndarray:
    """The knee's flexion above its least value scaled by ``size`` (module docs)."""
    out = theta.copy()
    k = roles["knee"]
    low = float(np.min(theta[:, k]))
    out[:, k] = low + size * (theta[:, k] - low)
    return out


#: name -> (the role it needs, the default size, the map of one period's samples)
DEVIATIONS: Final[dict[str, tuple[str, float, Callable[..., np.ndarray]]]] = {
    "stiff-knee": ("knee", 0.5, _stiff_knee),
}


def deviation_names() -> tuple[str, ...]:
    """The named deviations."""
    return tuple(DEVIATIONS)


def deviated_trajectory(robot: CableRobot, task: JointTrajectory, name: str,
                        size: float | None = None) -> JointTrajectory:
    """The task's trajectory with the deviation ``name`` of the given size (default:
    the deviation's), as a periodic spline through :data:`SAMPLES` samples per period
    (a task that is not periodic is sampled over its duration)."""
    if name not in DEVIATIONS:
        raise ConfigError(f"unknown deviation (the deviations: {', '.join(DEVIATIONS)})",
                          file=robot.config.file, key="patient.intent", value=name)
    role, default, fn = DEVIATIONS[name]
    roles = robot.config.roles
    if role not in roles:
        raise ConfigError(f"the deviation {name} needs the leg role {role} (roles: in the "
                          "cable file)", file=robot.config.file, key="patient.intent",
                          value=name)
    idx = {r: robot.joint_names.index(j) for r, j in roles.items()}
    span = task.period if task.period is not None else task.duration
    t = task.t0 + span * np.arange(SAMPLES) / SAMPLES
    theta = fn(task.evaluate(t)[0], idx, default if size is None else float(size))
    theta = np.clip(theta, robot.lower, robot.upper)
    if task.periodic:
        tk, th = closed(t, theta, span)
        return JointTrajectory(tk, th, periodic=True, joint_names=robot.joint_names)
    return JointTrajectory(t, theta, periodic=False, joint_names=robot.joint_names)
