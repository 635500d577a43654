r"""The active patient: the limb's own joint torques, toward the patient's intent.

The patient tries to walk their own motion :math:`\theta_i(t)` (the ``patient:`` section
of the cable file, :mod:`mbcdr_pin.config.patient_section`: the task, a named deviation
of the model, or a trajectory file). Their torque is an internal-model feed-forward plus
a delayed joint-space PD on the error, scaled by their strength s (``docs/patient.md``):

.. math::
    \tau_p(t) = s\,\Big[\underbrace{M(\theta_i)\ddot\theta_i + N(\theta_i,\dot\theta_i)
    - \tau_{passive}(\theta_i,\dot\theta_i)}_{\text{the intended motion's inverse
    dynamics}} + M(\theta_i)\big(\omega^2 e_\delta + 2\zeta\omega\dot e_\delta\big)
    + K_i e + B_i \dot e\Big],

with :math:`e = \theta_i(t) - \theta(t)` and :math:`e_\delta = e(t - \delta)`, the error
seen through the feedback delay δ. The delayed PD's gains are :math:`M(\theta_i)` times
:math:`\omega^2` and :math:`2\zeta\omega`: a bandwidth, the same on any model. The
muscles' intrinsic stiffness :math:`K_i` and damping :math:`B_i` (the same on every
joint) act without the neural delay (they read the last state the plant reported, at most
one control tick old): they hold the light distal joints, whose inertia makes the delayed
loop's gains small.

**Spasticity** (optional, ``patient.spasticity``): a velocity-dependent stretch reflex
after Lance's definition (Lance 1980), on each listed joint j, from the joint velocity
:math:`v = \dot\theta_j(t - \delta_s)` seen through the reflex delay,

.. math::
    \tau_{s,j} = -G\,(v - v_{th})\ \text{if}\ v > v_{th}, \qquad
    \tau_{s,j} = -G\,(v + v_{th})\ \text{if}\ v < -v_{th}, \qquad 0\ \text{otherwise},

each side only when ``direction`` allows it (``positive``: only the muscle stretched by a
positive joint velocity is spastic). It is not scaled by the strength (a weak patient
can be spastic) and is part of the patient's torque: the plant applies it, the
controller and the estimator never see it.

The torque acts through the plant's external-torque hook (``Plant(tau_ext=...)``): the
object is the callable ``t -> (n,)`` and the plant tells it each state it reaches
(:meth:`ActivePatient.record`). The delayed state is interpolated linearly in what was
recorded; a time after the last record reads the last one (a delay shorter than the
plant's record interval acts as that interval). The estimator and the supervisor never
see this torque.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..exceptions import ConfigError
from ..plan.joint_trajectory import JointTrajectory

if TYPE_CHECKING:
    from ..config.patient_section import PatientConfig
    from ..model.robot import CableRobot
    from ..plan.task import Task

__all__ = ["ActivePatient", "intent_trajectory"]

#: Records the history holds (a ring of the latest) [-].
HISTORY: int = 4096


def intent_trajectory(robot: CableRobot, task: Task, cfg: PatientConfig) -> JointTrajectory:
    """The patient's intended motion: the task's, a named deviation of it, or a file's."""
    if cfg.file is not None:
        from ..plan.task import task_trajectory

        return task_trajectory(robot, cfg.file).trajectory
    if cfg.intent == "task":
        return task.trajectory
    from ..plan.gait_deviations import deviated_trajectory

    return deviated_trajectory(robot, task.trajectory, cfg.intent, cfg.deviation)


