r"""The physical limit of re-entry: the minimum time from the ``convergence`` start.

The ``convergence`` scenario starts the robot at rest off its reference
(:func:`~mbcdr_pin.sim.scenarios.offset_start`). This script computes the shortest time in
which *any* controller could bring it back onto the moving reference, with rigid cables
whose tensions are the inputs, so that the controller's convergence time can be stated
against the physical limit (issue 11, item 7):

.. math::
    \min_{t_f,\ T(\cdot)} t_f \quad \text{s.t.} \quad
    M(\theta)\ddot\theta + N(\theta, \dot\theta) = U \ \text{(eq. 12)}, \qquad
    U = W(\theta)\,T = J_c(\theta)^T T \ \text{(eq. 16)},

    t_{\min} \le T(t) \le t_{\max} \ \text{(eq. 20)}, \qquad
    \theta_{lower} \le \theta(t) \le \theta_{upper},

    \theta(0) = \theta_0,\ \dot\theta(0) = 0, \qquad
    \theta(t_f) = \theta_d(t_0 + t_f),\ \dot\theta(t_f) = \dot\theta_d(t_0 + t_f),

with :math:`\theta_d` the task's joint trajectory (it keeps moving during the transition)
and :math:`t_0` its start. **Transcription**: Hermite-Simpson collocation in separated form
on N intervals of length :math:`h = t_f / N`, the tensions constant on each interval (as
a controller holds them between ticks). States at the 2N + 1 nodes and midpoints; each
interval has its own accelerations at its start, middle and end, and the dynamics are
imposed implicitly there, :math:`\mathrm{RNEA}(\theta, \dot\theta, \ddot\theta) - J_c^T T
= 0`, so that no mass matrix is inverted. Solved by IPOPT through CasADi, with the
accelerations, rates and :math:`t_f` scaled by what the tension box can do at the start.

Why constant tensions: the optimum is bang-bang (each tension at one bound or the other,
switching a few times), and the usual quadratic tensions of Hermite-Simpson overshoot the
box between the points where a tension switches; on the leg's light foot that overshoot
moves the ankle visibly. With constant tensions the box holds at every instant, the
forward check integrates exactly the inputs that were optimised, and the time found is
that of a realisable motion: an upper bound on the limit (up to the collocation's
accuracy), which decreases towards it as N grows, at first order in h because a switch
falls inside an interval.

**Dynamics**: Pinocchio (4.1) has no CasADi bindings, so :class:`ChainDynamics` writes the
recursive Newton-Euler algorithm of the serial chain in CasADi from the Pinocchio model's
own data (joint placements, motion subspaces, inertias, armature, gravity), and the cable
lengths :math:`\rho_j = \|A_j - B_j(\theta)\|` (eq. 2) from the attachment frames and the
anchors, :math:`J_c = -\partial\rho/\partial\theta` by CasADi's differentiation.
Revolute and prismatic 1-DOF joints, any axis. Before solving, both are compared with
Pinocchio (``pin.rnea``, ``CableRobot.cable_jacobian``) at seeded random states; a
disagreement stops the script (exit 1).

**Initial guess**: the quintic re-entry of :mod:`mbcdr_pin.plan.reentry` (the error decays
along a quintic while the reference moves) over the planner's tension-feasible duration
with zero margin (``--guess-duration`` to choose another), its tensions from the tension
solver. **Check of the result**: the found tensions are integrated forward with
``pin.aba`` by RK4 at a fine step (:data:`FORWARD_SUBSTEPS` per interval), and the final
state is compared with the reference.

The bound is solved twice: with the full box (zero margin) and with the box narrowed by
the default controller's margin (5 % of the smallest :math:`t_{\max} - t_{\min}`,
:func:`~mbcdr_pin.control.smc_reentry.default_joint_gains`) on both sides, the bound the
controller's convergence is judged against. For comparison, the shortest
tension-feasible quintic re-entry, :func:`~mbcdr_pin.plan.reentry.plan_reentry`, with no
margin and with the default margin, and the default controller's own planner,
:func:`~mbcdr_pin.plan.min_time.plan_min_time`, with its settings.

Usage::

    python benchmarks/min_reentry_time.py [--cables FILE] [--intervals 50]

Prints one JSON object:

* ``model``, ``n_dof``, ``n_cables``, ``t_min_n``, ``t_max_n``, ``start_offset`` (joint:
  offset from the reference's start [rad] or [m]), ``reference_start_s``;
* ``min_reentry_time_s``: the minimum re-entry time [s]; ``collocation``,
  ``collocation_intervals``, ``interval_s`` (h), ``ipopt_status``, ``ipopt_iterations``,
  ``solve_wall_s`` (``Opti.solve``, CasADi's set-up of the derivatives included);
* ``min_reentry_time_s_default_margin`` (and ``ipopt_status_default_margin``,
  ``forward_check_final_error_default_margin``,
  ``forward_check_final_rate_error_default_margin``): the bound at the default margin;
  ``planner_reentry_s_default_margin``, ``planner_ratio_to_bound``, ``planner_wall_s``:
  the controller's planner's duration, its ratio to that bound, its wall time;
* ``quintic_reentry_s_margin0``, ``quintic_reentry_s_default_margin`` (and
  ``default_margin_n``, ``quintic_feasible``): the planner's quintic re-entries [s];
  ``reentry_controller_d_min_s``: the shortest re-entry the re-entry controller plans
  whatever the tensions allow, :math:`4/\min\lambda` [s];
* ``dynamics_check_max_error``: the largest disagreement with Pinocchio over the RNEA
  torques [N m or N], cable lengths [m] and J_c [m or -]; ``reference_fit_max_error``:
  the CasADi interpolant of the reference against ``evaluate`` [rad, rad/s];
* ``forward_check_final_error``, ``forward_check_final_rate_error``: the largest joint
  error [rad or m] and rate error [rad/s or m/s] at :math:`t_f` when the found tensions
  are integrated forward; ``wall_s_total``.

Exit status: 0 done; 1 the dynamics disagree with Pinocchio, IPOPT fails, or the forward
check ends farther than ``--final-tol`` from the reference (one line on stderr, after the
JSON when there is one); 2 CasADi is missing or the input is bad (one line on stderr).
CasADi is the optional extra ``limit`` (``pip install -e ".[limit]"``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

try:
    import casadi as ca
except ImportError:  # main() exits 2 with the install command
    ca = None  # type: ignore[assignment]

from mbcdr_pin import CableRobot
from mbcdr_pin.config.resources import default_cables
from mbcdr_pin.control.gains import model_gains
from mbcdr_pin.control.smc_reentry import ACCEL_SHARE, default_joint_gains, tension_accel_limit
from mbcdr_pin.exceptions import MbcdrError
from mbcdr_pin.plan.joint_trajectory import JointTrajectory
from mbcdr_pin.plan.min_time import plan_min_time
from mbcdr_pin.plan.reentry import plan_reentry, quintic_decay
from mbcdr_pin.plan.reference import sampled_reference
from mbcdr_pin.plan.task import task_trajectory
from mbcdr_pin.sim.options import merge_options
from mbcdr_pin.sim.scenarios import offset_start, run_duration
from mbcdr_pin.tension import TensionSolver

#: Agreement required of the CasADi dynamics with Pinocchio, relative to 1 + |value|.
CHECK_TOL = 1e-9
#: Random states of the dynamics check.
CHECK_SAMPLES = 20
#: Step of the grid the reference is interpolated on in CasADi [s].
REFERENCE_GRID_S = 5e-4
#: RK4 steps per collocation interval in the forward check.
FORWARD_SUBSTEPS = 100
INSTALL = 'casadi is missing: pip install -e ".[limit]" (or pip install casadi)'


# --------------------------------------------------------------------------------------
# The chain's dynamics and cable geometry in CasADi
# --------------------------------------------------------------------------------------
def _skew(w: Any) -> Any:
    return ca.vertcat(ca.horzcat(0, -w[2], w[1]), ca.horzcat(w[2], 0, -w[0]),
                      ca.horzcat(-w[1], w[0], 0))


@dataclass(frozen=True)
class _Joint:
    """One 1-DOF joint: parent index, placement in the parent (R, p), motion subspace
    (linear, angular) in its own frame, velocity index, inertia of its body."""

    parent: int
    R: np.ndarray
    p: np.ndarray
    s_lin: np.ndarray
    s_ang: np.ndarray
    revolute: bool
    iv: int
    mass: float
    com: np.ndarray
    inertia: np.ndarray  # rotational inertia at the centre of mass, in the body frame
    armature: float


class ChainDynamics:
    r"""The rigid-body dynamics and cable geometry of a serial chain, in CasADi.

    Built from a Pinocchio model of 1-DOF revolute or prismatic joints (any axis) and,
    optionally, the cable attachment frames of that model and the anchors.

    * :meth:`rnea`: :math:`\tau = M(\theta)\ddot\theta + N(\theta, \dot\theta)` (eq. 12)
      by the recursive Newton-Euler algorithm, in each body's frame, with Pinocchio's
      conventions (motion = (linear, angular), gravity as the base's acceleration
      :math:`-g`, the armature on the diagonal).
    * :meth:`cable_lengths`: :math:`\rho_j = \|A_j - B_j(\theta)\|` (eq. 2);
      :attr:`jacobian`: :math:`J_c = -\partial\rho/\partial\theta` (eqs. 13-17).
    * :attr:`residual`: :math:`\mathrm{RNEA}(\theta,\dot\theta,\ddot\theta) - J_c^T T`,
      zero on the robot's motions (eqs. 12 and 16).

    Args:
        model: the Pinocchio model (every joint one coordinate).
        frames: frame ids of the cable attachment points in ``model`` (m,).
        anchors: the winch exit points A_j in the world (m, 3) [m].

    Raises:
        ValueError: a joint that is neither revolute nor prismatic, a cable on the base.
    """

    def __init__(self, model: pin.Model, frames: tuple[int, ...] = (),
                 anchors: np.ndarray | None = None) -> None:
        data = model.createData()
        pin.forwardKinematics(model, data, pin.neutral(model))
        joints = []
        for i in range(1, model.njoints):
            jm = model.joints[i]
            if jm.nq != 1 or jm.nv != 1:
                raise ValueError(f"joint {model.names[i]} ({jm.shortname()}) has "
                                 f"nq = {jm.nq}, nv = {jm.nv}: only 1-DOF joints")
            S = np.asarray(data.joints[i].S, float).reshape(6)
            lin, ang = S[:3], S[3:]
            if np.linalg.norm(lin) > 1e-12 and np.linalg.norm(ang) > 1e-12:
                raise ValueError(f"joint {model.names[i]} ({jm.shortname()}) is neither "
                                 "revolute nor prismatic")
            Y = model.inertias[i]
            pl = model.jointPlacements[i]
            joints.append(_Joint(int(model.parents[i]), pl.rotation.copy(),
                                 pl.translation.copy(), lin.copy(), ang.copy(),
                                 bool(np.linalg.norm(ang) > 1e-12), int(jm.idx_v),
                                 float(Y.mass), Y.lever.copy(), Y.inertia.copy(),
                                 float(model.armature[jm.idx_v])))
        self.n = model.nv
        self._joints = joints
        self._gravity = np.asarray(model.gravity.vector, float).copy()  # (linear, angular)
        self._frames = [(int(model.frames[f].parentJoint),
                         model.frames[f].placement.translation.copy()) for f in frames]
        if any(joint == 0 for joint, _ in self._frames):
            raise ValueError("a cable is attached to the fixed base: it could do no work")
        self.anchors = np.zeros((0, 3)) if anchors is None else np.asarray(anchors, float)
        if len(self._frames) != len(self.anchors):
            raise ValueError(f"{len(self._frames)} attachment frames for "
                             f"{len(self.anchors)} anchors")
        self.m = len(self._frames)
        n, m = self.n, self.m
        q, v, a = ca.SX.sym("theta", n), ca.SX.sym("dtheta", n), ca.SX.sym("ddtheta", n)
        T = ca.SX.sym("T", m)
        tau = self.rnea(q, v, a)
        self.inverse_dynamics = ca.Function("rnea", [q, v, a], [tau])
        rho = self.cable_lengths(q) if m else ca.SX(0, 1)
        Jc = -ca.jacobian(rho, q)  # eq. (17): J_c = -d rho / d theta
        self.lengths = ca.Function("rho", [q], [rho])
        self.jacobian = ca.Function("J_c", [q], [Jc])
        # eqs. (12) and (16): M ddtheta + N - J_c^T T = 0 on the robot's motions
        self.residual = ca.Function("residual", [q, v, a, T], [tau - Jc.T @ T])

    def _local(self, j: _Joint, qi: Any) -> tuple[Any, Any]:
        """The joint's placement in its parent at coordinate qi: jointPlacement * M_j(qi)."""
        if j.revolute:
            K = _skew(j.s_ang)  # Rodrigues: exp(K qi), the axis is a unit vector
            Rj = ca.DM.eye(3) + ca.sin(qi) * K + (1 - ca.cos(qi)) * (K @ K)
            return j.R @ Rj, ca.DM(j.p)
        return ca.DM(j.R), j.p + j.R @ (j.s_lin * qi)

    def _placements(self, q: Any) -> list[tuple[Any, Any]]:
        """Each joint's placement in its parent (R, p), with x_parent = R x + p."""
        return [self._local(j, q[j.iv]) for j in self._joints]

    def rnea(self, q: Any, v: Any, a: Any) -> Any:
        r"""Joint torques :math:`\tau = M\ddot\theta + N` (eq. 12) [N m or N], (n,)."""
        g = self._gravity
        lin0, ang0 = ca.DM(-g[:3]), ca.DM(-g[3:])  # the base accelerates at -g
        places = self._placements(q)
        vel: list[tuple[Any, Any]] = []
        acc: list[tuple[Any, Any]] = []
        frc: list[list[Any]] = []
        for k, j in enumerate(self._joints):
            R, p = places[k]
            if j.parent == 0:
                vp = (ca.DM.zeros(3), ca.DM.zeros(3))
                ap = (lin0, ang0)
            else:
                vp, ap = vel[j.parent - 1], acc[j.parent - 1]
            qd, qdd = v[j.iv], a[j.iv]
            # motion of the parent seen in this body's frame (SE3 actInv), plus the joint's
            w = R.T @ vp[1] + j.s_ang * qd
            u = R.T @ (vp[0] - ca.cross(p, vp[1])) + j.s_lin * qd
            # a = X a_parent + S qdd + v x (S qd)  (spatial cross product)
            sl, sa = j.s_lin * qd, j.s_ang * qd
            al = R.T @ (ap[0] - ca.cross(p, ap[1])) + j.s_lin * qdd \
                + ca.cross(w, sl) + ca.cross(u, sa)
            aa = R.T @ ap[1] + j.s_ang * qdd + ca.cross(w, sa)
            vel.append((u, w))
            acc.append((al, aa))
            # f = I a + v x* (I v), the body's spatial inertia about its frame's origin
            c, Ic, mass = j.com, j.inertia, j.mass
            hl = mass * (u - ca.cross(c, w))
            hn = Ic @ w + ca.cross(c, hl)
            fl = mass * (al - ca.cross(c, aa))
            fn = Ic @ aa + ca.cross(c, fl)
            frc.append([fl + ca.cross(w, hl), fn + ca.cross(w, hn) + ca.cross(u, hl)])
        tau: list[Any] = [None] * self.n
        for k in range(len(self._joints) - 1, -1, -1):
            j = self._joints[k]
            fl, fn = frc[k]
            tau[j.iv] = ca.dot(j.s_lin, fl) + ca.dot(j.s_ang, fn) + j.armature * a[j.iv]
            if j.parent > 0:  # the parent carries this body's force (SE3 act)
                R, p = places[k]
                f_par = R @ fl
                frc[j.parent - 1][0] += f_par
                frc[j.parent - 1][1] += R @ fn + ca.cross(p, f_par)
        return ca.vertcat(*tau)

    def cable_lengths(self, q: Any) -> Any:
        r""":math:`\rho_j = \|A_j - B_j(\theta)\|` (eq. 2) [m], (m,)."""
        places = self._placements(q)
        world: list[tuple[Any, Any]] = []
        for k, j in enumerate(self._joints):
            R, p = places[k]
            if j.parent == 0:
                world.append((R, p))
            else:
                Rp, pp = world[j.parent - 1]
                world.append((Rp @ R, pp + Rp @ p))
        rho = []
        for (joint, b_local), anchor in zip(self._frames, self.anchors, strict=True):
            Rw, pw = world[joint - 1]
            d = anchor - (pw + Rw @ b_local)
            rho.append(ca.sqrt(ca.dot(d, d)))
        return ca.vertcat(*rho)

    @classmethod
    def from_robot(cls, robot: CableRobot) -> ChainDynamics:
        """The robot's driven chain and cables."""
        return cls(robot.model, tuple(robot._cable_frames), robot.anchors)


