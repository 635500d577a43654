"""The result of a closed-loop run: arrays over time, saved as ``.npz`` and ``.csv``.

A :class:`Result` is the only thing the plots and the viewer read: they never re-run the
physics. Arrays are sampled at the controller ticks.
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .exceptions import ResultError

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
    "q_meas": "K,m",      # winch angles as the encoders report them [rad]
    "tau": "K,m",         # motor torques after saturation [N m]
    "T": "K,m",           # actual cable tensions in the plant [N]
    "T_d": "K,m",         # planned tensions (tension QP on the reference) [N]
    "s": "K,m",           # sliding variable s = de + lambda e [rad/s]
    "e": "K,m",           # winch-angle error e = q_meas - q_d [rad]
    "foot": "K,3",        # ankle joint centre, actual [m]
    "foot_d": "K,3",      # ankle joint centre, desired [m]
    "attach": "K,m,3",    # cable attachment points B_j in the world [m]
    "status": "K",        # tension solver status per tick: 0 optimal, 1 infeasible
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
        """Write ``.npz`` (arrays plus metadata as JSON)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, __meta__=np.array(json.dumps(self.meta)), **self.arrays)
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
        except (OSError, ValueError, zipfile.BadZipFile, EOFError, KeyError) as exc:
            raise ResultError(f"not a readable result file ({type(exc).__name__})",
                              file=path) from exc
        if meta is None:
            raise ResultError("no metadata: not written by mbcdr", file=path)
        for key in ("t", "theta"):
            if key not in arrays:
                raise ResultError(f"missing array '{key}'", file=path)
        return cls(arrays=arrays, meta=meta)

    def to_csv(self, path: str | Path) -> Path:
        """Write one row per sample, one column per scalar (``theta[hip]``, ``T[c1]``...)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        joints = self.meta.get("joint_names") or []
        cables = self.meta.get("cable_names") or []
        cols: list[str] = []
        data: list[np.ndarray] = []
        for name, arr in self.arrays.items():
            if arr.ndim == 1:
                cols.append(name)
                data.append(arr[:, None])
            elif arr.ndim == 2:
                k = arr.shape[1]
                labels = (joints if k == len(joints) and FIELDS.get(name, "").endswith("n")
                          else cables if k == len(cables) and FIELDS.get(name, "").endswith("m")
                          else "xyz" if k == 3 else [str(i) for i in range(k)])
                cols += [f"{name}[{lab}]" for lab in labels]
                data.append(arr)
            # 3-D arrays (attachment points) stay in the .npz only
        table = np.hstack(data) if data else np.zeros((0, 0))
        np.savetxt(path, table, delimiter=",", header=",".join(cols), comments="", fmt="%.9g")
        return path
