"""URDF validation before Pinocchio, and model building with urdfdom's messages captured.

Pinocchio (through urdfdom) is lenient where a cable-driven robot model must not be:
an ``<inertial>`` that does not parse (``mass="nan"``, a missing ``ixy``) is dropped
with a message on the C++ standard error and the link silently gets mass 0, a zero
joint axis is accepted, and mimic joints become independent joints. :func:`validate_urdf`
reads the XML itself and refuses such files with one
:class:`~mbcdr_pin.exceptions.ConfigError` line naming the file and the element
(``link[thigh].inertial.mass``); :func:`load_urdf_model` then builds the model with
urdfdom's standard error captured, and :func:`missing_meshes` lists the meshes that
cannot be found.

Vocabulary. A joint is *driven* (a coordinate of the controlled model), *locked*
(held at a value: rigid) or *fixed*. A *body* is a group of links joined by fixed or
locked joints, as Pinocchio merges them. A *moving* link is one downstream of a driven
joint, that is, any link outside the root body.

The inertia rule (see :func:`validate_urdf`) was chosen after checking every URDF of
example-robot-data 6.0: it refuses what is broken (not finite, negative mass, negative
moments, an inertia tensor with a clearly negative principal moment on a moving link),
and accepts what is merely idealised and common in real models (point masses with a
zero tensor, zero-mass helper links, principal moments that violate the triangle
inequality), unless ``strict=True``.
"""

from __future__ import annotations

import logging
import math
import os
import re
import sys
import tempfile
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import unquote, urlparse

import numpy as np
import pinocchio
from lxml import etree

from ..exceptions import ConfigError

__all__ = ["INERTIA_ATOL", "INERTIA_RTOL", "load_urdf_model", "missing_meshes",
           "validate_urdf"]

#: Relative tolerance on principal moments of inertia [-] (of the largest moment).
INERTIA_RTOL = 1e-4
#: Absolute tolerance on principal moments of inertia [kg m^2].
INERTIA_ATOL = 1e-12

_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
# A decimal number as urdfdom reads it: no spaces, no "nan", "inf", "0x..." or "1_0".
_NUMBER = re.compile(r"[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?")
_LOCATION = re.compile(r"^at line \d+ in \S+$")  # urdfdom's second line of a message
_LEVEL = re.compile(r"^(?:Error|Warning|Info|Debug):\s*")
_SHOWN = 80  # longest excerpt of a value in a message [characters]
_STDERR_SHOWN = 160  # longest excerpt of urdfdom's message [characters]

logger = logging.getLogger(__name__)
logger.addHandler(logging.NullHandler())  # a library: the application decides


# --------------------------------------------------------------------------------------
# Public functions
# --------------------------------------------------------------------------------------
def validate_urdf(path: Path, driven: Sequence[str] | None = None,
                  locked: Iterable[str] = (), *, strict: bool = False) -> None:
    """Refuse a URDF that Pinocchio would read into a wrong or singular model.

    Args:
        path: the URDF file.
        driven: the joints of the controlled model; every other joint counts as locked
            (as :class:`~mbcdr_pin.model.CableRobot` does). ``None``: every non-fixed
            joint that is not in ``locked``.
        locked: joints held at a value (rigid). Each must exist and not be driven.
        strict: also require, for every moving link with mass > 0, a positive definite
            inertia whose principal moments satisfy the triangle inequality
            (``I1 + I2 >= I3``). Off by default: many real models violate it.

    Rules (each failure is one ConfigError line, its ``key`` the XML element):

    * well-formed XML with a ``<robot>`` root; unique link and joint names; each joint
      of a known type, with an existing parent and child; one tree with one root;
    * every ``<inertial>``: ``<mass value>`` a finite number >= 0; ``<inertia>`` with
      the six finite components; no negative moment ``ixx``, ``iyy``, ``izz``; origins
      finite. For a moving link, the tensor must be positive semi-definite: its
      smallest principal moment at least ``-(INERTIA_RTOL * largest + INERTIA_ATOL)``;
    * every moving body needs a total mass > 0. A massless link is accepted when it is
      fixed (or locked) to a link with mass, such as ``tip``, ``heel`` and ``toe``
      frames. A massless body with no ``<visual>`` or ``<collision>`` at all is also
      accepted when the bodies it carries have mass: it is a kinematic helper between
      the axes of a multi-DOF joint (``*_virtual`` links of human.urdf);
    * revolute and prismatic joints need ``<limit>`` (with ``effort`` and ``velocity``
      numbers, as urdfdom requires), finite bounds and ``lower <= upper``; a driven
      one needs ``lower < upper``, except ``lower = upper = 0``, URDF's defaults for
      bounds that are not given (Pinocchio then reports the limits [0, 0]);
    * a driven joint must be revolute or prismatic: continuous, planar and floating
      joints have no position limits and more than one coordinate in Pinocchio (they
      are accepted when locked). Mimic joints are not supported: a ``<mimic>`` joint
      that is driven, or that mimics a driven joint, is refused;
    * joint axes are finite and non-zero.

    Raises:
        ConfigError: the first rule that fails.
    """
    file = Path(path)
    robot = _read_robot(_parse(file), file)
    roles = _roles(robot, driven, locked, file)
    for joint in robot.joints.values():
        _check_joint(joint, roles, file)
    moving = robot.moving_links(roles)
    masses = {name: _check_inertial(el, name in moving, strict, file)
              for name, el in robot.links.items()}
    rigid = {name for name, role in roles.items() if role != "driven"}
    for joint in robot.joints.values():
        if roles[joint.name] == "driven":
            _check_body_mass(joint, robot, rigid, masses, file)


