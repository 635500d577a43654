r"""The supervisor's thresholds, resolved: the ``safety:`` section over defaults that
follow the robot, the task, the sensors and the control period.

Each default and its reason (the README's table repeats them):

=====================  ===========================================  ====================
monitor                default                                      why
=====================  ===========================================  ====================
tension                δ = t_min / 2 (5 N on the leg), held 3 ms    half the smallest
                                                                    tension is lost before
                                                                    it trips; a broken
                                                                    cable (T = 0) trips in
                                                                    3-4 ms, inside the
                                                                    5 ms target
range of motion        the URDF's limits less 2° (0.035 rad; 5 mm   a protective margin
                       for a prismatic joint); ``safety.rom`` per   before the mechanical
                       patient                                      limit
joint speed            1.5 × the task's own peak speed per joint,   the prescribed motion
                       and 1 rad/s (0.1 m/s) above it at least,     plus 50 %: a faster
                       at most the URDF's velocity limit; held
                       10 ms (both speed monitors)                  one is not the
                                                                    therapist's; the hold
                                                                    rides out a quantised
                                                                    encoder's rate noise
winch speed            the winch speed of every joint at its limit  a kinematic bound:
                       at once, at home and at every posture of     faster is not a motion
                       the task (Σ |J_c| v / r)                     of the limb
torque saturation      ±torque_max for 50 ms                        brief saturation is a
                                                                    transient, a long one
                                                                    a lost grip
encoder jump           four counts (1e-4 rad for an ideal encoder)  the reading's change
                       plus 20 rad/s × Δt, beyond the commanded     over a tick that the
                       rate × Δt                                    commanded rate does
                                                                    not explain, above a
                                                                    quantised reading's
                                                                    and a tracking lag's
encoder frozen         rate 5 rad/s off the commanded (its matched  a reading that stops
                       filter), 5 ms                                while its winch is
                                                                    driven; above the
                                                                    rate noise of a
                                                                    4096-count encoder at
                                                                    50 Hz
FK residual            0.2 mm, 3 ms                                 five counts of a
                                                                    4096-count encoder on
                                                                    a 25 mm drum; the
                                                                    noise-free residual is
                                                                    1e-8 m
winch model            10 N, filtered at 20 Hz, 10 ms               the winch's own
                                                                    equation against its
                                                                    load cell; friction's
                                                                    Coulomb term (0.8 N on
                                                                    the leg) is left out
overrun                one control period; ``warn``                 a tick that misses its
                                                                    deadline (the wall
                                                                    clock of this machine,
                                                                    not a real-time one)
at rest                every joint slower than 0.05 rad/s           the stop criterion of
                                                                    the fault scenarios'
                                                                    checks
controlled stop        0.3 s                                        a quintic stop inside
                                                                    the e-stop's 0.5 s
=====================  ===========================================  ====================

**Floors.** A derived limit is never below what the nominal task itself needs, given its
reference (:func:`resolve_settings`'s ``reference``): the joint and winch speed limits are
at least :data:`NEED_FACTOR` × the task's own peak speeds (a URDF velocity limit below
them does not lower them; a cable whose planned winch speed is about 0 at home still
moves along the task), and at least the rate of four encoder counts in one tick (the
estimate's rate noise; 1e-4 rad for an ideal encoder); the range of motion holds the
task's joint range plus :data:`ROM_TASK_HEADROOM` (within the URDF's limits). Values set
in the ``safety:`` section are the user's and are not raised.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Final

import numpy as np

if TYPE_CHECKING:
    from ..model.robot import CableRobot
    from ..plan.reference import Reference

__all__ = ["NEED_FACTOR", "RESIDUAL_SIGMAS", "ROM_MARGIN_PRISMATIC", "ROM_MARGIN_REVOLUTE",
           "ROM_TASK_HEADROOM", "SafetySettings", "resolve_settings"]

#: The default range of motion's margin inside the URDF's limits [rad], [m].
ROM_MARGIN_REVOLUTE: Final = math.radians(2.0)
ROM_MARGIN_PRISMATIC: Final = 0.005
#: The encoder-jump check allows this much rate off the commanded [rad/s].
JUMP_RATE: Final = 20.0
#: The default joint speed limit above the task's own peak [-], and at least this much
#: above it [rad/s], [m/s] (a joint the task barely moves still has room to re-enter).
SPEED_FACTOR: Final = 1.5
SPEED_ALLOWANCE_REVOLUTE: Final = 1.0
SPEED_ALLOWANCE_PRISMATIC: Final = 0.1
#: A derived speed limit is at least this factor × the nominal task's own peak [-]: the
#: tracking errors and the estimate's rate noise ride on the planned speed.
NEED_FACTOR: Final = 1.25
#: The derived range of motion holds the task's joint range plus this [rad], [m] (within
#: the URDF's limits).
ROM_TASK_HEADROOM: Final = (0.01, 0.001)
#: The residual monitor's limit is at least this many standard deviations of a measured
#: length (a false trip under the sensors' own noise is then a 6-sigma event per tick).
RESIDUAL_SIGMAS: Final = 6.0


@dataclass(frozen=True)
class SafetySettings:
    """Every threshold of the supervisor (module docs), per joint (n,) or winch (m,).

    Attributes (times in seconds):
        enabled: whether the supervisor runs.
        t_low, t_high: the tension band (m,) [N].
        rom_lower, rom_upper: the range of motion (n,).
        joint_speed (n,), winch_speed (m,): speed limits.
        encoder_jump (m,): the largest reading change in one tick [rad].
        frozen_rate: [rad/s]; residual: [m]; winch_model: [N]; winch_model_hz: [Hz].
        holds: how long each monitor's violation must last, by monitor name [s].
        overrun: [s]; overrun_action: ``warn`` or ``stop``.
        rest_speed: [rad/s or m/s]; stop_duration: [s].
        encoder_step: one encoder count [rad] (0: an ideal encoder), for the diagnosis.
        joint_units: each joint's unit, ``rad`` or ``m``, for the messages.
        torque_max: each motor's torque limit [N m], for the messages.
        length_std: the standard deviation of a measured cable length under the
            sensors' noise [m] (:meth:`~mbcdr_pin.estimation.noise.SensorNoise.
            length_std`, the largest over the cables; 0 for ideal sensors): the
            residual monitor's limit is never below :data:`RESIDUAL_SIGMAS` of it.
        motor: a drive's applied torque may be off its last command by this fraction
            of its torque_max [-].
    """

    enabled: bool
    t_low: np.ndarray
    t_high: np.ndarray
    rom_lower: np.ndarray
    rom_upper: np.ndarray
    joint_speed: np.ndarray
    winch_speed: np.ndarray
    encoder_jump: np.ndarray
    frozen_rate: float
    residual: float
    winch_model: float
    winch_model_hz: float
    holds: dict[str, float] = field(default_factory=dict)
    overrun: float = 1e-3
    overrun_action: str = "warn"
    rest_speed: float = 0.05
    stop_duration: float = 0.3
    encoder_step: float = 0.0
    joint_units: tuple[str, ...] = ()
    torque_max: tuple[float, ...] = ()
    length_std: float = 0.0
    motor: float = 0.02

    def describe(self) -> dict[str, Any]:
        """JSON-ready, for the Result's metadata."""
        out: dict[str, Any] = {}
        for k, v in self.__dict__.items():
            out[k] = v.tolist() if isinstance(v, np.ndarray) else (
                dict(v) if isinstance(v, dict) else list(v) if isinstance(v, tuple) else v)
        return out


def resolve_settings(robot: CableRobot, *, dt: float, task_speed: np.ndarray,
                     encoder_step: float | None,
                     reference: Reference | None = None,
                     length_std: float = 0.0) -> SafetySettings:
    """The robot's ``safety:`` section over the defaults (module docs).

    Args:
        robot: the robot (its cable file's ``safety:`` section, limits and winches).
        dt: the control period [s].
        task_speed: the task's own peak speed per joint (n,) (from its reference).
        encoder_step: one count [rad], or None for an ideal encoder.
        reference: the nominal task's reference (its postures θ_d and planned winch
            speeds q̇_d): the floors of the module docs. Without it, the winch speed
            bound is taken at home only and the floors use ``task_speed`` alone.
        length_std: :attr:`SafetySettings.length_std` [m].
    """
    cfg = robot.config.safety
    v = cfg.values
    n, m = robot.n_dof, robot.n_cables
    t_min, t_max = np.asarray(robot.t_min, float), np.asarray(robot.t_max, float)
    band = float(v.get("tension_band", 0.5 * float(np.min(t_min))))
    margin = np.array([ROM_MARGIN_PRISMATIC if kind == "prismatic" else ROM_MARGIN_REVOLUTE
                       for kind in robot.joint_kinds])
    if "rom_margin" in v:
        margin = np.full(n, float(v["rom_margin"]))
    lo, hi = robot.lower + margin, robot.upper - margin
    if reference is not None and "rom_margin" not in v:
        # the range of motion holds the task's own range (and its headroom)
        head = np.array([ROM_TASK_HEADROOM[1] if kind == "prismatic" else
                         ROM_TASK_HEADROOM[0] for kind in robot.joint_kinds])
        theta = np.asarray(reference.theta, float)
        lo = np.maximum(np.minimum(lo, theta.min(axis=0) - head), robot.lower)
        hi = np.minimum(np.maximum(hi, theta.max(axis=0) + head), robot.upper)
    for joint, (a, b) in cfg.rom.items():
        i = robot.joint_names.index(joint)
        lo[i], hi[i] = a, b
    vel = np.asarray(robot.model.velocityLimit, float)
    vel = np.where(np.isfinite(vel) & (vel > 0), vel, np.inf)
    allowance = np.array([SPEED_ALLOWANCE_PRISMATIC if kind == "prismatic" else
                          SPEED_ALLOWANCE_REVOLUTE for kind in robot.joint_kinds])
    peak = np.asarray(task_speed, float)
    if reference is not None:
        peak = np.maximum(peak, np.abs(np.asarray(reference.dtheta, float)).max(axis=0))
    count = 1e-4 if encoder_step is None else 4.0 * encoder_step
    joint_speed = np.asarray(v["joint_speed"], float) if "joint_speed" in v else \
        np.maximum(np.minimum(np.maximum(SPEED_FACTOR * peak, peak + allowance), vel),
                   NEED_FACTOR * peak)
    if "winch_speed" in v:
        winch_speed = np.broadcast_to(np.asarray(v["winch_speed"], float), (m,)).copy()
    else:
        limit = np.maximum(np.where(np.isfinite(vel), vel, joint_speed), joint_speed)
        r = np.asarray(robot.winch.r, float)
        J = np.abs(robot.cable_jacobian(robot.home))
        if reference is not None:  # W = J_c^T along the task (eq. 16)
            J = np.maximum(J, np.abs(np.asarray(reference.W, float)).max(axis=0).T)
        winch_speed = (J @ limit) / r
        if reference is not None:
            need = np.abs(np.asarray(reference.dq, float)).max(axis=0)
            winch_speed = np.maximum(winch_speed, NEED_FACTOR * need)
        winch_speed = np.maximum(winch_speed, count / dt)
    frozen_rate = float(v.get("frozen_rate", 5.0))
    jump = np.broadcast_to(np.asarray(v["encoder_jump"], float), (m,)).copy() \
        if "encoder_jump" in v else np.full(m, count + JUMP_RATE * dt)
    holds = {"tension": float(v.get("tension_hold", 0.003)), "rom": 0.0,
             "joint_speed": float(v.get("speed_hold", 0.01)),
             "winch_speed": float(v.get("speed_hold", 0.01)),
             "torque": float(v.get("torque_hold", 0.05)), "encoder_jump": 0.0,
             "encoder_frozen": float(v.get("frozen_hold", 0.005)),
             "residual": float(v.get("residual_hold", 0.003)),
             "winch_model": float(v.get("winch_model_hold", 0.01))}
    return SafetySettings(
        enabled=cfg.enabled, t_low=t_min - band, t_high=t_max + band, rom_lower=lo,
        rom_upper=hi, joint_speed=np.broadcast_to(joint_speed, (n,)).copy(),
        winch_speed=winch_speed, encoder_jump=jump,
        frozen_rate=frozen_rate, residual=float(v.get("residual", 2e-4)),
        winch_model=float(v.get("winch_model", 10.0)),
        winch_model_hz=float(v.get("winch_model_hz", 20.0)), holds=holds,
        overrun=float(v.get("overrun", dt)), overrun_action=cfg.overrun_action,
        rest_speed=float(v.get("rest_speed", 0.05)),
        stop_duration=float(v.get("stop_duration", 0.3)),
        encoder_step=0.0 if encoder_step is None else float(encoder_step),
        joint_units=tuple("m" if kind == "prismatic" else "rad" for kind in robot.joint_kinds),
        torque_max=tuple(float(x) for x in np.asarray(robot.winch.torque_max, float)),
        length_std=float(length_std), motor=float(v.get("motor", 0.02)))
