"""The ``mbcdr`` command line. It calls the layers below and holds no physics.

Every command follows one exit-status policy (:data:`EXIT_STATUS`, also in ``--help``
and the README). A non-zero status prints one line on stderr that names the cause: the
file, key and value, or the time, cable and figure. Nothing heavy is imported before a
command needs it: ``mbcdr --help`` loads none of Pinocchio, SciPy, Matplotlib, meshcat or
yourdfpy, and ``mbcdr patient`` only yourdfpy (which writes the URDF, and brings SciPy
through trimesh); ``benchmarks/bench_startup.py`` measures both.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from . import __version__
from .exceptions import ConfigError, MbcdrError, RefusedError

EXIT_STATUS = """exit status:
  0    done, and every check passed
  1    done and outputs written, but the result fails a check (check: not
       tensionable; run: diverged, slack or infeasible ticks beyond what the scenario
       allows, a tension above t_max, or no convergence where the scenario needs it)
  2    bad input or a refused request, decided before the work starts
  3    an internal error (a bug): please report it
  130  interrupted
A non-zero status prints one line naming the cause."""


class _Parser(argparse.ArgumentParser):
    """argparse that prints one line and exits with status 2 on bad arguments."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


class CheckFailed(Exception):
    """The work was done and written, but the result fails a check (exit status 1)."""


# --------------------------------------------------------------------------------------
# Argument types: finite numbers within documented ranges
# --------------------------------------------------------------------------------------
def _number(lo: float | None = None, hi: float | None = None, *, open_lo: bool = False,
            unit: str = "") -> Callable[[str], float]:
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text[:40]!r}") from None
        u = f" {unit}" if unit else ""
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"expected a finite number, got {text[:40]!r}")
        if lo is not None and (v <= lo if open_lo else v < lo):
            raise argparse.ArgumentTypeError(f"must be {'>' if open_lo else '>='} {lo:g}{u}, "
                                             f"got {text[:40]}")
        if hi is not None and v > hi:
            raise argparse.ArgumentTypeError(f"must be <= {hi:g}{u}, got {text[:40]}")
        return v
    return parse


def _integer(lo: int, hi: int) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text[:40]!r}") \
                from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"must be within [{lo}, {hi}], got {v}")
        return v
    return parse


def _floats(text: str) -> list[float]:
    """Comma-separated finite numbers, at least one."""
    vals = []
    for part in text.split(","):
        if not part.strip():
            raise argparse.ArgumentTypeError(f"expected comma-separated numbers with no empty "
                                             f"item, got {text[:40]!r}")
        vals.append(_number()(part.strip()))
    return vals


# --------------------------------------------------------------------------------------
def _progress(args: argparse.Namespace) -> bool:
    """A progress bar only for a person at a terminal (never in a log or a pipe)."""
    return not args.quiet and sys.stderr.isatty()


def _load_robot(args: argparse.Namespace) -> Any:
    from .config.resources import default_cables
    from .model.robot import CableRobot

    return CableRobot.from_files(args.urdf, args.cables or default_cables())


def _task(robot: Any, args: argparse.Namespace) -> Any:
    from .plan.task import task_trajectory

    task = task_trajectory(robot, args.trajectory)
    for note in task.notes:
        print(f"note: {note}")
    return task


