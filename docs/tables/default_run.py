"""Write the default run's table (``docs/tables/default_run.md``) from its ``summary.json``.

Usage::

    make demo                                   # writes out/summary.json
    python docs/tables/default_run.py out/summary.json docs/tables/default_run.md

The docs include the table as written; no page copies one of its numbers.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

#: The figures of the table: summary key -> (label, unit, scale, format).
ROWS = {
    "rms_error_theta_rad": ("RMS joint error", "rad", 1.0, ".3g"),
    "max_error_theta_rad": ("largest joint error", "rad", 1.0, ".3g"),
    "rms_error_q_rad": ("RMS winch error", "rad", 1.0, ".3g"),
    "ee_rms_error_m": ("RMS end-effector error", "m", 1.0, ".3g"),
    "convergence_time_s": ("convergence time (winch)", "s", 1.0, ".3f"),
    "tension_min_n": ("smallest tension", "N", 1.0, ".1f"),
    "tension_max_n": ("largest tension", "N", 1.0, ".1f"),
    "slack_events": ("slack ticks", "", 1.0, "d"),
    "infeasible_ticks": ("infeasible ticks", "", 1.0, "d"),
    "torque_max_nm": ("largest motor torque", "N m", 1.0, ".2f"),
    "controller_tick_us_median": ("controller tick, median", "µs", 1.0, ".1f"),
    "loop_us_per_plant_step_median": ("whole loop per plant step, median tick", "µs", 1.0,
                                      ".1f"),
    "realtime_factor": ("real-time factor", "", 1.0, ".2f"),
}


def markdown(summary: dict) -> str:
    prov = summary.get("provenance", {})
    head = (f"Written by `docs/tables/default_run.py` from the `summary.json` of "
            f"`{' '.join(prov.get('command', [])) or 'mbcdr run'}` "
            f"(scenario `{prov.get('scenario', '?')}`, mbcdr-pin {prov.get('version', '?')}).\n\n")
    lines = ["| figure | value | unit |", "|---|---|---|"]
    for key, (label, unit, scale, fmt) in ROWS.items():
        v = summary.get(key)
        text = "—" if v is None else format(int(v) if fmt == "d" else v * scale, fmt)
        lines.append(f"| {label} (`{key}`) | {text} | {unit} |")
    failed = summary.get("checks_failed") or []
    lines.append(f"| checks failed | {len(failed)} | |")
    return head + "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("summary", type=Path, nargs="?", default=Path("out/summary.json"))
    ap.add_argument("markdown", type=Path, nargs="?",
                    default=Path(__file__).with_name("default_run.md"))
    a = ap.parse_args(argv)
    summary = json.loads(a.summary.read_text(encoding="utf-8"))
    a.markdown.write_text(markdown(summary), encoding="utf-8")
    print(a.markdown)
    return 0


if __name__ == "__main__":
    sys.exit(main())
