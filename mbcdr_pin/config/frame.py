r"""The design frame (``frame.yaml``): what ``mbcdr design`` may move, validated.

A frame says, for each cable of the base cable file, where its winch exit point A_j may
go (its **rail**) and where its cuff may sit on the link (its **attachment range**);
anything it does not list stays as the base file has it (a **fixed item**). It also holds
the design's clearances and limits. Every value is checked here, where the file is read:
an error names the file, the key path (``cables[1].anchor.box.min[2]``) and the value.
Lengths are in metres, in world axes; a rail or a keep-out box ``relative_to`` a frame
or joint of the robot is offset by that frame's origin at the home posture (as the cable
file's anchors are), so that one frame follows the patient.

Example::

    cable_clearance: 0.02      # cables' surfaces at least this far apart [m]
    anchor_clearance: 0.10     # anchors at least this far from every limb surface [m]
    floor_clearance: 0.05      # anchors at least this high above the floor [m]
    cond_max: 100.0            # largest condition number of W along the motion
    keep_out:                  # boxes that no anchor may enter
      - {relative_to: hip, min: [-0.25, -2.0, -0.1], max: [0.25, 2.0, 3.0]}
    cables:
      - name: thigh_back                   # a cable of the base cable file
        anchor: {relative_to: hip, box: {min: [-1.2, 0.0, -0.95], max: [1.2, 0.0, 0.9]}}
        attachment: {along: [0.2, 0.85], offset: [-0.097, 0.0, 0.0]}
      - name: toe
        anchor: {relative_to: hip, segment: [[0.3, 0.0, -0.6], [1.2, 0.0, -0.6]]}
      - name: heel                         # no anchor, no attachment: both fixed

=====================  ===================================================================
key                    what
=====================  ===================================================================
``anchor``             ``{point: P}`` (fixed), ``{segment: [P0, P1]}`` (a rail: one
                       parameter) or ``{box: {min: P, max: P}}`` (a slotted frame: one
                       parameter per axis whose min < max), each with an optional
                       ``relative_to``; absent: the base file's anchor, fixed
``attachment``         ``{along: a | [lo, hi], offset: P | {min: P, max: P}}`` or
                       ``{point: P | {min: P, max: P}}``, with an optional ``link``
                       (default: the base cable's link); absent: fixed
``route``              a routed cable's guides (docs/routing.md): a list with one entry
                       per guide of the base cable's ``route:``, in its order, each
                       ``null`` (fixed where the base file has it) or a range in the
                       forms of ``attachment`` on the guide's own link (no ``link``: a
                       guide stays on its link's cuff); absent: every guide fixed
``keep_out``           boxes ``{min, max, relative_to}`` that anchors stay out of
``cable_clearance``    cable-cable clearance below which two cables cross: the centre
                       lines' distance less the cables' radii (``cable.diameter``) [m]
                       (0.02)
``anchor_clearance``   distance of every anchor from every limb surface over the
                       motion [m] (0.0)
``floor_clearance``    height of anchors above the floor, where ``floor:`` is set [m] (0.0)
``cond_max``           largest cond(W) allowed at any sample (100)
``relative_to``        the default ``relative_to`` of rails and boxes (world if absent)
=====================  ===================================================================
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Final

import numpy as np

from ..exceptions import ConfigError
from .validators import Reader
from .yamlio import load_yaml

__all__ = ["AnchorRail", "AttachmentRange", "CableFrame", "DesignFrame", "KeepOut",
           "RAIL_KINDS", "load_frame", "parse_frame"]

#: The kinds of anchor rail.
RAIL_KINDS: Final = ("point", "segment", "box")
#: Defaults of the frame's limits.
CABLE_CLEARANCE: Final = 0.02  # [m]
COND_MAX: Final = 100.0
#: Largest extent of a rail or box coordinate accepted [m] (a typo in mm is refused).
MAX_EXTENT: Final = 100.0


@dataclass(frozen=True)
class AnchorRail:
    """Where an anchor may go: a point, a segment ``lo``-``hi`` or a box ``lo``..``hi``
    [m], in world axes from ``relative_to``'s origin at home (world when ``None``)."""

    kind: str
    lo: np.ndarray
    hi: np.ndarray
    relative_to: str | None = None

    @property
    def free_axes(self) -> tuple[int, ...]:
        """The box's axes that move (min < max); a segment has one parameter."""
        if self.kind == "box":
            return tuple(int(i) for i in np.flatnonzero(self.hi > self.lo))
        return (0,) if self.kind == "segment" else ()

    @property
    def n_params(self) -> int:
        return len(self.free_axes)

    def point(self, x: np.ndarray) -> np.ndarray:
        """The point [m] of parameters ``x`` (..., n_params) in [0, 1], from the origin."""
        x = np.asarray(x, float)
        if self.kind == "point":
            return np.broadcast_to(self.lo, (*x.shape[:-1], 3)).copy()
        if self.kind == "segment":
            return self.lo + x[..., :1] * (self.hi - self.lo)
        out = np.broadcast_to(self.lo, (*x.shape[:-1], 3)).copy()
        for i, ax in enumerate(self.free_axes):
            out[..., ax] = self.lo[ax] + x[..., i] * (self.hi[ax] - self.lo[ax])
        return out

    def distance(self, p: np.ndarray) -> float:
        """How far [m] the point ``p`` (from the origin) is from the rail."""
        p = np.asarray(p, float)
        if self.kind == "segment":
            d = self.hi - self.lo
            s = float(np.clip((p - self.lo) @ d / max(float(d @ d), 1e-300), 0.0, 1.0))
            return float(np.linalg.norm(p - (self.lo + s * d)))
        return float(np.linalg.norm(p - np.clip(p, self.lo, self.hi)))

    def parameters_of(self, p: np.ndarray) -> np.ndarray:
        """The parameters in [0, 1] of the rail's point nearest to ``p``."""
        p = np.asarray(p, float)
        if self.kind == "segment":
            d = self.hi - self.lo
            return np.array([np.clip((p - self.lo) @ d / max(float(d @ d), 1e-300), 0, 1)])
        return np.array([np.clip((p[ax] - self.lo[ax]) / (self.hi[ax] - self.lo[ax]), 0, 1)
                         for ax in self.free_axes])


