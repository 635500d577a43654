r"""The reference trajectory: a gait cycle in task, joint and winch space (sections 2.2, 4).

The paper gives a task-space foot path (its Fig. 3), turns it into joint space under the
physiological joint limits, and then into cable lengths and winch angles by eqs. (6)-(9).
This module does the same, in four steps:

1. **Task space.** :func:`default_foot_path` runs the normative gait joint angles
   (:func:`normative_gait_angles`, textbook keypoints) through the model's forward
   kinematics: the foot frame (``ankle`` by default) traces a closed path in the sagittal
   plane, and the foot pitches about the joint axis. Two position coordinates plus the
   pitch are three task coordinates for the three joints. A :class:`FootPath` can also
   come from a CSV file (:func:`load_foot_csv`).
2. **Joint space.** :func:`solve_ik` turns the path back into joint angles by damped
   least squares on the Pinocchio model, warm-started from the previous sample, inside
   the joint limits ``robot.lower``, ``robot.upper``. :class:`JointTrajectory` fits a
   C² cubic spline :math:`\theta_d(t)` through the samples (periodic for a cycle), so
   :math:`\dot\theta_d` and :math:`\ddot\theta_d` are exact derivatives of one C² curve.
3. **Cable and winch space, exactly.** :func:`build_reference` evaluates, at any times,

   .. math::
       \rho_d = \rho(\theta_d), \qquad
       \dot\rho_d = -J_c \dot\theta_d, \qquad
       \ddot\rho_d = -J_c \ddot\theta_d - \dot J_c \dot\theta_d

   and the winch angles by eqs. (7)-(9), with no finite difference of sampled data, plus
   the inverse dynamics :math:`U = M\ddot\theta_d + N` (eq. 12) and :math:`W = J_c^T`.
4. **Files.** Joint CSVs (``t,<joint names>`` [s], [rad]) and foot CSVs
   (``t,x,z,pitch`` [s], [m], [rad]) are read with every failure reported as a
   :class:`~mbcdr_pin.exceptions.TrajectoryError` that names the file and the 1-based
   data row; :func:`save_joint_csv` writes the joint format.

**The sagittal plane** is the plane normal to the joints' common axis :math:`a`: the
world axis of the first joint at the home posture (the shipped leg turns about
:math:`a = -y`; example-robot-data's human about :math:`+z`). The foot *pitch* is the
rotation of the foot frame about :math:`a`, measured from its orientation at
:math:`\theta = 0`; for the shipped leg it is the foot's absolute pitch, toes up
positive, :math:`\phi = \theta_\text{hip} - \theta_\text{knee} + \theta_\text{ankle}`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from itertools import pairwise
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Final

import numpy as np
import pinocchio as pin
from scipy.interpolate import CubicSpline

from .exceptions import ConfigError, ModelError, TrajectoryError

if TYPE_CHECKING:
    from .model import CableRobot

__all__ = [
    "GAIT_KEYPOINTS_DEG",
    "FootPath",
    "GaitSpec",
    "JointTrajectory",
    "Reference",
    "SagittalPlane",
    "build_reference",
    "check_joint_limits",
    "default_foot_path",
    "default_trajectory",
    "foot_path_from_angles",
    "load_foot_csv",
    "load_joint_csv",
    "load_trajectory",
    "normative_gait_angles",
    "sagittal_plane",
    "save_joint_csv",
    "solve_ik",
]

# --------------------------------------------------------------------------------------
# 1. Normative gait
# --------------------------------------------------------------------------------------
#: Keypoints of the normative sagittal joint angles over one gait cycle, as
#: ``(phase [0-1), angle [deg])`` from heel strike (0). Approximate values of the mean
#: curves of healthy adults at free speed in Perry J. & Burnfield J. M. (2010), *Gait
#: Analysis: Normal and Pathological Function*, 2nd ed., SLACK, ch. 4-7, and Winter D. A.
#: (2009), *Biomechanics and Motor Control of Human Movement*, 4th ed., Wiley (normal
#: gait data, Appendix A), taken near the gait-phase boundaries of Perry & Burnfield
#: (loading response ~12 %, mid stance ~31 %, terminal stance ~50 %, toe-off ~62 %,
#: initial swing ~73-75 %, mid swing ~87 %). Hip flexion, knee flexion and ankle
#: dorsiflexion are positive (PAPER_NOTES, "Signs and units").
GAIT_KEYPOINTS_DEG: Final = MappingProxyType({
    # hip: +30 at heel strike, extends through stance to -10 at the end of terminal
    # stance, back to ~0 at toe-off, flexes to its peak ~35 late in mid swing
    "hip": ((0.00, 30.0), (0.12, 25.0), (0.31, 5.0), (0.50, -10.0), (0.62, 0.0),
            (0.75, 20.0), (0.87, 35.0)),
    # knee: ~5 at heel strike, loading-response peak ~18 near 15 %, ~5 in terminal
    # stance (40 %), ~40 at toe-off, swing peak ~62 near 72 %, ~25 at 87 %, ~5 before
    # the next heel strike
    "knee": ((0.00, 5.0), (0.15, 18.0), (0.40, 5.0), (0.62, 40.0), (0.72, 62.0),
             (0.87, 25.0), (0.95, 5.0)),
    # ankle: 0 at heel strike, ~5 plantarflexion in loading response, ~5 dorsiflexion
    # in mid stance, peak dorsiflexion ~10 near 45 %, peak plantarflexion ~18 at
    # toe-off, back to neutral by mid swing
    "ankle": ((0.00, 0.0), (0.08, -5.0), (0.31, 5.0), (0.45, 10.0), (0.62, -18.0),
              (0.75, -5.0), (0.87, 0.0)),
})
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
    for j, name in enumerate(("hip", "knee", "ankle")):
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


# --------------------------------------------------------------------------------------
# 2. The sagittal plane of a model, and the foot path
# --------------------------------------------------------------------------------------
_WORLD_AXES: Final = "xyz"


@dataclass(frozen=True, eq=False)
class SagittalPlane:
    r"""The plane of motion of a planar limb, seen from one of its frames.

    Attributes:
        axis: unit world axis a of the first joint at the home posture [-]; every joint
            turns about it (or slides in the plane).
        basis: (3, 2) orthonormal world vectors spanning the plane [-].
        normal_index: 0, 1 or 2 when a is the world x, y or z axis (up to sign), else
            ``None``. A foot CSV names the two other world axes.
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


