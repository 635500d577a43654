r"""The reference in joint, cable and winch space, sampled at given times (section 2.2).

.. math::
    \rho_d = \rho(\theta_d), \qquad
    \dot\rho_d = -J_c \dot\theta_d \quad\text{(eq. 6)}, \qquad
    \ddot\rho_d = -J_c \ddot\theta_d - \dot J_c \dot\theta_d

and the winch angles by eqs. (7)-(9), with no finite difference of sampled data, plus
the joint torque the cables must give, :math:`U = M\ddot\theta_d + N - \tau_{passive}`
(eq. 12 with the passive joint moments, when the controller knows them:
:meth:`~mbcdr_pin.model.robot.CableRobot.passive_torque`), and :math:`W = J_c^T`
(eq. 16). The builder runs on its own clone of the robot (its own Pinocchio Data).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..exceptions import TrajectoryError
from .joint_trajectory import JointTrajectory

if TYPE_CHECKING:
    from ..model.robot import CableRobot

__all__ = ["Reference", "build_reference", "cyclic_rows", "reference_from_samples",
           "sampled_reference"]


@dataclass(frozen=True, eq=False)
class Reference:
    """The reference sampled at given times (for example every controller tick).

    Attributes:
        t: times (K,) [s].
        theta, dtheta, ddtheta: joint reference (K, n) [rad, rad/s, rad/s²].
        rho, drho, ddrho: cable lengths and their derivatives (K, m) [m, m/s, m/s²],
            eqs. (2) and (6) differentiated exactly.
        q, dq, ddq: winch angles (K, m) [rad, rad/s, rad/s²], eqs. (7)-(9).
        U: the joint torques the cables must give along the reference,
            M θ̈_d + N − τ_passive (K, n) [N m], eq. (12) (τ_passive: the passive joint
            moments the controller knows, else 0).
        W: the structure matrix J_cᵀ along the reference (K, n, m) [m/rad], eq. (16).
        ee: the desired position of the end-effector frame in the world (K, 3) [m], or
            ``None`` when the cable file sets no ``end_effector``.
        n_ticks: ``None`` when the arrays hold every sample; else the reference is
            *cyclic*: the arrays hold one period of P samples (``t`` their times) and
            stand for ``n_ticks`` samples, sample k being row ``k mod P``
            (:func:`sampled_reference` builds it for a periodic task, so that a long
            session costs one period of memory). Index it with :meth:`index` and
            :meth:`take`; ``len()`` is the number of samples it stands for.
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
    ee: np.ndarray | None = None
    n_ticks: int | None = None

    def __len__(self) -> int:
        return int(self.t.size) if self.n_ticks is None else int(self.n_ticks)

    @property
    def rows(self) -> int:
        """The samples the arrays hold (one period when cyclic)."""
        return int(self.t.size)

    @property
    def cyclic(self) -> bool:
        """The arrays hold one period, repeated (``n_ticks``)."""
        return self.n_ticks is not None

    def index(self, k: Any) -> Any:
        """The row of sample k (an int or an integer array)."""
        return k % self.t.size if self.n_ticks is not None else k

    def take(self, name: str, start: int, stop: int) -> np.ndarray:
        """Samples [start, stop) of the field ``name`` (a copy)."""
        a = getattr(self, name)
        if self.n_ticks is None:
            return np.array(a[start:stop], dtype=float)
        return np.take(a, np.arange(start, stop) % self.t.size, axis=0)


def build_reference(robot: CableRobot, traj: JointTrajectory, t: np.ndarray) -> Reference:
    r"""Sample the reference in joint, cable and winch space at times t.

    The joint samples come from the trajectory (its exact derivatives); the rest is
    :func:`reference_from_samples`.

    Args:
        robot: the cable robot (the builder works on its own clone).
        traj: the joint trajectory (its joints in the robot's order).
        t: sample times (K,) [s] (any order; outside the span see
            :meth:`JointTrajectory.evaluate`).
    """
    tt = np.atleast_1d(np.asarray(t, dtype=float))
    if tt.ndim != 1 or not np.all(np.isfinite(tt)):
        raise TrajectoryError("t must be a 1-D array of finite times")
    if traj.n_dof != robot.n_dof:
        raise TrajectoryError(f"the trajectory has {traj.n_dof} joints, the robot "
                              f"{robot.n_dof}")
    return reference_from_samples(robot, tt, *traj.evaluate(tt))


