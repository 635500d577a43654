"""Safety: the supervisor that watches every tick, its thresholds, and its reactions.

* :class:`Supervisor` (``supervisor.py``): the monitors and the state machine of stops.
* :class:`SafetySettings`, :func:`resolve_settings` (``settings.py``): the thresholds,
  from the cable file's ``safety:`` section over documented defaults.
* :class:`StopController` (``reactions.py``): stop and hold, or a controlled descent.

* :data:`STATES` (``states.py``): the states' names, in the order of their codes.

The names are imported on first use (PEP 562): reading the states' names imports no
supervisor (nor Pinocchio).
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

#: public name -> module that defines it
_EXPORTS: dict[str, str] = {
    "STATES": "states",
    "SafetySettings": "settings",
    "StopController": "reactions",
    "Supervisor": "supervisor",
    "resolve_settings": "settings",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value
