"""The ``joints_passive:`` section of the cable file: end stops, joint damping, the leg's
passive moments, and whether the controller knows them.

Every key is optional; a key not set takes the default of
:mod:`mbcdr_pin.model.passive` (``docs/passive_joints.md`` gives each default and its
source). Units follow the joint: N m/rad, N m s/rad and rad for a revolute joint, N/m,
N s/m and m for a prismatic one.

=======================  ==============================================================
key                      value
=======================  ==============================================================
``end_stops``            ``true`` (default) or ``false``
``stiffness``            the stops' stiffness k [N m/rad or N/m]
``damping``              the stops' damping c [N m s/rad or N s/m]; overrides
                         ``damping_ratio``
``damping_ratio``        ζ [-] of the stop against the joint's effective inertia at home
``transition``           the width over which a stop ramps in [rad or m]
``offset``               where a stop begins beyond the URDF limit [rad or m] (0: at it)
``joint_damping``        viscous damping over the whole range [N m s/rad or N s/m]
``joints``               ``{JOINT: {any of the six keys above}}``: per-joint overrides
``leg``                  the leg's passive elastic moments (needs ``roles``):
                         ``true`` (default with roles) or ``false``
``leg_scale``            a factor on those moments [-] (default 1: the published values)
``known_to_controller``  ``true`` (default): the planner and the controllers include
                         the passive moments in their feed-forward; ``false``: only the
                         plant has them
=======================  ==============================================================
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Final

from .validators import Reader

__all__ = ["JOINT_KEYS", "PASSIVE_KEYS", "PassiveJointsConfig", "parse_joints_passive"]

#: Per-joint keys: (strictly positive?, largest accepted, unit).
_NUMBERS: Final = {
    "stiffness": (True, 1e9, "N m/rad or N/m"),
    "damping": (False, 1e7, "N m s/rad or N s/m"),
    "damping_ratio": (False, 10.0, ""),
    "transition": (True, 1.0, "rad or m"),
    "offset": (False, 1.0, "rad or m"),
    "joint_damping": (False, 1e6, "N m s/rad or N s/m"),
}
#: The keys a joint's override may set.
JOINT_KEYS: Final = ("end_stops", *_NUMBERS)
PASSIVE_KEYS: Final = (*JOINT_KEYS, "joints", "leg", "leg_scale", "known_to_controller")
#: The largest ``leg_scale`` accepted [-].
LEG_SCALE_MAX: Final = 10.0


@dataclass(frozen=True)
class PassiveJointsConfig:
    """The ``joints_passive:`` section as written (``None``: the default applies).

    Attributes:
        values: the keys of :data:`JOINT_KEYS` set for every joint.
        joints: per-joint overrides, joint name -> the keys it sets.
        leg: the leg's passive moments on (True), off (False), or the default (None:
            on when the cable file names leg roles).
        leg_scale: the factor on the leg's moments (None: 1).
        known_to_controller: the controller includes the passive moments.
    """

    values: Mapping[str, Any] = field(default_factory=dict)
    joints: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    leg: bool | None = None
    leg_scale: float | None = None
    known_to_controller: bool = True


def _joint_values(rd: Reader, s: Mapping[str, Any], key: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    if "end_stops" in s:
        out["end_stops"] = rd.boolean(s["end_stops"], f"{key}.end_stops")
    for k, (strict, hi, unit) in _NUMBERS.items():
        if k in s:
            out[k] = rd.number(s[k], f"{key}.{k}", lo=0.0, lo_open=strict, hi=hi, unit=unit)
    if "damping" in out and "damping_ratio" in out:
        raise rd.fail("set damping [N m s/rad] or damping_ratio [-], not both",
                      f"{key}.damping_ratio", s["damping_ratio"])
    return out


def parse_joints_passive(rd: Reader, raw: Any, joints: Sequence[str],
                         roles: Mapping[str, str]) -> PassiveJointsConfig:
    """Read and validate the section; errors name the key and the value."""
    s = rd.mapping(raw, "joints_passive", (), PASSIVE_KEYS)
    values = _joint_values(rd, s, "joints_passive")
    per: dict[str, dict[str, Any]] = {}
    if "joints" in s:
        j = rd.mapping(s["joints"], "joints_passive.joints", (), tuple(joints))
        for name, over in j.items():
            key = f"joints_passive.joints.{name}"
            per[str(name)] = _joint_values(rd, rd.mapping(over, key, (), JOINT_KEYS), key)
    leg = None
    if "leg" in s:
        leg = rd.boolean(s["leg"], "joints_passive.leg")
        if leg and not roles:
            raise rd.fail("the leg's passive moments need the leg roles (roles: {hip: ..., "
                          "knee: ..., ankle: ...})", "joints_passive.leg", s["leg"])
    scale = None
    if "leg_scale" in s:
        scale = rd.number(s["leg_scale"], "joints_passive.leg_scale", lo=0.0,
                          hi=LEG_SCALE_MAX)
    known = rd.boolean(s["known_to_controller"], "joints_passive.known_to_controller") \
        if "known_to_controller" in s else True
    return PassiveJointsConfig(values=values, joints=per, leg=leg, leg_scale=scale,
                               known_to_controller=known)
