r"""Scenario presets: the runs behind ``mbcdr run --scenario NAME``, on any model.

=================  =====================================================================
name               what it runs
=================  =====================================================================
``nominal``        the task (three cycles), starting on the reference (winches at the
                   compensated q_d(0)).
``convergence``    starts at rest off the reference's start, the winches holding that
                   posture with the static pretension (:func:`~mbcdr_pin.sim.plant.
                   static_pretension`); 1 s. The offset: the cable file's
                   ``scenarios.convergence.offset``, else the leg preset (the paper's
                   case, :mod:`~mbcdr_pin.sim.leg_presets`), else every driven joint by
                   :data:`DEFAULT_OFFSET_REVOLUTE` rad (:data:`DEFAULT_OFFSET_PRISMATIC` m
                   for a prismatic joint), at most 10 % of its range, clipped to the
                   limits.
``mass-mismatch``  the plant's masses and inertias at +20 % and at -20 % (two runs), the
                   controller keeps the nominal model; three cycles.
``disturbance``    a joint torque pulse; two cycles. The pulse: the cable file's
                   ``scenarios.disturbance``, else the leg preset (the paper's mid-swing
                   pulse, :mod:`~mbcdr_pin.sim.leg_presets`), else the joint with the
                   largest reflected inertia (the largest diagonal entry of M at the
                   start), 20 % of the peak reference torque of that joint, 0.2 s centred
                   at 75 % of the cycle.
``noise``          encoders of 4096 counts per revolution plus Gaussian noise of half a
                   count, rate filter at 50 Hz, load cells with Gaussian noise of 0.5 N;
                   three cycles.
=================  =====================================================================

:func:`run_scenario` runs a preset with merged :class:`~mbcdr_pin.sim.options.RunOptions`
and returns one :class:`ScenarioRun` per run (two for ``mass-mismatch``). Each preset
says what its runs must satisfy (:class:`Checks`); the metrics
(:mod:`mbcdr_pin.report.metrics`) decide, from the Result, whether they do.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final, NamedTuple

import numpy as np

from ..config.sections import CONTROLLERS, FaultConfig
from ..control.base import Controller
from ..control.ctc import ComputedTorqueController, default_ctc_gains
from ..control.gains import model_gains
from ..control.pd import PDController
from ..control.smc import SlidingModeController
from ..control.smc_reentry import ReentrySMC, default_joint_gains
from ..exceptions import ConfigError
from ..model.robot import CableRobot
from ..plan.motion_prep import time_scaled
from ..plan.reference import Reference, sampled_reference
from ..plan.task import Task, task_trajectory
from ..safety.settings import resolve_settings
from ..safety.supervisor import Supervisor
from ..tension import TensionSolver
from .fault_presets import default_fault
from .faults import DEFAULT_SIZE, Fault
from .leg_presets import leg_convergence_offset, leg_disturbance
from .loop import simulate
from .options import RunOptions, merge_options
from .plant import Plant, static_pretension
from .result import Result
from .sensors import Encoder, LoadCell

if TYPE_CHECKING:
    from ..config.sections import DisturbanceConfig

__all__ = ["SCENARIOS", "Checks", "Scenario", "ScenarioRun", "convergence_offset",
           "disturbance_pulse", "make_controller", "resolve_scenario", "run_scenario"]

#: Default convergence offset of a revolute joint [rad] (the paper's 0.05 rad).
DEFAULT_OFFSET_REVOLUTE: Final = 0.05
#: Default convergence offset of a prismatic joint [m].
DEFAULT_OFFSET_PRISMATIC: Final = 0.01
#: The default offset is at most this fraction of the joint's range [-].
OFFSET_RANGE_FRACTION: Final = 0.1


@dataclass(frozen=True)
class Checks:
    """What a scenario requires of its runs (the exit-status rules of ``mbcdr run``).

    Attributes:
        converge: the winch error must end below the convergence tolerance.
        transient_slack: slack is allowed before convergence (a run that starts off its
            reference, or is pushed off it); never after it.
        fault: a fault scenario: the supervisor must trip within ``detect_within`` [s]
            of the fault, the limb be at rest within ``rest_within`` [s] of it, no joint
            beyond its range of motion and no tension above t_max after it. Any other
            scenario fails on a protective stop.
    """

    converge: bool = True
    transient_slack: bool = False
    fault: bool = False
    detect_within: float = 0.01
    rest_within: float = 1.0


@dataclass(frozen=True)
class Scenario:
    """A scenario preset.

    Attributes:
        name: the preset's name (``mbcdr run --scenario NAME``).
        description: one line.
        cycles: duration in task periods (used when ``duration`` is None).
        duration: duration [s], overrides ``cycles``.
        offset_start: start at rest off the reference (:func:`convergence_offset`).
        mass_factors: one run per factor; the plant's masses and inertias are scaled,
            the controller's model is not.
        pulse: a joint torque pulse (:func:`disturbance_pulse`).
        encoder: Encoder settings of the preset (resolution, noise_std, cutoff_hz, seed).
        load_cell: LoadCell settings of the preset (noise_std, bias, cutoff_hz,
            resolution, seed).
        checks: what its runs must satisfy.
        fault: the fault it injects (:mod:`mbcdr_pin.sim.faults`), or None.
    """

    name: str
    description: str
    cycles: float = 3.0
    duration: float | None = None
    offset_start: bool = False
    mass_factors: tuple[float, ...] = (1.0,)
    pulse: bool = False
    encoder: Mapping[str, Any] = field(default_factory=dict)
    load_cell: Mapping[str, Any] = field(default_factory=dict)
    checks: Checks = Checks()
    fault: str | None = None


SCENARIOS: dict[str, Scenario] = {s.name: s for s in (
    Scenario("nominal", "the task, three cycles, starting on the reference", cycles=3.0),
    Scenario("convergence", "starts at rest off the reference (by default 0.05 rad per joint; "
             "the leg preset: the paper's case), winches pretensioned there; 1 s", duration=1.0,
             offset_start=True, checks=Checks(converge=True, transient_slack=True)),
    Scenario("mass-mismatch", "plant masses and inertias +20 % and -20 % (two runs), "
             "controller nominal", cycles=3.0, mass_factors=(1.2, 0.8),
             checks=Checks(converge=False)),
    Scenario("disturbance", "a joint torque pulse of 0.2 s in the first cycle", cycles=2.0,
             pulse=True, checks=Checks(converge=True, transient_slack=True)),
    Scenario("noise", "encoders of 4096 counts/rev plus noise, rate filter at 50 Hz; load "
             "cells with 0.5 N of noise", cycles=3.0,
             encoder={"resolution": 4096, "noise_std": 0.5 * 2.0 * math.pi / 4096,
                      "cutoff_hz": 50.0, "seed": 1},
             load_cell={"noise_std": 0.5, "seed": 2},
             checks=Checks(converge=False)),
    Scenario("cable-break", "a cable breaks (by default the worst case of the task); the "
             "supervisor stops the limb", fault="cable-break", cycles=1.0,
             checks=Checks(converge=False, transient_slack=True, fault=True,
                           detect_within=0.005)),
    Scenario("encoder-freeze", "a winch encoder freezes", fault="encoder-freeze", cycles=1.0,
             checks=Checks(converge=False, transient_slack=True, fault=True)),
    Scenario("encoder-glitch", "a winch encoder loses counts: its reading jumps",
             fault="encoder-glitch", cycles=1.0,
             checks=Checks(converge=False, transient_slack=True, fault=True)),
    Scenario("load-cell-bias", "a load cell reads 30 N too much", fault="load-cell-bias",
             cycles=1.0,
             checks=Checks(converge=False, transient_slack=True, fault=True,
                           detect_within=0.05)),
    Scenario("motor-loss", "a winch motor gives no torque", fault="motor-loss", cycles=1.0,
             checks=Checks(converge=False, transient_slack=True, fault=True)),
    Scenario("e-stop", "the emergency stop, half way through the first cycle",
             fault="e-stop", cycles=1.0,
             checks=Checks(converge=False, transient_slack=True, fault=True,
                                          detect_within=0.002, rest_within=0.5)),
    Scenario("overspeed", "the task played 1.6 times as fast as prescribed; two cycles",
             fault="overspeed", cycles=2.0,
             checks=Checks(converge=False, transient_slack=True, fault=True,
                           detect_within=1.0)),
)}

#: A fault scenario runs this long after its fault [s].
FAULT_TAIL: Final = 1.5
#: A re-entry keeps its joint speeds under this share of the supervisor's limits [-].
REENTRY_SPEED_SHARE: Final = 0.9


class ScenarioRun(NamedTuple):
    """One run of a scenario: ``label, result, checks = run``."""

    label: str
    result: Result
    checks: Checks


def resolve_scenario(name_or_scenario: str | Scenario) -> Scenario:
    """The preset of that name (or the Scenario itself)."""
    if isinstance(name_or_scenario, Scenario):
        return name_or_scenario
    if name_or_scenario not in SCENARIOS:
        raise ConfigError(f"unknown scenario (choose from: {', '.join(SCENARIOS)})",
                          key="--scenario", value=name_or_scenario)
    return SCENARIOS[name_or_scenario]


# --------------------------------------------------------------------------------------
# Starts and pulses on any model
# --------------------------------------------------------------------------------------
def convergence_offset(robot: CableRobot) -> dict[str, float]:
    """The convergence scenario's joint offsets {joint: offset} (module docs)."""
    cfg = robot.config
    if cfg.scenarios.convergence_offset is not None:
        return dict(cfg.scenarios.convergence_offset)
    leg = leg_convergence_offset(cfg.roles)
    if leg is not None:
        return leg
    out = {}
    for i, name in enumerate(robot.joint_names):
        base = DEFAULT_OFFSET_PRISMATIC if robot.joint_kinds[i] == "prismatic" \
            else DEFAULT_OFFSET_REVOLUTE
        out[name] = min(base, OFFSET_RANGE_FRACTION * float(robot.upper[i] - robot.lower[i]))
    return out