class ActivePatient:
    r"""The patient's joint torque ``t -> (n,)`` [N m] (module docs).

    Args:
        robot: the plant's model of the limb (its masses and passive moments).
        intent: the intended motion.
        cfg: strength, ω, ζ, δ (:class:`~mbcdr_pin.config.patient_section.PatientConfig`).
        dt: the table step the intent is sampled at [s] (the plant's step).
        duration: the longest time the torque is asked for [s] (a non-periodic intent).
    """

    def __init__(self, robot: CableRobot, intent: JointTrajectory, cfg: PatientConfig,
                 dt: float, duration: float) -> None:
        if intent.n_dof != robot.n_dof:
            raise ConfigError(f"the intent has {intent.n_dof} joints, the robot "
                              f"{robot.n_dof}", key="patient.intent")
        self.n = n = robot.n_dof
        self.cfg = cfg
        self.strength = float(cfg.strength)
        self.delay = float(cfg.delay)
        w, z = float(cfg.omega), float(cfg.zeta)
        self._kp, self._kd = w * w, 2.0 * z * w
        self._ki, self._bi = float(cfg.stiffness), float(cfg.damping)
        self.h = float(dt)
        self.t0 = intent.t0
        span = intent.period if intent.periodic else duration + self.delay
        assert span is not None
        rows = max(2, int(round(span / self.h)))
        self.periodic = intent.periodic
        self.rows = rows
        t = intent.t0 + self.h * np.arange(rows)
        th, dth, ddth = intent.evaluate(t)
        own = robot.clone()
        model, data = own.model, own.data
        ff = np.empty((rows, n))
        M = np.empty((rows, n, n))
        for k in range(rows):
            ff[k] = pin.rnea(model, data, th[k], dth[k], ddth[k]) - \
                own.passive.torque(th[k], dth[k])
            M[k] = own.mass_matrix(th[k])
        self._theta, self._dtheta, self._ff, self._M = th, dth, ff, M
        self._ht = np.full(HISTORY, -np.inf)
        self._hx = np.zeros((HISTORY, 2 * n))
        self._count = 0
        self.tau = np.zeros(n)
        self._e = np.zeros(2 * n)
        self._none: np.ndarray | None = None
        sp = cfg.spasticity
        self.spasticity = sp
        #: the stretch reflex's share of the last torque (n,) [N m] (module docs)
        self.tau_reflex = np.zeros(n)
        if sp is not None:
            names = list(robot.joint_names)
            self._sidx = np.array([names.index(j) for j in sp.joints], dtype=int)
            self._spos = sp.direction in ("both", "positive")
            self._sneg = sp.direction in ("both", "negative")

    def _row(self, t: float) -> int:
        k = int(round((t - self.t0) / self.h))
        return k % self.rows if self.periodic else min(max(k, 0), self.rows - 1)

    def _now(self) -> np.ndarray | None:
        """The last recorded [theta, dtheta] (the plant's current state), or None."""
        c = self._count
        return None if c == 0 else self._hx[(c - 1) % HISTORY]

    def record(self, t: float, theta: np.ndarray, dtheta: np.ndarray) -> None:
        """The plant reached (theta, dtheta) at time t; a time before the last record
        starts a new history (a new run)."""
        c = self._count
        if c and t < self._ht[(c - 1) % HISTORY] - 1e-12:
            self._ht[:] = -np.inf
            c = 0
        i = c % HISTORY
        self._ht[i] = t
        self._hx[i, :self.n] = theta
        self._hx[i, self.n:] = dtheta
        self._count = c + 1

    def delayed_state(self, t: float) -> np.ndarray | None:
        """The recorded [theta, dtheta] at time t, interpolated (a buffer); None before
        the first record (then the feedback is 0)."""
        c = self._count
        if c == 0:
            return self._none
        last = (c - 1) % HISTORY
        first = 0 if c <= HISTORY else c % HISTORY
        if t >= self._ht[last]:
            return self._hx[last]
        if t <= self._ht[first]:
            return self._hx[first]
        # the ring holds its times in order from `first` on, wrapping: a binary search
        # in the older part (first ... end) or the newer one (0 ... first - 1)
        ht = self._ht
        if first == 0:
            j = int(np.searchsorted(ht[:min(c, HISTORY)], t))
            a, b = j - 1, j
        elif t <= ht[HISTORY - 1]:
            j = first + int(np.searchsorted(ht[first:], t))
            a, b = j - 1, j
        else:
            j = int(np.searchsorted(ht[:first], t))
            a, b = (HISTORY - 1, 0) if j == 0 else (j - 1, j)
        w = (t - ht[a]) / (ht[b] - ht[a])
        out = self._e
        np.subtract(self._hx[b], self._hx[a], out=out)
        out *= w
        out += self._hx[a]
        return out

    def __call__(self, t: float) -> np.ndarray:
        """The patient's torque at time t [N m] (a buffer, overwritten by the next call)."""
        n = self.n
        k = self._row(t)
        td = t - self.delay
        kd = self._row(td)
        x = self.delayed_state(td)
        tau = self.tau
        if x is None:
            tau[:] = 0.0
        else:
            e = self._theta[kd] - x[:n]
            de = self._dtheta[kd] - x[n:]
            np.matmul(self._M[k], self._kp * e + self._kd * de, out=tau)
            x = self._now()
            assert x is not None
            tau += self._ki * (self._theta[k] - x[:n]) + self._bi * (self._dtheta[k] - x[n:])
        tau += self._ff[k]
        tau *= self.strength
        if self.spasticity is not None:
            tau += self._reflex(t)
        return tau

    def _reflex(self, t: float) -> np.ndarray:
        """The stretch reflex at time t (module docs), into :attr:`tau_reflex`."""
        sp = self.spasticity
        assert sp is not None
        out = self.tau_reflex
        out[:] = 0.0
        x = self.delayed_state(t - sp.delay)
        if x is None:
            return out
        for i in self._sidx:
            v = float(x[self.n + i])
            if self._spos and v > sp.threshold:
                out[i] = -sp.gain * (v - sp.threshold)
            elif self._sneg and v < -sp.threshold:
                out[i] = -sp.gain * (v + sp.threshold)
        return out

    def intent_at(self, t: np.ndarray) -> np.ndarray:
        """The intended angles at times t (K, n) [rad] (the table's nearest rows)."""
        return self._theta[[self._row(float(x)) for x in np.atleast_1d(t)]]

    def describe(self) -> dict[str, Any]:
        c = self.cfg
        return {"intent": c.intent if c.file is None else str(c.file),
                "strength": c.strength, "omega_rad_s": c.omega, "zeta": c.zeta,
                "delay_s": c.delay, "stiffness": c.stiffness, "damping": c.damping,
                "deviation": c.deviation,
                "spasticity": None if c.spasticity is None else {
                    "joints": list(c.spasticity.joints),
                    "threshold": c.spasticity.threshold, "gain": c.spasticity.gain,
                    "delay_s": c.spasticity.delay, "direction": c.spasticity.direction}}


