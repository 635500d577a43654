r"""The simulated plant: the chain, elastic one-way cables and the winches (eq. 18).

State layout
------------
The public state is one flat array

.. code-block:: text

    x = [theta (n), dtheta (n), q (m), dq (m)]      [rad, rad/s, rad, rad/s]

(:meth:`Plant.pack` / :meth:`Plant.unpack`). Internally the integrator keeps the
positions and the velocities contiguous, ``z = [theta, q, dtheta, dq]``, so that one
numpy call updates all of them.

Cables (docs/paper_corrections.md, "cables are elastic in the plant")
-------------------------------------------------------
Each cable is a one-way spring and damper between the winch and the link:

.. math::

    \delta_j = \rho_j(\theta) - (\rho_{0j} + r_j q_j), \qquad
    \dot\delta_j = -(J_c\dot\theta)_j - r_j \dot q_j, \qquad
    T_j = \begin{cases} \max(0,\; k_j\delta_j + c_j\dot\delta_j) & \delta_j > 0 \\
                        0 & \delta_j \le 0 \end{cases}

(a slack cable neither pulls nor, through its damper, pushes).

Sign decision for eq. (10)
--------------------------
A positive q pays cable out (eq. 3, :math:`\rho_{free} = \rho_0 + R q`), so the tension
*unwinds* the drum: its torque on the winch is :math:`+r_j T_j` along q. The paper's
eq. (10), :math:`\tau = I_m\ddot q + f(\dot q) + R T`, is therefore not energy-consistent
with eqs. (3) and (7)-(9) as printed (the total energy would change at the rate
:math:`-2 T^T R \dot q`). We implement eq. (10) as

.. math:: \tau = I_m \ddot q + f(\dot q) - R T
          \quad\Longleftrightarrow\quad
          I_m \ddot q = \tau - f(\dot q) + R T,

so that holding a taut cable takes a negative motor torque :math:`\tau = -r T`. Eq. (18),
second line, is unchanged: :math:`M(\theta)\ddot\theta + N(\theta,\dot\theta) = J_c^T T
+ \tau_{ext}(t)`, solved by Pinocchio's ABA. ``winch_law="paper"`` keeps the printed
sign (:math:`I_m\ddot q = \tau - f - R T`) for the regression test only: the energy test
fails with it (``tests/test_plant.py``).

Passive joints
--------------
The chain also carries its passive joint moments τ_passive(θ, θ̇)
(:mod:`mbcdr_pin.model.passive`, ``docs/passive_joints.md``): the end stops at the joint
limits, the viscous joint damping and, for the leg, the elastic moments of its passive
structures. The plant always applies them (the physical device has them), so eq. (18)
reads :math:`M\ddot\theta + N = J_c^T T + \tau_{passive} + \tau_{ext}`; what the
controller knows of them is its own business (``joints_passive.known_to_controller``).

Friction (eq. 11) with a smoothed sign
--------------------------------------
:math:`f(\dot q) = F_s \tanh(\dot q / v_s) + F_v \dot q`, with
``coulomb_velocity`` :math:`v_s` = 0.1 rad/s by default. A discontinuous sign() in an
explicit fixed-step integrator makes the winch chatter around :math:`\dot q = 0`. A
stick-slip model needs event detection. The winches are never held still against a
zero net torque: the cable tension always loads them, so the friction's behaviour inside
the stick band is not what matters. :math:`v_s` = 0.1 rad/s is 2.5 mm/s of cable, small
compared with the winch speeds of a gait (several rad/s), so the friction is
Coulomb-like wherever it does work. It is also large enough that the slope of the
smoothed term, :math:`F_s / (v_s I_m)` = 400 1/s for the default winch, is resolved by the
explicit step (h times the slope = 0.2 at h = 0.5 ms, well inside the stability limit 2).

Integrator
----------
``integrator="verlet"`` (default): velocity Verlet, one evaluation of the derivative per
step. The acceleration of the previous step is reused for the first half kick; the
velocity-dependent forces (Coriolis, cable damping, friction) of the new step are
evaluated at the predicted velocity :math:`v_n + h a_n`, which keeps the method second
order (the error falls four times per halving of h; ``tests/test_plant.py``). A change
of the motor torque between steps is applied exactly to the cached winch acceleration
(it is affine in tau). ``"rk4"`` (four evaluations per step) and ``"euler"`` (semi-implicit, one
evaluation) are kept for comparison.

The default step, 0.5 ms, and the integrator were chosen by measuring the energy drift
(motor at a constant torque, no damping, no friction, 5 s) against the cost per step;
the figures are in docs/physics.md ("Modelling choices"). Verlet meets the 1e-4 budget at a
quarter of the cost of RK4. With the paper's eq. (10) sign the same runs blow up.

Hot path: two kernels, one physics
---------------------------------
Each evaluation is one Pinocchio kinematics pass (``computeJointJacobians``), one pass
over the cables (geometry, the one-way law, the winch law and :math:`U = J_c^T T`) and one
ABA. The pass over the cables has two forms, chosen by ``kernel``:

* ``"reference"``: :meth:`~mbcdr_pin.model.robot.CableRobot.update` forms rho and J_c
  with numpy, the laws run on plain floats; the form the physics tests were written
  against, and the one that runs without Numba;
* ``"numba"``: the fused pass of :mod:`mbcdr_pin.sim.plant_kernel`, which never forms
  J_c, and the Verlet half steps, compiled by Numba (the optional ``fast`` extra).

``"auto"`` (the default) takes ``"numba"`` when Numba is installed, else
``"reference"``. The two agree to rounding (``tests/test_plant_kernels.py`` compares
them over runs to 1e-12); ``bench_loop.py`` and ``bench_plant_vs_mujoco.py`` time them.
The compiled kernel reads the joint placements through one strided view of Pinocchio's
``data.oMi`` (checked when the plant is built; without it the reference kernel runs).

Faults
------
:meth:`Plant.set_cable_broken` makes a cable carry no tension from then on (its k and c
become 0 inside the plant; the elastic energy of a broken cable is 0), and
:meth:`Plant.set_motor_enabled` makes a winch's motor give no torque (the winch keeps its
inertia, its friction and its cable). Both cost nothing on the hot path: the first
changes the constants, the second one flag in :meth:`Plant.set_torque`.

Winch brakes
------------
A winch with a fail-safe brake (``winch.brake: fail-safe``, the default) has its brake
engage ``engage_time`` after its motor loses power; until then, and for good with
``brake: none``, the drum free-wheels. An engaged brake is an elasto-plastic
(regularised) Coulomb element with holding torque :math:`B` (``brake_torque``): a stiff
torsional spring and damper to an anchor angle :math:`q_a`, whose torque is capped,

.. math:: \tau_b = \mathrm{clip}\big(-k_b(q - q_a) - c_b\dot q - \tau_{rest},
          \; -B,\; B\big),

where :math:`\tau_{rest} = I\ddot q_{free}` is every other torque on the drum (cable,
friction). Below B the brake cancels the rest and the drum sits on the spring at its
anchor: it holds its angle (to :math:`|\tau_{rest}|/k_b`). At B it slips at the brake
torque and the anchor follows (:math:`|q - q_a| \le B/k_b` after each step). The spring is
as stiff as the step resolves: :math:`\omega_b = \sqrt{k_b/I} =`
:data:`BRAKE_OMEGA_STEP` / dt, critically damped.

Stability: the step must resolve the stiffest cable-winch and cable-link modes;
:func:`mbcdr_pin.analysis.stability.plant_stability` checks it before a run.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..config.sections import INTEGRATORS
from ..exceptions import ConfigError
from ..model import chain_kernel
from ..model.robot import CableRobot
from ..model.winch import COULOMB_VELOCITY
from . import plant_kernel

__all__ = ["BRAKE_OMEGA_STEP", "INTEGRATORS", "KERNELS", "Plant", "PlantState",
           "static_pretension"]

#: The forms of the hot path (module docs), fastest first; ``"auto"`` picks one.
KERNELS = ("numba", "reference")
#: An engaged brake's spring: its natural frequency times the plant step [-] (module
#: docs, "Winch brakes"); well inside the explicit step's stability limit of 2.
BRAKE_OMEGA_STEP = 0.3


@dataclass(frozen=True)
class PlantState:
    """A state split into its parts (copies).

    Attributes:
        theta: joint angles (n,) [rad].
        dtheta: joint rates (n,) [rad/s].
        q: winch angles (m,) [rad].
        dq: winch rates (m,) [rad/s].
    """

    theta: np.ndarray
    dtheta: np.ndarray
    q: np.ndarray
    dq: np.ndarray


def _per_cable(value, default: np.ndarray, key: str) -> np.ndarray:
    """A scalar or an (m,) override of a per-cable parameter, or the robot's value."""
    if value is None:
        return np.array(default, dtype=float)
    arr = np.array(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(default.shape, float(arr))
    if arr.shape != default.shape or not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ConfigError(f"expected a number >= 0 or {default.size} of them", key=key,
                          value=value)
    return arr


def _frozen(flags: np.ndarray, j: int | None = None, value: bool = False) -> np.ndarray:
    """A read-only copy of ``flags``, with ``flags[j] = value`` when j is given."""
    out = flags.copy()
    if j is not None:
        out[j] = value
    out.flags.writeable = False
    return out


def _strided(views: list[np.ndarray]) -> np.ndarray | None:
    """One read-only array over same-shaped views that lie at equal steps in one buffer
    (Pinocchio's aligned vector of SE3 ``data.oMi``), or ``None`` when they do not.
    ``out[i]`` is ``views[i]``'s memory, not a copy: it follows every update Pinocchio
    makes in place."""
    first = views[0]
    if any(v.shape != first.shape or v.strides != first.strides or v.dtype != first.dtype
           for v in views):
        return None
    addr = [v.__array_interface__["data"][0] for v in views]
    step = addr[1] - addr[0] if len(views) > 1 else first.itemsize * first.size
    if step <= 0 or any(b - a != step for a, b in zip(addr, addr[1:])):
        return None
    out = np.lib.stride_tricks.as_strided(first, (len(views), *first.shape),
                                          (step, *first.strides), writeable=False)
    if any(not np.array_equal(out[i], v) for i, v in enumerate(views)):
        return None
    return out


class Plant:
    r"""The chain, its m elastic cables and m winches, integrated at a fixed step.

    Args:
        robot: the cable robot (its Pinocchio model sets the masses; see
            :meth:`~mbcdr_pin.model.robot.CableRobot.scaled` for a plant whose masses
            differ from the controller's). The plant works on its own clone: no query
            of ``robot`` by anyone else can change the plant's state.
        dt: the integration step [s] (default 0.5 ms).
        integrator: ``"verlet"`` (default), ``"rk4"`` or ``"euler"``.
        tau_ext: optional external joint torque, a callable ``t -> (n,)`` [N m] (for the
            disturbance scenario). It may return the same array every time. One with a
            ``record(t, theta, dtheta)`` method (the active patient,
            :mod:`mbcdr_pin.sim.active_patient`) is told every state the plant reaches.
        stiffness, damping: override the cables' k [N/m] and c [N s/m] (scalar or (m,)).
        coulomb, viscous: override the winches' F_s [N m] and F_v [N m s/rad].
        coulomb_velocity: v_s of the smoothed sign [rad/s] (module docs).
        winch_law: ``"corrected"`` (default, :math:`I_m\ddot q = \tau - f + RT`) or
            ``"paper"`` (the printed eq. (10), :math:`I_m\ddot q = \tau - f - RT`; for the
            regression test only).
        kernel: the form of the hot path, one of :data:`KERNELS` or ``"auto"`` (module
            docs); the one in use is :attr:`kernel`. A named kernel that cannot run here
            (``"numba"`` without Numba) is refused.

    The plant owns its state; :meth:`reset` sets it, :meth:`set_torque` sets the motor
    torque (saturated at ``±torque_max``, held until the next call) and :meth:`step`
    advances by ``dt``. The derivative allocates nothing it can reuse, and runs one
    kinematics pass and one ABA per evaluation. :meth:`set_cable_broken` and
    :meth:`set_motor_enabled` inject faults.
    """

    def __init__(self, robot: CableRobot, *, dt: float = 5e-4, integrator: str = "verlet",
                 tau_ext: Callable[[float], np.ndarray] | None = None,
                 stiffness=None, damping=None, coulomb=None, viscous=None,
                 coulomb_velocity: float = COULOMB_VELOCITY,
                 winch_law: str = "corrected", kernel: str = "auto") -> None:
        if not (isinstance(dt, (int, float)) and np.isfinite(dt) and dt > 0):
            raise ConfigError("the plant step must be > 0 [s]", key="simulation.dt_plant",
                              value=dt)
        if integrator not in INTEGRATORS:
            raise ConfigError(f"integrator must be one of {INTEGRATORS}",
                              key="simulation.integrator", value=integrator)
        if winch_law not in ("corrected", "paper"):
            raise ConfigError("winch_law must be 'corrected' or 'paper'", key="winch_law",
                              value=winch_law)
        if not (coulomb_velocity > 0):
            raise ConfigError("must be > 0 [rad/s]", key="coulomb_velocity",
                              value=coulomb_velocity)
        if kernel != "auto" and kernel not in KERNELS:
            raise ConfigError(f"kernel must be 'auto' or one of {KERNELS}", key="kernel",
                              value=kernel)
        self.robot = robot = robot.clone()   # the plant's own Pinocchio Data and buffers
        self.dt = float(dt)
        self.integrator = integrator
        self.tau_ext = tau_ext
        #: a state-dependent external torque (an active patient) is told every state the
        #: plant reaches: ``tau_ext.record(t, theta, dtheta)``, after each step (each
        #: :meth:`advance` of the compiled chain) and at :meth:`reset`
        self._note_state: Callable[[float, np.ndarray, np.ndarray], None] | None = \
            getattr(tau_ext, "record", None)
        self.winch_law = winch_law
        n, m = robot.n_dof, robot.n_cables
        self.n, self.m = n, m
        w = robot.winch
        self.r = np.array(w.r, dtype=float)
        self.rho0 = np.array(w.rho0, dtype=float)
        self.inertia = np.array(w.inertia, dtype=float)
        self.torque_max = np.array(w.torque_max, dtype=float)
        self.k = _per_cable(stiffness, robot.stiffness, "stiffness")
        self.c = _per_cable(damping, robot.damping, "damping")
        self.coulomb = _per_cable(coulomb, w.coulomb, "coulomb")
        self.viscous = _per_cable(viscous, w.viscous, "viscous")
        self.coulomb_velocity = float(coulomb_velocity)
        if np.any(self.k <= 0):
            raise ConfigError("cable stiffness must be > 0 [N/m]", key="stiffness",
                              value=stiffness)
        #: the passive joint moments (end stops, joint damping, elastic moments), always
        #: applied: the physical device has them, whatever the controller knows
        self.passive = robot.passive
        self._pp = self.passive.packed()
        pj = self.passive
        self._pj = list(zip(pj.lower.tolist(), pj.upper.tolist(), pj.stiffness.tolist(),
                            pj.damping.tolist(), pj.transition.tolist(), pj.viscous.tolist(),
                            pj.bias.tolist(), strict=True))
        self._pterms = [(int(r[0]), float(r[1]), float(r[2]), r[3:].tolist())
                        for r in pj.terms]
        self._tp = [0.0] * n
        self._sign = 1.0 if winch_law == "corrected" else -1.0
        self._inv_vs = 1.0 / self.coulomb_velocity
        self._inv_inertia = 1.0 / self.inertia
        self._neg_torque_max = -self.torque_max
        # Faults (set_cable_broken, set_motor_enabled): the cable law runs with k_eff and
        # c_eff, which are 0 for a broken cable; a disabled motor's torque is held at 0.
        # ``broken`` and ``motor_enabled`` (m,) are read-only: the setters replace them.
        self.broken = _frozen(np.zeros(m, dtype=bool))
        self.motor_enabled = _frozen(np.ones(m, dtype=bool))
        self._k_eff = self.k.copy()
        self._c_eff = self.c.copy()
        self._motor_off: np.ndarray | None = None     # indices of disabled motors
        # Brakes (module docs, "Winch brakes"): engaged on a motor loss, after a delay
        has = np.zeros(m, bool) if w.brake is None else np.asarray(w.brake, bool)
        self.brake_torque = np.zeros(m) if w.brake_torque is None else \
            np.where(has, np.asarray(w.brake_torque, float), 0.0)
        self.brake_engage = np.zeros(m) if w.engage_time is None else \
            np.asarray(w.engage_time, float).copy()
        self.has_brake = _frozen(has & (self.brake_torque > 0.0))
        omega_b = BRAKE_OMEGA_STEP / self.dt
        self._kb = self.inertia * omega_b * omega_b
        self._cb = 2.0 * self.inertia * omega_b
        self._brake_due: dict[int, float] = {}        # winch -> time its brake engages
        self._brakes: dict[int, float] = {}           # engaged winch -> anchor angle
        self._brakes_on = False
        # Plain-Python copies of the per-cable constants: for m ~ 4 a Python loop over
        # floats is faster than a dozen numpy calls on 4-vectors (bench_loop).
        self._cab: list[tuple[float, float, float, float]] = []
        self._win = list(zip(self.r.tolist(), self.inertia.tolist(), self.coulomb.tolist(),
                             self.viscous.tolist(), strict=True))

        # Buffers (the hot path writes only into these).
        self._tau = np.zeros(m)                 # the held, saturated motor torque
        self._tau_list = [0.0] * m
        self.T = np.zeros(m)                    # tensions of the last evaluation [N]
        self._jd = np.zeros(m)
        self._T_list = [0.0] * m
        self._acc_list = [0.0] * m
        self._U = np.zeros(n)
        self._np = n + m
        self.z = np.zeros(2 * (n + m))          # [theta, q, dtheta, dq]
        self._acc = np.zeros(n + m)             # [ddtheta, ddq] at the current state
        self._tmp = np.zeros(n + m)
        self._tmp2 = np.zeros(n + m)
        self._vp = np.zeros(n + m)
        self._zs = np.zeros(2 * (n + m))        # RK4 stage state
        self._k = np.zeros((4, 2 * (n + m)))    # RK4 slopes
        self._dz = np.zeros(2 * (n + m))
        self.t = 0.0
        self._fresh = False
        # Public layout <-> internal layout.
        self._to_public = np.r_[0:n, n + m:2 * n + m, n:n + m, 2 * n + m:2 * (n + m)]
        self._to_internal = np.argsort(self._to_public)
        self._x = np.zeros(2 * (n + m))
        # Observation buffers.
        self._T_obs = np.zeros(m)
        # Pinocchio updates data.oMf[...].translation in place: keep the view.
        self._ee_frame = None if robot.end_effector is None else \
            robot.model.getFrameId(robot.end_effector)
        self._ee = None if self._ee_frame is None else \
            robot.data.oMf[self._ee_frame].translation
        # the guides of routed cables, for guide_points (docs/routing.md)
        guides = [p for c in robot.cables for p in c.points[1:-1]]
        self._guide_joints = np.array([p.joint for p in guides], dtype=np.int64)
        self._guide_locals = np.array([p.local for p in guides], dtype=float).reshape(-1, 3)
        self.kernel = self._choose_kernel(kernel)
        self._set_cable_constants()
        self._step_impl: Callable[[], None] = {
            "verlet": self._step_verlet, "rk4": self._step_rk4, "euler": self._step_euler,
        }[integrator]
        self._accel: Callable[[np.ndarray, np.ndarray, float, np.ndarray], None] = \
            self._accel_reference
        #: the compiled chain is in use (module docs, "Hot path"): the steps of
        #: :meth:`advance` and the observation run in one compiled call
        self.batched = False
        if self.kernel == "numba":
            self._accel = self._accel_numba
            if integrator == "verlet":
                self._step_impl = self._compiled_verlet_step()
                if self._chain is not None:
                    self.batched = True
                    self._accel = self._accel_chain
                    self._step_impl = self._chain_step
        self._accel_free = self._accel

    # ----------------------------------------------------------------------------------
    # The fast kernels' set-up (module docs, "Hot path")
    # ----------------------------------------------------------------------------------
    def _choose_kernel(self, kernel: str) -> str:
        """Set up the requested kernel, or for ``"auto"`` the fastest that runs here."""
        reasons = {}
        for name in (KERNELS if kernel == "auto" else (kernel,)):
            why = "" if name == "reference" else self._setup_fast(name)
            if not why:
                return name
            reasons[name] = why
        raise ConfigError(f"the {kernel} kernel cannot run here: {reasons[kernel]}",
                          key="kernel", value=kernel)

    def _setup_fast(self, name: str) -> str:
        """Build the constants and views of the compiled kernel; '' when it runs here,
        else the reason why not."""
        robot, n, m = self.robot, self.n, self.m
        model, data = robot.model, robot.data
        nj = model.njoints
        if any(model.joints[i].nv != 1 or model.joints[i].idx_v != i - 1
               for i in range(1, nj)):
            return "the chain's joints are not 1-DOF joints in kinematic order"
        k = plant_kernel.compiled()
        if k is None:
            return plant_kernel.numba_status()
        # data.oMi as one (njoints, 12) array: each rotation by columns, then translation
        rot = [data.oMi[i].rotation for i in range(nj)]
        X = _strided([np.lib.stride_tricks.as_strided(r_, (12,), (8,), writeable=False)
                      for r_ in rot]) if all(r_.flags.f_contiguous for r_ in rot) else None
        if X is None or any(
                not np.array_equal(X[i, 9:], data.oMi[i].translation)
                or not np.array_equal(X[i, :9].reshape(3, 3, order="F"), rot[i])
                for i in range(nj)):
            return "Pinocchio's joint placements are not one strided array"
        self._nk = k
        self._X = X
        self._J_cols = robot.joint_jacobians       # data.J (6, n), updated in place
        # each cable's points after its winch exit (docs/routing.md): the first moving
        # one in cf, the further ones in the routing tables
        first, self._starts, self._rho_fixed, self._gp, self._gi = plant_kernel.route_tables(
            robot.anchors, [[(p.joint, p.local) for p in c.points[1:]] for c in robot.cables])
        self._pts = np.ascontiguousarray(first[:, 1:])
        cj = first[:, 0].astype(np.int64)
        self._sw = np.zeros((self._gp.shape[0], 6))
        self._ci = np.concatenate([cj, cj - 1, [model.parents[i] - 1 for i in range(1, nj)]]
                                  ).astype(np.int64)
        self._cf = np.zeros((m, len(plant_kernel.CF_COLUMNS)))
        self._kout = np.zeros(4 * m + n)           # [B (m x 3), T (m), U (n)]
        self._B = self._kout[:3 * m].reshape(m, 3)
        self._work = np.zeros((2 * n, 6))
        self._kout_obs = np.zeros(4 * m + n)       # observe()'s own outputs
        self._B_obs = self._kout_obs[:3 * m].reshape(m, 3)
        self._acc_obs = np.zeros(n + m)
        self._held_on = np.ones(m)                 # 0.0 for a disabled motor
        self._setup_chain()
        return ""

    def _setup_chain(self) -> None:
        """The compiled chain (:mod:`mbcdr_pin.model.chain_kernel`), when the model is
        one it handles: its own placements X, motion columns J and work space, so that
        no Pinocchio call is left on the hot path; every array of the compiled tick is a
        view of one buffer (:func:`~mbcdr_pin.sim.plant_kernel.chain_layout`)."""
        robot, n, m = self.robot, self.n, self.m
        model = robot.model
        packed = chain_kernel.pack_chain(model)
        self._chain: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._observed = False                     # the observation buffers hold the state
        if isinstance(packed, str):
            return
        jf, ji, grav = packed
        lay = plant_kernel.chain_layout(n, m, self._pp.shape, self._gp.shape[0])
        F = np.zeros(sum(int(np.prod(sh)) for _, sh in lay.values()))

        def part(name: str, value: np.ndarray | None = None) -> np.ndarray:
            o, shape = lay[name]
            view = F[o:o + int(np.prod(shape))].reshape(shape)
            if value is not None:
                view[...] = value
            return view

        self._F = F
        self._I = np.concatenate([[n, m, *self._pp.shape], [o for o, _ in lay.values()],
                                  self._ci, ji.reshape(-1), self._gi]).astype(np.int64)
        self.z = part("z", self.z)
        self._acc = part("acc", self._acc)
        self._vp = part("vp", self._vp)
        self._tau = part("tau", self._tau)
        self._cf = part("cf", self._cf)
        self._chain = (part("jf", jf), ji, part("grav", grav))
        X = part("X")
        X[0, [0, 4, 8]] = 1.0                      # the universe: the identity
        self._Xc = X
        self._Jc = part("J")
        self._kout = part("ko")
        self._B = self._kout[:3 * m].reshape(m, 3)
        self._work = part("work")
        self._wk = part("wk")
        self._pp = part("pp", self._pp)
        self._gp = part("gp", self._gp)
        self._sw = part("sw")
        self._kout_obs = part("ko_obs")
        self._B_obs = self._kout_obs[:3 * m].reshape(m, 3)
        self._T_obs = self._kout_obs[3 * m:4 * m]       # observe()'s tensions
        self._acc_obs = part("acc_obs")
        self._eef = part("eef", np.array([-1.0, 0.0, 0.0, 0.0]))
        if self._ee_frame is not None:
            fr = model.frames[self._ee_frame]
            self._eef[0] = fr.parentJoint
            self._eef[1:] = fr.placement.translation
        self._ee_c = part("ee")
        part("tmax", self.torque_max)
        self._held_on = part("on", self._held_on)
        part("inv_I", self._inv_inertia)
        self._no_ext = np.zeros((1, n))
        self._no_steps = np.zeros((0, n))
        self._ext1 = np.zeros(n)
        self._ext_steps: dict[int, np.ndarray] = {}

    def _set_cable_constants(self) -> None:
        """The per-cable constants of the kernel in use, from k_eff and c_eff (in place:
        the compiled step holds the arrays)."""
        self._cab = list(zip(self.rho0.tolist(), self.r.tolist(), self._k_eff.tolist(),
                             self._c_eff.tolist(), strict=True))
        if self.kernel == "numba":
            plant_kernel.pack_constants(self._pts, self._starts, self.rho0, self.r,
                                        self._k_eff, self._c_eff, self.inertia, self.coulomb,
                                        self.viscous, self._sign, self._inv_vs, out=self._cf,
                                        rho_fixed=self._rho_fixed)

    # ----------------------------------------------------------------------------------
    # State
    # ----------------------------------------------------------------------------------
    def pack(self, theta, dtheta=None, q=None, dq=None) -> np.ndarray:
        """The public state ``[theta, dtheta, q, dq]`` (zeros for the parts not given)."""
        n, m = self.n, self.m
        x = np.zeros(2 * (n + m))
        x[:n] = theta
        if dtheta is not None:
            x[n:2 * n] = dtheta
        if q is not None:
            x[2 * n:2 * n + m] = q
        if dq is not None:
            x[2 * n + m:] = dq
        return x

    def unpack(self, x: np.ndarray) -> PlantState:
        """Split a public state into (theta, dtheta, q, dq), as copies."""
        n, m = self.n, self.m
        x = np.asarray(x, dtype=float)
        return PlantState(x[:n].copy(), x[n:2 * n].copy(), x[2 * n:2 * n + m].copy(),
                          x[2 * n + m:].copy())

    @property
    def x(self) -> np.ndarray:
        """The current public state ``[theta, dtheta, q, dq]`` (a buffer, overwritten)."""
        np.take(self.z, self._to_public, out=self._x)
        return self._x

    @property
    def theta(self) -> np.ndarray:
        return self.z[:self.n]

    @property
    def q(self) -> np.ndarray:
        return self.z[self.n:self._np]

    @property
    def dtheta(self) -> np.ndarray:
        return self.z[self._np:self._np + self.n]

    @property
    def dq(self) -> np.ndarray:
        return self.z[self._np + self.n:]

    @property
    def tau(self) -> np.ndarray:
        """The held motor torque after saturation (m,) [N m] (a buffer)."""
        return self._tau

    def reset(self, x0: np.ndarray, t0: float = 0.0, tau: np.ndarray | None = None) -> None:
        """Set the state (public layout) and the time; the motor torque is ``tau`` or 0."""
        x0 = np.asarray(x0, dtype=float)
        if x0.shape != (2 * self._np,):
            raise ConfigError(f"the state must have {2 * self._np} entries "
                              "[theta, dtheta, q, dq]", key="x0", value=x0.shape)
        np.take(x0, self._to_internal, out=self.z)
        self.t = float(t0)
        self._tau[:] = 0.0
        if tau is not None:
            np.clip(tau, -self.torque_max, self.torque_max, out=self._tau)
        if self._motor_off is not None:
            self._tau[self._motor_off] = 0.0
        self._tau_list = self._tau.tolist()
        if self._note_state is not None:
            self._note_state(self.t, self.theta, self.dtheta)
        self._accel(self.z[:self._np], self.z[self._np:], self.t, self._acc)
        self._fresh = True

    def set_torque(self, tau: np.ndarray) -> np.ndarray:
        """Hold the motor torque ``clip(tau, ±torque_max)`` until the next call.

        Returns the saturated torque (a buffer), 0 for a disabled motor
        (:meth:`set_motor_enabled`). The cached winch acceleration of the Verlet
        integrator is corrected exactly (it is affine in tau).
        """
        m, n = self.m, self.n
        if self.batched:
            self._nk["chain_hold"](self._F, self._I, tau)
            return self._tau
        if self.kernel == "numba":
            self._nk["hold_torque"](tau, self.torque_max, self._held_on, self._tau, self._acc,
                                    self._inv_inertia, n)
            return self._tau
        new = self._tmp[:m]
        np.minimum(tau, self.torque_max, out=new)          # saturation (np.clip is slower)
        np.maximum(new, self._neg_torque_max, out=new)
        if self._motor_off is not None:                    # set_motor_enabled
            new[self._motor_off] = 0.0
        dtau = self._tmp2[:m]
        np.subtract(new, self._tau, out=dtau)
        np.copyto(self._tau, new)
        self._tau_list = new.tolist()
        np.multiply(dtau, self._inv_inertia, out=dtau)
        acc_q = self._acc[n:]
        np.add(acc_q, dtau, out=acc_q)
        return self._tau

    # ----------------------------------------------------------------------------------
    # Derivative (hot path)
    # ----------------------------------------------------------------------------------
    def _tensions(self, rho: list, jd: list, q: list, dq: list, out: list) -> None:
        """The one-way cable law (module docs) in plain floats; writes ``out``."""
        for j, (rho0, r, k, c) in enumerate(self._cab):
            d = rho[j] - rho0 - r * q[j]                    # stretch
            if d > 0.0:
                t = k * d - c * (jd[j] + r * dq[j])         # k d + c d', d' = -J dth - r dq
                out[j] = t if t > 0.0 else 0.0              # a cable only pulls
            else:
                out[j] = 0.0                                # slack: no damper push either

    def _passive_torque(self, th: list, dth: list) -> list:
        """tau_passive (mbcdr_pin.model.passive) in plain floats, as the compiled pass
        computes it: the stops -s(d/w)(k d + c dth), the joint damping, the constants, then
        the terms a exp(c0 + c . theta)."""
        out = self._tp
        for i, (lo, hi, k, c, w, b, bias) in enumerate(self._pj):
            x, v = th[i], dth[i]
            t = bias - b * v
            d = x - hi
            if d > 0.0:
                u = d / w
                s = 1.0 if u >= 1.0 else u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)
                t -= s * (k * d + c * v)
            d = lo - x
            if d > 0.0:
                u = d / w
                s = 1.0 if u >= 1.0 else u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)
                t += s * (k * d - c * v)
            out[i] = t
        for i, a, e, slopes in self._pterms:
            for cj, xj in zip(slopes, th, strict=True):
                e += cj * xj
            out[i] += a * math.exp(e)
        return out

    def _accel_reference(self, P: np.ndarray, V: np.ndarray, t: float,
                         out: np.ndarray) -> None:
        """Accelerations ``[ddtheta, ddq]`` at positions P = [theta, q], velocities
        V = [dtheta, dq], time t, and the held torque. Fills ``self.T`` (eq. 18).

        The reference kernel; :meth:`_accel_numba` computes the same
        (``self._accel`` is the one in use)."""
        n = self.n
        th, dth = P[:n], V[:n]
        robot = self.robot
        st = robot.update(th)                               # one kinematics pass: rho, J_c
        np.matmul(st.J_c, dth, out=self._jd)
        dq = V[n:].tolist()
        T = self._T_list
        self._tensions(st.rho.tolist(), self._jd.tolist(), P[n:].tolist(), dq, T)
        Tb = self.T
        Tb[:] = T
        U = np.matmul(Tb, st.J_c, out=self._U)              # eq. (16): U = J_c^T T
        if self.tau_ext is not None:
            np.add(U, self.tau_ext(t), out=U)
        U += self._passive_torque(th.tolist(), dth.tolist())
        # eq. (18), second line: M ddtheta + N = J_c^T T + tau_passive + tau_ext (ABA)
        out[:n] = pin.aba(robot.model, robot.data, th, dth, U)
        # eqs. (10) (sign: module docs) and (11) with the smoothed sign:
        # I ddq = tau - F_s tanh(dq / v_s) - F_v dq + sign R T
        tau, sg, ivs, acc = self._tau_list, self._sign, self._inv_vs, self._acc_list
        for j, (r, inertia, fs, fv) in enumerate(self._win):
            v = dq[j]
            acc[j] = (tau[j] - fs * math.tanh(v * ivs) - fv * v + sg * r * T[j]) / inertia
        out[n:] = acc

    def _accel_numba(self, P: np.ndarray, V: np.ndarray, t: float, out: np.ndarray) -> None:
        """:meth:`_accel_reference` with the compiled pass (``kernel="numba"``)."""
        n, m = self.n, self.m
        model, data = self.robot.model, self.robot.data
        th = np.ascontiguousarray(P[:n])
        pin.computeJointJacobians(model, data, th)
        ko = self._kout
        self._nk["cable_pass"](P, V, self._X, self._J_cols, self._tau, self._cf, self._ci,
                               ko, out, self._work, self._pp, self._gp, self._gi, self._sw)
        self.T[:] = ko[3 * m:4 * m]
        U = ko[4 * m:]
        if self.tau_ext is not None:
            np.add(U, self.tau_ext(t), out=U)
        out[:n] = pin.aba(model, data, th, np.ascontiguousarray(V[:n]), U)

    def _accel_chain(self, P: np.ndarray, V: np.ndarray, t: float, out: np.ndarray) -> None:
        """:meth:`_accel_reference` with the compiled chain (``batched``)."""
        chain = self._chain
        assert chain is not None
        jf, ji, grav = chain
        ext = self._ext1
        if self.tau_ext is not None:
            np.copyto(ext, self.tau_ext(t))
        self._observed = False
        self._nk["chain_accel"](P, V, self._tau, self._cf, self._ci, jf, ji, grav, self._Xc,
                                self._Jc, self._kout, out, self._work, self._wk, self._pp, ext,
                                self._gp, self._gi, self._sw)
        self.T = self._kout[3 * self.m:4 * self.m]

    def _chain_step(self) -> None:
        self.advance(1, observe=False)

    def _chain_observe(self) -> None:
        self._nk["chain_tick"](self._F, self._I, self._no_steps, self.dt, True, self._fresh)
        self._fresh = True
        self._observed = True

    def derivative(self, x: np.ndarray, tau: np.ndarray | None = None,
                   t: float | None = None) -> np.ndarray:
        """dx/dt in the public layout, for a state x and a torque (saturated); for tests.

        Does not change the plant's state (it does change the held torque if given).
        """
        if tau is not None:
            np.clip(tau, -self.torque_max, self.torque_max, out=self._tau)
            if self._motor_off is not None:
                self._tau[self._motor_off] = 0.0
            self._tau_list = self._tau.tolist()
        self._fresh = False
        z = np.take(np.asarray(x, float), self._to_internal)
        acc = np.zeros(self._np)
        self._accel(z[:self._np], z[self._np:], self.t if t is None else t, acc)
        dz = np.concatenate([z[self._np:], acc])
        return dz[self._to_public]

    # ----------------------------------------------------------------------------------
    # Integration
    # ----------------------------------------------------------------------------------
    def step(self) -> None:
        """Advance the state by ``dt`` with the held torque."""
        if self._brake_due:
            self._engage_due()
        self._step_impl()
        if self._brakes_on:
            self._follow_anchors()
        if self._note_state is not None and not self.batched:
            self._note_state(self.t, self.theta, self.dtheta)

    # ----------------------------------------------------------------------------------
    # Brakes (module docs, "Winch brakes")
    # ----------------------------------------------------------------------------------
    def _engage_due(self) -> None:
        """Engage the brakes whose time has come, anchored where their drum is."""
        due = [j for j, t_on in self._brake_due.items() if self.t >= t_on - 1e-12]
        if not due:
            return
        for j in due:
            del self._brake_due[j]
            self._brakes[j] = float(self.q[j])
        if not self._brakes_on:
            self._brakes_on = True
            self._accel = self._accel_braked
        # the cached acceleration of the Verlet step, again at the current state
        self._accel(self.z[:self._np], self.z[self._np:], self.t, self._acc)
        self._fresh = True

    def _apply_brakes(self, P: np.ndarray, V: np.ndarray, acc: np.ndarray) -> None:
        """Add the engaged brakes' torques to the winch accelerations ``acc[n:]``."""
        n = self.n
        for j, qa in self._brakes.items():
            inertia = self.inertia[j]
            rest = inertia * acc[n + j]                  # every other torque on the drum
            need = -self._kb[j] * (P[n + j] - qa) - self._cb[j] * V[n + j] - rest
            b = self.brake_torque[j]
            acc[n + j] += (b if need > b else -b if need < -b else need) / inertia

    def _follow_anchors(self) -> None:
        """A slipping brake's anchor follows its drum: |q - q_a| <= B / k_b."""
        for j, qa in self._brakes.items():
            reach = self.brake_torque[j] / self._kb[j]
            q = float(self.q[j])
            if q - qa > reach:
                self._brakes[j] = q - reach
            elif qa - q > reach:
                self._brakes[j] = q + reach

    def _accel_braked(self, P: np.ndarray, V: np.ndarray, t: float, out: np.ndarray) -> None:
        """The accelerations with the engaged brakes."""
        self._accel_free(P, V, t, out)
        self._apply_brakes(P, V, out)

    @property
    def brakes(self) -> dict[int, float]:
        """The engaged brakes: winch -> anchor angle [rad] (a copy)."""
        return dict(self._brakes)

    def _unbatch(self) -> None:
        """Leave the compiled chain's one-call tick for the per-step path, whose steps the
        brakes act between (module docs, "Winch brakes"); the state is the same buffer."""
        if not self.batched:
            return
        self.batched = False
        self._accel = self._accel_free = self._accel_numba
        self._step_impl = self._compiled_verlet_step()
        self._accel(self.z[:self._np], self.z[self._np:], self.t, self._acc)
        self._fresh = True

    def advance(self, steps: int, observe: bool = True) -> None:
        """``steps`` steps of :meth:`step` (a control tick's), in one compiled call when
        ``batched``, which with ``observe`` also computes the next :meth:`observe`."""
        if not self.batched:
            for _ in range(steps):
                self.step()                      # the brakes act between the steps
            return
        h = self.dt
        if self.tau_ext is None:
            ext = self._no_ext if steps == 1 else self._ext_steps.get(steps)
            if ext is None:
                ext = self._ext_steps[steps] = np.zeros((steps, self.n))
        else:                                    # the external torque at each step's end
            ext = np.array([self.tau_ext(self.t + (s + 1) * h) for s in range(steps)],
                           dtype=float).reshape(steps, self.n)
        self._nk["chain_tick"](self._F, self._I, ext, h, observe, self._fresh)
        self.t += steps * h
        self._fresh = True
        self._observed = observe
        if self._note_state is not None:
            self._note_state(self.t, self.theta, self.dtheta)

    def _step_verlet(self) -> None:
        h = self.dt
        npos = self._np
        P, V, A = self.z[:npos], self.z[npos:], self._acc
        half = np.multiply(A, 0.5 * h, out=self._tmp)     # h/2 a_n
        np.add(V, half, out=V)                            # v_{n+1/2}
        np.multiply(V, h, out=self._tmp2)
        np.add(P, self._tmp2, out=P)                      # x_{n+1}
        np.add(V, half, out=self._vp)                     # predicted v_{n+1} = v_n + h a_n
        self.t += h
        self._accel(P, self._vp, self.t, A)               # a_{n+1}
        np.multiply(A, 0.5 * h, out=self._tmp)
        np.add(V, self._tmp, out=V)                       # v_{n+1}
        self._fresh = True                                # kinematics at x_{n+1}

    def _compiled_verlet_step(self) -> Callable[[], None]:
        """:meth:`_step_verlet` with the compiled kernels (the same operations), as a
        closure over the plant's buffers (a closure's variables are cheaper to reach than
        attributes)."""
        k = self._nk
        drift, cable_pass, kick = k["verlet_drift"], k["cable_pass"], k["verlet_kick"]
        cjj, aba = pin.computeJointJacobians, pin.aba
        model, data = self.robot.model, self.robot.data
        n, m, h, npos = self.n, self.m, self.dt, self._np
        z, acc, vp, tau = self.z, self._acc, self._vp, self._tau
        P, th, vth = z[:npos], z[:n], vp[:n]
        X, J, cf, ci, ko, work, pp = self._X, self._J_cols, self._cf, self._ci, \
            self._kout, self._work, self._pp
        gp, gi, sw = self._gp, self._gi, self._sw
        T, U = ko[3 * m:4 * m], ko[4 * m:]
        self.T = T                                 # the tensions of the last evaluation

        def step() -> None:
            drift(z, acc, h, vp)
            self.t += h
            cjj(model, data, th)
            cable_pass(P, vp, X, J, tau, cf, ci, ko, acc, work, pp, gp, gi, sw)
            if self._brakes_on:
                self._apply_brakes(P, vp, acc)
            if self.tau_ext is not None:
                np.add(U, self.tau_ext(self.t), out=U)
            kick(z, acc, aba(model, data, th, vth, U), h)
            self._fresh = True

        return step

    def _step_euler(self) -> None:
        h = self.dt
        npos = self._np
        P, V, A = self.z[:npos], self.z[npos:], self._acc
        self._fresh = False
        self._accel(P, V, self.t, A)
        np.multiply(A, h, out=self._tmp)
        np.add(V, self._tmp, out=V)
        np.multiply(V, h, out=self._tmp2)
        np.add(P, self._tmp2, out=P)
        self.t += h

    def _slope(self, z: np.ndarray, t: float, out: np.ndarray) -> None:
        npos = self._np
        np.copyto(out[:npos], z[npos:])
        self._accel(z[:npos], z[npos:], t, out[npos:])

    def _step_rk4(self) -> None:
        h, z, zs, k = self.dt, self.z, self._zs, self._k
        t = self.t
        self._fresh = False
        self._slope(z, t, k[0])
        np.multiply(k[0], 0.5 * h, out=zs)
        np.add(zs, z, out=zs)
        self._slope(zs, t + 0.5 * h, k[1])
        np.multiply(k[1], 0.5 * h, out=zs)
        np.add(zs, z, out=zs)
        self._slope(zs, t + 0.5 * h, k[2])
        np.multiply(k[2], h, out=zs)
        np.add(zs, z, out=zs)
        self._slope(zs, t + h, k[3])
        dz = self._dz
        np.add(k[1], k[2], out=dz)
        np.multiply(dz, 2.0, out=dz)
        np.add(dz, k[0], out=dz)
        np.add(dz, k[3], out=dz)
        np.multiply(dz, h / 6.0, out=dz)
        np.add(z, dz, out=z)
        self.t = t + h
        npos = self._np
        self._acc[:] = k[3][npos:]

    # ----------------------------------------------------------------------------------
    # Faults
    # ----------------------------------------------------------------------------------
    def _cable_index(self, j: int, what: str) -> int:
        if isinstance(j, bool) or not isinstance(j, (int, np.integer)) or \
                not 0 <= int(j) < self.m:
            raise ConfigError(f"{what}: expected a cable index in [0, {self.m - 1}]",
                              key="cable", value=j)
        return int(j)

    def set_cable_broken(self, j: int, broken: bool = True) -> None:
        """Cable j carries no tension from now on (``broken=False`` mends it).

        Inside the plant its k and c become 0, so the one-way law gives T_j = 0 whatever
        the stretch, in every kernel, at no cost per step; its elastic energy is 0 in
        :meth:`energy_terms` (the energy it held is released at the break). The cached
        acceleration of the Verlet integrator is re-evaluated at the current state, so
        the next step starts without the cable's force.
        """
        j = self._cable_index(j, "set_cable_broken")
        self.broken = _frozen(self.broken, j, bool(broken))
        self._k_eff[j] = 0.0 if broken else self.k[j]
        self._c_eff[j] = 0.0 if broken else self.c[j]
        self._set_cable_constants()
        self._accel(self.z[:self._np], self.z[self._np:], self.t, self._acc)
        self._fresh = True

    def set_motor_enabled(self, j: int, enabled: bool) -> None:
        r"""Winch j's motor gives torque (``enabled=True``) or none from now on.

        A disabled motor's held torque is 0 at once and :meth:`set_torque` keeps it there
        (one flag per call); the winch still has its inertia, its friction and its cable:
        :math:`I_j\ddot q_j = -f(\dot q_j) + r_j T_j`, and its fail-safe brake, if it has
        one, engages ``engage_time`` later (module docs, "Winch brakes"). Enabling it again
        releases the brake and applies the next :meth:`set_torque`; until then the held
        torque stays 0.
        """
        j = self._cable_index(j, "set_motor_enabled")
        self.motor_enabled = _frozen(self.motor_enabled, j, bool(enabled))
        if enabled:                                   # power back: the brake releases
            self._brake_due.pop(j, None)
            self._brakes.pop(j, None)
            if not self._brakes and self._brakes_on:
                self._brakes_on = False
                self._accel = self._accel_free
        elif self.has_brake[j] and j not in self._brakes:
            self._brake_due[j] = self.t + float(self.brake_engage[j])
            self._unbatch()
        off = np.flatnonzero(~self.motor_enabled)
        self._motor_off = off if off.size else None
        if self.kernel == "numba":
            self._held_on[:] = self.motor_enabled
        if not enabled and self._tau[j] != 0.0:
            self._acc[self.n + j] -= self._tau[j] * self._inv_inertia[j]  # affine in tau
            self._tau[j] = 0.0
            self._tau_list = self._tau.tolist()

    # ----------------------------------------------------------------------------------
    # Observation and energy
    # ----------------------------------------------------------------------------------
    def observe(self) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Exact tensions, attachment points and end-effector position at the current state.

        After a Verlet step (or :meth:`reset`) the robot's kinematics buffers already hold
        the current posture (the step's last evaluation is at the new positions), so
        they are reused; otherwise one kinematics pass runs. The tensions are recomputed
        with the current velocities. The plant's robot is its own clone, so no query
        elsewhere can change those buffers.

        Returns buffers ``(T (m,), B (m, 3), ee (3,) or None)``, overwritten by the next
        call (and by the next step); ``ee`` is ``None`` without an end effector.
        """
        n = self.n
        if self.batched:
            if not self._observed:
                self._chain_observe()
            return self._T_obs, self._B_obs, self._ee_c if self._ee_frame is not None \
                else None
        P, V = self.z[:self._np], self.z[self._np:]
        if self.kernel != "reference":
            return self._observe_fast(P, V)
        st = self.robot.state if self._fresh else self.robot.update(P[:n])
        np.matmul(st.J_c, V[:n], out=self._jd)
        T = self._T_list
        self._tensions(st.rho.tolist(), self._jd.tolist(), P[n:].tolist(), V[n:].tolist(), T)
        self._T_obs[:] = T
        return self._T_obs, st.B, self._ee

    def _observe_fast(self, P: np.ndarray, V: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        model, data = self.robot.model, self.robot.data
        m = self.m
        if not self._fresh:
            pin.computeJointJacobians(model, data, np.ascontiguousarray(P[:self.n]))
            self._fresh = True
        ko = self._kout_obs
        self._nk["cable_pass"](P, V, self._X, self._J_cols, self._tau, self._cf, self._ci,
                               ko, self._acc_obs, self._work, self._pp, self._gp, self._gi,
                               self._sw)
        self._T_obs[:] = ko[3 * m:4 * m]
        if self._ee_frame is not None:
            pin.updateFramePlacement(model, data, self._ee_frame)
        return self._T_obs, self._B_obs, self._ee

    def guide_points(self) -> np.ndarray:
        """The routed cables' guides in the world at the current state (G, 3) [m], in the
        order of the robot's :attr:`~mbcdr_pin.model.robot.CableRobot.guide_cables`;
        after :meth:`observe`, whose kinematics it reads (a new array)."""
        gj, gl = self._guide_joints, self._guide_locals
        if self.batched:
            X = self._Xc[gj]
        elif self.kernel == "numba":
            X = self._X[gj]
        else:
            oMi = self.robot.data.oMi
            return np.array([oMi[int(i)].act(p) for i, p in zip(gj, gl, strict=True)],
                            dtype=float).reshape(-1, 3)
        # X's rows: the rotation by columns, then the translation
        return (X[:, 0:3] * gl[:, 0:1] + X[:, 3:6] * gl[:, 1:2] + X[:, 6:9] * gl[:, 2:3]
                + X[:, 9:12])

    def tensions(self, x: np.ndarray) -> np.ndarray:
        """Cable tensions (m,) [N] at a public state x (a copy)."""
        s = self.unpack(x)
        self._fresh = False
        st = self.robot.update(s.theta)
        stretch = st.rho - (self.rho0 + self.r * s.q)
        rate = -(st.J_c @ s.dtheta) - self.r * s.dq
        T = np.maximum(self._k_eff * stretch + self._c_eff * rate, 0.0)
        T[stretch <= 0.0] = 0.0
        return T

    def stretch(self, x: np.ndarray) -> np.ndarray:
        """Cable stretch rho(theta) - (rho0 + r q) (m,) [m] at a public state x."""
        s = self.unpack(x)
        self._fresh = False
        return self.robot.update(s.theta).rho - (self.rho0 + self.r * s.q)

    def energy_terms(self, x: np.ndarray, tau: np.ndarray | None = None) -> dict[str, float]:
        r"""The energy of a public state x, by parts [J].

        ``chain_kinetic`` (:math:`\tfrac12\dot\theta^T M\dot\theta`), ``gravity`` (Pinocchio's
        potential energy with the model's gravity), ``elastic``
        (:math:`\sum_{\delta_j>0}\tfrac12 k_j\delta_j^2` over the cables that are not
        broken), ``winch_kinetic``
        (:math:`\tfrac12\sum I_j\dot q_j^2`) and, when a constant motor torque ``tau`` is
        given, ``motor`` (:math:`-\tau^T q`, the potential of that conservative field;
        saturated, and 0 for a disabled motor, as :meth:`set_torque` holds it), and
        ``stops`` (the end stops' springs, :meth:`~mbcdr_pin.model.passive.PassiveJoints.
        stop_energy`; the leg's coupled elastic moments have no potential and are not
        counted).
        """
        s = self.unpack(x)
        self._fresh = False
        model, data = self.robot.model, self.robot.data
        kin = float(pin.computeKineticEnergy(model, data, s.theta, s.dtheta))
        pot = float(pin.computePotentialEnergy(model, data, s.theta))
        d = self.stretch(x)
        elastic = float(0.5 * np.sum(self._k_eff * np.where(d > 0.0, d, 0.0) ** 2))
        wk = float(0.5 * np.sum(self.inertia * s.dq ** 2))
        motor = 0.0
        if tau is not None:
            held = np.clip(tau, -self.torque_max, self.torque_max)
            held[~self.motor_enabled] = 0.0
            motor = float(-np.dot(held, s.q))
        return {"chain_kinetic": kin, "gravity": pot, "elastic": elastic,
                "winch_kinetic": wk, "motor": motor,
                "stops": self.passive.stop_energy(s.theta)}

    def energy(self, x: np.ndarray, tau: np.ndarray | None = None) -> float:
        """Total energy [J]: link kinetic + gravity + cable elastic + winch kinetic
        (- tau^T q for a constant motor torque tau). See :meth:`energy_terms`."""
        return float(sum(self.energy_terms(x, tau).values()))


# --------------------------------------------------------------------------------------
# Helper: pretensioned initial states
# --------------------------------------------------------------------------------------
def static_pretension(robot: CableRobot, theta: np.ndarray, *, solver=None,
                      stiffness: np.ndarray | None = None
                      ) -> tuple[np.ndarray, np.ndarray, str]:
    r"""Winch angles that hold the chain at rest at ``theta``, and their tensions.

    Solves the tension QP for the static load, :math:`W(\theta) T_0 = g(\theta)`, and sets
    the winches so that each cable is stretched by :math:`T_0 / k`:

    .. math:: q_0 = R^{-1}(\rho(\theta) - T_0 / k - \rho_0)

    Args:
        robot: the cable robot.
        theta: the posture (n,) [rad].
        solver: a :class:`~mbcdr_pin.tension.TensionSolver` (default: a new one,
            ``min_norm``, ``auto``, with the robot's bounds).
        stiffness: the plant's k [N/m] (default: the robot's).

    Returns:
        ``(q0 (m,), T0 (m,), status)``.
    """
    from ..tension import TensionSolver

    theta = np.asarray(theta, dtype=float)
    if solver is None:
        solver = TensionSolver(robot.n_dof, robot.n_cables, robot.t_min, robot.t_max,
                               method="auto")
    k = robot.stiffness if stiffness is None else np.asarray(stiffness, float)
    W = np.ascontiguousarray(robot.cable_jacobian(theta).T)
    # the static load: gravity less the passive moments at rest (the plant's, known to
    # the controller or not: the winches hold the physical chain)
    g = robot.gravity_torque(theta) - robot.passive.torque(theta, np.zeros(robot.n_dof))
    res = solver.solve(W, g)
    T0 = np.asarray(res.T, dtype=float).copy()
    rho = robot.cable_lengths(theta)
    q0 = (rho - T0 / k - robot.winch.rho0) / robot.winch.r
    return q0, T0, res.status
