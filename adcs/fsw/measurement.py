"""The flight software's measurement processing: raw sensor outputs -> calibrated quantities.

The sensors (adcs.sensors) output raw codes only; the flight software turns them into a rate, a
field and a sun direction with the calibration it BELIEVES, built here from the nominal
scenario's sensor sections (each section's ``belief()``: a stated ``believed_*`` value, else the
datasheet's ideal; never the truth) and the design geometry (the nominal mountings). The
equations invert the sensor models exactly when the belief equals the truth and there is no
noise (up to the quantisation):

    gyro (reference section 4, "Rate gyros"):   omega_meas = lsb n / G_bel,  G_bel = 1 + e_bel
    magnetometer (section 4, "Magnetometer"):   b_meas = C_sb^T ( A_bel^-1 ( G_bel^-1 M ) - D_bel )
    fine sun sensor (section 4, "Fine sun sensor"):
        C = O_bel - (i + 1/2 - n/2) p_bel,  s_s = [C_x, C_y, h_bel] / |[C_x, C_y, h_bel]|,  s_b = C_sb^T s_s

with n the gyro output code, M the magnetometer counts, i the FSS pixel index per axis and C_sb
the mounting (body -> sensor axes). A reading the sensor flags invalid (mag_valid, sun_meas_valid
0) gives a zero vector; a sensor not fitted writes nothing. The calibration parameters are
flight-software inputs (tests/test_knowledge_boundary.py): a dispersed truth never reaches them.
This module imports nothing of the sensor models (the import contract in pyproject.toml): it is
handed their validated sections and reads their records by field name.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from adcs.core.attitude import quat_to_matrix, rotate_into, rotation_vector_matrix
from adcs.core.batching import batched
from adcs.core.channels import ChannelSpec
from adcs.core.units import DEG, to_si

TESLA_PER_UT = to_si(1.0, "uT")


# ------------------------------------------------------------------------------- parameters


class GyroCalibration(NamedTuple):
    """The flight software's gyro conversion, SI, leading axis N (members)."""

    rad_s_per_count: np.ndarray  # (N, 3) the part's LSB (the nominal scenario's, design)
    scale_factor: np.ndarray  # (N, 3) G_bel = 1 + believed scale factor error


class MagnetometerCalibration(NamedTuple):
    """The flight software's magnetometer calibration, SI, leading axis N. scratch_v is work
    space (member b's call overwrites row b only)."""

    c_bs: np.ndarray  # (N, 3, 3) the nominal mounting's transpose (sensor -> body)
    misalignment_inv: np.ndarray  # (N, 3, 3) A_bel^-1
    gain_counts_per_t: np.ndarray  # (N, 3) G_bel
    bias_t: np.ndarray  # (N, 3) D_bel
    scratch_v: np.ndarray  # (N, 2, 3)


class SunCalibration(NamedTuple):
    """The flight software's fine-sun-sensor geometry, SI, leading axis N, a row per face."""

    enabled: bool
    c_sb: np.ndarray  # (N, 6, 3, 3) the faces' mountings (design geometry)
    gap_m: np.ndarray  # (N, 6) h_bel
    pixel_pitch_m: np.ndarray  # (N, 6) p_bel
    origin_m: np.ndarray  # (N, 6, 2) O_bel
    n_pixels: int  # per axis (the detector's, design)


def gyro_calibration_from_config(cfg, n_members: int) -> GyroCalibration:
    """From the nominal ``spacecraft.sensors.gyro`` (adcs.sensors.gyro.GyroConfig, or None)."""
    belief = {"scale_factor_error": (0.0, 0.0, 0.0), "lsb_deg_s": 0.0} if cfg is None else cfg.belief()
    return GyroCalibration(
        rad_s_per_count=batched(np.full(3, belief["lsb_deg_s"] * DEG), n_members),
        scale_factor=batched(1.0 + np.asarray(belief["scale_factor_error"], dtype=np.float64), n_members),
    )


def magnetometer_calibration_from_config(cfg, n_members: int) -> MagnetometerCalibration:
    """From the nominal ``spacecraft.sensors.magnetometer`` (adcs.sensors.magnetometer.MagnetometerConfig,
    or None: identity tables, never used)."""
    if cfg is None:
        belief, q_sb = {"gain_counts_per_ut": (1.0, 1.0, 1.0), "misalignment_deg": (0.0, 0.0, 0.0),
                        "bias_ut": (0.0, 0.0, 0.0)}, (0.0, 0.0, 0.0, 1.0)
    else:
        belief, q_sb = cfg.belief(), cfg.mounting_q_sb
    c_sb = quat_to_matrix(np.asarray(q_sb) / np.linalg.norm(q_sb))
    misalignment = rotation_vector_matrix(np.asarray(belief["misalignment_deg"], dtype=np.float64) * DEG)
    return MagnetometerCalibration(
        c_bs=batched(c_sb.T, n_members),
        misalignment_inv=batched(np.linalg.inv(misalignment), n_members),
        gain_counts_per_t=batched(np.asarray(belief["gain_counts_per_ut"]) / TESLA_PER_UT, n_members),
        bias_t=batched(np.asarray(belief["bias_ut"]) * TESLA_PER_UT, n_members),
        scratch_v=batched(np.zeros((2, 3)), n_members),
    )


