"""``mbcdr sweep``: the closed loop over a grid of patients, one CSV row each."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..exceptions import ConfigError
from .common import (
    CheckFailed,
    Command,
    floats,
    integer,
    number,
    progress,
)


def register(command: Command) -> None:
    """Add the command's parser."""
    sw = command("sweep", "closed loop over a grid of patients, writes out-sweep/sweep.csv",
                 description="For each patient of the grid: a patient URDF, the "
                 "tensionability check along the task, and the convergence scenario for "
                 "one task period, in parallel; one CSV row each (feasible, worst margin, "
                 "peak tension, convergence time, RMS joint error, slack events, passed, "
                 "the problem if any), appended as each patient finishes.")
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
    sw.add_argument("--resume", action="store_true",
                    help="keep the rows already in OUT/sweep.csv and run only the others")
    sw.add_argument("--out", default="out-sweep", help="output directory (default: out-sweep; "
                    "not the run's out/, which holds one run only)")
    sw.add_argument("--quiet", action="store_true",
                    help="no progress bar (there is none when stderr is not a terminal)")
    sw.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from ..model.anthropometry import SEXES, check_subject
    from ..studies.patient_sweep import (
        DEFAULT_HEIGHTS,
        DEFAULT_MASSES,
        SweepCSV,
        patient_grid,
        summarize_rows,
        sweep,
    )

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
    grid = patient_grid(heights, masses, sexes)
    csv_file = SweepCSV(Path(args.out) / "sweep.csv", resume=args.resume)
    done = csv_file.done()
    todo = [p for p in grid if p.key not in done]
    if args.resume and len(todo) < len(grid):
        print(f"resume: {len(grid) - len(todo)} patients already in {csv_file.path}, "
              f"{len(todo)} to run")
    try:
        sweep(todo, cables=args.cables, duration=args.duration, jobs=args.jobs,
              progress=progress(args), on_row=csv_file.append)
    except KeyboardInterrupt:
        csv_file.close()
        raise
    path = csv_file.close(order=grid)
    rows = csv_file.rows
    s = summarize_rows(rows)
    print(f"wrote {path}: {s['patients']} patients, {s['tensionable']} tensionable with this "
          f"layout, {s['feasible']} pass the layout check, {s['passed']} pass every check, "
          f"worst margin {s['worst_margin_n']} N")
    failing = [r for r in rows if r["passed"] not in (True, "True")]
    for r in failing:
        print(f"  {r['sex']:6s} {float(r['height_m']):.2f} m {float(r['mass_kg']):5.1f} kg: "
              f"{r['error']}")
    if failing:
        r = failing[0]
        raise CheckFailed(f"{len(failing)} of {len(rows)} patients fail a check (first: "
                          f"{r['sex']} {r['height_m']} m {r['mass_kg']} kg: "
                          f"{str(r['error'])[:120]})")
    return 0
