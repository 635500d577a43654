"""``link``: the device link is alive (a device session only; no rows of the matrix).

A device session (:mod:`mbcdr_pin.device.session`) tells the supervisor when no fresh
sensor datagram has arrived for the monitor's hold (:meth:`~mbcdr_pin.safety.supervisor.
Supervisor.link_lost`): the controller then has nothing to compute a torque from, so the
stop is handed to the device (a ``PROTECTIVE_STOP`` command: it brakes every winch where
it is). The hold is the link timeout (``mbcdr control --link-timeout``).
"""

from typing import Final

from ...variants import MONITORS, MonitorSpec

#: The default link timeout [s]: 20 control ticks at 1 kHz, well inside a drive's own
#: watchdog (the emulator's is 50 ms), so the controller's stop is asked for first.
LINK_TIMEOUT: Final = 0.02

LINK = MONITORS.register(MonitorSpec(
    name="link", help="no fresh sensor datagram from the device for the link timeout "
    "(a device session: the stop is handed to the device)", hold=LINK_TIMEOUT, order=12))
