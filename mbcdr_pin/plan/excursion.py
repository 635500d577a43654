r"""The default motion of any model: a smooth periodic excursion around ``home``.

Joint i follows

.. math:: \theta_i(t) = c_i + a_i \sin\!\left(\frac{2\pi t}{P} + \frac{\pi i}{n}\right),
          \qquad a_i = \min(A\,r_i,\ 0.48\,r_i),

with :math:`r_i` the joint's range (upper minus lower limit), A the amplitude fraction
(``task.amplitude``, default 0.2: ±20 % of the range), P the period (default 2.5 s) and
the phase lag :math:`\pi i / n` so that the joints do not move in lockstep. The centre
:math:`c_i` is the home angle, moved just enough to keep the motion
:data:`LIMIT_MARGIN` of the range inside the limits ("clipped to the limits" without
clipping the curve, which would break its smoothness).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Final

import numpy as np

from ..config.sections import DEFAULT_PERIOD, EXCURSION_AMPLITUDE
from .joint_trajectory import JointTrajectory, closed

if TYPE_CHECKING:
    from ..model.robot import CableRobot

__all__ = ["LIMIT_MARGIN", "excursion_parameters", "excursion_trajectory"]

#: The excursion stays this fraction of each joint's range inside its limits [-].
LIMIT_MARGIN: Final = 0.02
#: Knots per period of the spline through the sine [-].
KNOTS: Final = 250


def excursion_parameters(robot: CableRobot, amplitude: float = EXCURSION_AMPLITUDE
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centres c (n,), amplitudes a (n,) and phases (n,) of the excursion [rad or m]."""
    lo, hi = np.asarray(robot.lower, float), np.asarray(robot.upper, float)
    r = hi - lo
    a = np.minimum(amplitude * r, 0.48 * r)
    pad = a + LIMIT_MARGIN * r
    c = np.clip(robot.home, lo + pad, hi - pad)
    n = robot.n_dof
    return c, a, np.pi * np.arange(n) / n


def excursion_trajectory(robot: CableRobot, amplitude: float = EXCURSION_AMPLITUDE,
                         period: float = DEFAULT_PERIOD) -> JointTrajectory:
    """The excursion (module docs) as a periodic C² spline through :data:`KNOTS` knots."""
    c, a, phase = excursion_parameters(robot, amplitude)
    t = np.arange(KNOTS) * (period / KNOTS)
    theta = c + a * np.sin(2.0 * np.pi * t[:, None] / period + phase)
    tk, th = closed(t, theta, period)
    return JointTrajectory(tk, th, periodic=True, joint_names=robot.joint_names)