def check_against_pinocchio(robot: CableRobot, dyn: ChainDynamics,
                            samples: int = CHECK_SAMPLES, seed: int = 0) -> dict[str, float]:
    """The largest disagreement of ``dyn`` with Pinocchio at seeded random states.

    Configurations uniform within the joint limits (±π where a limit is infinite), rates
    and accelerations standard normal.

    Returns:
        ``rnea`` [N m or N], ``lengths`` [m], ``jacobian``: the largest absolute errors;
        ``relative``: the largest of them relative to 1 + the value's magnitude.
    """
    rng = np.random.default_rng(seed)
    data = robot.model.createData()
    lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    out = {"rnea": 0.0, "lengths": 0.0, "jacobian": 0.0, "relative": 0.0}
    for _ in range(samples):
        q = lo + (hi - lo) * rng.random(robot.n_dof)
        v, a = rng.standard_normal(robot.n_dof), rng.standard_normal(robot.n_dof)
        pairs = {"rnea": (np.asarray(dyn.inverse_dynamics(q, v, a)).ravel(),
                          pin.rnea(robot.model, data, q, v, a)),
                 "lengths": (np.asarray(dyn.lengths(q)).ravel(), robot.cable_lengths(q)),
                 "jacobian": (np.asarray(dyn.jacobian(q)), robot.cable_jacobian(q))}
        for key, (mine, ref) in pairs.items():
            err = float(np.max(np.abs(mine - np.reshape(ref, mine.shape)), initial=0.0))
            out[key] = max(out[key], err)
            scale = 1.0 + float(np.max(np.abs(ref), initial=0.0))
            out["relative"] = max(out["relative"], err / scale)
    return out


