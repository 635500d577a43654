"""The device protocol: layouts, CRC, the validator's classes, the C header, the UDP link.

The layouts are checked against offsets written here from ``docs/protocol.md`` (by hand,
not read from the module), against an independent bitwise CRC-32, against bytes a C
program writes through ``mbcdr_protocol.h``, and by property-based round trips.
"""

from __future__ import annotations

import math
import re
import shutil
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mbcdr_pin.device import (
    HEADER_FILE,
    MAX_WINCHES,
    REJECTIONS,
    CommandMessage,
    DeviceStatus,
    Limits,
    Mode,
    SensorMessage,
    UdpLink,
    Validator,
    WinchStatus,
    command_size,
    crc32,
    parse_address,
    sensor_size,
)
from mbcdr_pin.device.protocol import example_messages, hexdump
from mbcdr_pin.exceptions import ConfigError

DOC = Path(__file__).resolve().parents[1] / "docs" / "protocol.md"

# the layouts of docs/protocol.md, typed from the tables
HEAD = "<IBBBBIIQ"            # magic version kind m mode seq status|ack stamp_ns
SENSOR_WINCH = "<ddddII"      # position velocity effort tension status applied
COMMAND_WINCH = "<d"          # effort
U32 = 1 << 32


def PROPERTY(max_examples: int) -> settings:  # noqa: N802 - used as a decorator
    """Hypothesis settings: reproducible examples, no example database on disk."""
    return settings(max_examples=max_examples, deadline=None, derandomize=True,
                    database=None)


def bitwise_crc32(data: bytes) -> int:
    """CRC-32/ISO-HDLC from its definition: reflected 0xEDB88320, init and xorout all ones."""
    crc = 0xFFFFFFFF
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = (crc >> 1) ^ (0xEDB88320 if crc & 1 else 0)
    return crc ^ 0xFFFFFFFF


def seal(data: bytes | bytearray) -> bytes:
    """The datagram with its last 4 bytes replaced by the CRC of the others.

    zlib's CRC, which test_crc_check_value checks against :func:`bitwise_crc32`.
    """
    body = bytes(data[:-4])
    return body + struct.pack("<I", zlib.crc32(body))


def sensor(m: int = 3, seq: int = 10) -> SensorMessage:
    s = SensorMessage(m)
    s.seq, s.stamp_ns, s.mode, s.status = seq, 5_000, Mode.RUN, DeviceStatus.BRAKE
    s.position[:] = np.linspace(-1.0, 2.0, m)
    s.velocity[:] = 0.5
    s.effort[:] = -0.25
    s.tension[:] = np.arange(m) + 20.0
    s.winch_status[:] = WinchStatus.BRAKE
    s.encode()
    return s


def command(m: int = 3, seq: int = 10) -> CommandMessage:
    c = CommandMessage(m)
    c.seq, c.ack, c.stamp_ns, c.mode = seq, 9, 6_000, Mode.RUN
    c.effort[:] = np.linspace(0.1, 0.3, m)
    c.encode()
    return c


def snapshot(v: Validator) -> tuple:
    msg = v.message
    return bytes(msg.buffer), msg.seq, msg.mode, msg.stamp_ns, v.last_seq, v.accepted, v.lost


# --------------------------------------------------------------------------- CRC, sizes

def test_crc_check_value() -> None:
    assert crc32(b"123456789") == 0xCBF43926
    assert bitwise_crc32(b"123456789") == 0xCBF43926
    rng = np.random.default_rng(1)
    for n in (0, 1, 7, 188, 1308):
        data = rng.bytes(n)
        assert crc32(data) == bitwise_crc32(data)


def test_sizes_by_hand() -> None:
    # header 24, sensor winch 4 x 8 + 2 x 4 = 40, command winch 8, CRC 4
    assert sensor_size(4) == 24 + 4 * 40 + 4 == 188
    assert command_size(4) == 24 + 4 * 8 + 4 == 60
    assert SensorMessage(MAX_WINCHES).size == 1308 < 1472  # one Ethernet frame
    for m in (0, MAX_WINCHES + 1, 2.0, True):
        with pytest.raises(ConfigError, match="number of winches"):
            SensorMessage(m)  # type: ignore[arg-type]


def test_arrays_are_views_of_the_datagram() -> None:
    s = SensorMessage(4)
    s.position[2] = 1.5
    view = s.encode()
    # winch 2's position sits at 24 + 2*40 = 104: 1.5 is 0x3FF8000000000000
    assert bytes(view[104:112]) == bytes.fromhex("000000000000f83f")
    assert np.shares_memory(s.tension, s.buffer)


# --------------------------------------------------------------------------- example

