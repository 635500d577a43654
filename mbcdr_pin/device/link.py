"""A non-blocking UDP socket bound to one given address, for the protocol's datagrams.

It binds exactly the address it is given (never all interfaces unless told
``0.0.0.0``), sends a datagram from a message's buffer and receives into a validator's
buffer without allocating (``sendto`` of a memoryview, ``recv_into``).
"""

from __future__ import annotations

import ipaddress
import select
import socket
import struct
import time

from ..exceptions import ConfigError

__all__ = ["UdpLink", "parse_address"]

Address = tuple[str, int]

#: Linux's option for the kernel's receive time of each datagram (a ``timespec``).
SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)
_TIMESPEC = struct.Struct("qq")
#: The receive buffer asked for [bytes].
RCVBUF = 1 << 20


def parse_address(text: str, *, key: str = "address") -> Address:
    """``"HOST:PORT"`` → ``(host, port)``: an IPv4 address and a port in 0..65535.

    Raises:
        ConfigError: the text is not an IPv4 ``HOST:PORT`` (names are not resolved, so
            that a test or a lab binds exactly what it wrote).
    """
    host, sep, port = str(text).rpartition(":")
    try:
        if not sep:
            raise ValueError("no ':'")
        ipaddress.IPv4Address(host)
        number = int(port)
        if not 0 <= number <= 65535:
            raise ValueError("port out of range")
    except ValueError:
        raise ConfigError("expected HOST:PORT with an IPv4 address and a port in 0..65535, "
                          "such as 127.0.0.1:9000", key=key, value=text) from None
    return host, number


class UdpLink:
    """A UDP socket bound to ``bind``, non-blocking, that sends to ``peer``.

    Args:
        bind: the local address (port 0: any free port, see :attr:`address`).
        peer: where :meth:`send` goes; ``None`` until :meth:`connect` or the first
            datagram received with ``learn_peer=True``.
        timestamps: ask the kernel for each datagram's receive time
            (:meth:`recv_stamped`; Linux, else the time the call returns).
    """

    def __init__(self, bind: Address, peer: Address | None = None, *,
                 timestamps: bool = False) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind(bind)
        except OSError as exc:
            self.sock.close()
            raise ConfigError(f"cannot bind UDP {bind[0]}:{bind[1]}: {exc.strerror}",
                              key="bind", value=f"{bind[0]}:{bind[1]}") from None
        self.sock.setblocking(False)
        try:    # room for a burst while the loop computes (the kernel may cap it lower)
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RCVBUF)
        except OSError:
            pass
        self.peer = peer
        self.sender: Address | None = None
        self.kernel_stamps = False
        if timestamps:
            try:
                self.sock.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
                self.kernel_stamps = True
            except OSError:
                pass
        self._iov: list[bytearray] = []

    @property
    def address(self) -> Address:
        """The bound address (with the port the system chose for port 0)."""
        host, port = self.sock.getsockname()[:2]
        return str(host), int(port)

    def connect(self, peer: Address) -> None:
        """Send to ``peer`` from now on."""
        self.peer = peer

    def send(self, datagram: bytes | bytearray | memoryview) -> bool:
        """Send one datagram to the peer; False if it could not go now (no peer, full)."""
        if self.peer is None:
            return False
        try:
            self.sock.sendto(datagram, self.peer)
        except (BlockingIOError, ConnectionRefusedError):
            return False
        return True

    def recv_into(self, buffer: bytearray, *, learn_peer: bool = False) -> int | None:
        """Receive one waiting datagram into ``buffer``; its length, or None if none waits.

        A datagram longer than the buffer is cut to it (so give a buffer one byte longer
        than the longest good datagram to see the long ones). The sender is kept in
        :attr:`sender`, and becomes the peer when ``learn_peer``.
        """
        try:
            n, sender = self.sock.recvfrom_into(buffer)
        except (BlockingIOError, ConnectionRefusedError):
            return None
        self.sender = sender
        if learn_peer:
            self.peer = sender
        return n

    def recv_stamped(self, buffer: bytearray) -> tuple[int, int] | None:
        """Receive one waiting datagram into ``buffer``: ``(length, arrival)``, the
        arrival on ``time.time_ns``'s clock (the kernel's stamp with ``timestamps``);
        None if none waits. The sender is kept in :attr:`sender`."""
        if not self.kernel_stamps:
            got = self.recv_into(buffer)
            return None if got is None else (got, time.time_ns())
        if not self._iov or self._iov[0] is not buffer:
            self._iov = [buffer]
        try:
            n, anc, _, sender = self.sock.recvmsg_into(self._iov, 64)
        except (BlockingIOError, ConnectionRefusedError):
            return None
        self.sender = sender
        for level, kind, data in anc:
            if level == socket.SOL_SOCKET and kind == SO_TIMESTAMPNS and len(data) >= 16:
                sec, nsec = _TIMESPEC.unpack_from(data)
                return n, sec * 1_000_000_000 + nsec
        return n, time.time_ns()

    def wait(self, timeout: float) -> bool:
        """Block up to ``timeout`` [s] until a datagram waits; True if one does."""
        ready, _, _ = select.select([self.sock], [], [], timeout)
        return bool(ready)

    def close(self) -> None:
        """Close the socket."""
        self.sock.close()

    def __enter__(self) -> UdpLink:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
