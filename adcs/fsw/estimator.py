"""Attitude estimation stage of the flight software: what the controller believes.

``estimator: truth`` (the only estimator of this version) passes the true attitude and rate
through unchanged: the flight software's belief is the plant state (adcs.dynamics). The EKF
of the flight-software issue replaces it behind the same interface: it writes q_bi_est and
omega_b_est from the sensors' outputs only.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from adcs.channels import ChannelSpec

ESTIMATOR_TRUTH = 0
ESTIMATORS = {"truth": ESTIMATOR_TRUTH}


class EstimatorParams(NamedTuple):
    kind: int  # ESTIMATOR_TRUTH


class EstimateRecord(NamedTuple):
    q_bi_est: np.ndarray
    omega_b_est: np.ndarray


ESTIMATE_CHANNELS = (
    ChannelSpec("q_bi_est", (4,), "1", "inertial->body", "estimated attitude quaternion the controller uses"),
    ChannelSpec("omega_b_est", (3,), "rad/s", "body", "estimated body rate the controller uses"),
)


def estimator_from_config(flight_software) -> EstimatorParams:
    """From the validated ``flight_software`` section (its ``estimator`` name)."""
    return EstimatorParams(kind=ESTIMATORS[flight_software.estimator])


@njit(cache=True, inline="always")
def estimate_into(params, x, q_bi_est, omega_b_est):
    """Write the belief of this frame from the plant state x = [omega_b, q_bi, Omega] (truth)."""
    for r in range(3):
        omega_b_est[r] = x[r]
    for r in range(4):
        q_bi_est[r] = x[3 + r]
