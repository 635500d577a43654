"""A recorded motion as its file holds it, and the units its columns may carry (data
only): the readers of :mod:`~mbcdr_pin.plan.motion_files` and
:mod:`~mbcdr_pin.plan.c3d_file` return it."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import numpy as np

__all__ = ["ANGLE_UNITS", "LENGTH_UNITS", "MotionTable"]

#: Angle units a column may carry, with their factor to radians.
ANGLE_UNITS: Final = {"deg": math.pi / 180.0, "rad": 1.0}
#: Length units a column may carry, with their factor to metres.
LENGTH_UNITS: Final = {"m": 1.0, "cm": 1e-2, "mm": 1e-3}

@dataclass(frozen=True, eq=False)
class MotionTable:
    """A recorded motion as its file holds it.

    Attributes:
        file: the file.
        format: ``opensim``, ``csv`` or ``c3d``.
        t: times (K,) [s], strictly increasing (not rebased).
        names: the column names (units stripped), in file order, without the time.
        values: (K, C) the columns as written (not converted).
        units: the unit of each column: a key of :data:`ANGLE_UNITS` or
            :data:`LENGTH_UNITS`, or ``None`` when the file gives none (then SI).
        translations_in_m: OpenSim files: a column read for a prismatic joint is in
            metres whatever ``inDegrees`` says (the unit applies to rotations only).
        lines: the file line of each data row (for messages), when known.
    """

    file: Path
    format: str
    t: np.ndarray
    names: tuple[str, ...]
    values: np.ndarray
    units: tuple[str | None, ...]
    translations_in_m: bool = False
    lines: tuple[int, ...] | None = None

    @property
    def rate(self) -> float:
        """The median sampling rate [Hz]."""
        return 1.0 / float(np.median(np.diff(self.t))) if self.t.size > 1 else float("nan")

    def row_of(self, time: float) -> int:
        """The 1-based data row nearest ``time``."""
        return int(np.argmin(np.abs(self.t - time))) + 1
