r"""Columns of a recorded motion to the robot's joints: names, signs and units.

A map assigns each driven joint one column of a :class:`~mbcdr_pin.plan.motion_files.
MotionTable`, with a sign: ``--map shoulder=q_sh,elbow=-q_el`` (or the same under
``task: {map: {shoulder: q_sh, elbow: -q_el}}``) gives
:math:`\theta_{elbow} = -q_{el}`. Without a map, the columns named after
the joints are taken as they are. The values are converted to SI by the column's unit
(degrees to radians for a revolute joint; mm and cm to metres for a prismatic one; a
column without a unit is SI). Columns that no joint names are ignored. A driven joint
that the map leaves out is held at its home value, with a note.

The built-in maps of the gait models are leg knowledge, in
:mod:`~mbcdr_pin.plan.gait_models`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..exceptions import ConfigError, TrajectoryError
from .motion_files import ANGLE_UNITS, LENGTH_UNITS, MotionTable

if TYPE_CHECKING:
    from ..model.robot import CableRobot

__all__ = ["ColumnMap", "identity_map", "map_motion", "parse_map_entries", "parse_map_text"]


@dataclass(frozen=True)
class ColumnMap:
    """joint -> (column, sign), and where the map came from.

    Attributes:
        entries: ``(joint, column, sign)`` for each mapped joint, sign ±1.
        name: the built-in map's name (``gait2392 (right)``) or ``None``.
    """

    entries: tuple[tuple[str, str, float], ...]
    name: str | None = None

    def describe(self) -> dict[str, str]:
        """``{joint: "[-]column"}`` (JSON-ready)."""
        return {j: ("-" if s < 0 else "") + c for j, c, s in self.entries}

    def text(self) -> str:
        """``shoulder=q_sh,elbow=-q_el`` (the form of ``--map``)."""
        return ",".join(f"{j}={c}" for j, c in self.describe().items())


def parse_map_text(text: str) -> str | dict[str, str]:
    """``--map``: a built-in map's name (no ``=``), or ``joint=[-]column,...``.

    Raises:
        ConfigError: an empty entry, an entry without ``=``, a joint named twice.
    """
    text = text.strip()
    if "=" not in text:
        if not text or "," in text:
            raise ConfigError("expected a built-in map's name or joint=column,...",
                              key="--map", value=text)
        return text
    out: dict[str, str] = {}
    for part in text.split(","):
        joint, sep, col = (p.strip() for p in part.partition("="))
        if not sep or not joint or not col.lstrip("-").strip():
            raise ConfigError("expected joint=column or joint=-column, comma-separated",
                              key="--map", value=part.strip() or text)
        if joint in out:
            raise ConfigError("a joint is mapped twice", key="--map", value=joint)
        out[joint] = col.replace(" ", "") if col.startswith("-") else col
    return out


def parse_map_entries(spec: Mapping[str, str], joints: Sequence[str],
                      name: str | None = None, key: str = "--map") -> ColumnMap:
    """A :class:`ColumnMap` from ``{joint: "[-]column"}``; every key a driven joint."""
    entries = []
    for joint, col in spec.items():
        if joint not in joints:
            raise ConfigError(f"not a driven joint (joints: {', '.join(joints)})",
                              key=f"{key}.{joint}" if key != "--map" else key, value=joint)
        sign = -1.0 if col.startswith("-") else 1.0
        entries.append((joint, col[1:] if sign < 0 else col, sign))
    return ColumnMap(tuple(entries), name)


def identity_map(table: MotionTable, joints: Sequence[str]) -> ColumnMap | None:
    """Every joint's own column, when the table has them all; else ``None``."""
    if all(j in table.names for j in joints):
        return ColumnMap(tuple((j, j, 1.0) for j in joints))
    return None


def _factor(table: MotionTable, column: str, unit: str | None, kind: str) -> float:
    """The factor from the column's unit to SI for a joint of this kind."""
    if kind == "prismatic":
        if unit is None or (table.translations_in_m and unit in ANGLE_UNITS):
            return 1.0
        if unit in LENGTH_UNITS:
            return LENGTH_UNITS[unit]
    else:
        if unit is None:
            return 1.0
        if unit in ANGLE_UNITS:
            return ANGLE_UNITS[unit]
    raise TrajectoryError(f"column {column!r} is in {unit!r}, which is not a unit of a "
                          f"{kind} joint", file=table.file)


def map_motion(table: MotionTable, cmap: ColumnMap,
               robot: CableRobot) -> tuple[np.ndarray, list[str]]:
    """The joint samples (K, n) [rad or m] of the table under the map, and notes.

    Raises:
        TrajectoryError: a mapped column is not in the file (the message lists the
            file's columns), a column is named twice, a unit does not fit the joint, a
            mapped value is not finite.
    """
    names = robot.joint_names
    theta = np.tile(np.asarray(robot.home, float), (table.t.size, 1))
    used: dict[str, str] = {}
    for joint, column, sign in cmap.entries:
        if column not in table.names:
            shown = ", ".join(table.names[:12]) + (", ..." if len(table.names) > 12 else "")
            raise TrajectoryError(f"no column {column!r} (for joint {joint}"
                                  f"{', map ' + cmap.name if cmap.name else ''}); the file's "
                                  f"columns: {shown}", file=table.file)
        if table.names.count(column) > 1:
            raise TrajectoryError(f"the column {column!r} appears twice", file=table.file)
        if column in used:
            raise TrajectoryError(f"the column {column!r} is mapped to {used[column]} and "
                                  f"{joint}", file=table.file)
        used[column] = joint
        c = table.names.index(column)
        i = names.index(joint)
        values = table.values[:, c]
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            k = int(bad[0])
            raise TrajectoryError(f"{column} (joint {joint}) is missing or not finite at "
                                  f"{bad.size} samples", file=table.file, row=k + 1,
                                  time=float(table.t[k]))
        theta[:, i] = sign * _factor(table, column, table.units[c], robot.joint_kinds[i]) \
            * values
    notes = []
    held = [j for j in names if j not in {e[0] for e in cmap.entries}]
    if held:
        notes.append(f"{', '.join(held)} not in the map: held at home")
    return theta, notes