def offset_start(robot: CableRobot, reference: Reference, objective: str) -> np.ndarray:
    """The initial state ``[theta, 0, q0, 0]``: at rest at the offset posture, the winches
    holding it with the static pretension (the controller's tension objective)."""
    n, m = robot.n_dof, robot.n_cables
    theta0 = np.array(reference.theta[0], dtype=float)
    for joint, d in convergence_offset(robot).items():
        theta0[robot.joint_names.index(joint)] += d
    theta0 = np.clip(theta0, robot.lower, robot.upper)
    q0, _, _ = static_pretension(robot, theta0, solver=TensionSolver(
        n, m, robot.t_min, robot.t_max, objective=objective, method="auto"))
    return np.concatenate([theta0, np.zeros(n), q0, np.zeros(m)])


@dataclass(frozen=True)
class Pulse:
    """A joint torque pulse: joint, torque [N m or N], start and end [s]."""

    joint: str
    torque: float
    start: float
    end: float

    def function(self, robot: CableRobot) -> Callable[[float], np.ndarray]:
        """``tau_ext(t)`` for the plant (the same array every call)."""
        on = np.zeros(robot.n_dof)
        on[robot.joint_names.index(self.joint)] = self.torque
        off = np.zeros(robot.n_dof)
        t0, t1 = self.start, self.end

        def tau_ext(t: float) -> np.ndarray:
            return on if t0 <= t < t1 else off

        return tau_ext


