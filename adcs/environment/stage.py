"""The environment stage of the frame loop: the precomputed timeline as kernel arrays, the
scheduled external torque, and the disturbance torques at a substep from the actual attitude.

The environment (orbit, field, sun, shadow, density; adcs.environment.precompute) does not
depend on the attitude: it is computed once per run on the frame grid and shared by the batch.
At a substep at frame k + frac the kernel interpolates it linearly between grid samples (1 s
grid: position error ~1 m, field direction ~1e-6 rad) and evaluates the four disturbance
torques (adcs.environment.disturbances) from the member's attitude.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from adcs.core.attitude import quat_to_matrix_into
from adcs.core.batching import batched, shared
from adcs.core.channels import ChannelSpec
from adcs.core.schedule import schedule_index
from adcs.core.units import MILLI
from adcs.environment.disturbances import disturbance_torques_into


class EnvironmentArrays(NamedTuple):
    """The timeline on the frame grid, (T, ...), shared by every member. ``on`` False: free
    space (no orbit, no disturbance torques; the arrays are zeros of the right shape)."""

    on: bool
    r_i_m: np.ndarray  # (T, 3)
    v_i_m_s: np.ndarray  # (T, 3)
    b_i_t: np.ndarray  # (T, 3)
    sun_i: np.ndarray  # (T, 3) unit
    sun_distance_m: np.ndarray  # (T,)
    sunlit_fraction: np.ndarray  # (T,)
    rho_kg_m3: np.ndarray  # (T,)


def environment_arrays(timeline, n_samples: int) -> EnvironmentArrays:
    """Kernel arrays of an EnvironmentTimeline, or of free space when ``timeline`` is None."""
    if timeline is None:
        vec, scalar = np.zeros((n_samples, 3)), np.zeros(n_samples)
        return EnvironmentArrays(False, vec, vec.copy(), vec.copy(), vec.copy(), scalar, scalar.copy(), scalar.copy())
    return EnvironmentArrays(
        True, shared(timeline.r_i_m), shared(timeline.v_i_m_s), shared(timeline.b_i_t), shared(timeline.sun_i),
        shared(timeline.sun_distance_m), shared(timeline.sunlit_fraction), shared(timeline.rho_kg_m3),
    )


class ExternalTorque(NamedTuple):
    """Scheduled (test) torque on the body, piecewise constant from each row's time."""

    times: np.ndarray  # (E,) s, ascending
    torque_b: np.ndarray  # (N, E, 3) N m


def external_torque_from_config(rows, n_members: int) -> ExternalTorque:
    """From the validated ``external_torque`` rows (mN m)."""
    if not rows:
        return ExternalTorque(shared([0.0]), batched(np.zeros((1, 3)), n_members))
    return ExternalTorque(
        shared([r.time_s for r in rows]), batched(np.array([r.torque_mn_m for r in rows]) * MILLI, n_members)
    )


class EnvironmentRecord(NamedTuple):
    disturbance_torque_b: np.ndarray
    b_b: np.ndarray


#: recorded only for runs with an environment; adcs.fly.run names the rows of disturbance_torque_b
ENVIRONMENT_CHANNELS = (
    ChannelSpec("disturbance_torque_b", (4, 3), "N m", "body",
                "gravity-gradient, aero, SRP and magnetic torques at the frame start (rows)"),
    ChannelSpec("b_b", (3,), "T", "body", "geomagnetic field in the body frame"),
)


@njit(cache=True, inline="always")
def external_torque_into(schedule, b, t_s, index, out):
    """The scheduled torque at t_s into out (3,); returns the advanced schedule index."""
    index = schedule_index(schedule.times, t_s, index)
    for r in range(3):
        out[r] = 0.0 if index < 0 else schedule.torque_b[b, index, r]
    return index


@njit(cache=True, inline="always")
def environment_torques_into(env, k, frac, q_bi, disturbances, scratch, c_bi, out):
    """Disturbance torques (4, 3) at frame k + frac for attitude q_bi; leaves C_bi in ``c_bi``
    and the interpolated r, v, B, sun in ``scratch`` (4, 3)."""
    n_last = env.r_i_m.shape[0] - 1
    k1 = min(k + 1, n_last)
    g = 1.0 - frac
    for r in range(3):
        scratch[0, r] = g * env.r_i_m[k, r] + frac * env.r_i_m[k1, r]
        scratch[1, r] = g * env.v_i_m_s[k, r] + frac * env.v_i_m_s[k1, r]
        scratch[2, r] = g * env.b_i_t[k, r] + frac * env.b_i_t[k1, r]
        scratch[3, r] = g * env.sun_i[k, r] + frac * env.sun_i[k1, r]
    quat_to_matrix_into(q_bi, c_bi)
    disturbance_torques_into(
        c_bi, scratch[0], scratch[1], scratch[2], scratch[3],
        g * env.sun_distance_m[k] + frac * env.sun_distance_m[k1],
        g * env.sunlit_fraction[k] + frac * env.sunlit_fraction[k1],
        g * env.rho_kg_m3[k] + frac * env.rho_kg_m3[k1],
        disturbances, out,
    )
