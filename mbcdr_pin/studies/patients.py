"""A patient of a population study (data only): the sweep, the per-patient design and
the population draw all take it, and none of them needs the others to name it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["Patient", "csv_number"]


@dataclass(frozen=True)
class Patient:
    """One patient of the grid."""

    height: float  # [m]
    mass: float  # [kg]
    sex: str
    side: str = "right"

    @property
    def key(self) -> tuple[str, str, str]:
        """The identity of a row in the CSV (height and mass as written there)."""
        return (csv_number(self.height), csv_number(self.mass), self.sex)


def csv_number(v: Any) -> str:
    """A height or mass as the sweep's CSV writes it (six significant digits)."""
    return str(float(f"{float(v):.6g}"))
