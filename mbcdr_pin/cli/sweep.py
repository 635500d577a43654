"""``mbcdr sweep``: the closed loop over a grid of patients, one CSV row each."""

from __future__ import annotations

import argparse
from contextlib import AbstractContextManager, nullcontext
from pathlib import Path

from ..exceptions import ConfigError
from .common import (
    CheckFailed,
    Command,
    check_output,
    exit_statuses,
    floats,
    integer,
    number,
    progress,
)


def register(command: Command) -> None:
    """Add the command's parser."""
    sw = command("sweep", "closed loop over a grid of patients (or a sampled population), "
                 "writes out-sweep/sweep.csv",
                 description="For each patient of the grid: a patient URDF, the "
                 "tensionability check along the task, and the convergence scenario for "
                 "one task period, in parallel; one CSV row each (feasible, worst margin, "
                 "peak tension, convergence time, RMS joint error, slack events, passed, "
                 "the problem if any), appended as each patient finishes.",
                 epilog=exit_statuses(
                     ok="every patient passes every check",
                     fails="sweep.csv written, but a patient fails a check (not "
                     "tensionable, cable-limb interference, a closed-loop check), and with "
                     "--design is not served by a layout of their own either",
                     refused="a bad option, a bad input every patient shares (the cable "
                     "file, its robot, its trajectory, the design frame), an --out that "
                     "cannot be written or that another sweep is writing to, a sweep.csv "
                     "not written by mbcdr (--resume), or a refused --scheduler"))
    sw.add_argument("--cables", help="cable layout YAML (default: the shipped cables.yaml)")
    sw.add_argument("--heights", type=floats, default=None,
                    help="heights [m] (default: 1.50,1.65,1.80,1.95)")
    sw.add_argument("--masses", type=floats, default=None,
                    help="masses [kg] (default: 45,67,88,110)")
    sw.add_argument("--sexes", default="female,male", help="female, male or both "
                    "(default: female,male)")
    sw.add_argument("--duration", type=number(0.0, 3600.0, open_lo=True, unit="s"),
                    help="simulated time per patient [s] (default: one task period)")
    sw.add_argument("--jobs", type=integer(1, 1024),
                    help="parallel workers, 1-1024 (default: the CPU count)")
    sw.add_argument("--scheduler", metavar="ADDRESS|local",
                    help="run the patients on a Dask cluster: the address of its scheduler "
                    "(tcp://host:8786), or local for a LocalCluster of --jobs workers on this "
                    "machine (default: a process pool of --jobs workers); needs the dask "
                    "extra (pip install \"mbcdr-pin[dask]\")")
    sw.add_argument("--population", type=integer(1, 100_000), metavar="N",
                    help="N distinct patients drawn from the published adult population "
                    "(NHANES 2021-2023 height and BMI by sex, mbcdr_pin/model/"
                    "anthropometry_population.py) of the --sexes, instead of the grid")
    sw.add_argument("--seed", type=integer(0, 2**32 - 1), default=None,
                    help="seed of the --population draw (default 0)")
    sw.add_argument("--resume", action="store_true",
                    help="keep the rows already in OUT/sweep.csv and run only the others")
    sw.add_argument("--out", default="out-sweep", help="output directory (default: out-sweep; "
                    "not the run's out/, which holds one run only)")
    sw.add_argument("--design", action="store_true",
                    help="design a layout for each patient who fails with the shared one "
                    "(mbcdr design in the default frame; saved in OUT/designs/), then run "
                    "the patient again with it; columns designed_margin_n, design_seconds, "
                    "designed_layout, designed_passed, design_note")
    sw.add_argument("--design-time", type=number(0.0, 86400.0, open_lo=True, unit="s"),
                    default=None, help="search time per designed patient [s] (default 60)")
    sw.add_argument("--quiet", action="store_true",
                    help="no progress bar (there is none when stderr is not a terminal)")
    sw.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from ..folder_lock import acquire, release
    from ..model.anthropometry import SEXES, check_subject
    from ..studies.patient_sweep import (
        DEFAULT_HEIGHTS,
        DEFAULT_MASSES,
        PatientDesign,
        SweepCSV,
        patient_grid,
        summarize_rows,
        sweep,
    )

    out = check_output("--out", args.out, "folder", exclusive=True)
    heights = args.heights or DEFAULT_HEIGHTS
    masses = args.masses or DEFAULT_MASSES
    sexes_arg = [s.strip() for s in args.sexes.split(",")]
    if "both" in sexes_arg:
        sexes_arg = [s for s in sexes_arg if s != "both"] + list(SEXES)
    if not sexes_arg or any(not s for s in sexes_arg):
        raise ConfigError("expected female, male or both, comma-separated", key="--sexes",
                          value=args.sexes)
    sexes = tuple(dict.fromkeys(sexes_arg))
    for flag, values, key in (("--heights", heights, "height"), ("--masses", masses, "mass"),
                              ("--sexes", sexes, "sex")):
        for v in values:
            try:
                check_subject(v if key == "height" else 1.7, v if key == "mass" else 70.0,
                              v if key == "sex" else "male")
            except ConfigError as exc:
                raise ConfigError(exc.reason, key=flag, value=exc.value) from exc
    grid = _patients(args, heights, masses, sexes) if args.population is not None or \
        args.seed is not None else patient_grid(heights, masses, sexes)
    if args.scheduler is not None and args.scheduler != "local" and args.jobs is not None:
        raise ConfigError("the cluster at --scheduler decides its workers; --jobs is for "
                          "the process pool and --scheduler local", key="--jobs",
                          value=args.jobs)
    from ..studies.sweep_inputs import check_shared_inputs

    # what every patient shares is refused once, before any patient (status 2)
    check_shared_inputs(args.cables, design=args.design)
    # the cluster first: a refused scheduler leaves sweep.csv untouched
    with _executor(args.scheduler, args.jobs) as executor:
        out.mkdir(parents=True, exist_ok=True)
        acquire(out)  # one sweep at a time in OUT: a second one is refused (status 2)
        try:
            csv_file = SweepCSV(out / "sweep.csv", resume=args.resume)
            done = csv_file.done()
            todo = [p for p in grid if p.key not in done]
            if args.resume and len(todo) < len(grid):
                print(f"resume: {len(grid) - len(todo)} patients already in "
                      f"{csv_file.path}, {len(todo)} to run")
            try:
                sweep(todo, cables=args.cables, duration=args.duration, jobs=args.jobs,
                      executor=executor, progress=progress(args), on_row=csv_file.append,
                      design=PatientDesign(str(out.resolve() / "designs"),
                                           args.design_time) if args.design else None)
            except KeyboardInterrupt:
                csv_file.close()
                raise
            path = csv_file.close(order=grid)
        finally:
            release(out)
    rows = csv_file.rows
    s = summarize_rows(rows)
    print(f"wrote {path}: {s['patients']} patients, {s['tensionable']} tensionable with this "
          f"layout, {s['feasible']} pass the layout check, {s['passed']} pass every check, "
          f"worst margin {s['worst_margin_n']} N")
    failing = [r for r in rows if r["passed"] not in (True, "True")
               and not (args.design and r.get("designed_passed") in (True, "True"))]
    if args.design:
        served = len(rows) - len(failing)
        designed = sum(1 for r in rows if r.get("designed_passed") in (True, "True"))
        print(f"with design: {served} of {len(rows)} patients served ({designed} by a "
              f"layout of their own, in {Path(args.out) / 'designs'})")
    for r in failing:
        print(f"  {r['sex']:6s} {float(r['height_m']):.2f} m {float(r['mass_kg']):5.1f} kg: "
              f"{r['error']}" + (f"; {r['design_note']}" if r.get("design_note") else ""))
    if failing:
        r = failing[0]
        raise CheckFailed(f"{len(failing)} of {len(rows)} patients fail a check (first: "
                          f"{r['sex']} {r['height_m']} m {r['mass_kg']} kg: "
                          f"{str(r['error'])[:120]})")
    return 0


def _patients(args: argparse.Namespace, heights, masses, sexes) -> list:
    """``--population N [--seed S]``: patients drawn instead of the grid."""
    from ..studies.patient_population import patient_population

    if args.population is None:
        raise ConfigError("--seed draws a --population; the grid has no randomness",
                          key="--seed", value=args.seed)
    if args.heights or args.masses:
        raise ConfigError("a population replaces the grid: give --population or "
                          "--heights/--masses, not both", key="--population",
                          value=args.population)
    return patient_population(args.population, 0 if args.seed is None else args.seed, sexes)


def _executor(scheduler: str | None, jobs: int | None) -> AbstractContextManager:
    """Where the patients run: a Dask cluster, or ``None`` for the sweep's process pool."""
    if scheduler is None:
        return nullcontext(None)
    from ..studies.dask_backend import dask_executor

    return dask_executor(scheduler, jobs)
