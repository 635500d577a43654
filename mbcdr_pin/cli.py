"""The ``mbcdr`` command line. It calls the layers below and holds no physics.

Bad input (a missing file, an unknown link, a bad number, an infeasible request) prints
one line naming the file, the key and the value, and exits with status 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from . import __version__
from .exceptions import ConfigError, MbcdrError


class _Parser(argparse.ArgumentParser):
    """argparse that prints one line and exits with status 2 on bad arguments."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def _floats(text: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") \
            from exc


def _load_robot(args: argparse.Namespace):
    from .model import CableRobot
    from .resources import default_cables

    return CableRobot.from_files(args.urdf, args.cables or default_cables())


def _reference_for_check(robot, args: argparse.Namespace):
    import numpy as np

    from .trajectory import build_reference, default_trajectory, load_trajectory

    traj = load_trajectory(args.trajectory, robot) if args.trajectory \
        else default_trajectory(robot)
    if args.dt <= 0:
        raise ConfigError("must be > 0", key="--dt", value=args.dt)
    span = traj.period if traj.period is not None else traj.duration
    t = traj.t0 + np.arange(0.0, span, args.dt)
    return build_reference(robot, traj, t, frame=robot.joint_names[-1])


# --------------------------------------------------------------------------------------
_SUMMARY_ROWS = (
    ("convergence_time_s", "convergence time", "s", "{:.4f}"),
    ("rms_error_q_rad", "RMS winch error (after conv.)", "rad", "{:.2e}"),
    ("rms_error_theta_rad", "RMS joint error (after conv.)", "rad", "{:.2e}"),
    ("max_error_theta_rad", "max joint error (after conv.)", "rad", "{:.2e}"),
    ("foot_rms_error_m", "RMS foot error", "m", "{:.2e}"),
    ("tension_min_n", "min tension", "N", "{:.1f}"),
    ("tension_max_n", "max tension", "N", "{:.1f}"),
    ("slack_events", "slack events (T < 1 N)", "ticks", "{}"),
    ("infeasible_ticks", "infeasible QP ticks", "ticks", "{}"),
    ("torque_max_nm", "max |torque|", "N m", "{:.2f}"),
    ("chattering_nm_per_s", "chattering (TV of torque)", "N m/s", "{:.1f}"),
    ("controller_tick_us_median", "controller tick (median)", "us", "{:.1f}"),
    ("realtime_factor", "real-time factor", "x", "{:.1f}"),
)


def _fmt(value: object, spec: str) -> str:
    if value is None:
        return "-"
    try:
        return spec.format(value)
    except (ValueError, TypeError):
        return str(value)


def summary_table(columns: Sequence[tuple[str, dict]]) -> str:
    """The run summary as a small table, one column per run."""
    head = f"{'':32s}" + "".join(f"{label:>16s}" for label, _ in columns)
    lines = [head]
    for key, text, unit, spec in _SUMMARY_ROWS:
        row = f"{text + ' [' + unit + ']':32s}"
        row += "".join(f"{_fmt(summ.get(key), spec):>16s}" for _, summ in columns)
        lines.append(row)
    return "\n".join(lines)


def _gains(args: argparse.Namespace) -> dict | None:
    gains = {k: getattr(args, k) for k in ("lambda", "K", "beta", "phi")
             if getattr(args, k) is not None}
    return {k: (v[0] if len(v) == 1 else v) for k, v in gains.items()} or None