# --------------------------------------------------------------------------------------
# The time-optimal problem
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Guess:
    """An initial guess: theta, dtheta, ddtheta at the 2N + 1 collocation points (nodes
    and midpoints, in time order) (2N + 1, n), the tension of each interval T (N, m),
    and the final time tf [s]."""

    theta: np.ndarray
    dtheta: np.ndarray
    ddtheta: np.ndarray
    T: np.ndarray
    tf: float


@dataclass(frozen=True)
class Solution:
    """The solved transcription: ``tf`` [s], theta and dtheta at the 2N + 1 points, the
    tension of each interval T (N, m), IPOPT's status and iterations, ``success``, and
    IPOPT's wall time [s]."""

    tf: float
    theta: np.ndarray
    dtheta: np.ndarray
    T: np.ndarray
    status: str
    iterations: int
    success: bool
    wall_s: float


def reference_functions(traj: JointTrajectory, t0: float, horizon: float,
                        step: float = REFERENCE_GRID_S) -> tuple[Any, Any, float]:
    """CasADi B-spline interpolants of theta_d(t0 + t) and dtheta_d(t0 + t) for t in
    [0, horizon], fitted to ``traj.evaluate`` on a grid of ``step``; and the largest
    error of the fit between the grid points [rad, rad/s]."""
    K = int(np.ceil(horizon / step)) + 1
    grid = np.arange(K) * step
    th, dth, _ = traj.evaluate(t0 + grid)
    f_th = ca.interpolant("theta_d", "bspline", [grid], np.ravel(th))  # row-major: (K, n)
    f_dth = ca.interpolant("dtheta_d", "bspline", [grid], np.ravel(dth))
    mid = grid[:-1] + 0.5 * step
    th_m, dth_m, _ = traj.evaluate(t0 + mid)
    err_th = np.abs(np.asarray(f_th(mid[None, :])).T - th_m)
    err_dth = np.abs(np.asarray(f_dth(mid[None, :])).T - dth_m)
    return f_th, f_dth, float(max(err_th.max(), err_dth.max()))