@dataclass(frozen=True)
class AttachmentRange:
    """Where a cuff may sit: ``along`` in [along_lo, along_hi] plus an offset in the box
    ``lo``..``hi`` [m] (link frame), or (``kind == "point"``) a point in the box
    ``lo``..``hi``. ``link`` ``None``: the base cable's link."""

    kind: str  # "along" or "point"
    lo: np.ndarray
    hi: np.ndarray
    along_lo: float = 0.0
    along_hi: float = 0.0
    link: str | None = None

    @property
    def free_axes(self) -> tuple[int, ...]:
        return tuple(int(i) for i in np.flatnonzero(self.hi > self.lo))

    @property
    def moves_along(self) -> bool:
        return self.kind == "along" and self.along_hi > self.along_lo

    @property
    def n_params(self) -> int:
        return len(self.free_axes) + int(self.moves_along)


@dataclass(frozen=True)
class CableFrame:
    """What may move for one cable (``None``: fixed as in the base cable file)."""

    name: str
    anchor: AnchorRail | None = None
    attachment: AttachmentRange | None = None
    #: one entry per guide of the base cable's route (``None``: that guide fixed); ``None``
    #: when the frame gives no ``route`` (every guide fixed)
    route: tuple[AttachmentRange | None, ...] | None = None


@dataclass(frozen=True)
class KeepOut:
    """A box [m] (world axes, from ``relative_to``'s origin at home) that no anchor enters."""

    lo: np.ndarray
    hi: np.ndarray
    relative_to: str | None = None


