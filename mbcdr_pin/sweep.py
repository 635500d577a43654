"""Patient sweep: the closed loop over a grid of patients, one CSV row each.

Every patient gets a URDF from :func:`~mbcdr_pin.patient.make_patient_urdf`, the same
cable layout (anchors relative to the hip, attachments along the segments), the
tensionability check along the default gait, and one closed-loop run of the
``convergence`` scenario (the paper's start 0.05 rad off at hip and knee) for one gait
cycle. A patient for whom something fails is a row that says what, not a crash.

Jobs run through an executor: anything with the :class:`concurrent.futures.Executor`
interface (``submit`` returning futures). The default is a process pool over the local
cores; a distributed backend plugs in the same way (for example Dask's
``Client.get_executor()``, or ``concurrent.futures`` over MPI with ``mpi4py.futures``).
"""

from __future__ import annotations

import csv
import math
import os
import tempfile
from collections.abc import Iterable, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .exceptions import ConfigError, MbcdrError

#: Default grid: 4 heights x 4 masses x 2 sexes = 32 patients.
DEFAULT_HEIGHTS = (1.50, 1.65, 1.80, 1.95)
DEFAULT_MASSES = (45.0, 67.0, 88.0, 110.0)
DEFAULT_SEXES = ("female", "male")

#: The CSV columns, in order.
COLUMNS = ("height_m", "mass_kg", "sex", "feasible", "worst_margin_n", "interference_samples",
           "peak_tension_n", "convergence_time_s", "rms_error_theta_rad", "slack_events",
           "error")


@dataclass(frozen=True)
class Patient:
    """One patient of the grid."""

    height: float  # [m]
    mass: float  # [kg]
    sex: str
    side: str = "right"


def patient_grid(heights: Sequence[float] = DEFAULT_HEIGHTS,
                 masses: Sequence[float] = DEFAULT_MASSES,
                 sexes: Sequence[str] = DEFAULT_SEXES) -> list[Patient]:
    """The full grid heights x masses x sexes."""
    return [Patient(float(h), float(m), s) for s in sexes for h in heights for m in masses]


class SerialExecutor(Executor):
    """Runs each job at once in this process (for tests, debugging, one core)."""

    def submit(self, fn, /, *args, **kwargs):  # type: ignore[override]
        fut: Future = Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # handed to the caller through the future
            fut.set_exception(exc)
        return fut


def run_patient(patient: Patient, cables: str | None = None,
                duration: float | None = None) -> dict[str, Any]:
    """One row: check and closed loop for one patient (never raises on bad physics)."""
    import numpy as np

    from .check import check_reference
    from .model import CableRobot
    from .patient import make_patient_urdf
    from .resources import default_cables
    from .scenarios import run_scenario
    from .trajectory import build_reference, default_trajectory

    row: dict[str, Any] = {"height_m": patient.height, "mass_kg": patient.mass,
                           "sex": patient.sex}
    try:
        with tempfile.TemporaryDirectory(prefix="mbcdr-patient-") as tmp:
            urdf = Path(tmp) / "patient.urdf"
            make_patient_urdf(patient.height, patient.mass, patient.sex, patient.side,
                              path=urdf)
            robot = CableRobot.from_files(urdf, cables or default_cables())
            traj = default_trajectory(robot)
            report = check_reference(robot, build_reference(
                robot, traj, np.arange(0.0, traj.period, 0.01)))
            row["feasible"] = report.ok
            row["worst_margin_n"] = round(float(report.margin.min()), 3)
            row["interference_samples"] = sum(1 for h in report.interference if h)
            runs = run_scenario("convergence", robot=robot, trajectory=traj,
                                duration=duration if duration is not None else traj.period)
            s = runs[0].summary
            row["peak_tension_n"] = s["tension_max_n"]
            row["convergence_time_s"] = s["convergence_time_s"]
            row["rms_error_theta_rad"] = s["rms_error_theta_rad"]
            row["slack_events"] = s["slack_events"]
            row["error"] = "" if report.ok else "layout not tensionable for this patient" + (
                "" if report.margin.min() >= 0 else
                f" (margin {report.margin.min():.1f} N)") + (
                f"; cable-limb interference in {row['interference_samples']} samples"
                if row["interference_samples"] else "")
    except MbcdrError as exc:
        row.setdefault("feasible", False)
        row["error"] = str(exc)
    return {k: row.get(k, "") for k in COLUMNS}


