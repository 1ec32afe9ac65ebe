"""A toy horizon sensor, added to the frame loop the way docs/design.md says a sensor is added:
this module (config, parameters, record and channels, a measure kernel) and one row of a stage
table (tests/test_stage_table.py); its scenario-schema entry is left out (the test builds its
parameters directly).

It measures the nadir direction in body axes, n_b = -C_bi r_i / |r_i| (adcs.core.attitude,
C_bi = C(q_bi)), with independent Gaussian noise of ``noise_std`` per axis (its own noise
stream, adcs.core.noise); no output without an orbit (r_i zero).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from adcs.core.batching import batched
from adcs.core.channels import ChannelSpec
from adcs.core.loader import ConfigModel
from adcs.core.noise import normal

STREAM = 9001  # noise stream of the toy sensor (adcs.core.noise)


class HorizonSensorConfig(ConfigModel):
    noise_std: float = 0.0  # per axis of the unit vector


class HorizonSensorParams(NamedTuple):
    enabled: np.ndarray  # (N,) 1.0 where fitted
    noise_std: np.ndarray  # (N,)


class HorizonSensorRecord(NamedTuple):
    nadir_b_meas: np.ndarray
    hs_valid: np.ndarray


HORIZON_SENSOR_CHANNELS = (
    ChannelSpec("nadir_b_meas", (3,), "1", "body", "measured nadir direction; 0 when no output"),
    ChannelSpec("hs_valid", (), "1", "-", "1: output this frame"),
)


def horizon_sensor_from_config(cfg: HorizonSensorConfig | None, n_members: int) -> HorizonSensorParams:
    c = cfg if cfg is not None else HorizonSensorConfig()
    return HorizonSensorParams(enabled=np.full(n_members, float(cfg is not None)),
                               noise_std=batched(np.float64(c.noise_std), n_members))


@njit(cache=True, inline="always")
def horizon_sensor_measure_into(params, b, k, j, key, q_bi, r_i, record):
    """n_b = -C_bi r_i / |r_i| + noise (module docstring) into row j."""
    r = math.sqrt(r_i[0] * r_i[0] + r_i[1] * r_i[1] + r_i[2] * r_i[2])
    if r == 0.0:
        return
    e1, e2, e3, eta = q_bi[0], q_bi[1], q_bi[2], q_bi[3]
    d = eta * eta - (e1 * e1 + e2 * e2 + e3 * e3)
    c = ((d + 2.0 * e1 * e1, 2.0 * (e1 * e2 + eta * e3), 2.0 * (e1 * e3 - eta * e2)),
         (2.0 * (e2 * e1 - eta * e3), d + 2.0 * e2 * e2, 2.0 * (e2 * e3 + eta * e1)),
         (2.0 * (e3 * e1 + eta * e2), 2.0 * (e3 * e2 - eta * e1), d + 2.0 * e3 * e3))
    for i in range(3):
        n_i = -(c[i][0] * r_i[0] + c[i][1] * r_i[1] + c[i][2] * r_i[2]) / r
        record.nadir_b_meas[b, j, i] = n_i + params.noise_std[b] * normal(key, STREAM, 3 * k + i)
    record.hs_valid[b, j] = 1.0
