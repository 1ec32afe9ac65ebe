"""Operating modes of the flight software, switched on a schedule (reference sections 1 and 10:
a quiescent determination-only period before active operations; magnetorquers for detumbling
and momentum dumping).

    detumble  the wheels are commanded no torque; the magnetorquers run B-dot
              (adcs.fsw.momentum) with the detumble gain
    passive   determination only: the estimator runs, no wheel torque, no dipole
    active    the estimator, target law and controller run; the magnetorquers run the
              scenario's ``magnetorquer_law`` (dumping, B-dot or none)

The estimator runs in every mode. Before the first row of ``flight_software.modes`` (or
without any) the mode is active. Recorded as the ``mode`` signal (the codes below) and as
``mode_<name>`` events at each switch inside the run.
"""

from __future__ import annotations

from typing import Literal, NamedTuple

import numpy as np
from numba import njit
from pydantic import Field

from adcs.core.batching import shared
from adcs.core.channels import ChannelSpec
from adcs.core.loader import ConfigModel
from adcs.core.schedule import schedule_index

MODE_DETUMBLE = 0
MODE_PASSIVE = 1
MODE_ACTIVE = 2
MODE_NAMES = ("detumble", "passive", "active")

ModeName = Literal["detumble", "passive", "active"]


class ModeRow(ConfigModel):
    """The mode in force from ``time_s`` on."""

    time_s: float = Field(ge=0)
    mode: ModeName


class ModeSchedule(NamedTuple):
    times: np.ndarray  # (K,) s, ascending, shared by the batch
    modes: np.ndarray  # (K,) mode codes (float64, shared)


class ModeRecord(NamedTuple):
    mode: np.ndarray


MODE_CHANNELS = (
    ChannelSpec("mode", (), "1", "-", "flight software mode in force: 0 detumble, 1 passive, 2 active"),
)


def modes_from_config(rows) -> ModeSchedule:
    """From the validated ``flight_software.modes`` rows; none: active throughout."""
    if not rows:
        return ModeSchedule(shared([0.0]), shared([MODE_ACTIVE]))
    return ModeSchedule(shared([r.time_s for r in rows]), shared([MODE_NAMES.index(r.mode) for r in rows]))


@njit(cache=True, inline="always")
def mode_at(modes, t_s, index):
    """(the schedule row in force at t_s, advanced from ``index``; the mode): active before the
    first scheduled mode."""
    index = schedule_index(modes.times, t_s, index)
    return index, MODE_ACTIVE if index < 0 else int(modes.modes[index])
