"""Star tracker (BRITE): the inertial-to-body quaternion with small-rotation noise, and exclusions.

Model (GNB ADCS reference section 4, "Star tracker": full attitude, 70 arcsec in all three axes,
modelled as simple noise):

    q_bi_meas = normalise( dq(theta) (x) q_bi ),   theta_r = sigma_r n_r,  n_r ~ N(0, 1)

dq(theta) the rotation by |theta| about theta / |theta|, in body axes (C(q_bi_meas) =
C(dq) C_bi; adcs.core.attitude conventions), drawn anew each frame; the sign is chosen eta >= 0.
st_error is the principal angle between measured and true attitude (= |theta|).

Exclusions (ASSUMPTION: the reference gives none; a star camera is blinded by the sun and by the
sunlit Earth): no output (st_valid 0, q_bi_meas and st_error 0) when the boresight u_b is within
sun_exclusion of the sun or within earth_exclusion of the Earth's limb,

    angle(u_b, C_bi s_i) < sun_exclusion,
    angle(u_b, -C_bi r_i / |r_i|) < asin(R_E / |r_i|) + earth_exclusion,

R_E = 6378.137 km (a sphere). An occulted sun lies inside the Earth's disc, so eclipses need no
rule of their own. A zero sun or position vector (free-space runs) excludes nothing. Moon and
rate-dependent (smearing) drop-outs are not modelled.

Noise (adcs.core.noise, stream STREAM): counter 3 k + axis at frame k.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from pydantic import Field, field_validator

from adcs.core.attitude import (
    error_quaternion_into,
    quat_from_axis_angle_into,
    quat_multiply_into,
    quat_normalize_into,
    quat_to_matrix_into,
    rotate_into,
)
from adcs.core.batching import batched
from adcs.core.channels import ChannelSpec
from adcs.core.loader import ConfigModel
from adcs.core.noise import normal
from adcs.core.units import ARCSEC, DEG
from adcs.environment.shadow import EARTH_RADIUS_M

__all__ = [
    "STREAM", "StarTrackerConfig", "StarTrackerParams", "StarTrackerRecord", "STAR_TRACKER_CHANNELS",
    "star_tracker_from_config", "star_tracker_measure_into",
]

STREAM = 4001  # noise stream of the star tracker (adcs.core.noise)

Vector3 = tuple[float, float, float]


class StarTrackerConfig(ConfigModel):
    """The BRITE star tracker (reference section 4)."""

    enabled: bool = Field(default=True, description="Star tracker fitted and read (BRITE; CanX-4&5 has none).")
    noise_std_arcsec: Vector3 = Field(
        default=(70.0, 70.0, 70.0), description="Noise std per body axis (reference: 70 arcsec in all three axes).")
    boresight_b: Vector3 = Field(
        default=(0.0, 0.0, 1.0),
        description="Boresight in body axes (normalised on build). ASSUMPTION: +Z; the reference does not say.")
    sun_exclusion_deg: float = Field(
        default=30.0, ge=0.0, lt=180.0,
        description="Half-angle of the sun exclusion cone. ASSUMPTION: 30 deg, typical of a baffled "
                    "nanosatellite star camera; the reference gives none.")
    earth_exclusion_deg: float = Field(
        default=20.0, ge=0.0, lt=180.0,
        description="Margin above the Earth's limb. ASSUMPTION: 20 deg (sunlit-limb and airglow margin); the "
                    "reference gives none.")

    @field_validator("noise_std_arcsec")
    @classmethod
    def _non_negative(cls, v: Vector3) -> Vector3:
        if not all(s >= 0.0 for s in v):
            raise ValueError(f"noise_std_arcsec={list(v)}: every std must be >= 0")
        return v

    @field_validator("boresight_b")
    @classmethod
    def _direction(cls, v: Vector3) -> Vector3:
        if not 1e-12 <= math.sqrt(sum(c * c for c in v)) <= 1e150:
            raise ValueError(f"boresight_b must be a non-zero vector of moderate length, got {list(v)}")
        return v


class StarTrackerParams(NamedTuple):
    """Batched star-tracker parameters, SI; leading axis N (members). The scratch_* rows are
    work space (member b's call overwrites row b only), not parameters."""

    enabled: np.ndarray  # (N,) 1.0 fitted, 0.0 not
    noise_std_rad: np.ndarray  # (N, 3)
    boresight_b: np.ndarray  # (N, 3) unit
    sun_exclusion_rad: np.ndarray  # (N,)
    earth_exclusion_rad: np.ndarray  # (N,)
    scratch_c_bi: np.ndarray  # (N, 3, 3)
    scratch_v: np.ndarray  # (N, 2, 3)
    scratch_q: np.ndarray  # (N, 4)


def star_tracker_from_config(cfg: StarTrackerConfig | None, n_members: int) -> StarTrackerParams:
    """Batched parameters from the validated section; None: no star tracker (enabled 0, same shapes)."""
    if cfg is None:
        cfg = StarTrackerConfig(enabled=False)
    boresight = np.asarray(cfg.boresight_b, dtype=np.float64)
    return StarTrackerParams(
        enabled=batched(1.0 if cfg.enabled else 0.0, n_members),
        noise_std_rad=batched(np.asarray(cfg.noise_std_arcsec) * ARCSEC, n_members),
        boresight_b=batched(boresight / np.linalg.norm(boresight), n_members),
        sun_exclusion_rad=batched(cfg.sun_exclusion_deg * DEG, n_members),
        earth_exclusion_rad=batched(cfg.earth_exclusion_deg * DEG, n_members),
        scratch_c_bi=batched(np.zeros((3, 3)), n_members),
        scratch_v=batched(np.zeros((2, 3)), n_members),
        scratch_q=batched(np.zeros(4), n_members),
    )


class StarTrackerRecord(NamedTuple):
    """What the star tracker records at each frame, (N, T, ...)."""

    q_bi_meas: np.ndarray
    st_valid: np.ndarray
    st_error: np.ndarray


STAR_TRACKER_CHANNELS = (
    ChannelSpec("q_bi_meas", (4,), "1", "inertial->body", "measured attitude [e1 e2 e3 eta], eta >= 0; 0 when no output"),
    ChannelSpec("st_valid", (), "1", "-", "1: output this frame; 0: not fitted, or sun or Earth in the exclusion cones"),
    ChannelSpec("st_error", (), "rad", "-", "angle between measured and true attitude; 0 when no output"),
)


@njit(cache=True, inline="always")
def _angle(u, v):
    """Angle (rad) between two 3-vectors: atan2(|u x v|, u . v)."""
    cx = u[1] * v[2] - u[2] * v[1]
    cy = u[2] * v[0] - u[0] * v[2]
    cz = u[0] * v[1] - u[1] * v[0]
    return math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), u[0] * v[0] + u[1] * v[1] + u[2] * v[2])


