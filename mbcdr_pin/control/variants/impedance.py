"""``impedance``: a joint-space spring-damper around the reference through the tension
planner, closed around the load cells (:class:`~mbcdr_pin.control.impedance.
ImpedanceController`); stiffness 0 is transparent."""

from __future__ import annotations

from typing import Any

from ...registry import Key
from ...variants import CONTROLLERS, ControllerContext, ControllerSpec
from .pd import PD_KEYS

#: The impedance's keys (``ImpedanceGains``).
IMPEDANCE_KEYS = (
    Key("stiffness", "float", default=0.0, unit="N m/rad or N/m", range=(0.0, 1e5),
        help="impedance stiffness K around the reference (0: transparent)"),
    Key("damping", "float", default=0.0, unit="N m s/rad or N s/m", range=(0.0, 1e4),
        help="impedance damping D"),
    Key("gravity_support", "float", default=0.0, range=(0.0, 1.0),
        help="the share of the limb's gravity torque the robot carries"),
    Key("feedforward", "float", default=0.0, range=(0.0, 1.0),
        help="the share of the reference's planned joint torque fed forward"),
    Key("guidance", "float", default=0.0, range=(0.0, 1.0),
        help="the winches hold the cables this share of the way from the "
        "estimate to the reference (1: the cables' own stiffness holds the reference)"),
    Key("aan_forgetting", "float", default=1.0, range=(0.0, 1.0),
        help="assist as needed: the forgetting factor f of K = f K + g e, cycle by cycle"),
    Key("aan_gain", "float", default=0.0, unit="N m/rad per rad", range=(0.0, 1e6),
        help="assist as needed: the error gain g of K = f K + g e (0: off)"),
    Key("observer_gain", "float", default=50.0, unit="1/s", range=(0.0, 1e3),
        lo_open=True, help="the momentum observer's bandwidth K_O"),
)


#: The winch loop's bandwidth over the PD's (the model's rule): the tension loop follows
#: the limb's cable rates, so it runs faster than a position servo [-].
WINCH_BANDWIDTH_FACTOR = 2.0


def build(ctx: ControllerContext) -> Any:
    from ..gains import PDGains
    from ..impedance import ImpedanceController, ImpedanceGains

    f = WINCH_BANDWIDTH_FACTOR
    winch = PDGains(ctx.pd_gains.kp * f * f, ctx.pd_gains.kd * f).with_values(ctx.given)
    return ImpedanceController(ctx.robot, ctx.reference,
                               ImpedanceGains().with_values(ctx.given), winch,
                               stretch_compensation=ctx.options.stretch_compensation,
                               tension_solver=ctx.tension_solver)


CONTROLLER = CONTROLLERS.register(ControllerSpec(
    name="impedance", help="joint-space impedance through the tension QP on the load "
    "cells (stiffness 0: transparent)", keys=(*PD_KEYS, *IMPEDANCE_KEYS), baseline="ctc",
    build=build, order=5))
