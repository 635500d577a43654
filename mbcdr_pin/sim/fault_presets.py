"""Where and when the fault scenarios strike by default, on any model.

A fault's time, cable and size come from the command line (``--fault-time``,
``--fault-cable``, ``--fault-size``), else the cable file's ``scenarios.<kind>``, else its
declaration (:data:`~mbcdr_pin.variants.FAULTS`): its size's default, and where its moment
is searched (``strike``):

================  =====================================================================
strike            default moment and cable
================  =====================================================================
``peak_tension``  the cable with the largest planned tension, at that peak in the first
                  cycle (the most load to lose at once); on the leg (``roles:``), a fault
                  declared ``leg_worst_case`` takes the leg's worst cable break, found by
                  ``benchmarks/worst_cable_break.py`` (:mod:`~mbcdr_pin.sim.leg_presets`)
``peak_rate``     the winch with the fastest planned rate, at that peak (a frozen or
                  jumping reading matters most on a winch that moves)
``half_period``   half way through the first cycle
``start``         from the start (the task itself is changed)
================  =====================================================================

The search window skips the first 0.2 s (a fault while the run settles says little).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Final

import numpy as np

from ..variants import FAULTS
from .faults import Fault
from .leg_presets import leg_cable_break

if TYPE_CHECKING:
    from ..control.base import Controller
    from ..model.robot import CableRobot

__all__ = ["SETTLE", "default_fault"]

#: The default fault moments are searched after this [s].
SETTLE: Final = 0.2


def default_fault(robot: CableRobot, kind: str, controller: Controller, period: float,
                  dt: float, *, time: float | None = None, cable: str | None = None,
                  size: float | None = None) -> Fault:
    """The fault of scenario ``kind`` (module docs); given values win."""
    spec = FAULTS.get(kind)
    cfg = robot.config.scenarios.faults.get(kind)
    if cfg is not None:
        time = cfg.time if time is None else time
        cable = cfg.cable if cable is None else cable
        size = cfg.size if size is None else size
    if size is None and spec.size is not None:
        size = spec.size.default
    if spec.strike == "start":
        return Fault(kind, 0.0, size=size)
    if spec.strike == "half_period" and not spec.on_a_cable:
        return Fault(kind, 0.5 * period if time is None else float(time), size=size)
    if spec.leg_worst_case and (time is None or cable is None):
        leg = leg_cable_break(robot.config.roles, robot.cable_names)
        if leg is not None:
            leg_cable, leg_phase = leg
            cable = leg_cable if cable is None else cable
            time = leg_phase * period if time is None else time
    k0 = int(round(SETTLE / dt))
    k1 = max(k0 + 1, min(controller.n_ticks, k0 + int(round(period / dt))))
    if cable is None or time is None:
        if spec.strike == "peak_rate":
            signal = np.abs(controller.table("dq_d", k0, k1))
        else:
            signal = controller.table("T_plan", k0, k1)
        if cable is not None:
            j = robot.cable_names.index(cable)
            k = int(np.argmax(signal[:, j]))
        else:
            kk, jj = np.unravel_index(int(np.argmax(signal)), signal.shape)
            k, j = int(kk), int(jj)
            cable = robot.cable_names[j]
        if time is None:
            time = (k0 + k) * dt
    if not spec.on_a_cable:
        return Fault(kind, float(time), size=size)
    return Fault(kind, float(time), robot.cable_names.index(cable), cable, size)
