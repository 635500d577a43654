"""A device session end to end: ``mbcdr emulator`` serves the plant, the controller drives it.

Everything is on 127.0.0.1 with ports the system chooses; every process is killed in a
``finally``; every wait is bounded. The emulator waits up to :data:`WINDOW_MS` for each
tick's command (``--window``), so that a session on a loaded machine stays in step with
the in-process loop: the tests judge what the loop computes (from the result files), never
its timing, which ``benchmarks/bench_device_loop.py`` measures.

The tracking is judged against the same run simulated in one process
(:func:`~mbcdr_pin.sim.scenarios.run_planned`), from the plant's truth that the emulator
writes (``truth.npz``) and from the estimate in the controller's result file.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from mbcdr_pin.device import CommandMessage, Mode, SensorMessage, crc32
from mbcdr_pin.device.protocol import HEADER_SIZE

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "tests" / "models"
#: A non-leg model (3 cables on a pendulum), quick to plan.
CABLES = str(MODELS / "pendulum_3c.yaml")
#: The session's length [s].
DURATION = 1.0
#: How long the emulator waits for each tick's command [ms] (below the link timeout).
WINDOW_MS = 5.0
#: Every wait on a process [s].
BOUND = 120.0

# slow, and serial: the sessions keep a 1 kHz deadline, so they run alone (make test)
pytestmark = [pytest.mark.slow, pytest.mark.serial]


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _mbcdr(*args: str) -> list[str]:
    return [sys.executable, "-m", "mbcdr_pin.cli", *args]


class Emulator:
    """``mbcdr emulator`` in a subprocess on 127.0.0.1, port 0: its address is read from
    its first line; killed on exit whatever happened."""

    def __init__(self, out: Path, *extra: str, duration: float = DURATION + 0.1) -> None:
        self.out = out
        self.proc = subprocess.Popen(
            _mbcdr("emulator", "--cables", CABLES, "--listen", "127.0.0.1:0",
                   "--duration", str(duration), "--wait", str(BOUND), "--window",
                   str(WINDOW_MS), "--out", str(out), *extra),
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env())
        self.address = ""

    def __enter__(self) -> Emulator:
        timer = threading.Timer(BOUND, self.proc.kill)
        timer.start()
        try:
            assert self.proc.stdout is not None
            for line in self.proc.stdout:
                if line.startswith("emulator: listening on "):
                    self.address = line.split()[3]
                    break
        finally:
            timer.cancel()
        assert self.address, self.proc.stderr.read() if self.proc.stderr else "no address"
        return self

    def finish(self) -> dict:
        """Wait for the emulator's end (its --duration) and read its report."""
        self.proc.wait(BOUND)
        return json.loads((self.out / "device.json").read_text())

    def truth(self) -> dict[str, np.ndarray]:
        with np.load(self.out / "truth.npz") as f:
            return {k: f[k] for k in f.files}

    def __exit__(self, *exc: object) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait(BOUND)
        for stream in (self.proc.stdout, self.proc.stderr):
            if stream is not None:
                stream.close()


@pytest.fixture(scope="module")
def planned():
    """The robot, its task and the planned run with the sessions' options."""
    from mbcdr_pin.model.robot import CableRobot
    from mbcdr_pin.plan.task import task_trajectory

    robot = CableRobot.from_files(None, CABLES)
    return robot, task_trajectory(robot)


def _plan(planned):
    from mbcdr_pin.job import plan_device_run

    robot, task = planned
    return plan_device_run(robot, {"duration": DURATION}, task)


@pytest.fixture(scope="module")
def simulated(planned):
    """The same run in one process: its joint error against the reference, per tick."""
    from mbcdr_pin.sim.scenarios import run_planned

    res = run_planned(_plan(planned)).result
    return np.asarray(res.arrays["theta"]) - np.asarray(res.arrays["theta_d"])


def _rms(e: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(e))))


