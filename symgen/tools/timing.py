"""Timing of repeated calls for the benchmarks and the cost report."""

from __future__ import annotations

import math
import statistics
import time


def median_time(fn, repeats):
    """(median, minimum) wall time of fn() over `repeats` calls (time.perf_counter)."""
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), min(ts)


def timed(fn, t_guess, repeats, min_total=0.02, cap=25):
    """Median and minimum of at least `repeats` calls, more for short calls
    (about min_total seconds in all, at most cap): (median, min, repeats)."""
    reps = int(max(repeats, min(cap, math.ceil(min_total / max(t_guess, 1e-9)))))
    med, mn = median_time(fn, reps)
    return med, mn, reps
