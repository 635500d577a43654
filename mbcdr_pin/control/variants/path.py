"""``path``: a tunnel around the end effector's path (the Lokomat's path control, C-ALEX's
force field), force only beyond its width plus an optional support along the path,
through the tension planner on the load cells (:class:`~mbcdr_pin.control.path.
PathController`)."""

from __future__ import annotations

from typing import Any

from ...registry import Key
from ...variants import CONTROLLERS, ControllerContext, ControllerSpec
from ._torque_mode import SUPPORT_KEYS, winch_gains
from .pd import PD_KEYS

#: The path mode's own keys (``PathGains``; defaults and their reasons in
#: docs/patient.md, "The path mode").
PATH_KEYS = (
    Key("tunnel_width", "float", default=0.02, unit="m", range=(0.0, 1.0),
        help="the tunnel's half-width around the end effector's path: no force inside"),
    Key("tunnel_stiffness", "float", default=5000.0, unit="N/m", range=(0.0, 1e5),
        help="the tunnel wall's stiffness beyond the width"),
    Key("tunnel_damping", "float", default=100.0, unit="N s/m", range=(0.0, 1e4),
        help="the tunnel wall's damping of the normal velocity beyond the width"),
    Key("path_support", "float", default=0.0, unit="N", range=(0.0, 1e3),
        help="a force along the path, in the reference's direction of motion"),
)


def build(ctx: ControllerContext) -> Any:
    from ..path import PathController, PathGains

    return PathController(ctx.robot, ctx.reference, PathGains().with_values(ctx.given),
                          winch_gains(ctx),
                          stretch_compensation=ctx.options.stretch_compensation,
                          tension_solver=ctx.tension_solver)


CONTROLLER = CONTROLLERS.register(ControllerSpec(
    name="path", help="a tunnel around the end effector's path through the tension QP on "
    "the load cells (force only beyond the width)", keys=(*PD_KEYS, *PATH_KEYS,
                                                            *SUPPORT_KEYS),
    baseline="impedance", build=build, order=6))
