"""The wire protocol between the controller and a device: two UDP datagrams.

* :class:`SensorMessage`, device → controller: the header, then per winch ``position``
  [rad], ``velocity`` [rad/s], ``effort`` [N m], ``tension`` [N] and status bits.
* :class:`CommandMessage`, controller → device: the header (with the echo of the last
  sensor sequence number), then per winch the ``effort`` command [N m].

The per-winch names are ros2_control's state and command interface names, so that a
topic bridge maps one to one. Every byte is defined in ``docs/protocol.md``; the C header
:data:`HEADER_FILE` holds the same layout for firmware authors.

A message owns one preallocated ``bytearray`` of its datagram's size, and its per-winch
arrays are numpy views of that buffer: setting ``msg.effort[:] = tau`` writes the
datagram in place, :meth:`encode` packs the header and the CRC into it, and
:meth:`decode_from` copies one received datagram into it. No buffer or array is
allocated per message. Nothing here checks a received datagram: that is the job of
:class:`~mbcdr_pin.device.validator.Validator`, which copies only accepted datagrams
into a message.
"""

from __future__ import annotations

import enum
import struct
import zlib
from pathlib import Path
from typing import Final

import numpy as np

from ..exceptions import ConfigError

__all__ = [
    "COMMAND_MODES",
    "CRC_SIZE",
    "HEADER",
    "HEADER_FILE",
    "HEADER_SIZE",
    "MAGIC",
    "MAX_WINCHES",
    "VERSION",
    "CommandMessage",
    "DeviceStatus",
    "Kind",
    "Mode",
    "SensorMessage",
    "WinchStatus",
    "command_size",
    "crc32",
    "example_messages",
    "hexdump",
    "sensor_size",
]

#: The first four bytes of every datagram: b"MCDR" (0x5244434D read little-endian).
MAGIC: Final = 0x5244434D
#: The protocol version this module speaks; a datagram of another version is discarded.
VERSION: Final = 1
#: Most winches a datagram carries (the count is one byte; 32 keep a sensor datagram
#: within 1308 bytes, below any Ethernet MTU).
MAX_WINCHES: Final = 32
#: The common header: magic, version, kind, m, mode, seq, status | ack, stamp_ns.
HEADER: Final = struct.Struct("<IBBBBIIQ")
#: Bytes of the header.
HEADER_SIZE: Final = HEADER.size
#: Bytes of the CRC trailer (CRC-32 of every byte before it).
CRC_SIZE: Final = 4
_CRC: Final = struct.Struct("<I")
#: The C header with the same layout (ships with the package).
HEADER_FILE: Final = Path(__file__).with_name("mbcdr_protocol.h")


class Kind(enum.IntEnum):
    """Which message a datagram is (byte 5)."""

    SENSOR = 1
    COMMAND = 2


class Mode(enum.IntEnum):
    """The mode a command asks for, and the mode a device reports (byte 7).

    ``IDLE`` is reported by a device only (motors off, brakes on: at power-up and after
    its watchdog); a command carries one of :data:`COMMAND_MODES`.
    """

    IDLE = 0
    RUN = 1
    HOLD = 2
    PROTECTIVE_STOP = 3
    ESTOP = 4


#: The modes a command may carry.
COMMAND_MODES: Final = frozenset({Mode.RUN, Mode.HOLD, Mode.PROTECTIVE_STOP, Mode.ESTOP})


class DeviceStatus(enum.IntFlag):
    """The device's status bits (sensor header, bytes 12-15); other bits must be zero."""

    WATCHDOG = 1 << 0          # no valid command within the device's watchdog time
    BRAKE = 1 << 1             # every winch's brake is engaged
    ESTOP_INPUT = 1 << 2       # the hardware emergency-stop input is active
    DRIVE_FAULT = 1 << 3       # a drive reports a fault (see the winches' bits)
    COMMAND_REJECTED = 1 << 4  # a command datagram was discarded since the last sensor one


