"""One job: load, merge the options, preflight, run, summarise, check and write.

:func:`run_job` is what ``mbcdr run`` does, without parsing arguments or printing;
the command line parses, calls it and prints. It is made of small public pieces, in
the order they run, that other jobs (the patient sweep, a fault sweep, a session with
a device) call in their own way::

    check_meshes      the URDF's meshes exist (the playback draws them)
    job_options       the options merged: call > cable file > preset > defaults
    check_request     the preflight: refused requests raise, before any file is written
    plan_job          every run built (controllers, plants, faults), still nothing written
    run_plan          the closed loops, streamed to their result files (or in memory)
    summarise_run     the summary of one run, with its failed checks
    write_run         one run's files (result file, summary, events, CSV)

A device session (``mbcdr control``) uses the same pieces: :func:`plan_device_run` (the
options, the preflight and the plan of the one run) and :func:`run_device_job` (the
session in place of ``run_plan``, then ``summarise_run`` and ``write_run``).

A refused request raises :class:`~mbcdr_pin.exceptions.RefusedError` or
:class:`~mbcdr_pin.exceptions.ConfigError` (exit status 2 on the command line) before
anything is written; a run that is done but fails a check returns ``exit_status`` 1.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

from .exceptions import ConfigError, RefusedError

if TYPE_CHECKING:
    from .model.robot import CableRobot
    from .plan.task import Task
    from .sim.options import RunOptions
    from .sim.preflight import Preflight
    from .sim.result import Result
    from .sim.scenarios import Checks, PlannedRun, ScenarioRun

__all__ = ["DEVICE_KEYS", "DeviceJob", "JobPlan", "JobResult", "JobRun", "Outputs",
           "check_meshes", "check_request", "plan_device_run", "run_device_job",
           "job_options", "plan_job", "run_job", "run_plan", "summarise_run", "write_run"]

#: A callback for what a job tells the person who started it: ``(kind, text)``, with
#: kind ``note`` (something was changed or assumed) or ``start`` (what runs now).
Notify = Callable[[str, str], None]


@dataclass(frozen=True)
class Outputs:
    """What a job writes besides its result files and summaries.

    Attributes:
        figures: the PNG figures (``figures/``), drawn by worker processes.
        playback: the static meshcat page (``playback.html``).
        csv_every: also export ``result.csv`` with every N-th tick (None: no CSV).
        argv: the command line recorded in the provenance (None: ``sys.argv[1:]``).
        progress: a progress bar on stderr.
    """

    figures: bool = True
    playback: bool = True
    csv_every: int | None = None
    argv: Sequence[str] | None = None
    progress: bool = False


class JobRun(NamedTuple):
    """One run of a job: ``label, result, checks = run``."""

    label: str
    result: Result
    checks: Checks


@dataclass
class JobResult:
    """What a job did.

    Attributes:
        runs: every run, the controller's then (with ``compare``) its baseline's, per
            plant.
        summaries: label -> the ``summary.json`` dict of that run.
        failures: one line per failed check, ``"<label>: <check>"`` (empty: all passed).
        out: the output folder, or None (in memory).
        files: the files written (the manifest's list).
        options: the options the job ran with (after the preflight).
        notes: what the job changed or assumed, one line each.
    """

    runs: list[JobRun]
    summaries: dict[str, dict[str, Any]]
    failures: list[str]
    out: Path | None
    files: list[Path]
    options: RunOptions
    notes: list[str] = field(default_factory=list)

    @property
    def exit_status(self) -> int:
        """0: every check passed; 1: done, but a check failed."""
        return 1 if self.failures else 0

    @property
    def result(self) -> Result:
        """The first run's Result."""
        return self.runs[0].result


@dataclass
class JobPlan:
    """The runs of a job, built and checked (:func:`plan_job`), not yet run.

    Attributes:
        options: the options (after the preflight).
        runs: the controller's planned runs (one per plant).
        baseline: the baseline controller of ``compare``, or None.
        baseline_runs: its planned runs (empty without ``compare``).
        forced: refusals that ``force`` overrode (each run then fails them).
    """

    options: RunOptions
    runs: list[PlannedRun]
    baseline: str | None = None
    baseline_runs: list[PlannedRun] = field(default_factory=list)
    forced: list[str] = field(default_factory=list)

    @property
    def single(self) -> bool:
        """One plant: its files go in the output folder itself (else one folder each)."""
        return len(self.runs) == 1


def check_meshes(robot: CableRobot) -> None:
    """Refuse a URDF whose mesh files are missing (the playback could not draw it)."""
    from .config.resources import package_dirs
    from .model.urdf_check import missing_meshes

    missing = missing_meshes(robot.urdf_path, package_dirs())
    if missing:
        more = f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""
        raise RefusedError(f"{robot.urdf_path}: mesh file {missing[0]} is missing{more}: "
                           "the playback cannot draw the robot; fix the path or add "
                           "--no-playback")


def job_options(robot: CableRobot, options: Mapping[str, Any] | RunOptions | None = None,
                *, progress: bool = False) -> RunOptions:
    """The run options: merged ``RunOptions`` as given, or a mapping of the command
    line's keys (``scenario``, ``controller``, ``duration``, ``compare``, ``gains``,
    ``safety``, ``fault``, ...) merged over the cable file and the preset
    (:func:`~mbcdr_pin.sim.options.merge_options`)."""
    from .sim.options import RunOptions, merge_options

    if isinstance(options, RunOptions):
        return options
    if options is not None and not isinstance(options, Mapping):
        raise ConfigError("expected a mapping of run options or RunOptions",
                          key="options", value=type(options).__name__)
    given = dict(options or {})
    scenario = given.pop("scenario", None) or "nominal"
    if progress and given.get("progress") is None:
        given["progress"] = True
    return merge_options(robot, scenario, given)


def check_request(robot: CableRobot, options: RunOptions, task: Task, *,
                  out: str | Path | None = None, tension: bool = True,
                  notify: Notify | None = None) -> Preflight:
    """The preflight (:func:`~mbcdr_pin.sim.preflight.preflight`, with its tensionability
    check unless ``tension`` is False; ``out``: the runs stream there): raise
    :class:`~mbcdr_pin.exceptions.RefusedError` if refused; hand its notes and the start
    line to ``notify``."""
    from .config.sections import BASELINE
    from .sim.preflight import preflight

    pre = preflight(robot, options, task, tension=tension, streamed=out is not None,
                    out_dir=out)
    if pre.refusals:
        raise RefusedError("; ".join(pre.refusals))
    if notify is not None:
        for note in pre.notes:
            notify("note", note)
        from .sim.scenarios import run_duration

        ran = pre.options or options
        loop = "under 1 s" if pre.seconds < 1.0 else f"about {pre.seconds:.0f} s"
        notify("start", f"run: {ran.scenario}, {ran.controller}"
               f"{f' and {BASELINE[ran.controller]}' if ran.compare else ''}: "
               f"{run_duration(ran, task):.2f} s simulated; its loop takes {loop} of "
               f"compute (an estimate, set-up not counted), {pre.memory_bytes / 2**20:.0f} "
               "MB")
    return pre


def plan_job(robot: CableRobot, options: RunOptions, task: Task,
             forced: Sequence[str] = ()) -> JobPlan:
    """Build every run of the job (the controller's and, with ``compare``, its
    baseline's): a bad request raises here, before anything is written."""
    from .config.sections import BASELINE
    from .sim.scenarios import plan_scenario

    runs = plan_scenario(robot, options, task=task)
    if not options.compare:
        return JobPlan(options, runs, forced=list(forced))
    other = BASELINE[options.controller]
    return JobPlan(options, runs, other, plan_scenario(robot, options, task=task,
                                                       controller=other), list(forced))


def run_folder(plan: JobPlan, out: Path, label: str, controller: str | None = None) -> Path:
    """The folder of a run: the output folder itself, or its plant's label's (one
    folder per plant), with the baseline's in a sub-folder named after it."""
    where = out if plan.single else out / label
    return where if controller is None or controller == plan.options.controller \
        else where / controller


def run_plan(plan: JobPlan, out: Path | None = None
             ) -> tuple[list[ScenarioRun], list[ScenarioRun]]:
    """Run the planned runs: the controller's, then the baseline's. With ``out``, every
    run streams its ticks to its ``result.h5`` there as it goes (constant memory)."""
    import numpy as np

    from .report.outputs import RESULT_FILE
    from .sim.scenarios import run_planned

    def to(p: PlannedRun, controller: str | None) -> Path | None:
        return None if out is None else run_folder(plan, out, p.label, controller) / RESULT_FILE

    with np.errstate(all="ignore"):  # divergence is detected and reported, not warned
        runs = [run_planned(p, to(p, None)) for p in plan.runs]
        baseline = [run_planned(p, to(p, plan.baseline)) for p in plan.baseline_runs]
    return runs, baseline


def summarise_run(run: ScenarioRun | JobRun, forced: Sequence[str] = ()) -> dict[str, Any]:
    """The summary of one run (:func:`~mbcdr_pin.report.metrics.summarize`), with
    ``checks_failed``: the ``forced`` refusals and the checks it fails."""
    from .report.metrics import failed_checks, summarize

    summary = summarize(run.result)
    summary["checks_failed"] = [*forced, *failed_checks(summary, run.checks)]
    return summary


def write_run(where: Path, run: ScenarioRun | JobRun, summary: Mapping[str, Any],
              outputs: Outputs) -> list[Path]:
    """One run's files in ``where``: the result file (already there when streamed), the
    summary with its provenance, the events and the CSV when asked."""
    from .report.outputs import write_outputs
    from .report.provenance import provenance

    if "provenance" not in summary:
        summary = {**summary, "provenance": provenance(run.result, _argv(outputs))}
    return list(write_outputs(where, run.result, summary,
                              csv_every=outputs.csv_every).values())


def _argv(outputs: Outputs) -> list[str]:
    """The command line of the provenance and the manifest."""
    return sys.argv[1:] if outputs.argv is None else list(outputs.argv)


def run_job(robot: CableRobot | None = None,
            options: Mapping[str, Any] | RunOptions | None = None, *,
            out: str | Path | None = "out", outputs: Outputs | None = None,
            task: Task | None = None, notify: Notify | None = None) -> JobResult:
    """Run a job as ``mbcdr run`` does: every run of the scenario (and, with
    ``compare``, of the controller's baseline), summarised, checked and written.

    Args:
        robot: the robot (None: the shipped URDF and cable file).
        options: a mapping of the command line's keys (``scenario``, ``controller``,
            ``duration``, ``compare``, ``gains``, ``safety``, ``fault``, ...) or merged
            :class:`~mbcdr_pin.sim.options.RunOptions`.
        out: the output folder (an earlier run's files there are replaced); None: in
            memory, nothing is written.
        outputs: figures, playback, CSV, provenance (:class:`Outputs`; None: defaults).
        task: the task (None: the cable file's, else the excursion).
        notify: told the preflight's notes and the start line (``(kind, text)``).

    Returns:
        A :class:`JobResult`; its ``exit_status`` is 1 when a run fails a check.

    Raises:
        RefusedError, ConfigError: a bad or refused request, before any file is written.
    """
    from .report.outputs import RESULT_FILE, OutputDir

    outputs = Outputs() if outputs is None else outputs
    if robot is None:
        from .config.resources import default_cables
        from .model.robot import CableRobot

        robot = CableRobot.from_files(None, default_cables())
    folder = None if out is None else Path(out)
    if folder is not None and outputs.playback:
        check_meshes(robot)
    if task is None:
        from .plan.task import task_trajectory

        task = task_trajectory(robot)
        for note in task.notes:
            if notify is not None:
                notify("note", note)
    merged = job_options(robot, options, progress=outputs.progress)
    pre = check_request(robot, merged, task, out=folder, notify=notify)
    plan = plan_job(robot, pre.options or merged, task, pre.forced)
    notes = [*task.notes, *pre.notes]
    if folder is None:
        runs, baseline = run_plan(plan)
        job = _collect(plan, runs, baseline, None, outputs)
        return JobResult(job.runs, job.summaries, job.failures, None, [], plan.options, notes)

    dest = OutputDir(folder).prepare()
    # the figures' workers are forked now: they import Matplotlib on the CPU that the
    # simulation leaves idle, and draw from the result files while the run writes its
    # other outputs (viz/figure_pool.py)
    figures = None
    if outputs.figures:
        from .viz.figure_pool import WarmWorkers

        figures = WarmWorkers("mbcdr_pin.viz.plots:warm_up", "mbcdr_pin.viz.plots:figure_jobs")
    submitted = False
    try:
        runs, baseline = run_plan(plan, dest.path)
        if figures is not None:
            figures.submit([(str(run_folder(plan, dest.path, r.label) / RESULT_FILE),
                             str(run_folder(plan, dest.path, r.label) / "figures"),
                             str(run_folder(plan, dest.path, r.label, plan.baseline)
                                 / RESULT_FILE) if baseline else None)
                            for r in runs])
            submitted = True
        job = _collect(plan, runs, baseline, dest, outputs, robot)
    finally:  # the workers always finish: no half-written figure is left behind
        if figures is not None:
            if submitted:
                from .viz.figure_pool import figures_written

                dest.add(figures_written(*figures.wait()))
            else:
                figures.close()
    if len(runs) > 1:
        from .files import atomic_write_text

        dest.add(atomic_write_text(dest.path / "summary_all.json",
                                   json.dumps(job.flat, indent=1) + "\n"))
    dest.finish({"command": _argv(outputs), "failures": job.failures})
    return JobResult(job.runs, job.summaries, job.failures, dest.path, list(dest.files),
                     plan.options, notes)


@dataclass
class _Collected:
    runs: list[JobRun] = field(default_factory=list)
    summaries: dict[str, dict[str, Any]] = field(default_factory=dict)
    failures: list[str] = field(default_factory=list)
    flat: dict[str, Any] = field(default_factory=dict)


def _collect(plan: JobPlan, runs: Sequence[ScenarioRun], baseline: Sequence[ScenarioRun],
             dest: Any, outputs: Outputs, robot: CableRobot | None = None) -> _Collected:
    """Summarise and check every run, and (with ``dest``, an OutputDir) write its files
    and its playback."""
    got = _Collected()
    name = plan.options.controller
    for i, r in enumerate(runs):
        pairs = [(name, r)] + ([(plan.baseline, baseline[i])] if baseline else [])
        for controller, run in pairs:
            assert controller is not None
            summary = summarise_run(run, plan.forced)
            label = f"{controller} {r.label}" if len(runs) > 1 else controller
            got.failures += [f"{label}: {f}" for f in summary["checks_failed"]]
            got.runs.append(JobRun(label, run.result, run.checks))
            from .report.provenance import provenance

            summary["provenance"] = provenance(run.result, _argv(outputs))
            if dest is not None:
                where = run_folder(plan, dest.path, r.label, controller)
                dest.add(write_run(where, run, summary, outputs))
            got.summaries[label] = summary
            if len(runs) > 1 or baseline:
                got.flat.update({f"{label}.{k}": v for k, v in summary.items()
                                 if k != "provenance"})
        if dest is not None and outputs.playback:
            from .viz.static_html import write_playback_html

            dest.add(write_playback_html(r.result, run_folder(plan, dest.path, r.label)
                                         / "playback.html", robot=robot))
    return got


# --------------------------------------------------------------------------------------
# A device: the plant served by `mbcdr emulator`, the controller run by `mbcdr control`
# --------------------------------------------------------------------------------------
#: The summary keys a device session adds (:func:`run_device_job`).
DEVICE_KEYS = ("ticks", "deadline_misses", "latency_us_p50", "latency_us_p99",
               "latency_us_p999", "packets_lost", "packets_rejected", "watchdog_trips")


def plan_device_run(robot: CableRobot, options: Mapping[str, Any] | RunOptions | None,
                    task: Task, notify: Notify | None = None) -> PlannedRun:
    """The one planned run of a device session or an emulator: the same controller,
    reference, supervisor, plant, sensors and faults as ``mbcdr run`` with these options
    (the preflight included; a scenario of several plants is refused)."""
    merged = job_options(robot, options)
    if merged.compare:
        raise RefusedError("a device session runs one controller: drop --compare")
    pre = check_request(robot, merged, task, notify=notify)
    plan = plan_job(robot, pre.options or merged, task, pre.forced)
    if len(plan.runs) != 1:
        raise RefusedError(f"the scenario {plan.options.scenario} has "
                           f"{len(plan.runs)} plants; a device is one")
    return plan.runs[0]


@dataclass
class DeviceJob:
    """What a device session did (:func:`run_device_job`).

    Attributes:
        summary: the ``summary.json`` dict (the simulation's keys, then
            :data:`DEVICE_KEYS` and the session's other figures under ``device``).
        failures: one line per failed check (the link lost, the scenario's checks).
        out: the output folder; files: the files written.
        interrupted: the session ended on Ctrl-C (exit status 130).
        histogram: ticks per latency microsecond (``device.session.HIST_US`` + 1 bins).
    """

    summary: dict[str, Any]
    failures: list[str]
    out: Path
    files: list[Path]
    interrupted: bool
    histogram: Any

    @property
    def exit_status(self) -> int:
        """130: interrupted; 1: a check failed; 0: every check passed."""
        return 130 if self.interrupted else (1 if self.failures else 0)


def run_device_job(run: PlannedRun, session: Any, out: str | Path = "out", *,
                   outputs: Outputs | None = None,
                   notify: Callable[[str], None] | None = None,
                   on_connect: Callable[[Any], None] | None = None) -> DeviceJob:
    """Run a session against a device (:func:`~mbcdr_pin.device.session.run_session`
    with ``session``, its :class:`~mbcdr_pin.device.session.SessionOptions`) and write
    the same output folder as :func:`run_job`: the result file, the summary, the events,
    the figures, the playback and the manifest (``on_connect``: given the controller's
    address once the device answered)."""
    from .device.session import run_session
    from .report.outputs import RESULT_FILE, OutputDir

    outputs = Outputs() if outputs is None else outputs
    if outputs.playback:
        check_meshes(run.robot)
    created = not Path(out).exists()
    dest = OutputDir(Path(out)).prepare()
    try:
        done = run_session(run, session, dest.path / RESULT_FILE, notify=notify,
                           on_connect=on_connect)
    except BaseException:
        dest.release()
        if created and dest.path.is_dir() and not any(dest.path.iterdir()):
            dest.path.rmdir()          # a refused session leaves no folder of its own
        raise
    jr = JobRun(run.label, done.result, run.checks)
    summary = summarise_run(jr)
    stats = done.stats
    summary.update({k: stats[k] for k in DEVICE_KEYS})
    summary["device"] = {k: v for k, v in stats.items() if k not in DEVICE_KEYS}
    failures = list(summary["checks_failed"])
    if done.link_lost:
        trip = stats.get("link_trip") or {}
        failures.append(f"link lost: no sensor datagram for {trip.get('silent_ms', 0):.1f} "
                        "ms, the device was told to stop")
    summary["checks_failed"] = failures
    from .report.provenance import provenance

    summary["provenance"] = provenance(done.result, _argv(outputs))
    dest.add(write_run(dest.path, jr, summary, outputs))
    figures = None
    if outputs.figures:
        from .viz.figure_pool import WarmWorkers, figures_written

        figures = WarmWorkers("mbcdr_pin.viz.plots:warm_up", "mbcdr_pin.viz.plots:figure_jobs")
        figures.submit([(str(dest.path / RESULT_FILE), str(dest.path / "figures"), None)])
        try:
            if outputs.playback:
                from .viz.static_html import write_playback_html

                dest.add(write_playback_html(done.result, dest.path / "playback.html",
                                             robot=run.robot))
        finally:
            dest.add(figures_written(*figures.wait()))
    elif outputs.playback:
        from .viz.static_html import write_playback_html

        dest.add(write_playback_html(done.result, dest.path / "playback.html",
                                     robot=run.robot))
    dest.finish({"command": _argv(outputs), "failures": [f"{run.label}: {f}"
                                                         for f in failures]})
    return DeviceJob(summary, failures, dest.path, list(dest.files), done.interrupted,
                     done.histogram)