_SUMMARY_ROWS = (
    ("convergence_time_s", "convergence time (winch)", "s", "{:.4f}"),
    ("convergence_time_joint_s", "convergence time (joint)", "s", "{:.4f}"),
    ("rms_error_q_rad", "RMS winch error (after conv.)", "rad", "{:.2e}"),
    ("rms_error_theta_rad", "RMS joint error (after conv.)", "rad", "{:.2e}"),
    ("max_error_theta_rad", "max joint error (after conv.)", "rad", "{:.2e}"),
    ("ee_rms_error_m", "RMS end-effector error", "m", "{:.2e}"),
    ("tension_min_n", "min tension", "N", "{:.1f}"),
    ("tension_max_n", "max tension", "N", "{:.1f}"),
    ("slack_events", "slack events (T < 1 N)", "ticks", "{}"),
    ("infeasible_ticks", "infeasible QP ticks", "ticks", "{}"),
    ("torque_max_nm", "max |torque|", "N m", "{:.2f}"),
    ("chattering_nm_per_s", "chattering (TV of torque)", "N m/s", "{:.1f}"),
    ("controller_tick_us_median", "controller tick (median)", "us", "{:.1f}"),
    ("realtime_factor", "real-time factor", "x", "{:.1f}"),
    ("diverged", "diverged", "", "{}"),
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
        if not any(key in summ for _, summ in columns):
            continue
        row = f"{text + (' [' + unit + ']' if unit else ''):32s}"
        row += "".join(f"{_fmt(summ.get(key), spec):>16s}" for _, summ in columns)
        lines.append(row)
    return "\n".join(lines)


# --------------------------------------------------------------------------------------
def _cmd_run(args: argparse.Namespace) -> int:
    import numpy as np

    from .report.metrics import failed_checks, summarize
    from .report.outputs import OutputDir, write_outputs
    from .sim.options import merge_options
    from .sim.preflight import preflight
    from .sim.scenarios import run_scenario

    robot = _load_robot(args)
    if not args.no_playback:
        from .config.resources import package_dirs
        from .model.urdf_check import missing_meshes

        missing = missing_meshes(robot.urdf_path, package_dirs())
        if missing:
            raise RefusedError(f"{robot.urdf_path}: mesh file {missing[0]} is missing"
                               f"{f' (and {len(missing) - 1} more)' if len(missing) > 1 else ''}"
                               ": the playback cannot draw the robot; fix the path or add "
                               "--no-playback")
    task = _task(robot, args)
    gains = {k: (v[0] if len(v) == 1 else v) for k in ("lambda", "K", "beta", "phi", "kp",
                                                       "kd")
             if (v := getattr(args, k)) is not None}
    options = merge_options(robot, args.scenario, {
        "controller": args.controller, "compare": args.compare or None,
        "duration": args.duration, "switching": args.switching, "force": args.force or None,
        "progress": _progress(args), "gains": gains})
    pre = preflight(robot, options, task)
    if pre.refusals:
        raise RefusedError("; ".join(pre.refusals))
    for note in pre.notes:
        print(f"note: {note}")
    options = pre.options or options
    if not args.quiet:
        print(f"run: {options.scenario}, {options.controller}"
              f"{' and the other controller' if options.compare else ''}, "
              f"estimated {pre.memory_bytes / 2**20:.0f} MB and about {pre.seconds:.0f} s "
              "of simulation")
    out = OutputDir(args.out).prepare()
    with np.errstate(all="ignore"):  # divergence is detected and reported, not warned
        runs = run_scenario(robot, options, task=task)
        other = "pd" if options.controller == "smc" else "smc"
        compare = run_scenario(robot, options, task=task, controller=other) \
            if options.compare else None
    columns = []
    failures: list[str] = []
    flat: dict[str, Any] = {}
    for i, r in enumerate(runs):
        target = out.path if len(runs) == 1 else out.path / r.label
        pairs = [(options.controller, r)] + ([(other, compare[i])] if compare else [])
        for name, run in pairs:
            summary = summarize(run.result)
            summary["checks_failed"] = [*pre.forced, *failed_checks(summary, run.checks)]
            where = target if name == options.controller else target / name
            label = f"{name} {r.label}" if len(runs) > 1 else name
            failures += [f"{label}: {f}" for f in summary["checks_failed"]]
            out.add(write_outputs(where, run.result, summary).values())
            columns.append((label, summary))
            flat.update({f"{label}.{k}": v for k, v in summary.items()} if len(runs) > 1 or
                        compare else {})
        if not args.no_figures:
            from .viz.plots import write_figures

            out.add(write_figures(r.result, target / "figures",
                                  compare=compare[i].result if compare else None))
        if not args.no_playback:
            from .viz.static_html import write_playback_html

            out.add(write_playback_html(r.result, target / "playback.html", robot=robot))
    if len(runs) > 1:
        from .files import atomic_write_text

        out.add(atomic_write_text(out.path / "summary_all.json",
                                  json.dumps(flat, indent=1) + "\n"))
    out.finish({"command": sys.argv[1:], "failures": failures})
    print(f"wrote {out.path}/ ({len(out.files)} files, listed in manifest.json)")
    print(summary_table(columns))
    if failures:
        raise CheckFailed("; ".join(failures))
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    import numpy as np

    from .analysis.tensionability import check_reference
    from .plan.reference import build_reference

    robot = _load_robot(args)
    task = _task(robot, args)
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
    if args.json:
        path = report.to_json(args.json)
        print(f"wrote {path}")
    if not report.ok:
        s = report.summary()
        raise CheckFailed(f"not tensionable: {s['feasible_samples']}/{s['samples']} samples "
                          f"feasible, worst margin {s['worst_margin_n']:.2f} N at t = "
                          f"{s['worst_t_s']:.3f} s" +
                          (f", cable-limb interference in {s['interference_samples']} samples"
                           if s["interference_samples"] else "") +
                          (f", anchors below the floor: {', '.join(report.below_floor)}"
                           if report.below_floor else ""))
    return 0


#: ``mbcdr check`` evaluates at most this many samples.
MAX_CHECK_SAMPLES = 100_000


def _cmd_patient(args: argparse.Namespace) -> int:
    from .model.patient import make_patient_urdf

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
    from .viz.live import serve

    serve(args.result, port=args.port, loop=not args.once)
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from .model.anthropometry import SEXES, check_subject
    from .studies.patient_sweep import (
        DEFAULT_HEIGHTS,
        DEFAULT_MASSES,
        SweepCSV,
        patient_grid,
        summarize_rows,
        sweep,
    )

    heights = args.heights or DEFAULT_HEIGHTS
    masses = args.masses or DEFAULT_MASSES
    sexes_arg = [s.strip() for s in args.sexes.split(",")]
    if "both" in sexes_arg:
        sexes_arg = [s for s in sexes_arg if s != "both"] + list(SEXES)
    if not sexes_arg or any(not s for s in sexes_arg):
        raise ConfigError("expected female, male or both, comma-separated", key="--sexes",
                          value=args.sexes)
    sexes = tuple(dict.fromkeys(sexes_arg))
    for flag, values, key in (("--heights", heights, "height"), ("--masses", masses, "mass"),
                              ("--sexes", sexes, "sex")):
        for v in values:
            try:
                check_subject(v if key == "height" else 1.7, v if key == "mass" else 70.0,
                              v if key == "sex" else "male")
            except ConfigError as exc:
                raise ConfigError(exc.reason, key=flag, value=exc.value) from exc
    grid = patient_grid(heights, masses, sexes)
    csv_file = SweepCSV(Path(args.out) / "sweep.csv", resume=args.resume)
    done = csv_file.done()
    todo = [p for p in grid if p.key not in done]
    if args.resume and len(todo) < len(grid):
        print(f"resume: {len(grid) - len(todo)} patients already in {csv_file.path}, "
              f"{len(todo)} to run")
    try:
        sweep(todo, cables=args.cables, duration=args.duration, jobs=args.jobs,
              progress=_progress(args), on_row=csv_file.append)
    except KeyboardInterrupt:
        csv_file.close()
        raise
    path = csv_file.close(order=grid)
    rows = csv_file.rows
    s = summarize_rows(rows)
    print(f"wrote {path}: {s['patients']} patients, {s['tensionable']} tensionable with this "
          f"layout, {s['feasible']} pass the layout check, {s['passed']} pass every check, "
          f"worst margin {s['worst_margin_n']} N")
    failing = [r for r in rows if r["passed"] not in (True, "True")]
    for r in failing:
        print(f"  {r['sex']:6s} {float(r['height_m']):.2f} m {float(r['mass_kg']):5.1f} kg: "
              f"{r['error']}")
    if failing:
        r = failing[0]
        raise CheckFailed(f"{len(failing)} of {len(rows)} patients fail a check (first: "
                          f"{r['sex']} {r['height_m']} m {r['mass_kg']} kg: "
                          f"{str(r['error'])[:120]})")
    return 0


# --------------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="mbcdr", description="Multi-body cable-driven robots: model, plan, "
                "control, simulate and show.", epilog=EXIT_STATUS,
                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"mbcdr-pin {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    def command(name: str, help_text: str, **kw: Any) -> argparse.ArgumentParser:
        return sub.add_parser(name, help=help_text, epilog=EXIT_STATUS,
                              formatter_class=argparse.RawDescriptionHelpFormatter, **kw)

    def robot_args(sp: argparse.ArgumentParser) -> None:
        sp.add_argument("--urdf", help="URDF of the robot (default: the cables file's robot:)")
        sp.add_argument("--cables", help="cable layout YAML (default: the shipped cables.yaml)")
        sp.add_argument("--trajectory", help="the motion, overriding the cable file's task: a "
                        "joint CSV (t [s], then one column per driven joint [rad or m]) or a "
                        "task CSV (t,x,z,pitch of the end effector); its times are rebased "
                        "to start at 0 (default: the cable file's task:, else the excursion)")

    run = command("run", "the main job: closed loop, writes result, figures, playback and "
                  "summary to --out")
    robot_args(run)
    run.add_argument("--scenario", default="nominal",
                     help="nominal | convergence | mass-mismatch | disturbance | noise "
                     "(default: nominal)")
    run.add_argument("--duration", type=_number(0.0, 86400.0, open_lo=True, unit="s"),
                     help="simulated time [s], in (0, 86400] (default: the scenario's)")
    run.add_argument("--controller", default=None, choices=("smc", "pd"),
                     help="sliding-mode or the PD baseline (default: the cables file's "
                     "controller.type, else smc)")
    run.add_argument("--compare", action="store_true",
                     help="also run the other controller and plot both")
    run.add_argument("--switching", choices=("sat", "sign"),
                     help="SMC switching term: boundary layer sat(s/phi) or sign(s)")
    for name, what in (("lambda", "SMC sliding-surface slope lambda [1/s]"),
                       ("K", "SMC switching gain K [rad/s^2]"),
                       ("beta", "SMC linear reaching gain beta [1/s]"),
                       ("phi", "SMC boundary-layer width phi [rad/s]"),
                       ("kp", "PD stiffness kp [N m/rad]"),
                       ("kd", "PD damping kd [N m s/rad]")):
        run.add_argument(f"--{name}", type=_floats, metavar="V[,V...]",
                         help=f"{what}: one value, or one per winch (default: the model's "
                         "rule, see the README)")
    run.add_argument("--force", action="store_true",
                     help="run even if the reference is not tensionable (then exit 1)")
    run.add_argument("--out", default="out", help="output directory (default: out); an "
                     "earlier run's files there are replaced")
    run.add_argument("--no-playback", action="store_true", help="skip out/playback.html")
    run.add_argument("--no-figures", action="store_true", help="skip out/figures/*.png")
    run.add_argument("--quiet", action="store_true",
                     help="no progress bar (there is none when stderr is not a terminal)")
    run.set_defaults(func=_cmd_run)

    chk = command("check", "tensionability along the task; exit 0 if feasible, 1 if not, 2 "
                  "on bad input")
    robot_args(chk)
    chk.add_argument("--dt", type=_number(1e-4, 10.0, unit="s"), default=0.01,
                     help="sample step [s], in [1e-4, 10] (default 0.01)")
    chk.add_argument("--json", help="write every sample to this JSON file")
    chk.set_defaults(func=_cmd_check)

    pat = command("patient", "write a patient-sized leg URDF (de Leva 1996)")
    pat.add_argument("--height", type=_number(), required=True, help="body height [m], 1.0-2.3")
    pat.add_argument("--mass", type=_number(), required=True, help="body mass [kg], 20-250")
    pat.add_argument("--sex", required=True, help="female | male")
    pat.add_argument("--side", default="right", help="left | right (default: right)")
    pat.add_argument("-o", "--output", required=True, help="the URDF file to write")
    pat.set_defaults(func=_cmd_patient)

    view = command("view", "serve the live meshcat viewer on 127.0.0.1 and play a result "
                   "(Ctrl-C to stop)")
    view.add_argument("result", help="a result.npz written by 'mbcdr run'")
    view.add_argument("--port", type=_integer(1, 65535),
                      help="web port, 1-65535 (default: the first free one from 7000)")
    view.add_argument("--once", action="store_true", help="play once instead of looping")
    view.set_defaults(func=_cmd_view)

    sw = command("sweep", "closed loop over a grid of patients, writes out-sweep/sweep.csv",
                 description="For each patient of the grid: a patient URDF, the "
                 "tensionability check along the task, and the convergence scenario for "
                 "one task period, in parallel; one CSV row each (feasible, worst margin, "
                 "peak tension, convergence time, RMS joint error, slack events, passed, "
                 "the problem if any), appended as each patient finishes.")
    sw.add_argument("--cables", help="cable layout YAML (default: the shipped cables.yaml)")
    sw.add_argument("--heights", type=_floats, default=None,
                    help="heights [m] (default: 1.50,1.65,1.80,1.95)")
    sw.add_argument("--masses", type=_floats, default=None,
                    help="masses [kg] (default: 45,67,88,110)")
    sw.add_argument("--sexes", default="female,male", help="female, male or both "
                    "(default: female,male)")
    sw.add_argument("--duration", type=_number(0.0, 3600.0, open_lo=True, unit="s"),
                    help="simulated time per patient [s] (default: one task period)")
    sw.add_argument("--jobs", type=_integer(1, 1024),
                    help="parallel workers, 1-1024 (default: the CPU count)")
    sw.add_argument("--resume", action="store_true",
                    help="keep the rows already in OUT/sweep.csv and run only the others")
    sw.add_argument("--out", default="out-sweep", help="output directory (default: out-sweep; "
                    "not the run's out/, which holds one run only)")
    sw.add_argument("--quiet", action="store_true",
                    help="no progress bar (there is none when stderr is not a terminal)")
    sw.set_defaults(func=_cmd_sweep)
    return p


def _one_line_warnings(message: Warning | str, category: type[Warning], filename: str,
                       lineno: int, line: str | None = None) -> str:
    return f"mbcdr: warning: {' '.join(str(message).split())}\n"


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, or bad arguments (one line, status 2)
        return int(exc.code) if isinstance(exc.code, int) else 2
    warnings.formatwarning = _one_line_warnings  # type: ignore[assignment]
    prog = f"mbcdr {args.command}"
    try:
        return int(args.func(args))
    except CheckFailed as exc:
        print(f"{prog}: check failed: {exc}", file=sys.stderr)
        return 1
    except MbcdrError as exc:
        kind = "refused" if isinstance(exc, RefusedError) else "error"
        print(f"{prog}: {kind}: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    except OSError as exc:  # unwritable output, unreadable input
        name = exc.filename if exc.filename is not None else ""
        print(f"{prog}: error: {name}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - a bug: one line, and the traceback on demand
        if os.environ.get("MBCDR_DEBUG"):
            raise
        print(f"{prog}: internal error ({type(exc).__name__}: "
              f"{' '.join(str(exc).split())[:200]}); set MBCDR_DEBUG=1 for the traceback",
              file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
