"""Shared by the benchmarks: the best wall time of repeated calls."""

from __future__ import annotations

import time


def best_of(repeat: int, fn) -> float:
    """Shortest wall time (s) of ``repeat`` calls of fn()."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)