def foot_frame(robot: CableRobot, frame: str | None = None) -> str:
    """The foot frame: ``frame``, or by default the frame of the last controlled joint
    (``ankle`` on the shipped leg, ``left_ankle_Z`` on the human model)."""
    return robot.joint_names[-1] if frame is None else frame


def _frame_id(robot: CableRobot, frame: str | None) -> int:
    frame = foot_frame(robot, frame)
    if not robot.model.existFrame(frame):
        known = sorted({f.name for f in robot.model.frames} - {"universe"})
        raise ModelError(f"unknown frame '{frame}' (the model has: {', '.join(known)})")
    return int(robot.model.getFrameId(frame))


def sagittal_plane(robot: CableRobot, frame: str | None = None) -> SagittalPlane:
    """The plane normal to the common joint axis, computed from the model at home.

    Raises:
        ModelError: an unknown frame, a first joint that does not rotate, or joints
            whose axes are not parallel (the limb is not planar).
    """
    model = robot.model
    frame = foot_frame(robot, frame)
    fid = _frame_id(robot, frame)
    data = model.createData()
    pin.computeJointJacobians(model, data, robot.home)
    pin.updateFramePlacements(model, data)
    omega = data.J[3:, :]  # world joint axes (angular parts of the motion subspaces)
    a = omega[:, 0].copy()
    if np.linalg.norm(a) < 0.5:
        raise ModelError(f"the first joint '{robot.joint_names[0]}' does not rotate: no "
                         "sagittal plane")
    a /= np.linalg.norm(a)
    for k in range(1, robot.n_dof):
        w = omega[:, k]
        if np.linalg.norm(np.cross(w, a)) > 1e-9 or (np.linalg.norm(w) < 0.5
                                                      and abs(data.J[:3, k] @ a) > 1e-9):
            raise ModelError(f"joint '{robot.joint_names[k]}' does not move in the plane "
                             f"normal to {np.round(a, 6).tolist()}: the limb is not planar")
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
    return SagittalPlane(axis=a, basis=basis, normal_index=normal_index, origin=origin,
                         reach=reach, frame=frame, frame_id=fid,
                         rotation0=data.oMf[fid].rotation.copy())


