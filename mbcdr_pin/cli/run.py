"""``mbcdr run``: the main job, the closed loop of a scenario, with its checks and outputs."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from .common import (
    CheckFailed,
    Command,
    add_robot_args,
    check_output,
    exit_statuses,
    floats,
    integer,
    load_robot,
    number,
    progress,
    resolve_task,
    summary_table,
)


def _choices(registry: Any) -> str:
    """``name: help; name: help`` of a registry's variants."""
    return "; ".join(f"{v.name}: {v.help}" for v in registry)


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def register(command: Command) -> None:
    """Add the command's parser. The scenarios, controllers, their keys and the faults'
    keys come from their declarations (:mod:`mbcdr_pin.variants`)."""
    from ..variants import CONTROLLERS, FAULTS, SCENARIOS

    run = command("run", "the main job: closed loop, writes the result file (result.h5), "
                  "figures, playback and summary to --out", epilog=exit_statuses(
                      ok="done, and every check of the scenario passed",
                      fails="done and outputs written, but the run fails a check: it "
                      "diverged, had slack or infeasible ticks beyond what the scenario "
                      "allows, a tension above t_max, no convergence where the scenario "
                      "needs it, or a reference that is not tensionable (with --force)",
                      refused="bad input (cable file, URDF, trajectory, option), an --out "
                      "that cannot be written or that another run is writing to, a "
                      "reference that is not tensionable (without --force), an unstable "
                      "plant step, a run too large for the machine, or a URDF that names a "
                      "missing mesh file (unless --no-playback)"))
    add_robot_args(run)
    faults = [s.name for s in SCENARIOS if s.fault is not None]
    run.add_argument("--scenario", default=SCENARIOS.default, choices=SCENARIOS.names(),
                     metavar="NAME",
                     help=f"{' | '.join(s.name for s in SCENARIOS if s.fault is None)}, or a "
                     f"fault: {' | '.join(faults)} (default: {SCENARIOS.default})")
    run.add_argument("--fault-time", type=number(0.0, 86400.0, unit="s"), metavar="S",
                     help="a fault scenario's time [s] (default: the cable file's "
                     "scenarios.<fault>.time, else its preset: docs/safety.md)")
    run.add_argument("--fault-cable", metavar="NAME",
                     help="a fault scenario's cable (winch, encoder, load cell)")
    sizes = "; ".join(f"{f.name}: {f.size.help} ({f.size.shown_default})"
                      for f in FAULTS if f.size is not None)
    run.add_argument("--fault-size", type=float, metavar="V", help=sizes)
    run.add_argument("--no-safety", action="store_true",
                     help="run without the safety supervisor (the cable file's "
                     "safety.enabled: false does the same)")
    run.add_argument("--duration", type=number(0.0, 86400.0, open_lo=True, unit="s"),
                     help="simulated time [s], in (0, 86400] (default: the scenario's)")
    run.add_argument("--controller", default=None, choices=CONTROLLERS.names(),
                     help=f"{_choices(CONTROLLERS)} (default: the cables file's "
                     f"controller.type, else {CONTROLLERS.default})")
    run.add_argument("--compare", action="store_true",
                     help="also run the controller's baseline ("
                     f"{', '.join(f'{c.baseline} for {c.name}' for c in CONTROLLERS)}) "
                     "and plot both")
    run.add_argument("--switching", choices=("sat", "sign"),
                     help="SMC switching term: boundary layer sat(s/phi) or sign(s)")
    for name, key in CONTROLLERS.all_keys().items():
        users = ", ".join(CONTROLLERS.users(name))
        unit = f" [{key.unit}]" if key.unit else ""
        many = key.type == "floats"
        run.add_argument(_flag(name), dest=f"gain_{name}", type=floats if many else number(),
                         metavar="V[,V...]" if many else "V",
                         help=f"{users}: {key.help}{unit}"
                         f"{': one value, or one per winch' if many else ''} (default: "
                         f"{key.shown_default})")
    run.add_argument("--force", action="store_true",
                     help="run even if the reference is not tensionable (then exit 1)")
    run.add_argument("--out", default="out", help="output directory (default: out); an "
                     "earlier run's files there are replaced")
    run.add_argument("--no-playback", action="store_true", help="skip out/playback.html")
    run.add_argument("--no-figures", action="store_true", help="skip out/figures/*.png")
    run.add_argument("--csv", action="store_true",
                     help="also export out/result.csv, one row per tick (the result file "
                     "out/result.h5 holds every array; see --every)")
    run.add_argument("--every", type=integer(1, 10**9), metavar="N",
                     help="the CSV keeps every N-th tick (samples 0, N, 2N, ...; implies "
                     "--csv)")
    run.add_argument("--quiet", action="store_true",
                     help="no progress bar (there is none when stderr is not a terminal)")
    run.set_defaults(func=main)


def gain_args(args: argparse.Namespace) -> dict[str, Any]:
    """The controllers' keys given on the command line (``--lambda``, ``--kp``, ...), by
    their declared names: one number, or a list of one per winch."""
    out: dict[str, Any] = {}
    for k, v in vars(args).items():
        if k.startswith("gain_") and v is not None:
            out[k[5:]] = v[0] if isinstance(v, list) and len(v) == 1 else v
    return out


def main(args: argparse.Namespace) -> int:
    check_output("--out", args.out, "folder", exclusive=True)
    from ..job import Outputs, run_job

    robot = load_robot(args)
    task = resolve_task(robot, args)
    gains = gain_args(args)
    options = {
        "scenario": args.scenario, "controller": args.controller,
        "compare": args.compare or None, "duration": args.duration,
        "switching": args.switching, "force": args.force or None, "gains": gains,
        "safety": False if args.no_safety else None,
        "fault": {"time": args.fault_time, "cable": args.fault_cable, "size": args.fault_size}}
    outputs = Outputs(figures=not args.no_figures, playback=not args.no_playback,
                      csv_every=args.every if args.every is not None else
                      (1 if args.csv else None),
                      argv=getattr(args, "argv", sys.argv[1:]), progress=progress(args))

    def notify(kind: str, text: str) -> None:
        if kind == "note":
            print(f"note: {text}")
        elif not args.quiet:
            print(text)

    job = run_job(robot, options, out=args.out, outputs=outputs, task=task, notify=notify)
    print(f"wrote {job.out}/ ({len(job.files)} files and manifest.json, which lists them)")
    print(summary_table(list(job.summaries.items())))
    if job.failures:
        raise CheckFailed("; ".join(job.failures))
    return 0
