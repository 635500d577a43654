"""``mbcdr control``: the estimator, the controller and the supervisor against a device."""

from __future__ import annotations

import argparse
import json
import sys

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
    summary_table,
)


def register(command: Command) -> None:
    from ..device.session import DEFAULT_CONNECT_TIMEOUT
    from ..safety.monitors.link import LINK_TIMEOUT
    from ..variants import CONTROLLERS
    from .emulator import add_scenario_args

    sp = command("control", "drive a device (or mbcdr emulator) over the wire protocol at "
                 "the control rate; writes the same --out as mbcdr run", epilog=exit_statuses(
                     ok="the session ran to --duration and every check passed",
                     fails="done and outputs written, but a check failed: the link monitor "
                     "tripped (the device was told to stop), or a check of the scenario",
                     refused="bad input, an address that cannot be bound, no valid sensor "
                     "datagram from the device within --connect-timeout, or first readings "
                     "the model cannot explain (another robot; --force drives it anyway)"))
    add_robot_args(sp)
    add_scenario_args(sp)
    sp.add_argument("--device", required=True, metavar="HOST:PORT",
                    help="the device's address")
    sp.add_argument("--bind", metavar="HOST:PORT",
                    help="the controller's address (default: 127.0.0.1:0 for a device on "
                    "127.0.0.1, else 0.0.0.0:0)")
    sp.add_argument("--duration", type=number(0.0, 86400.0, open_lo=True, unit="s"),
                    help="the session's length [s] (default: the scenario's)")
    sp.add_argument("--controller", default=None, choices=CONTROLLERS.names(),
                    help=f"(default: the cables file's controller.type, else "
                    f"{CONTROLLERS.default})")
    sp.add_argument("--no-safety", action="store_true",
                    help="run without the supervisor (and so without its link monitor)")
    sp.add_argument("--link-timeout", type=number(0.0, 10_000.0, open_lo=True, unit="ms"),
                    metavar="MS", help="the link monitor: no fresh sensor datagram for this "
                    f"long stops the device [ms] (default {LINK_TIMEOUT * 1e3:g})")
    sp.add_argument("--deadline", type=number(0.0, 1000.0, open_lo=True, unit="ms"),
                    metavar="MS", help="a command later than this after its sensor datagram "
                    "is a deadline miss [ms] (default: half a control period)")
    sp.add_argument("--connect-timeout", type=number(0.0, 3600.0, open_lo=True, unit="s"),
                    default=DEFAULT_CONNECT_TIMEOUT, metavar="S",
                    help=f"wait this long for the device [s] (default "
                    f"{DEFAULT_CONNECT_TIMEOUT:g})")
    sp.add_argument("--cpu", type=integer(0, 4095), metavar="N",
                    help="pin the process to CPU N (default: the system's choice)")
    sp.add_argument("--priority", type=integer(1, 99), metavar="P",
                    help="run the loop at SCHED_FIFO priority P (needs CAP_SYS_NICE)")
    sp.add_argument("--force", action="store_true",
                    help="drive the device even when its first readings do not fit the "
                    "model: no posture explains the cable lengths, or the tensions do not "
                    "hold the limb at rest (docs/device.md, 'Is it the right robot?')")
    sp.add_argument("--out", default="out", help="output directory (default: out)")
    sp.add_argument("--no-playback", action="store_true", help="skip out/playback.html")
    sp.add_argument("--no-figures", action="store_true", help="skip out/figures/*.png")
    sp.add_argument("--quiet", action="store_true", help="print only the summary")
    sp.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    check_output("--out", args.out, "folder", exclusive=True)
    from ..device.link import parse_address
    from ..device.realtime import Realtime
    from ..device.session import SessionOptions
    from ..job import Outputs, plan_device_run, run_device_job
    from .emulator import scenario_options

    device = parse_address(args.device, key="--device")
    if args.bind is not None:
        bind = parse_address(args.bind, key="--bind")
    else:
        bind = ("127.0.0.1" if device[0].startswith("127.") else "0.0.0.0", 0)
    realtime = Realtime(cpu=args.cpu, priority=args.priority)
    robot = load_robot(args)
    task = resolve_task(robot, args)
    options = scenario_options(args)
    options.update({"controller": args.controller,
                    "safety": False if args.no_safety else None})

    def notify(kind: str, text: str) -> None:
        if kind == "note":
            print(f"note: {text}")

    run = plan_device_run(robot, options, task, notify=notify)
    session = SessionOptions(
        device=device, bind=bind,
        duration=args.duration if args.duration is not None else run.duration,
        link_timeout=None if args.link_timeout is None else args.link_timeout * 1e-3,
        deadline=None if args.deadline is None else args.deadline * 1e-3,
        connect_timeout=args.connect_timeout, realtime=realtime, fit_check=not args.force)
    outputs = Outputs(figures=not args.no_figures, playback=not args.no_playback,
                      argv=getattr(args, "argv", sys.argv[1:]))
    job = run_device_job(run, session, args.out, outputs=outputs,
                         notify=None if args.quiet else lambda text: print(text, flush=True))
    s = job.summary
    print(f"wrote {job.out}/ ({len(job.files)} files and manifest.json, which lists them)")
    print(json.dumps({k: s[k] for k in ("ticks", "deadline_misses", "latency_us_p50",
                                        "latency_us_p99", "latency_us_p999", "packets_lost",
                                        "packets_rejected", "watchdog_trips")}))
    if not args.quiet:
        print(summary_table([(run.label, s)]))
    timing = _timing_note(s)
    if timing:
        print(f"note: {timing}")
    if job.interrupted:
        raise KeyboardInterrupt
    if job.failures:
        raise CheckFailed("; ".join(job.failures))
    return 0


#: The session's timing targets of ``docs/device.md`` (a share of the ticks, and µs).
MISS_SHARE_TARGET = 0.001
P99_TARGET_US = 200.0


def _timing_note(s: dict) -> str:
    """One line when the session missed the timing targets of ``docs/device.md`` (not a
    check: a loaded machine misses them, and the scenario's checks judge the tracking)."""
    out = []
    ticks = int(s.get("ticks") or 0)
    misses = int(s.get("deadline_misses") or 0)
    if ticks and misses > MISS_SHARE_TARGET * ticks:
        out.append(f"{100.0 * misses / ticks:.1f} % of the ticks missed their deadline "
                   f"(target <= {100.0 * MISS_SHARE_TARGET:.1f} %)")
    p99 = s.get("latency_us_p99")
    if p99 is not None and p99 > P99_TARGET_US:
        out.append(f"latency p99 {p99:.0f} us (target <= {P99_TARGET_US:.0f} us)")
    if not out:
        return ""
    return "timing: " + "; ".join(out) + ": the loop did not keep its period on this " \
        "machine (load, CPU frequency, priority: --cpu and --priority in docs/device.md)"