def _scales(residual: Any, theta0: np.ndarray, dtheta0: np.ndarray, t_min: np.ndarray,
            t_max: np.ndarray, tf: float) -> tuple[np.ndarray, np.ndarray]:
    r"""Per joint, the acceleration that the tension box can change at the start,
    :math:`|W|(t_{\max} - t_{\min}) / M_{ii}`, and the rate it gives over a quarter of
    ``tf`` [s]: from the residual's derivatives in ddtheta (M) and in T (-W)."""
    n, m = len(theta0), len(t_min)
    q, v, a, T = (ca.MX.sym(name, size) for name, size in
                  (("q", n), ("v", n), ("a", n), ("T", m)))
    r = residual(q, v, a, T)
    jac = ca.Function("scales", [q, v, a, T], [ca.jacobian(r, a), ca.jacobian(r, T)])
    M0, minus_W0 = (np.asarray(J, float) for J in
                    jac(theta0, dtheta0, np.zeros(n), 0.5 * (t_min + t_max)))
    acc = (np.abs(minus_W0) @ (t_max - t_min) + 1e-9) / np.maximum(np.abs(np.diag(M0)),
                                                                  1e-12)
    return acc, acc * tf / 4


def solve_min_time(residual: Any, theta0: np.ndarray, dtheta0: np.ndarray,
                   theta_end: Any, dtheta_end: Any, lower: np.ndarray, upper: np.ndarray,
                   t_min: np.ndarray, t_max: np.ndarray, guess: Guess, intervals: int, *,
                   tf_max: float, regularisation: float = 1e-6, max_iter: int = 3000,
                   ipopt: dict[str, Any] | None = None) -> Solution:
    r"""Minimise :math:`t_f` by Hermite-Simpson collocation (module docs) with IPOPT.

    The tensions are constant on each of the N intervals, so that the box holds at every
    instant and not only at the collocation points; each interval has its own
    accelerations at its start, middle and end (the acceleration jumps at a node where
    the tensions do), and the states (theta, dtheta) are continuous.

    Args:
        residual: CasADi function (theta, dtheta, ddtheta, T) -> (n,), zero on the
            dynamics (eqs. 12 and 16).
        theta0, dtheta0: the start state (n,).
        theta_end, dtheta_end: CasADi functions of :math:`t_f` giving the state to reach.
        lower, upper: joint limits (n,); t_min, t_max: the tension box (m,) (eq. 20).
        guess: the initial guess.
        intervals: N.
        tf_max: upper bound on :math:`t_f` [s].
        regularisation: weight of the mean squared tension, scaled to the box's centre
            and half-width, added to :math:`t_f / t_{f,guess}`: it picks one solution
            where the cables are redundant (m > n) and changes :math:`t_f` negligibly.
        max_iter: IPOPT's iteration limit.
        ipopt: more IPOPT options (they override these).
    """
    n, m, N = len(theta0), len(t_min), intervals
    P = 2 * N + 1
    opti = ca.Opti()
    # The solver's unknowns are unit-sized: the accelerations, rates and final time are
    # scaled by what the tension box can do at the start (_scales), the tensions mapped to
    # [0, 1] across the box.
    acc_s, vel_s = _scales(residual, theta0, dtheta0, t_min, t_max, guess.tf)
    Ka, Kv = ca.diag(ca.DM(acc_s)), ca.diag(ca.DM(vel_s))
    X, Vu = opti.variable(n, P), opti.variable(n, P)  # nodes and midpoints, in time order
    A0u, Acu, A1u = opti.variable(n, N), opti.variable(n, N), opti.variable(n, N)
    S = opti.variable(m, N)  # each interval's tensions
    tfu = opti.variable()
    V, A0, Ac, A1, tf = Kv @ Vu, Ka @ A0u, Ka @ Acu, Ka @ A1u, guess.tf * tfu
    span = t_max - t_min
    T = ca.repmat(ca.DM(t_min), 1, N) + ca.repmat(ca.DM(span), 1, N) * S
    h = tf / N
    k, c, e = slice(0, P - 1, 2), slice(1, P, 2), slice(2, P, 2)  # start, middle, end
    # the dynamics at each interval's start, middle and end (eqs. 12 and 16)
    dyn = residual.map(N)
    for Xs, Vs, As in ((X[:, k], V[:, k], A0), (X[:, c], V[:, c], Ac), (X[:, e], V[:, e], A1)):
        opti.subject_to(ca.vec(dyn(Xs, Vs, As, T)) == 0)
    # Hermite-Simpson, separated form: the cubic's value at the midpoint, and Simpson's rule
    opti.subject_to(X[:, c] == 0.5 * (X[:, k] + X[:, e]) + h / 8 * (V[:, k] - V[:, e]))
    opti.subject_to(V[:, c] == 0.5 * (V[:, k] + V[:, e]) + h / 8 * (A0 - A1))
    opti.subject_to(X[:, e] == X[:, k] + h / 6 * (V[:, k] + 4 * V[:, c] + V[:, e]))
    opti.subject_to(V[:, e] == V[:, k] + h / 6 * (A0 + 4 * Ac + A1))
    opti.subject_to(X[:, 0] == theta0)
    opti.subject_to(V[:, 0] == dtheta0)
    opti.subject_to(X[:, -1] == theta_end(tf))
    opti.subject_to(V[:, -1] == dtheta_end(tf))
    opti.subject_to(opti.bounded(0, ca.vec(S), 1))  # eq. (20): t_min <= T <= t_max
    lo, hi = (np.where(np.isfinite(b), b, s * 1e6) for b, s in ((lower, -1), (upper, 1)))
    opti.subject_to(opti.bounded(ca.repmat(ca.DM(lo), 1, P), X, ca.repmat(ca.DM(hi), 1, P)))
    opti.subject_to(opti.bounded(1e-4 / guess.tf, tfu, tf_max / guess.tf))
    opti.minimize(tfu + regularisation * ca.sumsqr(2 * S - 1) / (m * N))

    opti.set_initial(X, guess.theta.T)
    opti.set_initial(Vu, (guess.dtheta / vel_s).T)
    for Au, rows in ((A0u, k), (Acu, c), (A1u, e)):
        opti.set_initial(Au, (guess.ddtheta[rows] / acc_s).T)
    opti.set_initial(S, np.clip((guess.T - t_min) / span, 0.0, 1.0).T)
    opti.set_initial(tfu, 1.0)
    opti.solver("ipopt", {"print_time": False, "expand": False},
                {"print_level": 0, "sb": "yes", "max_iter": max_iter, "tol": 1e-10,
                 "acceptable_tol": 1e-8, **(ipopt or {})})
    t_start = time.perf_counter()
    try:
        sol = opti.solve()
        val = sol.value
    except RuntimeError:  # not converged: report the last iterate
        val = opti.debug.value
    wall = time.perf_counter() - t_start
    stats = opti.stats()
    status = str(stats.get("return_status", "unknown"))
    return Solution(float(val(tf)), np.asarray(val(X), float).reshape(n, P).T,
                    np.asarray(val(V), float).reshape(n, P).T,
                    np.asarray(val(T), float).reshape(m, N).T, status,
                    int(stats.get("iter_count", -1)),
                    status in ("Solve_Succeeded", "Solved_To_Acceptable_Level"), wall)


