"""Recorded-motion files written by the tests (OpenSim .mot/.sto, CSV with units, C3D).

Every writer builds its file from numbers given here, so that a test can compare what
the package reads with what was written, independently of the readers.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from mbcdr_pin.plan.gait import normative_gait_angles

#: The real file of the issue (OpenSim's "normal gait"), used when it exists.
NORMAL_MOT = Path(__file__).resolve().parents[2] / "shared" / "data" / "gait" / "normal.mot"


def write_mot(path: Path, t: np.ndarray, columns: Mapping[str, np.ndarray], *,
              in_degrees: bool | None = True, endheader: bool = True,
              name: str = "test_motion") -> Path:
    """An OpenSim Storage file: header, ``endheader``, tab-separated columns."""
    head = [name, "version=1", f"nRows={len(t)}", f"nColumns={len(columns) + 1}"]
    if in_degrees is not None:
        head.append(f"inDegrees={'yes' if in_degrees else 'no'}")
    if endheader:
        head.append("endheader")
    rows = ["\t".join(["time", *columns])]
    rows += ["\t".join(repr(float(v)) for v in (tk, *(c[k] for c in columns.values())))
             for k, tk in enumerate(t)]
    path.write_text("\n".join(head + rows) + "\n", encoding="utf-8")
    return path


def write_unit_csv(path: Path, t: np.ndarray, columns: Mapping[str, np.ndarray],
                   time_header: str = "t[s]") -> Path:
    """A CSV whose header may carry units (the keys of ``columns``, e.g. ``hip[deg]``)."""
    rows = [",".join([time_header, *columns])]
    rows += [",".join(repr(float(v)) for v in (tk, *(c[k] for c in columns.values())))
             for k, tk in enumerate(t)]
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return path


def write_c3d(path: Path, rate: float, points: Mapping[str, np.ndarray],
              angles: Sequence[str], angle_units: str = "deg") -> Path:
    """A C3D file with ezc3d: ``points[label]`` is (frames, 3); ``angles`` lists the
    labels written to ``POINT:ANGLES``."""
    import ezc3d

    c3d = ezc3d.c3d()
    labels = list(points)
    frames = len(next(iter(points.values())))
    c3d["parameters"]["POINT"]["RATE"]["value"] = [rate]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = tuple(labels)
    data = np.ones((4, len(labels), frames))
    for p, label in enumerate(labels):
        data[:3, p, :] = np.asarray(points[label], float).T
    c3d["data"]["points"] = data
    c3d.add_parameter("POINT", "ANGLES", list(angles))
    c3d.add_parameter("POINT", "ANGLE_UNITS", angle_units)
    c3d.write(str(path))
    return path


def opensim_gait(period: float = 1.2, rate: float = 50.0, cycles: float = 1.0,
                 start_phase: float = 0.0, side: str = "r", noise: float = 0.0,
                 seed: int = 0) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The normative gait in OpenSim's gait2392 coordinates [deg] (knee negative in
    flexion), both legs (the left half a cycle later), plus two unused columns; the
    last sample closes the record when it holds whole cycles."""
    n = int(round(cycles * period * rate))
    t = np.arange(n + 1) / rate
    rng = np.random.default_rng(seed)
    out: dict[str, np.ndarray] = {"pelvis_tilt": -2.0 + 0.5 * np.sin(2 * np.pi * t / period)}
    for s, shift in ((side, 0.0), ("l" if side == "r" else "r", 0.5)):
        ang = np.degrees(normative_gait_angles(start_phase + shift + t / period))
        ang = ang + noise * rng.standard_normal(ang.shape)
        out[f"hip_flexion_{s}"] = ang[:, 0]
        out[f"knee_angle_{s}"] = -ang[:, 1]
        out[f"ankle_angle_{s}"] = ang[:, 2]
    out["pelvis_ty"] = np.full(t.shape, 0.96)
    return t, out