def _doc_block(name: str) -> str:
    text = DOC.read_text()
    found = re.search(rf"<!-- example:{name} -->\s*```text\n(.*?)```", text, re.S)
    assert found, f"docs/protocol.md has no example block {name!r}"
    return found.group(1).strip()


def test_documented_examples_are_current() -> None:
    s, c = example_messages()
    assert _doc_block("sensor") == hexdump(s.encode())
    assert _doc_block("command") == hexdump(c.encode())


def test_documented_sensor_example_decodes_to_its_values() -> None:
    raw = bytes.fromhex(" ".join(line[6:] for line in _doc_block("sensor").splitlines()))
    assert len(raw) == 24 + 2 * 40 + 4
    assert raw[:4] == b"MCDR"
    assert struct.unpack_from(HEAD, raw, 0) == (0x5244434D, 1, 1, 2, 1, 7, 0, 10**9)
    assert struct.unpack_from(SENSOR_WINCH, raw, 24) == (1.5, 2.0, 0.5, 40.0, 0, 6)
    assert struct.unpack_from(SENSOR_WINCH, raw, 64) == (-0.25, 0.0, -1.0, 100.0, 4, 6)
    assert struct.unpack_from("<I", raw, 104)[0] == bitwise_crc32(raw[:104])
    cmd = bytes.fromhex(" ".join(line[6:] for line in _doc_block("command").splitlines()))
    assert struct.unpack_from(HEAD, cmd, 0) == (0x5244434D, 1, 2, 2, 1, 8, 7, 1_000_250_000)
    assert struct.unpack_from("<dd", cmd, 24) == (0.75, -1.5)
    assert struct.unpack_from("<I", cmd, 40)[0] == bitwise_crc32(cmd[:40])


# --------------------------------------------------------------------------- round trips

def _floats(bound: float) -> st.SearchStrategy[float]:
    return st.floats(-bound, bound, allow_nan=False, allow_infinity=False)


@st.composite
def sensor_fields(draw: st.DrawFn) -> dict:
    m = draw(st.integers(1, MAX_WINCHES))
    lim = Limits()

    def column(bound: float) -> list[float]:
        return draw(st.lists(_floats(bound), min_size=m, max_size=m))

    return {
        "m": m, "seq": draw(st.integers(0, U32 - 1)), "stamp_ns": draw(st.integers(0, 2**64 - 1)),
        "mode": draw(st.sampled_from(list(Mode))),
        "status": draw(st.integers(0, 0x1F)),
        "position": column(lim.position), "velocity": column(lim.velocity),
        "effort": column(lim.effort), "tension": column(lim.tension),
        "winch_status": draw(st.lists(st.integers(0, 0x1F), min_size=m, max_size=m)),
        "applied": draw(st.lists(st.integers(0, U32 - 1), min_size=m, max_size=m)),
    }


@pytest.mark.slow
@PROPERTY(max_examples=150)
@given(sensor_fields())
def test_sensor_round_trip(f: dict) -> None:
    s = SensorMessage(f["m"])
    s.seq, s.stamp_ns, s.mode, s.status = f["seq"], f["stamp_ns"], f["mode"], f["status"]
    for name in ("position", "velocity", "effort", "tension", "winch_status", "applied"):
        getattr(s, name)[:] = f[name]
    raw = bytes(s.encode())
    # the bytes, read with the documented layout
    assert struct.unpack_from(HEAD, raw, 0) == (0x5244434D, 1, 1, f["m"], f["mode"], f["seq"],
                                                 f["status"], f["stamp_ns"])
    for j in range(f["m"]):
        assert struct.unpack_from(SENSOR_WINCH, raw, 24 + 40 * j) == (
            f["position"][j], f["velocity"][j], f["effort"][j], f["tension"][j],
            f["winch_status"][j], f["applied"][j])
    assert struct.unpack_from("<I", raw, len(raw) - 4)[0] == bitwise_crc32(raw[:-4])
    # and through the validator into another message
    v = Validator(SensorMessage(f["m"]))
    assert v.feed(raw), v.counts()
    r = v.message
    assert (r.seq, r.stamp_ns, r.mode, r.status) == (f["seq"], f["stamp_ns"], f["mode"],
                                                     f["status"])
    for name in ("position", "velocity", "effort", "tension", "winch_status", "applied"):
        assert getattr(r, name).tolist() == list(f[name])


@pytest.mark.slow
@PROPERTY(max_examples=150)
@given(m=st.integers(1, MAX_WINCHES), seq=st.integers(0, U32 - 1),
       ack=st.integers(0, U32 - 1), stamp=st.integers(0, 2**64 - 1),
       mode=st.sampled_from([Mode.RUN, Mode.HOLD, Mode.PROTECTIVE_STOP, Mode.ESTOP]),
       data=st.data())
