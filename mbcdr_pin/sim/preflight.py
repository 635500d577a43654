"""Checks before a run: is the request sound, and will it fit? Decided before any work.

1. **Tensionability** of the task's reference (:func:`~mbcdr_pin.analysis.
   tensionability.check_reference`, the same check as ``mbcdr check``: the tension
   margin, cable-limb interference, cables that touch). A reference that fails it is
   refused (exit status 2) unless ``--force``; a forced run exits 1.
2. **The plant step** against the stiffest cable-winch and cable-link modes
   (:func:`~mbcdr_pin.analysis.stability.plant_stability`) along the reference. A step
   set in the cable file or on the command line that is not stable is refused, naming
   the largest stable ``dt_plant``; the default step (0.5 ms) is replaced, with a note,
   by the largest stable step that divides ``dt_control``.
3. **Memory and time**: the arrays the run will hold, estimated before allocating (a run
   streamed to its result file holds one buffer of recorded rows; the sampled reference
   and the controller's plan hold one period of a periodic task and a window, else
   every tick). A run that would need more than :data:`MEMORY_FRACTION` of the available
   memory is refused, with the estimate; so is a streamed run whose result file would
   take more than :data:`DISK_FRACTION` of the free space where it goes (a periodic
   task's plan no longer grows with the run, its file does).
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final

import numpy as np

from ..analysis.stability import PlantStability, plant_stability
from ..analysis.tensionability import CheckReport, check_reference
from ..config.sections import DT_PLANT_RANGE
from ..model.robot import CableRobot
from ..plan.reentry import D_MAX
from ..plan.reference import build_reference, cyclic_rows
from ..plan.task import Task
from .options import RunOptions, with_options
from .scenario_presets import resolve_scenario
from .scenarios import run_duration

__all__ = ["CHECK_STEP", "DISK_FRACTION", "MEMORY_FRACTION", "Preflight", "available_memory",
           "file_bytes", "preflight"]

#: Sample step of the tensionability check [s] (``mbcdr check``'s default).
CHECK_STEP: Final = 0.01
#: A run may use at most this fraction of the available memory [-].
MEMORY_FRACTION: Final = 0.5
#: A streamed run's result file may take at most this fraction of the free disk [-].
DISK_FRACTION: Final = 0.9
#: Rough cost of one plant step and of one controller tick on this machine class [s],
#: for the printed time estimate only (``bench_loop`` measures them).
STEP_COST_S: Final = 25e-6
TICK_COST_S: Final = 20e-6


@dataclass
class Preflight:
    """What the checks found.

    Attributes:
        report: the tensionability report of the reference (None when skipped).
        stability: the plant-step verdict.
        memory_bytes: the estimated memory of the run [B].
        seconds: the estimated wall time of the loop [s].
        refusals: why the run is refused, one line each (empty: it may run).
        forced: refusals that ``force`` overrides (the run then fails its checks).
        options: the options to run with (the default plant step may be replaced).
        notes: what was changed, one line each.
    """

    report: CheckReport | None
    stability: PlantStability
    memory_bytes: int
    seconds: float
    refusals: list[str] = field(default_factory=list)
    forced: list[str] = field(default_factory=list)
    options: RunOptions | None = None
    notes: list[str] = field(default_factory=list)


def available_memory() -> int:
    """Bytes of memory available to a new allocation (Linux MemAvailable, else total)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 8 << 30


def run_memory(robot: CableRobot, ticks: int, *, streamed: bool = False,
               plan_rows: int | None = None) -> int:
    """Bytes the run holds: recorder rows, the sampled reference, the controller's plan
    and the Result's copies (8-byte floats, with a margin for numpy's temporaries). A
    ``streamed`` run (``record_to``) holds one buffer of rows and no copies; ``plan_rows``:
    the rows of the reference and the plan (default: one per tick)."""
    from .result_file import CHUNK_ROWS

    n, m = robot.n_dof, robot.n_cables
    recorder = 2 * (n + m) + 11 * m + 3
    reference = 4 * n + 9 * m + n * m + 4
    controller = n * m + n + 8 * m
    result = recorder + 2 * n
    rows = 2 * min(ticks, CHUNK_ROWS) * (recorder + result) if streamed \
        else ticks * (recorder + result)
    plan = ticks if plan_rows is None else min(ticks, plan_rows)
    return int(1.5 * 8 * (plan * (reference + controller) + rows))


def file_bytes(robot: CableRobot, ticks: int) -> int:
    """Bytes of a run's ``result.h5`` (its recorded fields, 8-byte floats; the file's
    deflate gains little on them: 605 MiB for the leg's 900 001 ticks, 705 B a tick,
    against 704 B estimated here)."""
    n, m = robot.n_dof, robot.n_cables
    return int(8 * ticks * (2 * (n + m) + 14 * m + 4 * n + 6))


