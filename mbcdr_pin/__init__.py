"""mbcdr-pin: multi-body cable-driven robots from URDF, with Pinocchio and ProxSuite.

The public names below are imported on first use (PEP 562), so that ``import mbcdr_pin``
and ``mbcdr --help`` stay light: Pinocchio, SciPy, ProxSuite, Matplotlib and meshcat load
only when a name that needs them is used. The viewer (:mod:`mbcdr_pin.viz`) is not
exported here.

The package, one way from bottom to top::

    config/      the cable file and its sections, validated (no physics)
    model/       CableRobot (rho, J_c, M, N), winch, URDF checks, patients
    tension/     closed forms, the ProxSuite workspace, margins
    plan/        joint trajectories, tasks (excursion, gait, files), the reference
    analysis/    tensionability, geometry, stability, layout design, workspace
    estimation/  the posture from the sensors, the rate filter
    control/     one base class, SMC, PD, CTC, default gains
    safety/      the supervisor, its settings and reactions
    sim/         plant (its own model data), sensors, loop, scenarios, Result, RunMeta
    report/      metrics, output files
    viz/         plots, meshcat scene, static HTML, live viewer
    job          run_job: one job (mbcdr run) from the pieces above
    studies/     sweeps
    cli/         the command line

The direction is checked by import-linter (``make lint``; ``pyproject.toml``).
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

__version__ = "0.2.0"

#: public name -> module that defines it
_EXPORTS: dict[str, str] = {
    "CableRobot": "model.robot",
    "CableState": "model.robot",
    "CheckReport": "analysis.tensionability",
    "ConfigError": "exceptions",
    "Controller": "control.base",
    "Encoder": "sim.sensors",
    "GaitSpec": "plan.gait",
    "InfeasibleError": "exceptions",
    "JobResult": "job",
    "JointTrajectory": "plan.joint_trajectory",
    "MbcdrError": "exceptions",
    "ModelError": "exceptions",
    "Outputs": "job",
    "PDController": "control.pd",
    "PDGains": "control.gains",
    "Plant": "sim.plant",
    "Reference": "plan.reference",
    "RefusedError": "exceptions",
    "Result": "sim.result",
    "ResultError": "exceptions",
    "RobotConfig": "config.schema",
    "RunOptions": "sim.options",
    "SCENARIOS": "sim.scenarios",
    "SMCGains": "control.gains",
    "SlidingModeController": "control.smc",
    "TensionResult": "tension.solver",
    "TensionSolver": "tension.solver",
    "TrajectoryError": "exceptions",
    "WinchModel": "model.winch",
    "build_reference": "plan.reference",
    "check_reference": "analysis.tensionability",
    "design_layout": "analysis.design",
    "excursion_trajectory": "plan.excursion",
    "gait_trajectory": "plan.gait",
    "load_config": "config.schema",
    "load_trajectory": "plan.trajectory_io",
    "make_patient_urdf": "model.patient",
    "model_gains": "control.gains",
    "patient_grid": "studies.patient_sweep",
    "run_job": "job",
    "run_scenario": "sim.scenarios",
    "simulate": "sim.loop",
    "summarize": "report.metrics",
    "sweep": "studies.patient_sweep",
    "task_trajectory": "plan.task",
    "write_outputs": "report.outputs",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
