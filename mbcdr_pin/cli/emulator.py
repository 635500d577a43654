"""``mbcdr emulator``: the simulated plant served as a device over the wire protocol."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from .common import (
    Command,
    add_robot_args,
    check_output,
    exit_statuses,
    integer,
    load_robot,
    number,
    resolve_task,
)


def link_drop(text: str) -> tuple[float, float]:
    """``T0,DURATION`` [s]."""
    try:
        t0, length = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected T0,DURATION in seconds, got {text!r}") \
            from None
    if not (t0 >= 0.0 and length > 0.0):
        raise argparse.ArgumentTypeError(f"expected T0 >= 0 and DURATION > 0, got {text!r}")
    return t0, length


def add_scenario_args(sp: argparse.ArgumentParser) -> None:
    """--scenario and the fault's keys (the same as ``mbcdr run``'s)."""
    from ..variants import FAULTS, SCENARIOS

    faults = [s.name for s in SCENARIOS if s.fault is not None]
    sp.add_argument("--scenario", default=SCENARIOS.default, choices=SCENARIOS.names(),
                    metavar="NAME",
                    help=f"{' | '.join(s.name for s in SCENARIOS if s.fault is None)}, or a "
                    f"fault: {' | '.join(faults)} (default: {SCENARIOS.default}); give the "
                    "emulator and mbcdr control the same one")
    sp.add_argument("--fault-time", type=number(0.0, 86400.0, unit="s"), metavar="S",
                    help="a fault scenario's time [s] (session time)")
    sp.add_argument("--fault-cable", metavar="NAME", help="a fault scenario's cable")
    sizes = "; ".join(f"{f.name}: {f.size.help} ({f.size.shown_default})"
                      for f in FAULTS if f.size is not None)
    sp.add_argument("--fault-size", type=float, metavar="V", help=sizes)


def scenario_options(args: argparse.Namespace) -> dict[str, Any]:
    return {"scenario": args.scenario, "duration": args.duration,
            "fault": {"time": args.fault_time, "cable": args.fault_cable,
                      "size": args.fault_size}}


def register(command: Command) -> None:
    from ..device.emulator import COMMAND_WINDOW, DEFAULT_WATCHDOG

    sp = command("emulator", "serve the simulated plant as a device over the wire protocol "
                 "(UDP, docs/protocol.md) for mbcdr control", epilog=exit_statuses(
                     ok="ran to --duration (or --wait without a session); the report is in "
                     "--out/device.json",
                     refused="bad input, or an address that cannot be bound"))
    add_robot_args(sp)
    add_scenario_args(sp)
    sp.add_argument("--listen", required=True, metavar="HOST:PORT",
                    help="the address to bind, exactly (127.0.0.1:PORT for one machine; port "
                    "0: any free port, printed)")
    sp.add_argument("--peer", metavar="HOST:PORT",
                    help="send the sensor datagrams there (default: to the sender of the "
                    "first valid command)")
    sp.add_argument("--duration", type=number(0.0, 86400.0, open_lo=True, unit="s"),
                    help="stop this long after the session starts (the first RUN command) "
                    "[s] (default: until Ctrl-C)")
    sp.add_argument("--wait", type=number(0.0, 86400.0, open_lo=True, unit="s"),
                    help="stop this long after launch if no session started [s] (default: "
                    "wait)")
    sp.add_argument("--watchdog", type=number(0.0, 10.0, open_lo=True, unit="ms"),
                    metavar="MS", default=DEFAULT_WATCHDOG * 1e3,
                    help="no valid command for this long: motors off, brakes on, latched "
                    f"[ms] (default {DEFAULT_WATCHDOG * 1e3:g})")
    sp.add_argument("--window", type=number(0.0, 10_000.0, open_lo=True, unit="ms"),
                    metavar="MS", help="each tick waits this long for its command, then holds "
                    f"the last one [ms] (default: {COMMAND_WINDOW:g} of a tick); longer than "
                    "a tick, the device waits for a late controller (a loaded machine), and "
                    "must stay below the controller's link timeout")
    g = sp.add_argument_group("link faults (seeded)")
    g.add_argument("--packet-loss", type=number(0.0, 1.0, unit=""), metavar="P", default=0.0,
                   help="each datagram, either way, is lost with probability P in [0, 1)")
    g.add_argument("--link-drop", type=link_drop, metavar="T0,DURATION",
                   help="every datagram is lost from T0 for DURATION [s] of session time")
    g.add_argument("--delay", type=number(0.0, 1000.0, unit="ms"), metavar="MS", default=0.0,
                   help="each sensor datagram leaves MS late [ms]")
    g.add_argument("--reorder", type=number(0.0, 1.0, unit=""), metavar="P", default=0.0,
                   help="a sensor datagram is sent after the next one with probability P")
    g.add_argument("--seed", type=int, default=0, help="the link faults' seed (default 0)")
    sp.add_argument("--cpu", type=integer(0, 4095), metavar="N",
                    help="pin the process to CPU N (default: the system's choice)")
    sp.add_argument("--priority", type=integer(1, 99), metavar="P",
                    help="run the device's loop at SCHED_FIFO priority P (needs CAP_SYS_NICE)")
    sp.add_argument("--out", help="write device.json (the report) and truth.npz (the "
                    "plant's state at every tick) to this folder")
    sp.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    check_output("--out", args.out, "folder")
    from ..device.emulator import Emulator, LinkFaults
    from ..device.link import parse_address
    from ..device.realtime import Realtime
    from ..job import plan_device_run

    listen = parse_address(args.listen, key="--listen")
    peer = None if args.peer is None else parse_address(args.peer, key="--peer")
    faults = LinkFaults(loss=args.packet_loss, drop=args.link_drop, delay=args.delay * 1e-3,
                        reorder=args.reorder, seed=args.seed)
    robot = load_robot(args)
    task = resolve_task(robot, args)
    options = scenario_options(args)
    options["safety"] = False                 # the device has no supervisor of its own
    run = plan_device_run(robot, options, task,
                          notify=lambda kind, text: print(f"note: {text}")
                          if kind == "note" else None)
    emu = Emulator(run, listen, peer=peer, watchdog=args.watchdog * 1e-3, link=faults,
                   duration=args.duration, wait=args.wait, record=args.out is not None,
                   window=None if args.window is None else args.window * 1e-3)
    host, port = emu.address
    print(f"emulator: listening on {host}:{port} ({run.robot.n_cables} winches, "
          f"{1.0 / run.dt_control:g} Hz)", flush=True)
    realtime = Realtime(cpu=args.cpu, priority=args.priority, gc_off=False)
    realtime.enter()
    try:
        report = emu.serve()
    finally:
        realtime.leave()
    if args.out is not None:
        emu.write(args.out)
    print(json.dumps({k: v for k, v in report.to_dict().items()
                      if k in ("session_ticks", "late", "watchdog_trips", "final_mode",
                               "sensor_lost", "commands_lost")}), flush=True)
    if report.interrupted:
        print("mbcdr emulator: interrupted", file=sys.stderr)
        return 130
    return 0
