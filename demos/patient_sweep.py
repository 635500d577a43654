"""Patient sweep: the default cable layout on a grid of patient sizes.

Generates a URDF per patient (de Leva 1996), checks tensionability along the cable file's
task (the shipped leg's is the gait) and runs the closed loop (the ``convergence``
scenario, one task period), in parallel over the local cores. Writes ``out-sweep/sweep.csv``
(the same as ``mbcdr sweep``), row by row as each patient finishes.

    python demos/patient_sweep.py [--jobs 2] [--out out-sweep] [--heights 1.5,1.95] \
        [--masses 45,110] [--sexes female,male]
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

from mbcdr_pin.studies.patient_sweep import (
    DEFAULT_HEIGHTS,
    DEFAULT_MASSES,
    DEFAULT_SEXES,
    SweepCSV,
    patient_grid,
    summarize_rows,
    sweep,
)


def _floats(text: str) -> list[float]:
    return [float(v) for v in text.split(",")]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=None, help="parallel workers")
    ap.add_argument("--out", default="out-sweep", help="output directory")
    ap.add_argument("--heights", type=_floats, default=list(DEFAULT_HEIGHTS),
                    help="patient heights [m], comma-separated (default: "
                    f"{','.join(f'{h:g}' for h in DEFAULT_HEIGHTS)})")
    ap.add_argument("--masses", type=_floats, default=list(DEFAULT_MASSES),
                    help="patient masses [kg], comma-separated (default: "
                    f"{','.join(f'{m:g}' for m in DEFAULT_MASSES)})")
    ap.add_argument("--sexes", default=",".join(DEFAULT_SEXES),
                    help="female, male or both, comma-separated (default: both)")
    args = ap.parse_args()
    grid = patient_grid(args.heights, args.masses, tuple(args.sexes.split(",")))
    csv_file = SweepCSV(Path(args.out) / "sweep.csv")
    try:
        sweep(grid, jobs=args.jobs, progress=True, on_row=csv_file.append)
    finally:
        path = csv_file.close(order=grid)
    with path.open(newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))  # the file is in grid order
    print(summarize_rows(rows))
    for r in rows:
        print(f"{r['sex']:6s} {float(r['height_m']):.2f} m {float(r['mass_kg']):5.1f} kg  "
              f"margin {r['worst_margin_n']:>8} N  feasible {r['feasible']:5s}  "
              f"RMS joint error {r['rms_error_theta_rad']}  {r['error']}")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
