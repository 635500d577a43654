r"""The leg's normative gait: an application of the planner (task path -> IK -> spline).

``task: {type: gait}`` in a cable file that sets ``roles: {hip, knee, ankle}``:

1. :func:`normative_gait_angles`: smooth periodic curves through the keypoints of
   :data:`~mbcdr_pin.plan.gait_data.GAIT_KEYPOINTS_DEG` (Perry & Burnfield 2010;
   Winter 2009), scaled by :attr:`GaitSpec.amplitude`;
2. :func:`gait_task_path`: their forward kinematics, the task-space path of the foot
   frame (the paper's Fig. 3), periodic with :attr:`GaitSpec.period`;
3. :func:`gait_trajectory`: the path back to joint space by the damped-least-squares IK
   under the joint limits (:func:`~mbcdr_pin.plan.ik.solve_ik`), then a periodic C²
   spline. The round trip checks that the model can follow the path inside its limits.

The role joints get the hip, knee and ankle curves (clinical signs: flexion and
dorsiflexion positive, which the URDF's axes must follow); any other driven joint stays
at its home angle. The IK round trip needs a planar chain of exactly the three role
joints; otherwise the angles are splined directly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING, Final

import numpy as np

from ..config.leg_roles import LEG_ROLES
from ..exceptions import ConfigError
from .gait_data import GAIT_KEYPOINTS_DEG
from .ik import solve_ik
from .joint_trajectory import (
    JointTrajectory,
    check_joint_limits,
    check_samples_in_limits,
    closed,
)
from .task_path import TaskPath, task_path_from_angles

if TYPE_CHECKING:
    from ..model.robot import CableRobot

__all__ = ["GaitSpec", "gait_angles", "gait_task_path", "gait_trajectory",
           "normative_gait_angles"]


_HARMONICS: Final = 10


@lru_cache(maxsize=1)
def _gait_fourier() -> np.ndarray:
    r"""Fourier coefficients (2H+1, 3) of the normative curves [rad].

    Each curve :math:`f(s) = c_0 + \sum_{k=1}^{H} a_k\cos 2\pi k s + b_k \sin 2\pi k s`
    interpolates its keypoints exactly and, among all such series with H = 10, has the
    least bending energy :math:`\int_0^1 f''(s)^2\,ds = \tfrac12\sum_k (2\pi k)^4
    (a_k^2 + b_k^2)` (a band-limited periodic spline): one KKT solve per joint.
    """
    k = 2.0 * np.pi * np.arange(1, _HARMONICS + 1)
    D = np.diag(np.concatenate([[0.0], 0.5 * k**4, 0.5 * k**4]))
    out = np.zeros((2 * _HARMONICS + 1, 3))
    for j, name in enumerate(LEG_ROLES):
        kp = np.array(GAIT_KEYPOINTS_DEG[name])
        A = _fourier_basis(kp[:, 0], 0)
        p = A.shape[0]
        kkt = np.block([[2.0 * D, A.T], [A, np.zeros((p, p))]])
        rhs = np.concatenate([np.zeros(D.shape[0]), np.radians(kp[:, 1])])
        out[:, j] = np.linalg.solve(kkt, rhs)[: D.shape[0]]
    return out


def _fourier_basis(s: np.ndarray, derivative: int) -> np.ndarray:
    """Rows [1, cos 2 pi k s, sin 2 pi k s] (k = 1..H), differentiated ``derivative`` times."""
    w = 2.0 * np.pi * np.arange(1, _HARMONICS + 1)
    arg = np.outer(s, w)
    # d^d/ds^d cos(w s) = w^d cos(w s + d pi/2), same for sin
    shift = 0.5 * np.pi * derivative
    const = np.full((len(s), 1), 1.0 if derivative == 0 else 0.0)
    return np.hstack([const, w**derivative * np.cos(arg + shift),
                      w**derivative * np.sin(arg + shift)])


def normative_gait_angles(phase: np.ndarray | float, derivative: int = 0) -> np.ndarray:
    r"""Normative hip, knee and ankle angles over the gait cycle (K, 3) [rad].

    A smooth periodic curve per joint through the keypoints of
    :data:`GAIT_KEYPOINTS_DEG` (Perry & Burnfield 2010; Winter 2009): a Fourier series of
    10 harmonics that interpolates the keypoints exactly with the least bending energy,

    .. math:: \theta_i(s) = c_{0,i} + \sum_{k=1}^{10} a_{k,i}\cos 2\pi k s
              + b_{k,i}\sin 2\pi k s,

    so the curve is :math:`C^\infty` and 1-periodic in the phase s. Keypoints
    (phase [%]: angle [deg]), approximate means of healthy adults read from Perry &
    Burnfield (2010, *Gait Analysis*, ch. 4-7) and Winter (2009, *Biomechanics and
    Motor Control of Human Movement*, normal gait data):

    ======  ================================================================
    hip     0: +30, 12: +25, 31: +5, 50: -10, 62: 0, 75: +20, 87: +35
    knee    0: 5, 15: 18, 40: 5, 62: 40, 72: 62, 87: 25, 95: 5
    ankle   0: 0, 8: -5, 31: +5, 45: +10, 62: -18, 75: -5, 87: 0
    ======  ================================================================

    Between keypoints the curves reach: hip -10.1 (49 %) to +35.4 (89 %), knee 3.9
    (97 %) to 62.1 (73 %), ankle -18.1 (63 %) to +11.9 (41 %) [deg].

    Args:
        phase: cycle phase s [-], 0 at heel strike; any real value (it wraps).
        derivative: 0 for the angles [rad]; d > 0 for :math:`d^d\theta/ds^d`
            [rad per unit phase^d] (divide by period^d for time derivatives).

    Returns:
        (K, 3) array, columns hip, knee, ankle, for K = ``len(phase)`` (K = 1 for a
        scalar).
    """
    if not isinstance(derivative, (int, np.integer)) or derivative < 0:
        raise ValueError(f"derivative must be a non-negative integer, got {derivative!r}")
    s = np.atleast_1d(np.asarray(phase, dtype=float)).ravel()
    return _fourier_basis(s, int(derivative)) @ _gait_fourier()


@dataclass(frozen=True)
class GaitSpec:
    """The default rehabilitation gait cycle.

    Attributes:
        period: duration of one gait cycle [s]. Rehabilitation on a gait trainer runs
            at 2-3 s per cycle (the default 2.5 s); free walking is about 1.1 s.
        samples: path samples per cycle solved by the inverse kinematics (the knots of
            the periodic spline) [-], at least 8.
        amplitude: scale of the normative joint angles about the upright posture
            (0 = standing still, 1 = normal range) [-], in (0, 1.5]. It scales the stride
            length and the clearance together; early rehabilitation uses 0.5-0.8.
    """

    period: float = 2.5
    samples: int = 200
    amplitude: float = 1.0

    def __post_init__(self) -> None:
        if not (isinstance(self.period, (int, float)) and math.isfinite(self.period)
                and self.period > 0.0):
            raise ConfigError("must be a positive number of seconds", key="period",
                              value=self.period)
        if not isinstance(self.samples, (int, np.integer)) or isinstance(self.samples, bool) \
                or self.samples < 8:
            raise ConfigError("must be an integer >= 8", key="samples", value=self.samples)
        if not (isinstance(self.amplitude, (int, float)) and math.isfinite(self.amplitude)
                and 0.0 < self.amplitude <= 1.5):
            raise ConfigError("must be in (0, 1.5]", key="amplitude", value=self.amplitude)

    def phase(self) -> np.ndarray:
        """The sample phases k / samples, k = 0 .. samples - 1 [-] (the wrap excluded)."""
        return np.arange(self.samples) / self.samples

    def angles(self) -> np.ndarray:
        """Scaled normative angles at :meth:`phase` (samples, 3) [rad]."""
        return self.amplitude * normative_gait_angles(self.phase())



def _role_indices(robot: CableRobot) -> list[int]:
    roles = robot.config.roles
    missing = [r for r in LEG_ROLES if r not in roles]
    if missing:
        raise ConfigError(f"task type 'gait' needs the leg roles {', '.join(LEG_ROLES)}; "
                          f"the cable file's roles: section lacks {', '.join(missing)} "
                          "(or choose task: {type: excursion} or a trajectory file)",
                          file=robot.config.file, key="task.type", value="gait")
    return [robot.joint_names.index(roles[r]) for r in LEG_ROLES]


def gait_angles(robot: CableRobot, spec: GaitSpec = GaitSpec()) -> np.ndarray:
    """The scaled normative angles at the spec's phases for every driven joint
    (samples, n) [rad]: the role joints follow the curves, the others stay at home."""
    idx = _role_indices(robot)
    theta = np.tile(robot.home, (spec.samples, 1))
    theta[:, idx] = spec.angles()
    return theta


def gait_task_path(robot: CableRobot, spec: GaitSpec = GaitSpec(),
                   frame: str | None = None) -> TaskPath:
    """The rehabilitation gait cycle in task space (section 4, Fig. 3 of the paper).

    The scaled normative angles at ``spec.samples`` phases through the forward
    kinematics of the model: a closed in-plane path of ``frame`` (default: the
    end effector) plus its pitch, periodic with ``spec.period``.

    Raises:
        TrajectoryError: the normative angles leave the model's joint limits (reduce
            ``spec.amplitude``); the time of the first such sample is named.
    """
    theta = gait_angles(robot, spec)
    t = spec.phase() * spec.period
    check_samples_in_limits(robot, t, theta, what="the normative gait (reduce the "
                                                   "task amplitude)")
    return task_path_from_angles(robot, t, theta, frame=frame, period=spec.period)


def gait_trajectory(robot: CableRobot, spec: GaitSpec = GaitSpec(),
                    frame: str | None = None) -> JointTrajectory:
    """The gait reference: normative angles -> FK path -> IK -> periodic spline.

    The inverse kinematics starts from the normative posture at heel strike, so it
    tracks the normative branch and returns the normative angles at the knots (to the
    IK tolerance). A chain with driven joints besides the three roles, or a chain that
    is not planar, skips the task-space round trip and splines the angles directly.

    Raises:
        ConfigError: the cable file does not set the three roles.
        TrajectoryError: the path leaves the joint limits or the workspace.
    """
    theta = gait_angles(robot, spec)
    t = spec.phase() * spec.period
    if robot.n_dof == len(LEG_ROLES) and _planar(robot):
        path = gait_task_path(robot, spec, frame)
        theta = solve_ik(robot, path, theta0=theta[0])
    else:
        check_samples_in_limits(robot, t, theta, what="the normative gait (reduce the "
                                                       "task amplitude)")
    tk, th = closed(t, theta, spec.period)
    traj = JointTrajectory(tk, th, periodic=True, joint_names=robot.joint_names)
    check_joint_limits(robot, traj)
    return traj


def _planar(robot: CableRobot) -> bool:
    from ..exceptions import ModelError
    from .task_path import motion_plane

    try:
        motion_plane(robot)
    except ModelError:
        return False
    return True