def _session(planned, emulator: Emulator, out: Path, on_connect=None):
    from mbcdr_pin.device import parse_address
    from mbcdr_pin.device.session import SessionOptions
    from mbcdr_pin.job import Outputs, run_device_job

    opts = SessionOptions(device=parse_address(emulator.address), duration=DURATION)
    return run_device_job(_plan(planned), opts, out,
                          outputs=Outputs(figures=False, playback=False, argv=["test"]),
                          on_connect=on_connect)


def _errors(job, truth: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The plant's true joint error and the estimate's, per tick of the session."""
    import h5py

    with h5py.File(job.out / "result.h5") as f:
        theta_d, theta = f["theta_d"][()], f["theta"][()]
    K = theta_d.shape[0]
    assert truth["theta"].shape[0] >= K          # the device ran every tick of the session
    return truth["theta"][:K] - theta_d, theta - theta_d


def _garbage(address: tuple[str, int], count: int, m: int, stop: threading.Event) -> int:
    """Send ``count`` bad datagrams to ``address``: random bytes of random lengths, and
    sensor datagrams of the right layout that each fail one check (CRC, version, winches,
    a NaN, a mode out of range). Returns how many were sent."""
    rng = np.random.default_rng(7)
    good = SensorMessage(m)
    good.position[:] = 1.0
    sent = 0
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        for i in range(count):
            if stop.is_set():
                break
            kind = i % 6
            if kind == 0:
                data = rng.integers(0, 256, int(rng.integers(0, 400)), dtype=np.uint8).tobytes()
            else:
                good.advance()
                raw = bytearray(good.encode())
                if kind == 1:                                  # a wrong CRC
                    raw[-1] ^= 0xFF
                elif kind == 2:                                # another version
                    raw[4] = 99
                    raw[-4:] = crc32(raw[:-4]).to_bytes(4, "little")
                elif kind == 3:                                # another number of winches
                    data = bytes(SensorMessage(m + 1).encode())
                    raw = bytearray(data)
                elif kind == 4:                                # a NaN position
                    raw[HEADER_SIZE:HEADER_SIZE + 8] = np.float64(np.nan).tobytes()
                    raw[-4:] = crc32(raw[:-4]).to_bytes(4, "little")
                else:                                          # a mode out of range
                    raw[7] = 200
                    raw[-4:] = crc32(raw[:-4]).to_bytes(4, "little")
                data = bytes(raw)
            s.sendto(data, address)
            sent += 1
            if i % 10 == 9:
                stop.wait(0.001)                               # about 10 a tick
    return sent


def test_session_tracks_as_the_simulation_and_ignores_garbage(planned, simulated, tmp_path):
    """A session tracks as the in-process loop (truth and estimate within 1.5 x its RMS
    joint error), while bad datagrams of every kind rain on the controller's port: each is
    rejected and counted, none is lost or acted on, and the files play like a simulation's."""
    from mbcdr_pin.cli.view import check_playable
    from mbcdr_pin.sim.result import Result
    from mbcdr_pin.viz.scene import robot_for_result

    robot = planned[0]
    stop = threading.Event()
    sent: list[int] = []
    threads: list[threading.Thread] = []

    def flood(address):
        t = threading.Thread(target=lambda: sent.append(
            _garbage(address, 2000, robot.n_cables, stop)), daemon=True)
        t.start()
        threads.append(t)

    with Emulator(tmp_path / "device") as emu:
        try:
            job = _session(planned, emu, tmp_path / "out", on_connect=flood)
        finally:
            stop.set()
            for t in threads:
                t.join(BOUND)
        report = emu.finish()
        truth = emu.truth()
    assert job.exit_status == 0, job.failures
    s = job.summary
    assert s["ticks"] == int(round(DURATION * 1000)) + 1
    assert s["packets_lost"] == 0 and s["watchdog_trips"] == 0
    assert sent and s["packets_rejected"] == sent[0]
    by_class = s["device"]["rejected_by_class"]
    assert all(by_class[c] > 0 for c in ("size", "crc", "version", "winches", "non_finite",
                                          "out_of_range"))
    assert report["commands"]["accepted"] >= s["ticks"]
    assert all(trip["t_s"] >= DURATION for trip in report["watchdog_trips"])  # after the end
    e_true, e_est = _errors(job, truth)
    rms_sim = _rms(simulated[:e_true.shape[0]])
    assert _rms(e_true) <= 1.5 * rms_sim
    assert _rms(e_est) <= 1.5 * rms_sim
    for key in ("ticks", "deadline_misses", "latency_us_p50", "latency_us_p99",
                "latency_us_p999", "packets_lost", "packets_rejected", "watchdog_trips"):
        assert key in json.loads((job.out / "summary.json").read_text())
    result = Result.load(job.out / "result.h5")
    check_playable(result, robot_for_result(result))
    assert (job.out / "events.jsonl").is_file() and (job.out / "manifest.json").is_file()


def test_packet_loss_is_reported_and_still_tracks(planned, simulated, tmp_path):
    """2 % of the datagrams lost either way: the session counts the lost sensor datagrams,
    passes its checks, and the plant tracks within 3 x the in-process loop's RMS error."""
    with Emulator(tmp_path / "device", "--packet-loss", "0.02", "--seed", "3") as emu:
        job = _session(planned, emu, tmp_path / "out")
        report = emu.finish()
        truth = emu.truth()
    assert job.exit_status == 0, job.failures
    s = job.summary
    assert 0 < s["packets_lost"] <= report["sensor_lost"]
    assert s["deadline_misses"] >= s["packets_lost"]
    e_true, _ = _errors(job, truth)
    assert _rms(e_true) <= 3.0 * _rms(simulated[:e_true.shape[0]])
    # commands were lost too, and the drives' held commands were not taken for a
    # failed motor (each winch says which command it held: the sensor's `applied`)
    assert report["commands_lost"] > 0
    assert not [e for e in _events(job) if e["kind"] == "motor"]


def _events(job) -> list[dict]:
    return [json.loads(line) for line in
            (job.out / "events.jsonl").read_text().splitlines() if line.strip()]


def test_a_motor_lost_on_the_device_trips_the_motor_monitor(planned, tmp_path):
    """The emulator's winch loses its motor at 0.5 s: its drive still names the command
    it holds, applies none of it, and the session's motor monitor trips on that cable."""
    cable = "front_low"
    with Emulator(tmp_path / "device", "--scenario", "motor-loss", "--fault-time", "0.5",
                  "--fault-cable", cable) as emu:
        job = _session(planned, emu, tmp_path / "out")
        emu.finish()
    assert job.exit_status == 1
    trips = [e for e in _events(job) if e["kind"] not in
             ("state", "overrun", "blame", "diagnosis") and not e["kind"].startswith("fault")]
    assert trips and trips[0]["kind"] == "motor" and trips[0]["source"] == cable
    assert 0.5 <= trips[0]["t"] <= 0.5 + 0.005


def test_a_link_drop_trips_the_link_monitor_and_the_devices_watchdog(planned, tmp_path):
    """0.1 s without any datagram: the link monitor trips, the controller commands a stop,
    the emulator's own watchdog stops the motors and brakes the drums; exit status 1 (the
    command line's status is the job's: ``DeviceJob.exit_status``)."""
    with Emulator(tmp_path / "device", "--link-drop", "0.5,0.1") as emu:
        job = _session(planned, emu, tmp_path / "out")
        report = emu.finish()
        truth = emu.truth()
    assert job.exit_status == 1
    assert any(f.startswith("link lost") for f in job.failures)
    s = json.loads((job.out / "summary.json").read_text())
    trip = s["device"]["link_trip"]
    assert s["device"]["link_lost"] and trip["silent_ms"] >= trip["timeout_ms"]
    # the supervisor's own state; the state judged from the session's record is not
    # asserted: after the link is lost the record holds the last estimate, so what the
    # limb did is read from the device's truth below
    assert s["watchdog_trips"] == 1 and s["supervisor_state"] == "stopped"
    assert len(report["watchdog_trips"]) == 1 and report["final_mode"] == "IDLE"
    t_trip = report["watchdog_trips"][0]["t_s"]
    assert 0.5 <= t_trip < 0.6                          # within the drop
    after = truth["t"] > t_trip + 0.002
    assert after.any()
    assert np.all(truth["mode"][after] == int(Mode.IDLE))
    assert np.all(truth["tau"][after] == 0.0)            # motors off
    assert np.all(truth["dq"][after] == 0.0)             # the drums held by the brakes
    assert np.ptp(truth["q"][after], axis=0).max() == 0.0


def test_ctrl_c_stops_the_device_and_writes_whole_files(tmp_path):
    """SIGINT in a session: a stop command goes out, the status is 130, and the files are
    whole (the result file reads, the manifest lists them)."""
    out = tmp_path / "out"
    with Emulator(tmp_path / "device", duration=10 * BOUND) as emu:   # ended by SIGINT
        ctl = subprocess.Popen(
            _mbcdr("control", "--cables", CABLES, "--device", emu.address, "--duration",
                   "20", "--out", str(out), "--no-figures", "--no-playback"),
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env())
        try:
            assert ctl.stdout is not None
            for line in ctl.stdout:                     # the session has started
                if line.startswith("device "):
                    break
            ctl.send_signal(signal.SIGINT)
            _, err = ctl.communicate(timeout=BOUND)
        finally:
            if ctl.poll() is None:
                ctl.kill()
            ctl.wait(BOUND)
        emu.proc.send_signal(signal.SIGINT)
        assert emu.proc.wait(BOUND) == 130
        report = json.loads((tmp_path / "device" / "device.json").read_text())
    assert ctl.returncode == 130, err
    from mbcdr_pin.sim.result import Result

    result = Result.load(out / "result.h5")
    assert result.n_samples >= 1
    manifest = json.loads((out / "manifest.json").read_text())
    assert {"result.h5", "summary.json"} <= {f["path"] for f in manifest["files"]}
    assert report["final_mode"] in ("PROTECTIVE_STOP", "IDLE")


def test_another_robot_on_the_device_is_refused_before_it_is_driven(tmp_path):
    """The device runs the pendulum (3 winches); the session's cable file is another robot
    with 3 winches (arm5_locked3): its first readings do not fit, the session is refused
    with status 2 and one line naming the cause, nothing is written, the device is told to
    stop and never gets a RUN; ``--force`` drives it anyway."""
    other = str(MODELS / "arm5_locked3.yaml")
    out = tmp_path / "out"
    with Emulator(tmp_path / "device", duration=10 * BOUND) as emu:   # ended by SIGINT
        ctl = subprocess.run(
            _mbcdr("control", "--cables", other, "--device", emu.address, "--duration",
                   "0.2", "--out", str(out), "--no-figures", "--no-playback"),
            capture_output=True, text=True, env=_env(), timeout=BOUND)
        emu.proc.send_signal(signal.SIGINT)
        emu.proc.wait(BOUND)
        report = json.loads((tmp_path / "device" / "device.json").read_text())
    assert ctl.returncode == 2, ctl.stderr
    lines = ctl.stderr.strip().splitlines()
    assert len(lines) == 1 and "do not fit the model" in lines[0] and "--force" in lines[0]
    assert not out.exists()                               # no folder of its own either
    assert report["final_mode"] in ("PROTECTIVE_STOP", "IDLE")
    assert not report["started"]                          # no RUN command came
    with Emulator(tmp_path / "device2") as emu:
        forced = subprocess.run(
            _mbcdr("control", "--cables", other, "--device", emu.address, "--duration",
                   "0.2", "--out", str(out), "--no-figures", "--no-playback", "--force"),
            capture_output=True, text=True, env=_env(), timeout=BOUND)
    assert forced.returncode != 2, forced.stderr          # driven: not refused
    assert (out / "result.h5").is_file()


def test_command_datagram_of_a_stop_is_valid():
    """The stop the session sends is a valid command datagram (the emulator's validator)."""
    from mbcdr_pin.device import Validator

    c = CommandMessage(3)
    c.mode = int(Mode.PROTECTIVE_STOP)
    c.advance()
    v = Validator(CommandMessage(3))
    assert v.feed(c.encode()) and v.message.mode == Mode.PROTECTIVE_STOP