def _as_times(t: np.ndarray, what: str = "t") -> np.ndarray:
    """1-D, finite, strictly increasing times [s]; TrajectoryError naming the sample."""
    tt = np.asarray(t, dtype=float)
    if tt.ndim != 1 or tt.size == 0:
        raise TrajectoryError(f"{what} must be a non-empty 1-D array, got shape {tt.shape}")
    bad = np.flatnonzero(~np.isfinite(tt))
    if bad.size:
        raise TrajectoryError(f"{what} is not finite at sample {bad[0] + 1}", row=None)
    back = np.flatnonzero(np.diff(tt) <= 0.0)
    if back.size:
        k = int(back[0]) + 1
        raise TrajectoryError(f"time does not increase at sample {k + 1} "
                              f"(t = {tt[k]:.6g} s after {tt[k - 1]:.6g} s)", time=float(tt[k]))
    return tt


@dataclass(frozen=True, eq=False)
class FootPath:
    """A task-space path of the foot frame: in-plane position and pitch.

    For a periodic path the samples cover one period without repeating the first one:
    ``t[-1] < t[0] + period``; the path closes from the last sample back to the first.

    Attributes:
        t: sample times (K,) [s], strictly increasing.
        position: the foot-frame origin in the world (K, 3) [m]. Only its in-plane part
            is a target; the out-of-plane coordinate is fixed by the model.
        pitch: the foot's rotation about the joint axis (K,) [rad] (see
            :class:`SagittalPlane`).
        period: the cycle duration [s], or ``None`` if the path is not periodic.
        frame: the name of the model frame that follows the path.
    """

    t: np.ndarray
    position: np.ndarray
    pitch: np.ndarray
    period: float | None
    frame: str

    def __post_init__(self) -> None:
        t = _as_times(self.t)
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


def foot_path_from_angles(robot: CableRobot, t: np.ndarray, theta: np.ndarray,
                          frame: str | None = None, period: float | None = None) -> FootPath:
    """The foot path traced by joint angles, by forward kinematics of the model.

    Args:
        robot: the cable robot (only its Pinocchio model is used).
        t: sample times (K,) [s].
        theta: joint angles (K, n) [rad].
        frame: the foot frame.
        period: the cycle duration [s] when the samples cover one period (the first
            sample not repeated), else ``None``.

    Returns:
        The path; the pitch is unwrapped along the samples (continuous).
    """
    frame = foot_frame(robot, frame)
    plane = sagittal_plane(robot, frame)
    tt = _as_times(t)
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
    return FootPath(t=tt, position=pos, pitch=np.unwrap(pitch), period=period, frame=frame)


def default_foot_path(robot: CableRobot, spec: GaitSpec = GaitSpec(),
                      frame: str | None = None) -> FootPath:
    """The rehabilitation gait cycle in task space (section 4, Fig. 3 of the paper).

    The scaled normative angles (:meth:`GaitSpec.angles`) at ``spec.samples`` phases
    through the forward kinematics of the model: a closed in-plane path of ``frame``
    plus the foot pitch, periodic with ``spec.period``.

    Raises:
        TrajectoryError: the normative angles leave the model's joint limits (reduce
            ``spec.amplitude``); the time of the first such sample is named.
    """
    theta = spec.angles()
    t = spec.phase() * spec.period
    _check_samples_in_limits(robot, t, theta, what="the normative gait (reduce "
                                                    "GaitSpec.amplitude)")
    return foot_path_from_angles(robot, t, theta, frame=frame, period=spec.period)


