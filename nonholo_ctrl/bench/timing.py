"""Timing helper of the benchmarks: the best of several repeats (the least disturbed by the rest of the machine)."""

from __future__ import annotations

import time
from collections.abc import Callable


def best_time(fn: Callable[[], object], repeats: int) -> float:
    """The shortest wall time of ``repeats`` calls of ``fn``.

    Parameters
    ----------
    fn : callable
        What to time (no arguments).
    repeats : int
        How many calls.

    Returns
    -------
    float
        Seconds.
    """
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best
