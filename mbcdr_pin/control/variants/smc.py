"""``smc``: the paper's sliding-mode controller as published, corrected
(:class:`~mbcdr_pin.control.smc.SlidingModeController`)."""

from __future__ import annotations

from typing import Any

from ...registry import Key
from ...variants import CONTROLLERS, ControllerContext, ControllerSpec

_RULE = "the model's rule (control.gains.model_gains)"

#: The sliding-mode gains, one value or one per winch (``SMCGains``).
SMC_KEYS = (
    Key("lambda", "floats", unit="1/s", range=(0.0, 1e4), lo_open=True,
        help="SMC sliding-surface slope lambda", default_text=_RULE),
    Key("K", "floats", unit="rad/s^2", range=(0.0, 1e7), lo_open=True,
        help="SMC switching gain K", default_text=_RULE),
    Key("beta", "floats", unit="1/s", range=(0.0, 1e4),
        help="SMC linear reaching gain beta", default_text=_RULE),
    Key("phi", "floats", unit="rad/s", range=(0.0, 1e6), lo_open=True,
        help="SMC boundary-layer width phi", default_text=_RULE),
)


def build(ctx: ControllerContext) -> Any:
    from ..smc import SlidingModeController

    o = ctx.options
    return SlidingModeController(ctx.robot, ctx.reference, ctx.smc_gains.with_values(ctx.given),
                                 switching=o.switching, law=o.law,
                                 stretch_compensation=o.stretch_compensation,
                                 tension_solver=ctx.tension_solver)


CONTROLLER = CONTROLLERS.register(ControllerSpec(
    name="smc", help="the paper's SMC as published (corrected)", keys=SMC_KEYS,
    baseline="pd", build=build, order=2))