@dataclass(frozen=True)
class DesignFrame:
    """The validated design frame (see the module docstring)."""

    cables: tuple[CableFrame, ...] = ()
    keep_out: tuple[KeepOut, ...] = ()
    cable_clearance: float = CABLE_CLEARANCE
    anchor_clearance: float = 0.0
    floor_clearance: float = 0.0
    cond_max: float = COND_MAX
    file: Path | None = None
    source: str = "frame file"  # what the frame is, in words (for the layout's header)

    def cable(self, name: str) -> CableFrame:
        """The cable's entry (an empty, fixed one when the frame does not list it)."""
        for c in self.cables:
            if c.name == name:
                return c
        return CableFrame(name)

    def with_source(self, source: str) -> DesignFrame:
        return replace(self, source=source)

    def check_names(self, cables: Sequence[str], frames: Sequence[str],
                    links: Sequence[str]) -> None:
        """Every cable, ``relative_to`` frame and link named exists in the robot.

        Raises:
            ConfigError: naming the frame file, the key and the unknown name.
        """
        rd = Reader(self.file)
        for i, c in enumerate(self.cables):
            if c.name not in cables:
                raise rd.fail(f"not a cable of the base cable file (cables: "
                              f"{', '.join(cables)})", f"cables[{i}].name", c.name)
            if c.anchor is not None and c.anchor.relative_to is not None \
                    and c.anchor.relative_to not in frames:
                raise rd.fail(f"unknown frame or joint of the robot (it has: "
                              f"{', '.join(frames)})", f"cables[{i}].anchor.relative_to",
                              c.anchor.relative_to)
            if c.attachment is not None and c.attachment.link is not None \
                    and c.attachment.link not in links:
                raise rd.fail(f"unknown link or frame of the robot (it has: "
                              f"{', '.join(links)})", f"cables[{i}].attachment.link",
                              c.attachment.link)
        for i, k in enumerate(self.keep_out):
            if k.relative_to is not None and k.relative_to not in frames:
                raise rd.fail(f"unknown frame or joint of the robot (it has: "
                              f"{', '.join(frames)})", f"keep_out[{i}].relative_to",
                              k.relative_to)

    def check_routes(self, guides: Mapping[str, Sequence[str]]) -> None:
        """Every ``route`` of the frame has one entry per guide of its base cable.

        Args:
            guides: the links of each base cable's guides, by cable name (empty for a
                straight cable).

        Raises:
            ConfigError: naming the frame file, the key ``cables[i].route`` and the value.
        """
        rd = Reader(self.file)
        for i, c in enumerate(self.cables):
            if c.route is None:
                continue
            links = tuple(guides.get(c.name, ()))
            if not links:
                raise rd.fail(f"cable '{c.name}' has no route in the base cable file: only "
                              "a routed cable's guides can move (docs/routing.md)",
                              f"cables[{i}].route", len(c.route))
            if len(c.route) != len(links):
                raise rd.fail(f"{len(c.route)} entries for the {len(links)} guides of "
                              f"'{c.name}' (on {', '.join(links)}): give one per guide, "
                              "null for a fixed one", f"cables[{i}].route", len(c.route))


_TOP_KEYS = ("cables", "keep_out", "cable_clearance", "anchor_clearance", "floor_clearance",
             "cond_max", "relative_to")


def _extent(rd: Reader, raw: Any, key: str) -> np.ndarray:
    v = rd.vector(raw, key, 3)
    for i, x in enumerate(v):
        if abs(x) > MAX_EXTENT:
            raise rd.fail(f"must be within ±{MAX_EXTENT:g} m", f"{key}[{i}]", float(x))
    return v


def _box(rd: Reader, raw: Any, key: str) -> tuple[np.ndarray, np.ndarray]:
    m = rd.mapping(raw, key, ("min", "max"))
    lo, hi = _extent(rd, m["min"], f"{key}.min"), _extent(rd, m["max"], f"{key}.max")
    for i in range(3):
        if lo[i] > hi[i]:
            raise rd.fail(f"must be >= min[{i}] = {lo[i]:g}", f"{key}.max[{i}]", float(hi[i]))
    return lo, hi


