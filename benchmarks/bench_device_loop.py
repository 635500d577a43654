"""Benchmark of the device loop: ``mbcdr emulator`` + the control session on loopback.

For each case it starts ``mbcdr emulator`` (a subprocess on 127.0.0.1, a port the system
chooses, the shipped leg unless ``--cables``) and runs the control session in this
process (:func:`~mbcdr_pin.job.run_device_job`), then prints one JSON object per case:

- ``ticks``, ``deadline_misses`` (and ``deadline_misses_share``): the session's ticks and
  those whose command left later than half a tick after its sensor datagram arrived
  (the kernel's receive stamp), or whose datagram was lost;
- ``latency_us_p50/p99/p999/max`` and ``latency_histogram_us`` (``{microseconds:
  ticks}``, 1-us bins): sensor datagram in → command out;
- ``tracking_ratio_true``, ``tracking_ratio_estimate``: the RMS joint error of the
  session (the emulator's plant truth, and the estimate in the result file) over the RMS
  error of the same run simulated in one process (:func:`~mbcdr_pin.sim.scenarios.
  run_planned`), side by side in this run;
- ``exit_status``, ``link_trip`` (``silent_ms`` against ``timeout_ms``), the emulator's
  ``late`` commands and ``watchdog_trips``;
- ``load_1min`` before and after, ``started_utc``.

Cases: ``nominal`` (no link fault), ``loss`` (2 % of the datagrams lost either way),
``drop`` (every datagram lost for 0.1 s at a third of the session).

Usage::

    python benchmarks/bench_device_loop.py [--duration 60] [--cases nominal,loss,drop]
        [--priority P] [--cpu N --emulator-cpu N] [--window MS] [--cables FILE]

``--priority`` runs both loops at SCHED_FIFO (needs CAP_SYS_NICE); ``--window`` is the
emulator's wait for each command (default: its own, half a tick).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _rms(e: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(e))))


def run_case(name: str, args: argparse.Namespace, robot, task, sim_error: np.ndarray,
             work: Path) -> dict:
    import h5py

    from mbcdr_pin.device import parse_address
    from mbcdr_pin.device.realtime import Realtime
    from mbcdr_pin.device.session import SessionOptions
    from mbcdr_pin.job import Outputs, plan_device_run

    extra = {"nominal": [], "loss": ["--packet-loss", "0.02", "--seed", "1"],
             "drop": ["--link-drop", f"{args.duration / 3:.3f},0.1"]}[name]
    cmd = [sys.executable, "-m", "mbcdr_pin.cli", "emulator", "--listen", "127.0.0.1:0",
           "--duration", str(args.duration + 0.2), "--wait", "300",
           "--out", str(work / name / "device"), *extra]
    if args.cables:
        cmd += ["--cables", args.cables]
    if args.window is not None:
        cmd += ["--window", str(args.window)]
    if args.priority is not None:
        cmd += ["--priority", str(args.priority)]
    if args.emulator_cpu is not None:
        cmd += ["--cpu", str(args.emulator_cpu)]
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    emu = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           env=env)
    try:
        timer = threading.Timer(300, emu.kill)
        timer.start()
        address = ""
        assert emu.stdout is not None
        for line in emu.stdout:
            if line.startswith("emulator: listening on "):
                address = line.split()[3]
                break
        timer.cancel()
        if not address:
            raise RuntimeError(f"the emulator did not start: {emu.stderr.read()}")  # type: ignore[union-attr]
        from mbcdr_pin.job import run_device_job

        run = plan_device_run(robot, {"duration": args.duration}, task)
        opts = SessionOptions(device=parse_address(address), duration=args.duration,
                              realtime=Realtime(cpu=args.cpu, priority=args.priority))
        job = run_device_job(run, opts, work / name / "out",
                             outputs=Outputs(figures=False, playback=False,
                                             argv=["bench_device_loop"]))
        emu.wait(300)
    finally:
        if emu.poll() is None:
            emu.kill()
        emu.wait(60)
    report = json.loads((work / name / "device" / "device.json").read_text())
    with np.load(work / name / "device" / "truth.npz") as f:
        truth_theta = f["theta"]
    with h5py.File(job.out / "result.h5") as f:
        theta_d, theta = f["theta_d"][()], f["theta"][()]
    K = min(theta_d.shape[0], truth_theta.shape[0], sim_error.shape[0])
    rms_sim = _rms(sim_error[:K])
    s = job.summary
    hist = job.histogram
    nz = np.flatnonzero(hist)
    return {
        "case": name,
        "exit_status": job.exit_status,
        "failures": job.failures,
        "ticks": s["ticks"],
        "deadline_misses": s["deadline_misses"],
        "deadline_misses_share": s["deadline_misses"] / max(1, s["ticks"]),
        "latency_us_p50": s["latency_us_p50"],
        "latency_us_p99": s["latency_us_p99"],
        "latency_us_p999": s["latency_us_p999"],
        "latency_us_max": s["device"]["latency_us_max"],
        "wake_us_p50": s["device"]["wake_us_p50"],
        "wake_us_p99": s["device"]["wake_us_p99"],
        "compute_us_p50": s["device"]["compute_us_p50"],
        "compute_us_p99": s["device"]["compute_us_p99"],
        "packets_lost": s["packets_lost"],
        "packets_rejected": s["packets_rejected"],
        "watchdog_trips": s["watchdog_trips"],
        "link_trip": s["device"]["link_trip"],
        "final_state": s.get("final_state"),
        "controller_tick_us_median": s.get("controller_tick_us_median"),
        "rms_joint_error_sim_rad": rms_sim,
        "tracking_ratio_true": _rms(truth_theta[:K] - theta_d[:K]) / rms_sim,
        "tracking_ratio_estimate": _rms(theta[:K] - theta_d[:K]) / rms_sim,
        "emulator_late": report["late"],
        "emulator_overruns": report["overruns"],
        "emulator_watchdog_trips": report["watchdog_trips"],
        "latency_histogram_us": {int(i) + 1: int(hist[i]) for i in nz},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="session [s]")
    parser.add_argument("--cases", default="nominal,loss,drop")
    parser.add_argument("--cables", help="cable file (default: the shipped leg)")
    parser.add_argument("--priority", type=int, help="SCHED_FIFO priority of both loops")
    parser.add_argument("--cpu", type=int, help="the controller's CPU")
    parser.add_argument("--emulator-cpu", type=int, help="the emulator's CPU")
    parser.add_argument("--window", type=float, help="the emulator's command wait [ms]")
    args = parser.parse_args()
    from mbcdr_pin.config.resources import default_cables
    from mbcdr_pin.job import plan_device_run
    from mbcdr_pin.model.robot import CableRobot
    from mbcdr_pin.plan.task import task_trajectory
    from mbcdr_pin.sim.scenarios import run_planned

    started = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    load0 = os.getloadavg()[0]
    robot = CableRobot.from_files(None, args.cables or default_cables())
    task = task_trajectory(robot)
    res = run_planned(plan_device_run(robot, {"duration": args.duration}, task)).result
    sim_error = np.asarray(res.arrays["theta"]) - np.asarray(res.arrays["theta_d"])
    with tempfile.TemporaryDirectory(prefix="bench_device_") as tmp:
        for name in args.cases.split(","):
            out = run_case(name, args, robot, task, sim_error, Path(tmp))
            out.update({"duration_s": args.duration, "priority": args.priority,
                        "window_ms": args.window, "started_utc": started,
                        "load_1min_before": load0, "load_1min_after": os.getloadavg()[0],
                        "cpus": os.cpu_count()})
            print(json.dumps(out), flush=True)


if __name__ == "__main__":
    main()
