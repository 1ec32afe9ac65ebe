"""Piecewise-constant schedules (targets, open-loop commands, external torques): which row is
in force at time t. Rows take effect at their time and hold until the next row."""

from __future__ import annotations

from numba import njit

from adcs.core.loader import FieldError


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
    for j in range(1, len(times)):
        if times[j] <= times[j - 1]:
            raise FieldError((j, "time_s"), f"time_s={times[j]:g} is not after the previous row's {times[j - 1]:g}: "
                                            "rows must be in strictly ascending time_s order")
    return rows