def load_urdf_model(path: Path) -> pinocchio.Model:
    """``pinocchio.buildModelFromUrdf(path)`` with urdfdom's standard error captured.

    urdfdom prints its errors and warnings on file descriptor 2, which Python cannot
    intercept; for the duration of the call, descriptor 2 is redirected to a temporary
    file (this is process-wide: do not call it from two threads at once).

    On success, urdfdom's messages (rare: an ``<inertial>`` it dropped, say) are passed
    to this module's :mod:`logging` logger at WARNING level, one record per message;
    nothing is returned but the model. Run :func:`validate_urdf` first: it refuses the
    files about which urdfdom only warns.

    Raises:
        ConfigError: Pinocchio cannot build the model; one line naming the file, with
            urdfdom's first error message (cut to 160 characters).
    """
    file = Path(path)
    failure: Exception | None = None
    model: pinocchio.Model | None = None
    with _captured_stderr() as captured:
        try:
            model = pinocchio.buildModelFromUrdf(str(file))
        except Exception as exc:  # Pinocchio raises ValueError or RuntimeError
            failure = exc
    messages = _urdfdom_messages("".join(captured))
    if failure is not None or model is None:
        errors = [text for level, text in messages if level == "Error"]
        detail = (errors or [text for _, text in messages] or [_first_line(str(failure))])[0]
        source = "urdfdom" if messages else type(failure).__name__
        raise ConfigError(f"Pinocchio cannot build a model: {source}: "
                          f"{_clip(detail, _STDERR_SHOWN)}", file=file) from failure
    for level, text in messages:
        logger.warning("%s: urdfdom %s: %s", file, level.lower() or "message", text)
    return model


def missing_meshes(path: Path, package_dirs: Iterable[str | Path] = ()) -> list[str]:
    """The mesh file names of ``<visual>`` and ``<collision>`` that cannot be found.

    ``package://name/rest`` is looked up as ``<dir>/name/rest`` for each directory of
    ``package_dirs`` (directories that hold packages, as for Pinocchio), and as
    ``<dir>/rest`` when ``<dir>`` is itself named ``name``; ``file://`` URLs and
    absolute paths as they are; relative paths from the URDF's directory. Other URL
    schemes cannot be resolved and are listed.

    Returns:
        The unresolved ``filename`` attributes, as written, each once, in file order.

    Raises:
        ConfigError: the URDF is not well-formed XML or has no ``<robot>`` root.
    """
    file = Path(path)
    root = _parse(file)
    dirs = [Path(d) for d in package_dirs]
    missing: list[str] = []
    for link in root.iterfind("link"):
        for part in link:
            if part.tag not in ("visual", "collision"):
                continue
            for mesh in part.iterfind("geometry/mesh"):
                name = mesh.get("filename") or ""
                if name not in missing and not _mesh_exists(name, file.parent, dirs):
                    missing.append(name)
    return missing


# --------------------------------------------------------------------------------------
# XML and the kinematic tree
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Joint:
    """A ``<joint>`` element: its name, type and the names of its links."""

    name: str
    type: str
    parent: str
    child: str
    element: etree._Element


