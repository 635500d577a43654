r"""Near time-optimal re-entry: the shortest offset trajectory the tension box allows.

The quintic re-entry (:mod:`mbcdr_pin.plan.reentry`) has one shape and one free number,
its duration. This planner keeps the same structure, :math:`\theta_r(t) = \theta_d(t) +
e(t)` from the state at :math:`t_0` onto the moving task, but lets the *shape* of the
error decay be optimised, so that every cable's tension can work near its bound, as a
time-optimal (bang-bang) motion does:

.. math::
    e(t_0 + sD) = \sum_i c_i B_i(s), \qquad s \in [0, 1],

a clamped uniform B-spline of degree :data:`DEGREE` whose first four control points
fix :math:`e, \dot e, \ddot e` and :math:`\dddot e = 0` at the start (the error's
jerk zero: the tensions start with the rate the task asks, not with a step in rate
the winches cannot follow) and whose last four are zero (the same four at the end:
the re-entry ends on the task with the task's acceleration and jerk). The
:data:`FREE` middle control points per joint are the unknowns.

**For one duration D**, the largest worst tension margin :math:`\mu^*(D)` is a linear
program after linearising the joint torque the cables must give about the current
shape (sequential linear programming, :data:`SLP_ITERATIONS` at most):

.. math::
    \max_{c, z, \mu} \mu \quad \text{s.t.} \quad
    T_k = W_k^{+} \bigl(U_k + \partial U_k/\partial c\,\delta c\bigr) + Z_k z_k,\quad
    t_{\min} + \mu \le T_k \le t_{\max} - \mu

at :data:`SAMPLES` points :math:`s_k` (eq. 20 corrected, :math:`W = J_c^T` and
:math:`Z_k` a basis of its null space, :math:`U = M\ddot\theta + N - \tau_p`, eq. 12,
with Pinocchio's RNEA derivatives), with the joint limits, the joint acceleration
bound (the larger of ``accel_max`` and the task's own), the speed limits and, when
given, the drums' tension acceleration (``tension_accel``: the second differences of
the tensions between samples, from the start's measured tensions held at rest) as
linear constraints at the same points, and a trust region on :math:`\delta c`. **The
shortest duration** is found by bisection on D between a duration that fails and one
that passes (the quintic's, which the caller plans first: it is the fallback). The plan
found is then checked exactly, at every controller tick, with the exact margins of
:func:`~mbcdr_pin.tension.margins.tension_margins`; a plan that fails the check is not
returned (the caller keeps the quintic).

What this bounds: rigid cables, tensions as inputs, the margin kept at every sample.
It is the same problem as ``benchmarks/min_reentry_time.py``'s (with the smoothness
and the margin the controller needs), solved in a smaller space: its duration is an
upper bound on that benchmark's at the same margin.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Final

import numpy as np
import pinocchio as pin
from scipy.interpolate import BSpline
from scipy.optimize import linprog

from ..tension.margins import tension_margins

if TYPE_CHECKING:
    from ..model.robot import CableRobot

__all__ = ["DEGREE", "FREE", "SAMPLES", "ShapedReentry", "plan_min_time"]

#: Degree of the error's B-spline (C^{DEGREE-1}: the tensions' rates are continuous).
DEGREE: Final = 5
#: Free control points per joint (between the four the start fixes and the four the end).
FREE: Final = 6
#: Control points the end fixes at zero (e, its rate, acceleration, jerk).
END: Final = 4
#: Points of the transition the linear programs hold the tension box at.
SAMPLES: Final = 28
#: Sequential linear programs per duration at most.
SLP_ITERATIONS: Final = 3
#: The exact check may find this much less margin than the samples before it fails [N].
CHECK_SLACK: Final = 0.0

Desired = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


def _basis(s: np.ndarray, n_ctrl: int) -> tuple[np.ndarray, ...]:
    """B_i(s) and its first three derivatives in s (each (len(s), n_ctrl))."""
    p = DEGREE
    inner = np.linspace(0.0, 1.0, n_ctrl - p + 1)
    knots = np.concatenate([np.zeros(p), inner, np.ones(p)])
    eye = np.eye(n_ctrl)
    spl = BSpline(knots, eye, p, extrapolate=False)
    out = []
    for r in range(4):
        b = spl if r == 0 else spl.derivative(r)
        v = np.nan_to_num(b(np.clip(s, 0.0, 1.0)))
        out.append(v)
    return tuple(out)


@dataclass(frozen=True)
class ShapedReentry:
    """A re-entry of optimised shape (module docs); the same interface as
    :class:`~mbcdr_pin.plan.reentry.Reentry` for :meth:`offset` and :meth:`describe`.

    Attributes:
        t0, duration: start [s] and D [s].
        coef: the control points (n_ctrl, n) of e(s).
        margin: the worst exact margin at the ticks [N]; required: the one asked for.
        evaluations: durations tried; wall_s: the planner's time [s].
    """

    t0: float
    duration: float
    coef: np.ndarray
    e0: np.ndarray
    margin: float
    required: float
    evaluations: int
    wall_s: float
    feasible: bool = True
    kind: str = "min_time"

    @property
    def t_end(self) -> float:
        return self.t0 + self.duration

    def offset(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """e, ė, ë at the task times t (K, n); zero before t0 and after the end."""
        t = np.asarray(t, float)
        s = (t - self.t0) / self.duration
        B0, B1, B2, _ = _basis(s, self.coef.shape[0])
        D = self.duration
        e, de, dde = B0 @ self.coef, B1 @ self.coef / D, B2 @ self.coef / (D * D)
        out = (s < 0.0) | (s > 1.0)
        if np.any(out):
            e[out], de[out], dde[out] = 0.0, 0.0, 0.0
        return e, de, dde

    def describe(self) -> dict:
        return {"shape": self.kind, "t0_s": self.t0, "duration_s": self.duration,
                "margin_n": self.margin if math.isfinite(self.margin) else None,
                "required_margin_n": self.required, "feasible": self.feasible,
                "evaluations": self.evaluations,
                "e0": self.e0.tolist()}


class _Problem:
    """The sampled problem for one start: the fixed control points and the bases."""

    def __init__(self, robot: CableRobot, desired: Desired, t0: float, e0: np.ndarray,
                 de0: np.ndarray, dde0: np.ndarray, *, margin: float,
                 accel_max: float | None, speed_max: np.ndarray | None,
                 T0: np.ndarray | None, tension_accel: np.ndarray | None) -> None:
        self.T0 = T0
        self.tension_accel = tension_accel
        self.robot, self.desired, self.t0 = robot, desired, t0
        self.data = robot.model.createData()
        self.n, self.m = robot.n_dof, robot.n_cables
        self.e0, self.de0, self.dde0 = e0, de0, dde0
        self.margin = margin
        self.accel_max = accel_max
        self.speed_max = speed_max
        self.n_ctrl = 4 + FREE + END
        self.s = (np.arange(SAMPLES) + 1.0) / SAMPLES
        self.B = _basis(self.s, self.n_ctrl)
        # the first four control points from e, e', e'', e''' at s = 0 (in s units)
        B0 = _basis(np.zeros(1), self.n_ctrl)
        self.S0 = np.vstack([b[0, :4] for b in B0])        # (4, 4), lower triangular-ish

    def fixed(self, D: float) -> np.ndarray:
        """The first four control points (4, n) for duration D."""
        rhs = np.vstack([self.e0, D * self.de0, D * D * self.dde0, np.zeros(self.n)])
        return np.linalg.solve(self.S0, rhs)

    def coef(self, D: float, x: np.ndarray) -> np.ndarray:
        c = np.zeros((self.n_ctrl, self.n))
        c[:4] = self.fixed(D)
        c[4:4 + FREE] = x.reshape(FREE, self.n)
        return c

    def linearise(self, D: float, x: np.ndarray) -> tuple[np.ndarray, ...]:
        """At the samples: T_p (K, m), dT_p/dx (K, m, nx), Z (K, m, m-n), and the
        joint position, rate and added acceleration with their dependence on x."""
        n, m, K = self.n, self.m, SAMPLES
        c = self.coef(D, x)
        B0, B1, B2, _ = self.B
        t = self.t0 + self.s * D
        th_d, dth_d, ddth_d = self.desired(t)
        e, de, dde = B0 @ c, B1 @ c / D, B2 @ c / (D * D)
        th, dth, ddth = th_d + e, dth_d + de, ddth_d + dde
        own, model, data = self.robot, self.robot.model, self.data
        nx = FREE * n
        Tp = np.empty((K, m))
        dTp = np.empty((K, m, nx))
        Z = np.empty((K, m, m - n))
        # the free control points' bases: column j of block i multiplies x[i*n + j]
        Bf = [B[:, 4:4 + FREE] for B in (B0, B1, B2)]
        tau_p = own.passive_torque(th, dth)                 # (K, n), elementwise
        for k in range(K):
            pin.computeRNEADerivatives(model, data, th[k], dth[k], ddth[k])
            Mk = np.triu(data.M) + np.triu(data.M, 1).T
            W = own.update(th[k]).J_c.T
            Wp = np.linalg.pinv(W)
            Tp[k] = Wp @ (data.tau - tau_p[k])               # eq. (12) less tau_p
            # dU/dx = (dU/dtheta B0 + dU/ddtheta B1 / D + M B2 / D^2) per free point
            g = (Bf[0][k][:, None, None] * data.dtau_dq
                 + Bf[1][k][:, None, None] * (data.dtau_dv / D)
                 + Bf[2][k][:, None, None] * (Mk / (D * D)))      # (FREE, n, n)
            dTp[k] = Wp @ g.transpose(1, 0, 2).reshape(n, nx)
            if m > n:
                Z[k] = np.linalg.svd(W)[2][n:].T
        return Tp, dTp, Z, th, dth, ddth, np.abs(ddth_d)

    def lp(self, D: float, x: np.ndarray, radius: float) -> tuple[np.ndarray, float] | None:
        """One linear program about x: (the new x, its linearised margin), or None."""
        n, m, K = self.n, self.m, SAMPLES
        nx = FREE * n
        nz = m - n
        Tp, dTp, Z, th, dth, ddth, task_acc = self.linearise(D, x)
        # variables [dx (nx), z (K nz), mu]; maximise mu
        nv = nx + K * nz + 1
        rows_A, rows_b = [], []
        tmin, tmax = self.robot.t_min, self.robot.t_max
        for k in range(K):
            for sign, bound in ((1.0, tmax), (-1.0, -tmin)):
                A = np.zeros((m, nv))
                A[:, :nx] = sign * dTp[k]
                if nz:
                    A[:, nx + k * nz:nx + (k + 1) * nz] = sign * Z[k]
                A[:, -1] = 1.0
                rows_A.append(A)
                rows_b.append(bound - sign * Tp[k])
        # joint limits, added acceleration and speed at the samples: linear in dx
        B0, B1, B2, _ = self.B
        for Bm, val, lo, hi in (
                (B0[:, 4:4 + FREE], th, self.robot.lower, self.robot.upper),
                (B2[:, 4:4 + FREE] / (D * D), ddth,
                 None if self.accel_max is None else -np.maximum(self.accel_max, task_acc),
                 None if self.accel_max is None else np.maximum(self.accel_max, task_acc)),
                (B1[:, 4:4 + FREE] / D, dth,
                 None if self.speed_max is None else -self.speed_max,
                 None if self.speed_max is None else self.speed_max)):
            if lo is None or hi is None:
                continue
            lo_a = np.broadcast_to(lo, (K, n)).reshape(-1)
            hi_a = np.broadcast_to(hi, (K, n)).reshape(-1)
            G = np.kron(Bm, np.eye(n))                      # (K n, nx)
            v = val.reshape(-1)
            fin_hi, fin_lo = np.isfinite(hi_a), np.isfinite(lo_a)
            A = np.zeros((K * n, nv))
            A[:, :nx] = G
            rows_A.append(A[fin_hi])
            rows_b.append((hi_a - v)[fin_hi])
            rows_A.append(-A[fin_lo])
            rows_b.append((v - lo_a)[fin_lo])
        if self.tension_accel is not None:
            # the tensions' second differences between samples (and from the start's
            # tensions, at rest in their rate): what the winches' torque must produce
            h2 = (D / SAMPLES) ** 2
            lim = self.tension_accel * h2
            # -1 stands for the start's tensions (held before it: zero rate)
            seq: list[tuple[int, int, int]] = [(k - 1, k, k + 1) for k in range(1, K - 1)]
            T0 = self.T0
            if T0 is not None:
                seq = [(-1, -1, 0), (-1, 0, 1), *seq]
            for trip in seq:
                A = np.zeros((m, nv))
                const = np.zeros(m)
                for idx, w in zip(trip, (1.0, -2.0, 1.0), strict=True):
                    if idx < 0:
                        assert T0 is not None
                        const += w * T0
                        continue
                    A[:, :nx] += w * dTp[idx]
                    if nz:
                        A[:, nx + idx * nz:nx + (idx + 1) * nz] += w * Z[idx]
                    const += w * Tp[idx]
                rows_A += [A, -A]
                rows_b += [lim - const, lim + const]
        A_ub = np.vstack(rows_A)
        b_ub = np.concatenate([np.ravel(b) for b in rows_b])
        cost = np.zeros(nv)
        cost[-1] = -1.0
        bounds = [(-radius, radius)] * nx + [(None, None)] * (K * nz) + [(None, None)]
        res = linprog(cost, A_ub=A_ub, b_ub=b_ub, bounds=bounds, method="highs")
        if res.status != 0 or res.x is None:
            return None
        return x + res.x[:nx], float(res.x[-1])

    def exact_margin(self, D: float, x: np.ndarray, dt: float) -> float:
        """The worst exact margin at every tick of the candidate [N] (-inf off limits)."""
        own, n, m = self.robot, self.n, self.m
        steps = max(1, int(round(D / dt)))
        t = self.t0 + np.arange(steps + 1) * dt
        sh = ShapedReentry(self.t0, D, self.coef(D, x), self.e0, 0.0, 0.0, 0, 0.0)
        th_d, dth_d, ddth_d = self.desired(t)
        e, de, dde = sh.offset(t)
        th, dth, ddth = th_d + e, dth_d + de, ddth_d + dde
        if np.any(th < own.lower - 1e-9) or np.any(th > own.upper + 1e-9):
            return -math.inf
        if self.speed_max is not None and np.any(np.abs(dth) > self.speed_max):
            return -math.inf
        W = np.empty((t.size, n, m))
        U = np.empty((t.size, n))
        for k in range(t.size):
            W[k] = own.update(th[k]).J_c.T
            U[k] = pin.rnea(own.model, self.data, th[k], dth[k], ddth[k]) \
                - own.passive_torque(th[k], dth[k])
        return float(np.min(tension_margins(W, U, own.t_min, own.t_max)))


def plan_min_time(robot: CableRobot, desired: Desired, t0: float, theta0: np.ndarray,
                  dtheta0: np.ndarray, ddtheta0: np.ndarray, *, margin: float, dt: float,
                  d_max: float, accel_max: float | None = None,
                  speed_max: np.ndarray | None = None,
                  d_min: float = 0.0, T0: np.ndarray | None = None,
                  tension_accel: np.ndarray | None = None) -> ShapedReentry | None:
    """The shortest re-entry of optimised shape (module docs), None if none was found
    that is shorter than ``d_max`` (the quintic's duration, which the caller keeps) and
    passes the exact check at every tick.

    Args:
        robot: the controller's model (the planner works on it; pass a clone).
        desired: the task's (theta, dtheta, ddtheta) at times (K,) -> (K, n) each.
        t0: the start on the task's clock [s]; theta0, dtheta0, ddtheta0: the state.
        margin: the tension margin to keep [N]; dt: the controller tick [s].
        d_max: a duration known to be feasible (the quintic's) [s].
        accel_max: the largest acceleration the re-entry may add (or None).
        speed_max: the joint speeds to stay under (n,) or None.
        d_min: the shortest duration tried [s].
    """
    wall0 = time.perf_counter()
    n = robot.n_dof
    th_d, dth_d, ddth_d = (np.asarray(a, float).reshape(n)
                           for a in desired(np.array([t0])))
    e0 = np.asarray(theta0, float) - th_d
    de0 = np.asarray(dtheta0, float) - dth_d
    dde0 = np.asarray(ddtheta0, float) - ddth_d
    prob = _Problem(robot, desired, t0, e0, de0, dde0, margin=margin, accel_max=accel_max,
                    speed_max=speed_max, T0=None if T0 is None else np.asarray(T0, float),
                    tension_accel=tension_accel)
    evaluations = 0
    scale = max(float(np.max(np.abs(e0))), 1e-6)

    def best_x(D: float, x: np.ndarray) -> tuple[np.ndarray, float]:
        """The SLP's shape and margin at D, from x (the margin is the linearised one at
        the last iterate's linearisation, re-evaluated once)."""
        nonlocal evaluations
        evaluations += 1
        mu = -math.inf
        radius = 2.0 * scale
        for _ in range(SLP_ITERATIONS):
            step = prob.lp(D, x, radius)
            if step is None:
                break
            x_new, mu_new = step
            if np.max(np.abs(x_new - x)) < 1e-4 * scale:
                x, mu = x_new, mu_new
                break
            x, mu = x_new, mu_new
            radius *= 0.5
        return x, mu

    steps_hi = int(math.floor(d_max / dt + 1e-9))
    steps_lo = max(2, int(math.ceil(max(d_min, 0.3 * d_max) / dt - 1e-9)))
    x_hi: np.ndarray | None = None
    x = np.zeros(FREE * n)
    # bisection on whole ticks: lo fails, hi passes (hi = the quintic's, assumed)
    lo, hi = steps_lo - 1, steps_hi
    x_seed = x
    while hi - lo > 1:
        mid = (lo + hi) // 2
        xm, mu = best_x(mid * dt, x_seed)
        if mu >= margin:
            hi, x_hi, x_seed = mid, xm, xm
        else:
            lo = mid
    if x_hi is None:
        return None
    # the exact check at every tick; a tick or two longer when the samples missed a dip
    for extra in range(3):
        D = (hi + extra) * dt
        if extra:
            x_hi, _ = best_x(D, x_hi)
        mg = prob.exact_margin(D, x_hi, dt)
        if mg >= margin - CHECK_SLACK:
            return ShapedReentry(t0, D, prob.coef(D, x_hi), e0, mg, margin, evaluations,
                                 time.perf_counter() - wall0)
        if D >= d_max:
            break
    return None
