r"""C3D files through the optional ``ezc3d`` (``pip install mbcdr-pin[c3d]``).

A gait lab's C3D holds the joint angles its model computed as *points* of three
components, listed in the parameter ``POINT:ANGLES`` (Vicon's Plug-in Gait writes
``RHipAngles``, ``RKneeAngles``, ... there), in ``POINT:ANGLE_UNITS`` (degrees when the
parameter is absent). Every point becomes three columns named ``<label>.x``,
``<label>.y``, ``<label>.z`` (the components in file order); the angle points are in the
angle unit, the other points (marker positions) in ``POINT:UNITS``. Times are
``(first_frame + k) / rate`` [s]. Analog channels are not read. Missing samples (NaN)
are refused when a mapped column holds them (:mod:`~mbcdr_pin.plan.motion_map`).

``ezc3d`` is imported only here, when a C3D file is read; without it the import error
says how to install it, in one line.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import TrajectoryError
from .motion_table import ANGLE_UNITS, LENGTH_UNITS, MotionTable

__all__ = ["INSTALL_HINT", "import_ezc3d", "read_c3d"]

#: The command that installs the optional reader.
INSTALL_HINT = "pip install 'mbcdr-pin[c3d]'  (or: pip install ezc3d)"
_COMPONENTS = ("x", "y", "z")


def import_ezc3d() -> Any:
    """The ``ezc3d`` module; ImportError naming the install command when it is missing."""
    try:
        import ezc3d
    except ImportError as exc:
        raise ImportError(f"reading C3D files needs the optional package ezc3d: "
                          f"{INSTALL_HINT}") from exc
    return ezc3d


def _param(params: Any, group: str, name: str) -> list[Any] | None:
    try:
        value = params[group][name]["value"]
    except (KeyError, TypeError):
        return None
    return list(value) if value is not None else None


def read_c3d(path: str | Path) -> MotionTable:
    """Read the points of a C3D file as columns (module docs).

    Raises:
        ImportError: ezc3d is not installed (the message names the install command).
        TrajectoryError: the file cannot be read, or holds no point.
    """
    file = Path(path)
    if not file.is_file():
        raise TrajectoryError("file not found", file=file)
    ezc3d = import_ezc3d()
    try:
        c3d = ezc3d.c3d(str(file))
    except Exception as exc:  # noqa: BLE001 - ezc3d raises plain RuntimeErrors
        raise TrajectoryError(f"cannot read the C3D file: {' '.join(str(exc).split())}",
                              file=file) from exc
    params = c3d["parameters"]
    labels = [str(v).strip() for v in (_param(params, "POINT", "LABELS") or [])]
    points = np.asarray(c3d["data"]["points"], dtype=float)  # (4, P, F)
    if not labels or points.ndim != 3 or points.shape[1] == 0 or points.shape[2] < 2:
        raise TrajectoryError("the C3D file holds no point data (at least 2 frames)",
                              file=file)
    labels = labels[:points.shape[1]]
    rate = float(c3d["header"]["points"]["frame_rate"])
    if not rate > 0.0:
        raise TrajectoryError(f"the C3D point rate is {rate:g} Hz", file=file)
    first = int(c3d["header"]["points"]["first_frame"])
    t = (first + np.arange(points.shape[2])) / rate
    angles = {str(v).strip() for v in (_param(params, "POINT", "ANGLES") or [])}
    angle_unit = str((_param(params, "POINT", "ANGLE_UNITS") or ["deg"])[0]).strip().lower()
    angle_unit = {"degrees": "deg", "radians": "rad"}.get(angle_unit, angle_unit)
    if angle_unit not in ANGLE_UNITS:
        raise TrajectoryError(f"POINT:ANGLE_UNITS is {angle_unit!r}, expected deg or rad",
                              file=file)
    length = str((_param(params, "POINT", "UNITS") or ["mm"])[0] or "mm").strip().lower()
    length_unit = length if length in LENGTH_UNITS else None
    names: list[str] = []
    units: list[str | None] = []
    cols = []
    for p, label in enumerate(labels):
        unit = angle_unit if label in angles else length_unit
        for c, comp in enumerate(_COMPONENTS):
            names.append(f"{label}.{comp}")
            units.append(unit)
            cols.append(points[c, p, :])
    return MotionTable(file=file, format="c3d", t=t, names=tuple(names),
                       values=np.stack(cols, axis=1), units=tuple(units))