class WinchStatus(enum.IntFlag):
    """A winch's status bits (per-winch record, bytes 32-35); other bits must be zero."""

    ENCODER_FAULT = 1 << 0     # the position reading is not to be trusted
    LOAD_CELL_FAULT = 1 << 1   # the tension reading is not to be trusted
    SATURATED = 1 << 2         # the effort command was clipped to the drive's limit
    BRAKE = 1 << 3             # this winch's brake is engaged
    DRIVE_FAULT = 1 << 4       # this winch's drive is faulted (no torque)


#: Per-winch record of a sensor datagram: 4 float64 and 2 uint32 (40 bytes). ``applied``
#: is the ``seq`` of the command the winch's drive held over the last tick (the last
#: RUN command it took, whether or not its motor or brake let it act), 0 before the first.
SENSOR_WINCH: Final = np.dtype([("position", "<f8"), ("velocity", "<f8"), ("effort", "<f8"),
                                ("tension", "<f8"), ("status", "<u4"), ("applied", "<u4")])
#: Per-winch record of a command datagram: 1 float64 (8 bytes).
COMMAND_WINCH: Final = np.dtype([("effort", "<f8")])


def sensor_size(m: int) -> int:
    """Bytes of a sensor datagram for m winches: 24 + 40 m + 4."""
    return HEADER_SIZE + SENSOR_WINCH.itemsize * m + CRC_SIZE


def command_size(m: int) -> int:
    """Bytes of a command datagram for m winches: 24 + 8 m + 4."""
    return HEADER_SIZE + COMMAND_WINCH.itemsize * m + CRC_SIZE


def crc32(data: bytes | bytearray | memoryview) -> int:
    """CRC-32 of ``data``: the ISO-HDLC / IEEE 802.3 variant that zlib computes.

    Polynomial 0x04C11DB7 (reflected 0xEDB88320), initial value 0xFFFFFFFF, input and
    output reflected, final XOR 0xFFFFFFFF; CRC-32 of b"123456789" is 0xCBF43926.
    """
    return zlib.crc32(data) & 0xFFFFFFFF


def _check_m(m: int) -> int:
    if isinstance(m, bool) or not isinstance(m, int | np.integer) or not 1 <= m <= MAX_WINCHES:
        raise ConfigError(f"the number of winches must be an integer in 1..{MAX_WINCHES}",
                          key="m", value=m)
    return int(m)


class _Message:
    """A datagram's preallocated buffer, its header fields and its per-winch views."""

    kind: Kind
    _winch: np.dtype

    def __init__(self, m: int) -> None:
        self.m = _check_m(m)
        self.size = HEADER_SIZE + self._winch.itemsize * self.m + CRC_SIZE
        self.buffer = bytearray(self.size)
        self._view = memoryview(self.buffer)
        self._body = self._view[: self.size - CRC_SIZE]
        self.records = np.frombuffer(self.buffer, dtype=self._winch, count=self.m,
                                     offset=HEADER_SIZE)
        self.seq = 0
        self.mode = int(Mode.IDLE)
        self.stamp_ns = 0
        self._word = 0  # bytes 12-15: the sensor's status, the command's ack
        self.encode()

    def encode(self) -> memoryview:
        """Pack the header and the CRC into :attr:`buffer`; return a view of the datagram.

        The per-winch arrays already live in the buffer. The returned view is valid until
        the next :meth:`encode` or :meth:`decode_from`.
        """
        HEADER.pack_into(self.buffer, 0, MAGIC, VERSION, self.kind, self.m, self.mode,
                         self.seq, self._word, self.stamp_ns)
        _CRC.pack_into(self.buffer, self.size - CRC_SIZE, zlib.crc32(self._body))
        return self._view

    def decode_from(self, data: bytes | bytearray | memoryview) -> None:
        """Copy one datagram of :attr:`size` bytes into :attr:`buffer` and read its header.

        This trusts ``data``: pass only what a validator accepted.
        """
        self._view[:] = data[: self.size]
        (_, _, _, _, self.mode, self.seq, self._word, self.stamp_ns) = HEADER.unpack_from(
            self.buffer, 0)

    def advance(self) -> int:
        """Count one more datagram: ``seq`` + 1, wrapping from 2^32 - 1 to 0; the new seq."""
        self.seq = (self.seq + 1) & 0xFFFFFFFF
        return self.seq

    def crc(self) -> int:
        """The CRC stored in the buffer's trailer."""
        return int(_CRC.unpack_from(self.buffer, self.size - CRC_SIZE)[0])

    def copy_from(self, other: _Message) -> None:
        """Take ``other``'s datagram and header fields (same kind and m)."""
        self.decode_from(other._view)