@dataclass
class _Robot:
    """The links and joints of a URDF, as a tree."""

    links: dict[str, etree._Element]
    joints: dict[str, _Joint]
    root: str = ""
    parent_joint: dict[str, _Joint] = field(default_factory=dict)  # child link -> joint
    child_joints: dict[str, list[_Joint]] = field(default_factory=dict)  # link -> joints

    def downstream(self, link: str, through: set[str] | None = None) -> list[str]:
        """``link`` and the links below it (only through joints ``through``, if given)."""
        found: list[str] = []
        todo = [link]
        while todo:
            name = todo.pop()
            found.append(name)
            todo.extend(j.child for j in self.child_joints[name]
                        if through is None or j.name in through)
        return found

    def moving_links(self, roles: dict[str, str]) -> set[str]:
        """Every link downstream of a driven joint."""
        moving: set[str] = set()
        for joint in self.joints.values():
            if roles[joint.name] == "driven" and joint.child not in moving:
                moving.update(self.downstream(joint.child))
        return moving


_PARSER = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False,
                          huge_tree=False)


def _parse(file: Path) -> etree._Element:
    """The ``<robot>`` element of ``file``.

    Raises:
        ConfigError: the file cannot be read, is not well-formed, or its root element
            is not ``<robot>``.
    """
    try:
        tree = etree.parse(str(file), _PARSER)
    except etree.XMLSyntaxError as exc:
        line, column = exc.position
        raise ConfigError(f"not well-formed XML at line {line}, column {column}: "
                          f"{_clip(exc.msg)}", file=file) from None
    except OSError as exc:
        raise ConfigError(f"cannot read the file: {_clip(str(exc))}", file=file) from None
    root = tree.getroot()
    if root.tag != "robot":
        raise ConfigError(f"the root element is <{_clip(str(root.tag))}>, not <robot>",
                          file=file, key=_clip(str(root.tag)))
    return root


def _read_robot(root: etree._Element, file: Path) -> _Robot:
    """Links and joints of ``root``, checked to form one tree."""
    links: dict[str, etree._Element] = {}
    for el in root.iterfind("link"):
        name = _name(el, "link", file)
        if name in links:
            raise ConfigError(f"link name '{name}' is used twice (lines "
                              f"{links[name].sourceline} and {el.sourceline})", file=file,
                              key=f"link[{name}]")
        links[name] = el
    if not root.get("name"):
        raise ConfigError("<robot> needs a name (urdfdom refuses the file without one)",
                          file=file, key="robot")
    if not links:
        raise ConfigError("the robot has no <link>", file=file, key="robot")
    robot = _Robot(links=links, joints={}, child_joints={name: [] for name in links})
    for el in root.iterfind("joint"):
        joint = _read_joint(el, robot, file)
        robot.joints[joint.name] = joint
        robot.parent_joint[joint.child] = joint
        robot.child_joints[joint.parent].append(joint)
    roots = [name for name in links if name not in robot.parent_joint]
    if len(roots) > 1:
        shown = ", ".join(f"'{_clip(r, 40)}'" for r in roots[:4])
        raise ConfigError(f"{len(roots)} root links ({shown}{', ...' if len(roots) > 4 else ''}"
                          "): every link but one needs a parent joint", file=file,
                          key="robot")
    if not roots:
        raise ConfigError("the joints form a loop: no link is the root", file=file,
                          key="robot")
    robot.root = roots[0]
    reached = set(robot.downstream(robot.root))
    for name in links:
        if name not in reached:
            raise ConfigError("the joints form a loop through this link", file=file,
                              key=f"link[{name}]")
    return robot


