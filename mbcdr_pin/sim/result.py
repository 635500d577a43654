"""The result of a closed-loop run: arrays over time, saved as ``.npz`` and ``.csv``.

A :class:`Result` is the only thing the plots and the viewer read: they never re-run the
physics. Arrays are sampled at the controller ticks.
"""

from __future__ import annotations

import json
import re
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import ResultError
from ..files import atomic_path

#: A tick counts as slack when any actual tension is below this [N]; the metrics and
#: the playback's grey cables share it.
SLACK_TENSION = 1.0

#: Array fields, with their shape in terms of K samples, n joints and m cables.
FIELDS: dict[str, str] = {
    "t": "K",             # time [s]
    "theta": "K,n",       # joint angles [rad]
    "dtheta": "K,n",      # joint rates [rad/s]
    "theta_d": "K,n",     # desired joint angles [rad]
    "q": "K,m",           # winch angles, true [rad]
    "dq": "K,m",          # winch rates, true [rad/s]
    "q_d": "K,m",         # desired winch angles [rad]
    "dq_d": "K,m",        # desired winch rates [rad/s]
    "q_task": "K,m",      # the task's winch reference, never re-planned [rad]
    "q_meas": "K,m",      # winch angles as the encoders report them [rad]
    "tau": "K,m",         # motor torques after saturation [N m]
    "T": "K,m",           # actual cable tensions in the plant [N]
    "T_meas": "K,m",      # cable tensions as the load cells report them [N]
    "T_d": "K,m",         # planned tensions (tension QP on the reference) [N]
    "s": "K,m",           # sliding variable s = de + lambda e [rad/s]
    "e": "K,m",           # winch-angle error e = q_meas - q_d [rad]
    "theta_hat": "K,n",   # the controller's estimate of theta (estimating controllers)
    "dtheta_hat": "K,n",  # the controller's estimate of dtheta (estimating controllers)
    "ee": "K,3",          # end-effector frame origin, actual [m] (with end_effector:)
    "ee_d": "K,3",        # end-effector frame origin, desired [m] (with end_effector:)
    "attach": "K,m,3",    # cable attachment points B_j in the world [m]
    "status": "K",        # tension solver status per tick: 0 optimal, 1 infeasible
    "safety_state": "K",  # the supervisor's state (mbcdr_pin.safety.supervisor.STATES)
}


#: Units of the fields (joint units are for revolute joints; m for prismatic ones).
UNITS: dict[str, str] = {
    "t": "s", "theta": "rad", "dtheta": "rad/s", "theta_d": "rad", "q": "rad", "dq": "rad/s",
    "q_d": "rad", "dq_d": "rad/s", "q_task": "rad", "q_meas": "rad",
    "T_meas": "N", "theta_hat": "rad", "dtheta_hat": "rad/s", "tau": "N m", "T": "N", "T_d": "N",
    "s": "rad/s", "e": "rad", "ee": "m", "ee_d": "m", "attach": "m", "status": "",
    "safety_state": "",
}


