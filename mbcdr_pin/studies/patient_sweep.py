"""Patient sweep: the closed loop over a grid of patients, one CSV row each.

Every patient gets a URDF from :func:`~mbcdr_pin.model.patient.make_patient_urdf`, the
same cable layout (anchors relative to the hip, attachments along the segments), the
tensionability check along its task (the cable file's; the shipped one is the gait), and
one closed-loop run of the ``convergence`` scenario for one task period. A patient for
whom something fails is a row that says what, not a crash.

Rows are appended to ``sweep.csv`` (and flushed to disk) as each patient finishes, so
an interrupted sweep keeps its rows; ``resume=True`` skips the patients already in the
file. When the sweep ends, the file is rewritten in grid order, atomically.

Jobs run through an executor: anything with the :class:`concurrent.futures.Executor`
interface (``submit`` returning futures). The default is a process pool over the local
cores; a distributed backend plugs in the same way (for example Dask's
``Client.get_executor()``, or ``concurrent.futures`` over MPI with ``mpi4py.futures``).
"""

from __future__ import annotations

import csv
import functools
import io
import math
import os
import tempfile
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

from ..exceptions import ConfigError, MbcdrError
from ..files import atomic_write_text
from .patients import Patient, csv_number

__all__ = ["COLUMNS", "Patient", "PatientDesign", "SerialExecutor", "SweepCSV",
           "patient_grid", "run_patient", "summarize_rows", "sweep"]

#: Default grid: 4 heights x 4 masses x 2 sexes = 32 patients.
DEFAULT_HEIGHTS: Final = (1.50, 1.65, 1.80, 1.95)
DEFAULT_MASSES: Final = (45.0, 67.0, 88.0, 110.0)
DEFAULT_SEXES: Final = ("female", "male")

#: The CSV columns, in order.
COLUMNS: Final = ("height_m", "mass_kg", "sex", "feasible", "worst_margin_n",
                  "interference_samples", "peak_tension_n", "convergence_time_s",
                  "rms_error_theta_rad", "slack_events", "passed", "error",
                  # with design (mbcdr sweep --design, studies/patient_design.py)
                  "designed_margin_n", "design_seconds", "designed_layout",
                  "designed_passed", "design_note")


def patient_grid(heights: Sequence[float] = DEFAULT_HEIGHTS,
                 masses: Sequence[float] = DEFAULT_MASSES,
                 sexes: Sequence[str] = DEFAULT_SEXES) -> list[Patient]:
    """The full grid heights x masses x sexes."""
    return [Patient(float(h), float(m), s) for s in sexes for h in heights for m in masses]


class SerialExecutor(Executor):
    """Runs each job at once in this process (for tests, debugging, one core)."""

    def submit(self, fn: Callable[..., Any], /, *args: Any,  # type: ignore[override]
               **kwargs: Any) -> Future:
        fut: Future = Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except Exception as exc:  # handed to the caller through the future
            fut.set_exception(exc)
        return fut                # (KeyboardInterrupt and SystemExit propagate at once)


@dataclass(frozen=True)
class PatientDesign:
    """A layout of their own for each patient who fails with the shared one
    (:func:`~mbcdr_pin.studies.patient_design.design_patient`).

    Attributes:
        folder: where the layouts are saved.
        seconds: the search's budget per patient [s] (None: ``DESIGN_TIME``).
    """

    folder: str = "designs"
    seconds: float | None = None