def _read_joint(el: etree._Element, robot: _Robot, file: Path) -> _Joint:
    """One ``<joint>``: name, known type, existing parent and child links."""
    name = _name(el, "joint", file)
    key = f"joint[{name}]"
    if name in robot.joints:
        raise ConfigError(f"joint name '{name}' is used twice (lines "
                          f"{robot.joints[name].element.sourceline} and {el.sourceline})",
                          file=file, key=key)
    kind = el.get("type")
    if kind not in _JOINT_TYPES:
        reason = "no type" if kind is None else f"unknown type '{_clip(kind)}'"
        raise ConfigError(f"{reason} (known: {', '.join(_JOINT_TYPES)})", file=file,
                          key=f"{key}.type")
    ends = []
    for end in ("parent", "child"):
        sub = el.find(end)
        link = None if sub is None else sub.get("link")
        if not link:
            raise ConfigError(f"needs <{end} link=...>", file=file, key=f"{key}.{end}")
        if link not in robot.links:
            raise ConfigError(f"unknown link '{_clip(link)}'", file=file, key=f"{key}.{end}")
        ends.append(link)
    parent, child = ends
    if child in robot.parent_joint:
        raise ConfigError(f"link '{child}' is already the child of joint "
                          f"'{robot.parent_joint[child].name}'", file=file, key=f"{key}.child")
    if child == parent:
        raise ConfigError("the parent and the child are the same link", file=file, key=key)
    return _Joint(name, kind, parent, child, el)


def _name(el: etree._Element, what: str, file: Path) -> str:
    """The ``name`` attribute of a ``<link>`` or ``<joint>`` (required)."""
    name = el.get("name")
    if not name:
        raise ConfigError(f"a <{what}> without a name (line {el.sourceline})", file=file,
                          key=what)
    return name


def _roles(robot: _Robot, driven: Sequence[str] | None, locked: Iterable[str],
           file: Path) -> dict[str, str]:
    """``{joint: "fixed" | "locked" | "driven"}`` from the caller's lists."""
    held = list(locked)
    for name in [*held, *(driven or ())]:
        if name not in robot.joints:
            known = ", ".join(robot.joints)
            raise ConfigError(f"no joint named '{_clip(name)}' (the URDF has: "
                              f"{_clip(known, 2 * _SHOWN)})", file=file)
    roles: dict[str, str] = {}
    for name, joint in robot.joints.items():
        if joint.type == "fixed":
            roles[name] = "fixed"
        elif name in held:
            roles[name] = "locked"
        elif driven is None or name in driven:
            roles[name] = "driven"
        else:
            roles[name] = "locked"
    for name in driven or ():
        if robot.joints[name].type == "fixed":
            raise ConfigError("a fixed joint cannot be driven", file=file, key=f"joint[{name}]")
        if name in held:
            raise ConfigError("a joint cannot be both driven and locked", file=file,
                              key=f"joint[{name}]")
    return roles


# --------------------------------------------------------------------------------------
# Joints
# --------------------------------------------------------------------------------------
def _check_joint(joint: _Joint, roles: dict[str, str], file: Path) -> None:
    """Type, limits, mimic, origin and axis of one joint in its role."""
    key = f"joint[{joint.name}]"
    el = joint.element
    role = roles[joint.name]
    _origin(el.find("origin"), f"{key}.origin", file)
    if joint.type != "fixed":
        axis_el = el.find("axis")
        if axis_el is not None:
            axis = _vector(axis_el, "xyz", f"{key}.axis.xyz", file, default="1 0 0")
            if not any(axis):
                raise ConfigError("the axis is zero", file=file, key=f"{key}.axis.xyz",
                                  value=axis_el.get("xyz"))
    limit = el.find("limit")
    if limit is not None and joint.type != "fixed":
        for name in ("effort", "velocity"):
            if limit.get(name) is None:
                raise ConfigError(f"<limit> needs '{name}' (urdfdom refuses the file "
                                  "without it)", file=file, key=f"{key}.limit.{name}")
            _number(limit, name, f"{key}.limit.{name}", file)
    if joint.type in ("revolute", "prismatic"):
        if limit is None:
            raise ConfigError(f"a {joint.type} joint needs <limit lower upper effort "
                              "velocity>", file=file, key=f"{key}.limit")
        lower = _number(limit, "lower", f"{key}.limit.lower", file, default="0")
        upper = _number(limit, "upper", f"{key}.limit.upper", file, default="0")
        if lower > upper:
            raise ConfigError(f"lower > upper ({lower:g} > {upper:g})", file=file,
                              key=f"{key}.limit", value=None)
        if role == "driven" and lower == upper and lower != 0.0:
            raise ConfigError(f"a driven joint needs lower < upper (both are {lower:g})",
                              file=file, key=f"{key}.limit")
    elif role == "driven":
        dof = {"continuous": "two coordinates (cos, sin) and no position limits",
               "planar": "3 degrees of freedom", "floating": "6 degrees of freedom"}
        raise ConfigError(f"a {joint.type} joint cannot be driven: it has {dof[joint.type]}, "
                          "and a driven joint needs one coordinate and position limits "
                          "(lock it, or make it revolute)", file=file, key=key)
    mimic = el.find("mimic")
    if mimic is not None and joint.type != "fixed":
        source = mimic.get("joint", "")
        if role == "driven":
            raise ConfigError("mimic joints are not supported (Pinocchio would make it an "
                              "independent joint): lock it", file=file, key=f"{key}.mimic")
        if roles.get(source) == "driven":
            raise ConfigError(f"mimic joints are not supported: it mimics driven joint "
                              f"'{source}' but would stay locked", file=file,
                              key=f"{key}.mimic")


