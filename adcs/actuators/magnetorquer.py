"""Magnetorquers: three orthogonal coils along the body axes (reference section 5: used to dump
wheel momentum built up by secular torques; B-dot detumbling is their other classic use).

    m_b = clip(m_cmd_b, -m_max, +m_max)   per axis (A m^2),   tau_b = m_b x b_b   (N m)

with b_b the true geomagnetic field in the body frame at each substep (Wertz 1978, sec. 17.2).
The commanded dipole is held over the frame (the coils' current settles in milliseconds, far
below the 1 s frame). The source gives no dipole limit: scenarios state it as an assumption.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from adcs.core.batching import batched
from adcs.core.channels import ChannelSpec


class MagnetorquerParams(NamedTuple):
    enabled: bool
    max_dipole: np.ndarray  # (N, 3) A m^2 per body axis


class MagnetorquerRecord(NamedTuple):
    dipole_b: np.ndarray
    torque_mtq_b: np.ndarray


MAGNETORQUER_CHANNELS = (
    ChannelSpec("dipole_b", (3,), "A m^2", "body", "magnetorquer dipole (after saturation), held over the frame"),
    ChannelSpec("torque_mtq_b", (3,), "N m", "body", "magnetorquer torque m x b at the frame start"),
)


def magnetorquers_from_config(cfg, n_members: int) -> MagnetorquerParams:
    """From the validated ``spacecraft.magnetorquers`` section (None: no magnetorquers)."""
    if cfg is None:
        return MagnetorquerParams(False, batched(np.zeros(3), n_members))
    return MagnetorquerParams(True, batched(np.full(3, cfg.max_dipole_a_m2), n_members))


@njit(cache=True, inline="always")
def saturate_dipole_into(params, b, m_cmd_b, out):
    """Per-axis saturation of the commanded dipole."""
    for r in range(3):
        limit = params.max_dipole[b, r]
        out[r] = min(max(m_cmd_b[r], -limit), limit)


@njit(cache=True, inline="always")
def magnetorquer_torque(m_b, b_b):
    """tau_b = m_b x b_b, as a tuple."""
    return (m_b[1] * b_b[2] - m_b[2] * b_b[1], m_b[2] * b_b[0] - m_b[0] * b_b[2], m_b[0] * b_b[1] - m_b[1] * b_b[0])