def _check_samples_in_limits(robot: CableRobot, t: np.ndarray, theta: np.ndarray, *,
                             what: str, file: str | Path | None = None,
                             rows: bool = False) -> None:
    lo, hi = robot.lower - 1e-12, robot.upper + 1e-12
    bad = np.argwhere((theta < lo) | (theta > hi))
    if bad.size:
        k, i = (int(v) for v in bad[0])
        raise TrajectoryError(
            f"{what}: {robot.joint_names[i]} = {theta[k, i]:.6g} rad "
            f"({np.degrees(theta[k, i]):.2f} deg) is outside its limits "
            f"[{np.degrees(robot.lower[i]):.2f}, {np.degrees(robot.upper[i]):.2f}] deg",
            time=float(t[k]), row=k + 1 if rows else None, file=file)


# --------------------------------------------------------------------------------------
# 3. Inverse kinematics
# --------------------------------------------------------------------------------------
def _wrap(angle: float) -> float:
    """An angle in [-pi, pi) [rad]."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _ik_sample(model: pin.Model, data: pin.Data, plane: SagittalPlane, target: np.ndarray,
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


def solve_ik(robot: CableRobot, path: FootPath, theta0: np.ndarray | None = None, *,
             tol: float = 1e-10, max_iter: int = 100, damping: float = 1e-4,
             max_step: float = 0.3) -> np.ndarray:
    r"""Joint angles that put the foot frame on the path, inside the joint limits.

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
        path: the foot path; ``path.frame`` is the controlled frame.
        theta0: the start of the first sample (n,) [rad]; it selects the branch (knee
            flexed or hyperextended). ``None``: the middle of the joint ranges, which
            for a human leg is the flexed-knee branch.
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
    plane = sagittal_plane(robot, path.frame)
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
            fail = _diagnose(robot, model, data, plane, target, pitch_d, best[0], tol,
                             max_iter, damping, max_step, best[1])
            raise TrajectoryError(fail, time=float(path.t[k]))
        out[k] = best[0]
        prev = best[0]
    return out


