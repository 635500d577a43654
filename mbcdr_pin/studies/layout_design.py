"""One designed layout, written and checked: what ``mbcdr design`` and ``mbcdr sweep
--design`` run.

:func:`design_file` samples the task (:data:`DESIGN_SAMPLES` samples per span for the
search, every :data:`CHECK_DT` for the verification, as ``mbcdr check``), runs
:func:`~mbcdr_pin.analysis.design.design_layout` in the frame, writes the cable file
(:func:`~mbcdr_pin.config.layout_file.write_layout`, the base file's sections kept, a
header saying how the layout was found), and checks the written file independently:
:func:`~mbcdr_pin.analysis.tensionability.check_reference` on the robot read back from
it (coal's distances, the cable-cable clearance, the exact margin). The outcome is
feasible when the design meets every constraint of the frame on the verification samples
and the written file passes the check.

A **fault-tolerant** design (``fault_tolerant=``, :class:`FaultVerification`) adds the
single-fault margin to the search (:mod:`~mbcdr_pin.analysis.design`) and, when the
layout meets every constraint, verifies it by the single-fault table of ``mbcdr faults``
(:func:`~mbcdr_pin.studies.fault_table.fault_table`) on the written file: the outcome is
then feasible only when every fault of the table is safe.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import numpy as np

from .. import __version__
from ..analysis.design import DesignResult, SearchSettings, default_frame, design_layout
from ..analysis.tensionability import CheckReport, check_reference
from ..config.frame import DesignFrame
from ..config.layout_file import layout_text, write_layout
from ..config.schema import parse_config
from ..config.yamlio import load_yaml, loads_yaml
from ..model.robot import CableRobot
from ..plan.reference import build_reference
from ..plan.task import Task
from ..tension.margins import HOLD_MARGIN
from .fault_table import DEFAULT_MOMENTS, FaultTable

__all__ = ["CHECK_DT", "DESIGN_SAMPLES", "NO_FEASIBLE", "NOT_FAULT_TOLERANT", "DesignOutcome",
           "FaultVerification", "design_file", "refuse_fault_tolerant", "summary_lines"]

#: Samples of the task's span the search evaluates.
DESIGN_SAMPLES: Final = 50
#: The verification's sample step [s] (``mbcdr check``'s default).
CHECK_DT: Final = 0.01
#: At most this many verification samples.
MAX_CHECK_SAMPLES: Final = 5000

NO_FEASIBLE: Final = "no feasible layout in this frame"
NOT_FAULT_TOLERANT: Final = "the layout is not safe under every single fault"


@dataclass(frozen=True)
class FaultVerification:
    """How a fault-tolerant design is verified: the single-fault table of ``mbcdr
    faults`` (every cable's break and every winch's motor loss at ``moments`` moments of
    the task), run on ``jobs`` worker processes."""

    moments: int = DEFAULT_MOMENTS
    jobs: int = 1


def refuse_fault_tolerant(robot: CableRobot) -> str | None:
    """Why ``robot`` cannot have a fault-tolerant design (one line), or ``None``."""
    m, n = robot.n_cables, robot.n_dof
    if m - n < 2:
        return (f"--fault-tolerant needs at least n + 2 cables: {m} cables for {n} joints "
                f"leave {m - 1} = n + {m - 1 - n} after a break, and force closure needs "
                "n + 1")
    if not robot.config.safety.enabled:
        return ("--fault-tolerant verifies the layout with the supervisor on, but the "
                "cable file's safety.enabled is false")
    return None


@dataclass(frozen=True)
class DesignOutcome:
    """A designed layout, where it was written, and its check."""

    result: DesignResult
    path: Path
    report: CheckReport
    feasible: bool
    message: str  # "" when feasible, else "no feasible layout in this frame: ..."
    header: tuple[str, ...]
    faults: FaultTable | None = None  # the verification of a fault-tolerant design

    @property
    def margin(self) -> float:
        """The written layout's worst-case tension margin over the check's samples [N]."""
        return float(np.min(self.report.margin))


def design_file(robot: CableRobot, task: Task, out: str | Path, *,
                frame: DesignFrame | None = None, template: str | Path | None = None,
                trajectory: Path | None = None, samples: int = DESIGN_SAMPLES,
                search: SearchSettings | None = None,
                fault_tolerant: FaultVerification | None = None) -> DesignOutcome:
    """Design a layout for ``robot`` and ``task`` in ``frame``, write it to ``out``.

    Args:
        robot: the patient or model with its base layout (its cable file is the
            template unless ``template`` is given).
        task: the motion.
        out: the cable file to write.
        frame: what may move (default :func:`~mbcdr_pin.analysis.design.default_frame`).
        template: the base cable file whose sections are kept (default the robot's).
        trajectory: the motion file, written into the new file's ``task:``.
        samples: samples of the task's span for the search.
        search: how the search runs (:class:`~mbcdr_pin.analysis.design.
            SearchSettings`).
        fault_tolerant: design for every single fault and verify by the fault table
            (module docs); ``None``: the plain design.

    Raises:
        RefusedError: a fault-tolerant design of a robot with m − n < 2, or without the
            supervisor (:func:`refuse_fault_tolerant`).
    """
    if fault_tolerant is not None:
        why = refuse_fault_tolerant(robot)
        if why is not None:
            from ..exceptions import RefusedError

            raise RefusedError(why)
    span = task.span
    t_design = np.linspace(0.0, span, samples, endpoint=False) if span > 0 else np.zeros(1)
    n_check = min(MAX_CHECK_SAMPLES, int(math.ceil(span / CHECK_DT))) if span > 0 else 1
    t_check = np.arange(n_check) * (span / n_check if span > 0 else 0.0)
    ref = build_reference(robot, task.trajectory, t_design)
    fine = build_reference(robot, task.trajectory, t_check)
    if frame is None:
        frame = default_frame(robot, ref)
    res = design_layout(robot, ref, frame, verify=fine, search=search,
                        fault_tolerant=fault_tolerant is not None)
    template_path = Path(template) if template is not None else robot.config.file
    if template_path is None:
        raise ValueError("a design needs the base cable file (template)")
    raw = load_yaml(template_path)
    if trajectory is None and robot.config.task.type == "trajectory":
        trajectory = robot.config.task.file
    entries = [{"anchor": res.anchor_entry(j), "attachment": res.attachments[j],
                **({"route": res.routes[j]} if res.routes and res.routes[j] else {})}
               for j in range(len(res.names))]
    out = Path(out).resolve()
    text = layout_text(raw, entries, (), folder=out.parent, robot=robot.urdf_path,
                       trajectory=trajectory)
    # the layout as the file will give it, read back through the cable file's parser
    written = CableRobot.from_config(parse_config(loads_yaml(text, out), out,
                                                  base=out.parent))
    report = check_reference(written, build_reference(written, task.trajectory, t_check))
    feasible = res.feasible and report.ok
    message = ""
    if not feasible:
        binding = res.binding or _check_binding(report)
        message = (f"{NO_FEASIBLE}: best worst-case margin {res.margin:.2f} N; binding "
                   f"constraint: {binding}")
    header = _header(robot, task, frame, res, report)
    write_layout(out, raw, entries, header, robot=robot.urdf_path, trajectory=trajectory)
    table = None
    if fault_tolerant is not None:
        if feasible:
            from .fault_table import fault_table

            table = fault_table(CableRobot.from_files(robot.urdf_path, out),
                                moments=fault_tolerant.moments, jobs=fault_tolerant.jobs)
            line = (f"single faults: {table.n_safe} of {len(table.rows)} safe (mbcdr "
                    f"faults, {table.moments} moment{'' if table.moments == 1 else 's'} of "
                    f"the task); {table.verdict()}")
        else:
            line = ("single faults: not simulated (the layout fails its constraints; "
                    f"mbcdr faults --cables {out.name} simulates them)")
        header.append(line)
        write_layout(out, raw, entries, header, robot=robot.urdf_path,
                     trajectory=trajectory)
        if table is not None and not table.all_safe:
            feasible = False
            message = f"{NOT_FAULT_TOLERANT}: {table.verdict()}"
    return DesignOutcome(result=res, path=out, report=report, feasible=feasible,
                         message=message, header=tuple(header), faults=table)


def _check_binding(report: CheckReport) -> str:
    s = report.summary()
    causes = report.causes()
    if causes:
        return "; ".join(causes) + " (mbcdr check)"
    return f"tension margin ({s['worst_margin_n']:.2f} N at t = {s['worst_t_s']:.3f} s)"


def _header(robot: CableRobot, task: Task, frame: DesignFrame, res: DesignResult,
            report: CheckReport) -> list[str]:
    objective = "the worst-case tension margin" if res.fault_margin is None else (
        "the smaller of the worst-case tension margin and the single-fault margin (every "
        "cable removed in turn, the tension margin of the others holding the task's joint "
        "torques and the limb's weight at rest)")
    lines = [f"Cable layout designed by mbcdr design (mbcdr-pin {__version__}).",
             f"robot: {robot.urdf_path.name}; task: {task.kind} ({task.source})",
             f"frame: {frame.source}",
             f"search: SciPy differential evolution, seed {res.seed}, {res.evaluations} "
             f"evaluations, {res.generations} generations, {res.seconds:.1f} s, "
             f"{res.parameters} parameters; stopped: {res.stopped}",
             f"objective: {objective}; constraints: no cable-limb "
             f"interference, cables {1e3 * frame.cable_clearance:.0f} mm apart (surface to "
             "surface), anchors on "
             f"their rails, {1e3 * frame.anchor_clearance:.0f} mm from the limbs, "
             f"{1e3 * frame.floor_clearance:.0f} mm above the floor (where set), out of "
             f"{len(frame.keep_out)} keep-out boxes, cond(W) <= {frame.cond_max:g}"
             + ("" if res.fault_margin is None else
                f", single-fault margin >= {HOLD_MARGIN:g} N")]
    if res.fault_margin is not None:
        lines.append(f"single-fault margin {res.fault_margin:.2f} N (the worst: without "
                     f"{res.details.get('fault_cable')}, {res.details.get('fault_wrench')} "
                     f"at t = {res.details.get('fault_t_s', 0.0):.3f} s)")
    s = report.summary()
    figures = (f"worst-case tension margin {s['worst_margin_n']:.2f} N over "
               f"{s['samples']} samples of the task (every {CHECK_DT:g} s), max cond(W) "
               f"{s['max_condition']:.1f}, interference in {s['interference_samples']} "
               "samples" + ("" if s["min_clearance_m"] is None else
                            f", cable-cable clearance at least "
                            f"{1e3 * s['min_clearance_m']:.1f} mm"))
    if res.feasible and report.ok:
        lines.append(f"result: FEASIBLE; {figures}")
    else:
        lines.append(f"result: NO FEASIBLE LAYOUT IN THIS FRAME (the best found is written); "
                     f"{figures}; binding constraint: {res.binding or _check_binding(report)}")
    return lines


def summary_lines(outcome: DesignOutcome) -> list[str]:
    """What ``mbcdr design`` prints about a layout: one line per cable."""
    res = outcome.result
    lines = []
    for j, name in enumerate(res.names):
        a = res.anchor_entry(j)
        where = (f"{a['point']} from {a['relative_to']}" if isinstance(a, dict)
                 else f"{a} (world)")
        route = res.routes[j] if res.routes else None
        via = "" if not route else "; route " + ", ".join(
            "fixed" if g is None else str(g) for g in route)
        lines.append(f"  {name:<14s} anchor {where}{via}; attachment {res.attachments[j]}")
    per = res.details.get("fault_per_cable")
    if per:
        lines.append("single-fault margins [N], the worst over the check's samples (the "
                     "others holding the task's torques / the weight at rest):")
        lines += [f"  without {name:<14s} {v['task_n']:8.2f} / {v['rest_n']:8.2f}"
                  for name, v in per.items()]
    return lines