def sweep(patients: Iterable[Patient], *, cables: str | None = None,
          duration: float | None = None, executor: Executor | None = None,
          jobs: int | None = None, progress: bool = False) -> list[dict[str, Any]]:
    """Run :func:`run_patient` for every patient; rows in the order of ``patients``.

    Args:
        patients: the grid.
        cables: the cable layout YAML (default: the shipped one).
        duration: simulated time per patient [s] (default: one gait cycle).
        executor: where jobs run (default: a process pool of ``jobs`` workers).
        jobs: workers of the default pool (default: the CPU count).
        progress: a tqdm progress bar on stderr.
    """
    patients = list(patients)
    if jobs is not None and jobs < 1:
        raise ConfigError("must be >= 1", key="--jobs", value=jobs)
    own = executor is None
    if executor is None:
        workers = jobs or os.cpu_count() or 1
        executor = SerialExecutor() if workers == 1 else ProcessPoolExecutor(workers)
    pool: Executor = executor
    rows: list[dict[str, Any] | None] = [None] * len(patients)
    try:
        futures = {pool.submit(run_patient, p, cables, duration): i
                   for i, p in enumerate(patients)}
        done: Iterable[Future] = as_completed(futures)
        if progress:
            from tqdm import tqdm

            done = tqdm(done, total=len(futures), desc="sweep", unit="patient")
        for fut in done:
            rows[futures[fut]] = fut.result()
    finally:
        if own:
            pool.shutdown(wait=True, cancel_futures=True)
    return [r for r in rows if r is not None]


def write_csv(rows: Sequence[dict[str, Any]], path: str | Path) -> Path:
    """``sweep.csv``: one row per patient, the :data:`COLUMNS`."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if isinstance(v, float) and math.isnan(v) else
                            float(f"{v:.6g}") if isinstance(v, float) else v)
                        for k, v in r.items()})
    return path


def summarize_rows(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """How many patients are feasible, and the worst margin."""
    margins = [r["worst_margin_n"] for r in rows if isinstance(r["worst_margin_n"], float)]
    worst = min(range(len(margins)), key=margins.__getitem__) if margins else None
    return {"patients": len(rows), "feasible": sum(1 for r in rows if r["feasible"] is True),
            "worst_margin_n": margins[worst] if worst is not None else None,
            "errors": sum(1 for r in rows if r["error"])}


def sweep_main(args: Any) -> int:
    """``mbcdr sweep``: run the grid and write ``sweep.csv``."""
    from .anthropometry import check_subject

    heights = args.heights or DEFAULT_HEIGHTS
    masses = args.masses or DEFAULT_MASSES
    sexes = tuple(s.strip() for s in args.sexes.split(",") if s.strip())
    for h in heights:
        for m in masses:
            for s in sexes:
                try:
                    check_subject(h, m, s)
                except ConfigError as exc:
                    raise ConfigError(exc.reason, key=f"--{exc.key}s", value=exc.value) \
                        from exc
    if args.duration is not None and not args.duration > 0:
        raise ConfigError("must be > 0", key="--duration", value=args.duration)
    rows = sweep(patient_grid(heights, masses, sexes), cables=args.cables,
                 duration=args.duration, jobs=args.jobs, progress=not args.quiet)
    path = write_csv(rows, Path(args.out) / "sweep.csv")
    s = summarize_rows(rows)
    print(f"wrote {path}: {s['patients']} patients, {s['feasible']} feasible with this "
          f"layout, worst margin {s['worst_margin_n']} N, {s['errors']} with a problem")
    for r in rows:
        if r["error"]:
            print(f"  {r['sex']:6s} {r['height_m']:.2f} m {r['mass_kg']:5.1f} kg: {r['error']}")
    return 0


__all__ = ["COLUMNS", "Patient", "SerialExecutor", "patient_grid", "run_patient", "sweep",
           "summarize_rows", "write_csv"]
