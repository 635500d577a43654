"""The four controllers side by side on every scenario (issue 11's table).

For each controller (``smc-reentry``, ``smc``, ``ctc``, ``pd``) on the default leg, or
on ``--cables FILE``: convergence in joint and winch space, slack ticks, peak tension
and peak acceleration of the ``convergence`` scenario; RMS joint error of ``nominal`` and
of ``mass-mismatch`` (the worse of +20 % and -20 %); the recovery time of
``disturbance``; the steady-state error of ``noise``; and the median controller tick
in the nominal run. Every figure is the run's ``summary.json`` value
(:mod:`mbcdr_pin.report.metrics`). Prints one JSON object, then the table in Markdown
(``--markdown``). About a minute per controller on the leg. The supervisor is off: the
table measures the controllers (with it on, the baselines' slack in ``convergence``
is a protective stop).
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

import numpy as np

from mbcdr_pin import CableRobot
from mbcdr_pin.config.resources import default_cables
from mbcdr_pin.config.sections import CONTROLLERS
from mbcdr_pin.report.metrics import summarize
from mbcdr_pin.sim.options import merge_options
from mbcdr_pin.sim.scenarios import run_scenario


def _row(robot: CableRobot, controller: str) -> dict[str, Any]:
    def runs(scenario: str) -> list[dict[str, Any]]:
        with np.errstate(all="ignore"):
            opts = merge_options(robot, scenario, {"safety": False})
            return [summarize(r.result) for r in run_scenario(robot, opts,
                                                              controller=controller)]

    (conv,) = runs("convergence")
    (nom,) = runs("nominal")
    mass = runs("mass-mismatch")
    (dist,) = runs("disturbance")
    (noise,) = runs("noise")
    peak = conv["peak_accel_rad_s2"]
    return {
        "controller": controller,
        "convergence_joint_s": conv["convergence_time_joint_s"],
        "convergence_winch_s": conv["convergence_time_s"],
        "slack_ticks": conv["slack_events"],
        "tension_min_n": conv["tension_min_n"],
        "peak_tension_n": conv["tension_max_n"],
        "peak_accel_rad_s2": None if peak is None else max(peak),
        "peak_jerk_rad_s3": None if conv["peak_jerk_rad_s3"] is None
        else max(conv["peak_jerk_rad_s3"]),
        "nominal_rms_rad": nom["rms_error_theta_rad"],
        "mass_mismatch_rms_rad": max(m["rms_error_theta_rad"] for m in mass),
        "disturbance_recovery_s": dist.get("recovery_time_s"),
        "noise_steady_rms_rad": noise["steady_rms_error_theta_rad"],
        "tick_us_median_nominal": nom["controller_tick_us_median"],
    }


def _markdown(rows: list[dict[str, Any]]) -> str:
    cols = [("controller", "{}"), ("convergence_joint_s", "{:.3f}"),
            ("convergence_winch_s", "{:.3f}"), ("slack_ticks", "{}"),
            ("peak_tension_n", "{:.1f}"), ("peak_accel_rad_s2", "{:.0f}"),
            ("nominal_rms_rad", "{:.2e}"), ("mass_mismatch_rms_rad", "{:.2e}"),
            ("disturbance_recovery_s", "{:.3f}"), ("noise_steady_rms_rad", "{:.2e}"),
            ("tick_us_median_nominal", "{:.1f}")]
    head = "| " + " | ".join(c for c, _ in cols) + " |"
    lines = [head, "|" + "---|" * len(cols)]
    for r in rows:
        cells = ["-" if r[c] is None else f.format(r[c]) for c, f in cols]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cables", default=None, help="cable file (default: the shipped leg)")
    ap.add_argument("--controllers", default=",".join(CONTROLLERS))
    ap.add_argument("--markdown", metavar="PATH", help="also write the table as Markdown "
                    "(docs/tables/compare_controllers.md is the one the docs show)")
    args = ap.parse_args(argv)
    robot = CableRobot.from_files(None, args.cables or default_cables())
    rows = [_row(robot, c) for c in args.controllers.split(",")]
    print(json.dumps({"model": str(robot.config.file), "rows": rows}, indent=1))
    if args.markdown:
        from pathlib import Path

        Path(args.markdown).write_text(
            "Written by `python benchmarks/compare_controllers.py --markdown PATH` on "
            f"`{Path(str(robot.config.file)).name}`: convergence from `convergence`, errors "
            "from `nominal` and `mass-mismatch` (the worse of the two runs), recovery from "
            "`disturbance`, the steady-state error from `noise`; the supervisor off.\n\n"
            + _markdown(rows) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