def quintic_guess(robot: CableRobot, traj: JointTrajectory, t0: float, theta0: np.ndarray,
                  dtheta0: np.ndarray, duration: float, intervals: int,
                  objective: str) -> Guess:
    """The quintic re-entry of ``duration`` [s] (:mod:`mbcdr_pin.plan.reentry`) at the
    2N + 1 collocation points, each interval's tensions from the tension solver at its
    midpoint (clipped to the box where the planned motion is not tensionable)."""
    n, m = robot.n_dof, robot.n_cables
    t = np.linspace(0.0, duration, 2 * intervals + 1)
    th_d0, dth_d0, ddth_d0 = traj.evaluate(np.array([t0]))
    e, de, dde = quintic_decay(t / duration, duration, theta0 - th_d0[0],
                               dtheta0 - dth_d0[0], -ddth_d0[0])
    th_d, dth_d, ddth_d = traj.evaluate(t0 + t)
    th, dth, ddth = th_d + e, dth_d + de, ddth_d + dde
    own = robot.clone()
    data = own.model.createData()
    solver = TensionSolver(n, m, robot.t_min, robot.t_max, objective=objective, method="auto")
    T = np.empty((intervals, m))
    for i in range(intervals):
        j = 2 * i + 1
        U = pin.rnea(own.model, data, th[j], dth[j], ddth[j])  # eq. (12)
        W = own.update(th[j]).J_c.T                            # eq. (16)
        T[i] = np.clip(solver.solve(W, U).T, robot.t_min, robot.t_max)
    return Guess(th, dth, ddth, T, duration)


