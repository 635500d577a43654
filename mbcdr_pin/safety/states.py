"""The supervisor's states (data only): their names, in the order of their codes (the
result's ``safety_state`` array), for the supervisor and for whoever reads a result."""

from __future__ import annotations

from typing import Final

__all__ = ["DESCENT", "PROTECTIVE_STOP", "RUNNING", "SAFE_HOLD", "STATES", "STOPPED"]

#: The states and their codes.
STATES: Final = ("running", "protective_stop", "safe_hold", "controlled_descent", "stopped")
RUNNING, PROTECTIVE_STOP, SAFE_HOLD, DESCENT, STOPPED = range(5)
