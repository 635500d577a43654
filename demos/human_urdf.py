"""Any human URDF reduced to its leg: example-robot-data's full-body human.

The full-body model (``human_description/robots/human.urdf``, found through the installed
example-robot-data package) has y up, x forward, and its sagittal joints turn about z.
``urdf/human_left_leg.yaml`` names the left leg's sagittal hip, knee and ankle joints in
``joints:``; every other joint is locked at 0 with ``pinocchio.buildReducedModel``, and
gravity is along -y. The same check, closed loop and playback as for the default leg then
run unchanged.

    python demos/human_urdf.py [--out out/human] [--duration 2.5]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from mbcdr_pin import CableRobot
from mbcdr_pin.check import check_reference
from mbcdr_pin.scenarios import run_scenario
from mbcdr_pin.simulate import write_outputs
from mbcdr_pin.trajectory import build_reference, default_trajectory
from mbcdr_pin.viz import write_figures, write_playback_html

ROOT = Path(__file__).resolve().parents[1]
CABLES = ROOT / "urdf" / "human_left_leg.yaml"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/human", help="output directory")
    ap.add_argument("--duration", type=float, default=None, help="simulated time [s]")
    args = ap.parse_args()

    robot = CableRobot.from_files(None, CABLES)
    print(robot.summary())
    locked = len(robot.locked_ids)
    print(f"full model: {robot.full_model.nq} joints; {locked} locked, "
          f"{robot.n_dof} driven; gravity {robot.model.gravity.linear}")

    traj = default_trajectory(robot)
    report = check_reference(robot, build_reference(robot, traj,
                                                    np.arange(0.0, traj.period, 0.01)))
    print(report.table())

    run = run_scenario("nominal", robot=robot, trajectory=traj,
                       duration=args.duration or traj.period, progress=True)[0]
    out = Path(args.out)
    write_outputs(out, run.result, run.summary)
    write_figures(run.result, out / "figures")
    write_playback_html(run.result, out / "playback.html")
    for key in ("rms_error_theta_rad", "tension_min_n", "tension_max_n", "slack_events",
                "realtime_factor"):
        print(f"{key:24s} {run.summary[key]}")
    print(f"wrote {out}/: result.npz, summary.json, figures/, playback.html")


if __name__ == "__main__":
    main()
