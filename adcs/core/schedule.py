"""Piecewise-constant schedules (targets, open-loop commands, external torques): which row is
in force at time t. Rows take effect at their time and hold until the next row."""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def schedule_index(times, t, index):
    """Advance ``index`` to the last entry with times[index] <= t (-1 before the first); a
    schedule read forward in time costs O(1) per call."""
    while index + 1 < times.shape[0] and times[index + 1] <= t + 1e-9:
        index += 1
    return index


def strictly_ascending(rows):
    """Schedule rows (each with ``time_s``) unchanged, or ValueError if their times do not strictly
    ascend (the check every schedule of a scenario shares)."""
    times = [r.time_s for r in rows or []]
    if any(b <= a for a, b in zip(times, times[1:])):
        raise ValueError(f"rows must be in strictly ascending time_s order, got {times}")
    return rows