def _cmd_run(args: argparse.Namespace) -> int:
    from .scenarios import run_scenario
    from .simulate import write_outputs

    out = Path(args.out)

    def run(controller: str | None):
        gains = _gains(args) if controller != "pd" else None
        try:
            return run_scenario(args.scenario, cables=args.cables, urdf=args.urdf,
                                trajectory=args.trajectory, duration=args.duration,
                                controller=controller, gains=gains,
                                switching=args.switching, progress=not args.quiet)
        except ConfigError as exc:  # gains come from the command line: name the flag
            if exc.key.startswith("gains."):
                raise ConfigError(exc.reason, key="--" + exc.key[6:], value=exc.value) \
                    from exc
            raise

    runs = run(args.controller)
    kind = str(runs[0].result.meta.get("controller", {}).get("name", args.controller))
    other = "pd" if kind == "smc" else "smc"
    compare = run(other) if args.compare else None
    columns = []
    for i, r in enumerate(runs):
        target = out if len(runs) == 1 else out / r.label
        paths = write_outputs(target, r.result, r.summary)
        columns.append((f"{kind} {r.label}" if len(runs) > 1 else kind, r.summary))
        base = compare[i].result if compare is not None else None
        if compare is not None:
            write_outputs(target / other, compare[i].result, compare[i].summary)
            columns.append((f"{other} {r.label}" if len(runs) > 1 else other,
                            compare[i].summary))
        if not args.no_figures:
            from .viz.plots import write_figures

            write_figures(r.result, target / "figures", compare=base)
        if not args.no_playback:
            from .viz.playback import write_playback_html

            write_playback_html(r.result, target / "playback.html")
        print(f"wrote {paths['npz'].parent}/: result.npz, result.csv, summary.json"
              + ("" if args.no_figures else ", figures/")
              + ("" if args.no_playback else ", playback.html"))
    if len(runs) > 1:
        flat = {f"{r.label}.{k}": v for r in runs for k, v in r.summary.items()}
        out.mkdir(parents=True, exist_ok=True)
        (out / "summary.json").write_text(json.dumps(flat, indent=1) + "\n")
    print(summary_table(columns))
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    from .check import check_reference

    robot = _load_robot(args)
    ref = _reference_for_check(robot, args)
    report = check_reference(robot, ref)
    print(f"robot:  {robot.urdf_path}")
    print(f"cables: {robot.config.file}")
    print(report.table())
    if args.json:
        path = report.to_json(args.json)
        print(f"wrote {path}")
    return 0 if report.ok else 1


def _cmd_patient(args: argparse.Namespace) -> int:
    from .patient import make_patient_urdf

    out = Path(args.output)
    if out.parent and not out.parent.exists():
        raise ConfigError("directory does not exist", key="-o", value=str(out))
    try:
        make_patient_urdf(args.height, args.mass, args.sex, args.side, path=out)
    except ConfigError as exc:  # name the command-line flag
        raise ConfigError(exc.reason, key=f"--{exc.key}" if exc.key else "",
                          value=exc.value) from exc
    print(f"wrote {out} ({args.sex}, {args.height:g} m, {args.mass:g} kg, {args.side} leg)")
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    from .viz.playback import serve

    serve(args.result, port=args.port, loop=not args.once)
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from .sweep import sweep_main

    return sweep_main(args)


