r"""The faults of a run and its safety supervisor's record, read once for the views.

A run with injected faults (:mod:`mbcdr_pin.sim.faults`) or with the supervisor
(:mod:`mbcdr_pin.safety`) leaves in its :class:`~mbcdr_pin.sim.result.Result`:

* ``meta.faults``: one dict per fault, ``{"kind", "t_s", "cable", "cable_index",
  "size", "injected_s"}`` (``injected_s`` None: never applied, e.g. after the run's end);
* ``meta.safety``: ``{"events", "trip_time_s", "stop_time_s", "final_state",
  "diagnosis", ...}``;
* ``arrays["safety_state"]`` (K,): the supervisor's state per tick, codes indexing
  :data:`mbcdr_pin.safety.states.STATES`.

:func:`fault_marks` reads them into one :class:`FaultMarks`. Every key is optional: a
Result without them (the supervisor off, or saved before it existed) gives empty marks,
and the playback (:mod:`~mbcdr_pin.viz.scene`, :mod:`~mbcdr_pin.viz.static_html`) and the
figures (:mod:`~mbcdr_pin.viz.plots`) draw as they did. Times are on the Result's time
axis ``t`` [s].

The *fault window* of the figures runs from the first applied fault to the supervisor's
stop (the limb at rest), or to the end of the run when it never stopped.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..safety.states import STATES
from ..sim.result import Result
from ..sim.run_meta import RunMeta
from ..variants import FAULTS

__all__ = ["FaultMark", "FaultMarks", "fault_marks", "since"]



def _size_format(kind: str) -> str | None:
    """How a fault's size reads in a label (its declaration's ``size_format``,
    :data:`~mbcdr_pin.variants.FAULTS`); None for a kind without a size, or unknown."""
    if kind not in FAULTS:
        return None
    spec = FAULTS.get(kind)
    return spec.size_format if spec.size is not None else None


@dataclass(frozen=True)
class FaultMark:
    """One applied fault: its kind, the time it was applied [s], its cable (name and
    index; None for the e-stop and overspeed) and size (None when it has none)."""

    kind: str
    t: float
    cable: str | None = None
    cable_index: int | None = None
    size: float | None = None

    @property
    def label(self) -> str:
        """For example ``"cable-break of heel at 1.205 s"``."""
        where = f" of {self.cable}" if self.cable else ""
        fmt = _size_format(self.kind)
        size = f" ({fmt.format(self.size)})" if fmt and self.size is not None else ""
        return f"{self.kind}{where}{size} at {self.t:.3f} s"


@dataclass(frozen=True)
class FaultMarks:
    """What the views mark: the applied faults, the supervisor's trip and stop, and its
    states over time.

    Attributes:
        faults: the applied faults, in time order.
        trip_s: the supervisor's trip time [s] (None: it never tripped, or was off).
        trip_reason: the trip's monitor and source, e.g. ``"tension, heel"`` ("" if none).
        stop_s: the time the limb came to rest after the trip [s] (None: never).
        diagnosis: the fault class the supervisor blamed, e.g. ``"motor-loss of heel"``
            ("" if none).
        states: ``(time [s], state)`` at the start of the record and at each change.
    """

    faults: tuple[FaultMark, ...] = ()
    trip_s: float | None = None
    trip_reason: str = ""
    stop_s: float | None = None
    states: tuple[tuple[float, str], ...] = ()
    diagnosis: str = ""

    @property
    def empty(self) -> bool:
        """Nothing to mark: no fault applied and no supervisor record."""
        return not self.faults and self.trip_s is None and not self.states

    def window(self, t_end: float) -> tuple[float, float] | None:
        """The fault window [s]: the first fault to the stop, or to ``t_end`` [s] (the
        run's end) when the supervisor did not stop; None without a fault."""
        if not self.faults:
            return None
        start = self.faults[0].t
        stop = self.stop_s if self.stop_s is not None else t_end
        return start, max(start, float(stop))

    def lines(self) -> list[str]:
        """The marks as lines of text: the faults, the trip, the state changes."""
        out = [f"fault: {f.label}" for f in self.faults]
        if self.trip_s is not None:
            why = f" ({self.trip_reason})" if self.trip_reason else ""
            out.append(f"supervisor trip at {self.trip_s:.3f} s{why}"
                       + (f"; diagnosis: {self.diagnosis}" if self.diagnosis else ""))
        if self.states:
            out.append("supervisor states: " + " \u2192 ".join(
                f"{state} since {since(t)}" for t, state in self.states))
        return out


def since(t: float) -> str:
    """A state's start time for a reader: ``0 s``, ``1.207 s`` (millisecond steps)."""
    text = f"{t:.3f}".rstrip("0").rstrip(".")
    return f"{'0' if text in ('', '-0') else text} s"


def _number(value: Any) -> float | None:
    try:
        x = float(value)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _faults(meta: RunMeta) -> tuple[FaultMark, ...]:
    out = []
    for f in meta.faults:
        if not isinstance(f, Mapping):
            continue
        t = _number(f.get("injected_s"))
        if t is None:  # never applied
            continue
        index = f.get("cable_index")
        out.append(FaultMark(kind=str(f.get("kind") or "fault"), t=t,
                             cable=str(f["cable"]) if f.get("cable") is not None else None,
                             cable_index=int(index) if isinstance(index, (int, np.integer))
                             else None, size=_number(f.get("size"))))
    return tuple(sorted(out, key=lambda m: m.t))


def _state_name(code: int) -> str:
    return STATES[code] if 0 <= code < len(STATES) else f"state {code}"


def _states(result: Result, safety: Mapping[str, Any]) -> tuple[tuple[float, str], ...]:
    """The state changes, from the per-tick array, else from the supervisor's events
    (none without ``meta.safety``: the array is recorded, all zeros, with the
    supervisor off too)."""
    if not safety:
        return ()
    t = np.asarray(result.arrays.get("t", np.zeros(0)), dtype=float)
    codes = result.arrays.get("safety_state")
    if codes is not None and t.size and np.shape(codes) == t.shape:
        codes = np.asarray(codes).astype(int)
        change = np.r_[0, np.flatnonzero(np.diff(codes)) + 1]
        return tuple((float(t[k]), _state_name(int(codes[k]))) for k in change)
    events = safety.get("events")
    if not isinstance(events, list):
        return ()
    out = [(float(t[0]) if t.size else 0.0, "running")]
    for e in sorted((e for e in events if isinstance(e, dict)),
                    key=lambda e: _number(e.get("t")) or 0.0):
        time, state = _number(e.get("t")), e.get("state")
        if time is not None and isinstance(state, str) and state != out[-1][1]:
            out.append((time, state))
    return tuple(out)


def fault_marks(result: Result, *, states: bool = True) -> FaultMarks:
    """The marks of ``result`` (module docs); empty for a Result without faults and
    without the supervisor.

    Args:
        result: the Result.
        states: read the supervisor's states too (the figures, which show none, skip
            them).
    """
    meta = result.meta
    safety: Mapping[str, Any] = meta.safety if isinstance(meta.safety, Mapping) else {}
    trip = _number(safety.get("trip_time_s"))
    reason = ""
    if trip is not None:
        events = safety.get("events")
        for e in events if isinstance(events, list) else []:
            if isinstance(e, dict) and e.get("state") == "protective_stop" \
                    and _number(e.get("t")) == trip:
                reason = ", ".join(str(e[k]) for k in ("kind", "source") if e.get(k))
                break
    d = safety.get("diagnosis")
    diagnosis = "" if not isinstance(d, Mapping) or not d.get("kind") else \
        str(d["kind"]) + (f" of {d['cable']}" if d.get("cable") else "")
    return FaultMarks(faults=_faults(meta), trip_s=trip, trip_reason=reason,
                      stop_s=_number(safety.get("stop_time_s")),
                      states=_states(result, safety) if states else (), diagnosis=diagnosis)
