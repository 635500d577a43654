"""Writing figures with one draw each, over forked processes (mbcdr_pin/viz/figure_pool.py).

The figures must not change: one draw gives savefig's pixels, and the files written by
several processes are the bytes written by one. The pool must return every result in
order, raise what a function raised, and redo what a dead worker left.
"""

from __future__ import annotations

import io
import multiprocessing as mp
import os
import threading

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from viz_fixtures import fabricate_result  # noqa: E402

from mbcdr_pin.viz import plots  # noqa: E402
from mbcdr_pin.viz.figure_pool import (  # noqa: E402
    WarmWorkers,
    figures_written,
    fork_map,
    save_png,
)
from mbcdr_pin.viz.plots import write_figures  # noqa: E402

FORK = "fork" in __import__("multiprocessing").get_all_start_methods()


@pytest.fixture(scope="module")
def result3():
    return fabricate_result(duration=3.0)


@pytest.mark.slow
def test_one_draw_gives_savefigs_pixels(result3, tmp_path):
    import matplotlib.image as mpimg

    for make in (plots.fig_tensions, plots.fig_torques, plots.fig_end_effector_path):
        buf = io.BytesIO()
        make(result3).savefig(buf, dpi=plots.DPI, format="png")
        buf.seek(0)
        path = tmp_path / f"{make.__name__}.png"
        save_png(make(result3), path, plots.DPI)
        np.testing.assert_array_equal(mpimg.imread(path), mpimg.imread(buf, format="png"))


@pytest.mark.slow
@pytest.mark.skipif(not FORK, reason="fork is not available here")
def test_parallel_figures_are_the_serial_bytes(result3, tmp_path):
    serial = write_figures(result3, tmp_path / "one", workers=1)
    parallel = write_figures(result3, tmp_path / "two", workers=2)
    assert [p.name for p in parallel] == [p.name for p in serial]
    for a, b in zip(serial, parallel, strict=True):
        assert a.read_bytes() == b.read_bytes(), a.name


#: [s] a handshake that is not met by then fails the test (a broken barrier) instead of
#: hanging it
HANDSHAKE_TIMEOUT = 60.0


def _handshake(parties: int):
    """A barrier that releases only when ``parties`` processes each hold a job. Forked
    workers inherit it; a process holds one job at a time, so passing it shows that
    ``parties`` distinct processes took work. None for one party (nothing to wait for)."""
    return mp.get_context("fork").Barrier(parties) if parties > 1 else None


def _pid_after(i: int, barrier=None):
    def f():
        if barrier is not None:
            barrier.wait(HANDSHAKE_TIMEOUT)     # BrokenBarrierError if never met
        return i, os.getpid()
    return f


def test_fork_map_keeps_order_and_uses_the_workers():
    assert fork_map([_pid_after(i) for i in range(12)], workers=1) == \
        [(i, os.getpid()) for i in range(12)]
    forks = FORK and threading.active_count() == 1   # else fork_map runs them all here
    barrier = _handshake(3 if forks else 1)
    out = fork_map([_pid_after(i, barrier) for i in range(12)], workers=3)  # 4 rounds of 3
    assert [i for i, _ in out] == list(range(12))
    if forks:
        pids = {pid for _, pid in out}
        assert len(pids) == 3 and os.getpid() in pids      # here and in two children
        assert not barrier.broken
    assert fork_map([], workers=4) == []


def test_fork_map_raises_what_a_function_raised():
    def bad():
        raise ValueError("figure 2 is broken")

    funcs = [lambda: 1, lambda: 2, bad, lambda: 4]
    for workers in (1, 2):
        with pytest.raises(ValueError, match="figure 2 is broken"):
            fork_map(funcs, workers=workers)


@pytest.mark.skipif(not FORK, reason="fork is not available here")
def test_fork_map_redoes_what_a_dead_worker_left():
    parent = os.getpid()

    def dies_in_a_child(i: int):
        def f():
            if os.getpid() != parent:
                os._exit(3)                     # a worker killed mid-figure
            return i
        return f

    assert fork_map([dies_in_a_child(i) for i in range(6)], workers=2) == list(range(6))