@dataclass
class Result:
    """Arrays over time plus metadata (names, bounds, anchors, files, summary).

    Attributes:
        arrays: the fields of :data:`FIELDS` (missing ones may be absent).
        meta: JSON-serialisable metadata: ``joint_names``, ``cable_names``, ``t_min``,
            ``t_max``, ``anchors`` (m x 3), ``urdf``, ``cables``, ``controller``,
            ``scenario``, ``dt_control``, ``dt_plant``, ...
    """

    arrays: dict[str, np.ndarray]
    meta: dict[str, Any] = field(default_factory=dict)

    def __getattr__(self, name: str) -> np.ndarray:
        arrays = self.__dict__.get("arrays", {})
        if name in arrays:
            return arrays[name]
        raise AttributeError(name)

    @property
    def n_samples(self) -> int:
        return int(self.arrays["t"].shape[0])

    @property
    def duration(self) -> float:
        t = self.arrays["t"]
        return float(t[-1] - t[0]) if t.size else 0.0

    # ----------------------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write ``.npz`` (arrays plus metadata as JSON), atomically."""
        path = Path(path)
        meta = json.dumps(self.meta, allow_nan=False, default=_json_default)
        with atomic_path(path, suffix=".npz") as tmp:
            arrays: dict[str, Any] = {"__meta__": np.array(meta), **self.arrays}
            np.savez_compressed(tmp, **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path) -> Result:
        """Read a ``.npz`` written by :meth:`save`; a bad file raises ResultError."""
        path = Path(path)
        if not path.is_file():
            raise ResultError("result file not found", file=path)
        try:
            with np.load(path, allow_pickle=False) as z:
                arrays = {k: z[k] for k in z.files if k != "__meta__"}
                meta = json.loads(str(z["__meta__"])) if "__meta__" in z.files else None
        except (OSError, ValueError, TypeError, zipfile.BadZipFile, EOFError,
                KeyError) as exc:
            raise ResultError(f"not a readable result file ({type(exc).__name__})",
                              file=path) from exc
        if meta is None:
            raise ResultError("no metadata: not written by mbcdr", file=path)
        if not isinstance(meta, dict):
            raise ResultError(f"its metadata is a {type(meta).__name__}, not a mapping: "
                              "not written by mbcdr", file=path)
        for key in ("t", "theta"):
            if key not in arrays:
                raise ResultError(f"missing array '{key}'", file=path)
        return cls(arrays=arrays, meta=meta)

    def to_csv(self, path: str | Path, every: int = 1) -> Path:
        """Write one row per sample (every ``every``-th), one column per scalar.

        Columns are named ``<field>_<joint or cable or axis>[<unit>]``, for example
        ``theta_hip[rad]``, ``T_toe[N]``, ``ee_x[m]``; names are cut to letters, digits,
        ``_`` and ``-``, so that no name can break the CSV. 3-D arrays (the attachment
        points) stay in the ``.npz`` only. Written atomically.
        """
        if isinstance(every, bool) or not isinstance(every, int) or every < 1:
            raise ResultError(f"every must be an integer >= 1, got {every!r}")
        path = Path(path)
        joints = [_label(v) for v in self.meta.get("joint_names") or []]
        cables = [_label(v) for v in self.meta.get("cable_names") or []]
        kinds = self.meta.get("joint_kinds") or []
        cols: list[str] = []
        data: list[np.ndarray] = []
        for name, arr in self.arrays.items():
            shape = FIELDS.get(name, "")
            unit = UNITS.get(name, "")
            if arr.ndim == 1:
                cols.append(f"{_label(name)}[{unit}]" if unit else _label(name))
                data.append(arr[::every, None])
            elif arr.ndim == 2:
                k = arr.shape[1]
                if shape.endswith("n") and k == len(joints):
                    labels = joints
                    units = [_joint_unit(unit, kinds[i] if i < len(kinds) else "revolute")
                             for i in range(k)]
                else:
                    labels = (cables if shape.endswith("m") and k == len(cables)
                              else list("xyz") if k == 3 else [str(i) for i in range(k)])
                    units = [unit] * k
                cols += [f"{_label(name)}_{lab}[{u}]" if u else f"{_label(name)}_{lab}"
                         for lab, u in zip(labels, units, strict=True)]
                data.append(arr[::every])
        table = np.hstack(data) if data else np.zeros((0, 0))
        with atomic_path(path, suffix=".csv") as tmp:
            np.savetxt(tmp, table, delimiter=",", header=",".join(cols), comments="",
                       fmt="%.9g")
        return path


def _label(text: Any) -> str:
    """A CSV-safe name: letters, digits, ``_`` and ``-`` (others become ``_``)."""
    return re.sub(r"[^A-Za-z0-9_-]", "_", str(text)) or "_"


def _joint_unit(unit: str, kind: str) -> str:
    """A joint column's unit: rad-based for revolute joints, m-based for prismatic."""
    return unit.replace("rad", "m") if kind == "prismatic" else unit


def _json_default(value: Any) -> Any:
    """JSON for numpy scalars and arrays in the metadata."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
