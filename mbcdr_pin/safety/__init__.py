"""Safety: the supervisor that watches every tick, its thresholds, and its reactions.

* :class:`Supervisor` (``supervisor.py``): the monitors and the state machine of stops.
* :class:`SafetySettings`, :func:`resolve_settings` (``settings.py``): the thresholds,
  from the cable file's ``safety:`` section over documented defaults.
* :class:`StopController` (``reactions.py``): stop and hold, or a controlled descent.
"""

from .reactions import StopController
from .settings import SafetySettings, resolve_settings
from .supervisor import STATES, Supervisor

__all__ = ["STATES", "SafetySettings", "StopController", "Supervisor", "resolve_settings"]
