"""Writing several Matplotlib figures at once: one draw each, shared over processes.

Where a run's figures spend their time (``benchmarks/bench_demo.py`` measures it, the
CHANGELOG quotes it): in Matplotlib's drawing, mostly the ticks and texts, then the PNG
encoder (about a sixth), not in the data. The constrained layout measured every tick
label and title twice before the drawing measured them again (the figures now use
:mod:`~mbcdr_pin.viz.fixed_layout`), and ``savefig`` draws a figure twice, once with
drawing disabled to run the layout and once for real.

* :func:`save_png` draws a figure once, layout included, and encodes the canvas: the
  same pixels as ``savefig`` (a test compares them) for one draw fewer.
* :func:`fork_map` calls independent functions in several processes forked from this
  one, this one included, each taking the next function from a shared counter (longest
  first balances them). Forked workers inherit the figures' data, so nothing is pickled
  but the results. Where ``fork`` is not available or this process runs other threads
  (forking those is unsafe), and on one CPU, the functions run here, one after the other.
* :class:`WarmWorkers` forks its workers before the work is known: they import what
  the work needs (Matplotlib) while this process does something else (``mbcdr run``
  simulates on one CPU and leaves the other idle), then build the functions from a
  description of the work sent later (paths, not data) and share them as above. This
  process draws nothing unless a worker died.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import sys
import threading
import traceback
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Generic, TypeVar

__all__ = ["Pending", "WarmWorkers", "available_cpus", "figures_written", "fork_map",
           "fork_start", "save_png"]

T = TypeVar("T")

#: the PNG files' zlib compression level (:func:`save_png`)
PNG_LEVEL = 3


def save_png(fig: Any, path: str | Path, dpi: float) -> None:
    """Write ``fig`` as a PNG at ``dpi`` with one draw (``savefig`` draws twice): the
    pixels of ``savefig``, compressed at :data:`PNG_LEVEL`."""
    import matplotlib.image
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig.set_dpi(dpi)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()                    # runs the layout engine, then draws
    # zlib level 3, not Pillow's 6: the same pixels, a quarter less time to encode and
    # files about 14 % larger
    matplotlib.image.imsave(path, canvas.buffer_rgba(), format="png", origin="upper",
                            dpi=dpi, pil_kwargs={"compress_level": PNG_LEVEL})


def figures_written(answers: Sequence[Path | str], order: Sequence[int]) -> list[Path]:
    """The files among the answers of :func:`~mbcdr_pin.viz.plots.figure_jobs`'
    functions, in the order of :func:`~mbcdr_pin.viz.plots.write_figures` (``order``:
    each answer's place); a skipped figure (a string, why) is a warning."""
    written: list[Path] = []
    for _, answer in sorted(zip(order, answers, strict=True), key=lambda oa: oa[0]):
        if isinstance(answer, Path):
            written.append(answer)
        else:
            warnings.warn(answer, stacklevel=3)
    return written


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
        ctx = _fork_context()
        self._counter = ctx.Value("i", 0)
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


def _fork_context() -> Any:
    """The ``fork`` context, with our output buffers flushed (a child must not write
    them again)."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (AttributeError, OSError, ValueError):
            pass
    return mp.get_context("fork")


def _answer(funcs: Sequence[Callable[[], Any]], counter: Any, send: Any) -> None:
    """Call the next function until none is left, each answer sent back."""
    for i in _claims(counter, len(funcs)):
        ok, value = _call(funcs[i])
        try:
            send.send((i, (ok, value)))
        except Exception:  # noqa: BLE001 - an exception that does not pickle
            send.send((i, (False, RuntimeError(
                f"figure worker: {value!r}\n{traceback.format_exc()}"))))


def _worker(funcs: Sequence[Callable[[], Any]], counter: Any, send: Any) -> None:
    """A forked worker: the next function until none is left; each answer sent back.
    Ctrl-C ends it quietly (the parent reports the interruption)."""
    try:
        _answer(funcs, counter, send)
    except KeyboardInterrupt:
        sys.exit(130)
    finally:
        send.close()


class WarmWorkers:
    """Workers forked now, warmed up while this process goes on, given their work later
    (module docs).

    Args:
        warm: ``"module:function"`` called in each worker at once (imports).
        build: ``"module:function"`` that turns the job passed to :meth:`submit` into
            ``(funcs, order)``: the functions, longest first, and any extra data for the
            caller (the same in every process).
        workers: processes (default: the CPUs available). None are forked on one CPU,
            where ``fork`` is unsafe or unavailable: :meth:`wait` then builds and calls
            the functions here.
    """

    def __init__(self, warm: str, build: str, workers: int | None = None) -> None:
        self._build = build
        self._job: Any = None
        self._procs: list[Any] = []
        self._jobs: list[Any] = []
        self._conns: list[Any] = []
        workers = available_cpus() if workers is None else int(workers)
        if workers <= 1 or not _can_fork():
            return
        ctx = _fork_context()
        self._counter = ctx.Value("i", 0)
        ends = []                                # the workers' ends of their pipes
        for _ in range(workers):
            job_recv, job_send = ctx.Pipe(duplex=False)
            recv, send = ctx.Pipe(duplex=False)
            ends.append((job_recv, send))
            self._jobs.append(job_send)
            self._conns.append(recv)
        # one process imports, then forks the others (they share its imports)
        proc = ctx.Process(target=_warm_worker,
                           args=(warm, build, self._counter, ends, self._jobs + self._conns),
                           daemon=True)
        proc.start()
        for job_recv, send in ends:
            job_recv.close()
            send.close()
        self._procs.append(proc)

    def submit(self, job: Any) -> WarmWorkers:
        """Hand the workers their job (it must pickle); :meth:`wait` collects it."""
        self._job = job
        for conn in self._jobs:
            try:
                conn.send(job)
            except OSError:                      # a worker that died: wait() covers it
                pass
            conn.close()
        self._jobs = []
        return self

    def wait(self) -> tuple[list[Any], Any]:
        """The functions' results in their order and the build's extra data. An
        exception raised by a function is raised here (the first in order); what no
        worker answered is built and called here."""
        answers: dict[int, tuple[bool, Any]] = {}
        extra: Any = None
        count: int | None = None
        for recv in self._conns:
            try:
                while True:
                    i, answer = recv.recv()
                    if i < 0:
                        count, extra = answer
                    else:
                        answers[i] = answer
            except EOFError:
                pass
            recv.close()
        for proc in self._procs:
            proc.join()
        self._procs, self._conns = [], []
        if count is None or len(answers) < count:
            funcs, extra = _resolve(self._build)(self._job)
            answers = {i: answers[i] if i in answers else _call(f)
                       for i, f in enumerate(funcs)}
            count = len(funcs)
        out = []
        for i in range(count):
            ok, value = answers[i]
            if not ok:
                raise value
            out.append(value)
        return out, extra

    def close(self) -> None:
        """Dismiss the workers without work (they exit)."""
        for conn in self._jobs:
            conn.close()
        self._jobs = []
        for recv in self._conns:
            recv.close()
        for proc in self._procs:
            proc.join()
        self._procs, self._conns = [], []


def _resolve(name: str) -> Callable[..., Any]:
    import importlib

    module, _, attr = name.partition(":")
    return getattr(importlib.import_module(module), attr)


def _warm_worker(warm: str, build: str, counter: Any, ends: list[tuple[Any, Any]],
                 parents: list[Any]) -> None:
    """The first warm worker: ``warm()``, then a fork for each other worker (they share
    what it imported), then its own share of the job (:func:`_serve`); it reaps the
    others before it ends. Ctrl-C ends them quietly (the parent reports it).

    ``parents``: the parent's ends of the pipes, closed here first (a job pipe whose
    writing end a worker holds would never tell it that it was dismissed)."""
    for conn in parents:
        conn.close()
    try:
        try:
            _resolve(warm)()
        except Exception:  # noqa: BLE001 - the parent builds and raises it itself
            return
        children = []
        for i in range(1, len(ends)):
            pid = os.fork()
            if pid == 0:                         # the i-th worker
                code = 130
                try:
                    for j, (job_recv, send) in enumerate(ends):
                        if j != i:
                            job_recv.close()
                            send.close()
                    code = _serve(build, counter, *ends[i])
                finally:
                    os._exit(code)
            children.append(pid)
            job_recv, send = ends[i]
            job_recv.close()
            send.close()
        code = _serve(build, counter, *ends[0])
        for pid in children:
            os.waitpid(pid, 0)
    except KeyboardInterrupt:
        code = 130
    if code:
        sys.exit(code)


def _serve(build: str, counter: Any, job_recv: Any, send: Any) -> int:
    """A warm worker's job: receive it, build the functions, call the next one until none
    is left, each answer sent back (index -1 carries the count and the build's extra).
    Returns the exit status (130 after Ctrl-C)."""
    try:
        try:
            job = job_recv.recv()
        except EOFError:                         # dismissed
            return 0
        try:
            funcs, extra = _resolve(build)(job)
        except Exception:  # noqa: BLE001 - the parent builds and raises it itself
            return 0
        send.send((-1, (len(funcs), extra)))
        _answer(funcs, counter, send)
        return 0
    except KeyboardInterrupt:
        return 130
    finally:
        send.close()
        job_recv.close()
