"""``mbcdr workspace``: the wrench-feasible workspace of a layout over two joints.

Writes ``OUT/workspace.png`` (heatmap, feasible boundary, margin contours, the motion's
path) and ``OUT/workspace.csv``. Exit 0 when every sample of the motion is feasible by
the map's rule, 1 when some is not (the map is written all the same), 2 on bad input.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import (
    CheckFailed,
    Command,
    add_robot_args,
    check_output,
    exit_statuses,
    integer,
    load_robot,
    number,
    resolve_task,
)


def _fixes(text: str) -> dict[str, float]:
    out: dict[str, float] = {}
    for part in text.split(","):
        name, eq, value = part.partition("=")
        if not eq or not name.strip():
            raise argparse.ArgumentTypeError(f"expected JOINT=VALUE[,JOINT=VALUE..], got "
                                             f"{text[:40]!r}")
        out[name.strip()] = number()(value.strip())
    return out


def register(command: Command) -> None:
    """Add the command's parser."""
    ws = command(
        "workspace", "the wrench-feasible workspace over two joints: PNG heatmap and CSV",
        description="The static tension margin (tensions within the bounds that hold the "
        "limb against gravity, W T = G(theta)) over a grid of two joints, the others fixed "
        "(--fix) or taken along the motion (the worst over its samples); --dynamic adds the "
        "motion's velocities and accelerations. Writes OUT/workspace.png with the "
        "motion's path on top, and OUT/workspace.csv. Exit 1 when a sample of the motion "
        "is not feasible.", epilog=exit_statuses(
            ok="every sample of the motion is wrench-feasible",
            fails="a sample of the motion is not wrench-feasible (the map is written all "
            "the same)",
            refused="bad input (cable file, URDF, trajectory, --joints, --fix) or an --out "
            "that cannot be written"))
    add_robot_args(ws)
    ws.add_argument("--joints", required=True,
                    help="the two grid joints, comma-separated (for example hip,knee)")
    ws.add_argument("--grid", type=integer(2, 1001), default=61,
                    help="grid points per joint over its limits (default 61)")
    ws.add_argument("--fix", type=_fixes, default={}, action="store",
                    help="fixed joints JOINT=VALUE[,..] [rad or m] (default: every other "
                    "joint along the motion)")
    ws.add_argument("--dynamic", action="store_true",
                    help="the speed-aware map: use the motion's velocities and "
                    "accelerations (U = M qdd + C qd + G, worst over the motion's samples)")
    ws.add_argument("--out", default="out-workspace",
                    help="output directory (default: out-workspace)")
    ws.add_argument("--title", default="", help="a title line for the picture")
    ws.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    out = check_output("--out", args.out, "folder")
    import numpy as np

    from ..analysis.workspace import workspace_map
    from ..plan.reference import build_reference
    from ..viz.workspace_plot import write_workspace_csv, write_workspace_png

    joints = [j.strip() for j in args.joints.split(",")]
    robot = load_robot(args)
    task = resolve_task(robot, args)
    span = task.span
    n = max(2, int(np.ceil(span / 0.01))) if span > 0 else 1
    ref = build_reference(robot, task.trajectory, np.arange(n) * (span / n))
    ws = workspace_map(robot, joints, grid=args.grid, fixed=args.fix, reference=ref,
                       speed=args.dynamic)
    out.mkdir(parents=True, exist_ok=True)
    title = args.title or (f"model {robot.urdf_path.name}, {robot.n_cables} cables of "
                           f"{Path(str(robot.config.file)).name}")
    png = write_workspace_png(ws, out / "workspace.png", title=title,
                              notes=(f"task: {task.kind}",))
    csv_path = write_workspace_csv(ws, out / "workspace.csv")
    print(f"robot:  {robot.urdf_path}")
    print(f"cables: {robot.config.file}")
    print(f"task:   {task.kind} ({task.source})")
    print(f"grid:   {ws.joints[0]} x {ws.joints[1]}, {ws.margin.shape[0]} x "
          f"{ws.margin.shape[1]} points; fixed: "
          + (", ".join(f"{k}={v:g}" for k, v in ws.fixed.items()) or "none")
          + "; along the motion: " + (", ".join(ws.along) or "none")
          + ("; with the motion's speeds" if ws.speed else "; static"))
    print(f"feasible {100 * ws.feasible_fraction:.1f} % of the grid; best margin "
          f"{float(np.max(ws.margin)):.2f} N")
    pm = ws.path_margin
    assert pm is not None
    print(f"motion: {int(np.sum(pm >= 0))}/{pm.size} samples feasible, worst margin "
          f"{float(pm.min()):.2f} N")
    print(f"wrote {png}")
    print(f"wrote {csv_path}")
    if not ws.path_ok:
        k = int(np.argmin(pm))
        raise CheckFailed(f"{int(np.sum(pm < 0))} of {pm.size} samples of the motion are not "
                          f"wrench-feasible, the worst at t = {float(ref.t[k]):.3f} s "
                          f"({float(pm[k]):.2f} N)")
    return 0