def _diagnose(robot: CableRobot, model: pin.Model, data: pin.Data, plane: SagittalPlane,
              target: np.ndarray, pitch_d: float, theta: np.ndarray, tol: float,
              max_iter: int, damping: float, max_step: float, err: float) -> str:
    """Why a sample failed: out of reach, a joint limit, or no convergence."""
    where = (f"foot target {np.round(target, 4).tolist()} m, pitch "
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


# --------------------------------------------------------------------------------------
# 4. The joint-space spline
# --------------------------------------------------------------------------------------
_CLOSE_TOL: Final = 1e-6  # [rad] periodic data: last row within this of the first
_COINCIDE_TOL: Final = 1e-9  # [rad] or [m]: first and last rows coincide (autodetect)


class JointTrajectory:
    r"""A C² cubic spline :math:`\theta_d(t)` through joint samples; periodic or not.

    * **Periodic** (``periodic=True``): the last sample closes the cycle and must equal
      the first (within 1e-6 rad; it is then set equal). ``scipy`` ``CubicSpline`` with
      ``bc_type="periodic"``: :math:`\theta, \dot\theta, \ddot\theta` are continuous
      across the wrap; :meth:`evaluate` wraps any time into the cycle.
    * **Not periodic**: ``bc_type="clamped"`` by default, zero joint velocity at both
      ends, so that holding the end value outside ``[t0, t0 + duration]`` (zero rates)
      keeps :math:`\dot\theta_d` continuous (:math:`\ddot\theta_d` jumps there).
      ``bc_type="not-a-knot"`` follows the data's own end slopes instead (then
      :math:`\dot\theta_d` jumps to zero at the ends).

    Args:
        t: knot times (K,) [s], strictly increasing, K >= 2 (>= 3 if periodic).
        theta: joint angles at the knots (K, n) [rad].
        periodic: whether the samples close one cycle.
        joint_names: the names of the n columns (default ``q0``, ``q1``, ...).
        bc_type: boundary condition of a non-periodic spline, ``"clamped"`` or
            ``"not-a-knot"``.

    Attributes:
        t, theta: the knots (copies). period: the cycle [s] or ``None``.
        duration: ``t[-1] - t[0]`` [s]. t0: ``t[0]`` [s]. n_dof, joint_names, periodic.
    """

    def __init__(self, t: np.ndarray, theta: np.ndarray, periodic: bool,
                 joint_names: Sequence[str] | None = None, bc_type: str = "clamped") -> None:
        tt = _as_times(t)
        th = np.array(theta, dtype=float)
        if th.ndim == 1:
            th = th[:, None]
        if th.ndim != 2 or th.shape[0] != tt.size:
            raise TrajectoryError(f"theta must be ({tt.size}, n), got {np.shape(theta)}")
        bad = np.flatnonzero(~np.all(np.isfinite(th), axis=1))
        if bad.size:
            raise TrajectoryError(f"theta is not finite at sample {bad[0] + 1}",
                                  time=float(tt[bad[0]]))
        n = th.shape[1]
        names = tuple(f"q{i}" for i in range(n)) if joint_names is None \
            else tuple(joint_names)
        if len(names) != n:
            raise TrajectoryError(f"{len(names)} joint names for {n} columns")
        if periodic:
            if tt.size < 3:
                raise TrajectoryError("a periodic trajectory needs at least 3 samples "
                                      "(the last one repeats the first)")
            gap = float(np.max(np.abs(th[-1] - th[0])))
            if gap > _CLOSE_TOL:
                raise TrajectoryError(
                    f"a periodic trajectory must end where it starts: the last sample "
                    f"differs from the first by {gap:.3g} rad", time=float(tt[-1]),
                    row=tt.size)
            th[-1] = th[0]
            spline = CubicSpline(tt, th, axis=0, bc_type="periodic")
        else:
            if tt.size < 2:
                raise TrajectoryError("a trajectory needs at least 2 samples")
            if bc_type not in ("clamped", "not-a-knot"):
                raise TrajectoryError(f"bc_type must be 'clamped' or 'not-a-knot', got "
                                      f"{bc_type!r}")
            spline = CubicSpline(tt, th, axis=0, bc_type=bc_type)
        self.t = tt
        self.theta = th
        self.periodic = bool(periodic)
        self.bc_type = "periodic" if periodic else bc_type
        self.joint_names = names
        self.n_dof = n
        self.t0 = float(tt[0])
        self.duration = float(tt[-1] - tt[0])
        self.period: float | None = self.duration if periodic else None
        self._spline = spline
        self._d1 = spline.derivative(1)
        self._d2 = spline.derivative(2)

    def __repr__(self) -> str:
        kind = f"periodic, period {self.period:g} s" if self.periodic else \
            f"{self.bc_type}, duration {self.duration:g} s"
        return (f"JointTrajectory({len(self.t)} knots, {kind}, "
                f"joints {', '.join(self.joint_names)})")

    def evaluate(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r""":math:`\theta_d, \dot\theta_d, \ddot\theta_d` at times t.

        Args:
            t: times [s], any shape.

        Returns:
            Three arrays of shape ``t.shape + (n,)`` [rad], [rad/s], [rad/s²]: (K, n)
            for K times, (n,) for a scalar. A periodic trajectory wraps t into
            ``[t0, t0 + period)``; a non-periodic one holds its first (last) value with
            zero rates before (after) its time span.
        """
        tt = np.asarray(t, dtype=float)
        if self.periodic:
            assert self.period is not None
            tau = self.t0 + np.mod(tt - self.t0, self.period)
            return self._spline(tau), self._d1(tau), self._d2(tau)
        t_end = self.t0 + self.duration
        tau = np.clip(tt, self.t0, t_end)
        theta, dtheta, ddtheta = self._spline(tau), self._d1(tau), self._d2(tau)
        outside = (tt < self.t0) | (tt > t_end)
        if np.any(outside):
            dtheta[outside] = 0.0
            ddtheta[outside] = 0.0
        return theta, dtheta, ddtheta


def check_joint_limits(robot: CableRobot, traj: JointTrajectory, *,
                       file: str | Path | None = None, per_interval: int = 16) -> None:
    """Raise if the spline (not only its knots) leaves the joint limits.

    A cubic spline can overshoot between knots that lie inside the limits but close to
    them. The spline is sampled ``per_interval`` times per knot interval.

    Raises:
        TrajectoryError: naming the time, the joint, and the knot rows around it.
    """
    if traj.n_dof != robot.n_dof:
        raise TrajectoryError(f"the trajectory has {traj.n_dof} joints, the robot "
                              f"{robot.n_dof}", file=file)
    s = np.arange(per_interval) / per_interval
    tau = (traj.t[:-1, None] + np.diff(traj.t)[:, None] * s[None, :]).ravel()
    tau = np.append(tau, traj.t[-1])
    theta = traj._spline(tau)
    lo, hi = robot.lower - 1e-9, robot.upper + 1e-9
    bad = np.argwhere((theta < lo) | (theta > hi))
    if bad.size:
        k, i = (int(v) for v in bad[0])
        row = int(np.searchsorted(traj.t, tau[k], side="right"))
        raise TrajectoryError(
            f"the spline between rows {row} and {min(row + 1, len(traj.t))} overshoots "
            f"the limits of {robot.joint_names[i]}: {np.degrees(theta[k, i]):.3f} deg "
            f"outside [{np.degrees(robot.lower[i]):.2f}, {np.degrees(robot.upper[i]):.2f}]"
            " deg (move the samples away from the limit or sample more densely)",
            time=float(tau[k]), file=file)


def _closed(t: np.ndarray, theta: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Append the wrap sample (t0 + period, theta[0]) to one period of samples."""
    return np.append(t, t[0] + period), np.vstack([theta, theta[:1]])


def default_trajectory(robot: CableRobot, spec: GaitSpec = GaitSpec(),
                       frame: str | None = None) -> JointTrajectory:
    """The default reference: normative angles -> FK foot path -> IK -> periodic spline.

    The inverse kinematics starts from the normative posture at heel strike, so it
    tracks the normative branch and returns the normative angles at the knots (to the
    IK tolerance); the round trip checks that the model can follow the path inside
    its limits.

    Raises:
        TrajectoryError: the path leaves the joint limits or the workspace.
    """
    path = default_foot_path(robot, spec, frame)
    theta = solve_ik(robot, path, theta0=spec.amplitude * normative_gait_angles(0.0)[0])
    t, th = _closed(path.t, theta, spec.period)
    traj = JointTrajectory(t, th, periodic=True, joint_names=robot.joint_names)
    check_joint_limits(robot, traj)
    return traj


# --------------------------------------------------------------------------------------
# 5. Cable and winch space
# --------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Reference:
    """The reference sampled at given times (for example every controller tick).

    Attributes:
        t: times (K,) [s].
        theta, dtheta, ddtheta: joint reference (K, n) [rad, rad/s, rad/s²].
        rho, drho, ddrho: cable lengths and their derivatives (K, m) [m, m/s, m/s²],
            eqs. (2) and (6) differentiated exactly.
        q, dq, ddq: winch angles (K, m) [rad, rad/s, rad/s²], eqs. (7)-(9).
        U: the joint torques of the reference, M θ̈_d + N (K, n) [N m], eq. (12).
        W: the structure matrix J_cᵀ along the reference (K, n, m) [m/rad], eq. (16).
        foot: the desired foot-frame position in the world (K, 3) [m].
    """

    t: np.ndarray
    theta: np.ndarray
    dtheta: np.ndarray
    ddtheta: np.ndarray
    rho: np.ndarray
    drho: np.ndarray
    ddrho: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    U: np.ndarray
    W: np.ndarray
    foot: np.ndarray

    def __len__(self) -> int:
        return int(self.t.size)


def build_reference(robot: CableRobot, traj: JointTrajectory, t: np.ndarray,
                    frame: str | None = None) -> Reference:
    r"""Sample the reference in joint, cable and winch space at times t.

    Per sample, one kinematics pass (``robot.update``) gives :math:`\rho` and
    :math:`J_c`, RNEA gives U, and ``robot.jacobian_derivative_times_velocity`` gives
    :math:`\dot J_c\dot\theta`; then, exactly (no finite differences):

    .. math::
        \dot\rho_d = -J_c\dot\theta_d, \qquad
        \ddot\rho_d = -J_c\ddot\theta_d - \dot J_c\dot\theta_d, \qquad
        q_d = R^{-1}(\rho_d - \rho_0),\ \dot q_d = R^{-1}\dot\rho_d,\
        \ddot q_d = R^{-1}\ddot\rho_d \quad \text{(eqs. 7-9)}.

    Args:
        robot: the cable robot.
        traj: the joint trajectory (its joints in the robot's order).
        t: sample times (K,) [s] (any order; outside the span see
            :meth:`JointTrajectory.evaluate`).
        frame: the frame whose position is reported in ``foot``.
    """
    tt = np.atleast_1d(np.asarray(t, dtype=float))
    if tt.ndim != 1 or not np.all(np.isfinite(tt)):
        raise TrajectoryError("t must be a 1-D array of finite times")
    if traj.n_dof != robot.n_dof:
        raise TrajectoryError(f"the trajectory has {traj.n_dof} joints, the robot "
                              f"{robot.n_dof}")
    fid = _frame_id(robot, frame)
    theta, dtheta, ddtheta = (np.ascontiguousarray(a) for a in traj.evaluate(tt))
    K, n, m = tt.size, robot.n_dof, robot.n_cables
    rho = np.empty((K, m))
    Jc = np.empty((K, m, n))
    jdot = np.empty((K, m))
    U = np.empty((K, n))
    foot = np.empty((K, 3))
    model, data = robot.model, robot.data
    placement = data.oMf[fid]
    for k in range(K):
        st = robot.update(theta[k])  # eq. (2) and eq. (17): rho, J_c in one pass
        rho[k] = st.rho
        Jc[k] = st.J_c
        foot[k] = placement.translation
        U[k] = pin.rnea(model, data, theta[k], dtheta[k], ddtheta[k])  # eq. (12)
        jdot[k] = robot.jacobian_derivative_times_velocity(theta[k], dtheta[k])
    drho = -np.einsum("kmn,kn->km", Jc, dtheta)  # eq. (6): rho_dot = -J_c theta_dot
    ddrho = -np.einsum("kmn,kn->km", Jc, ddtheta) - jdot  # its time derivative
    winch = robot.winch
    return Reference(t=tt, theta=theta, dtheta=dtheta, ddtheta=ddtheta, rho=rho, drho=drho,
                     ddrho=ddrho, q=winch.angles(rho), dq=winch.rates(drho),
                     ddq=winch.accelerations(ddrho), U=U,
                     W=np.ascontiguousarray(Jc.transpose(0, 2, 1)), foot=foot)


# --------------------------------------------------------------------------------------
# 6. Files
# --------------------------------------------------------------------------------------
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
    _check_samples_in_limits(robot, t, theta, what="angle out of limits", file=table.file,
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


def _foot_columns(plane: SagittalPlane) -> tuple[str, str] | None:
    if plane.normal_index is None:
        return None
    cols = [c for i, c in enumerate(_WORLD_AXES) if i != plane.normal_index]
    return cols[0], cols[1]


def _is_foot_header(header: Sequence[str]) -> bool:
    rest = {h.lower() for h in header[1:]}
    return len(header) == 4 and "pitch" in rest and len(rest & set(_WORLD_AXES)) == 2


def load_foot_csv(path: str | Path, robot: CableRobot, frame: str | None = None,
                  periodic: bool | None = None, theta0: np.ndarray | None = None,
                  bc_type: str = "clamped") -> JointTrajectory:
    """Read a task-space foot path and solve it into a joint trajectory.

    Header ``t,x,z,pitch``: time [s], the world coordinates of the foot frame's origin
    in the sagittal plane [m], and the foot pitch about the joint axis [rad] (see
    :class:`SagittalPlane`; for the shipped leg, toes up positive, 0 with the foot
    flat). The two position columns are the world axes that span the sagittal plane:
    ``x,z`` when the joints turn about y (the shipped z-up leg), ``x,y`` when they turn
    about z (example-robot-data's y-up human), ``y,z`` about x. The out-of-plane
    coordinate is fixed by the model. A model whose joint axis is not a world axis
    cannot use this format: build a :class:`FootPath` in Python instead.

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
    frame = foot_frame(robot, frame)
    plane = sagittal_plane(robot, frame)
    cols = _foot_columns(plane)
    if cols is None:
        raise TrajectoryError(
            f"a foot CSV needs a sagittal plane spanned by two world axes; the joints of "
            f"this model turn about {np.round(plane.axis, 6).tolist()}: build a FootPath "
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
            raise TrajectoryError("a periodic foot path needs at least 3 rows (the last "
                                  "one repeats the first)", file=table.file)
        if not _coincide(vals[0, 1:], vals[-1, 1:]):
            raise TrajectoryError("a periodic foot path must end where it starts",
                                  row=k_rows, time=float(t[-1]), file=table.file)
    elif k_rows < 2:
        raise TrajectoryError("a trajectory needs at least 2 data rows", file=table.file)
    # the out-of-plane coordinate is the model's (fixed for a planar chain)
    home = robot.frame_position(frame, robot.home)
    position = np.tile(home, (k_rows, 1))
    position[:, [_WORLD_AXES.index(cols[0]), _WORLD_AXES.index(cols[1])]] = vals[:, 1:3]
    n_use = k_rows - 1 if periodic else k_rows
    period = float(t[-1] - t[0]) if periodic else None
    fpath = FootPath(t=t[:n_use], position=position[:n_use], pitch=vals[:n_use, 3],
                     period=period, frame=frame)
    try:
        theta = solve_ik(robot, fpath, theta0=theta0)
    except TrajectoryError as exc:
        assert exc.time is not None
        row = int(np.searchsorted(t, exc.time)) + 1
        raise TrajectoryError(f"line {table.lines[row - 1]}: {exc.reason}", time=exc.time,
                              row=row, file=table.file) from exc
    if periodic:
        assert period is not None
        tk, th = _closed(fpath.t, theta, period)
        traj = JointTrajectory(tk, th, periodic=True, joint_names=robot.joint_names)
    else:
        traj = JointTrajectory(t, theta, periodic=False, joint_names=robot.joint_names,
                               bc_type=bc_type)
    check_joint_limits(robot, traj, file=table.file)
    return traj


def load_trajectory(path: str | Path, robot: CableRobot, *, frame: str | None = None,
                    periodic: bool | None = None) -> JointTrajectory:
    """Read a joint CSV or a foot CSV, told apart by the header.

    A header of ``t``, two of ``x``, ``y``, ``z`` and ``pitch`` is a foot path
    (:func:`load_foot_csv`); anything else is read as a joint CSV
    (:func:`load_joint_csv`), whose header errors then name the expected joints.
    """
    table = _read_table(path)
    if _is_foot_header(table.header):
        return load_foot_csv(path, robot, frame=frame, periodic=periodic)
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