def forward_check(robot: CableRobot, sol: Solution,
                  substeps: int = FORWARD_SUBSTEPS) -> tuple[np.ndarray, np.ndarray]:
    """Integrate the found tensions (constant on each interval) forward by RK4 with
    ``pin.aba`` from the solution's start; theta and dtheta at :math:`t_f` (n,)."""
    own = robot.clone()
    model, data = own.model, own.model.createData()
    N = sol.T.shape[0]
    dt = sol.tf / N / substeps

    def accel(th: np.ndarray, dth: np.ndarray, T: np.ndarray) -> np.ndarray:
        # eqs. (12) and (16): ddtheta = M^-1 (J_c^T T - N)
        return pin.aba(model, data, th, dth, own.update(th).J_c.T @ T)

    th, dth = sol.theta[0].copy(), sol.dtheta[0].copy()
    for k in range(N):
        T = sol.T[k]
        for _ in range(substeps):
            k1v, k1a = dth, accel(th, dth, T)
            k2v = dth + 0.5 * dt * k1a
            k2a = accel(th + 0.5 * dt * k1v, k2v, T)
            k3v = dth + 0.5 * dt * k2a
            k3a = accel(th + 0.5 * dt * k2v, k3v, T)
            k4v = dth + dt * k3a
            k4a = accel(th + dt * k3v, k4v, T)
            th = th + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
            dth = dth + dt / 6 * (k1a + 2 * k2a + 2 * k3a + k4a)
    return th, dth


