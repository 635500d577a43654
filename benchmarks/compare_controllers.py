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
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np

from mbcdr_pin import CableRobot
from mbcdr_pin.config.resources import default_cables
from mbcdr_pin.report.metrics import summarize
from mbcdr_pin.sim.options import merge_options
from mbcdr_pin.sim.scenarios import run_scenario

#: The controllers that track the reference on a passive limb (the torque modes,
#: ``impedance`` and ``path``, leave the limb to the patient: docs/patient.md).
CONTROLLERS = ("smc-reentry", "smc", "ctc", "pd")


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
        "convergence_counted_s": conv.get("convergence_time_counted_s",
                                          conv["convergence_time_s"]),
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


def _bound(how: str, cables: str | None) -> dict[str, Any] | None:
    """The output of ``min_reentry_time.py`` (module docs), or None."""
    if how == "none":
        return None
    if how != "auto":
        return dict(json.loads(Path(how).read_text(encoding="utf-8")))
    script = Path(__file__).with_name("min_reentry_time.py")
    cmd = [sys.executable, str(script)] + ([] if cables is None else ["--cables", cables])
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode != 0 or not done.stdout.strip():
        print(f"compare_controllers: no bound ({done.stderr.strip().splitlines()[-1:]})",
              file=sys.stderr)
        return None
    return dict(json.loads(done.stdout))


def _markdown(rows: list[dict[str, Any]]) -> str:
    cols = [("controller", "{}"), ("convergence_joint_s", "{:.3f}"),
            ("convergence_winch_s", "{:.3f}"), ("ratio_to_bound", "{:.2f}"),
            ("convergence_counted_s", "{:.3f}"), ("slack_ticks", "{}"),
            ("tension_min_n", "{:.1f}"),
            ("peak_tension_n", "{:.1f}"), ("peak_accel_rad_s2", "{:.0f}"),
            ("nominal_rms_rad", "{:.2e}"), ("mass_mismatch_rms_rad", "{:.2e}"),
            ("disturbance_recovery_s", "{:.3f}"), ("noise_steady_rms_rad", "{:.2e}"),
            ("tick_us_median_nominal", "{:.1f}")]
    head = "| " + " | ".join(c for c, _ in cols) + " |"
    lines = [head, "|" + "---|" * len(cols)]
    for r in rows:
        cells = ["-" if r.get(c) is None else f.format(r[c]) for c, f in cols]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cables", default=None, help="cable file (default: the shipped leg)")
    ap.add_argument("--controllers", default=",".join(CONTROLLERS),
                    help="comma-separated (default: the four that track the reference on "
                    "a passive limb; the torque modes impedance and path leave the limb "
                    "to the patient, docs/patient.md)")
    ap.add_argument("--markdown", metavar="PATH", help="also write the table as Markdown "
                    "(docs/tables/compare_controllers.md is the one the docs show)")
    ap.add_argument("--bound", default="auto", help="auto (run min_reentry_time.py), a "
                    "JSON file it printed, or none")
    args = ap.parse_args(argv)
    robot = CableRobot.from_files(None, args.cables or default_cables())
    rows = [_row(robot, c) for c in args.controllers.split(",")]
    bound = _bound(args.bound, args.cables)
    limit = None if bound is None else bound.get("min_reentry_time_s_default_margin")
    for r in rows:
        r["ratio_to_bound"] = None if limit is None or r["convergence_winch_s"] is None \
            else r["convergence_winch_s"] / limit
    print(json.dumps({"model": str(robot.config.file), "rows": rows,
                      "bound": None if bound is None else {
                          k: bound.get(k) for k in (
                              "min_reentry_time_s", "min_reentry_time_s_default_margin",
                              "default_margin_n", "planner_reentry_s_default_margin",
                              "quintic_reentry_s_default_margin")}}, indent=1))
    if args.markdown:
        from pathlib import Path

        Path(args.markdown).write_text(
            "Written by `python benchmarks/compare_controllers.py --markdown PATH` on "
            f"`{Path(str(robot.config.file)).name}`: convergence from `convergence`, errors "
            "from `nominal` and `mass-mismatch` (the worse of the two runs), recovery from "
            "`disturbance`, the steady-state error from `noise`; the supervisor off."
            + ("" if limit is None else
               f" The time-optimal re-entry at the default controller's tension margin "
               f"({bound['default_margin_n']:g} N, `benchmarks/min_reentry_time.py`) is "
               f"{limit:.4f} s; `ratio_to_bound` is the winch-space convergence over it, "
               "`convergence_counted_s` adds the wall time of the start's plan.")
            + "\n\n" + _markdown(rows) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
