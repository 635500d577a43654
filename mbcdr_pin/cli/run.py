"""``mbcdr run``: the main job, the closed loop of a scenario, with its checks and outputs."""

from __future__ import annotations

import argparse
import sys

from .common import (
    CheckFailed,
    Command,
    add_robot_args,
    floats,
    integer,
    load_robot,
    number,
    progress,
    resolve_task,
    summary_table,
)


def register(command: Command) -> None:
    """Add the command's parser."""
    run = command("run", "the main job: closed loop, writes the result file (result.h5), "
                  "figures, playback and summary to --out")
    add_robot_args(run)
    run.add_argument("--scenario", default="nominal",
                     help="nominal | convergence | mass-mismatch | disturbance | noise, or "
                     "a fault: cable-break | encoder-freeze | encoder-glitch | "
                     "load-cell-bias | motor-loss | e-stop | overspeed (default: nominal)")
    run.add_argument("--fault-time", type=number(0.0, 86400.0, unit="s"), metavar="S",
                     help="a fault scenario's time [s] (default: the cable file's "
                     "scenarios.<fault>.time, else its preset, see the README)")
    run.add_argument("--fault-cable", metavar="NAME",
                     help="a fault scenario's cable (winch, encoder, load cell)")
    run.add_argument("--fault-size", type=float, metavar="V",
                     help="encoder-glitch: the jump [rad] (0.05); load-cell-bias: the bias "
                     "[N] (30); overspeed: the speed factor (1.6)")
    run.add_argument("--no-safety", action="store_true",
                     help="run without the safety supervisor (the cable file's "
                     "safety.enabled: false does the same)")
    run.add_argument("--duration", type=number(0.0, 86400.0, open_lo=True, unit="s"),
                     help="simulated time [s], in (0, 86400] (default: the scenario's)")
    run.add_argument("--controller", default=None,
                     choices=("smc-reentry", "smc", "ctc", "pd"),
                     help="smc-reentry: the paper's SMC with the estimate, load cells, "
                     "joint feedback and a planned re-entry; smc: the paper's SMC as "
                     "published (corrected); ctc: computed torque through the tension QP; "
                     "pd: the PD baseline (default: the cables file's controller.type, "
                     "else smc-reentry)")
    run.add_argument("--compare", action="store_true",
                     help="also run the controller's baseline (smc for smc-reentry, pd "
                     "for smc, smc-reentry for ctc, smc for pd) and plot both")
    run.add_argument("--switching", choices=("sat", "sign"),
                     help="SMC switching term: boundary layer sat(s/phi) or sign(s)")
    for name, what in (("lambda", "SMC sliding-surface slope lambda [1/s]"),
                       ("K", "SMC switching gain K [rad/s^2]"),
                       ("beta", "SMC linear reaching gain beta [1/s]"),
                       ("phi", "SMC boundary-layer width phi [rad/s]"),
                       ("kp", "PD stiffness kp [N m/rad]"),
                       ("kd", "PD damping kd [N m s/rad]")):
        run.add_argument(f"--{name}", type=floats, metavar="V[,V...]",
                         help=f"{what}: one value, or one per winch (default: the model's "
                         "rule, see the README)")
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


def main(args: argparse.Namespace) -> int:
    from ..job import Outputs, run_job

    robot = load_robot(args)
    task = resolve_task(robot, args)
    gains = {k: (v[0] if len(v) == 1 else v) for k in ("lambda", "K", "beta", "phi", "kp",
                                                       "kd")
             if (v := getattr(args, k)) is not None}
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
    print(f"wrote {job.out}/ ({len(job.files)} files, listed in manifest.json)")
    print(summary_table(list(job.summaries.items())))
    if job.failures:
        raise CheckFailed("; ".join(job.failures))
    return 0
