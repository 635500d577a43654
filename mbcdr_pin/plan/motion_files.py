r"""Recorded motions: OpenSim ``.mot`` / ``.sto`` files, CSVs with units, C3D (optional).

Each reader returns a :class:`MotionTable`: the times [s] and the named columns as
written in the file, with the unit of each column. Nothing here knows which column is
which joint: :mod:`~mbcdr_pin.plan.motion_map` maps columns to joints (names and
signs), :mod:`~mbcdr_pin.plan.motion_prep` prepares the samples.

=====================  ===================================================================
format                 how it is read
=====================  ===================================================================
``.mot``, ``.sto``     OpenSim Storage: header lines up to ``endheader``, among them
                       ``inDegrees=yes|no`` (required: the unit of the rotational
                       coordinates; translational ones are in metres); then one line of
                       tab- (or space-) separated column names, the first ``time``; then
                       rows of numbers.
``.csv``               comma-separated, one header, the first column ``t`` or ``time``;
                       a column may carry its unit in brackets (``elbow[deg]``, ``t[s]``):
                       ``deg``, ``rad``, ``m``, ``mm``, ``cm``; a column without one is in
                       SI (rad or m). Blank lines and ``#`` comments are skipped.
``.c3d``               through the optional ``ezc3d`` (``pip install mbcdr-pin[c3d]``,
                       :mod:`~mbcdr_pin.plan.c3d_file`).
=====================  ===================================================================

Every failure is a :class:`~mbcdr_pin.exceptions.TrajectoryError` naming the file and,
where it applies, the line, the 1-based data row and the time.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Final

import numpy as np

from ..exceptions import TrajectoryError
from ..files import file_sha256
from .motion_table import ANGLE_UNITS, LENGTH_UNITS, MotionTable

__all__ = ["LENGTH_UNITS", "MOTION_SUFFIXES", "ANGLE_UNITS", "MotionTable", "file_sha256",
           "has_units", "read_motion", "read_opensim", "read_unit_csv", "split_unit"]

#: File suffixes read by :func:`read_motion` (anything else is read as a CSV).
MOTION_SUFFIXES: Final = (".mot", ".sto", ".c3d", ".csv")
_TIME_NAMES: Final = ("t", "time")
_UNIT_RE: Final = re.compile(r"^(?P<name>.*?)\s*\[(?P<unit>[^\[\]]*)\]$")


def split_unit(header: str) -> tuple[str, str | None]:
    """``'elbow[deg]'`` -> ``('elbow', 'deg')``; ``'elbow'`` -> ``('elbow', None)``."""
    m = _UNIT_RE.match(header.strip())
    if m is None:
        return header.strip(), None
    return m.group("name").strip(), m.group("unit").strip()


def has_units(header: tuple[str, ...] | list[str]) -> bool:
    """Whether any column of a CSV header carries a unit in brackets."""
    return any(split_unit(h)[1] is not None for h in header)


def read_motion(path: str | Path) -> MotionTable:
    """Read a recorded motion, the format told by the suffix (module docs)."""
    file = Path(path)
    suffix = file.suffix.lower()
    if suffix in (".mot", ".sto"):
        return read_opensim(file)
    if suffix == ".c3d":
        from .c3d_file import read_c3d

        return read_c3d(file)
    return read_unit_csv(file)


def _text(file: Path) -> str:
    if not file.is_file():
        raise TrajectoryError("file not found", file=file)
    try:
        return file.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise TrajectoryError(f"cannot read the file: {exc}", file=file) from exc


def _check_times(file: Path, t: np.ndarray, lines: tuple[int, ...]) -> None:
    back = np.flatnonzero(np.diff(t) <= 0.0)
    if back.size:
        k = int(back[0]) + 1
        raise TrajectoryError(f"line {lines[k]}: time does not increase (t = {t[k]:.6g} s "
                              f"after {t[k - 1]:.6g} s)", row=k + 1, file=file,
                              time=float(t[k]))
    if t.size < 2:
        raise TrajectoryError("a motion needs at least 2 data rows", file=file)


def read_opensim(path: str | Path) -> MotionTable:
    """Read an OpenSim Storage file (``.mot``, ``.sto``), see the module docs.

    Raises:
        TrajectoryError: no ``endheader`` line, no ``inDegrees`` line, no ``time``
            column, a row of the wrong length, a value that is not a finite number, a
            time that does not increase.
    """
    file = Path(path)
    lines = _text(file).splitlines()
    end = next((i for i, ln in enumerate(lines) if ln.strip().lower() == "endheader"), None)
    if end is None:
        raise TrajectoryError("no 'endheader' line: not an OpenSim .mot/.sto file", file=file)
    in_degrees = None
    for ln in lines[:end]:
        key, eq, value = ln.partition("=")
        if eq and key.strip().lower() == "indegrees":
            answer = value.strip().lower()
            if answer not in ("yes", "no"):
                raise TrajectoryError(f"header: inDegrees={value.strip()!r}, expected yes or no",
                                      file=file)
            in_degrees = answer == "yes"
    if in_degrees is None:
        raise TrajectoryError("the header has no 'inDegrees=yes' or 'inDegrees=no' line, so "
                              "the unit of its angles is unknown: add one before 'endheader'",
                              file=file)
    body = [(i + 1, ln) for i, ln in enumerate(lines[end + 1:], start=end + 1) if ln.strip()]
    if not body:
        raise TrajectoryError("no column names after 'endheader'", file=file)
    head_line, head = body[0]
    sep = "\t" if "\t" in head else None
    names = [h.strip() for h in head.split(sep)]
    if names[0].lower() != "time":
        raise TrajectoryError(f"line {head_line}: the first column is {names[0]!r}, expected "
                              "'time'", file=file)
    rows: list[list[float]] = []
    where: list[int] = []
    for row, (lineno, ln) in enumerate(body[1:], start=1):
        fields = ln.split(sep)
        if len(fields) != len(names):
            raise TrajectoryError(f"line {lineno}: {len(fields)} values, the header has "
                                  f"{len(names)}", row=row, file=file)
        vals: list[float] = []
        for name, f in zip(names, fields, strict=True):
            try:
                v = float(f)
            except ValueError:
                raise TrajectoryError(f"line {lineno}: {name} = {f.strip()!r} is not a number",
                                      row=row, file=file) from None
            if not math.isfinite(v):
                raise TrajectoryError(f"line {lineno}: {name} = {f.strip()} is not finite",
                                      row=row, file=file, time=vals[0] if vals else None)
            vals.append(v)
        rows.append(vals)
        where.append(lineno)
    if not rows:
        raise TrajectoryError(f"line {head_line} (column names) is followed by no data rows",
                              file=file)
    data = np.array(rows, dtype=float)
    t = data[:, 0]
    _check_times(file, t, tuple(where))
    unit = "deg" if in_degrees else "rad"
    return MotionTable(file=file, format="opensim", t=t, names=tuple(names[1:]),
                       values=data[:, 1:], units=(unit,) * (len(names) - 1),
                       translations_in_m=True, lines=tuple(where))


def read_unit_csv(path: str | Path) -> MotionTable:
    """Read a comma-separated motion whose columns may carry units (``elbow[deg]``).

    The first column is the time, ``t`` or ``time`` (in ``s`` if it carries a unit).

    Raises:
        TrajectoryError: as :func:`~mbcdr_pin.plan.trajectory_io.load_joint_csv` (bad
            header, a non-number, NaN, a time that does not increase), or an unknown unit.
    """
    from .trajectory_io import _read_table

    table = _read_table(path)
    file = table.file
    parsed = [split_unit(h) for h in table.header]
    tname, tunit = parsed[0]
    if tname.lower() not in _TIME_NAMES:
        raise TrajectoryError(f"line {table.header_line} (header): the first column must be "
                              f"'t' [s], got {table.header[0]!r}", file=file)
    if tunit not in (None, "s"):
        raise TrajectoryError(f"line {table.header_line} (header): time in {tunit!r}; "
                              "expected seconds, 't[s]'", file=file)
    units: list[str | None] = []
    for h, (_, u) in zip(table.header[1:], parsed[1:], strict=True):
        if u is not None and u not in ANGLE_UNITS and u not in LENGTH_UNITS:
            raise TrajectoryError(f"line {table.header_line} (header): column {h!r} has the "
                                  f"unknown unit {u!r} (known: "
                                  f"{', '.join((*ANGLE_UNITS, *LENGTH_UNITS))})", file=file)
        units.append(u)
    t = table.values[:, 0]
    if t.size < 2:
        raise TrajectoryError("a motion needs at least 2 data rows", file=file)
    return MotionTable(file=file, format="csv", t=t, names=tuple(n for n, _ in parsed[1:]),
                       values=table.values[:, 1:], units=tuple(units), lines=table.lines)
