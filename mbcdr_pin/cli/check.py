"""``mbcdr check``: tensionability along the task, cable-limb interference and cable-cable
clearance (exit 0 every check passed, 1 one failed, naming the cause, 2 bad input)."""

from __future__ import annotations

import argparse
import math

from ..exceptions import ConfigError
from .common import (
    CheckFailed,
    Command,
    add_robot_args,
    check_output,
    exit_statuses,
    load_robot,
    number,
    resolve_task,
)

#: ``mbcdr check`` evaluates at most this many samples.
MAX_CHECK_SAMPLES = 100_000


def register(command: Command) -> None:
    """Add the command's parser."""
    chk = command("check", "tensionability, cable-limb interference and cable-cable "
                  "clearance along the task; exit 0 if every check passes, 1 if not, 2 on "
                  "bad input", epilog=exit_statuses(
                      ok="the task is tensionable at every sample, no cable touches the "
                      "limb or another cable",
                      fails="a check fails: not tensionable (a sample with no admissible "
                      "tensions), cable-limb interference, two cables touching, or anchors "
                      "below the floor",
                      refused="bad input (cable file, URDF, trajectory, option) or a --json "
                      "that cannot be written"))
    add_robot_args(chk)
    chk.add_argument("--dt", type=number(1e-4, 10.0, unit="s"), default=0.01,
                     help="sample step [s], in [1e-4, 10] (default 0.01)")
    chk.add_argument("--json", help="write every sample to this JSON file")
    chk.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    import numpy as np

    from ..analysis.speed_limit import check_details
    from ..analysis.tensionability import check_reference
    from ..plan.reference import build_reference

    check_output("--json", args.json, "file")
    robot = load_robot(args)
    task = resolve_task(robot, args)
    span = task.span
    samples = int(math.ceil(span / args.dt)) if span > 0 else 1
    if samples > MAX_CHECK_SAMPLES:
        raise ConfigError(f"{samples} samples over {span:g} s; at most {MAX_CHECK_SAMPLES} "
                          f"(use --dt >= {span / MAX_CHECK_SAMPLES:.3g} s)", key="--dt",
                          value=args.dt)
    t = np.arange(samples) * args.dt
    report = check_reference(robot, build_reference(robot, task.trajectory, t))
    print(f"robot:  {robot.urdf_path}")
    print(f"cables: {robot.config.file}")
    print(f"task:   {task.kind} ({task.source})")
    print(report.table())
    details = check_details(robot, task, report, args.dt)
    print("\n".join(details.lines))
    if args.json:
        path = report.to_json(args.json)
        print(f"wrote {path}")
    if not report.ok:
        causes = report.causes()
        if not report.feasible.all():
            causes[0] += details.cause
        raise CheckFailed("; ".join(causes))
    return 0
