"""``pd``: the PD baseline (:class:`~mbcdr_pin.control.pd.PDController`)."""

from __future__ import annotations

from typing import Any

from ...registry import Key
from ...variants import CONTROLLERS, ControllerContext, ControllerSpec

_RULE = ("the model's rule (control.gains.model_gains); impedance and path: at twice its "
         "bandwidth (kp x 4, kd x 2)")

#: The PD gains, one value or one per winch (``PDGains``).
PD_KEYS = (
    Key("kp", "floats", unit="N m/rad", range=(0.0, 1e4), lo_open=True,
        help="PD stiffness kp", default_text=_RULE),
    Key("kd", "floats", unit="N m s/rad", range=(0.0, 1e3),
        help="PD damping kd", default_text=_RULE),
)


def build(ctx: ControllerContext) -> Any:
    from ..pd import PDController

    return PDController(ctx.robot, ctx.reference, ctx.pd_gains.with_values(ctx.given),
                        stretch_compensation=ctx.options.stretch_compensation,
                        tension_solver=ctx.tension_solver)


CONTROLLER = CONTROLLERS.register(ControllerSpec(
    name="pd", help="the PD baseline", keys=PD_KEYS, baseline="smc", build=build, order=4))