def reference_from_samples(robot: CableRobot, t: np.ndarray, theta: np.ndarray,
                           dtheta: np.ndarray, ddtheta: np.ndarray) -> Reference:
    r"""The reference in cable and winch space from joint samples (K, n) and their rates.

    Per sample, one kinematics pass gives :math:`\rho` and :math:`J_c`, RNEA less the
    known passive moments gives U, and
    :math:`\dot J_c\dot\theta` comes from the classical accelerations of the attachment
    points; then, exactly (no finite differences):

    .. math::
        \dot\rho_d = -J_c\dot\theta_d, \qquad
        \ddot\rho_d = -J_c\ddot\theta_d - \dot J_c\dot\theta_d, \qquad
        q_d = R^{-1}(\rho_d - \rho_0),\ \dot q_d = R^{-1}\dot\rho_d,\
        \ddot q_d = R^{-1}\ddot\rho_d \quad \text{(eqs. 7-9)}.

    Runs on its own clone of the robot (a controller that re-plans calls it mid-run).
    """
    tt = np.atleast_1d(np.asarray(t, dtype=float))
    own = robot.clone()
    model, data = own.model, own.data
    theta, dtheta, ddtheta = (np.ascontiguousarray(a, dtype=float)
                              for a in (theta, dtheta, ddtheta))
    K, n, m = tt.size, robot.n_dof, robot.n_cables
    if theta.shape != (K, n) or dtheta.shape != (K, n) or ddtheta.shape != (K, n):
        raise TrajectoryError(f"the joint samples must have shape ({K}, {n})")
    rho = np.empty((K, m))
    Jc = np.empty((K, m, n))
    jdot = np.empty((K, m))
    U = np.empty((K, n))
    ee = None
    if robot.end_effector is not None:
        ee = np.empty((K, 3))
        placement = data.oMf[model.getFrameId(robot.end_effector)]
    for k in range(K):
        st = own.update(theta[k])  # eq. (2) and eq. (17): rho, J_c in one pass
        rho[k] = st.rho
        Jc[k] = st.J_c
        if ee is not None:
            ee[k] = placement.translation
        # eq. (12), less the passive moments the controller knows: M + N = J_c^T T + tau_p
        U[k] = pin.rnea(model, data, theta[k], dtheta[k], ddtheta[k]) \
            - own.passive_torque(theta[k], dtheta[k])
        jdot[k] = own.jdot_dtheta(theta[k], dtheta[k])
    drho = -np.einsum("kmn,kn->km", Jc, dtheta)  # eq. (6): rho_dot = -J_c theta_dot
    ddrho = -np.einsum("kmn,kn->km", Jc, ddtheta) - jdot  # its time derivative
    winch = robot.winch
    return Reference(t=tt, theta=theta, dtheta=dtheta, ddtheta=ddtheta, rho=rho, drho=drho,
                     ddrho=ddrho, q=winch.angles(rho), dq=winch.rates(drho),
                     ddq=winch.accelerations(ddrho), U=U,
                     W=np.ascontiguousarray(Jc.transpose(0, 2, 1)), ee=ee)


def sampled_reference(robot: CableRobot, traj: JointTrajectory, K: int,
                      dt: float) -> Reference:
    """The reference at the ticks ``t0 + k dt``, k = 0..K-1 (t0: the trajectory's start).

    A periodic trajectory whose period is a whole number of ticks P < K is built for
    one period and returned *cyclic* (:class:`Reference` ``n_ticks = K``): sample k is
    row ``k mod P``. Its samples agree with a direct evaluation to rounding (about 1e-11
    in the winch accelerations, from wrapping t into the cycle), its set-up is one
    period's whatever the run's length, and so is its memory. The returned times start
    at 0.
    """
    n_per = cyclic_rows(traj, K, dt)
    if n_per is None:
        ref = build_reference(robot, traj, traj.t0 + np.arange(K) * dt)
        return _with_times(ref, np.arange(K) * dt)
    one = build_reference(robot, traj, traj.t0 + np.arange(n_per) * dt)
    return replace(_with_times(one, np.arange(n_per) * dt), n_ticks=int(K))


def cyclic_rows(traj: JointTrajectory, K: int, dt: float) -> int | None:
    """The rows of the cyclic reference :func:`sampled_reference` builds for K ticks of
    ``dt``: the period in ticks when the trajectory is periodic with a whole number P < K
    of ticks per period, else None (the reference then holds every tick)."""
    period = traj.period
    n_per = None if period is None else period / dt
    if n_per is None or abs(n_per - round(n_per)) > 1e-9 * n_per or round(n_per) >= K:
        return None
    return int(round(n_per))


def _with_times(ref: Reference, t: np.ndarray) -> Reference:
    return replace(ref, t=t)
