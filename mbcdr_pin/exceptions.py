"""One exception hierarchy for the package.

Every error carries the data that failed (file, key path, value, time, row, cable), so
that the command line can print one clear line and exit with status 2.
"""

from __future__ import annotations

import reprlib
from pathlib import Path
from typing import Any

#: Most characters of a value quoted in a message.
MAX_SHOWN = 80

_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxlist, _REPR.maxtuple, _REPR.maxdict = 3, 8, 8, 6
_REPR.maxstring, _REPR.maxother = MAX_SHOWN, MAX_SHOWN


def shown(value: Any, limit: int = MAX_SHOWN) -> str:
    """``repr(value)``, cut to ``limit`` characters (an alias bomb must not fill stderr)."""
    try:
        text = _REPR.repr(value)  # bounded: never walks a huge nested value whole
    except Exception:  # noqa: BLE001 - a value whose repr fails is still named
        text = f"<{type(value).__name__}>"
    if len(text) > limit:
        text = text[: limit - 3] + "..."
    return " ".join(text.split())


class MbcdrError(Exception):
    """Base class of every error raised on purpose by :mod:`mbcdr_pin`."""


class ConfigError(MbcdrError, ValueError):
    """A configuration file (YAML or URDF) holds a bad value.

    Attributes:
        file: the file that holds the value (``None`` for values built in Python).
        key: the key path, such as ``cables[2].bounds.t_min``.
        value: the offending value.
        reason: what is wrong with it.
    """

    def __init__(self, reason: str, *, file: str | Path | None = None, key: str = "",
                 value: Any = None) -> None:
        self.file = None if file is None else str(file)
        self.key = key
        self.value = value
        self.reason = reason
        where = ": ".join(p for p in (self.file, key) if p)
        got = "" if value is None else f" (got {shown(value)})"
        super().__init__(f"{where}: {reason}{got}" if where else f"{reason}{got}")


class ModelError(MbcdrError):
    """A model-level request that cannot be honoured (unknown link, bad array size)."""


class TrajectoryError(MbcdrError, ValueError):
    """A reference trajectory is unreachable, violates a limit, or is malformed.

    Attributes:
        time: the time [s] of the failing sample, when known.
        row: the 1-based data row of a CSV file, when the error comes from one.
        file: the file, when the trajectory came from one.
    """

    def __init__(self, reason: str, *, time: float | None = None, row: int | None = None,
                 file: str | Path | None = None) -> None:
        self.time = time
        self.row = row
        self.file = None if file is None else str(file)
        self.reason = reason
        parts = []
        if self.file:
            parts.append(self.file)
        if row is not None:
            parts.append(f"row {row}")
        if time is not None:
            parts.append(f"t = {time:.4f} s")
        prefix = ", ".join(parts)
        super().__init__(f"{prefix}: {reason}" if prefix else reason)


class InfeasibleError(MbcdrError):
    """A tension distribution or a request that has no admissible solution.

    Raised only outside the control loop (the loop never raises: the tension solver
    returns a result with status ``infeasible`` instead).
    """

    def __init__(self, reason: str, *, time: float | None = None, data: Any = None) -> None:
        self.time = time
        self.data = data
        super().__init__(reason if time is None else f"t = {time:.4f} s: {reason}")


class RefusedError(MbcdrError):
    """A request refused before any work: the run would be wrong, or would not fit.

    Raised by the pre-run checks (an infeasible reference without ``--force``, an unstable
    plant step, a run too large for the machine). The command line exits with status 2.
    """


class ResultError(MbcdrError):
    """A saved result file is missing, corrupt, or lacks a field."""

    def __init__(self, reason: str, *, file: str | Path | None = None) -> None:
        self.file = None if file is None else str(file)
        super().__init__(f"{self.file}: {reason}" if self.file else reason)
