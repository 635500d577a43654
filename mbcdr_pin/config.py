"""Cable layout and robot configuration: ``cables.yaml`` to validated frozen dataclasses.

Built once at the edge (YAML or Python) and validated there; inner code trusts them.
Every bad value raises :class:`~mbcdr_pin.exceptions.ConfigError` whose message names
the file, the key path (``cables[2].bounds.t_min``) and the value.

Example ``cables.yaml``::

    robot: urdf/lower_limb.urdf        # relative to this file, or example-robot-data:<path>
    gravity: [0.0, 0.0, -9.81]         # [m/s^2]
    joints: [hip, knee, ankle]         # theta, in kinematic order; other joints are locked
    cables:
      - name: front_thigh
        anchor: [0.6, -0.09, 1.3]      # A_j in the world [m], or {relative_to: hip, point: [...]}
        attachment: {link: thigh, point: [0.07, 0.0, -0.25]}   # B_j in the link frame [m]
        winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 5.0e-4,
                coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
        bounds: {t_min: 10.0, t_max: 300.0}                   # [N]
        cable: {stiffness: 5.0e4, damping: 50.0}               # [N/m], [N s/m]
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .exceptions import ConfigError


# --------------------------------------------------------------------------------------
# Dataclasses
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class WinchConfig:
    """A helical drum driven by a motor through a transmission.

    Attributes:
        drum_radius: drum radius e [m].
        pitch: helix pitch p [m] (cable advance along the drum axis per turn).
        ratio: transmission ratio kappa [-] between the motor angle and the drum angle.
        inertia: winch inertia I_m about the motor axis [kg m^2].
        coulomb: Coulomb friction F_s [N m].
        viscous: viscous friction F_v [N m s/rad].
        torque_max: motor torque limit [N m].
    """

    drum_radius: float
    pitch: float
    ratio: float
    inertia: float
    coulomb: float
    viscous: float
    torque_max: float

    @property
    def r(self) -> float:
        r"""Cable paid out per radian of motor angle [m/rad].

        Eq. (4), corrected (PAPER_NOTES item 1): a helix of radius e and pitch p has
        arc length :math:`\sqrt{e^2 + (p/2\pi)^2}` per radian, so

        .. math:: r_j = \kappa_j \sqrt{e_j^2 + \left(\frac{p_j}{2\pi}\right)^2}
        """
        return drum_rate(self.drum_radius, self.pitch, self.ratio)


def drum_rate(drum_radius: float, pitch: float, ratio: float = 1.0) -> float:
    """Eq. (4), corrected: ``r = kappa * sqrt(e**2 + (p / (2 pi))**2)`` [m/rad]."""
    return ratio * math.sqrt(drum_radius**2 + (pitch / (2.0 * math.pi)) ** 2)


@dataclass(frozen=True)
class AnchorSpec:
    """Winch exit point A_j: ``point`` [m] in world axes, from ``relative_to``'s origin.

    ``relative_to`` is ``None`` for an absolute world point, or the name of a frame or
    joint of the robot whose origin at the home posture is added (for example ``hip``).
    """

    point: np.ndarray
    relative_to: str | None = None


@dataclass(frozen=True)
class AttachmentSpec:
    """Attachment point B_j on a link.

    Either an absolute ``point`` [m] in the link frame, or ``along`` (a fraction of the
    segment from the link's origin to its distal joint) plus an ``offset`` [m] in the
    link frame.
    """

    link: str
    point: np.ndarray | None = None
    along: float | None = None
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))


@dataclass(frozen=True)
class CableConfig:
    """One cable: winch, attachment, tension bounds and elasticity."""

    name: str
    anchor: AnchorSpec
    attachment: AttachmentSpec
    winch: WinchConfig
    t_min: float  # [N], > 0 (PAPER_NOTES item 7)
    t_max: float  # [N]
    stiffness: float  # k_j [N/m]
    damping: float  # c_j [N s/m]


@dataclass(frozen=True)
class RobotConfig:
    """The whole validated configuration."""

    file: Path | None
    robot: Path
    gravity: np.ndarray
    joints: tuple[str, ...]
    cables: tuple[CableConfig, ...]
    home: np.ndarray | None = None  # theta at which q = 0 [rad]; None: zeros
    locked: Mapping[str, float] = field(default_factory=dict)  # posture of locked joints
    extra: Mapping[str, Any] = field(default_factory=dict)  # validated by higher layers

    @property
    def n_cables(self) -> int:
        return len(self.cables)


# --------------------------------------------------------------------------------------
# Validation helpers
# --------------------------------------------------------------------------------------
def check_mapping(raw: Any, allowed: Sequence[str], *, file: Path | str | None = None,
                  key: str = "") -> Mapping[str, Any]:
    """``raw`` as a mapping whose keys are all in ``allowed`` (``None`` is empty).

    Raises:
        ConfigError: not a mapping, or an unknown key (a typo is never ignored), naming
            the file and the key path.
    """
    raw = {} if raw is None else raw
    if not isinstance(raw, Mapping):
        raise ConfigError("expected a mapping", file=file, key=key, value=raw)
    for k in raw:
        if k not in allowed:
            raise ConfigError(f"unknown key '{k}' (allowed: {', '.join(sorted(allowed))})",
                              file=file, key=f"{key}.{k}" if key else str(k))
    return raw


class _Reader:
    """Validates raw YAML values, raising ConfigError that names file and key."""

    def __init__(self, file: Path | None) -> None:
        self.file = file

    def fail(self, reason: str, key: str, value: Any = None) -> ConfigError:
        return ConfigError(reason, file=self.file, key=key, value=value)

    def mapping(self, value: Any, key: str, required: Sequence[str],
                optional: Sequence[str] = ()) -> Mapping[str, Any]:
        if not isinstance(value, Mapping):
            raise self.fail("expected a mapping", key, value)
        for k in required:
            if k not in value:
                raise self.fail(f"missing key '{k}'", f"{key}.{k}" if key else k)
        return check_mapping(value, (*required, *optional), file=self.file, key=key)

    def number(self, value: Any, key: str, *, positive: bool = False,
               nonnegative: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail("expected a number", key, value)
        x = float(value)
        if not math.isfinite(x):
            raise self.fail("expected a finite number", key, value)
        if positive and x <= 0.0:
            raise self.fail("must be > 0", key, value)
        if nonnegative and x < 0.0:
            raise self.fail("must be >= 0", key, value)
        return x

    def vector(self, value: Any, key: str, size: int) -> np.ndarray:
        if not isinstance(value, Sequence) or isinstance(value, str):
            raise self.fail(f"expected a list of {size} numbers", key, value)
        if len(value) != size:
            raise self.fail(f"expected {size} numbers, got {len(value)}", key, value)
        return np.array([self.number(v, f"{key}[{i}]") for i, v in enumerate(value)])

    def string(self, value: Any, key: str) -> str:
        if not isinstance(value, str) or not value:
            raise self.fail("expected a non-empty string", key, value)
        return value


class _Loader(yaml.SafeLoader):
    """SafeLoader that reads YAML 1.2 floats: ``5e4`` and ``1.0e-3`` are numbers.

    (PyYAML follows YAML 1.1, where ``5.0e4`` without an exponent sign is a string.)
    """


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                   |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                   |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                   |[-+]?\.(?:inf|Inf|INF)
                   |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."),
)


def load_yaml(path: Path) -> Any:
    """Read a YAML file with YAML 1.2 number rules; errors name the file and line."""
    try:
        return yaml.load(path.read_text(), Loader=_Loader)  # noqa: S506 (SafeLoader subclass)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(f"not valid YAML{where}", file=path) from exc


_WINCH_KEYS = ("drum_radius", "pitch", "ratio", "inertia", "coulomb", "viscous", "torque_max")
_TOP_REQUIRED = ("robot", "joints", "cables")
_TOP_OPTIONAL = ("gravity", "home", "locked", "controller", "simulation")


def _parse_anchor(rd: _Reader, raw: Any, key: str) -> AnchorSpec:
    if isinstance(raw, Mapping):
        m = rd.mapping(raw, key, ("point",), ("relative_to",))
        rel = rd.string(m["relative_to"], f"{key}.relative_to") if "relative_to" in m else None
        return AnchorSpec(point=rd.vector(m["point"], f"{key}.point", 3), relative_to=rel)
    return AnchorSpec(point=rd.vector(raw, key, 3))


def _parse_attachment(rd: _Reader, raw: Any, key: str) -> AttachmentSpec:
    m = rd.mapping(raw, key, ("link",), ("point", "along", "offset"))
    link = rd.string(m["link"], f"{key}.link")
    if ("point" in m) == ("along" in m):
        raise rd.fail("give exactly one of 'point' or 'along'", key, dict(m))
    if "point" in m:
        if "offset" in m:
            raise rd.fail("'offset' goes with 'along', not with 'point'", f"{key}.offset",
                          m["offset"])
        return AttachmentSpec(link=link, point=rd.vector(m["point"], f"{key}.point", 3))
    along = rd.number(m["along"], f"{key}.along")
    if not 0.0 <= along <= 1.0:
        raise rd.fail("must be within [0, 1]", f"{key}.along", m["along"])
    offset = rd.vector(m.get("offset", [0.0, 0.0, 0.0]), f"{key}.offset", 3)
    return AttachmentSpec(link=link, along=along, offset=offset)


def _parse_cable(rd: _Reader, raw: Any, key: str) -> CableConfig:
    m = rd.mapping(raw, key, ("name", "anchor", "attachment", "winch", "bounds", "cable"))
    name = rd.string(m["name"], f"{key}.name")
    w = rd.mapping(m["winch"], f"{key}.winch", _WINCH_KEYS)
    wk = f"{key}.winch"
    winch = WinchConfig(
        drum_radius=rd.number(w["drum_radius"], f"{wk}.drum_radius", positive=True),
        pitch=rd.number(w["pitch"], f"{wk}.pitch", nonnegative=True),
        ratio=rd.number(w["ratio"], f"{wk}.ratio", positive=True),
        inertia=rd.number(w["inertia"], f"{wk}.inertia", positive=True),
        coulomb=rd.number(w["coulomb"], f"{wk}.coulomb", nonnegative=True),
        viscous=rd.number(w["viscous"], f"{wk}.viscous", nonnegative=True),
        torque_max=rd.number(w["torque_max"], f"{wk}.torque_max", positive=True),
    )
    b = rd.mapping(m["bounds"], f"{key}.bounds", ("t_min", "t_max"))
    t_min = rd.number(b["t_min"], f"{key}.bounds.t_min")
    t_max = rd.number(b["t_max"], f"{key}.bounds.t_max")
    if t_min <= 0.0:
        # PAPER_NOTES item 7: the paper's T_min = -70 N would let cables push.
        raise rd.fail("must be > 0 so that every cable stays taut (cables cannot push)",
                      f"{key}.bounds.t_min", b["t_min"])
    if t_min >= t_max:
        raise rd.fail(f"must be greater than t_min = {t_min:g}", f"{key}.bounds.t_max",
                      b["t_max"])
    if t_max * winch.r > winch.torque_max * (1.0 + 1e-12):
        raise rd.fail(f"t_max x r = {t_max * winch.r:.4g} N m exceeds winch.torque_max = "
                      f"{winch.torque_max:g} N m", f"{key}.bounds.t_max", b["t_max"])
    c = rd.mapping(m["cable"], f"{key}.cable", ("stiffness", "damping"))
    return CableConfig(
        name=name,
        anchor=_parse_anchor(rd, m["anchor"], f"{key}.anchor"),
        attachment=_parse_attachment(rd, m["attachment"], f"{key}.attachment"),
        winch=winch,
        t_min=t_min,
        t_max=t_max,
        stiffness=rd.number(c["stiffness"], f"{key}.cable.stiffness", positive=True),
        damping=rd.number(c["damping"], f"{key}.cable.damping", nonnegative=True),
    )


def parse_config(raw: Any, file: Path | None = None, *, robot: str | Path | None = None,
                 base: Path | None = None) -> RobotConfig:
    """Validate a configuration mapping (as loaded from YAML).

    Args:
        raw: the mapping.
        file: the YAML file it came from, for error messages.
        robot: overrides the ``robot:`` entry (for example ``--urdf`` on the CLI).
        base: directory against which a relative ``robot:`` is resolved (default: the
            YAML file's directory, or the current directory).
    """
    from .resources import resolve_robot_path

    rd = _Reader(file)
    m = rd.mapping(raw, "", _TOP_REQUIRED, _TOP_OPTIONAL)
    base = base if base is not None else (file.parent if file is not None else Path.cwd())
    if robot is not None:
        robot_path = Path(robot)
    else:
        robot_path = resolve_robot_path(rd.string(m["robot"], "robot"), base)
    if not robot_path.is_file():
        raise rd.fail("URDF file not found", "robot", str(robot_path))
    robot_path = robot_path.resolve()  # results and the viewer find it from anywhere

    joints_raw = m["joints"]
    if not isinstance(joints_raw, Sequence) or isinstance(joints_raw, str) or not joints_raw:
        raise rd.fail("expected a non-empty list of joint names", "joints", joints_raw)
    joints = tuple(rd.string(j, f"joints[{i}]") for i, j in enumerate(joints_raw))
    if len(set(joints)) != len(joints):
        raise rd.fail("duplicate joint name", "joints", list(joints))
    n = len(joints)

    gravity = rd.vector(m.get("gravity", [0.0, 0.0, -9.81]), "gravity", 3)
    home = rd.vector(m["home"], "home", n) if "home" in m else None
    locked: dict[str, float] = {}
    if "locked" in m:
        if not isinstance(m["locked"], Mapping):
            raise rd.fail("expected a mapping joint -> angle", "locked", m["locked"])
        for k, v in m["locked"].items():
            if k in joints:
                raise rd.fail("a controlled joint cannot be locked", f"locked.{k}", v)
            locked[str(k)] = rd.number(v, f"locked.{k}")

    cables_raw = m["cables"]
    if not isinstance(cables_raw, Sequence) or isinstance(cables_raw, str) or not cables_raw:
        raise rd.fail("expected a non-empty list of cables", "cables", cables_raw)
    cables = tuple(_parse_cable(rd, c, f"cables[{i}]") for i, c in enumerate(cables_raw))
    names = [c.name for c in cables]
    for i, nm in enumerate(names):
        if nm in names[:i]:
            raise rd.fail("duplicate cable name", f"cables[{i}].name", nm)
    if len(cables) < n:
        raise rd.fail(f"{len(cables)} cables cannot drive {n} joints (need m >= n)",
                      "cables", len(cables))
    extra = {k: m[k] for k in ("controller", "simulation") if k in m}
    return RobotConfig(file=file, robot=robot_path, gravity=gravity, joints=joints,
                       cables=cables, home=home, locked=locked, extra=extra)


def load_config(path: str | Path, *, robot: str | Path | None = None) -> RobotConfig:
    """Read and validate a ``cables.yaml`` file.

    Args:
        path: the YAML file.
        robot: optional URDF that overrides the file's ``robot:`` entry.
    """
    file = Path(path)
    if not file.is_file():
        raise ConfigError("file not found", file=file)
    file = file.resolve()
    return parse_config(load_yaml(file), file, robot=robot)