def run_patient(patient: Patient, cables: str | None = None,
                duration: float | None = None,
                design: PatientDesign | None = None) -> dict[str, Any]:
    """One row: check and closed loop for one patient (never raises on bad physics).

    With ``design``, a patient who does not pass with the shared layout gets a layout of
    their own, saved in ``design.folder`` (at most ``design.seconds`` of search), and the
    row's design columns say whether it serves them, or why not.
    """
    import numpy as np

    from ..analysis.tensionability import check_reference
    from ..config.resources import default_cables
    from ..job import check_request, job_options, plan_job, run_plan, summarise_run
    from ..model.patient import make_patient_urdf
    from ..model.robot import CableRobot
    from ..plan.reference import build_reference
    from ..plan.task import task_trajectory

    row: dict[str, Any] = {"height_m": patient.height, "mass_kg": patient.mass,
                           "sex": patient.sex}
    try:
        with tempfile.TemporaryDirectory(prefix="mbcdr-patient-") as tmp:
            urdf = Path(tmp) / "patient.urdf"
            make_patient_urdf(patient.height, patient.mass, patient.sex, patient.side,
                              path=urdf)
            robot = CableRobot.from_files(urdf, cables or default_cables())
            task = task_trajectory(robot)
            report = check_reference(robot, build_reference(
                robot, task.trajectory, np.arange(0.0, task.span, 0.01)))
            row["feasible"] = report.ok
            row["worst_margin_n"] = round(float(report.margin.min()), 3)
            row["interference_samples"] = sum(1 for h in report.interference if h)
            options = job_options(robot, {"scenario": "convergence",
                                          "duration": duration if duration is not None
                                          else task.span})
            # a refusal raises RefusedError: the row says why (below)
            pre = check_request(robot, options, task, tension=False)  # tension: checked above
            (run,), _ = run_plan(plan_job(robot, pre.options or options, task))
            s = summarise_run(run)
            failures = s["checks_failed"]
            row["peak_tension_n"] = s["tension_max_n"]
            row["convergence_time_s"] = s["convergence_time_s"]
            row["rms_error_theta_rad"] = s["rms_error_theta_rad"]
            row["slack_events"] = s["slack_events"]
            problems = []
            if report.margin.min() < 0:
                problems.append(f"not tensionable (worst margin {report.margin.min():.1f} N)")
            if row["interference_samples"]:
                problems.append(f"cable-limb interference in {row['interference_samples']} "
                                "samples")
            if report.below_floor:
                problems.append(f"anchors below the floor: {', '.join(report.below_floor)}")
            problems += failures
            row["passed"] = not problems
            row["error"] = "; ".join(problems)
    except MbcdrError as exc:
        row.setdefault("feasible", False)
        row["passed"] = False
        row["error"] = str(exc)
    return _designed(row, patient, cables, duration, design)


def _designed(row: dict[str, Any], patient: Patient, cables: str | None,
              duration: float | None, design: PatientDesign | None) -> dict[str, Any]:
    """The row in COLUMNS order, with the design columns when ``design``."""
    if design is not None:
        if row.get("passed") is True:
            row["design_note"] = "not needed: the shared layout passes"
        else:
            from .patient_design import DESIGN_TIME, design_patient

            row.update(design_patient(patient, cables, duration, design.folder,
                                      DESIGN_TIME if design.seconds is None
                                      else design.seconds, run_row=run_patient))
    return {k: row.get(k, "") for k in COLUMNS}


def _cell(v: Any) -> Any:
    if isinstance(v, float):
        return "" if math.isnan(v) else float(f"{v:.6g}")
    return "" if v is None else v


class SweepCSV:
    """``sweep.csv``, appended row by row and flushed as each patient finishes.

    Args:
        path: the file.
        resume: keep the rows already in the file (and skip those patients); otherwise
            start a new file.
    """

    def __init__(self, path: str | Path, *, resume: bool = False) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.rows: list[dict[str, Any]] = []
        if resume and self.path.is_file():
            with self.path.open(newline="", encoding="utf-8") as fh:
                reader = csv.DictReader(fh)
                if tuple(reader.fieldnames or ()) != COLUMNS:
                    raise ConfigError("the file's header is not a sweep's; cannot resume",
                                      file=self.path, key="--resume")
                self.rows = [dict(r) for r in reader]
        self._fh = self.path.open("w", newline="", encoding="utf-8")
        self._w = csv.DictWriter(self._fh, fieldnames=COLUMNS)
        self._w.writeheader()
        for r in self.rows:
            self._w.writerow(r)
        self._flush()

    def done(self) -> set[tuple[str, str, str]]:
        """The patients already in the file."""
        return {(csv_number(r["height_m"]), csv_number(r["mass_kg"]), str(r["sex"]))
                for r in self.rows}

    def append(self, row: dict[str, Any]) -> None:
        clean = {k: _cell(v) for k, v in row.items()}
        self.rows.append(clean)
        self._w.writerow(clean)
        self._flush()

    def _flush(self) -> None:
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self, order: Sequence[Patient] | None = None) -> Path:
        """Close the file; with ``order``, rewrite it in that order, atomically."""
        self._fh.close()
        if order is not None:
            rank = {p.key: i for i, p in enumerate(order)}
            rows = sorted(self.rows, key=lambda r: rank.get(
                (csv_number(r["height_m"]), csv_number(r["mass_kg"]), str(r["sex"])), len(rank)))
            self.rows = rows
            buf = io.StringIO()
            w = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
            w.writeheader()
            for r in rows:
                w.writerow(r)
            atomic_write_text(self.path, buf.getvalue())
        return self.path


