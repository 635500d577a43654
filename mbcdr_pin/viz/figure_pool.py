"""Writing several Matplotlib figures at once: one draw each, shared over processes.

Where a run's figures spend their time (``benchmarks/bench_demo.py`` measures it, the
CHANGELOG quotes it): in Matplotlib's drawing, not in the data or the PNG encoder. The
constrained layout measures every tick label and title twice before the drawing measures
them again, and ``savefig`` draws a figure twice, once with drawing disabled to run the
layout and once for real.

* :func:`save_png` draws a figure once, layout included, and encodes the canvas: the
  same pixels as ``savefig`` (a test compares them) for one draw fewer.
* :func:`fork_map` calls independent functions in several processes forked from this
  one, this one included, each taking the next function from a shared counter (longest
  first balances them). Forked workers inherit the figures' data, so nothing is pickled
  but the results. Where ``fork`` is not available or this process runs other threads
  (forking those is unsafe), and on one CPU, the functions run here, one after the other.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import sys
import threading
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Generic, TypeVar

__all__ = ["Pending", "available_cpus", "fork_map", "fork_start", "save_png"]

T = TypeVar("T")


def save_png(fig: Any, path: str | Path, dpi: float) -> None:
    """Write ``fig`` as a PNG at ``dpi`` with one draw (``savefig`` draws twice)."""
    import matplotlib.image
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig.set_dpi(dpi)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()                    # runs the layout engine, then draws
    matplotlib.image.imsave(path, canvas.buffer_rgba(), format="png", origin="upper",
                            dpi=dpi)


def available_cpus() -> int:
    """The CPUs this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not Linux
        return max(1, os.cpu_count() or 1)


def _can_fork() -> bool:
    return "fork" in mp.get_all_start_methods() and threading.active_count() == 1


def fork_map(funcs: Sequence[Callable[[], T]], *, workers: int | None = None) -> list[T]:
    """``[f() for f in funcs]``, shared over ``workers`` processes (this one included).

    Args:
        funcs: independent functions without arguments, longest first; their results
            must pickle.
        workers: processes (default: the CPUs available, at most ``len(funcs)``); 1, or
            a process that cannot fork safely (module docs), calls them here in order.

    Returns:
        The results in the order of ``funcs``. An exception raised by a function is
        raised here (the first one in order); a function whose worker died without an
        answer is called again here.
    """
    return fork_start(funcs, workers=workers).wait()


def fork_start(funcs: Sequence[Callable[[], T]], *,
               workers: int | None = None) -> Pending[T]:
    """:func:`fork_map` started: the workers begin now, while this process goes on;
    :meth:`Pending.wait` takes its share of what is left and returns the results."""
    return Pending(funcs, workers)


class Pending(Generic[T]):
    """Functions being called by forked workers (:func:`fork_start`)."""

    def __init__(self, funcs: Sequence[Callable[[], T]], workers: int | None) -> None:
        self._funcs = list(funcs)
        count = len(self._funcs)
        workers = min(count, available_cpus() if workers is None else int(workers))
        self._procs: list[Any] = []
        self._conns: list[Any] = []
        self._counter: Any = None
        if workers <= 1 or not _can_fork():
            return                               # wait() calls them here, in order
        ctx = mp.get_context("fork")
        self._counter = ctx.Value("i", 0)
        for stream in (sys.stdout, sys.stderr):  # a child must not write our buffer
            try:
                stream.flush()
            except (AttributeError, OSError, ValueError):
                pass
        for _ in range(workers - 1):
            recv, send = ctx.Pipe(duplex=False)
            proc = ctx.Process(target=_worker, args=(self._funcs, self._counter, send),
                               daemon=True)
            proc.start()
            send.close()
            self._procs.append(proc)
            self._conns.append(recv)

    def wait(self) -> list[T]:
        """Call what no worker has taken, collect the workers' answers, and return the
        results in order (module docs of :func:`fork_map`)."""
        funcs = self._funcs
        if self._counter is None:
            return [f() for f in funcs]
        answers: dict[int, tuple[bool, Any]] = {}
        for i in _claims(self._counter, len(funcs)):
            answers[i] = _call(funcs[i])
        for proc, recv in zip(self._procs, self._conns, strict=True):
            try:
                while True:
                    i, answer = recv.recv()
                    answers[i] = answer
            except EOFError:
                pass
            recv.close()
            proc.join()
        self._procs, self._conns = [], []
        out = []
        for i, f in enumerate(funcs):
            ok, value = answers[i] if i in answers else _call(f)   # a worker that died
            if not ok:
                raise value
            out.append(value)
        return out


def _claims(counter: Any, count: int):
    """The indices this process takes, one at a time, until none is left."""
    while True:
        with counter.get_lock():
            i = counter.value
            counter.value = i + 1
        if i >= count:
            return
        yield i


def _call(f: Callable[[], T]) -> tuple[bool, Any]:
    try:
        return True, f()
    except Exception as exc:  # noqa: BLE001 - handed to the caller, raised there
        return False, exc


def _worker(funcs: Sequence[Callable[[], Any]], counter: Any, send: Any) -> None:
    """A forked worker: the next function until none is left; each answer sent back.
    Ctrl-C ends it quietly (the parent reports the interruption)."""
    try:
        for i in _claims(counter, len(funcs)):
            ok, value = _call(funcs[i])
            try:
                send.send((i, (ok, value)))
            except Exception:  # noqa: BLE001 - an exception that does not pickle
                send.send((i, (False, RuntimeError(
                    f"figure worker: {value!r}\n{traceback.format_exc()}"))))
    except KeyboardInterrupt:
        sys.exit(130)
    finally:
        send.close()
