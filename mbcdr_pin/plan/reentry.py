r"""Re-entry: a smooth way back onto the reference from a state off it.

At time :math:`t_0` the state :math:`(\theta_0, \dot\theta_0, \ddot\theta_0)` differs from
the reference by :math:`e_0 = \theta_0 - \theta_d(t_0)` (and :math:`\dot e_0`,
:math:`\ddot e_0`). The re-entry reference keeps the task's motion and lets the error
decay along a quintic that starts with the state's error, rate and acceleration and
ends, after a duration D, with all three zero:

.. math::
    \theta_r(t) = \theta_d(t) + e(t), \quad
    e(t) = e_0 H_0(s) + D\,\dot e_0 H_1(s) + D^2\,\ddot e_0 H_2(s), \quad
    s = (t - t_0)/D,

with the quintic Hermite basis :math:`H_0 = 1 - 10 s^3 + 15 s^4 - 6 s^5`,
:math:`H_1 = s - 6 s^3 + 8 s^4 - 3 s^5`, :math:`H_2 = (s^2 - 3 s^3 + 3 s^4 - s^5)/2`.

:func:`plan_reentry` finds the shortest D whose planned tensions stay inside
:math:`[t_{\min} + \mu, t_{\max} - \mu]` (the exact tension margin of
:func:`~mbcdr_pin.tension.margins.tension_margins` at least the margin :math:`\mu`,
sampled along the transition): a geometric scan from :data:`D_MIN`, then bisection
between the last duration that fails and the first that passes. When even
:data:`D_MAX` fails, the plan says so (``feasible`` false) and carries the best margin
found.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Final

import numpy as np
import pinocchio as pin

from ..tension.margins import tension_margins
from .joint_trajectory import JointTrajectory

if TYPE_CHECKING:
    from ..model.robot import CableRobot

__all__ = ["D_MAX", "D_MIN", "Reentry", "plan_reentry", "quintic_decay"]

#: The shortest and the longest re-entry durations tried [s].
D_MIN: Final = 0.02
D_MAX: Final = 2.0
#: Samples of the transition checked for each candidate duration (without a tick).
SAMPLES: Final = 41
#: With a tick: every tick of a candidate up to this many, else this many spread evenly.
MAX_TICKS: Final = 201


def quintic_decay(s: np.ndarray, D: float, e0: np.ndarray, de0: np.ndarray,
                  dde0: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """e, de/dt, d2e/dt2 at the normalised times s in [0, 1] (K,) for a duration D [s]
    (module docs); beyond s = 1 all three are zero."""
    s = np.clip(np.asarray(s, float), 0.0, 1.0)[:, None]
    s2, s3, s4, s5 = s * s, s ** 3, s ** 4, s ** 5
    H = (1 - 10 * s3 + 15 * s4 - 6 * s5, s - 6 * s3 + 8 * s4 - 3 * s5,
         0.5 * (s2 - 3 * s3 + 3 * s4 - s5))
    dH = (-30 * s2 + 60 * s3 - 30 * s4, 1 - 18 * s2 + 32 * s3 - 15 * s4,
          0.5 * (2 * s - 9 * s2 + 12 * s3 - 5 * s4))
    ddH = (-60 * s + 180 * s2 - 120 * s3, -36 * s + 96 * s2 - 60 * s3,
           0.5 * (2 - 18 * s + 36 * s2 - 20 * s3))
    c = (e0, D * de0, D * D * dde0)
    e = np.asarray(H[0] * c[0] + H[1] * c[1] + H[2] * c[2])
    de = np.asarray(dH[0] * c[0] + dH[1] * c[1] + dH[2] * c[2]) / D
    dde = np.asarray(ddH[0] * c[0] + ddH[1] * c[1] + ddH[2] * c[2]) / (D * D)
    return e, de, dde


@dataclass(frozen=True)
class Reentry:
    """A planned re-entry.

    Attributes:
        t0: when it starts [s] (on the task's clock).
        duration: D [s].
        e0, de0, dde0: the error, its rate and acceleration at t0 (n,).
        margin: the worst tension margin along it [N].
        required: the margin it was planned for [N].
        feasible: the margin is met (else ``duration`` is D_MAX and ``margin`` the best).
        evaluations: candidate durations evaluated.
    """

    t0: float
    duration: float
    e0: np.ndarray
    de0: np.ndarray
    dde0: np.ndarray
    margin: float
    required: float
    feasible: bool
    evaluations: int

    @property
    def t_end(self) -> float:
        return self.t0 + self.duration

    def offset(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The error still to remove at the task times t (K,): e, ė, ë (K, n)."""
        s = (np.asarray(t, float) - self.t0) / self.duration
        e, de, dde = quintic_decay(s, self.duration, self.e0, self.de0, self.dde0)
        before = np.asarray(t, float) < self.t0
        if np.any(before):
            e[before], de[before], dde[before] = 0.0, 0.0, 0.0
        return e, de, dde

    def describe(self) -> dict:
        return {"t0_s": self.t0, "duration_s": self.duration,
                "margin_n": self.margin if math.isfinite(self.margin) else None,
                "required_margin_n": self.required, "feasible": self.feasible,
                "evaluations": self.evaluations, "e0": self.e0.tolist()}


Desired = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


def _sample_times(t0: float, D: float, dt: float | None) -> np.ndarray:
    """The times a candidate of duration D is checked at: :data:`SAMPLES` evenly spread,
    or with a tick ``dt`` every tick of the transition (the ones a controller runs), at
    most :data:`MAX_TICKS` of them spread evenly."""
    if dt is None:
        return t0 + np.linspace(0.0, 1.0, SAMPLES) * D
    steps = int(round(D / dt))
    if steps + 1 <= MAX_TICKS:
        return t0 + np.arange(steps + 1) * dt
    return t0 + np.unique(np.round(np.linspace(0.0, steps, MAX_TICKS))) * dt


def _margin(own: CableRobot, data: pin.Data, desired: Desired, t0: float, D: float,
            e0: np.ndarray, de0: np.ndarray, dde0: np.ndarray, dt: float | None,
            speed_max: np.ndarray | None = None) -> float:
    """The worst tension margin along a candidate re-entry of duration D [N]; -inf when
    it leaves the joint limits or exceeds ``speed_max``."""
    t = _sample_times(t0, D, dt)
    th_d, dth_d, ddth_d = desired(t)
    e, de, dde = quintic_decay((t - t0) / D, D, e0, de0, dde0)
    th, dth, ddth = th_d + e, dth_d + de, ddth_d + dde
    if np.any(th < own.lower - 1e-9) or np.any(th > own.upper + 1e-9):
        return -math.inf
    if speed_max is not None and np.any(np.abs(dth) > speed_max):
        return -math.inf
    n, m, K = own.n_dof, own.n_cables, t.size
    W = np.empty((K, n, m))
    U = np.empty((K, n))
    for k in range(K):
        W[k] = own.update(th[k]).J_c.T
        U[k] = pin.rnea(own.model, data, th[k], dth[k], ddth[k]) \
            - own.passive_torque(th[k], dth[k])             # eq. (12) less tau_passive
    return float(np.min(tension_margins(W, U, own.t_min, own.t_max)))


def _accel_duration(e0: np.ndarray, de0: np.ndarray, dde0: np.ndarray,
                    accel_max: float) -> float:
    """The shortest D whose quintic adds at most accel_max of acceleration (bisection on
    D: the peak falls monotonically for an error at rest, and the search brackets it)."""
    s = np.linspace(0.0, 1.0, 201)

    def peak(D: float) -> float:
        return float(np.max(np.abs(quintic_decay(s, D, e0, de0, dde0)[2])))

    lo, hi = 1e-4, D_MAX
    if peak(hi) > accel_max:
        return hi
    for _ in range(60):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if peak(mid) > accel_max else (lo, mid)
        if hi / lo < 1.0 + 1e-6:
            break
    return hi


def plan_reentry(robot: CableRobot, desired: JointTrajectory | Desired, t0: float,
                 theta0: np.ndarray, dtheta0: np.ndarray | None = None,
                 ddtheta0: np.ndarray | None = None, *, margin: float = 10.0,
                 d_min: float = D_MIN, d_max: float = D_MAX, tol: float = 2e-3,
                 dt: float | None = None, accel_max: float | None = None,
                 speed_max: np.ndarray | None = None) -> Reentry:
    r"""The shortest re-entry from the state at ``t0`` onto the task (module docs).

    Args:
        robot: the robot (its bounds and dynamics; the planner uses its own clone).
        desired: the task's joint trajectory, or a function of times (K,) returning the
            task's (theta, dtheta, ddtheta) (K, n) there.
        t0: the start [s], on the task's clock.
        theta0, dtheta0, ddtheta0: the state (n,) (rates default to rest).
        margin: the tension margin the transition must keep [N].
        d_min, d_max: the durations tried [s].
        tol: the bisection stops when the bracket is this short [s].
        dt: a controller tick [s]: durations are whole ticks and the candidates are
            checked at ticks (the samples the controller will run), and the bisection
            stops at one tick.
        accel_max: the largest acceleration the re-entry may add to the task's
            [rad/s² or m/s²] (patient comfort), or None. The quintic's is
            :math:`\max_s |\ddot e|`, which falls as 1/D², so it sets a shortest
            duration, found before the tension search.
        speed_max: the joint speeds (n,) the transition must stay under (the safety
            supervisor's limits), or None.
    """
    evaluate = desired.evaluate if isinstance(desired, JointTrajectory) else desired
    n = robot.n_dof
    th_d, dth_d, ddth_d = (np.asarray(a, float).reshape(n)
                           for a in evaluate(np.array([t0])))
    e0 = np.asarray(theta0, float) - th_d
    de0 = (np.zeros(n) if dtheta0 is None else np.asarray(dtheta0, float)) - dth_d
    dde0 = (np.zeros(n) if ddtheta0 is None else np.asarray(ddtheta0, float)) - ddth_d
    own = robot.clone()
    data = own.model.createData()
    evaluations = 0
    if dt is not None:
        tol = dt                            # to the tick

    def snap(D: float) -> float:
        return D if dt is None else max(1, math.ceil(D / dt - 1e-9)) * dt

    def ok(D: float) -> tuple[bool, float]:
        nonlocal evaluations
        evaluations += 1
        mg = _margin(own, data, evaluate, t0, D, e0, de0, dde0, dt, speed_max)
        return mg >= margin, mg

    if accel_max is not None and accel_max > 0:
        d_min = max(d_min, _accel_duration(e0, de0, dde0, accel_max))
    best = -math.inf
    lo, D = None, snap(d_min)
    while True:
        good, mg = ok(D)
        best = max(best, mg)
        if good:
            break
        lo = D
        if D >= d_max:
            return Reentry(t0, D, e0, de0, dde0, best, margin, False, evaluations)
        D = snap(min(d_max, 1.5 * D))
    hi, hi_margin = D, mg
    if lo is not None:
        while hi - lo > tol * (1.0 + 1e-9):
            mid = snap(0.5 * (lo + hi))
            if mid >= hi or mid <= lo:
                break
            good, mg = ok(mid)
            if good:
                hi, hi_margin = mid, mg
            else:
                lo = mid
    return Reentry(t0, hi, e0, de0, dde0, hi_margin, margin, True, evaluations)
