"""The real-time pieces of a device loop: the clock, the wait, the process's settings.

* :func:`now_ns` is the monotonic clock (``CLOCK_MONOTONIC``: never steps back, not
  slewed by NTP jumps), the one every deadline of the loops is measured on.
* :func:`wait_until` sleeps, then spins: ``select`` on the socket until the spin starts
  (the kernel wakes a sleeping thread tens of microseconds late on a loaded machine),
  then polls until the deadline. A datagram that arrives meanwhile ends the wait at once.
* :class:`Realtime` holds the optional CPU affinity and scheduling priority of the
  process, and keeps the garbage collector out of the loop: the objects made while
  building it are frozen (:func:`gc.freeze`, the collector never walks them again) and
  the collector is disabled until the loop ends (the loop allocates no container).
"""

from __future__ import annotations

import gc
import os
import select
import socket
import sys
import time
from dataclasses import dataclass
from typing import Any, Final

from ..exceptions import ConfigError

__all__ = ["DEFAULT_SPIN_NS", "Realtime", "now_ns", "wait_until"]

#: The last stretch before a deadline that a wait spins rather than sleeps [ns].
DEFAULT_SPIN_NS: Final = 200_000

now_ns = time.monotonic_ns


def wait_until(sock: socket.socket, deadline_ns: int, spin_ns: int = DEFAULT_SPIN_NS,
               spin_from_ns: int | None = None) -> bool:
    """Wait for a datagram on ``sock`` until ``deadline_ns`` (:func:`now_ns`); True if one
    waits (it is not read), False at the deadline. It sleeps until ``spin_from_ns``
    (default: ``spin_ns`` before the deadline), then polls."""
    rlist = (sock,)
    spin_from = deadline_ns - spin_ns if spin_from_ns is None else spin_from_ns
    left = spin_from - now_ns()
    if left > 0:
        ready, _, _ = select.select(rlist, (), (), left * 1e-9)
        if ready:
            return True
    while now_ns() < deadline_ns:
        ready, _, _ = select.select(rlist, (), (), 0.0)
        if ready:
            return True
    return False


@dataclass
class Realtime:
    """The process's settings for a loop (:meth:`enter` before it, :meth:`leave` after).

    Attributes:
        cpu: pin the process to this CPU (``os.sched_setaffinity``), or None.
        priority: ``SCHED_FIFO`` at this priority (1-99; needs CAP_SYS_NICE or root),
            or None (the default scheduler).
        gc_off: freeze the objects built so far and disable the collector in the loop.
    """

    cpu: int | None = None
    priority: int | None = None
    gc_off: bool = True

    def __post_init__(self) -> None:
        self._affinity: Any = None
        self._policy: Any = None
        self._gc_was = gc.isenabled()
        self._switch = sys.getswitchinterval()
        if self.cpu is not None:
            cpus = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else set()
            if self.cpu not in cpus:
                raise ConfigError(f"CPU {self.cpu} is not one this process may run on "
                                  f"({sorted(cpus)})", key="--cpu", value=self.cpu)
        if self.priority is not None and not 1 <= self.priority <= 99:
            raise ConfigError("the SCHED_FIFO priority must be in 1..99", key="--priority",
                              value=self.priority)

    def enter(self) -> None:
        """Apply the settings (raise ConfigError if the system refuses the priority)."""
        if self.cpu is not None:
            self._affinity = os.sched_getaffinity(0)
            os.sched_setaffinity(0, {self.cpu})
        if self.priority is not None:
            try:
                self._policy = (os.sched_getscheduler(0), os.sched_getparam(0))
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.priority))
            except (PermissionError, OSError) as exc:
                self._policy = None
                raise ConfigError(f"SCHED_FIFO is not allowed here ({exc.strerror}): run "
                                  "with CAP_SYS_NICE, or without --priority",
                                  key="--priority", value=self.priority) from None
        # a writer or a signal thread gets the interpreter back within 0.1 ms, not 5 ms
        sys.setswitchinterval(1e-4)
        if self.gc_off:
            gc.collect()
            gc.freeze()
            gc.disable()

    def leave(self) -> None:
        """Undo :meth:`enter` (the collector on again, the objects unfrozen)."""
        if self.gc_off:
            gc.unfreeze()
            if self._gc_was:
                gc.enable()
        sys.setswitchinterval(self._switch)
        if self._policy is not None:
            os.sched_setscheduler(0, self._policy[0], self._policy[1])
            self._policy = None
        if self._affinity is not None:
            os.sched_setaffinity(0, self._affinity)
            self._affinity = None

    def describe(self) -> dict[str, Any]:
        return {"cpu": self.cpu, "priority": self.priority, "gc_off": self.gc_off}