def test_command_round_trip(m: int, seq: int, ack: int, stamp: int, mode: Mode,
                            data: st.DataObject) -> None:
    effort = data.draw(st.lists(_floats(Limits().effort), min_size=m, max_size=m))
    c = CommandMessage(m)
    c.seq, c.ack, c.stamp_ns, c.mode = seq, ack, stamp, mode
    c.effort[:] = effort
    raw = bytes(c.encode())
    assert len(raw) == 24 + 8 * m + 4
    assert struct.unpack_from(HEAD, raw, 0) == (0x5244434D, 1, 2, m, mode, seq, ack, stamp)
    assert list(struct.unpack_from(f"<{m}d", raw, 24)) == effort
    v = Validator(CommandMessage(m))
    assert v.feed(raw), v.counts()
    r = v.message
    assert (r.seq, r.ack, r.stamp_ns, r.mode) == (seq, ack, stamp, mode)
    assert r.effort.tolist() == effort


# --------------------------------------------------------------------------- rejections

def _patched(raw: bytes, offset: int, fmt: str, value: object, *, reseal: bool = True) -> bytes:
    b = bytearray(raw)
    struct.pack_into(fmt, b, offset, value)
    return seal(b) if reseal else bytes(b)


def _bad_sensor_datagrams() -> list[tuple[str, bytes]]:
    raw = bytes(sensor(3, seq=20).encode())   # 24 + 120 + 4 = 148 bytes
    other_m = bytes(sensor(4, seq=20).encode())
    flipped = bytearray(raw)
    flipped[30] ^= 0x10
    return [
        ("size", b""), ("size", raw[:3]), ("size", raw[:-1]), ("size", raw + b"\0"),
        ("size", raw[:27]),
        ("magic", _patched(raw, 0, "<I", 0x5244434E)),
        ("version", _patched(raw, 4, "<B", 2)),
        ("version", _patched(raw, 4, "<B", 0)),
        ("kind", bytes(command(3, seq=20).encode())),
        ("kind", _patched(raw, 5, "<B", 9)),
        ("winches", other_m),
        ("winches", _patched(raw, 6, "<B", 2)),   # 148 bytes but m = 2
        ("crc", bytes(flipped)),
        ("crc", _patched(raw, 144, "<I", bitwise_crc32(raw[:144]) ^ 1, reseal=False)),
        ("non_finite", _patched(raw, 24, "<d", math.nan)),              # winch 0 position
        ("non_finite", _patched(raw, 64 + 8, "<d", math.inf)),          # winch 1 velocity
        ("non_finite", _patched(raw, 104 + 24, "<d", -math.inf)),       # winch 2 tension
        ("out_of_range", _patched(raw, 24, "<d", 1.0e5 * (1 + 2**-52))),
        ("out_of_range", _patched(raw, 64 + 16, "<d", -1.0e4 * 1.001)),  # effort
        ("out_of_range", _patched(raw, 7, "<B", 5)),                    # mode
        ("out_of_range", _patched(raw, 12, "<I", 1 << 5)),              # device bit
        ("out_of_range", _patched(raw, 104 + 32, "<I", 1 << 31)),       # winch bit
        # an undefined winch bit beside the largest applied seq (the word is masked)
        ("out_of_range", _patched(raw, 64 + 32, "<Q", (U32 - 1) << 32 | 1 << 5)),
        ("repeated", raw),
        ("stale", bytes(sensor(3, seq=19).encode())),
        ("stale", bytes(sensor(3, seq=20 + 2**31).encode())),
    ]


@pytest.mark.parametrize("cause,raw", _bad_sensor_datagrams())
def test_each_class_is_rejected_and_counted(cause: str, raw: bytes) -> None:
    v = Validator(SensorMessage(3))
    assert v.feed(bytes(sensor(3, seq=20).encode()))
    before = snapshot(v)
    assert not v.feed(raw)
    counts = v.counts()
    assert counts[cause] == 1 and v.rejected == 1, counts
    assert snapshot(v) == before


def test_command_classes() -> None:
    v = Validator(CommandMessage(3), Limits(effort=2.0))
    raw = bytes(command(3, seq=5).encode())
    bad = [("out_of_range", _patched(raw, 7, "<B", int(Mode.IDLE))),   # not a command mode
           ("out_of_range", _patched(raw, 32, "<d", 2.0 + 2**-51)),    # above Limits.effort
           ("non_finite", _patched(raw, 24, "<d", math.nan)),
           ("kind", bytes(sensor(3, seq=5).encode()))]
    for cause, data in bad:
        assert not v.feed(data)
        assert v.counts()[cause] >= 1, (cause, v.counts())
    assert v.last_seq is None and v.accepted == 0
    assert v.feed(_patched(raw, 32, "<d", 2.0))   # the limit itself is in range
    assert v.message.effort[1] == 2.0