class SensorMessage(_Message):
    """The device → controller datagram for m winches (``docs/protocol.md``).

    Attributes:
        seq: sequence number (uint32, wraps).
        stamp_ns: the device's monotonic clock at sampling [ns] (uint64).
        mode: the mode the device is in (:class:`Mode`).
        status: the device's bits (:class:`DeviceStatus`).
        position: encoder angle of each winch [rad] (view of the buffer).
        velocity: winch angular velocity [rad/s].
        effort: the motor torque the drive applied over the last tick [N m].
        tension: the load cell's cable tension [N].
        winch_status: each winch's bits (:class:`WinchStatus`).
        applied: the ``seq`` of the command each winch's drive held over the last tick
            (the last RUN command it took, braked or not); 0 before the first (a
            command's seq is never 0).
    """

    kind = Kind.SENSOR
    _winch = SENSOR_WINCH

    def __init__(self, m: int) -> None:
        super().__init__(m)
        self.position: np.ndarray = self.records["position"]
        self.velocity: np.ndarray = self.records["velocity"]
        self.effort: np.ndarray = self.records["effort"]
        self.tension: np.ndarray = self.records["tension"]
        self.winch_status: np.ndarray = self.records["status"]
        self.applied: np.ndarray = self.records["applied"]

    @property
    def status(self) -> int:
        """The device's status bits (:class:`DeviceStatus`)."""
        return self._word

    @status.setter
    def status(self, value: int) -> None:
        self._word = int(value)


class CommandMessage(_Message):
    """The controller → device datagram for m winches (``docs/protocol.md``).

    Attributes:
        seq: sequence number (uint32, wraps).
        ack: the sequence number of the last sensor datagram the controller accepted.
        stamp_ns: the controller's monotonic clock when it sent the command [ns].
        mode: the mode asked for (one of :data:`COMMAND_MODES`).
        effort: the motor torque command of each winch [N m] (view of the buffer).
    """

    kind = Kind.COMMAND
    _winch = COMMAND_WINCH

    def __init__(self, m: int) -> None:
        super().__init__(m)
        self.mode = int(Mode.HOLD)
        self.effort: np.ndarray = self.records["effort"]
        self.encode()

    def advance(self) -> int:
        """Count one more command: ``seq`` + 1, wrapping from 2^32 - 1 to 1 (a command's
        seq is never 0, which a sensor datagram's ``applied`` reserves for "none yet")."""
        self.seq = (self.seq + 1) & 0xFFFFFFFF or 1
        return self.seq

    @property
    def ack(self) -> int:
        """Echo of the last accepted sensor sequence number."""
        return self._word

    @ack.setter
    def ack(self, value: int) -> None:
        self._word = int(value)


def example_messages() -> tuple[SensorMessage, CommandMessage]:
    """The two example datagrams of ``docs/protocol.md`` (m = 2)."""
    s = SensorMessage(2)
    s.seq, s.stamp_ns, s.mode = 7, 1_000_000_000, Mode.RUN
    s.status = DeviceStatus(0)
    s.position[:] = (1.5, -0.25)
    s.velocity[:] = (2.0, 0.0)
    s.effort[:] = (0.5, -1.0)
    s.tension[:] = (40.0, 100.0)
    s.winch_status[:] = (0, WinchStatus.SATURATED)
    s.applied[:] = (6, 6)
    s.encode()
    c = CommandMessage(2)
    c.seq, c.ack, c.stamp_ns, c.mode = 8, 7, 1_000_250_000, Mode.RUN
    c.effort[:] = (0.75, -1.5)
    c.encode()
    return s, c


def hexdump(data: bytes | bytearray | memoryview, width: int = 16) -> str:
    """``data`` as lines of ``width`` bytes: offset (4 hex digits), then the bytes in hex."""
    raw = bytes(data)
    return "\n".join(f"{i:04x}  " + " ".join(f"{b:02x}" for b in raw[i:i + width])
                     for i in range(0, len(raw), width))

