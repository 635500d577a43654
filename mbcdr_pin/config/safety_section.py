"""The ``safety:`` section of the cable file: the supervisor's thresholds.

Every key is optional; a key not set takes the default that
:func:`mbcdr_pin.safety.settings.resolve_settings` derives from the robot, the task, the
sensors and the control period (the README's table gives each default and its reason).

=======================  ==============================================================
key                      value
=======================  ==============================================================
``enabled``              ``true`` (default) or ``false``
``tension_band``         δ [N]: the tension monitor trips outside [t_min − δ, t_max + δ]
``tension_hold``         [s] the violation must last this long
``rom``                  ``{JOINT: [lo, hi]}`` the patient's range of motion [rad or m]
``rom_margin``           [rad or m] the default range of motion is the URDF's limits
                         less this margin
``joint_speed``          [rad/s or m/s] one number, or one per joint
``winch_speed``          [rad/s] one number, or one per winch
``speed_hold``           [s]
``torque_hold``          [s] saturation at ±torque_max longer than this trips
``encoder_jump``         [rad] a reading that moves more than this in one tick
``frozen_rate``          [rad/s] an encoder rate this far from the commanded one
``frozen_hold``          [s]
``residual``             [m] forward-kinematics residual (length no posture explains)
``residual_hold``        [s]
``winch_model``          [N] load cell against the winch's equation, filtered
``winch_model_hz``       [Hz] that filter's cutoff
``winch_model_hold``     [s]
``motor``                [-] a drive's applied torque off its last command by more than
                         this fraction of its torque_max
``overrun``              [s] a controller tick longer than this (wall clock)
``overrun_action``       ``warn`` (default: an event only) or ``stop``
``rest_speed``           [rad/s or m/s] at rest: every joint slower than this
``stop_duration``        [s] the controlled stop's duration
=======================  ==============================================================
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Final

import numpy as np

from .validators import Reader

__all__ = ["OVERRUN_ACTIONS", "SAFETY_KEYS", "SafetyConfig", "parse_safety"]

OVERRUN_ACTIONS: Final = ("warn", "stop")

#: Scalar keys: (strictly positive?, largest accepted, unit).
_SCALARS: Final = {
    "tension_band": (False, 1e4, "N"), "tension_hold": (False, 10.0, "s"),
    "rom_margin": (False, 1.0, "rad or m"), "speed_hold": (False, 10.0, "s"),
    "torque_hold": (False, 10.0, "s"), "frozen_rate": (True, 1e4, "rad/s"),
    "frozen_hold": (False, 10.0, "s"), "residual": (True, 1.0, "m"),
    "residual_hold": (False, 10.0, "s"), "winch_model": (True, 1e5, "N"),
    "winch_model_hz": (True, 1e4, "Hz"), "winch_model_hold": (False, 10.0, "s"),
    "overrun": (True, 10.0, "s"), "rest_speed": (True, 100.0, "rad/s or m/s"),
    "stop_duration": (True, 10.0, "s"), "motor": (True, 1e9, "fraction of torque_max"),
}
#: Keys with one number or one per joint / winch: (per what, largest, unit).
_VECTORS: Final = {"joint_speed": ("joint", 1e3, "rad/s or m/s"),
                   "winch_speed": ("winch", 1e5, "rad/s"),
                   "encoder_jump": ("winch", 1e3, "rad")}
SAFETY_KEYS: Final = ("enabled", "rom", "overrun_action", *_SCALARS, *_VECTORS)


@dataclass(frozen=True)
class SafetyConfig:
    """The ``safety:`` section as written (``None``: the default applies)."""

    enabled: bool = True
    values: Mapping[str, Any] = field(default_factory=dict)   # key -> float or (k,) array
    rom: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    overrun_action: str = "warn"


def parse_safety(rd: Reader, raw: Any, joints: Sequence[str], m: int) -> SafetyConfig:
    """Read and validate the section; errors name the key and the value."""
    s = rd.mapping(raw, "safety", (), SAFETY_KEYS)
    values: dict[str, Any] = {}
    for k, (strict, hi, unit) in _SCALARS.items():
        if k in s:
            values[k] = rd.number(s[k], f"safety.{k}", lo=0.0, lo_open=strict, hi=hi,
                                  unit=unit)
    for k, (per, hi, unit) in _VECTORS.items():
        if k in s:
            size = len(joints) if per == "joint" else m
            arr = rd.per_item(s[k], size, f"safety.{k}", strict_positive=True)
            if np.any(arr > hi):
                raise rd.fail(f"must be <= {hi:g} {unit}", f"safety.{k}", s[k])
            values[k] = arr
    rom: dict[str, tuple[float, float]] = {}
    if "rom" in s:
        r = rd.mapping(s["rom"], "safety.rom", (), tuple(joints))
        for joint, pair in r.items():
            lo, hi = rd.vector(pair, f"safety.rom.{joint}", 2)
            if not lo < hi:
                raise rd.fail("expected [lower, upper] with lower < upper",
                              f"safety.rom.{joint}", pair)
            rom[str(joint)] = (float(lo), float(hi))
    enabled = rd.boolean(s["enabled"], "safety.enabled") if "enabled" in s else True
    action = rd.choice(s["overrun_action"], "safety.overrun_action", OVERRUN_ACTIONS) \
        if "overrun_action" in s else "warn"
    return SafetyConfig(enabled=enabled, values=values, rom=rom, overrun_action=action)


def as_mapping(cfg: SafetyConfig) -> Mapping[str, Any]:
    """JSON-ready, for the provenance."""
    out: dict[str, Any] = {"enabled": cfg.enabled, "overrun_action": cfg.overrun_action}
    out.update({k: (np.asarray(v).tolist()) for k, v in cfg.values.items()})
    if cfg.rom:
        out["rom"] = {k: list(v) for k, v in cfg.rom.items()}
    return out
