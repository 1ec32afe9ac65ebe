"""Shared by the benchmarks: their command line, and the best wall time of repeated calls."""

from __future__ import annotations

import argparse
import time


def best_of(repeat: int, fn) -> float:
    """Shortest wall time (s) of ``repeat`` calls of fn()."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def batch_arguments(doc: str, batch: int = 200) -> argparse.Namespace:
    """--batch (members of the batch run) and --repeat (timed calls, best kept) of a benchmark."""
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("--batch", type=int, default=batch)
    parser.add_argument("--repeat", type=int, default=3)
    return parser.parse_args()
