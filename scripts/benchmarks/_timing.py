"""Timing helpers shared by the benchmarks: medians over repeats, peak memory."""

from __future__ import annotations

import gc
import resource
import statistics
import time
from typing import Callable


def median_ms(fn: Callable[[], object], *, repeats: int, warmup: int = 1, min_time_s: float = 0.0) -> float:
    """The median wall time of ``fn()`` in milliseconds over ``repeats`` calls, after ``warmup``."""
    for _ in range(warmup):
        fn()
    times = []
    start = time.perf_counter()
    while len(times) < repeats or (time.perf_counter() - start) < min_time_s:
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1e3)
        if len(times) >= 10 * repeats:
            break
    return statistics.median(times)


def peak_rss_mb() -> float:
    """The process's peak resident memory so far, in MB (ru_maxrss is in kB on Linux)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def collect() -> None:
    gc.collect()
