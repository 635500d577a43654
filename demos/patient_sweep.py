"""Patient sweep: the default cable layout on a grid of patient sizes.

Generates a URDF per patient (de Leva 1996), checks tensionability along the default
gait and runs the closed loop (the ``convergence`` scenario, one gait cycle), in parallel
over the local cores. Writes ``out/sweep.csv`` (the same as ``mbcdr sweep``).

    python demos/patient_sweep.py [--jobs 2] [--out out]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from mbcdr_pin.sweep import patient_grid, summarize_rows, sweep, write_csv


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=None, help="parallel workers")
    ap.add_argument("--out", default="out", help="output directory")
    args = ap.parse_args()
    rows = sweep(patient_grid(), jobs=args.jobs, progress=True)
    path = write_csv(rows, Path(args.out) / "sweep.csv")
    print(summarize_rows(rows))
    for r in rows:
        print(f"{r['sex']:6s} {r['height_m']:.2f} m {r['mass_kg']:5.1f} kg  "
              f"margin {r['worst_margin_n']:>8} N  feasible {r['feasible']!s:5s}  "
              f"RMS joint error {r['rms_error_theta_rad']}  {r['error']}")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
