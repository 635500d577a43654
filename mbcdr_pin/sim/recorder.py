"""The recorder of a run: a bounded buffer of rows, one per controller tick, flushed in
blocks to a sink.

Each tick's values are gathered into its row with one ``numpy.concatenate``. The buffer
holds at most ``chunk_rows`` rows (:data:`~mbcdr_pin.sim.result_file.CHUNK_ROWS` by
default), whatever the run's length: when it is full, :meth:`Recorder.flush` cuts the
Result's fields from its rows and hands them to the sink
(:class:`~mbcdr_pin.sim.result_file.MemorySink` keeps them,
:class:`~mbcdr_pin.sim.result_file.FileSink` appends them to the result file), and the
buffer starts over. Ticks keep their absolute index k; row ``k - offset`` of the buffer
holds tick k.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .result_file import CHUNK_ROWS, MemorySink, ResultSink

__all__ = ["SPLIT", "SPLIT_BIN_NS", "RecordLayout", "Recorder"]

#: The parts of a tick whose wall time the loop keeps (:attr:`Recorder.split_ns`):
#: the controller alone, the plant (the torque's hold, the sub-steps, the observation),
#: the sensors (encoders and load cells) and the recorder (the row, the divergence guard,
#: the buffer's flush), and the whole tick (all of them and the loop's own bookkeeping).
#: The supervisor's check is in ``supervisor_ns``.
SPLIT = ("controller", "plant", "sensors", "recorder", "tick")
#: The resolution of the split's medians [ns]: the times are counted in bins this wide,
#: so that a run of any length keeps a fixed histogram instead of a column per part.
SPLIT_BIN_NS = 50
_SPLIT_BINS = 40_000                 # 2 ms: a part that takes longer counts in the last bin


@dataclass(frozen=True)
class RecordLayout:
    """What a run's rows hold: K ticks of n joints and m cables, with the end effector
    (3 columns), the controller's estimate (2 n columns) and the G guides of routed
    cables (3 G columns, docs/routing.md) when asked."""

    K: int
    n: int
    m: int
    end_effector: bool = False
    estimate: bool = False
    guides: int = 0
    #: further columns (name, width) of n-wide or other quantities a probe writes
    #: (:meth:`Recorder.put`): the active patient's and the observer's torques
    extras: tuple[tuple[str, int], ...] = ()


class Recorder:
    """The rows of a run (:class:`RecordLayout`), at most ``chunk_rows`` of them in memory
    at once.

    The public state of a row is ``[theta, dtheta, q, dq]`` as the plant holds it
    internally (``[theta, q, dtheta, dq]``); :meth:`view` names the columns.

    Args:
        layout: the ticks, joints and cables, and the optional columns.
        t0, dt: tick k is at time t0 + k dt [s] (default: 0, 1, 2, ...).
        reference: the reference the desired joint angles and end effector come from
            (``theta``, ``ee``); default: no ``theta_d`` or ``ee_d``.
        sink: where the blocks go (default: a new :class:`MemorySink`).
        chunk_rows: the buffer's length [rows].
    """

    def __init__(self, layout: RecordLayout, *, t0: float = 0.0, dt: float = 1.0,
                 reference: Any = None, sink: ResultSink | None = None,
                 chunk_rows: int = CHUNK_ROWS) -> None:
        if chunk_rows < 1:
            raise ValueError(f"chunk_rows must be >= 1, got {chunk_rows}")
        K, n, m = layout.K, layout.n, layout.m
        end_effector = layout.end_effector
        self.n, self.m, self.K = n, m, K
        self.end_effector = end_effector
        self.estimate = layout.estimate
        self.t0, self.dt = float(t0), float(dt)
        self.reference = reference
        self.sink: ResultSink = MemorySink() if sink is None else sink
        widths = {"z": 2 * (n + m), "q_meas": m, "tau": m, "T": m, "T_meas": m, "T_d": m,
                  "s": m, "e": m, "q_d": m, "dq_d": m, "q_task": m, "attach": 3 * m}
        if end_effector:
            widths["ee"] = 3
        if layout.estimate:
            widths["theta_hat"] = 2 * n
        self.guides = int(layout.guides)
        if self.guides:
            widths["guides"] = 3 * self.guides
        self._base = sum(widths.values())        # the columns record() writes
        self.extras = tuple(name for name, _ in layout.extras)
        widths.update(dict(layout.extras))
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
        rows = max(1, min(K, int(chunk_rows)))
        self.capacity = rows
        self.rows = np.empty((rows, o))
        self.status = np.zeros(rows, dtype=np.int8)
        self.safety = np.zeros(rows, dtype=np.int8)
        self.tick_ns = np.zeros(rows, dtype=np.int64)
        self.supervisor_ns = np.zeros(rows, dtype=np.int64)
        #: the wall time of each part of :data:`SPLIT` per buffered tick [ns]
        self.split_ns = np.zeros((rows, len(SPLIT)), dtype=np.int64)
        self._split_hist = np.zeros((len(SPLIT), _SPLIT_BINS), dtype=np.int64)
        #: the absolute tick of buffer row 0
        self.offset = 0
        #: the most rows the buffer ever held (it never exceeds ``capacity``)
        self.peak_rows = 0
        self._empty = np.empty(0)

    @property
    def columns(self) -> tuple[str, ...]:
        return tuple(k for k in self._slices if k != "z")

    def view(self, block: np.ndarray, name: str) -> np.ndarray:
        """The columns of ``name`` in a block of rows (a view)."""
        return block[:, self._slices[name]]

    def block(self, start: int, stop: int) -> np.ndarray:
        """The buffered rows of ticks [start, stop) (a view; they must still be held)."""
        a, b = start - self.offset, stop - self.offset
        if a < 0 or b > self.capacity:
            raise IndexError(f"ticks [{start}, {stop}) are not in the buffer "
                             f"[{self.offset}, {self.offset + self.capacity})")
        return self.rows[a:b]

    def record(self, k: int, z: np.ndarray, q_meas: np.ndarray, tau: np.ndarray,
               observed: tuple[np.ndarray, np.ndarray, np.ndarray | None], controller: Any,
               T_meas: np.ndarray, q_task: np.ndarray,
               guides: np.ndarray | None = None) -> None:
        """Write tick k's row (no allocation besides numpy's concatenate of views):
        ``observed`` is the plant's ``(T, B, ee)`` (:meth:`~mbcdr_pin.sim.plant.Plant.
        observe`), ``q_task`` the task's winch reference at the tick, ``guides`` the
        guides (G, 3) with routed cables (:meth:`~mbcdr_pin.sim.plant.Plant.guide_points`).
        Tick k must be in the buffer (:meth:`full` tells when to :meth:`flush`)."""
        T, B, ee = observed
        parts: tuple[np.ndarray, ...] = (z, q_meas, tau, T, T_meas, controller.T_d,
                                         controller.s, controller.e, controller.q_d,
                                         controller.dq_d, q_task, B.reshape(-1))
        if self.end_effector:
            parts = (*parts, ee if ee is not None else self._empty)
        if self.estimate:
            parts = (*parts, controller.estimator.x)
        if self.guides:
            parts = (*parts, guides.reshape(-1) if guides is not None else
                     np.full(3 * self.guides, np.nan))
        np.concatenate(parts, out=self.rows[k - self.offset, :self._base])

    def put(self, k: int, name: str, values: np.ndarray) -> None:
        """Write tick k's columns of the extra field ``name`` (after :meth:`record`)."""
        self.rows[k - self.offset, self._slices[name]] = values

    def prepare(self) -> None:
        """Hand the sink an empty block, so that it makes its datasets before the run
        (a result file's first flush then only writes rows)."""
        self.sink.append(self.fields(self.offset, self.offset))

    def full(self, k: int) -> bool:
        """Tick k filled the buffer's last row."""
        return k + 1 - self.offset >= self.capacity

    def flush(self, stop: int) -> None:
        """Hand ticks [offset, stop) to the sink and empty the buffer (rows of ticks at or
        after ``stop`` are dropped: a run that diverged ends at its last sound tick)."""
        stop = max(stop, self.offset)
        self.peak_rows = max(self.peak_rows, stop - self.offset)
        bins = np.minimum(self.split_ns[:stop - self.offset] // SPLIT_BIN_NS, _SPLIT_BINS - 1)
        for i in range(len(SPLIT)):
            self._split_hist[i] += np.bincount(np.maximum(bins[:, i], 0),
                                               minlength=_SPLIT_BINS)
        self.sink.append(self.fields(self.offset, stop))
        self.offset = stop

    def split_medians_us(self) -> dict[str, float | None]:
        """The median wall time of each part of :data:`SPLIT` over the flushed ticks [us]
        (to :data:`SPLIT_BIN_NS`; None before any tick)."""
        out: dict[str, float | None] = {}
        for name, hist in zip(SPLIT, self._split_hist, strict=True):
            total = int(hist.sum())
            if total == 0:
                out[name] = None
                continue
            b = int(np.searchsorted(np.cumsum(hist), (total + 1) // 2))
            out[name] = (b + 0.5) * SPLIT_BIN_NS / 1e3
        return out

    def fields(self, start: int, stop: int) -> dict[str, np.ndarray]:
        """The Result's fields of buffered ticks [start, stop) (copies), with the
        per-tick timings ``tick_ns`` and ``supervisor_ns``."""
        a, b = start - self.offset, stop - self.offset
        rows = self.rows[a:b]
        K = b - a

        def col(name: str) -> np.ndarray:
            return rows[:, self._slices[name]].copy()

        ref = self.reference
        out = {
            "t": (self.t0 + self.dt * np.arange(start, stop)) - self.t0,
            "theta": col("theta"),
            "dtheta": col("dtheta"),
        }
        if ref is not None:
            out["theta_d"] = _take(ref, "theta", start, stop)
        out.update({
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
            "status": self.status[a:b].copy(),
            "safety_state": self.safety[a:b].copy(),
        })
        if self.estimate:
            x_hat = col("theta_hat")
            out["theta_hat"], out["dtheta_hat"] = x_hat[:, :self.n], x_hat[:, self.n:]
        if self.guides:
            out["guides"] = col("guides").reshape(K, self.guides, 3)
        if self.end_effector:
            out["ee"] = col("ee")
            ee_d = getattr(ref, "ee", None)
            out["ee_d"] = (_take(ref, "ee", start, stop) if ee_d is not None
                           else np.full((K, 3), np.nan))
        for name in self.extras:
            out[name] = col(name)
        out["tick_ns"] = self.tick_ns[a:b].copy()
        out["supervisor_ns"] = self.supervisor_ns[a:b].copy()
        return out


def _take(reference: Any, name: str, start: int, stop: int) -> np.ndarray:
    """Ticks [start, stop) of a reference field (a cyclic one's rows repeat)."""
    if hasattr(reference, "take"):
        return np.asarray(reference.take(name, start, stop), dtype=float)
    return np.array(getattr(reference, name)[start:stop], dtype=float)
