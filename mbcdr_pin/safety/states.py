"""The supervisor's states (data only): their names, in the order of their codes (the
result's ``safety_state`` array), for the supervisor and for whoever reads a result."""

from __future__ import annotations

from typing import Final

__all__ = ["DESCENT", "PROTECTIVE_STOP", "REST_HOLD", "RUNNING", "SAFE_HOLD", "STATES",
           "STOPPED"]

#: The states and their codes.
STATES: Final = ("running", "protective_stop", "safe_hold", "controlled_descent", "stopped")
RUNNING, PROTECTIVE_STOP, SAFE_HOLD, DESCENT, STOPPED = range(5)
#: At rest once every joint has been slower than the rest speed this long [s] (the
#: supervisor's ``stopped``, and the judged state of a run's record).
REST_HOLD: Final = 0.05
