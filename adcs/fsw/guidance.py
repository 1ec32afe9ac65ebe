"""Target stage of the flight software: the target attitude q_ti in force at each frame.

This version follows a schedule of target attitudes (scenario ``targets``); before the first
row takes effect the target is the initial attitude (the spacecraft holds where it starts).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from adcs.batching import batched, shared
from adcs.channels import ChannelSpec
from adcs.schedule import schedule_index


class TargetSchedule(NamedTuple):
    times: np.ndarray  # (K,) s, ascending, shared by the batch
    q_ti: np.ndarray  # (N, K, 4) target quaternions


class TargetRecord(NamedTuple):
    q_ti: np.ndarray


TARGET_CHANNELS = (ChannelSpec("q_ti", (4,), "1", "inertial->target", "target attitude in force"),)


def targets_from_config(targets, q_initial, n_members: int) -> TargetSchedule:
    """From the validated ``targets`` rows; an empty schedule holds ``q_initial`` for ever."""
    if not targets:
        return TargetSchedule(shared([np.inf]), batched(np.asarray(q_initial)[None], n_members))
    q = np.array([t.attitude.as_quaternion() for t in targets])
    return TargetSchedule(shared([t.time_s for t in targets]), batched(q, n_members))


@njit(cache=True, inline="always")
def target_into(schedule, b, t_s, index, q_hold, q_ti):
    """Write the target in force at t_s into q_ti; returns the advanced schedule index."""
    index = schedule_index(schedule.times, t_s, index)
    for r in range(4):
        q_ti[r] = q_hold[r] if index < 0 else schedule.q_ti[b, index, r]
    return index