@PROPERTY(max_examples=300)
@given(x=st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True),
       field=st.integers(0, 3), negative_nan=st.booleans())
def test_value_check_agrees_with_the_definition(x: float, field: int,
                                                negative_nan: bool) -> None:
    """A float passes exactly when it is finite and |x| <= its bound (here tested plainly)."""
    if math.isnan(x) and negative_nan:
        x = -x   # a NaN with its sign bit set
    bound = (1.0e5, 1.0e4, 1.0e4, 1.0e5)[field]
    s = sensor(2, seq=1)
    getattr(s, ("position", "velocity", "effort", "tension")[field])[1] = x
    v = Validator(SensorMessage(2))
    accepted = v.feed(bytes(s.encode()))
    assert accepted == (math.isfinite(x) and abs(x) <= bound)
    if not accepted:
        assert v.counts()["non_finite" if not math.isfinite(x) else "out_of_range"] == 1


@pytest.mark.parametrize("bound", [1.0e4, 10000])   # a bound given as an int, too
def test_value_check_at_the_bounds(bound: float) -> None:
    v = Validator(CommandMessage(1), Limits(effort=bound))
    c = command(1, seq=0)
    for k, (x, ok) in enumerate([(1.0e4, True), (-1.0e4, True), (-0.0, True), (5e-324, True),
                                 (math.nextafter(1.0e4, math.inf), False),
                                 (math.nextafter(-1.0e4, -math.inf), False),
                                 (math.inf, False), (-math.nan, False)]):
        c.seq = k
        c.effort[0] = x
        assert v.feed(bytes(c.encode())) == ok, x


def test_sequence_rule_with_wrap_around() -> None:
    v = Validator(SensorMessage(2))
    assert v.feed(bytes(sensor(2, seq=U32 - 2).encode()))   # any first number
    assert v.feed(bytes(sensor(2, seq=U32 - 1).encode()))
    assert v.feed(bytes(sensor(2, seq=1).encode()))          # wrapped; 0 was lost
    assert v.lost == 1
    assert not v.feed(bytes(sensor(2, seq=U32 - 1).encode()))  # 2 behind, across the wrap
    assert not v.feed(bytes(sensor(2, seq=1).encode()))
    assert v.counts()["stale"] == 1 and v.counts()["repeated"] == 1
    # d = 2^31 is behind (stale), d = 2^31 - 1 ahead
    assert not v.feed(bytes(sensor(2, seq=1 + 2**31).encode()))
    assert v.feed(bytes(sensor(2, seq=2**31).encode()))
    assert v.lost == 1 + (2**31 - 2)
    v.reset()
    assert v.counts() == dict.fromkeys((*REJECTIONS, "accepted", "lost"), 0)
    assert v.feed(bytes(sensor(2, seq=3).encode()))          # a new session starts anywhere


def test_advance_wraps() -> None:
    """A sensor datagram's seq wraps to 0; a command's to 1 (0 is a winch's "applied
    none"), and a device's validator counts the skipped 0 as one lost."""
    s = SensorMessage(1)
    s.seq = U32 - 2
    assert [s.advance() for _ in range(3)] == [U32 - 1, 0, 1]
    c = CommandMessage(1)
    c.seq = U32 - 2
    assert [c.advance() for _ in range(3)] == [U32 - 1, 1, 2]
    v = Validator(CommandMessage(1))
    c.seq = U32 - 2
    for _ in range(3):
        c.advance()
        assert v.feed(bytes(c.encode()))
    assert v.lost == 1 and v.accepted == 3


def test_a_rejected_datagram_does_not_advance_the_sequence() -> None:
    v = Validator(SensorMessage(2))
    assert v.feed(bytes(sensor(2, seq=4).encode()))
    good = bytes(sensor(2, seq=5).encode())
    assert not v.feed(good[:-1] + bytes([good[-1] ^ 0xFF]))  # seq 5 with a bad CRC
    assert v.feed(good)
    assert v.lost == 0


# --------------------------------------------------------------------------- garbage