def sun_calibration_from_config(cfg, face_axes_b: np.ndarray, n_members: int) -> SunCalibration:
    """From the nominal ``spacecraft.sensors.sun_sensors`` (adcs.sensors.sun_sensors.SunSensorsConfig,
    or None: not fitted) and the faces' mountings face_axes_b (6, 3, 3), rows x_s, y_s, z_s."""
    n_faces = face_axes_b.shape[0]
    ones = np.ones(n_faces)
    if cfg is None:
        belief, n_pixels = {"gap_mm": 1.0, "pixel_pitch_um": 1.0, "origin_offset_px": (0.0, 0.0)}, 2
    else:
        belief, n_pixels = cfg.fine.belief(), int(cfg.fine.pixels_per_axis)
    pitch_m = belief["pixel_pitch_um"] * 1e-6
    return SunCalibration(
        enabled=cfg is not None,
        c_sb=batched(np.asarray(face_axes_b, dtype=np.float64), n_members),
        gap_m=batched(belief["gap_mm"] * 1e-3 * ones, n_members),
        pixel_pitch_m=batched(pitch_m * ones, n_members),
        origin_m=batched(np.tile(np.array(belief["origin_offset_px"]) * pitch_m, (n_faces, 1)), n_members),
        n_pixels=n_pixels,
    )


# ----------------------------------------------------------------------------------- records


class GyroRateRecord(NamedTuple):
    omega_b_meas: np.ndarray


class MagneticFieldRecord(NamedTuple):
    b_b_meas: np.ndarray


class SunVectorRecord(NamedTuple):
    sun_b_meas: np.ndarray


GYRO_RATE_CHANNELS = (
    ChannelSpec("omega_b_meas", (3,), "rad/s", "body", "rate from the gyro output codes with the part's LSB and "
                "the believed scale factor (flight software); 0 when not fitted"),
)
MAGNETIC_FIELD_CHANNELS = (
    ChannelSpec("b_b_meas", (3,), "T", "body", "field from the magnetometer counts with the believed calibration "
                "(flight software); 0 when not read"),
)
SUN_VECTOR_CHANNELS = (
    ChannelSpec("sun_b_meas", (3,), "1", "body", "sun unit vector from the selected FSS's pixel with the believed "
                "geometry (flight software); 0 when invalid"),
)


# ----------------------------------------------------------------------------------- kernels


@njit(cache=True, error_model="numpy")
def gyro_rate_into(params, b, row, gyro_rec, rate_rec):
    """omega_meas = lsb n / G_bel of member b's codes at record row ``row`` (module docstring)."""
    for r in range(3):
        rate_rec.omega_b_meas[b, row, r] = gyro_rec.gyro_counts[b, row, r] * params.rad_s_per_count[b, r] \
            / params.scale_factor[b, r]


@njit(cache=True, error_model="numpy")
def magnetometer_field_into(params, b, row, mag_rec, field_rec):
    """b_meas = C_sb^T (A_bel^-1 (G_bel^-1 M) - D_bel) of member b's counts at ``row``, zero when
    not read. Straight-line with a final blanking (no early exit: numba then prunes the
    reference counting of the views, see adcs.sensors.magnetometer)."""
    v = params.scratch_v[b]
    for r in range(3):
        v[0, r] = mag_rec.mag_counts[b, row, r] / params.gain_counts_per_t[b, r]  # G_bel^-1 M
    rotate_into(params.misalignment_inv[b], v[0], v[1])
    for r in range(3):
        v[1, r] -= params.bias_t[b, r]
    rotate_into(params.c_bs[b], v[1], field_rec.b_b_meas[b, row])
    if mag_rec.mag_valid[b, row] == 0.0:
        for r in range(3):
            field_rec.b_b_meas[b, row, r] = 0.0


@njit(cache=True, error_model="numpy")
def sun_vector_into(params, b, row, sun_rec, vector_rec):
    """s_b of member b's selected FSS pixel at ``row`` with the believed geometry (module
    docstring); writes nothing when the output is invalid (the record stays zero)."""
    if not params.enabled or sun_rec.sun_meas_valid[b, row] == 0.0:
        return
    f = int(sun_rec.fss_face[b, row])
    c = params.c_sb[b, f]
    h = params.gap_m[b, f]
    p = params.pixel_pitch_m[b, f]
    half = 0.5 * params.n_pixels
    cx = params.origin_m[b, f, 0] - (sun_rec.fss_pixel[b, row, 0] + 0.5 - half) * p  # centroid, spot -> origin
    cy = params.origin_m[b, f, 1] - (sun_rec.fss_pixel[b, row, 1] + 0.5 - half) * p
    inv = 1.0 / math.sqrt(cx * cx + cy * cy + h * h)
    cx *= inv
    cy *= inv
    cz = h * inv
    vector_rec.sun_b_meas[b, row, 0] = c[0, 0] * cx + c[1, 0] * cy + c[2, 0] * cz
    vector_rec.sun_b_meas[b, row, 1] = c[0, 1] * cx + c[1, 1] * cy + c[2, 1] * cz
    vector_rec.sun_b_meas[b, row, 2] = c[0, 2] * cx + c[1, 2] * cy + c[2, 2] * cz