# --------------------------------------------------------------------------------------
# Inertia and mass
# --------------------------------------------------------------------------------------
def _check_inertial(link: etree._Element, moving: bool, strict: bool, file: Path) -> float:
    """Check the ``<inertial>`` of ``link``; return its mass [kg] (0 without one)."""
    inertial = link.find("inertial")
    if inertial is None:
        return 0.0
    key = f"link[{link.get('name')}].inertial"
    _origin(inertial.find("origin"), f"{key}.origin", file)
    mass_el = inertial.find("mass")
    if mass_el is None or mass_el.get("value") is None:
        raise ConfigError("<inertial> needs <mass value=...> (urdfdom would drop the "
                          "inertial and give the link mass 0)", file=file, key=f"{key}.mass")
    mass = _number(mass_el, "value", f"{key}.mass", file)
    if mass < 0.0:
        raise ConfigError("negative mass", file=file, key=f"{key}.mass",
                          value=mass_el.get("value"))
    tensor_el = inertial.find("inertia")
    if tensor_el is None:
        raise ConfigError("<inertial> needs <inertia ixx ixy ixz iyy iyz izz> (urdfdom "
                          "would drop the inertial)", file=file, key=f"{key}.inertia")
    c: dict[str, float] = {}
    for name in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
        if tensor_el.get(name) is None:
            raise ConfigError(f"<inertia> needs '{name}' (urdfdom would drop the inertial)",
                              file=file, key=f"{key}.inertia.{name}")
        c[name] = _number(tensor_el, name, f"{key}.inertia.{name}", file)
    tensor = np.array([[c["ixx"], c["ixy"], c["ixz"]],
                       [c["ixy"], c["iyy"], c["iyz"]],
                       [c["ixz"], c["iyz"], c["izz"]]])
    moments = np.linalg.eigvalsh(tensor)  # ascending principal moments
    tol = INERTIA_RTOL * float(np.max(np.abs(moments))) + INERTIA_ATOL
    for name in ("ixx", "iyy", "izz"):
        if c[name] < -tol:
            raise ConfigError("negative moment of inertia", file=file,
                              key=f"{key}.inertia.{name}", value=tensor_el.get(name))
    shown = ", ".join(f"{m:.4g}" for m in moments)
    if moving and moments[0] < -tol:
        raise ConfigError(f"the inertia tensor is not positive semi-definite: principal "
                          f"moments {shown} kg m^2", file=file, key=f"{key}.inertia")
    if strict and moving and mass > 0.0:
        if moments[0] <= tol:
            raise ConfigError(f"the inertia tensor is not positive definite: principal "
                              f"moments {shown} kg m^2", file=file, key=f"{key}.inertia")
        if moments[0] + moments[1] < moments[2] - tol:
            raise ConfigError(f"the principal moments {shown} kg m^2 violate the triangle "
                              "inequality I1 + I2 >= I3", file=file, key=f"{key}.inertia")
    return mass


def _check_body_mass(joint: _Joint, robot: _Robot, rigid: set[str],
                     masses: dict[str, float], file: Path) -> None:
    """The body moved by driven ``joint`` has mass, or is a massless kinematic helper.

    ``rigid`` holds the fixed and locked joints, which join links into bodies.
    """
    body = robot.downstream(joint.child, through=rigid)
    if sum(masses[name] for name in body) > 0.0:
        return
    carried = sum(masses[name] for name in robot.downstream(joint.child))
    bare = all(robot.links[name].find(tag) is None for name in body
               for tag in ("inertial", "visual", "collision"))
    if bare and carried > 0.0:
        return
    key = f"link[{joint.child}]"
    if all(robot.links[name].find("inertial") is None for name in body):
        reason = "has no <inertial>"
    else:
        reason = "has mass 0"
    if len(body) > 1:
        reason += f" (nor the {len(body) - 1} link(s) fixed to it)"
    raise ConfigError(f"link '{joint.child}' (moved by joint '{joint.name}') {reason}: a "
                      "moving body needs a mass > 0", file=file, key=key)


