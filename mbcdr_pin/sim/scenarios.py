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

from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final, NamedTuple

import numpy as np

from ..config.sections import FaultConfig
from ..control.base import Controller
from ..control.gains import model_gains
from ..estimation.noise import SensorNoise
from ..exceptions import ConfigError
from ..model.robot import CableRobot
from ..plan.motion_prep import time_scaled
from ..plan.reference import Reference, sampled_reference
from ..plan.task import Task, task_trajectory
from ..safety.settings import resolve_settings
from ..safety.supervisor import Supervisor
from ..tension import TensionSolver
from ..variants import CONTROLLERS as CONTROLLER_REGISTRY
from ..variants import FAULTS as FAULT_REGISTRY
from ..variants import ControllerContext
from .checks import Checks
from .fault_presets import default_fault
from .faults import Fault
from .leg_presets import leg_convergence_offset, leg_disturbance
from .loop import LoopParts, simulate
from .options import RunOptions, merge_options
from .plant import Plant, static_pretension
from .result import Result
from .scenario_presets import SCENARIOS, Scenario, resolve_scenario, scenario_names
from .sensors import Encoder, LoadCell

if TYPE_CHECKING:
    from ..config.sections import DisturbanceConfig

__all__ = ["SCENARIOS", "Checks", "PlannedRun", "Scenario", "ScenarioRun",
           "convergence_offset", "disturbance_pulse", "make_controller", "plan_scenario",
           "resolve_scenario", "run_planned", "run_scenario", "scenario_names"]

#: Default convergence offset of a revolute joint [rad] (the paper's 0.05 rad).
DEFAULT_OFFSET_REVOLUTE: Final = 0.05
#: Default convergence offset of a prismatic joint [m].
DEFAULT_OFFSET_PRISMATIC: Final = 0.01
#: The default offset is at most this fraction of the joint's range [-].
OFFSET_RANGE_FRACTION: Final = 0.1


#: A fault scenario runs this long after its fault [s].
FAULT_TAIL: Final = 1.5
#: A re-entry keeps its joint speeds under this share of the supervisor's limits [-].
REENTRY_SPEED_SHARE: Final = 0.9


class ScenarioRun(NamedTuple):
    """One run of a scenario: ``label, result, checks = run``."""

    label: str
    result: Result
    checks: Checks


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
    spec = CONTROLLER_REGISTRY.get(kind)     # an unknown name: ConfigError with the names
    smc_gains, pd_gains = model_gains(robot, options.dt_control)
    solver = TensionSolver(robot.n_dof, robot.n_cables, robot.t_min, robot.t_max,
                           objective=options.objective, method="auto")
    assert spec.build is not None
    return spec.build(ControllerContext(robot, reference, options, solver, smc_gains,
                                        pd_gains, options.gains_for(kind)))


def run_duration(options: RunOptions, task: Task) -> float:
    """The simulated time [s]: the options', else the preset's duration or cycles (the
    task's ``repeat`` replaces the preset's cycles)."""
    if options.duration is not None:
        return float(options.duration)
    sc = resolve_scenario(options.scenario)
    cycles = sc.cycles if task.repeat is None else task.repeat
    return float(sc.duration) if sc.duration is not None else cycles * task.span


@dataclass
class PlannedRun:
    """One run of a scenario, built and checked, not yet run (:func:`plan_scenario`).

    Attributes:
        label: the run's label (the scenario's name, or ``mass+20%``).
        checks: what the run must satisfy.
        robot: the controller's robot.
        reference: the reference sampled at the ticks.
        controller: the controller (shared by the runs of one plan; reset at each start).
        plant: the plant (its own model data, scaled masses for ``mass-mismatch``).
        duration: simulated time [s].
        x0: the initial state, or None (on the reference).
        encoder, load_cell: the sensors.
        supervisor: the safety supervisor, or None.
        faults: the faults injected during the run.
        info: the run's metadata (scenario, label, task, options, pulse, offset, ...).
    """

    label: str
    checks: Checks
    robot: CableRobot
    reference: Reference
    controller: Controller
    plant: Plant
    duration: float
    x0: np.ndarray | None
    encoder: Encoder
    load_cell: LoadCell
    supervisor: Supervisor | None
    faults: list[Fault]
    info: dict[str, Any]
    dt_control: float
    progress: bool = False
    probe: Any = None


#: The default overspeed takes the joint nearest its speed limit this far past it [-].
OVERSPEED_MARGIN = 1.05


def overspeed_factor(default: float, peak: np.ndarray | None,
                     limit: np.ndarray | None) -> float:
    """The overspeed scenario's default speed factor: ``default``, or more where the
    supervisor's speed limits leave a slow task room above it, so that the task played
    faster does pass a limit (by :data:`OVERSPEED_MARGIN` on the joint nearest its
    own); without the supervisor, ``default``."""
    if peak is None or limit is None:
        return default
    moving = np.asarray(peak, float) > 1e-9
    if not moving.any():
        return default
    room = float(np.min(np.asarray(limit, float)[moving] / np.asarray(peak, float)[moving]))
    return max(default, OVERSPEED_MARGIN * room) if np.isfinite(room) else default