@pytest.mark.slow
def test_twenty_thousand_bad_datagrams_change_nothing() -> None:
    m = 4
    rng = np.random.default_rng(20_000)
    v = Validator(SensorMessage(m))
    history = [bytes(sensor(m, seq=s).encode()) for s in range(100, 110)]
    for raw in history:
        assert v.feed(raw)
    before = snapshot(v)
    valid = history[-1]
    size = len(valid)
    n = 20_000
    for i in range(n):
        kind = i % 5
        if kind == 0:       # random bytes of a random length
            data = rng.bytes(int(rng.integers(0, 2 * size)))
        elif kind == 1:     # the right prefix and size, random rest
            data = valid[:8] + rng.bytes(size - 8)
        elif kind == 2:     # the right prefix, random body with a correct CRC
            data = seal(valid[:8] + rng.bytes(size - 8))
        elif kind == 3:     # a valid datagram with 1 to 8 bits flipped
            b = bytearray(valid)
            for pos in rng.integers(0, size * 8, int(rng.integers(1, 9))):
                b[pos // 8] ^= 1 << (pos % 8)
            data = bytes(b)  # (two flips of one bit give a replay: repeated)
        else:               # a replay of an earlier good one, cut or extended
            data = history[int(rng.integers(0, len(history)))]
            cut = int(rng.integers(-3, 4))
            data = data[:cut] if cut < 0 else data + rng.bytes(cut)
        assert not v.feed(data), (i, data.hex())
    assert v.rejected == n
    assert snapshot(v) == before
    counts = v.counts()
    assert counts["crc"] > 0 and counts["size"] > 0 and counts["magic"] > 0
    assert counts["repeated"] + counts["stale"] > 0
    assert counts["non_finite"] + counts["out_of_range"] > 0
    assert v.feed(bytes(sensor(m, seq=110).encode()))  # and a good one still gets through


# --------------------------------------------------------------------------- C header

C_PROGRAM = r"""
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "mbcdr_protocol.h"

MBCDR_SENSOR_DATAGRAM(sensor_t, M);
MBCDR_COMMAND_DATAGRAM(command_t, M);
MBCDR_STATIC_ASSERT(sizeof(sensor_t) == MBCDR_SENSOR_SIZE(M), "sensor datagram size");
MBCDR_STATIC_ASSERT(sizeof(command_t) == MBCDR_COMMAND_SIZE(M), "command datagram size");

static int put(const char *path, const void *p, size_t n) {
    FILE *f = fopen(path, "wb");
    if (!f || fwrite(p, 1, n, f) != n) return 1;
    return fclose(f);
}
static int get(const char *path, void *p, size_t n) {
    FILE *f = fopen(path, "rb");
    if (!f || fread(p, 1, n, f) != n) return 1;
    return fclose(f);
}

int main(int argc, char **argv) {
    sensor_t s;
    command_t c;
    if (argc == 2 && strcmp(argv[1], "crc") == 0) {
        printf("%08x\n", (unsigned)mbcdr_crc32("123456789", 9));
        return 0;
    }
    if (argc != 4) return 2;
    if (strcmp(argv[1], "write") == 0) {
        memset(&s, 0, sizeof s);
        memset(&c, 0, sizeof c);
        s.header.magic = MBCDR_MAGIC;
        s.header.version = MBCDR_VERSION;
        s.header.kind = MBCDR_KIND_SENSOR;
        s.header.m = M;
        s.header.mode = MBCDR_MODE_HOLD;
        s.header.seq = 0xFFFFFFFEu;
        s.header.status = MBCDR_DEVICE_BRAKE | MBCDR_DEVICE_WATCHDOG;
        s.header.stamp_ns = 123456789012345ull;
        for (int j = 0; j < M; ++j) {
            s.winch[j].position = 1.0 / (j + 3);
            s.winch[j].velocity = -0.1 * (j + 1);
            s.winch[j].effort = 3.0 / (1 << (j % 20));
            s.winch[j].tension = 10.0 + j * 1e-3;
            s.winch[j].status = (uint32_t)(j % 32);
            s.winch[j].applied = 0xFFFFFF00u + (uint32_t)j;
        }
        mbcdr_seal(&s, sizeof s);
        c.header.magic = MBCDR_MAGIC;
        c.header.version = MBCDR_VERSION;
        c.header.kind = MBCDR_KIND_COMMAND;
        c.header.m = M;
        c.header.mode = MBCDR_MODE_ESTOP;
        c.header.seq = 42u;
        c.header.ack = 0xFFFFFFFEu;
        c.header.stamp_ns = 987654321ull;
        for (int j = 0; j < M; ++j) c.winch[j].effort = -1.0 / (j + 7);
        mbcdr_seal(&c, sizeof c);
        return put(argv[2], &s, sizeof s) || put(argv[3], &c, sizeof c);
    }
    if (strcmp(argv[1], "read") == 0) {
        if (get(argv[2], &s, sizeof s) || get(argv[3], &c, sizeof c)) return 3;
        printf("sensor_crc_ok %d\ncommand_crc_ok %d\n", mbcdr_crc_ok(&s, sizeof s),
               mbcdr_crc_ok(&c, sizeof c));
        printf("s %u %u %u %u %u %u %u %llu\n", (unsigned)s.header.magic,
               (unsigned)s.header.version, (unsigned)s.header.kind, (unsigned)s.header.m,
               (unsigned)s.header.mode, (unsigned)s.header.seq, (unsigned)s.header.status,
               (unsigned long long)s.header.stamp_ns);
        for (int j = 0; j < M; ++j)
            printf("w %a %a %a %a %u %u\n", s.winch[j].position, s.winch[j].velocity,
                   s.winch[j].effort, s.winch[j].tension, (unsigned)s.winch[j].status,
                   (unsigned)s.winch[j].applied);
        printf("c %u %u %u %u %u %u %u %llu\n", (unsigned)c.header.magic,
               (unsigned)c.header.version, (unsigned)c.header.kind, (unsigned)c.header.m,
               (unsigned)c.header.mode, (unsigned)c.header.seq, (unsigned)c.header.ack,
               (unsigned long long)c.header.stamp_ns);
        for (int j = 0; j < M; ++j) printf("e %a\n", c.winch[j].effort);
        return 0;
    }
    return 2;
}
"""


def _compiler() -> str | None:
    return shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")


@pytest.fixture(scope="module", params=[1, 5, MAX_WINCHES])
def c_program(request: pytest.FixtureRequest,
              tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, int]:
    cc = _compiler()
    if cc is None:
        pytest.skip("no C compiler (cc, gcc, clang); test_header_constants still runs")
    m = request.param
    work = tmp_path_factory.mktemp(f"c{m}")
    (work / "check.c").write_text(C_PROGRAM)
    exe = work / "check"
    subprocess.run([cc, "-std=c11", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O1",
                    f"-DM={m}", f"-I{HEADER_FILE.parent}", str(work / "check.c"), "-o",
                    str(exe)], check=True, capture_output=True, timeout=60)
    return exe, m


def test_c_crc_check_value(c_program: tuple[Path, int]) -> None:
    exe, _ = c_program
    out = subprocess.run([str(exe), "crc"], check=True, capture_output=True, text=True,
                         timeout=10).stdout
    assert out.strip() == "cbf43926"


def test_c_writes_what_python_reads(c_program: tuple[Path, int], tmp_path: Path) -> None:
    exe, m = c_program
    subprocess.run([str(exe), "write", str(tmp_path / "s.bin"), str(tmp_path / "c.bin")],
                   check=True, timeout=10)
    vs = Validator(SensorMessage(m))
    assert vs.feed((tmp_path / "s.bin").read_bytes()), vs.counts()   # zlib's CRC agrees
    s = vs.message
    assert (s.seq, s.mode, s.status, s.stamp_ns) == (
        0xFFFFFFFE, Mode.HOLD, DeviceStatus.BRAKE | DeviceStatus.WATCHDOG, 123456789012345)
    j = np.arange(m)
    assert s.position.tolist() == (1.0 / (j + 3)).tolist()
    assert s.velocity.tolist() == (-0.1 * (j + 1)).tolist()
    assert s.effort.tolist() == (3.0 / 2.0 ** (j % 20)).tolist()
    assert s.tension.tolist() == (10.0 + j * 1e-3).tolist()
    assert s.winch_status.tolist() == (j % 32).tolist()
    assert s.applied.tolist() == (0xFFFFFF00 + j).tolist()
    vc = Validator(CommandMessage(m))
    assert vc.feed((tmp_path / "c.bin").read_bytes()), vc.counts()
    c = vc.message
    assert (c.seq, c.ack, c.mode, c.stamp_ns) == (42, 0xFFFFFFFE, Mode.ESTOP, 987654321)
    assert c.effort.tolist() == (-1.0 / (j + 7)).tolist()


def test_python_writes_what_c_reads(c_program: tuple[Path, int], tmp_path: Path) -> None:
    exe, m = c_program
    rng = np.random.default_rng(m)
    s = SensorMessage(m)
    s.seq, s.stamp_ns, s.mode, s.status = 77, 2**63 + 5, Mode.PROTECTIVE_STOP, 0x11
    for name in ("position", "velocity", "effort", "tension"):
        getattr(s, name)[:] = rng.normal(size=m) * 100
    s.winch_status[:] = rng.integers(0, 32, m)
    s.applied[:] = rng.integers(0, U32, m)
    c = CommandMessage(m)
    c.seq, c.ack, c.stamp_ns, c.mode = U32 - 1, 77, 31, Mode.RUN
    c.effort[:] = rng.normal(size=m)
    (tmp_path / "s.bin").write_bytes(s.encode())
    (tmp_path / "c.bin").write_bytes(c.encode())
    out = subprocess.run([str(exe), "read", str(tmp_path / "s.bin"), str(tmp_path / "c.bin")],
                         check=True, capture_output=True, text=True, timeout=10).stdout
    lines = out.splitlines()
    assert lines[0] == "sensor_crc_ok 1" and lines[1] == "command_crc_ok 1"
    assert lines[2].split()[1:] == [str(x) for x in (0x5244434D, 1, 1, m, 3, 77, 0x11,
                                                     2**63 + 5)]
    for j, line in enumerate(lines[3:3 + m]):
        w = line.split()[1:]
        assert [float.fromhex(x) for x in w[:4]] == [
            s.position[j], s.velocity[j], s.effort[j], s.tension[j]]
        assert w[4:] == [str(s.winch_status[j]), str(s.applied[j])]
    assert lines[3 + m].split()[1:] == [str(x) for x in (0x5244434D, 1, 2, m, 1, U32 - 1, 77,
                                                         31)]
    assert [float.fromhex(x.split()[1]) for x in lines[4 + m:]] == c.effort.tolist()


def test_header_constants_and_offsets() -> None:
    """Parsed from the header text (runs without a compiler too)."""
    text = HEADER_FILE.read_text()

    def macro(name: str) -> int:
        found = re.search(rf"#define {name} \(?(0x[0-9A-Fa-f]+|\d+)u?(?: << (\d+))?", text)
        assert found, name
        value = int(found.group(1), 0)
        return value << int(found.group(2)) if found.group(2) else value

    assert macro("MBCDR_MAGIC") == 0x5244434D
    assert macro("MBCDR_VERSION") == 1 and macro("MBCDR_MAX_WINCHES") == MAX_WINCHES
    for mode in Mode:
        assert macro(f"MBCDR_MODE_{mode.name}") == mode
    for bit in DeviceStatus:
        assert macro(f"MBCDR_DEVICE_{bit.name}") == bit
    for bit in WinchStatus:
        assert macro(f"MBCDR_WINCH_{bit.name}") == bit
    assert macro("MBCDR_DEVICE_BITS") == sum(DeviceStatus)
    assert macro("MBCDR_WINCH_BITS") == sum(WinchStatus)
    offsets = {(t, f): int(n) for t, f, n in re.findall(
        r"offsetof\(mbcdr_(\w+)_t, (\w+)\) == (\d+)", text)}
    sizes = {t: int(n) for t, n in re.findall(r"sizeof\(mbcdr_(\w+)_t\) == (\d+)", text)}
    # the documented offsets (docs/protocol.md), typed here
    assert offsets == {
        ("sensor_header", "version"): 4, ("sensor_header", "kind"): 5,
        ("sensor_header", "m"): 6, ("sensor_header", "mode"): 7, ("sensor_header", "seq"): 8,
        ("sensor_header", "status"): 12, ("sensor_header", "stamp_ns"): 16,
        ("sensor_winch", "velocity"): 8, ("sensor_winch", "effort"): 16,
        ("sensor_winch", "tension"): 24, ("sensor_winch", "status"): 32,
        ("sensor_winch", "applied"): 36,
        ("command_header", "ack"): 12, ("command_header", "stamp_ns"): 16}
    assert sizes == {"sensor_header": 24, "sensor_winch": 40, "command_header": 24,
                     "command_winch": 8}
    s = SensorMessage(1).records.dtype
    for (t, f), n in offsets.items():
        if t == "sensor_winch":
            assert s.fields[f][1] == n
    assert s.itemsize == 40 and CommandMessage(1).records.dtype.itemsize == 8


# --------------------------------------------------------------------------- UDP link

def test_parse_address() -> None:
    assert parse_address("127.0.0.1:9000") == ("127.0.0.1", 9000)
    for bad in ("localhost:9000", "127.0.0.1", "127.0.0.1:70000", "1.2.3:5", ":5", "x"):
        with pytest.raises(ConfigError, match="HOST:PORT"):
            parse_address(bad, key="--listen")


def test_udp_link_on_loopback() -> None:
    with UdpLink(("127.0.0.1", 0)) as device, UdpLink(("127.0.0.1", 0)) as controller:
        assert controller.address[0] == "127.0.0.1" and controller.address[1] > 0
        v = Validator(SensorMessage(2))
        assert controller.recv_into(v.buffer) is None       # nothing waits: no blocking
        device.connect(controller.address)
        s = sensor(2, seq=1)
        assert device.send(s.encode())
        assert controller.wait(5.0)
        n = controller.recv_into(v.buffer, learn_peer=True)
        assert n == s.size and v.submit(n)
        assert v.message.position.tolist() == s.position.tolist()
        assert controller.peer == device.address
        device.send(bytes(s.encode()) + b"xx")               # too long: cut, and a size error
        assert controller.wait(5.0)
        n = controller.recv_into(v.buffer)
        assert n == s.size + 1 and not v.submit(n) and v.counts()["size"] == 1
        c = command(2, seq=1)
        assert controller.send(c.encode())
        assert device.wait(5.0)
        vc = Validator(CommandMessage(2))
        got = device.recv_into(vc.buffer)
        assert got is not None and vc.submit(got)


def test_bind_failure_is_a_config_error() -> None:
    with UdpLink(("127.0.0.1", 0)) as a, pytest.raises(ConfigError, match="cannot bind"):
        UdpLink(a.address)


def test_zlib_is_the_crc() -> None:
    assert zlib.crc32(b"") == crc32(b"") == 0


def test_the_package_imports_nothing_above_it() -> None:
    code = ("import sys, mbcdr_pin.device\n"
            "print(' '.join(sorted(m for m in sys.modules if m.startswith('mbcdr_pin'))))\n"
            "print('pinocchio' in sys.modules, 'scipy' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                         text=True, timeout=60, cwd=Path(__file__).resolve().parents[1]).stdout
    modules, heavy = out.splitlines()
    assert set(modules.split()) == {
        "mbcdr_pin", "mbcdr_pin.exceptions", "mbcdr_pin.device", "mbcdr_pin.device.link",
        "mbcdr_pin.device.protocol", "mbcdr_pin.device.validator"}
    assert heavy == "False False"


def _doc_code(name: str, lang: str) -> str:
    found = re.search(rf"<!-- example:{name} -->\s*```{lang}\n(.*?)```", DOC.read_text(), re.S)
    assert found, f"docs/protocol.md has no {lang} block {name!r}"
    return found.group(1)


def test_documented_python_example_runs() -> None:
    out = subprocess.run([sys.executable, "-c", _doc_code("python", "python")], check=True,
                         capture_output=True, text=True, timeout=60,
                         cwd=Path(__file__).resolve().parents[1]).stdout
    assert "'accepted': 0" in out


def test_documented_c_example_compiles(tmp_path: Path) -> None:
    cc = _compiler()
    if cc is None:
        pytest.skip("no C compiler (cc, gcc, clang)")
    (tmp_path / "device.c").write_text(_doc_code("c", "c"))
    subprocess.run([cc, "-std=c11", "-Wall", "-Wextra", "-Werror", "-pedantic", "-c",
                    f"-I{HEADER_FILE.parent}", str(tmp_path / "device.c"), "-o",
                    str(tmp_path / "device.o")], check=True, capture_output=True, timeout=60)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_held_command_is_made_up_for_by_the_impulse_it_missed(seed):
    """A drive that holds the last command it received, under random losses of sensor
    datagrams (the session's tick runs but sends nothing) and of commands (sent, never
    received). With the session's compensation (HeldCommand), the impulse the drive
    applied over the run equals the impulse the controller's law asked for, tick by
    tick summed, once a last few ticks came through (no saturation here); without it,
    it does not. An applied command the session does not know is not made up for."""
    from mbcdr_pin.device.session import HeldCommand

    rng = np.random.default_rng(seed)
    m, K = 3, 400
    law = rng.normal(0.0, 1.0, (K, m))
    sensor_lost = rng.random(K) < 0.1
    command_lost = rng.random(K) < 0.1
    sensor_lost[:2] = sensor_lost[-5:] = command_lost[-5:] = False

    def run(compensate: bool) -> np.ndarray:
        held, drive = HeldCommand(m), np.zeros(m)     # the drive starts on a zero command
        applied = np.zeros((K, m))
        known = np.ones(m, dtype=bool)
        ok = False
        for k in range(K):
            send = not sensor_lost[k]
            tau = law[k].copy()
            if send and compensate and ok:
                tau = tau + held.compensation(drive, known)  # drive: applied over k-1..k
            held.meant(tau, send)
            ok = True
            if send and not command_lost[k]:
                drive = tau
            applied[k] = drive                               # over tick k..k+1
        return applied

    np.testing.assert_allclose(run(True).sum(axis=0), law.sum(axis=0), atol=1e-9)
    assert np.abs(run(False).sum(axis=0) - law.sum(axis=0)).max() > 0.1
    held = HeldCommand(m)
    held.meant(np.ones(m), True)
    held.meant(np.ones(m), False)
    c = held.compensation(np.zeros(m), np.array([True, False, True]))
    np.testing.assert_allclose(c, [2.0, 0.0, 2.0])
