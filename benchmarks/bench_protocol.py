"""Benchmark of the device protocol's hot path (``mbcdr_pin/device``).

Prints one JSON object: the datagram sizes for m winches, and the median over
``--repeat`` runs of the mean microseconds per message of

- ``sensor_encode_us``: fill a sensor message's arrays (4 x m floats) and encode it;
- ``sensor_validate_decode_us``: check one received sensor datagram (copied into the
  receive buffer, as ``recv_into`` leaves it) and copy it into the last good message;
- ``command_encode_us``, ``command_validate_decode_us``: the same for a command;
- ``reject_crc_us``: discard a datagram whose CRC is wrong;
- ``reject_value_us``: discard one with a NaN (the checks' slow path).

The received datagrams are encoded beforehand, one per call, with increasing sequence
numbers. ``load_1min`` is the machine's load average when the benchmark ran.

Usage::

    python benchmarks/bench_protocol.py [--m 4] [--number 20000] [--repeat 7]
"""

from __future__ import annotations

import argparse
import json
import os
import struct
import time
import zlib
from collections.abc import Callable
from statistics import median

import numpy as np

from mbcdr_pin.device import CommandMessage, Mode, SensorMessage, Validator


def per_call_us(run: Callable[[], None], number: int, repeat: int,
                setup: Callable[[], None] | None = None) -> float:
    """Median over ``repeat`` runs of ``run()`` (which makes ``number`` calls) [us/call]."""
    runs = []
    for _ in range(repeat):
        if setup is not None:
            setup()
        t0 = time.perf_counter_ns()
        run()
        runs.append((time.perf_counter_ns() - t0) / number / 1e3)
    return median(runs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--m", type=int, default=4, help="winches (default 4)")
    parser.add_argument("--number", type=int, default=20000, help="messages per run")
    parser.add_argument("--repeat", type=int, default=7, help="runs")
    args = parser.parse_args()
    m, n, rep = args.m, args.number, args.repeat
    rng = np.random.default_rng(0)
    q, dq, tau, t = (rng.normal(size=m) for _ in range(4))

    s = SensorMessage(m)
    s.mode = Mode.RUN

    def sensor_encode() -> None:
        for _ in range(n):
            s.advance()
            s.position[:] = q
            s.velocity[:] = dq
            s.effort[:] = tau
            s.tension[:] = t
            s.encode()

    c = CommandMessage(m)
    c.mode = Mode.RUN

    def command_encode() -> None:
        for _ in range(n):
            c.advance()
            c.effort[:] = tau
            c.encode()

    def stream(msg: SensorMessage | CommandMessage) -> list[bytes]:
        out = []
        for k in range(n):
            msg.seq = k
            out.append(bytes(msg.encode()))
        return out

    def receiver(msg: SensorMessage | CommandMessage) -> tuple[Callable[[], None], Validator]:
        data = stream(msg)
        v = Validator(type(msg)(m))
        size = msg.size

        def run() -> None:
            buf, submit = v.buffer, v.submit
            for d in data:
                buf[:size] = d   # what recv_into does
                submit(size)
            assert v.accepted == len(data), v.counts()

        return run, v

    s_run, s_valid = receiver(s)
    c_run, c_valid = receiver(c)

    bad = Validator(SensorMessage(m))
    s.encode()
    crc_bad = bytearray(s.buffer)
    crc_bad[-1] ^= 0xFF
    nan_bad = bytearray(s.buffer)
    struct.pack_into("<d", nan_bad, 24, float("nan"))
    struct.pack_into("<I", nan_bad, s.size - 4, zlib.crc32(nan_bad[:-4]))

    def rejecting(data: bytearray) -> Callable[[], None]:
        def run() -> None:
            bad.buffer[: s.size] = data
            for _ in range(n):
                bad.submit(s.size)
        return run

    result = {
        "m": m,
        "sensor_bytes": s.size,
        "command_bytes": c.size,
        "sensor_encode_us": per_call_us(sensor_encode, n, rep),
        "sensor_validate_decode_us": per_call_us(s_run, n, rep, s_valid.reset),
        "command_encode_us": per_call_us(command_encode, n, rep),
        "command_validate_decode_us": per_call_us(c_run, n, rep, c_valid.reset),
        "reject_crc_us": per_call_us(rejecting(crc_bad), n, rep),
        "reject_value_us": per_call_us(rejecting(nan_bad), n, rep),
        "rejected": bad.counts()["crc"] + bad.counts()["non_finite"],
        "load_1min": os.getloadavg()[0],
    }
    print(json.dumps({k: (round(v, 3) if isinstance(v, float) else v)
                      for k, v in result.items()}, indent=1))


if __name__ == "__main__":
    main()