def _relative(rd: Reader, m: Mapping[str, Any], key: str, default: str | None) -> str | None:
    if "relative_to" not in m:
        return default
    if m["relative_to"] is None or m["relative_to"] == "world":
        return None
    return rd.string(m["relative_to"], f"{key}.relative_to")


def _anchor(rd: Reader, raw: Any, key: str, default_rel: str | None) -> AnchorRail:
    m = rd.mapping(raw, key, (), ("point", "segment", "box", "relative_to"))
    kinds = [k for k in RAIL_KINDS if k in m]
    if len(kinds) != 1:
        raise rd.fail("give exactly one of 'point', 'segment' or 'box'", key, dict(m))
    kind = kinds[0]
    rel = _relative(rd, m, key, default_rel)
    if kind == "point":
        p = _extent(rd, m["point"], f"{key}.point")
        return AnchorRail("point", p, p.copy(), rel)
    if kind == "segment":
        seg = m["segment"]
        if not isinstance(seg, Sequence) or isinstance(seg, str) or len(seg) != 2:
            raise rd.fail("expected two points [[x, y, z], [x, y, z]]", f"{key}.segment", seg)
        p0 = _extent(rd, seg[0], f"{key}.segment[0]")
        p1 = _extent(rd, seg[1], f"{key}.segment[1]")
        if np.linalg.norm(p1 - p0) < 1e-9:
            raise rd.fail("the segment's two ends coincide (use 'point')", f"{key}.segment",
                          seg)
        return AnchorRail("segment", p0, p1, rel)
    lo, hi = _box(rd, m["box"], f"{key}.box")
    return AnchorRail("box", lo, hi, rel)


def _range_or_value(rd: Reader, raw: Any, key: str) -> tuple[np.ndarray, np.ndarray]:
    """A fixed vector, or ``{min, max}``."""
    if isinstance(raw, Mapping):
        return _box(rd, raw, key)
    v = _extent(rd, raw, key)
    return v, v.copy()


def _attachment(rd: Reader, raw: Any, key: str, *, guide: bool = False) -> AttachmentRange:
    """An attachment's range, or (``guide``) a guide's: on its own link, no ``link``."""
    if guide and isinstance(raw, Mapping) and "link" in raw:
        raise rd.fail("a guide stays on the link of the base cable's route (its cuff): "
                      "give 'along' with 'offset', or 'point', without 'link'",
                      f"{key}.link", raw["link"])
    m = rd.mapping(raw, key, (), ("link", "along", "offset", "point"))
    link = rd.string(m["link"], f"{key}.link") if "link" in m else None
    if ("point" in m) == ("along" in m):
        raise rd.fail("give exactly one of 'point' or 'along'", key, dict(m))
    if "point" in m:
        if "offset" in m:
            raise rd.fail("'offset' goes with 'along', not with 'point'", f"{key}.offset",
                          m["offset"])
        lo, hi = _range_or_value(rd, m["point"], f"{key}.point")
        return AttachmentRange("point", lo, hi, link=link)
    raw_along = m["along"]
    if isinstance(raw_along, Sequence) and not isinstance(raw_along, str):
        if len(raw_along) != 2:
            raise rd.fail("expected a fraction or [lo, hi]", f"{key}.along", raw_along)
        a_lo = rd.number(raw_along[0], f"{key}.along[0]", lo=0.0, hi=1.0)
        a_hi = rd.number(raw_along[1], f"{key}.along[1]", lo=0.0, hi=1.0)
        if a_lo > a_hi:
            raise rd.fail(f"must be >= along[0] = {a_lo:g}", f"{key}.along[1]", raw_along[1])
    else:
        a_lo = a_hi = rd.number(raw_along, f"{key}.along", lo=0.0, hi=1.0)
    lo, hi = _range_or_value(rd, m.get("offset", [0.0, 0.0, 0.0]), f"{key}.offset")
    return AttachmentRange("along", lo, hi, a_lo, a_hi, link=link)


