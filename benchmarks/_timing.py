"""Shared timing helper for the benchmark scripts (median of repeated calls)."""

from __future__ import annotations

import time
from collections.abc import Callable
from statistics import median


def median_us(fn: Callable[[], object], *, number: int = 2000, repeat: int = 7) -> float:
    """Median over ``repeat`` runs of the mean time of ``number`` calls [us]."""
    fn()
    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter_ns()
        for _ in range(number):
            fn()
        runs.append((time.perf_counter_ns() - t0) / number / 1e3)
    return median(runs)
