"""Fault injection: what breaks, when, in the simulated world (never in the controller).

==================  ====================================================================
kind                at time t
==================  ====================================================================
``cable-break``     the cable carries no tension from t on (:meth:`Plant.set_cable_broken`)
``motor-loss``      the winch's motor gives no torque (:meth:`Plant.set_motor_enabled`)
``encoder-freeze``  the winch's encoder reports its last reading (:meth:`Encoder.freeze`)
``encoder-glitch``  the winch's encoder reading jumps by ``size`` rad, counts lost
                    (:meth:`Encoder.glitch`; default 0.1 rad, 65 counts of 4096)
``load-cell-bias``  the cable's load cell reads ``size`` N more (:meth:`LoadCell.add_bias`;
                    default 30 N)
``e-stop``          the emergency stop is pressed (the supervisor's input)
``overspeed``       (no injection) the task is played ``size`` times faster (default 1.6)
==================  ====================================================================

:func:`inject` applies a fault at the first controller tick at or after its time, before
the sensors read that tick.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Final

if TYPE_CHECKING:
    from ..safety.supervisor import Supervisor
    from .plant import Plant
    from .sensors import Encoder, LoadCell

__all__ = ["DEFAULT_SIZE", "FAULT_KINDS", "Fault", "inject"]

FAULT_KINDS: Final = ("cable-break", "encoder-freeze", "encoder-glitch", "load-cell-bias",
                      "motor-loss", "e-stop", "overspeed")
#: The default size of the faults that have one: [rad], [N], [-].
DEFAULT_SIZE: Final = {"encoder-glitch": 0.1, "load-cell-bias": 30.0, "overspeed": 1.6}
#: The kinds that act on one cable (winch).
ON_A_CABLE: Final = ("cable-break", "encoder-freeze", "encoder-glitch", "load-cell-bias",
                     "motor-loss")


@dataclass(frozen=True)
class Fault:
    """A fault: its kind, time [s], cable (index and name; None for e-stop and
    overspeed) and size (glitch [rad], bias [N], speed factor [-]; None otherwise)."""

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
    """Apply ``fault`` to the world now (module docs)."""
    j = fault.cable
    if fault.kind == "cable-break":
        assert j is not None
        plant.set_cable_broken(j)
    elif fault.kind == "motor-loss":
        assert j is not None
        plant.set_motor_enabled(j, False)
    elif fault.kind == "encoder-freeze":
        assert j is not None
        encoder.freeze(j)
    elif fault.kind == "encoder-glitch":
        assert j is not None
        encoder.glitch(j, DEFAULT_SIZE["encoder-glitch"] if fault.size is None else fault.size)
    elif fault.kind == "load-cell-bias":
        assert j is not None
        load_cell.add_bias(j, DEFAULT_SIZE["load-cell-bias"] if fault.size is None
                           else fault.size)
    elif fault.kind == "e-stop":
        if supervisor is not None:
            supervisor.e_stop()