def _route(rd: Reader, raw: Any, key: str) -> tuple[AttachmentRange | None, ...]:
    """A routed cable's guides: a list, one entry per guide, ``null`` for a fixed one."""
    if not isinstance(raw, Sequence) or isinstance(raw, str) or not raw:
        raise rd.fail("expected a list with one entry per guide of the base cable's route "
                      "(null for a fixed guide)", key, raw)
    return tuple(None if g is None else _attachment(rd, g, f"{key}[{k}]", guide=True)
                 for k, g in enumerate(raw))


def parse_frame(raw: Any, file: Path | None = None) -> DesignFrame:
    """Validate a frame mapping (as loaded from YAML); see the module docstring."""
    rd = Reader(file)
    m = rd.mapping(raw, "", (), _TOP_KEYS)
    default_rel = None
    if m.get("relative_to") not in (None, "world"):
        default_rel = rd.string(m["relative_to"], "relative_to")
    cables: list[CableFrame] = []
    raw_cables = m.get("cables", [])
    if raw_cables is None:
        raw_cables = []
    if not isinstance(raw_cables, Sequence) or isinstance(raw_cables, str):
        raise rd.fail("expected a list of cables", "cables", raw_cables)
    for i, c in enumerate(raw_cables):
        key = f"cables[{i}]"
        cm = rd.mapping(c, key, ("name",), ("anchor", "attachment", "route"))
        name = rd.name(cm["name"], f"{key}.name")
        if name in [x.name for x in cables]:
            raise rd.fail("duplicate cable name", f"{key}.name", name)
        anchor = None if cm.get("anchor") is None else _anchor(rd, cm["anchor"],
                                                               f"{key}.anchor", default_rel)
        att = None if cm.get("attachment") is None else _attachment(rd, cm["attachment"],
                                                                    f"{key}.attachment")
        route = None if cm.get("route") is None else _route(rd, cm["route"], f"{key}.route")
        cables.append(CableFrame(name, anchor, att, route))
    keep: list[KeepOut] = []
    raw_keep = m.get("keep_out", []) or []
    if not isinstance(raw_keep, Sequence) or isinstance(raw_keep, str):
        raise rd.fail("expected a list of boxes {min, max, relative_to}", "keep_out", raw_keep)
    for i, b in enumerate(raw_keep):
        key = f"keep_out[{i}]"
        bm = rd.mapping(b, key, ("min", "max"), ("relative_to",))
        lo, hi = _box(rd, {"min": bm["min"], "max": bm["max"]}, key)
        keep.append(KeepOut(lo, hi, _relative(rd, bm, key, default_rel)))

    def length(k: str, default: float) -> float:
        return rd.number(m[k], k, lo=0.0, hi=10.0, unit="m") if k in m else default

    cond_max = rd.number(m["cond_max"], "cond_max", lo=1.0, lo_open=True, hi=1e12) \
        if "cond_max" in m else COND_MAX
    return DesignFrame(cables=tuple(cables), keep_out=tuple(keep),
                       cable_clearance=length("cable_clearance", CABLE_CLEARANCE),
                       anchor_clearance=length("anchor_clearance", 0.0),
                       floor_clearance=length("floor_clearance", 0.0),
                       cond_max=cond_max, file=file,
                       source=str(file) if file is not None else "a frame given in Python")


def load_frame(path: str | Path) -> DesignFrame:
    """Read and validate a ``frame.yaml`` file."""
    file = Path(path)
    if not file.is_file():
        raise ConfigError("is a folder, not a file" if file.is_dir() else "file not found",
                          file=file)
    file = file.resolve()
    return parse_frame(load_yaml(file), file)

