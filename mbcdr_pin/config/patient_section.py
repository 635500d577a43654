"""The ``patient:`` section of the cable file: the active patient the plant carries in the
``patient-active`` and ``patient-alone`` scenarios.

Every key is optional; a key not set takes the default below (``docs/patient.md`` gives
the law, each default and its source).

================  ==================================================================
key               value
================  ==================================================================
``intent``        what the patient tries to walk: ``task`` (default: the cable
                  file's task), a named deviation of a model that declares them
                  (the leg: ``stiff-knee``, :mod:`mbcdr_pin.plan.gait_deviations`),
                  or a trajectory file (a path, relative to the cable file)
``strength``      the share of a healthy patient's torque [-], in [0, 1] (default 1;
                  0: a passive patient)
``omega``         the bandwidth of the patient's feedback ω [rad/s] (default 6)
``zeta``          its damping ratio ζ [-] (default 1)
``delay``         the patient's feedback delay [s] (default 0.06)
``stiffness``     the intrinsic (undelayed) joint stiffness of the muscles
                  [N m/rad or N/m] (default 10)
``damping``       the intrinsic joint damping [N m s/rad or N s/m] (default 0.5)
``deviation``     the size of a named deviation [-] (its own default; for
                  ``stiff-knee`` the share of the knee flexion kept, 0.5)
``spasticity``    optional: a velocity-dependent stretch reflex (Lance 1980), a
                  mapping of ``joints`` (required: driven joints, or roles of the
                  cable file's ``roles``), ``threshold`` [rad/s or m/s] (default 1),
                  ``gain`` [N m s/rad or N s/m] (default 0.5), ``delay`` [s]
                  (default 0.04) and ``direction`` (``both``, default; ``positive``,
                  ``negative``: the joint motion that stretches the spastic muscle)
================  ==================================================================
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

from .validators import Reader

__all__ = ["PATIENT_KEYS", "SPASTICITY_KEYS", "PatientConfig", "SpasticityConfig",
           "parse_patient"]

PATIENT_KEYS: Final = ("intent", "strength", "omega", "zeta", "delay", "stiffness",
                       "damping", "deviation", "spasticity")
SPASTICITY_KEYS: Final = ("joints", "threshold", "gain", "delay", "direction")
#: The joint motions that stretch the spastic muscle (docs/patient.md, "Spasticity").
SPASTICITY_DIRECTIONS: Final = ("both", "positive", "negative")
#: The reflex's default threshold velocity [rad/s], gain [N m s/rad] and delay [s]
#: (this project's choices, docs/patient.md).
DEFAULT_SPASTIC_THRESHOLD: Final = 1.0
DEFAULT_SPASTIC_GAIN: Final = 0.5
DEFAULT_SPASTIC_DELAY: Final = 0.04
#: The default feedback bandwidth [rad/s], damping ratio [-] and delay [s]
#: (docs/patient.md, "The patient model").
DEFAULT_OMEGA: Final = 6.0
DEFAULT_ZETA: Final = 1.0
DEFAULT_DELAY: Final = 0.06
#: The default intrinsic stiffness [N m/rad] and damping [N m s/rad] of every joint.
DEFAULT_STIFFNESS: Final = 10.0
DEFAULT_DAMPING: Final = 0.5
#: The longest delay accepted [s].
DELAY_MAX: Final = 0.5


@dataclass(frozen=True)
class SpasticityConfig:
    """The ``patient.spasticity`` section: a velocity-dependent stretch reflex.

    Attributes:
        joints: the driven joints it acts on (roles resolved to their joints).
        threshold: the threshold velocity v_th [rad/s or m/s], >= 0.
        gain: the reflex gain G [N m s/rad or N s/m], >= 0.
        delay: the reflex delay δ_s [s].
        direction: ``both``, ``positive`` or ``negative``: the joint motion that
            stretches the spastic muscle (the reflex resists that motion only).
    """

    joints: tuple[str, ...]
    threshold: float = DEFAULT_SPASTIC_THRESHOLD
    gain: float = DEFAULT_SPASTIC_GAIN
    delay: float = DEFAULT_SPASTIC_DELAY
    direction: str = "both"


@dataclass(frozen=True)
class PatientConfig:
    """The ``patient:`` section.

    Attributes:
        intent: ``"task"``, a deviation's name, or a trajectory file (``file``).
        file: the trajectory file of the intent (resolved), or None.
        strength: the share of a healthy patient's torque [-].
        omega: the feedback bandwidth [rad/s]; zeta: its damping ratio [-].
        delay: the feedback delay [s].
        stiffness, damping: the intrinsic joint stiffness [N m/rad] and damping
            [N m s/rad], without delay.
        deviation: the size of a named deviation [-] (None: its default).
        spasticity: the stretch reflex (None: none).
    """

    intent: str = "task"
    file: Path | None = None
    strength: float = 1.0
    omega: float = DEFAULT_OMEGA
    zeta: float = DEFAULT_ZETA
    delay: float = DEFAULT_DELAY
    stiffness: float = DEFAULT_STIFFNESS
    damping: float = DEFAULT_DAMPING
    deviation: float | None = None
    spasticity: SpasticityConfig | None = None


def parse_spasticity(rd: Reader, raw: Any, joints: Sequence[str],
                     roles: Mapping[str, str]) -> SpasticityConfig:
    """The ``patient.spasticity`` section; a joint is a driven joint's name or a role
    of the cable file's ``roles`` (resolved to its joint)."""
    key = "patient.spasticity"
    s = rd.mapping(raw, key, ("joints",), SPASTICITY_KEYS[1:])
    names = rd.names(s["joints"], f"{key}.joints")
    resolved: list[str] = []
    for i, nm in enumerate(names):
        j = nm if nm in joints else roles.get(nm)
        if j is None:
            raise rd.fail(f"not a driven joint nor a role (joints: {', '.join(joints)})",
                          f"{key}.joints[{i}]", nm)
        if j in resolved:
            raise rd.fail("the joint is named twice", f"{key}.joints[{i}]", nm)
        resolved.append(j)
    vals: dict[str, Any] = {}
    if "threshold" in s:
        vals["threshold"] = rd.number(s["threshold"], f"{key}.threshold", lo=0.0, hi=1e2,
                                      unit="rad/s or m/s")
    if "gain" in s:
        vals["gain"] = rd.number(s["gain"], f"{key}.gain", lo=0.0, hi=1e3,
                                 unit="N m s/rad or N s/m")
    if "delay" in s:
        vals["delay"] = rd.number(s["delay"], f"{key}.delay", lo=0.0, hi=DELAY_MAX, unit="s")
    if "direction" in s:
        vals["direction"] = rd.choice(s["direction"], f"{key}.direction",
                                      SPASTICITY_DIRECTIONS)
    return SpasticityConfig(joints=tuple(resolved), **vals)


