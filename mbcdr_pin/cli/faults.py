"""``mbcdr faults``: every single fault along the task, simulated with the supervisor on
and judged from the logged arrays (:mod:`mbcdr_pin.studies.fault_table`); exit 0 when
every fault is safe, 1 otherwise (naming the worst), 2 on bad input.

It is a command of its own, not a flag of ``mbcdr check``: ``check`` evaluates the task's
geometry and tensions in seconds without a simulation, while the fault table runs one
closed loop per fault (minutes) and has options of its own (moments, kinds, workers).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .common import CheckFailed, Command, check_output, exit_statuses, floats, integer


def register(command: Command) -> None:
    """Add the command's parser."""
    from ..studies.fault_table import DEFAULT_KINDS, DEFAULT_MOMENTS

    sp = command(
        "faults", "every cable's break and every winch's motor loss along the task, with "
        "the supervisor on; exit 0 if every fault is safe, 1 if not",
        description="Simulate each single fault (a cable breaks, a winch's motor is lost) "
        "at moments spread over the task, with the supervisor on, and judge each run from "
        "its logged arrays: detection time, time to rest, excursion beyond the URDF "
        "limits, peak tension, peak joint speed. Safe: detected within 5 ms, every joint "
        "slower than 0.05 rad/s from 1 s after the fault on, no joint more than 0.05 "
        "beyond its limits, no cable above t_max.",
        epilog=exit_statuses(
            ok="every fault is safe",
            fails="a fault is not safe (the worst is named)",
            refused="bad input (cable file, URDF, option) or a --json/--csv that cannot "
            "be written"))
    sp.add_argument("--urdf", help="URDF of the robot (default: the cables file's robot:)")
    sp.add_argument("--cables", help="cable layout YAML (default: the shipped cables.yaml)")
    sp.add_argument("--moments", type=integer(1, 1000), default=DEFAULT_MOMENTS,
                    help=f"fault moments over the task (default {DEFAULT_MOMENTS})")
    sp.add_argument("--times", type=floats, metavar="T1,T2,...",
                    help="fault times [s] instead of --moments")
    sp.add_argument("--kind", action="append", choices=DEFAULT_KINDS,
                    help="a fault kind (repeatable; default: both)")
    sp.add_argument("--cable", action="append", help="a cable (winch) to fail (repeatable; "
                    "default: every one)")
    sp.add_argument("--jobs", type=integer(1, 64), default=2,
                    help="worker processes (default 2); the table is the same for any")
    sp.add_argument("--json", help="write the table to this JSON file")
    sp.add_argument("--csv", help="write the table to this CSV file")
    sp.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from ..studies import fault_table as ft
    from .common import load_robot

    check_output("--json", args.json, "file")
    check_output("--csv", args.csv, "file")
    if args.times is not None and any(t < 0 for t in args.times):
        from ..exceptions import ConfigError

        raise ConfigError("fault times must be >= 0 [s]", key="--times", value=args.times)
    robot = load_robot(args)
    table = ft.fault_table(robot, moments=args.moments,
                           kinds=tuple(args.kind or ft.DEFAULT_KINDS), cables=args.cable,
                           times=args.times, jobs=args.jobs, targets=ft.SafeTargets())
    print(f"robot:  {robot.urdf_path}")
    print(f"cables: {robot.config.file}")
    print("\n".join(table.lines()))
    if args.json:
        Path(args.json).write_text(json.dumps(table.as_dict(), indent=1) + "\n")
        print(f"wrote {args.json}")
    if args.csv:
        print(f"wrote {table.to_csv(args.csv)}")
    if not table.all_safe:
        raise CheckFailed(table.verdict())
    print(table.verdict())
    return 0