# --------------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="mbcdr", description="Multi-body cable-driven robots: model, plan, "
                "control, simulate and show. Bad input exits with status 2.")
    p.add_argument("--version", action="version", version=f"mbcdr-pin {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    def robot_args(sp: argparse.ArgumentParser) -> None:
        sp.add_argument("--urdf", help="URDF of the limb (default: the cables file's robot:)")
        sp.add_argument("--cables", help="cable layout YAML (default: the shipped cables.yaml)")
        sp.add_argument("--trajectory", help="CSV: t + joint angles, or t,x,z,pitch foot path "
                        "(default: the built-in gait cycle)")

    run = sub.add_parser("run", help="the main job: closed loop, writes result, figures, "
                         "playback and summary to --out")
    robot_args(run)
    run.add_argument("--scenario", default="nominal",
                     help="nominal | convergence | mass-mismatch | disturbance | noise "
                     "(default: nominal)")
    run.add_argument("--duration", type=float, help="simulated time [s] (default: the "
                     "scenario's)")
    run.add_argument("--controller", default=None, choices=("smc", "pd"),
                     help="sliding-mode or the PD baseline (default: the cables file's "
                     "controller.type, else smc)")
    run.add_argument("--compare", action="store_true",
                     help="also run the other controller and plot both")
    run.add_argument("--switching", choices=("sat", "sign"),
                     help="SMC switching term: boundary layer sat(s/phi) or sign(s)")
    for name, what in (("lambda", "sliding-surface slope lambda [1/s]"),
                       ("K", "switching gain K [rad/s^2]"),
                       ("beta", "linear reaching gain beta [1/s]"),
                       ("phi", "boundary-layer width phi [rad/s]")):
        run.add_argument(f"--{name}", type=_floats, metavar="V[,V...]",
                         help=f"SMC {what}: one value, or one per winch")
    run.add_argument("--out", default="out", help="output directory (default: out)")
    run.add_argument("--no-playback", action="store_true", help="skip out/playback.html")
    run.add_argument("--no-figures", action="store_true", help="skip out/figures/*.png")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(func=_cmd_run)

    chk = sub.add_parser("check", help="tensionability along a trajectory; exit 0 if "
                         "feasible, 1 if not, 2 on bad input")
    robot_args(chk)
    chk.add_argument("--dt", type=float, default=0.01, help="sample step [s] (default 0.01)")
    chk.add_argument("--json", help="write every sample to this JSON file")
    chk.set_defaults(func=_cmd_check)

    pat = sub.add_parser("patient", help="write a patient-sized leg URDF (de Leva 1996)")
    pat.add_argument("--height", type=float, required=True, help="body height [m], 1.0-2.3")
    pat.add_argument("--mass", type=float, required=True, help="body mass [kg], 20-250")
    pat.add_argument("--sex", required=True, help="female | male")
    pat.add_argument("--side", default="right", help="left | right (default: right)")
    pat.add_argument("-o", "--output", required=True, help="the URDF file to write")
    pat.set_defaults(func=_cmd_patient)

    view = sub.add_parser("view", help="serve the live meshcat viewer on 127.0.0.1 and play "
                          "a result (Ctrl-C to stop)")
    view.add_argument("result", help="a result.npz written by 'mbcdr run'")
    view.add_argument("--port", type=int, help="first port to try (default: meshcat's)")
    view.add_argument("--once", action="store_true", help="play once instead of looping")
    view.set_defaults(func=_cmd_view)

    sw = sub.add_parser("sweep", help="closed loop over a grid of patients, writes "
                        "out/sweep.csv", description="For each patient of the grid: a "
                        "patient URDF, the tensionability check along the default gait, and "
                        "the convergence scenario for one gait cycle, in parallel; one CSV "
                        "row each (feasible, worst margin, peak tension, convergence time, "
                        "RMS joint error, slack events, the problem if any).")
    sw.add_argument("--cables", help="cable layout YAML (default: the shipped cables.yaml)")
    sw.add_argument("--heights", type=_floats, default=None,
                    help="heights [m] (default: 1.50,1.65,1.80,1.95)")
    sw.add_argument("--masses", type=_floats, default=None,
                    help="masses [kg] (default: 45,67,88,110)")
    sw.add_argument("--sexes", default="female,male", help="female, male or both "
                    "(default: female,male)")
    sw.add_argument("--duration", type=float, help="simulated time per patient [s] "
                    "(default: one gait cycle of the convergence scenario)")
    sw.add_argument("--jobs", type=int, help="parallel workers (default: the CPU count)")
    sw.add_argument("--out", default="out", help="output directory (default: out)")
    sw.add_argument("--quiet", action="store_true", help="no progress bar")
    sw.set_defaults(func=_cmd_sweep)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except MbcdrError as exc:
        print(f"mbcdr {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # unwritable output, unreadable input
        name = exc.filename if exc.filename is not None else ""
        print(f"mbcdr {args.command}: error: {name}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
