r"""The receiving side's gate: every datagram is checked before anything reads it.

A :class:`Validator` owns a receive buffer (:attr:`Validator.buffer`, one byte longer
than a good datagram so that a longer one is seen) and the last accepted message
(:attr:`Validator.message`). :meth:`Validator.submit` checks the bytes in the buffer in
the order below and stops at the first failure, which it counts under that class; only a
datagram that passes every check is copied into the message. A rejected datagram changes
nothing but its counter.

==================  ==================================================================
class               the datagram
==================  ==================================================================
``size``            is shorter than a header and a CRC, or (checked after ``winches``) not
                    the size its kind and m give
``magic``           does not start with b"MCDR"
``version``         has another protocol version than :data:`~.protocol.VERSION`
``kind``            is the other message (a command where a sensor one is expected)
``winches``         carries another number of winches than the receiver's m
``crc``             fails its CRC-32
``non_finite``      holds a NaN or an infinity in a float field
``out_of_range``    holds a value outside its range (:class:`Limits`), an unknown mode,
                    or an undefined status bit
``repeated``        has the sequence number of the last accepted one
``stale``           has an older sequence number than the last accepted one
==================  ==================================================================

**Sequence rule** (serial-number arithmetic on uint32, RFC 1982): with
:math:`d = (s - s_{last}) \bmod 2^{32}`, a datagram is newer when :math:`1 \le d < 2^{31}`
(accepted; :math:`d - 1` datagrams were lost on the way), repeated when :math:`d = 0`, and
stale when :math:`d \ge 2^{31}`. The first datagram after :meth:`Validator.reset` is
accepted with any number. A sender that restarts its counter is therefore seen as stale
until the receiver is reset (a new session).
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass
from typing import Final

import numpy as np

from ..exceptions import ConfigError
from .protocol import (
    COMMAND_MODES,
    CRC_SIZE,
    HEADER,
    HEADER_SIZE,
    MAGIC,
    VERSION,
    CommandMessage,
    DeviceStatus,
    Mode,
    SensorMessage,
    WinchStatus,
)

__all__ = ["REJECTIONS", "Limits", "Validator", "sequence_distance"]

#: The rejection classes (checked in the order of the table, size first and again after m).
REJECTIONS: Final = ("size", "magic", "version", "kind", "winches", "crc", "non_finite",
                     "out_of_range", "repeated", "stale")

_SEQ_MOD: Final = 1 << 32
_SEQ_HALF: Final = 1 << 31
_DEVICE_BITS: Final = int(sum(DeviceStatus))
_WINCH_BITS: Final = int(sum(WinchStatus))
assert _WINCH_BITS & (_WINCH_BITS + 1) == 0, "the winch bits must be contiguous from bit 0"
_ALL_BITS: Final = np.uint64(0xFFFFFFFFFFFFFFFF)
_NO_SIGN: Final = np.uint64(0x7FFFFFFFFFFFFFFF)
_SENSOR_MODES: Final = frozenset(int(m) for m in Mode)
_COMMAND_MODES: Final = frozenset(int(m) for m in COMMAND_MODES)
_CRC: Final = struct.Struct("<I")


def sequence_distance(seq: int, last: int) -> int:
    """:math:`(seq - last) \\bmod 2^{32}`: how far ``seq`` is ahead of ``last``."""
    return (seq - last) % _SEQ_MOD


@dataclass(frozen=True)
class Limits:
    """The largest magnitude a received float field may have (a plausibility range).

    These bound what a wire may carry, well above any winch; the robot's own limits
    (t_max, the drive's torque) are the supervisor's. Each range is ``[-x, x]``.

    Attributes:
        position: encoder angle [rad] (16 000 turns).
        velocity: winch velocity [rad/s] (about 95 000 rpm).
        effort: motor torque, measured or commanded [N m].
        tension: load-cell tension [N] (negative values are a load cell's offset).
    """

    position: float = 1.0e5
    velocity: float = 1.0e4
    effort: float = 1.0e4
    tension: float = 1.0e5

    def __post_init__(self) -> None:
        for name in ("position", "velocity", "effort", "tension"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and 0.0 < float(value) < float("inf")):
                raise ConfigError("a limit must be a positive finite number",
                                  key=f"limits.{name}", value=value)


class Validator:
    """Checks received datagrams of one kind and m, counts the bad ones, keeps the last good.

    Args:
        message: the message that receives every accepted datagram (a
            :class:`SensorMessage` on the controller, a :class:`CommandMessage` on the
            device); its kind and m are what this validator expects.
        limits: the float fields' ranges.

    Use: receive into :attr:`buffer` (``sock.recv_into(v.buffer)``), then
    ``v.submit(nbytes)``; or ``v.feed(data)`` for bytes from elsewhere.
    """

    def __init__(self, message: SensorMessage | CommandMessage,
                 limits: Limits | None = None) -> None:
        self.message = message
        self.limits = Limits() if limits is None else limits
        self.kind = int(message.kind)
        self.m = message.m
        self.size = message.size
        self.buffer = bytearray(self.size + 1)
        self._view = memoryview(self.buffer)
        self._body = self._view[: self.size - CRC_SIZE]
        if isinstance(message, SensorMessage):
            names: tuple[str, ...] = ("position", "velocity", "effort", "tension")
            self._modes = _SENSOR_MODES
        else:
            names = ("effort",)
            self._modes = _COMMAND_MODES
        # Each record as 64-bit words (sensor: the 4 floats, then status | applied << 32;
        # command: the effort). A non-negative double's bits, read as an unsigned integer,
        # grow with its value, and an infinity's and a NaN's lie above every finite one,
        # so |x| <= bound is (bits & ~sign) <= bits(bound) and the flags are in range when
        # the word is <= the defined (contiguous, low) bits: one comparison of the whole
        # record block checks finiteness, ranges and status bits (a sensor's applied,
        # any u32, is masked out of its word).
        n_words = message.records.dtype.itemsize // 8
        self._words = np.frombuffer(self.buffer, dtype="<u8", count=n_words * self.m,
                                    offset=HEADER_SIZE).reshape(self.m, n_words)
        self._floats = self._words.view("<f8")[:, : len(names)]
        bounds = np.array([getattr(self.limits, n) for n in names], dtype="<f8").view("<u8")
        mask, ceiling = np.full(n_words, _ALL_BITS), np.zeros(n_words, dtype=np.uint64)
        mask[: len(names)], ceiling[: len(names)] = _NO_SIGN, bounds
        if n_words > len(names):
            mask[len(names)] = 0xFFFFFFFF             # status; applied is any u32
            ceiling[len(names)] = _WINCH_BITS
        self._mask, self._ceiling = mask, ceiling
        self._masked = np.empty(self._words.shape, dtype=np.uint64)
        self._within = np.empty(self._words.shape, dtype=bool)
        self._sensor = isinstance(message, SensorMessage)
        self.reset()

    def reset(self) -> None:
        """Forget the last sequence number and zero every counter (a new session)."""
        self._last: int | None = None
        self._counts = dict.fromkeys(REJECTIONS, 0)
        self.accepted = 0
        self.lost = 0

    @property
    def rejected(self) -> int:
        """Datagrams rejected since :meth:`reset`."""
        return sum(self._counts.values())

    @property
    def last_seq(self) -> int | None:
        """The sequence number of the last accepted datagram (``None``: none yet)."""
        return self._last

    def counts(self) -> dict[str, int]:
        """The rejections per class, then ``accepted`` and ``lost`` (gaps in sequence)."""
        out = dict(self._counts)
        out["accepted"] = self.accepted
        out["lost"] = self.lost
        return out

    def feed(self, data: bytes | bytearray | memoryview) -> bool:
        """Check ``data``, copied into :attr:`buffer` and cut to it as a socket would."""
        n = min(len(data), len(self.buffer))
        self._view[:n] = data[:n]
        return self.submit(n)

    def submit(self, nbytes: int) -> bool:
        """Check the ``nbytes`` received into :attr:`buffer`; True if accepted.

        An accepted datagram is copied into :attr:`message`; a rejected one is counted
        under its class (:data:`REJECTIONS`) and changes nothing else.
        """
        cause = self._check(nbytes)
        if cause is not None:
            self._counts[cause] += 1
            return False
        self.message.decode_from(self._view)
        seq = self.message.seq
        if self._last is not None:
            self.lost += sequence_distance(seq, self._last) - 1
        self._last = seq
        self.accepted += 1
        return True

    def _check(self, nbytes: int) -> str | None:
        if not HEADER_SIZE + CRC_SIZE <= nbytes <= len(self.buffer):
            return "size"
        magic, version, kind, m, mode, seq, word, _ = HEADER.unpack_from(self.buffer, 0)
        if magic != MAGIC:
            return "magic"
        if version != VERSION:
            return "version"
        if kind != self.kind:
            return "kind"
        if m != self.m:
            return "winches"
        if nbytes != self.size:
            return "size"
        if zlib.crc32(self._body) != _CRC.unpack_from(self.buffer, self.size - CRC_SIZE)[0]:
            return "crc"
        np.bitwise_and(self._words, self._mask, out=self._masked)
        np.less_equal(self._masked, self._ceiling, out=self._within)
        if not self._within.all():
            return "out_of_range" if np.isfinite(self._floats).all() else "non_finite"
        if mode not in self._modes or (self._sensor and word & ~_DEVICE_BITS):
            return "out_of_range"
        if self._last is not None:
            d = sequence_distance(seq, self._last)
            if d == 0:
                return "repeated"
            if d >= _SEQ_HALF:
                return "stale"
        return None