def _free_disk(path: Path) -> int | None:
    """Free bytes on the file system that ``path`` is or would be created on."""
    p = path.resolve()
    while not p.exists() and p != p.parent:
        p = p.parent
    try:
        return int(shutil.disk_usage(p).free)
    except OSError:
        return None


def preflight(robot: CableRobot, options: RunOptions, task: Task, *,
              tension: bool = True, streamed: bool = False,
              out_dir: str | Path | None = None) -> Preflight:
    """Run the checks of the module docs for a run of ``task`` with ``options``
    (``streamed``: its ticks go to a result file in ``out_dir``, :func:`run_memory`,
    :func:`file_bytes`)."""
    duration = run_duration(options, task)
    ticks = int(round(duration / options.dt_control)) + 1
    nsub = max(1, int(round(options.dt_control / options.dt_plant)))
    period = cyclic_rows(task.trajectory, ticks, options.dt_control)
    # a cyclic plan: one period, and the window of a re-plan (the longest the planner
    # tries, and the filters' settling after it)
    memory = run_memory(robot, ticks, streamed=streamed, plan_rows=None if period is None
                        else period + int(np.ceil(D_MAX / options.dt_control)) + 400)
    seconds = ticks * (TICK_COST_S + nsub * STEP_COST_S)
    refusals: list[str] = []
    budget = MEMORY_FRACTION * available_memory()
    if memory > budget:
        refusals.append(f"a {duration:g} s run needs about {memory / 2**20:.0f} MB "
                        f"({ticks} ticks), more than {MEMORY_FRACTION:.0%} of the "
                        f"{available_memory() / 2**20:.0f} MB available; shorten --duration")
        return Preflight(None, plant_stability(robot, robot.home[None, :], options.dt_plant,
                                               options.integrator), memory, seconds, refusals,
                         options=options)
    free = _free_disk(Path(out_dir)) if streamed and out_dir is not None else None
    if free is not None and file_bytes(robot, ticks) > DISK_FRACTION * free:
        refusals.append(f"a {duration:g} s run writes about "
                        f"{file_bytes(robot, ticks) / 2**20:.0f} MB to {out_dir} ({ticks} "
                        f"ticks), more than {DISK_FRACTION:.0%} of the {free / 2**20:.0f} MB "
                        "free there; shorten --duration")
        return Preflight(None, plant_stability(robot, robot.home[None, :], options.dt_plant,
                                               options.integrator), memory, seconds, refusals,
                         options=options)
    span = task.span
    t = np.arange(0.0, span, CHECK_STEP) if span > 0 else np.zeros(1)
    ref = build_reference(robot, task.trajectory, t)
    postures = ref.theta[np.linspace(0, len(t) - 1, min(len(t), 12)).astype(int)]
    stab = plant_stability(robot, np.vstack([robot.home, postures]), options.dt_plant,
                           options.integrator)
    notes: list[str] = []
    if not resolve_scenario(options.scenario).cables and options.controller != "pd":
        # the limb alone (sim.scenarios.plan_scenario): nothing for a controller to drive
        notes.append(f"scenario {options.scenario}: the robot is removed, so the PD stands "
                     f"in for {options.controller} (it drives idle winches; its gains and "
                     "settings are not used)")
    if not stab.ok:
        step = stab.divisor_step(options.dt_control)
        if step is not None and step < DT_PLANT_RANGE[0]:
            refusals.append(f"{stab.message(options.dt_control)}; that is below the smallest "
                            f"plant step supported, {DT_PLANT_RANGE[0]:g} s: check the cable "
                            "stiffness and damping and the link masses")
        elif "dt_plant" not in options.sources and step is not None:
            notes.append(f"the default plant step {options.dt_plant:g} s is not stable on this "
                         f"model (largest stable step {stab.h_stable:.3g} s): using "
                         f"dt_plant = {step:.3g} s")
            options = with_options(options, dt_plant=step)
            stab = plant_stability(robot, np.vstack([robot.home, postures]), step,
                                   options.integrator)
            seconds *= round(options.dt_control / step) / nsub
        else:
            refusals.append(stab.message(options.dt_control))
    forced: list[str] = []
    report = None
    if tension:
        report = check_reference(robot, ref)
        if not report.ok:
            # the check's own causes: tensions, cables that touch, interference, floor
            why = "the reference fails the check: " + "; ".join(report.causes())
            if options.force:
                forced.append(why + " (run all the same, as --force asks)")
            else:
                refusals.append(why + "; see mbcdr check, or add --force")
    return Preflight(report, stab, memory, seconds, refusals, forced, options, notes)
