"""Any human URDF reduced to its leg: example-robot-data's full-body human.

The full-body model (``human_description/robots/human.urdf``, found through the installed
example-robot-data package) has y up, x forward, and its sagittal joints turn about z.
``urdf/human_left_leg.yaml`` names the left leg's sagittal hip, knee and ankle joints in
``joints:``; every other joint is locked at 0 with ``pinocchio.buildReducedModel``, and
gravity is along -y. Its ``task:``, ``floor:``, ``end_effector:`` and ``roles:`` sections
are the leg's, so the same check, closed loop and playback as for the default leg then
run unchanged.

    python demos/human_urdf.py [--out out-human] [--duration 2.5]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from mbcdr_pin import CableRobot
from mbcdr_pin.analysis.tensionability import check_reference
from mbcdr_pin.plan.reference import build_reference
from mbcdr_pin.plan.task import task_trajectory
from mbcdr_pin.report.metrics import failed_checks, summarize
from mbcdr_pin.report.outputs import write_outputs
from mbcdr_pin.sim.options import merge_options
from mbcdr_pin.sim.scenarios import run_scenario
from mbcdr_pin.viz.plots import write_figures
from mbcdr_pin.viz.static_html import write_playback_html

ROOT = Path(__file__).resolve().parents[1]
CABLES = ROOT / "urdf" / "human_left_leg.yaml"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out-human", help="output directory")
    ap.add_argument("--duration", type=float, default=None,
                    help="simulated time [s] (default: one task period)")
    args = ap.parse_args()

    robot = CableRobot.from_files(None, CABLES)
    print(robot.summary())
    locked = len(robot.locked_ids)
    print(f"full model: {robot.full_model.nq} joints; {locked} locked, "
          f"{robot.n_dof} driven; gravity {robot.model.gravity.linear}")

    task = task_trajectory(robot)  # the cable file's task: (the gait)
    print(f"task: {task.kind} ({task.source})")
    report = check_reference(robot, build_reference(robot, task.trajectory,
                                                    np.arange(0.0, task.span, 0.01)))
    print(report.table())

    options = merge_options(robot, "nominal", {"duration": args.duration or task.span,
                                               "progress": True})
    (run,) = run_scenario(robot, options, task=task)
    summary = summarize(run.result)
    summary["checks_failed"] = failed_checks(summary, run.checks)
    out = Path(args.out)
    write_outputs(out, run.result, summary, csv_every=1)
    write_figures(run.result, out / "figures")
    write_playback_html(run.result, out / "playback.html", robot=robot)
    for key in ("rms_error_theta_rad", "ee_rms_error_m", "tension_min_n", "tension_max_n",
                "slack_events", "realtime_factor", "checks_failed"):
        print(f"{key:24s} {summary.get(key)}")
    print(f"wrote {out}/: result.h5, result.csv, summary.json, figures/, playback.html")


if __name__ == "__main__":
    main()
