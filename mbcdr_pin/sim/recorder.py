"""The recorder of a run: one preallocated row per controller tick.

Each tick's values are gathered into its row with one ``numpy.concatenate``; the arrays
of the :class:`~mbcdr_pin.sim.result.Result` are cut from the rows at the end.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["Recorder"]


class Recorder:
    """K rows for n joints and m cables.

    The public state of a row is ``[theta, dtheta, q, dq]`` as the plant holds it
    internally (``[theta, q, dtheta, dq]``); :meth:`view` names the columns.
    """

    def __init__(self, K: int, n: int, m: int, *, end_effector: bool,
                 estimate: bool = False) -> None:
        self.n, self.m, self.K = n, m, K
        self.end_effector = end_effector
        self.estimate = estimate
        widths = {"z": 2 * (n + m), "q_meas": m, "tau": m, "T": m, "T_meas": m, "T_d": m,
                  "s": m, "e": m, "q_d": m, "dq_d": m, "q_task": m, "attach": 3 * m}
        if end_effector:
            widths["ee"] = 3
        if estimate:
            widths["theta_hat"] = 2 * n
        self._slices: dict[str, slice] = {}
        o = 0
        for name, w in widths.items():
            self._slices[name] = slice(o, o + w)
            o += w
        z0 = self._slices["z"].start
        # the plant's internal layout: [theta, q, dtheta, dq]
        self._slices.update({"theta": slice(z0, z0 + n), "q": slice(z0 + n, z0 + n + m),
                             "dtheta": slice(z0 + n + m, z0 + 2 * n + m),
                             "dq": slice(z0 + 2 * n + m, z0 + 2 * (n + m))})
        self.rows = np.empty((K, o))
        self.status = np.zeros(K, dtype=np.int8)
        self.safety = np.zeros(K, dtype=np.int8)
        self.tick_ns = np.zeros(K, dtype=np.int64)
        self.supervisor_ns = np.zeros(K, dtype=np.int64)
        self._empty = np.empty(0)

    @property
    def columns(self) -> tuple[str, ...]:
        return tuple(k for k in self._slices if k != "z")

    def view(self, block: np.ndarray, name: str) -> np.ndarray:
        """The columns of ``name`` in a block of rows (a view)."""
        return block[:, self._slices[name]]

    def record(self, k: int, z: np.ndarray, q_meas: np.ndarray, tau: np.ndarray,
               T: np.ndarray, controller: Any, B: np.ndarray, ee: np.ndarray | None,
               T_meas: np.ndarray, k_ref: int) -> None:
        """Write tick k's row (no allocation besides numpy's concatenate of views);
        ``k_ref`` indexes the controller's task reference ``q_task``."""
        parts: tuple[np.ndarray, ...] = (z, q_meas, tau, T, T_meas, controller.T_d,
                                         controller.s, controller.e, controller.q_d,
                                         controller.dq_d, controller.q_task[k_ref],
                                         B.reshape(-1))
        if self.end_effector:
            parts = (*parts, ee if ee is not None else self._empty)
        if self.estimate:
            parts = (*parts, controller.estimator.x)
        np.concatenate(parts, out=self.rows[k])

    def arrays(self, K: int, ticks: np.ndarray, reference: Any) -> dict[str, np.ndarray]:
        """The Result's arrays of the first K ticks (copies)."""
        rows = self.rows[:K]

        def col(name: str) -> np.ndarray:
            return rows[:, self._slices[name]].copy()

        out = {
            "t": ticks[:K] - ticks[0],
            "theta": col("theta"),
            "dtheta": col("dtheta"),
            "theta_d": np.array(reference.theta[:K], dtype=float),
            "q": col("q"),
            "dq": col("dq"),
            "q_d": col("q_d"),
            "dq_d": col("dq_d"),
            "q_task": col("q_task"),
            "q_meas": col("q_meas"),
            "tau": col("tau"),
            "T": col("T"),
            "T_meas": col("T_meas"),
            "T_d": col("T_d"),
            "s": col("s"),
            "e": col("e"),
            "attach": col("attach").reshape(K, self.m, 3),
            "status": self.status[:K].copy(),
            "safety_state": self.safety[:K].copy(),
        }
        if self.estimate:
            x_hat = col("theta_hat")
            out["theta_hat"], out["dtheta_hat"] = x_hat[:, :self.n], x_hat[:, self.n:]
        if self.end_effector:
            out["ee"] = col("ee")
            ee_d = getattr(reference, "ee", None)
            out["ee_d"] = (np.array(ee_d[:K], dtype=float) if ee_d is not None
                           else np.full((K, 3), np.nan))
        return out
