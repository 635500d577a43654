"""Cable layout and robot configuration: ``cables.yaml`` to validated frozen dataclasses.

Built once at the edge (YAML or Python) and validated there; inner code trusts them.
Every bad value raises :class:`~mbcdr_pin.exceptions.ConfigError` whose message names
the file, the key path (``cables[2].bounds.t_min``) and the value.

Example ``cables.yaml``::

    robot: arm.urdf                    # relative to this file, or example-robot-data:<path>
    gravity: [0.0, 0.0, -9.81]         # [m/s^2]
    joints: [shoulder, elbow]          # theta, in kinematic order; other joints are locked
    cables:
      - name: upper_front
        anchor: [0.6, 0.0, 1.3]        # A_j in the world [m], or {relative_to: FRAME, point: [...]}
        attachment: {link: upper_arm, point: [0.07, 0.0, -0.25]}   # B_j in the link frame [m]
        winch: {drum_radius: 0.025, pitch: 0.0025, ratio: 1.0, inertia: 5.0e-4,
                coulomb: 0.02, viscous: 0.001, torque_max: 10.0}
        bounds: {t_min: 10.0, t_max: 300.0}                   # [N]
        cable: {stiffness: 5.0e4, damping: 50.0}               # [N/m], [N s/m]
                                       # optional: diameter [m] (default 0.002)
        # optional: guides the cable runs through, in order from the winch, each in the
        # same forms as attachment (docs/routing.md); at most MAX_GUIDES of them
        # route: [{link: upper_arm, point: [0.05, 0.0, -0.1]}]
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import ConfigError
from .passive_section import PassiveJointsConfig, parse_joints_passive
from .patient_section import PatientConfig, parse_patient
from .safety_section import SafetyConfig, parse_safety
from .sections import (
    ControllerConfig,
    EndEffectorConfig,
    ScenarioConfig,
    SimulationConfig,
    TaskConfig,
    parse_controller,
    parse_end_effector,
    parse_floor,
    parse_roles,
    parse_scenarios,
    parse_simulation,
    parse_task,
)
from .validators import Reader
from .yamlio import load_yaml

#: The cable's diameter when ``cable.diameter`` is not set [m]: a 2 mm line (Dyneema or
#: 7x19 steel wire rope) breaks at several kN, about ten times the default t_max
#: (docs/clearance.md). The cable-cable clearance is the centre lines' distance less it.
CABLE_DIAMETER = 0.002
#: The largest cable diameter accepted [m].
MAX_CABLE_DIAMETER = 0.05
#: The most guides a cable's ``route:`` may list (docs/routing.md).
MAX_GUIDES = 8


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
        brake: what the drum does when its motor loses power: ``"fail-safe"`` (default,
            a spring-applied brake engages) or ``"none"`` (the drum free-wheels).
        brake_torque: the brake's holding (and slipping) torque [N m]; None: the
            cable's t_max times r, so that a braked drum pays out before its cable
            passes t_max (docs/safety.md).
        engage_time: from the power loss to the brake's engagement [s].
    """

    drum_radius: float
    pitch: float
    ratio: float
    inertia: float
    coulomb: float
    viscous: float
    torque_max: float
    brake: str = "fail-safe"
    brake_torque: float | None = None
    engage_time: float = 0.02

    @property
    def r(self) -> float:
        r"""Cable paid out per radian of motor angle [m/rad].

        Eq. (4), corrected (docs/paper_corrections.md, item 1): a helix of radius e and pitch p has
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
    joint of the robot whose origin at the home posture is added (for example the first
    joint's, so that one layout follows the limb).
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
    """One cable: winch, attachment, tension bounds and elasticity.

    ``route`` lists the guides between the anchor and the attachment, in order from the
    winch (empty: a straight cable, docs/routing.md).
    """

    name: str
    anchor: AnchorSpec
    attachment: AttachmentSpec
    winch: WinchConfig
    t_min: float  # [N], > 0 (docs/paper_corrections.md, item 7)
    t_max: float  # [N]
    stiffness: float  # k_j [N/m]
    damping: float  # c_j [N s/m]
    diameter: float = CABLE_DIAMETER  # [m], for the cable-cable clearance
    route: tuple[AttachmentSpec, ...] = ()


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
    task: TaskConfig = field(default_factory=TaskConfig)
    floor: float | str | None = None  # height [m] along up, "auto", or None (no floor)
    end_effector: EndEffectorConfig | None = None
    roles: Mapping[str, str] = field(default_factory=dict)  # leg role -> joint
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    simulation: SimulationConfig = field(default_factory=SimulationConfig)
    scenarios: ScenarioConfig = field(default_factory=ScenarioConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    joints_passive: PassiveJointsConfig = field(default_factory=PassiveJointsConfig)
    patient: PatientConfig = field(default_factory=PatientConfig)

    @property
    def n_cables(self) -> int:
        return len(self.cables)


_WINCH_KEYS = ("drum_radius", "pitch", "ratio", "inertia", "coulomb", "viscous", "torque_max")
#: The optional keys of a winch: its brake on a power loss (docs/safety.md).
_WINCH_BRAKE_KEYS = ("brake", "brake_torque", "engage_time")
#: The winch brakes: a spring-applied brake that engages on a power loss, or none.
WINCH_BRAKES = ("fail-safe", "none")
#: The default engagement time of a fail-safe brake [s] (docs/safety.md).
BRAKE_ENGAGE_TIME = 0.02
#: The optional keys of a cable entry.
_CABLE_OPTIONAL = ("route",)
_TOP_REQUIRED = ("robot", "joints", "cables")
_TOP_OPTIONAL = ("gravity", "home", "locked", "task", "floor", "end_effector", "roles",
                 "controller", "simulation", "scenarios", "safety", "joints_passive",
                 "patient")


def _parse_anchor(rd: Reader, raw: Any, key: str) -> AnchorSpec:
    if isinstance(raw, Mapping):
        m = rd.mapping(raw, key, ("point",), ("relative_to",))
        rel = rd.string(m["relative_to"], f"{key}.relative_to") if "relative_to" in m else None
        return AnchorSpec(point=rd.vector(m["point"], f"{key}.point", 3), relative_to=rel)
    return AnchorSpec(point=rd.vector(raw, key, 3))


def _parse_attachment(rd: Reader, raw: Any, key: str) -> AttachmentSpec:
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


def _parse_route(rd: Reader, raw: Any, key: str) -> tuple[AttachmentSpec, ...]:
    """The guides of ``route:``: a list of at most :data:`MAX_GUIDES` points on links, each
    in the forms of ``attachment:``. Where they are is checked against the URDF by the
    model (unknown link, two points at one place, a zero-length segment at home)."""
    if not isinstance(raw, Sequence) or isinstance(raw, str) or not raw:
        raise rd.fail("expected a non-empty list of guides {link, point} or "
                      "{link, along, offset}", key, raw)
    if len(raw) > MAX_GUIDES:
        raise rd.fail(f"{len(raw)} guides: a cable takes at most {MAX_GUIDES}", key, len(raw))
    return tuple(_parse_attachment(rd, g, f"{key}[{k}]") for k, g in enumerate(raw))


def _parse_cable(rd: Reader, raw: Any, key: str) -> CableConfig:
    m = rd.mapping(raw, key, ("name", "anchor", "attachment", "winch", "bounds", "cable"),
                   _CABLE_OPTIONAL)
    name = rd.name(m["name"], f"{key}.name")
    w = rd.mapping(m["winch"], f"{key}.winch", _WINCH_KEYS, _WINCH_BRAKE_KEYS)
    wk = f"{key}.winch"
    brake = w.get("brake", "fail-safe")
    if brake not in WINCH_BRAKES:
        raise rd.fail(f"must be one of {', '.join(WINCH_BRAKES)}", f"{wk}.brake", brake)
    winch = WinchConfig(
        drum_radius=rd.positive(w["drum_radius"], f"{wk}.drum_radius"),
        pitch=rd.nonnegative(w["pitch"], f"{wk}.pitch"),
        ratio=rd.positive(w["ratio"], f"{wk}.ratio"),
        inertia=rd.positive(w["inertia"], f"{wk}.inertia"),
        coulomb=rd.nonnegative(w["coulomb"], f"{wk}.coulomb"),
        viscous=rd.nonnegative(w["viscous"], f"{wk}.viscous"),
        torque_max=rd.positive(w["torque_max"], f"{wk}.torque_max"),
        brake=brake,
        brake_torque=rd.positive(w["brake_torque"], f"{wk}.brake_torque", unit="N m")
        if "brake_torque" in w else None,
        engage_time=rd.nonnegative(w["engage_time"], f"{wk}.engage_time", unit="s")
        if "engage_time" in w else BRAKE_ENGAGE_TIME,
    )
    if brake == "none" and ("brake_torque" in w or "engage_time" in w):
        raise rd.fail("applies to a fail-safe brake only", f"{wk}.brake", brake)
    b = rd.mapping(m["bounds"], f"{key}.bounds", ("t_min", "t_max"))
    t_min = rd.number(b["t_min"], f"{key}.bounds.t_min")
    t_max = rd.number(b["t_max"], f"{key}.bounds.t_max")
    if t_min <= 0.0:
        # docs/paper_corrections.md, item 7: the paper's T_min = -70 N would let cables push.
        raise rd.fail("must be > 0 so that every cable stays taut (cables cannot push)",
                      f"{key}.bounds.t_min", b["t_min"])
    if t_min >= t_max:
        raise rd.fail(f"must be greater than t_min = {t_min:g}", f"{key}.bounds.t_max",
                      b["t_max"])
    if t_max * winch.r > winch.torque_max * (1.0 + 1e-12):
        raise rd.fail(f"t_max x r = {t_max * winch.r:.4g} N m exceeds winch.torque_max = "
                      f"{winch.torque_max:g} N m", f"{key}.bounds.t_max", b["t_max"])
    c = rd.mapping(m["cable"], f"{key}.cable", ("stiffness", "damping"), ("diameter",))
    diameter = rd.positive(c["diameter"], f"{key}.cable.diameter", unit="m",
                           hi=MAX_CABLE_DIAMETER) if "diameter" in c else CABLE_DIAMETER
    return CableConfig(
        name=name,
        anchor=_parse_anchor(rd, m["anchor"], f"{key}.anchor"),
        attachment=_parse_attachment(rd, m["attachment"], f"{key}.attachment"),
        winch=winch,
        t_min=t_min,
        t_max=t_max,
        stiffness=rd.positive(c["stiffness"], f"{key}.cable.stiffness", unit="N/m"),
        damping=rd.nonnegative(c["damping"], f"{key}.cable.damping", unit="N s/m"),
        diameter=diameter,
        route=_parse_route(rd, m["route"], f"{key}.route") if "route" in m else (),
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

    if not isinstance(raw, Mapping):
        raise ConfigError("expected a mapping of the keys robot, joints, cables, ...",
                          file=file, value=raw)
    rd = Reader(file)
    m = rd.mapping(raw, "", _TOP_REQUIRED, _TOP_OPTIONAL)
    base = base if base is not None else (file.parent if file is not None else Path.cwd())
    if robot is not None:
        robot_path = Path(robot)
    else:
        robot_path = resolve_robot_path(rd.string(m["robot"], "robot"), base)
    if not robot_path.is_file():
        raise rd.fail("URDF file not found", "robot", str(robot_path))
    robot_path = robot_path.resolve()  # results and the viewer find it from anywhere

    joints = rd.names(m["joints"], "joints")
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
    if len(cables) < n + 1:
        raise rd.fail(f"{len(cables)} cables cannot keep {n} joints taut: a cable only "
                      f"pulls, so m >= n + 1 = {n + 1} are needed", "cables", len(cables))
    floor = parse_floor(rd, m.get("floor"))
    if floor is not None and not np.any(gravity):
        raise rd.fail("a floor needs gravity to tell up from down", "floor", m.get("floor"))
    roles = parse_roles(rd, m["roles"], joints) if "roles" in m else {}
    return RobotConfig(
        file=file, robot=robot_path, gravity=gravity, joints=joints, cables=cables,
        home=home, locked=locked,
        task=parse_task(rd, m["task"], base, joints) if "task" in m else TaskConfig(),
        floor=floor,
        end_effector=parse_end_effector(rd, m["end_effector"]) if "end_effector" in m
        else None,
        roles=roles,
        controller=parse_controller(rd, m.get("controller"), len(cables)),
        simulation=parse_simulation(rd, m.get("simulation"), len(cables)),
        scenarios=parse_scenarios(rd, m.get("scenarios"), joints,
                                  tuple(c.name for c in cables)),
        safety=parse_safety(rd, m.get("safety"), joints, len(cables)),
        joints_passive=parse_joints_passive(rd, m.get("joints_passive"), joints, roles),
        patient=parse_patient(rd, m.get("patient"), base, joints, roles))


def load_config(path: str | Path, *, robot: str | Path | None = None) -> RobotConfig:
    """Read and validate a ``cables.yaml`` file.

    Args:
        path: the YAML file.
        robot: optional URDF that overrides the file's ``robot:`` entry.
    """
    file = Path(path)
    if not file.is_file():
        raise ConfigError("is a folder, not a file" if file.is_dir() else "file not found",
                          file=file)
    file = file.resolve()
    return parse_config(load_yaml(file), file, robot=robot)
