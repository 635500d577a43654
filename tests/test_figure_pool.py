"""Writing figures with one draw each, over forked processes (mbcdr_pin/viz/figure_pool.py).

The figures must not change: one draw gives savefig's pixels, and the files written by
several processes are the bytes written by one. The pool must return every result in
order, raise what a function raised, and redo what a dead worker left.
"""

from __future__ import annotations

import io
import os
import threading
import time

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from viz_fixtures import fabricate_result  # noqa: E402

from mbcdr_pin.viz import plots  # noqa: E402
from mbcdr_pin.viz.figure_pool import fork_map, save_png  # noqa: E402
from mbcdr_pin.viz.plots import write_figures  # noqa: E402

FORK = "fork" in __import__("multiprocessing").get_all_start_methods()


@pytest.fixture(scope="module")
def result3():
    return fabricate_result(duration=3.0)


def test_one_draw_gives_savefigs_pixels(result3, tmp_path):
    import matplotlib.image as mpimg

    for make in (plots.fig_tensions, plots.fig_torques, plots.fig_end_effector_path):
        buf = io.BytesIO()
        make(result3).savefig(buf, dpi=plots.DPI, format="png")
        buf.seek(0)
        path = tmp_path / f"{make.__name__}.png"
        save_png(make(result3), path, plots.DPI)
        np.testing.assert_array_equal(mpimg.imread(path), mpimg.imread(buf, format="png"))


@pytest.mark.skipif(not FORK, reason="fork is not available here")
def test_parallel_figures_are_the_serial_bytes(result3, tmp_path):
    serial = write_figures(result3, tmp_path / "one", workers=1)
    parallel = write_figures(result3, tmp_path / "two", workers=2)
    assert [p.name for p in parallel] == [p.name for p in serial]
    for a, b in zip(serial, parallel, strict=True):
        assert a.read_bytes() == b.read_bytes(), a.name


def _pid_after(i: int, pause: float = 0.0):
    def f():
        time.sleep(pause)
        return i, os.getpid()
    return f


def test_fork_map_keeps_order_and_uses_the_workers():
    funcs = [_pid_after(i, 0.05) for i in range(12)]
    assert fork_map(funcs, workers=1) == [(i, os.getpid()) for i in range(12)]
    out = fork_map(funcs, workers=3)
    assert [i for i, _ in out] == list(range(12))
    if FORK and threading.active_count() == 1:
        assert len({pid for _, pid in out}) == 3          # here and in two children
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