def plan_scenario(robot: CableRobot, options: RunOptions | str | None = None, *,
                  task: Task | None = None, controller: str | None = None,
                  meta: Mapping[str, Any] | None = None) -> list[PlannedRun]:
    """Build the runs of a scenario preset (:func:`run_scenario`'s arguments), without
    running them: every bad request (an unknown controller, a fault after the run's end)
    raises here, before anything is written."""
    if options is None or isinstance(options, str):
        options = merge_options(robot, options or "nominal")
    sc = resolve_scenario(options.scenario)
    if not sc.passive_known:
        robot = robot.with_passive_known(False)
    task = task_trajectory(robot) if task is None else task
    dtc = options.dt_control
    prescribed = task
    fault = None
    settings = None
    peak = None
    if options.safety and robot.config.safety.enabled and sc.cables:
        nominal = sampled_reference(robot, prescribed.trajectory,
                                    int(round(prescribed.span / dtc)) + 1, dtc)
        ref_speed = np.abs(nominal.dtheta)  # the nominal task: the limits' floors
        peak = ref_speed.max(axis=0)
        encoder = Encoder(robot.n_cables, **options.encoder.as_kwargs())
        load_cell = LoadCell(robot.n_cables, **options.load_cell.as_kwargs())
        noise = SensorNoise(encoder.step, encoder.noise_std, load_cell.noise_std,
                            load_cell.resolution)
        length_std = float(np.max(noise.length_std(robot.winch.r, robot.stiffness,
                                                   robot.damping, dtc)))
        settings = resolve_settings(robot, reference=nominal, dt=dtc, task_speed=peak,
                                    encoder_step=encoder.step, length_std=length_std)
    if sc.fault == "overspeed":
        size = FAULT_REGISTRY.get("overspeed").size
        assert size is not None
        factor = options.fault.size or robot.config.scenarios.faults.get(
            "overspeed", FaultConfig()).size or \
            overspeed_factor(float(size.default), peak,
                             None if settings is None else settings.joint_speed)
        task = replace(task, trajectory=time_scaled(task.trajectory, factor),
                       speed=task.speed * factor)
        fault = Fault("overspeed", 0.0, size=factor)
    duration = run_duration(options, task)
    K0 = int(round(duration / dtc)) + 1
    reference = sampled_reference(robot, task.trajectory, K0, dtc)
    # the limb alone: the robot is removed, its controller (the PD, which needs no
    # estimate of a limb it no longer holds) drives winches whose motors are off
    controller = controller if sc.cables else "pd"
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
    runs: list[PlannedRun] = []
    for factor in sc.mass_factors:
        plant_robot = robot if factor == 1.0 else robot.scaled(factor)
        patient = None
        if sc.patient:
            from .active_patient import ActivePatient, intent_trajectory

            patient = ActivePatient(plant_robot, intent_trajectory(robot, task,
                                                                   robot.config.patient),
                                    robot.config.patient, options.dt_plant, duration)
        plant = Plant(plant_robot, dt=options.dt_plant, integrator=options.integrator,
                      tau_ext=patient if patient is not None else
                      None if pulse is None else pulse.function(robot))
        if not sc.cables:
            for j in range(plant.m):
                plant.set_cable_broken(j)
                plant.set_motor_enabled(j, False)
        probe = None
        if patient is not None or hasattr(ctrl, "tau_obs"):
            from .active_patient import InteractionProbe

            probe = InteractionProbe(plant_robot, patient, ctrl)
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
        if patient is not None:
            info["patient"] = {**patient.describe(), "robot_attached": sc.cables}
        if fault is not None and fault.kind == "overspeed":
            info["faults"] = [{**fault.describe(), "injected_s": 0.0}]
        if meta:
            info.update(meta)
        supervisor = None
        if settings is not None:
            smc_gains, pd_gains = model_gains(robot, dtc)
            supervisor = Supervisor(robot, settings, ctrl, dtc, pd_gains,
                                    float(np.min(smc_gains.lam)))
            if hasattr(ctrl, "speed_limit"):       # a re-entry keeps under the limits
                ctrl.speed_limit = REENTRY_SPEED_SHARE * settings.joint_speed
        faults = [fault] if fault is not None and fault.kind != "overspeed" else []
        runs.append(PlannedRun(
            label, sc.checks, robot, reference, ctrl, plant, duration, x0,
            Encoder(robot.n_cables, **options.encoder.as_kwargs()),
            LoadCell(robot.n_cables, **options.load_cell.as_kwargs()), supervisor, faults,
            info, dtc, options.progress, probe))
    return runs


def run_planned(run: PlannedRun, record_to: str | Path | None = None,
                chunk_rows: int | None = None) -> ScenarioRun:
    """Run one planned run (:func:`plan_scenario`): its ticks stream to ``record_to``
    (None: held in memory)."""
    parts = LoopParts(encoder=run.encoder, load_cell=run.load_cell,
                      supervisor=run.supervisor, faults=run.faults, progress=run.progress,
                      meta=run.info, record_to=record_to, probe=run.probe,
                      **({} if chunk_rows is None else {"chunk_rows": chunk_rows}))
    res = simulate(run.robot, run.reference, run.controller, run.plant,
                   duration=run.duration, dt_control=run.dt_control, x0=run.x0, parts=parts)
    return ScenarioRun(run.label, res, run.checks)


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
    return [run_planned(p, None if record_to is None else record_to(p.label), chunk_rows)
            for p in plan_scenario(robot, options, task=task, controller=controller,
                                   meta=meta)]
