"""``mbcdr design``: a cable layout for one patient (or model) and one motion, in a frame.

Exit 0 with the margin when a layout meets every constraint of the frame and passes the
check; 1 ("no feasible layout in this frame", the best margin and the binding
constraint) when none does, the best one written all the same; 2 on bad input.
With ``--fault-tolerant`` the search also asks every single cable's loss to leave a
layout that holds the task, and the layout found is verified by the table of ``mbcdr
faults``: exit 0 only when every fault is safe, 1 naming the worst; 2 when m − n < 2.
"""

from __future__ import annotations

import argparse
import sys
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
    progress,
    resolve_task,
)


def register(command: Command) -> None:
    """Add the command's parser."""
    des = command(
        "design", "a cable layout for this patient and motion: the largest worst-case "
        "tension margin within a frame; exit 0 if feasible, 1 if not",
        description="Search the frame (--frame; default: the base layout's search space) "
        "for the anchors and attachments with the largest worst-case tension margin over "
        "the motion, with no cable-limb interference, no cable-cable crossing, anchors on "
        "their rails and above the floor (where floor: is set) and a condition-number "
        "limit (SciPy's differential evolution, seeded). Writes a cable file (the base "
        "file's sections kept) with a header saying how it was found, then checks it as "
        "mbcdr check does. With --fault-tolerant, as many cables as the base cable file "
        "has (at least n + 2 for n joints): every cable removed in turn, the others must "
        "still hold the task's joint torques and the limb's weight at rest with a margin "
        "(the supervisor's test for a hold), the smaller of that single-fault margin and "
        "the worst-case margin is maximised, and the layout found is verified by the "
        "single-fault table of mbcdr faults (every cable's break and every winch's motor "
        "loss, judged by the same definition of safe).", epilog=exit_statuses(
            ok="a layout meets every constraint of the frame and passes the check (with "
            "--fault-tolerant: and every single fault of the table is safe)",
            fails="no feasible layout in this frame (the best one is written all the "
            "same), or with --fault-tolerant a fault of the table is not safe (the worst "
            "is named)",
            refused="bad input (cable file, URDF, trajectory, frame, option), an -o that "
            "cannot be written, or --fault-tolerant with fewer than n + 2 cables or the "
            "supervisor off"))
    add_robot_args(des)
    des.add_argument("--frame", help="frame.yaml: anchor rails, attachment ranges, fixed "
                     "items, clearances (default: the base layout's search space; "
                     "docs/layout_design.md)")
    des.add_argument("-o", "--output", required=True, help="the cable file to write")
    des.add_argument("--seed", type=integer(0, 2**32 - 1), default=0,
                     help="the optimiser's seed (default 0)")
    des.add_argument("--time-limit", type=number(0.0, 86400.0, open_lo=True, unit="s"),
                     default=60.0, help="stop the search after this wall time [s] "
                     "(default 60)")
    des.add_argument("--samples", type=integer(4, 10_000), default=50,
                     help="samples of the motion the search evaluates (default 50; the "
                     "result is checked every 0.01 s, and searched again over both if it "
                     "fails there)")
    des.add_argument("--generations", type=integer(1, 1_000_000), default=None,
                     help="stop after this many generations (default: at convergence or "
                     "the time limit); the search is the same on any machine when it "
                     "stops here")
    des.add_argument("--popsize", type=integer(4, 1000), default=10,
                     help="population per parameter (default 10)")
    des.add_argument("--workers", type=integer(1, 256), default=1,
                     help="processes sharing each generation (default 1: vectorised in "
                     "this process)")
    des.add_argument("--from-scratch", action="store_true",
                     help="do not seed the search with the base layout")
    des.add_argument("--fault-tolerant", action="store_true",
                     help="design for every single fault (any one cable lost, the others "
                     "still produce the task's torques and hold the limb at rest) and verify "
                     "by mbcdr faults' table; needs n + 2 cables or more in the base cable "
                     "file")
    des.add_argument("--fault-moments", type=integer(1, 1000), default=None,
                     help="with --fault-tolerant: fault moments of the verifying table "
                     "(default 20, as mbcdr faults)")
    des.add_argument("--jobs", type=integer(1, 64), default=1,
                     help="with --fault-tolerant: worker processes of the verifying table "
                     "(default 1; the table is the same for any)")
    des.add_argument("--quiet", action="store_true", help="no progress lines (there are "
                     "none when stderr is not a terminal)")
    des.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    out = check_output("-o", args.output, "file")
    from ..analysis.design import SearchSettings
    from ..config.frame import load_frame
    from ..studies.layout_design import (
        FaultVerification,
        design_file,
        refuse_fault_tolerant,
        summary_lines,
    )

    if not args.fault_tolerant and (args.fault_moments is not None or args.jobs != 1):
        from ..exceptions import ConfigError

        raise ConfigError("--fault-moments and --jobs verify a --fault-tolerant design; "
                          "add --fault-tolerant", key="--fault-tolerant", value=False)
    frame = load_frame(args.frame) if args.frame else None
    robot = load_robot(args)
    verify = None
    if args.fault_tolerant:
        from ..exceptions import RefusedError
        from ..studies.fault_table import DEFAULT_MOMENTS

        why = refuse_fault_tolerant(robot)
        if why is not None:
            raise RefusedError(why)
        verify = FaultVerification(moments=args.fault_moments or DEFAULT_MOMENTS,
                                   jobs=args.jobs)
    task = resolve_task(robot, args)
    print(f"robot:  {robot.urdf_path}")
    print(f"cables: {robot.config.file} (the base layout)")
    print(f"task:   {task.kind} ({task.source})")

    def report(gen: int, margin: float, feasible: bool) -> None:
        if gen % 25 == 0:
            state = f"best margin {margin:.2f} N" if feasible else "no feasible candidate yet"
            print(f"  generation {gen}: {state}", file=sys.stderr, flush=True)

    outcome = design_file(robot, task, out, frame=frame,
                          trajectory=Path(args.trajectory).resolve() if args.trajectory
                          else None, samples=args.samples, search=SearchSettings(
                              seed=args.seed, time_limit=args.time_limit,
                              **({} if args.generations is None
                                 else {"maxiter": args.generations}),
                              popsize=args.popsize, workers=args.workers,
                              start=not args.from_scratch,
                              progress=report if progress(args) else None),
                          fault_tolerant=verify)
    for line in outcome.header[2:]:
        print(line)
    print("\n".join(summary_lines(outcome)))
    print(outcome.report.table())
    if outcome.faults is not None:
        print("\n".join(outcome.faults.lines()))
    print(f"wrote {outcome.path}")
    if not outcome.feasible:
        raise CheckFailed(outcome.message)
    if outcome.faults is not None:
        print(f"layout: FAULT-TOLERANT, worst-case tension margin {outcome.margin:.2f} N, "
              f"single-fault margin {outcome.result.fault_margin:.2f} N; "
              f"{outcome.faults.verdict()}")
        return 0
    print(f"layout: FEASIBLE, worst-case tension margin {outcome.margin:.2f} N")
    return 0