def test_fork_map_runs_here_when_other_threads_run():
    stop = threading.Event()
    t = threading.Thread(target=stop.wait, daemon=True)
    t.start()
    try:
        out = fork_map([_pid_after(i) for i in range(4)], workers=2)
    finally:
        stop.set()
        t.join()
    assert {pid for _, pid in out} == {os.getpid()}


# ----------------------------------------------------------------------------------------
# Warm workers: forked before the work is known, given it later by description
# ----------------------------------------------------------------------------------------
WARMED: list[int] = []
#: the handshake of the warm workers' jobs (:func:`_handshake`), set before they fork
BARRIER: list = []


def _warm() -> None:
    WARMED.append(os.getpid())


def _build(job):
    """job = (count, parent pid, die): functions that return (i, pid, warmed here)."""
    count, parent, die = job

    def f(i):
        def g():
            if die and os.getpid() != parent:
                os._exit(3)                     # a worker killed mid-job
            if BARRIER and os.getpid() != parent:
                BARRIER[0].wait(HANDSHAKE_TIMEOUT)    # every worker holds a job
            return i, os.getpid(), bool(WARMED)        # the warm-up ran before, here
        return g
    return [f(i) for i in range(count)], ("extra", count)


@pytest.fixture()
def handshake():
    """Install a barrier of ``parties`` for the warm workers' jobs (before they fork)."""
    def install(parties: int):
        BARRIER[:] = [b] if (b := _handshake(parties)) is not None else []
        return b
    yield install
    BARRIER.clear()


@pytest.mark.skipif(not FORK, reason="fork is not available here")
def test_warm_workers_warm_then_share_the_job(handshake):
    forks = threading.active_count() == 1   # else forking is unsafe: it runs here
    barrier = handshake(2 if forks else 1)
    pool = WarmWorkers("test_figure_pool:_warm", "test_figure_pool:_build", workers=2)
    out, extra = pool.submit((10, os.getpid(), False)).wait()   # 5 rounds of 2
    assert extra == ("extra", 10)
    assert [i for i, _, _ in out] == list(range(10))
    pids = {pid for _, pid, _ in out}
    if not forks:
        assert pids == {os.getpid()}
        return
    assert os.getpid() not in pids and len(pids) == 2   # two workers, not this process
    assert not barrier.broken
    assert all(warmed for _, _, warmed in out)           # each ran after the warm-up
    assert not WARMED                                    # which happened in a worker


def test_warm_workers_without_fork_build_and_call_here():
    pool = WarmWorkers("test_figure_pool:_warm", "test_figure_pool:_build", workers=1)
    out, extra = pool.submit((3, os.getpid(), False)).wait()
    assert [(i, pid) for i, pid, _ in out] == [(i, os.getpid()) for i in range(3)]
    assert extra == ("extra", 3)


@pytest.mark.skipif(not FORK, reason="fork is not available here")
def test_warm_workers_redo_what_dead_workers_left_and_can_be_dismissed():
    pool = WarmWorkers("test_figure_pool:_warm", "test_figure_pool:_build", workers=2)
    out, _ = pool.submit((5, os.getpid(), True)).wait()
    assert [(i, pid) for i, pid, _ in out] == [(i, os.getpid()) for i in range(5)]
    pool = WarmWorkers("test_figure_pool:_warm", "test_figure_pool:_build", workers=2)
    procs = list(pool._procs)
    pool.close()                                         # no job: they end
    assert all(not p.is_alive() and p.exitcode == 0 for p in procs)


@pytest.mark.slow
@pytest.mark.skipif(not FORK, reason="fork is not available here")
def test_warm_figure_workers_write_the_serial_bytes(result3, tmp_path):
    """The figures drawn by warm workers from the saved result (mbcdr run's way) are the
    bytes write_figures draws here from the Result."""
    result3.save(tmp_path / "result.h5")
    serial = write_figures(result3, tmp_path / "one", workers=1)
    pool = WarmWorkers("mbcdr_pin.viz.plots:warm_up", "mbcdr_pin.viz.plots:figure_jobs",
                       workers=2)
    warm = figures_written(*pool.submit(
        [(str(tmp_path / "result.h5"), str(tmp_path / "two"), None)]).wait())
    assert [p.name for p in warm] == [p.name for p in serial]
    for a, b in zip(serial, warm, strict=True):
        assert a.read_bytes() == b.read_bytes(), a.name
