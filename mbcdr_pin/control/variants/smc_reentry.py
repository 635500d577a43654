"""``smc-reentry``: the paper's SMC with the estimate, the load cells, joint feedback and a
planned re-entry (:class:`~mbcdr_pin.control.smc_reentry.ReentrySMC`), the default."""

from __future__ import annotations

from typing import Any

from ...registry import Key
from ...variants import CONTROLLERS, ControllerContext, ControllerSpec
from .smc import SMC_KEYS

_JG = "control.smc_reentry.default_joint_gains"

#: The joint feedback and the re-entry planner (``JointGains``).
REENTRY_KEYS = (
    Key("joint_omega", "float", unit="rad/s", range=(0.0, 1e4),
        help="joint-feedback bandwidth", default_text=_JG),
    Key("joint_zeta", "float", range=(0.0, 10.0), help="joint-feedback damping ratio",
        default_text=_JG),
    Key("reentry_margin", "float", unit="N", range=(0.0, 1e4),
        help="tension margin a re-entry keeps", default_text=_JG),
    Key("reentry_min_duration", "float", unit="s", range=(0.0, 10.0), lo_open=True,
        help="shortest re-entry", default_text=_JG),
    Key("reentry_max_accel", "float", unit="rad/s^2 or m/s^2", range=(0.0, 1e5),
        lo_open=True, help="largest joint acceleration of a re-entry", default_text=_JG),
    Key("reentry_trigger", "float", unit="rad or m", range=(0.0, 10.0), lo_open=True,
        help="joint error that triggers a re-entry", default_text=_JG),
    Key("reentry_min_interval", "float", unit="s", range=(0.0, 100.0),
        help="shortest time between two re-entries", default_text=_JG),
    Key("reentry_planner", "str", default="min-time", choices=("min-time", "quintic"),
        help="re-entry planner: the shortest tension-feasible shape (the quintic as its "
        "fallback), or the quintic alone"),
)


def build(ctx: ControllerContext) -> Any:
    from ..smc_reentry import ReentrySMC, default_joint_gains

    o = ctx.options
    gains = ctx.smc_gains.with_values(ctx.given)
    planner = ctx.given.get("reentry_planner")
    return ReentrySMC(ctx.robot, ctx.reference, gains,
                      joint=default_joint_gains(ctx.robot, gains, ctx.reference).with_values(
                          ctx.given),
                      switching=o.switching, stretch_compensation=o.stretch_compensation,
                      tension_solver=ctx.tension_solver,
                      planner="min-time" if planner is None else str(planner))


CONTROLLER = CONTROLLERS.register(ControllerSpec(
    name="smc-reentry", help="the paper's SMC with the estimate, load cells, joint feedback "
    "and a planned re-entry", keys=(*SMC_KEYS, *REENTRY_KEYS), baseline="smc", build=build,
    order=1))
