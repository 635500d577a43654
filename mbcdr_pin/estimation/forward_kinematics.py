r"""The chain's posture from the winch encoders and the load cells (forward kinematics).

Each taut cable's length is what its winch paid out plus its stretch, and the stretch is
what its load cell reads through the cable law (the plant's one-way spring and damper,
:mod:`mbcdr_pin.sim.plant`, :math:`T = k\delta + c\dot\delta` while taut):

.. math::
    \rho_j(\theta) = \rho_{0j} + r_j q_j + \delta_j, \qquad
    \tau_j \dot\delta_j + \delta_j = T_j / k_j, \quad \tau_j = c_j / k_j

(eqs. 2, 3 and the cable law). The stretch is the load cell's reading over k through a
first-order lag of time constant c/k, integrated exactly for a reading that varies
linearly between samples; it needs no estimate of the rates. (Taking
:math:`\dot\delta` from the estimated joint rate instead feeds the estimate back into
itself with a gain of about :math:`c / (k\,\Delta t)`, which is 1 for the shipped
cables: unstable.)

With m ≥ n + 1 taut cables the m equations over-determine the n joints;
:class:`ForwardKinematicsEstimator` solves them in the least-squares sense by
Gauss-Newton, :math:`\Delta\theta = J_c^{+} (\rho(\theta) - \rho^\star)` (since
:math:`\partial\rho/\partial\theta = -J_c`, eq. 17), warm-started from the previous
tick's estimate advanced by its rate, with a bounded number of iterations per tick. The
rate :math:`\hat{\dot\theta}` is the encoders' rate filter on :math:`\hat\theta`, so
that it lags as :math:`\hat{\dot q}` does.

A cable whose load cell reads less than :data:`TAUT_TENSION` is left out (a slack cable's
length says nothing of the posture); with fewer than n taut cables the estimate follows
the model's dynamics under the measured tensions until enough cables are taut again.

Using the encoders alone, with the tensions assumed equal to the planned ones, makes
the estimate depend on the controller's own plan (circular); the load cells break that.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Final

import numpy as np
import pinocchio as pin

from ..model import chain_kernel
from ..model.robot import CableRobot
from . import fk_kernel
from .noise import KalmanGain
from .rate_filter import RateFilter

__all__ = ["EXACT_STEP", "TAUT_TENSION", "ForwardKinematicsEstimator"]

#: A cable whose load cell reads less than this is not used [N].
TAUT_TENSION: Final = 2.0
#: A quasi-Newton step longer than this is followed by exact steps [rad or m].
EXACT_STEP: Final = 1e-3


class ForwardKinematicsEstimator:
    r"""Gauss-Newton forward kinematics from encoders and load cells (module docs).

    Each tick (:meth:`update`): the stretch filter, the prediction
    :math:`\hat\theta^- = \hat\theta_{k-1} + \hat{\dot\theta}_{k-1}\Delta t`, then at
    most ``max_iter`` Gauss-Newton steps. A step uses either the exact
    :math:`J_c(\hat\theta)^{+}` (one kinematics pass with the Jacobian, then a least
    squares solve), or, when the caller passes one, a pseudo-inverse taken along its
    reference (``pinv``, quasi-Newton: only the lengths are computed, which is several
    times cheaper; the step's contraction factor is then about the distance to the
    reference times the curvature of ρ, 1e-3 or less near the reference). A quasi-Newton
    step longer than :data:`EXACT_STEP` is followed by exact steps.

    Args:
        robot: the robot (the estimator works on its own clone).
        dt: the sample time [s] (the controller period).
        cutoff_hz: the rate filter's cutoff [Hz] (the encoders'), or None.
        max_iter: Gauss-Newton iterations per tick at most (>= 1).
        tol: an exact step shorter than this ends the iterations [rad or m].

    Attributes:
        theta, dtheta: the estimate (n,) and its rate (buffers, views of :attr:`x`).
        x: ``[theta, dtheta]`` (2n,) in one buffer.
        iterations: the iterations of the last update.
        taut: how many cables the last update used.
    """

    uses_load_cells = True

    def __init__(self, robot: CableRobot, dt: float, cutoff_hz: float | None = None, *,
                 max_iter: int = 3, tol: float = 1e-12) -> None:
        self.robot = robot.clone()
        self.n, self.m = n, m = robot.n_dof, robot.n_cables
        self.dt = float(dt)
        self.max_iter = max(1, int(max_iter))
        self.tol = float(tol)
        w = robot.winch
        r = np.asarray(w.r, float)
        inv_k = 1.0 / np.asarray(robot.stiffness, float)
        tau = np.asarray(robot.damping, float) * inv_k
        # the stretch filter tau ddelta + delta = T / k, exact for T linear over a sample:
        # delta_k = a delta_{k-1} + (1 - b) u_k + (b - a) u_{k-1}, u = T / k,
        # a = exp(-dt / tau), b = tau (1 - a) / dt (b = a = 0 without damping)
        pos = tau > 0.0
        a = np.where(pos, np.exp(-self.dt / np.where(pos, tau, 1.0)), 0.0)
        b = np.where(pos, np.where(pos, tau, 0.0) * (1.0 - a) / self.dt, 0.0)
        # one matrix for [delta_k; rho*_k] from z = [delta_{k-1}, T_k, T_{k-1}, q_k, 1]
        H = np.zeros((2 * m, 4 * m + 1))
        eye = np.eye(m)
        for rows in (slice(0, m), slice(m, 2 * m)):
            H[rows, 0:m] = eye * a
            H[rows, m:2 * m] = eye * ((1.0 - b) * inv_k)
            H[rows, 2 * m:3 * m] = eye * ((b - a) * inv_k)
        H[m:, 3 * m:4 * m] = eye * r                       # rho* = rho0 + r q + delta
        H[m:, -1] = np.asarray(w.rho0, float)
        self._H = H
        self._inv_k = inv_k
        self._z = np.zeros(4 * m + 1)
        self._one = np.ones(1)
        self._T_prev = np.zeros(m)
        self._out = np.zeros(2 * m)
        self.delta, self._target = self._out[:m], self._out[m:]
        self._lo, self._hi = robot.lower.copy(), robot.upper.copy()
        self.x = np.zeros(2 * n)
        self.theta, self.dtheta = self.x[:n], self.x[n:]
        self._filter = RateFilter(n, dt, cutoff_hz)
        #: the rate filter's alpha (the encoders')
        self.alpha = self._filter.alpha
        # the prediction w = F x and the correction x = w + G d (the rate filter, docs)
        eye_n = np.eye(n)
        self._F = np.block([[eye_n, self.dt * eye_n], [np.zeros((n, n)), eye_n]])
        self._G = np.vstack([eye_n, (self.alpha / self.dt) * eye_n])
        self._w = np.zeros(2 * n)
        self._th = np.zeros(n)
        self._f = np.zeros(m)
        self._step = np.zeros(n)
        self._same_sample = False
        #: the steady-state Kalman filter when the sensors are noisy (:meth:`use_kalman`),
        #: else None (the rate filter's gain G)
        self.kalman: KalmanGain | None = None
        self._Ba = np.vstack([0.5 * self.dt * self.dt * eye_n, self.dt * eye_n])
        self._wa = np.zeros(2 * n)
        self.iterations = 0
        self.taut = m
        #: channels (m,) whose encoder or load cell is no longer trusted (None: all are)
        self.ignored: np.ndarray | None = None
        self._update = self._make_update()

    def use_kalman(self, gain: KalmanGain) -> None:
        r"""Fuse the dynamics: predict with the acceleration the measured tensions give
        and correct with the steady-state Kalman gain (:mod:`mbcdr_pin.estimation.noise`)
        instead of the rate filter's G. The rate is then the filter's, without the rate
        filter's lag."""
        self.kalman = gain
        self._G = np.ascontiguousarray(gain.K)
        self._update = self._make_update()

    def ignore(self, j: int) -> None:
        """Leave channel j (its length) out from now on: its encoder or load cell failed."""
        if self.ignored is None:
            self.ignored = np.zeros(self.m, dtype=bool)
        self.ignored[j] = True

    def reset(self, theta0: np.ndarray, dtheta0: np.ndarray | None = None,
              T0: np.ndarray | None = None) -> None:
        """Start from a posture and rate (a guess or a known state) and, when given, the
        first load-cell readings (the stretch starts settled on them)."""
        np.copyto(self.theta, np.clip(theta0, self._lo, self._hi))
        self.dtheta[:] = 0.0 if dtheta0 is None else dtheta0
        self._filter.reset(self.theta, self.dtheta)
        T = np.zeros(self.m) if T0 is None else np.asarray(T0, float)
        np.copyto(self.delta, T * self._inv_k)
        np.copyto(self._T_prev, T)
        self._same_sample = False
        self.ignored = None

    def initialise(self, q_meas: np.ndarray, dq_est: np.ndarray, T_meas: np.ndarray,
                   theta_guess: np.ndarray, *, max_iter: int = 50) -> np.ndarray:
        r"""Find the posture from the first readings, from a guess (the reference's start):
        exact Gauss-Newton to convergence, the stretch settled on the readings, and the
        rate from the encoders, :math:`\hat{\dot\theta} = -J_c^{+} R\hat{\dot q}` (eq. 6
        with the stretch rate neglected). The next :meth:`update` takes the same
        readings and leaves the estimate as it is. Returns :attr:`theta`."""
        self.reset(theta_guess, None, T_meas)
        target = self._target
        np.multiply(self.robot.winch.r, q_meas, out=target)
        target += self.robot.winch.rho0
        target += self.delta
        th = self.theta
        for _ in range(max(1, int(max_iter))):
            step = self._exact_step(th, target, T_meas >= TAUT_TENSION)
            if step is None or float(np.max(np.abs(step))) <= self.tol:
                break
        st = self.robot.update(th)
        dth = -np.linalg.lstsq(st.J_c, self.robot.winch.r * dq_est, rcond=None)[0]
        np.copyto(self.dtheta, dth)
        self._filter.reset(th, self.dtheta)
        self._same_sample = True
        return th

    def _exact_step(self, th: np.ndarray, target: np.ndarray,
                    taut: np.ndarray) -> np.ndarray | None:
        """One exact Gauss-Newton step in place on ``th`` (None: too few taut cables)."""
        if int(np.count_nonzero(taut)) < self.n:
            return None
        st = self.robot.update(th)
        f = np.subtract(st.rho, target, out=self._f)
        J, fa = (st.J_c, f) if taut.all() else (st.J_c[taut], f[taut])
        if not (np.all(np.isfinite(fa)) and np.all(np.isfinite(J))):
            return None                       # a posture no reading explains: no step
        step = np.linalg.lstsq(J, fa, rcond=None)[0]
        th += step
        np.clip(th, self._lo, self._hi, out=th)
        return step

    def update(self, q_meas: np.ndarray, dq_est: np.ndarray, T_meas: np.ndarray,
               pinv: np.ndarray | None = None,
               accel: np.ndarray | None = None) -> np.ndarray:
        r"""One tick: the posture that explains the readings. Returns :attr:`x`
        ``[theta, dtheta]`` (a buffer).

        The rate is the encoders' filter (:class:`~mbcdr_pin.control.rate_filter.
        RateFilter`) on :math:`\hat\theta`: with the prediction
        :math:`\hat\theta^- = \hat\theta_{k-1} + \hat{\dot\theta}_{k-1}\Delta t` and the
        correction :math:`\Delta = \hat\theta_k - \hat\theta^-`, the filter's
        :math:`\hat{\dot\theta}_k = \hat{\dot\theta}_{k-1} + \alpha((\hat\theta_k -
        \hat\theta_{k-1})/\Delta t - \hat{\dot\theta}_{k-1})` is exactly
        :math:`\hat{\dot\theta}_{k-1} + (\alpha/\Delta t)\Delta`: with
        :math:`x = [\hat\theta, \hat{\dot\theta}]`, the update is
        :math:`x_k = F x_{k-1} + G \Delta`, :math:`F = [[I, \Delta t I], [0, I]]`,
        :math:`G = [I; (\alpha/\Delta t) I]`.

        Args:
            q_meas, dq_est: the encoders' readings and rates (m,).
            T_meas: the load cells' readings (m,) [N].
            pinv: a pseudo-inverse of J_c near the posture (n, m) for the quasi-Newton
                step (class docs), or None for exact steps.
            accel: the joint acceleration over the sample (n,), with :meth:`use_kalman`:
                the prediction becomes :math:`F x + B a` (:mod:`~mbcdr_pin.estimation.
                noise`); ignored without it.
        """
        if self._same_sample:             # the readings initialise() already used
            self._same_sample = False
            return self.x
        return self._update(q_meas, T_meas, pinv, accel)

    def _make_update(self) -> Callable[[np.ndarray, np.ndarray, np.ndarray | None,
                                        np.ndarray | None], np.ndarray]:
        """:meth:`update`'s body as a closure over the buffers (the hot path: an attribute
        lookup costs about 40 ns, and a tick has about sixty of them otherwise), with the
        lengths pass of :meth:`~mbcdr_pin.model.robot.CableRobot.update_lengths` inlined."""
        n, m = self.n, self.m
        x, w, z, out, H, F, G = self.x, self._w, self._z, self._out, self._H, self._F, self._G
        delta, target, T_prev, one = self.delta, self._target, self._T_prev, self._one
        step, f, th_buf = self._step, self._f, self._th
        robot = self.robot
        model, data = robot.model, robot.data
        views, xb, Kd, d, S, rho2 = robot.length_buffers
        rho = robot.state.rho
        w_th, xb_B = w[:n], xb[:-1]
        concat, matmul, copyto, sub, sqrt, add, mul = (
            np.concatenate, np.matmul, np.copyto, np.subtract, np.sqrt, np.add, np.multiply)
        ffk = pin.framesForwardKinematics
        limit2, taut_min = EXACT_STEP * EXACT_STEP, TAUT_TENSION
        fuse = self.kalman is not None
        Ba, wa = self._Ba, self._wa
        # the compiled fast path (fk_kernel), when Numba and the chain allow it; with the
        # Kalman filter (its prediction through the dynamics) the numpy path below runs,
        # on the buffers packed when the estimator was built
        # (routed cables, docs/routing.md: the lengths through the robot's segment sums)
        routed = robot.routed
        fast = None if fuse or routed else fk_kernel.compiled()
        chain = chain_kernel.pack_chain(model) if fast is not None else "no Numba"
        qn = None
        if fast is not None and not isinstance(chain, str):
            qn = fast["quasi_newton_packed"]
            jf, ji, _ = chain
            Xc = np.zeros((model.njoints, 12))
            Xc[0, [0, 4, 8]] = 1.0
            # the kernel's arrays in one buffer (fk_kernel.pack); the estimator's own
            # buffers become views of it, before anything else holds them
            E, EI, v = fk_kernel.pack(
                {"H": H, "z": z, "out": out, "T_prev": T_prev, "F": F, "x": x, "w": w,
                 "jf": jf, "wk": np.zeros((n, chain_kernel.WK_COLUMNS)), "X": Xc,
                 "J": np.zeros((6, n)), "cab": fk_kernel.cable_table(robot),
                 "rho": np.zeros(m), "f": f, "step": step, "G": G, "th": th_buf,
                 "limits": np.array([limit2, taut_min])}, ji)
            x, w, z, out, T_prev = v["x"], v["w"], v["z"], v["out"], v["T_prev"]
            step, f, th_buf = v["step"], v["f"], v["th"]
            self.x, self._w, self._z, self._out, self._T_prev = x, w, z, out, T_prev
            self._step, self._f, self._th = step, f, th_buf
            self.theta, self.dtheta = x[:n], x[n:]
            self.delta, self._target = out[:m], out[m:]
            delta, target = self.delta, self._target
            w_th = w[:n]

        def update(q_meas: np.ndarray, T_meas: np.ndarray, pinv: np.ndarray | None,
                   accel: np.ndarray | None) -> np.ndarray:
            if qn is not None and pinv is not None and self.ignored is None:
                code = qn(T_meas, q_meas, pinv, E, EI)
                if code == fk_kernel.DONE:
                    self.taut = m
                    self.iterations = 1
                    return x
                if code == fk_kernel.LONG_STEP:
                    self.taut = m
                    self.iterations = 1
                    th = th_buf
                else:                                    # a slack cable
                    th = th_buf
                    copyto(th, w_th)
                return self._finish_update(th, T_meas)
            concat((delta, T_meas, T_prev, q_meas, one), out=z)
            matmul(H, z, out=out)                        # the stretch and rho* (docs)
            copyto(T_prev, T_meas)
            matmul(F, x, out=w)                          # the prediction
            if fuse and accel is not None:
                matmul(Ba, accel, out=wa)                # ... through the dynamics
                add(w, wa, out=w)
            if pinv is not None and self.ignored is None and \
                    min(T_meas.tolist()) >= taut_min:
                self.taut = m
                if routed:
                    robot.update_lengths(w_th)           # eq. (R1), into rho
                else:
                    ffk(model, data, w_th)               # rho at the prediction (eq. 2)
                    concat(views, out=xb_B)
                    matmul(Kd, xb, out=d)
                    mul(d, d, out=d)
                    matmul(S, d, out=rho2)
                    sqrt(rho2, out=rho)
                sub(rho, target, out=f)
                matmul(pinv, f, out=step)                # J_c step = rho - rho*
                self.iterations = 1
                if step.dot(step) <= limit2:
                    matmul(G, step, out=x)
                    add(x, w, out=x)                     # x = F x + G step (docs)
                    return x
                th = add(w_th, step, out=th_buf)
            else:
                th = th_buf
                copyto(th, w_th)
            return finish(th, T_meas)

        def finish(th: np.ndarray, T_meas: np.ndarray) -> np.ndarray:
            """The exact iterations from th, then the estimate and its rate."""
            self._iterate(th, T_meas)
            if self.taut < n:
                return self._dead_reckoning(T_meas)
            sub(th, w_th, out=step)
            matmul(G, step, out=x)
            add(x, w, out=x)
            return x

        self._finish_update = finish
        return update

    def _dead_reckoning(self, T_meas: np.ndarray) -> np.ndarray:
        r"""Fewer than n taut cables: the lengths cannot place the chain, so the estimate
        follows the model instead, :math:`\ddot\theta = M^{-1}(J_c^T T_{meas} - N)` (eqs.
        12, 16; ABA) from the last estimate, the measured tensions as the inputs (a slack
        cable reads none)."""
        n, x = self.n, self.x
        robot = self.robot
        th, dth = x[:n].copy(), x[n:].copy()
        Jc = robot.update(th).J_c
        dd = pin.aba(robot.model, robot.data, th, dth, Jc.T @ T_meas)
        x[:n] = th + self.dt * dth + 0.5 * self.dt * self.dt * dd
        x[n:] = dth + self.dt * dd
        self.iterations = 0
        return x

    def _iterate(self, th: np.ndarray, T_meas: np.ndarray) -> None:
        """Exact Gauss-Newton steps on the taut cables, at most max_iter."""
        taut = T_meas >= TAUT_TENSION
        if self.ignored is not None:
            taut &= ~self.ignored
        self.taut = int(np.count_nonzero(taut))
        it = 0
        for _ in range(self.max_iter):
            s = self._exact_step(th, self._target, taut)
            if s is None:
                break
            it += 1
            if float(np.max(np.abs(s))) <= self.tol:
                break
        self.iterations = it

    @property
    def length_error(self) -> np.ndarray:
        """(m,) the last update's length mismatch rho(theta) - rho* per cable [m] (a
        buffer that each update overwrites in place)."""
        return self._f

    @property
    def residual(self) -> float:
        """The RMS length mismatch of the cables the last update used, at its estimate
        [m] (one kinematics pass, on demand; inf with fewer than n taut cables)."""
        if self.taut < self.n:
            return float("inf")
        rho = self.robot.update_lengths(self.theta)
        f = rho - self._target
        taut = self._T_prev >= TAUT_TENSION if self.taut < self.m else slice(None)
        return float(math.sqrt(float(np.mean(f[taut] ** 2))))

    def describe(self) -> dict:
        d = {"kind": "forward_kinematics", "max_iter": self.max_iter, "tol": self.tol,
             "taut_tension_n": TAUT_TENSION, "exact_step_above": EXACT_STEP,
             "cutoff_hz": self._filter.cutoff_hz,
             "fusion": "rate_filter" if self.kalman is None else "kalman"}
        if self.kalman is not None:
            d["kalman"] = self.kalman.describe()
        return d
