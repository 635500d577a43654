"""``mbcdr run``: the main job, the closed loop of a scenario, with its checks and outputs."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from ..exceptions import RefusedError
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


def register(command: Command) -> None:
    """Add the command's parser."""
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
    check_output("--out", args.out, "folder", exclusive=True)
    import numpy as np

    from ..config.sections import BASELINE
    from ..report.metrics import failed_checks, summarize
    from ..report.outputs import RESULT_FILE, OutputDir, write_outputs
    from ..report.provenance import provenance
    from ..sim.options import merge_options
    from ..sim.preflight import preflight
    from ..sim.scenarios import resolve_scenario, run_scenario

    robot = load_robot(args)
    if not args.no_playback:
        from ..config.resources import package_dirs
        from ..model.urdf_check import missing_meshes

        missing = missing_meshes(robot.urdf_path, package_dirs())
        if missing:
            raise RefusedError(f"{robot.urdf_path}: mesh file {missing[0]} is missing"
                               f"{f' (and {len(missing) - 1} more)' if len(missing) > 1 else ''}"
                               ": the playback cannot draw the robot; fix the path or add "
                               "--no-playback")
    task = resolve_task(robot, args)
    gains = {k: (v[0] if len(v) == 1 else v) for k in ("lambda", "K", "beta", "phi", "kp",
                                                       "kd")
             if (v := getattr(args, k)) is not None}
    options = merge_options(robot, args.scenario, {
        "controller": args.controller, "compare": args.compare or None,
        "duration": args.duration, "switching": args.switching, "force": args.force or None,
        "progress": progress(args), "gains": gains, "safety": False if args.no_safety else None,
        "fault": {"time": args.fault_time, "cable": args.fault_cable, "size": args.fault_size}})
    pre = preflight(robot, options, task, streamed=True, out_dir=args.out)
    if pre.refusals:
        raise RefusedError("; ".join(pre.refusals))
    for note in pre.notes:
        print(f"note: {note}")
    options = pre.options or options
    if not args.quiet:
        print(f"run: {options.scenario}, {options.controller}"
              f"{f' and {BASELINE[options.controller]}' if options.compare else ''}, "
              f"estimated {pre.memory_bytes / 2**20:.0f} MB and about {pre.seconds:.0f} s "
              "of simulation")
    out = OutputDir(args.out).prepare()
    single = len(resolve_scenario(options.scenario).mass_factors) == 1
    csv_every = args.every if args.every is not None else (1 if args.csv else None)

    def folder(label: str) -> Path:
        """A run's folder: --out itself, or its label's (one folder per plant)."""
        return out.path if single else out.path / label

    # the figures' workers are forked now: they import Matplotlib on the CPU that the
    # simulation leaves idle, and draw from the result files while the run writes its
    # other outputs (viz/figure_pool.py)
    figures = None
    if not args.no_figures:
        from ..viz.figure_pool import WarmWorkers

        figures = WarmWorkers("mbcdr_pin.viz.plots:warm_up", "mbcdr_pin.viz.plots:figure_jobs")
    submitted = False
    try:
        # every run streams its ticks to its result file as it goes (constant memory)
        other = BASELINE[options.controller]
        with np.errstate(all="ignore"):  # divergence is detected and reported, not warned
            runs = run_scenario(robot, options, task=task,
                                record_to=lambda label: folder(label) / RESULT_FILE)
            compare = run_scenario(
                robot, options, task=task, controller=other,
                record_to=lambda label: folder(label) / other / RESULT_FILE) \
                if options.compare else None
        if figures is not None:
            figures.submit([(str(folder(r.label) / RESULT_FILE),
                             str(folder(r.label) / "figures"),
                             str(folder(r.label) / other / RESULT_FILE) if compare else None)
                            for r in runs])
            submitted = True
        columns = []
        failures: list[str] = []
        flat: dict[str, Any] = {}
        for i, r in enumerate(runs):
            target = folder(r.label)
            pairs = [(options.controller, r)] + ([(other, compare[i])] if compare else [])
            for name, run in pairs:
                summary = summarize(run.result)
                summary["checks_failed"] = [*pre.forced, *failed_checks(summary, run.checks)]
                where = target if name == options.controller else target / name
                label = f"{name} {r.label}" if len(runs) > 1 else name
                failures += [f"{label}: {f}" for f in summary["checks_failed"]]
                out.add(write_outputs(where, run.result, {
                    **summary, "provenance": provenance(run.result, getattr(
                        args, "argv", sys.argv[1:]))}, csv_every=csv_every).values())
                columns.append((label, summary))
                flat.update({f"{label}.{k}": v for k, v in summary.items()} if len(runs) > 1 or
                            compare else {})
            if not args.no_playback:
                from ..viz.static_html import write_playback_html

                out.add(write_playback_html(r.result, target / "playback.html",
                                            robot=robot))
    finally:  # the workers always finish: no half-written figure is left behind
        if figures is not None:
            if submitted:
                from ..viz.figure_pool import figures_written

                out.add(figures_written(*figures.wait()))
            else:
                figures.close()
    if len(runs) > 1:
        from ..files import atomic_write_text

        out.add(atomic_write_text(out.path / "summary_all.json",
                                  json.dumps(flat, indent=1) + "\n"))
    out.finish({"command": sys.argv[1:], "failures": failures})
    print(f"wrote {out.path}/ ({len(out.files)} files, listed in manifest.json)")
    print(summary_table(columns))
    if failures:
        raise CheckFailed("; ".join(failures))
    return 0
