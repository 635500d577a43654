"""The link to a physical device: the wire protocol, its validator, a UDP socket.

* :class:`SensorMessage`, :class:`CommandMessage` (``protocol.py``): the two datagrams,
  encoded in and decoded from preallocated buffers (``docs/protocol.md``).
* :class:`Validator`, :class:`Limits` (``validator.py``): every received datagram is
  checked; the bad ones are discarded and counted per class.
* :class:`UdpLink` (``link.py``): a non-blocking UDP socket bound to one address.

This package imports only numpy, the standard library and :mod:`mbcdr_pin.exceptions`.
"""

from .link import UdpLink, parse_address
from .protocol import (
    COMMAND_MODES,
    HEADER_FILE,
    MAX_WINCHES,
    VERSION,
    CommandMessage,
    DeviceStatus,
    Mode,
    SensorMessage,
    WinchStatus,
    command_size,
    crc32,
    sensor_size,
)
from .validator import REJECTIONS, Limits, Validator

__all__ = [
    "COMMAND_MODES",
    "HEADER_FILE",
    "MAX_WINCHES",
    "REJECTIONS",
    "VERSION",
    "CommandMessage",
    "DeviceStatus",
    "Limits",
    "Mode",
    "SensorMessage",
    "UdpLink",
    "Validator",
    "WinchStatus",
    "command_size",
    "crc32",
    "parse_address",
    "sensor_size",
]