# --------------------------------------------------------------------------------------
# Numbers
# --------------------------------------------------------------------------------------
def _number(el: etree._Element, attribute: str, key: str, file: Path,
            default: str | None = None) -> float:
    """The attribute as a finite float, written as urdfdom reads numbers."""
    text = el.get(attribute, default)
    if text is None or not _NUMBER.fullmatch(text) or not math.isfinite(float(text)):
        raise ConfigError("expected a finite number", file=file, key=key,
                          value=None if text is None else _clip(text))
    return float(text)


def _vector(el: etree._Element, attribute: str, key: str, file: Path,
            default: str) -> tuple[float, float, float]:
    """The attribute as three finite floats separated by spaces."""
    text = el.get(attribute, default)
    parts = text.split()
    if len(parts) != 3 or not all(_NUMBER.fullmatch(p) for p in parts) \
            or not all(math.isfinite(float(p)) for p in parts):
        raise ConfigError("expected three finite numbers", file=file, key=key,
                          value=_clip(text))
    x, y, z = (float(p) for p in parts)
    return x, y, z


def _origin(el: etree._Element | None, key: str, file: Path) -> None:
    """Check the ``xyz`` and ``rpy`` of an ``<origin>`` (absent: identity)."""
    if el is not None:
        _vector(el, "xyz", f"{key}.xyz", file, default="0 0 0")
        _vector(el, "rpy", f"{key}.rpy", file, default="0 0 0")


def _clip(text: str, limit: int = _SHOWN) -> str:
    """``text`` on one line and at most ``limit`` characters (``...`` marks a cut)."""
    flat = " ".join(str(text).split())
    return flat if len(flat) <= limit else flat[:limit - 3] + "..."


def _first_line(text: str) -> str:
    """The first non-empty line of ``text`` (empty if none)."""
    return next((line.strip() for line in text.splitlines() if line.strip()), "")


# --------------------------------------------------------------------------------------
# Meshes
# --------------------------------------------------------------------------------------
def _mesh_exists(name: str, base: Path, package_dirs: list[Path]) -> bool:
    """Whether the mesh ``name`` of a URDF in directory ``base`` resolves to a file."""
    if not name:
        return False
    url = urlparse(name)
    if url.scheme == "package":
        package, rest = url.netloc, unquote(url.path).lstrip("/")
        candidates = [d / package / rest for d in package_dirs]
        candidates += [d / rest for d in package_dirs if d.name == package]
    elif url.scheme == "file":
        candidates = [Path(unquote(url.path))]
    elif url.scheme and len(url.scheme) > 1:  # http:// and the like (not "C:\...")
        return False
    else:
        candidates = [base / name]  # an absolute name replaces base
    return any(c.is_file() for c in candidates)


# --------------------------------------------------------------------------------------
# urdfdom's standard error
# --------------------------------------------------------------------------------------
@contextmanager
def _captured_stderr() -> Iterator[list[str]]:
    """Redirect file descriptor 2 to a temporary file; on exit, append its text.

    If descriptor 2 is closed, nothing is captured (and nothing redirected).
    """
    captured: list[str] = []
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:
        yield captured
        return
    try:
        with tempfile.TemporaryFile() as tmp:
            os.dup2(tmp.fileno(), 2)
            try:
                yield captured
            finally:
                sys.stderr.flush()
                os.dup2(saved, 2)
                tmp.seek(0)
                captured.append(tmp.read().decode("utf-8", "replace"))
    finally:
        os.close(saved)


def _urdfdom_messages(text: str) -> list[tuple[str, str]]:
    """``(level, message)`` for each message of urdfdom (console_bridge) in ``text``.

    console_bridge writes ``Error:   <message>`` then ``at line N in <file.cpp>``; the
    location lines are dropped.
    """
    messages: list[tuple[str, str]] = []
    for raw in text.splitlines():
        line = raw.strip()
        if not line or _LOCATION.match(line):
            continue
        level = _LEVEL.match(line)
        messages.append((level[0].rstrip(": \t") if level else "", line[level.end():]
                         if level else line))
    return messages