def disturbance_pulse(robot: CableRobot, reference: Reference, period: float) -> Pulse:
    """The disturbance scenario's pulse (module docs)."""
    cfg = robot.config
    given: DisturbanceConfig = cfg.scenarios.disturbance
    leg = leg_disturbance(cfg.roles)
    joint = given.joint or (leg.joint if leg else None)
    if joint is None:
        M = robot.mass_matrix(np.asarray(reference.theta[0], float))
        joint = robot.joint_names[int(np.argmax(np.diag(M)))]
    i = robot.joint_names.index(joint)
    torque = given.torque if given.torque is not None else (
        leg.torque if leg and leg.joint == joint and leg.torque is not None else None)
    if torque is None:
        peak = float(np.max(np.abs(reference.U[:, i]))) if len(reference.t) else 0.0
        torque = 0.2 * peak if peak > 1e-9 else 1.0
    phase = given.phase if given.phase is not None else 0.75
    length = given.length if given.length is not None else 0.2
    centre = phase * period
    return Pulse(joint, float(torque), centre - 0.5 * length, centre + 0.5 * length)


# --------------------------------------------------------------------------------------
# Running
# --------------------------------------------------------------------------------------
def make_controller(robot: CableRobot, reference: Reference, options: RunOptions,
                    kind: str | None = None) -> Controller:
    """The controller ``kind`` (default: the options') with the options' settings: the
    model's default gains (:func:`~mbcdr_pin.control.gains.model_gains`,
    :func:`~mbcdr_pin.control.smc_reentry.default_joint_gains`; CTC at the SMC surface's
    rate) with the options' overrides."""
    kind = options.controller if kind is None else kind
    smc_gains, pd_gains = model_gains(robot, options.dt_control)
    solver = TensionSolver(robot.n_dof, robot.n_cables, robot.t_min, robot.t_max,
                           objective=options.objective, method="auto")
    comp = options.stretch_compensation
    if kind not in CONTROLLERS:
        raise ConfigError(f"must be one of {', '.join(CONTROLLERS)}", key="--controller",
                          value=kind)
    given = options.gains_for(kind)
    if kind == "smc":
        return SlidingModeController(robot, reference, smc_gains.with_values(given),
                                     switching=options.switching, law=options.law,
                                     stretch_compensation=comp, tension_solver=solver)
    if kind == "smc-reentry":
        gains = smc_gains.with_values(given)
        return ReentrySMC(robot, reference, gains,
                          joint=default_joint_gains(robot, gains).with_values(given),
                          switching=options.switching, stretch_compensation=comp,
                          tension_solver=solver)
    if kind == "ctc":
        return ComputedTorqueController(robot, reference,
                                        default_ctc_gains(smc_gains).with_values(given),
                                        pd_gains.with_values(given),
                                        stretch_compensation=comp, tension_solver=solver)
    return PDController(robot, reference, pd_gains.with_values(given),
                        stretch_compensation=comp, tension_solver=solver)