@njit(cache=True, error_model="numpy")
def star_tracker_measure_into(params, b, k, row, key, q_bi, r_i_m, sun_i, record):
    """Member b's star-tracker output at frame k (noise key ``key``) for the true attitude q_bi
    (4,), the position r_i_m (3,, m) and the sun direction sun_i (3,) into record[b, row]
    (``row``: k less the first frame of the record, adcs.fly.simulation.fly_segment).

    Straight-line, then a final blanking of excluded frames, and no exception paths
    (error_model numpy): in this shape numba prunes the reference counting of every array view
    taken here, which otherwise costs ~0.2 us a call (branches around array calls or early
    returns defeat it)."""
    c_bi = params.scratch_c_bi[b]
    v = params.scratch_v[b]
    dq = params.scratch_q[b]
    out = record.q_bi_meas[b, row]
    boresight = params.boresight_b[b]
    quat_to_matrix_into(q_bi, c_bi)
    rotate_into(c_bi, sun_i, v[1])  # sun in body axes
    sun_clear = _angle(boresight, v[1]) >= params.sun_exclusion_rad[b]
    r = math.sqrt(r_i_m[0] * r_i_m[0] + r_i_m[1] * r_i_m[1] + r_i_m[2] * r_i_m[2])
    for i in range(3):
        v[0, i] = -r_i_m[i]
    rotate_into(c_bi, v[0], v[1])  # nadir in body axes (not normalised)
    earth_radius = math.asin(min(EARTH_RADIUS_M / r, 1.0))  # r = 0: inf -> 1 (error_model numpy)
    earth_clear = _angle(boresight, v[1]) >= earth_radius + params.earth_exclusion_rad[b]
    no_sun = sun_i[0] * sun_i[0] + sun_i[1] * sun_i[1] + sun_i[2] * sun_i[2] == 0.0
    usable = (params.enabled[b] != 0.0) & (sun_clear | no_sun) & (earth_clear | (r == 0.0))  # no short circuit
    record.st_valid[b, row] = 1.0 if usable else 0.0
    for i in range(3):
        v[0, i] = params.noise_std_rad[b, i] * normal(key, STREAM, 3 * k + i)  # theta
    angle = math.sqrt(v[0, 0] * v[0, 0] + v[0, 1] * v[0, 1] + v[0, 2] * v[0, 2])
    if angle == 0.0:  # noise off: any axis, dq = [0 0 0 1] exactly
        v[0, 0] = 1.0
    quat_from_axis_angle_into(v[0], angle, dq)
    quat_multiply_into(dq, q_bi, out)
    quat_normalize_into(out, out)
    if out[3] < 0.0:
        for i in range(4):
            out[i] = -out[i]
    error_quaternion_into(out, q_bi, dq)  # q_meas (x) q_bi^-1, eta >= 0
    record.st_error[b, row] = 2.0 * math.atan2(math.sqrt(dq[0] * dq[0] + dq[1] * dq[1] + dq[2] * dq[2]), dq[3])
    if not usable:
        for i in range(4):
            out[i] = 0.0
        record.st_error[b, row] = 0.0