# --------------------------------------------------------------------------------------
# The script
# --------------------------------------------------------------------------------------
def _fail(message: str, code: int) -> int:
    print(f"min_reentry_time: {message}", file=sys.stderr)
    return code


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cables", type=Path, default=None,
                        help="the cable file (default: the shipped leg, cables.yaml)")
    parser.add_argument("--intervals", type=int, default=50,
                        help="collocation intervals N (default 50)")
    parser.add_argument("--guess-duration", type=float, default=None,
                        help="duration of the quintic initial guess [s] (default: the "
                             "planner's zero-margin re-entry)")
    parser.add_argument("--max-iter", type=int, default=3000, help="IPOPT's iteration limit")
    parser.add_argument("--final-tol", type=float, default=1e-3,
                        help="largest joint error at t_f in the forward check [rad or m] "
                             "(default 1e-3)")
    args = parser.parse_args(argv)
    if ca is None:
        return _fail(INSTALL, 2)
    if args.intervals < 2:
        return _fail(f"--intervals must be at least 2, got {args.intervals}", 2)
    wall0 = time.perf_counter()
    cables = args.cables if args.cables is not None else default_cables()
    try:
        robot = CableRobot.from_files(None, cables)
        options = merge_options(robot, "convergence")
        task = task_trajectory(robot)
    except (MbcdrError, OSError) as exc:
        return _fail(str(exc).splitlines()[0], 2)
    n, m = robot.n_dof, robot.n_cables
    traj = task.trajectory
    t0 = traj.t0

    # The convergence scenario's start, as run_scenario builds it
    dt = options.dt_control
    K = int(round(run_duration(options, task) / dt)) + 1
    reference = sampled_reference(robot, traj, K, dt)
    x0 = offset_start(robot, reference, options.objective)
    theta0, dtheta0 = x0[:n], x0[n:2 * n]

    dyn = ChainDynamics.from_robot(robot)
    check = check_against_pinocchio(robot, dyn)
    check_max = max(check["rnea"], check["lengths"], check["jacobian"])
    if check["relative"] > CHECK_TOL:
        return _fail(f"the CasADi dynamics disagree with Pinocchio (RNEA {check['rnea']:.3g}, "
                     f"rho {check['lengths']:.3g}, J_c {check['jacobian']:.3g})", 1)

    # the default re-entry controller's settings: its margin, 5 % of the smallest
    # t_max - t_min, and its shortest re-entry, 4 / min(lambda)
    joint_gains = default_joint_gains(robot, model_gains(robot, dt)[0])
    margin = joint_gains.margin
    plan0 = plan_reentry(robot, traj, t0, theta0, dtheta0, np.zeros(n), margin=0.0)
    plan_d = plan_reentry(robot, traj, t0, theta0, dtheta0, np.zeros(n), margin=margin)
    f_th, f_dth, fit_err = reference_functions(
        traj, t0, max(1.0, 4.0 * max(plan0.duration, plan_d.duration)))

    def bound(mu: float, plan: Any) -> tuple[Solution, float, float, float]:
        """The minimum time with the box shrunk by mu on both sides; its forward check."""
        duration = args.guess_duration if args.guess_duration is not None else (
            plan.duration if plan.feasible else 0.1)
        lo, hi = robot.t_min + mu, robot.t_max - mu
        guess = quintic_guess(robot, traj, t0, theta0, dtheta0, duration, args.intervals,
                              options.objective)
        sol = solve_min_time(dyn.residual, theta0, dtheta0, f_th, f_dth, robot.lower,
                             robot.upper, lo, hi, guess, args.intervals,
                             tf_max=max(1.0, 4.0 * duration), max_iter=args.max_iter)
        th_f, dth_f = forward_check(robot, sol)
        th_ref, dth_ref, _ = traj.evaluate(np.array([t0 + sol.tf]))
        return (sol, duration, float(np.max(np.abs(th_f - th_ref[0]))),
                float(np.max(np.abs(dth_f - dth_ref[0]))))

    sol, duration, err, err_rate = bound(0.0, plan0)
    sol_m, _, err_m, err_rate_m = bound(margin, plan_d)
    # the default controller's own planner (mbcdr_pin.plan.min_time) at its margin, with
    # its settings (ReentrySMC._replan), from the same start and its pretension
    q0 = x0[2 * n:2 * n + m]
    T0 = robot.stiffness * np.maximum(
        robot.cable_lengths(theta0) - (robot.winch.rho0 + robot.winch.r * q0), 0.0)
    shaped = plan_min_time(robot.clone(), traj.evaluate, t0, theta0, dtheta0, np.zeros(n),
                           margin=margin, dt=dt, d_max=max(plan_d.duration, joint_gains.d_min),
                           accel_max=ACCEL_SHARE * joint_gains.accel_max, T0=T0,
                           tension_accel=tension_accel_limit(robot, robot.t_max))

    out: dict[str, Any] = {
        "model": str(cables),
        "n_dof": n,
        "n_cables": m,
        "t_min_n": robot.t_min.tolist(),
        "t_max_n": robot.t_max.tolist(),
        "start_offset": {name: float(d) for name, d in
                         zip(robot.joint_names, theta0 - reference.theta[0], strict=True)},
        "reference_start_s": t0,
        "min_reentry_time_s": sol.tf,
        "collocation": "Hermite-Simpson (separated), tensions constant per interval, "
                       "implicit dynamics RNEA - J_c^T T = 0",
        "collocation_intervals": args.intervals,
        "interval_s": sol.tf / args.intervals,
        "ipopt_status": sol.status,
        "ipopt_iterations": sol.iterations,
        "solve_wall_s": sol.wall_s,
        "initial_guess_s": duration,
        "min_reentry_time_s_default_margin": sol_m.tf,
        "ipopt_status_default_margin": sol_m.status,
        "forward_check_final_error_default_margin": err_m,
        "forward_check_final_rate_error_default_margin": err_rate_m,
        "planner_reentry_s_default_margin": None if shaped is None else shaped.duration,
        "planner_ratio_to_bound": None if shaped is None else shaped.duration / sol_m.tf,
        "planner_wall_s": None if shaped is None else shaped.wall_s,
        "quintic_reentry_s_margin0": plan0.duration,
        "quintic_reentry_s_default_margin": plan_d.duration,
        "default_margin_n": margin,
        "quintic_feasible": [plan0.feasible, plan_d.feasible],
        "reentry_controller_d_min_s": joint_gains.d_min,
        "dynamics_check_max_error": check_max,
        "dynamics_check": {k: check[k] for k in ("rnea", "lengths", "jacobian")},
        "reference_fit_max_error": fit_err,
        "forward_check_final_error": err,
        "forward_check_final_rate_error": err_rate,
        "wall_s_total": time.perf_counter() - wall0,
    }
    print(json.dumps(out, indent=1))
    for label, sl, e in (("zero margin", sol, err), ("the default margin", sol_m, err_m)):
        if not sl.success:
            return _fail(f"IPOPT did not converge at {label}: {sl.status} after "
                         f"{sl.iterations} iterations", 1)
        if not e <= args.final_tol:
            return _fail(f"the found tensions at {label}, integrated forward, end {e:.3g} "
                         f"from the reference (more than --final-tol {args.final_tol:g})", 1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