def parse_patient(rd: Reader, raw: Any, base: Path | None, joints: Sequence[str] = (),
                  roles: Mapping[str, str] | None = None) -> PatientConfig:
    """Read and validate the section; errors name the key and the value. A path-like
    intent (with a ``/`` or a suffix) is a trajectory file, which must exist; the
    spasticity's joints are checked against ``joints`` and ``roles``."""
    s = rd.mapping(raw, "patient", (), PATIENT_KEYS)
    intent, file = "task", None
    if "intent" in s:
        intent = rd.string(s["intent"], "patient.intent")
        if "/" in intent or "." in intent:
            path = Path(intent)
            path = path if path.is_absolute() or base is None else base / path
            if not path.is_file():
                raise rd.fail("no such trajectory file", "patient.intent", s["intent"])
            file = path.resolve()
    vals: dict[str, Any] = {}
    if "strength" in s:
        vals["strength"] = rd.number(s["strength"], "patient.strength", lo=0.0, hi=1.0)
    if "omega" in s:
        vals["omega"] = rd.number(s["omega"], "patient.omega", lo=0.0, lo_open=True,
                                  hi=1e3, unit="rad/s")
    if "zeta" in s:
        vals["zeta"] = rd.number(s["zeta"], "patient.zeta", lo=0.0, hi=10.0)
    if "delay" in s:
        vals["delay"] = rd.number(s["delay"], "patient.delay", lo=0.0, hi=DELAY_MAX,
                                  unit="s")
    if "stiffness" in s:
        vals["stiffness"] = rd.number(s["stiffness"], "patient.stiffness", lo=0.0, hi=1e4,
                                      unit="N m/rad or N/m")
    if "damping" in s:
        vals["damping"] = rd.number(s["damping"], "patient.damping", lo=0.0, hi=1e3,
                                    unit="N m s/rad or N s/m")
    if "deviation" in s:
        vals["deviation"] = rd.number(s["deviation"], "patient.deviation", lo=0.0, hi=2.0)
    if "spasticity" in s:
        vals["spasticity"] = parse_spasticity(rd, s["spasticity"], joints, roles or {})
    return PatientConfig(intent=intent, file=file, **vals)
