"""``impedance``: a joint-space spring-damper around the reference through the tension
planner, closed around the load cells (:class:`~mbcdr_pin.control.impedance.
ImpedanceController`); stiffness 0 is transparent."""

from __future__ import annotations

from typing import Any

from ...registry import Key
from ...variants import CONTROLLERS, ControllerContext, ControllerSpec
from ._torque_mode import SUPPORT_KEYS, winch_gains
from .pd import PD_KEYS

#: The impedance's keys (``ImpedanceGains``).
IMPEDANCE_KEYS = (
    Key("stiffness", "float", default=0.0, unit="N m/rad or N/m", range=(0.0, 1e5),
        help="impedance stiffness K around the reference (0: transparent)"),
    Key("damping", "float", unit="N m s/rad or N s/m", range=(0.0, 1e4),
        help="impedance damping D",
        default_text="critical on the lightest joint at the given stiffness, 2 sqrt(K I), "
        "I its inertia 1/(M^-1)_ii at home (0 at stiffness 0; "
        "control.impedance.default_damping)"),
    Key("guidance", "float", default=0.0, range=(0.0, 1.0),
        help="the winches hold the cables this share of the way from the "
        "estimate to the reference (1: the cables' own stiffness holds the reference)"),
    *SUPPORT_KEYS,
)


def build(ctx: ControllerContext) -> Any:
    from ..impedance import ImpedanceController, ImpedanceGains, default_damping

    given = dict(ctx.given)
    if given.get("damping") is None:
        given["damping"] = default_damping(ctx.robot, float(given.get("stiffness") or 0.0))
    return ImpedanceController(ctx.robot, ctx.reference,
                               ImpedanceGains().with_values(given), winch_gains(ctx),
                               stretch_compensation=ctx.options.stretch_compensation,
                               tension_solver=ctx.tension_solver)


CONTROLLER = CONTROLLERS.register(ControllerSpec(
    name="impedance", help="joint-space impedance through the tension QP on the load "
    "cells (stiffness 0: transparent)", keys=(*PD_KEYS, *IMPEDANCE_KEYS), baseline="ctc",
    build=build, order=5))
