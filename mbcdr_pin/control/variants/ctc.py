"""``ctc``: computed torque through the tension QP
(:class:`~mbcdr_pin.control.ctc.ComputedTorqueController`)."""

from __future__ import annotations

from typing import Any

from ...registry import Key
from ...variants import CONTROLLERS, ControllerContext, ControllerSpec
from .pd import PD_KEYS

#: The joint loop of the computed torque (``CTCGains``).
CTC_KEYS = (
    Key("ctc_omega", "float", unit="rad/s", range=(0.0, 1e4), lo_open=True,
        help="CTC joint-loop bandwidth", default_text="the SMC surface's rate lambda"),
    Key("ctc_zeta", "float", range=(0.0, 10.0), lo_open=True,
        help="CTC joint-loop damping ratio", default_text="control.ctc.default_ctc_gains"),
)


def build(ctx: ControllerContext) -> Any:
    from ..ctc import ComputedTorqueController, default_ctc_gains

    return ComputedTorqueController(ctx.robot, ctx.reference,
                                    default_ctc_gains(ctx.smc_gains).with_values(ctx.given),
                                    ctx.pd_gains.with_values(ctx.given),
                                    stretch_compensation=ctx.options.stretch_compensation,
                                    tension_solver=ctx.tension_solver)


CONTROLLER = CONTROLLERS.register(ControllerSpec(
    name="ctc", help="computed torque through the tension QP", keys=(*PD_KEYS, *CTC_KEYS),
    baseline="smc-reentry", build=build, order=3))