class InteractionProbe:
    """The columns a patient run records besides the loop's own (:data:`~mbcdr_pin.sim.
    fields.PATIENT_FIELDS`): the patient's true torque and intent, the cables' true joint
    torque :math:`J_c(\\theta)^T T`, and, from a controller that has them, its
    interaction torque from the load cells (``tau_int``), its observer's residual
    (``tau_obs``) and, from the path mode, the true end effector's distance to the path
    (``path_distance``).

    Args:
        robot: the plant's model (the probe works on its own clone).
        patient: the active patient, or None.
        controller: the run's controller.
    """

    def __init__(self, robot: CableRobot, patient: ActivePatient | None, controller: Any
                 ) -> None:
        self._own = robot.clone()
        self.patient = patient
        self.controller = controller
        n = robot.n_dof
        cols: list[tuple[str, int]] = [("tau_cables", n)]
        if patient is not None:
            cols += [("tau_patient", n), ("theta_intent", n)]
        self._ctrl = [name for name in ("tau_int", "tau_obs") if hasattr(controller, name)]
        cols += [(name, n) for name in self._ctrl]
        # the path mode's tunnel: the true end effector's distance to its path, on a
        # tunnel of the probe's own (the controller's sees the estimate)
        self._tunnel = None
        tunnel = getattr(controller, "tunnel", None)
        if tunnel is not None:
            from ..control.path import Tunnel

            self._tunnel = Tunnel(tunnel.points, tunnel.closed)
            self._fid = self._own.model.getFrameId(controller.frame)
            self._dist = np.zeros(1)
            cols.append(("path_distance", 1))
        self.columns = tuple(cols)
        self._tc = np.zeros(n)

    def write(self, rec: Any, k: int, t: float, plant: Any, observed: Any,
              controller: Any) -> None:
        """Tick k's columns into the recorder ``rec``."""
        st = self._own.update(plant.theta)
        np.matmul(observed[0], st.J_c, out=self._tc)
        rec.put(k, "tau_cables", self._tc)
        p = self.patient
        if p is not None:
            rec.put(k, "tau_patient", p(t))
            rec.put(k, "theta_intent", p.intent_at(np.array([t]))[0])
        for name in self._ctrl:
            rec.put(k, name, getattr(controller, name))
        if self._tunnel is not None:
            self._dist[0] = self._tunnel.distance(self._own.data.oMf[self._fid].translation)
            rec.put(k, "path_distance", self._dist)
