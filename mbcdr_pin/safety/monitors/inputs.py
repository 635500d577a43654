"""``e_stop`` and ``overrun``: the supervisor's inputs (no rows of the matrix)."""

from ...variants import MONITORS, MonitorSpec

E_STOP = MONITORS.register(MonitorSpec(
    name="e_stop", help="the external emergency stop", order=10))
OVERRUN = MONITORS.register(MonitorSpec(
    name="overrun", help="a tick took longer than the overrun limit (warn: an event only)",
    order=11))