def run_duration(options: RunOptions, task: Task) -> float:
    """The simulated time [s]: the options', else the preset's duration or cycles (the
    task's ``repeat`` replaces the preset's cycles)."""
    if options.duration is not None:
        return float(options.duration)
    sc = resolve_scenario(options.scenario)
    cycles = sc.cycles if task.repeat is None else task.repeat
    return float(sc.duration) if sc.duration is not None else cycles * task.span


def run_scenario(robot: CableRobot, options: RunOptions | str | None = None, *,
                 task: Task | None = None, controller: str | None = None,
                 meta: Mapping[str, Any] | None = None,
                 record_to: Callable[[str], str | Path] | None = None,
                 chunk_rows: int | None = None) -> list[ScenarioRun]:
    """Run a scenario preset on ``robot``.

    Args:
        robot: the robot (its cable file gives the task, the YAML options, the roles).
        options: merged options (:func:`~mbcdr_pin.sim.options.merge_options`), or a
            scenario name (then the YAML and preset options apply); default ``nominal``.
        task: the task (default: the cable file's, :func:`~mbcdr_pin.plan.task.
            task_trajectory`).
        controller: run this controller instead of the options' (for ``--compare``).
        meta: extra metadata for every Result.
        record_to: the result file of each run, from its label (``nominal``,
            ``mass+20%``, ...): the run streams its ticks there
            (:func:`~mbcdr_pin.sim.loop.simulate`'s ``record_to``) and its Result reads
            the file. None (default): every Result is held in memory.
        chunk_rows: the recorder's buffer and the file's chunk length [ticks] (default
            :data:`~mbcdr_pin.sim.result_file.CHUNK_ROWS`).

    Returns:
        One :class:`ScenarioRun` per run (two for ``mass-mismatch``).
    """
    if options is None or isinstance(options, str):
        options = merge_options(robot, options or "nominal")
    sc = resolve_scenario(options.scenario)
    task = task_trajectory(robot) if task is None else task
    dtc = options.dt_control
    prescribed = task
    fault = None
    if sc.fault == "overspeed":
        factor = options.fault.size or robot.config.scenarios.faults.get(
            "overspeed", FaultConfig()).size or DEFAULT_SIZE["overspeed"]
        task = replace(task, trajectory=time_scaled(task.trajectory, factor),
                       speed=task.speed * factor)
        fault = Fault("overspeed", 0.0, size=factor)
    duration = run_duration(options, task)
    K0 = int(round(duration / dtc)) + 1
    reference = sampled_reference(robot, task.trajectory, K0, dtc)
    ctrl = make_controller(robot, reference, options, controller)
    if sc.fault is not None and sc.fault != "overspeed":
        fault = default_fault(robot, sc.fault, ctrl, task.span, dtc, time=options.fault.time,
                              cable=options.fault.cable, size=options.fault.size)
        if options.duration is None:
            # the run: to the fault and FAULT_TAIL after it
            duration = fault.time + FAULT_TAIL
            K = int(round(duration / dtc)) + 1
            if K > K0:
                reference = sampled_reference(robot, task.trajectory, K, dtc)
                ctrl = make_controller(robot, reference, options, controller)
        elif fault.time > duration:
            raise ConfigError(f"the fault at {fault.time:g} s is after the run's end "
                              f"({duration:g} s)", key="--fault-time", value=fault.time)
    x0 = offset_start(robot, reference, options.objective) if sc.offset_start else None
    pulse = disturbance_pulse(robot, reference, task.span) if sc.pulse else None
    settings = None
    if options.safety and robot.config.safety.enabled:
        nominal = sampled_reference(robot, prescribed.trajectory,
                                    int(round(prescribed.span / dtc)) + 1, dtc)
        ref_speed = np.abs(nominal.dtheta)  # the nominal task: the limits' floors
        settings = resolve_settings(robot, reference=nominal, dt=dtc,
                                    task_speed=ref_speed.max(axis=0),
                                    encoder_step=Encoder(robot.n_cables,
                                                         **options.encoder.as_kwargs()).step)
    runs: list[ScenarioRun] = []
    for factor in sc.mass_factors:
        plant_robot = robot if factor == 1.0 else robot.scaled(factor)
        plant = Plant(plant_robot, dt=options.dt_plant, integrator=options.integrator,
                      tau_ext=None if pulse is None else pulse.function(robot))
        label = sc.name if len(sc.mass_factors) == 1 else \
            f"mass{(factor - 1.0) * 100:+.0f}%"
        info: dict[str, Any] = {"scenario": sc.name, "run": label, "mass_factor": factor,
                                "task": task.describe(),
                                "period": task.span, "joint_kinds": list(robot.joint_kinds),
                                "options": options.describe()}
        if pulse is not None:
            info["pulse"] = {"joint": pulse.joint, "torque": pulse.torque,
                             "start_s": pulse.start, "end_s": pulse.end}
        if x0 is not None:
            info["offset"] = convergence_offset(robot)
        if fault is not None and fault.kind == "overspeed":
            info["faults"] = [{**fault.describe(), "injected_s": 0.0}]
        if meta:
            info.update(meta)
        supervisor = None
        if settings is not None:
            smc_gains, pd_gains = model_gains(robot, dtc)
            supervisor = Supervisor(robot, settings, ctrl, dtc, pd_gains,
                                    float(np.min(smc_gains.lam)))
            if isinstance(ctrl, ReentrySMC):       # a re-entry keeps under the limits
                ctrl.speed_limit = REENTRY_SPEED_SHARE * settings.joint_speed
        faults = [fault] if fault is not None and fault.kind != "overspeed" else []
        res = simulate(robot, reference, ctrl, plant, duration=duration, dt_control=dtc,
                       x0=x0, encoder=Encoder(robot.n_cables, **options.encoder.as_kwargs()),
                       load_cell=LoadCell(robot.n_cables, **options.load_cell.as_kwargs()),
                       supervisor=supervisor, faults=faults,
                       progress=options.progress, meta=info,
                       record_to=None if record_to is None else record_to(label),
                       **({} if chunk_rows is None else {"chunk_rows": chunk_rows}))
        runs.append(ScenarioRun(label, res, sc.checks))
    return runs


def scenario_names() -> Sequence[str]:
    """The preset names, for ``--scenario`` choices."""
    return tuple(SCENARIOS)