def sweep(patients: Iterable[Patient], *, cables: str | None = None,
          duration: float | None = None, executor: Executor | None = None,
          jobs: int | None = None, progress: bool = False,
          on_row: Callable[[dict[str, Any]], None] | None = None,
          design: PatientDesign | None = None) -> list[dict[str, Any]]:
    """Run :func:`run_patient` for every patient; rows in the order of ``patients``.

    Args:
        patients: the grid.
        cables: the cable layout YAML (default: the shipped one).
        duration: simulated time per patient [s] (default: one task period).
        executor: where jobs run (default: a process pool of ``jobs`` workers).
        jobs: workers of the default pool (default: the CPU count).
        progress: a tqdm progress bar on stderr.
        on_row: called with each row as soon as its patient finishes (for example
            :meth:`SweepCSV.append`).
        design: design a layout for each patient who fails with the shared one (see
            :func:`run_patient`); None: no design.
    """
    patients = list(patients)
    job = functools.partial(run_patient, design=design)
    if jobs is not None and (isinstance(jobs, bool) or not isinstance(jobs, int)
                             or not 1 <= jobs <= 1024):
        raise ConfigError("must be an integer in [1, 1024]", key="--jobs", value=jobs)
    own = executor is None
    if executor is None:
        workers = jobs or os.cpu_count() or 1
        if workers == 1 or len(patients) <= 1:
            return _serial(patients, cables, duration, progress, on_row, job)
        _preload()   # the workers fork from here: they inherit the imports (bench_sweep)
        executor = ProcessPoolExecutor(min(workers, len(patients)))
    pool: Executor = executor
    rows: list[dict[str, Any] | None] = [None] * len(patients)
    try:
        futures = {pool.submit(job, p, cables, duration): i
                   for i, p in enumerate(patients)}
        done: Iterable[Future] = as_completed(futures)
        if progress:
            from tqdm import tqdm

            done = tqdm(done, total=len(futures), desc="sweep", unit="patient")
        for fut in done:
            row = fut.result()
            rows[futures[fut]] = row
            if on_row is not None:
                on_row(row)
    finally:
        if own:
            pool.shutdown(wait=True, cancel_futures=True)
    return [r for r in rows if r is not None]


def _preload() -> None:
    """Import what :func:`run_patient` needs, and load the plant's compiled kernel, in
    this process: workers forked from it then start with them instead of each importing
    the whole stack again (bench_sweep.py)."""
    import importlib

    for name in ("analysis.tensionability", "config.resources", "job", "model.patient",
                 "model.robot", "plan.reference", "plan.task", "report.metrics",
                 "sim.options", "sim.preflight", "sim.scenarios"):
        importlib.import_module(f"..{name}", __package__)
    from ..sim import plant_kernel

    plant_kernel.compiled()


def _serial(patients: Sequence[Patient], cables: str | None, duration: float | None,
            progress: bool, on_row: Callable[[dict[str, Any]], None] | None,
            job: Callable[..., dict[str, Any]] = run_patient) -> list[dict[str, Any]]:
    """The sweep in this process, one patient after the other (each row handed on as
    soon as it is done; Ctrl-C stops between or inside patients)."""
    rows = []
    items: Iterable[Patient] = patients
    if progress:
        from tqdm import tqdm

        items = tqdm(patients, desc="sweep", unit="patient")
    for p in items:
        row = job(p, cables, duration)
        rows.append(row)
        if on_row is not None:
            on_row(row)
    return rows


def summarize_rows(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """How many patients are feasible and pass, and the worst margin."""
    margins = []
    for r in rows:
        try:
            margins.append(float(r["worst_margin_n"]))
        except (TypeError, ValueError):
            continue
    return {"patients": len(rows),
            "tensionable": sum(1 for v in margins if v >= 0.0),
            "feasible": sum(1 for r in rows if r["feasible"] in (True, "True")),
            "passed": sum(1 for r in rows if r["passed"] in (True, "True")),
            "worst_margin_n": min(margins) if margins else None,
            "errors": sum(1 for r in rows if r["error"])}
