"""Shared pieces of the command line: argument types, output checks, the robot and task,
the table."""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Literal, overload


def exit_statuses(ok: str, refused: str, fails: str | None = None) -> str:
    """A command's ``--help`` epilog: what each exit status means for it.

    Args:
        ok: status 0.
        refused: status 2 (bad input or a refused request, before the work).
        fails: status 1 (done and written, but a check fails); None: never 1.
    """
    import textwrap

    rows = [("0", ok), *([("1", fails)] if fails else []), ("2", refused),
            ("3", "an internal error (a bug): please report it"), ("130", "interrupted")]
    lines = ["exit status:"]
    for code, text in rows:
        lines += textwrap.wrap(text, 86, initial_indent=f"  {code:<5s}",
                               subsequent_indent=" " * 7)
    lines.append("A non-zero status prints one line naming the cause.")
    return "\n".join(lines)


EXIT_STATUS = exit_statuses(
    ok="done, and every check passed",
    fails="done and outputs written, but the result fails a check (each command's --help "
    "says which checks)",
    refused="bad input or a refused request, decided before the work starts")



class _Parser(argparse.ArgumentParser):
    """argparse that prints one line and exits with status 2 on bad arguments."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")



class CheckFailed(Exception):
    """The work was done and written, but the result fails a check (exit status 1)."""



Command = Callable[..., argparse.ArgumentParser]


@overload
def check_output(flag: str, path: str | Path, kind: Literal["file", "folder"], *,
                 exclusive: bool = False) -> Path: ...
@overload
def check_output(flag: str, path: None, kind: Literal["file", "folder"], *,
                 exclusive: bool = False) -> None: ...
@overload
def check_output(flag: str, path: str | Path | None, kind: Literal["file", "folder"], *,
                 exclusive: bool = False) -> Path | None: ...
def check_output(flag: str, path: str | Path | None, kind: Literal["file", "folder"], *,
                 exclusive: bool = False) -> Path | None:
    """Refuse an output that cannot be written, before any work (status 2, one line).

    Every command calls it first, once per output option. Nothing is created: a
    ``file`` (``--json``, ``-o``) must not be a folder and its folder must exist; a
    ``folder`` (``--out``, created with its parents later) must not be a file, nor lie
    under one. Either must be writable (by the permission bits: as root, only a
    read-only file system refuses). ``exclusive``: the folder takes one writer at a time,
    and one is writing there now (:func:`~mbcdr_pin.folder_lock.check_free`).

    Returns:
        The path (``None`` when the option was not given).

    Raises:
        ConfigError: the output cannot be written, naming ``flag`` and the path.
    """
    from ..exceptions import ConfigError

    if path is None:
        return None
    p = Path(path)
    text = str(path)

    def refuse(reason: str) -> ConfigError:
        return ConfigError(reason, key=flag, value=text)

    if not text.strip():
        raise refuse("an empty path")
    if kind == "file":
        if p.is_dir():
            raise refuse("is a folder: name the file to write")
        parent = p.parent
        if not parent.exists():
            raise refuse(f"folder {parent} does not exist")
        if not parent.is_dir():
            raise refuse(f"{parent} is a file, not a folder")
        if p.exists() and not os.access(p, os.W_OK):
            raise refuse("is not writable")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise refuse(f"folder {parent} is not writable")
        return p
    if p.exists() and not p.is_dir():
        raise refuse("is a file, not a folder")
    ancestor = p
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise refuse(f"{ancestor} is a file, not a folder")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise refuse(f"folder {ancestor} is not writable")
    if exclusive and p.is_dir():
        from ..folder_lock import check_free

        check_free(p)
    return p


def add_robot_args(sp: argparse.ArgumentParser) -> None:
    """--urdf, --cables and --trajectory, shared by the commands that load a robot."""
    sp.add_argument("--urdf", help="URDF of the robot (default: the cables file's robot:)")
    sp.add_argument("--cables", help="cable layout YAML (default: the shipped cables.yaml)")
    sp.add_argument("--trajectory", help="the motion, replacing the cable file's task: an "
                    "OpenSim .mot/.sto (header up to 'endheader', inDegrees=yes|no), a C3D "
                    "(needs mbcdr-pin[c3d]), a joint CSV (t [s], then one column per driven "
                    "joint, in rad or m, or with a unit: JOINT[deg]) or a task CSV (t,x,z,pitch "
                    "of the end effector); its times are rebased to start at 0 (default: the "
                    "cable file's task:, else the excursion). See docs/gait_data.md")
    g = sp.add_argument_group("preparing a trajectory file (these override the cable "
                              "file's task: keys)")
    g.add_argument("--map", metavar="MAP", help="columns to joints: joint=column or "
                   "joint=-column (flipped sign), comma-separated; or a built-in map of the "
                   "leg (gait2392, gait2354, gait10dof18musc, rajagopal, plugingait; needs "
                   "roles:). Default: the joints' own columns, else the built-in map that "
                   "fits the file")
    g.add_argument("--side", choices=("right", "left"), help="the side of a built-in map "
                   "(default right)")
    g.add_argument("--filter-hz", type=number(0.0, 1e5, open_lo=True, unit="Hz"),
                   metavar="HZ", help="zero-phase Butterworth low-pass cutoff [Hz] (default "
                   "6 for recorded files; a plain joint CSV is not filtered)")
    g.add_argument("--no-filter", action="store_true", help="do not filter the samples")
    g.add_argument("--cycle", type=cycle_arg, metavar="T0,T1|auto|all",
                   help="the cycle, in the file's time [s]; auto (default): one cycle "
                   "found by autocorrelation, starting at heel strike on the leg; all: every "
                   "whole cycle")
    g.add_argument("--speed", type=number(0.0, 10.0, open_lo=True), metavar="F",
                   help="time scale of the motion, in (0, 10] (0.5: half as fast; default 1)")
    g.add_argument("--repeat", type=integer(1, 100_000), metavar="N",
                   help="a run plays N cycles (default: the scenario's, three for nominal)")
    g.add_argument("--out-of-range", choices=("refuse", "clip"), help="samples outside the "
                   "joint limits: refuse the file (default) or clip them")


def cycle_arg(text: str) -> str | tuple[float, float]:
    """``--cycle``: ``auto``, ``all`` or ``T0,T1`` [s] with T0 < T1."""
    if text.strip() in ("auto", "all"):
        return text.strip()
    vals = floats(text)
    if len(vals) != 2 or not vals[1] > vals[0]:
        raise argparse.ArgumentTypeError(f"expected auto, all or T0,T1 with T0 < T1 [s], got "
                                         f"{text[:40]!r}")
    return vals[0], vals[1]


def motion_options(args: argparse.Namespace) -> Any:
    """The preparation flags as :class:`~mbcdr_pin.config.sections.MotionOptions`."""
    from ..config.sections import MotionOptions
    from ..exceptions import ConfigError
    from ..plan.motion_map import parse_map_text

    if getattr(args, "no_filter", False) and getattr(args, "filter_hz", None) is not None:
        raise ConfigError("give --filter-hz or --no-filter, not both", key="--no-filter")
    text = getattr(args, "map", None)
    return MotionOptions(
        map=None if text is None else parse_map_text(text), side=getattr(args, "side", None),
        filter_hz=False if getattr(args, "no_filter", False) else getattr(args, "filter_hz",
                                                                          None),
        cycle=getattr(args, "cycle", None), speed=getattr(args, "speed", None),
        repeat=getattr(args, "repeat", None), out_of_range=getattr(args, "out_of_range", None))


def number(lo: float | None = None, hi: float | None = None, *, open_lo: bool = False,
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


def integer(lo: int, hi: int) -> Callable[[str], int]:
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


def floats(text: str) -> list[float]:
    """Comma-separated finite numbers, at least one."""
    vals = []
    for part in text.split(","):
        if not part.strip():
            raise argparse.ArgumentTypeError(f"expected comma-separated numbers with no empty "
                                             f"item, got {text[:40]!r}")
        vals.append(number()(part.strip()))
    return vals


def progress(args: argparse.Namespace) -> bool:
    """A progress bar only for a person at a terminal (never in a log or a pipe)."""
    return not args.quiet and sys.stderr.isatty()


def load_robot(args: argparse.Namespace) -> Any:
    """The robot of ``--urdf`` and ``--cables``.

    A command that draws no mesh (every command but a ``run`` with its playback, which
    refuses such a URDF itself) accepts a URDF that names missing mesh files, and says
    so in one ``note:`` line.
    """
    from ..config.resources import default_cables, package_dirs
    from ..model.robot import CableRobot
    from ..model.urdf_check import missing_meshes

    robot = CableRobot.from_files(args.urdf, args.cables or default_cables())
    if getattr(args, "no_playback", True):
        missing = missing_meshes(robot.urdf_path, package_dirs())
        if missing:
            more = f" and {len(missing) - 1} more" if len(missing) > 1 else ""
            print(f"note: {robot.urdf_path} names a missing mesh file ({missing[0]}{more}); "
                  "not needed here, but the playback and mbcdr view refuse this robot")
    return robot


def resolve_task(robot: Any, args: argparse.Namespace) -> Any:
    from ..plan.task import task_trajectory

    task = task_trajectory(robot, args.trajectory, motion=motion_options(args))
    for note in task.notes:
        print(f"note: {note}")
    return task


_SUMMARY_ROWS = (
    ("convergence_time_s", "convergence time (winch)", "s", "{:.4f}"),
    ("convergence_time_joint_s", "convergence time (joint)", "s", "{:.4f}"),
    ("rms_error_q_rad", "RMS winch error (after conv., or all)", "rad", "{:.2e}"),
    ("rms_error_theta_rad", "RMS joint error (after conv., or all)", "rad", "{:.2e}"),
    ("max_error_theta_rad", "max joint error (after conv., or all)", "rad", "{:.2e}"),
    ("ee_rms_error_m", "RMS end-effector error", "m", "{:.2e}"),
    ("steady_rms_error_theta_rad", "RMS joint error (steady)", "rad", "{:.2e}"),
    ("recovery_time_s", "recovery after pulse (joint)", "s", "{:.4f}"),
    ("peak_accel_rad_s2", "peak accel. (transient)", "rad/s2", "max:{:.1f}"),
    ("peak_jerk_rad_s3", "peak jerk (transient)", "rad/s3", "max:{:.3g}"),
    ("reentries", "re-entries planned", "", "{}"),
    ("fault_time_s", "fault at", "s", "{:.3f}"),
    ("detection_latency_s", "detected after", "s", "{:.4f}"),
    ("stop_time_s", "at rest after", "s", "{:.3f}"),
    ("max_joint_excursion_beyond_rom_rad", "beyond range of motion", "rad", "{:.4f}"),
    ("tension_max_after_fault_n", "max tension after fault", "N", "{:.1f}"),
    ("diagnosis", "supervisor's diagnosis", "", "{}"),
    ("supervisor_state", "supervisor's final state", "", "{}"),
    ("final_state", "final state (judged)", "", "{}"),
    ("supervisor_us_median", "supervisor check (median)", "us", "{:.1f}"),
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
    if isinstance(value, dict) and "kind" in value:    # a fault or a diagnosis
        return f"{value['kind']}" + (f" of {value['cable']}" if value.get("cable") else "")
    if spec.startswith("max:"):           # a per-joint list: its largest entry
        vals = [v for v in value if v is not None] if isinstance(value, list) else []
        return _fmt(max(vals), spec[4:]) if vals else "-"
    try:
        return spec.format(value)
    except (ValueError, TypeError):
        return str(value)


def summary_table(columns: Sequence[tuple[str, dict]]) -> str:
    """The run summary as a small table, one column per run: the row names left-aligned
    in one column as wide as the longest, each run's values right-aligned under its
    label, two spaces apart."""
    rows = []
    for key, text, unit, spec in _SUMMARY_ROWS:
        if not any(key in summ for _, summ in columns):
            continue
        rows.append((text + (f" [{unit}]" if unit else ""),
                     [_fmt(summ.get(key), spec) for _, summ in columns]))
    name_w = max((len(name) for name, _ in rows), default=0)
    widths = [max([len(label)] + [len(vals[i]) for _, vals in rows])
              for i, (label, _) in enumerate(columns)]
    lines = [" " * name_w + "".join(f"  {label:>{w}s}" for (label, _), w in
                                    zip(columns, widths))]
    for name, vals in rows:
        lines.append(f"{name:<{name_w}s}" + "".join(f"  {v:>{w}s}" for v, w in
                                                   zip(vals, widths)))
    return "\n".join(line.rstrip() for line in lines)
