"""What the torque modes' declarations share (``impedance``, ``path``): the supports'
keys, the assist-as-needed rule's, the observer's, and the winch loop's gains. A module
of the package that declares no controller (its name starts with ``_``)."""

from __future__ import annotations

from typing import Any

from ...registry import Key

#: The keys every torque mode declares alike (``control.torque_mode``).
SUPPORT_KEYS = (
    Key("gravity_support", "float", default=0.0, range=(0.0, 1.0),
        help="the share of the limb's gravity torque the robot carries"),
    Key("feedforward", "float", default=0.0, range=(0.0, 1.0),
        help="the share of the reference's planned joint torque fed forward"),
    Key("aan_forgetting", "float", default=1.0, range=(0.0, 1.0),
        help="assist as needed: the forgetting factor f of K = f K + g e, cycle by cycle"),
    Key("aan_gain", "float", default=0.0, unit="N m/rad per rad, N/m per m",
        range=(0.0, 1e6), help="assist as needed: the error gain g of K = f K + g e "
        "(0: off; impedance: joint stiffness per joint error, path: the wall's stiffness "
        "per excursion beyond the tunnel)"),
    Key("observer_gain", "float", default=50.0, unit="1/s", range=(0.0, 1e3),
        lo_open=True, help="the momentum observer's bandwidth K_O"),
)

#: The winch loop's bandwidth over the PD's (the model's rule): the tension loop follows
#: the limb's cable rates, so it runs faster than a position servo [-].
WINCH_BANDWIDTH_FACTOR = 2.0


def winch_gains(ctx: Any) -> Any:
    """The winch loop's PD: the model's PD at :data:`WINCH_BANDWIDTH_FACTOR` times its
    bandwidth, with the given ``kp``, ``kd``."""
    from ..gains import PDGains

    f = WINCH_BANDWIDTH_FACTOR
    return PDGains(ctx.pd_gains.kp * f * f, ctx.pd_gains.kd * f).with_values(ctx.given)
