"""Fault injection: what breaks, when, in the simulated world (never in the controller).

Each fault kind is one declaration (:data:`~mbcdr_pin.variants.FAULTS`; the built-in ones
in :mod:`mbcdr_pin.sim.fault_kinds`): its keys (time, cable, size with its default and
unit), where it acts (the plant, the encoders, the load cells, the supervisor, or the task
before the run) and the supervisor's monitors that should see it. ``FAULT_KINDS``,
``DEFAULT_SIZE`` and ``ON_A_CABLE`` are read from those declarations.

:func:`inject` applies a fault at the first controller tick at or after its time, before
the sensors read that tick.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..variants import FAULTS, FaultTargets

if TYPE_CHECKING:
    from ..safety.supervisor import Supervisor
    from .plant import Plant
    from .sensors import Encoder, LoadCell

__all__ = ["Fault", "inject"]


def __getattr__(name: str) -> Any:
    if name == "FAULT_KINDS":          # the kinds, in order
        return FAULTS.names()
    if name == "DEFAULT_SIZE":         # the default size of the kinds that have one
        return {f.name: f.size.default for f in FAULTS if f.size is not None}
    if name == "ON_A_CABLE":           # the kinds that act on one cable (winch)
        return tuple(f.name for f in FAULTS if f.on_a_cable)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@dataclass(frozen=True)
class Fault:
    """A fault: its kind, time [s], cable (index and name; None for a fault on no cable)
    and size (in its declared unit; None when it has none)."""

    kind: str
    time: float
    cable: int | None = None
    cable_name: str | None = None
    size: float | None = None

    def describe(self) -> dict[str, Any]:
        return {"kind": self.kind, "t_s": self.time, "cable": self.cable_name,
                "cable_index": self.cable, "size": self.size}


def inject(fault: Fault, plant: Plant, encoder: Encoder, load_cell: LoadCell,
           supervisor: Supervisor | None) -> None:
    """Apply ``fault`` to the world now (its declaration's ``inject``)."""
    spec = FAULTS.get(fault.kind)
    if spec.inject is not None:
        spec.inject(fault, FaultTargets(plant, encoder, load_cell, supervisor))
