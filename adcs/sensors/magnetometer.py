"""Three-axis magneto-inductive magnetometer: the raw counts it outputs.

Reading model (GNB ADCS reference section 4, "Magnetometer"), counts per sensor axis:

    M      = round( G ( A ( C_sb b_b + D ) ) + w ),      b_b = C_bi b_i
    b_meas = C_sb^T ( A_bel^-1 ( G_bel^-1 M ) - D_bel )   (the flight software's processing,
                                                          adcs.fsw.measurement, not this module)

G = diag(gains), counts per uT (the reference: two axes about twice as sensitive as the third);
A the misalignment, a small rotation C(theta) of the sensor axes from their nominal directions
(its rows are the true sensor directions; the reference's three-point calibration finds it to
about +-1 deg, the redundant one to 0.1 deg); D the bias (deviation) in uT; w white noise in
counts; round() to integer counts (round half up). C_sb is the mounting (body -> nominal sensor
axes, identity by default). The flight software (adcs.fsw.measurement) inverts the model with the calibration it
BELIEVES (:meth:`MagnetometerConfig.belief`): G_bel, A_bel, D_bel as the scenario states them (``believed_*``, the result of a
calibration), else the datasheet's ideal: the default gains, no misalignment, no bias. A belief
is never copied from the truth: a truth error with no stated belief flies uncalibrated (the
report lists it, :func:`uncalibrated`). The mounting is design geometry and known (the
flight software takes the nominal scenario's). SI inside: the field in tesla, gains
in counts per tesla. No saturation is modelled (the 20-45 uT orbit field sits far inside the
range of such sensors).

Availability: the sensor is read only while the radios are quiet, modelled as a periodic window
(the reference gives no figure; ASSUMPTION): read when t mod period < fraction * period. A frame
without a reading records counts 0 and mag_valid 0.

Noise (adcs.core.noise, stream STREAM): counter 3 k + axis at frame k.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from pydantic import Field, field_validator, model_validator

from adcs.core.attitude import quat_to_matrix, quat_to_matrix_into, rotate_into, rotation_vector_matrix
from adcs.core.batching import batched
from adcs.core.channels import ChannelSpec
from adcs.core.loader import ConfigModel, FieldError
from adcs.core.noise import normal
from adcs.core.presets import Preset, catalogue_of, from_defaults, merged
from adcs.core.units import DEG, to_si

__all__ = [
    "STREAM", "MagnetometerConfig", "MagnetometerParams", "MagnetometerRecord", "MAGNETOMETER_CHANNELS",
    "magnetometer_from_config", "magnetometer_measure_into", "misalignment_matrix",
]

STREAM = 3001  # noise stream of the magnetometer (adcs.core.noise)
TESLA_PER_UT = to_si(1.0, "uT")

Vector3 = tuple[float, float, float]
Vector4 = tuple[float, float, float, float]


def _positive(v: Vector3 | None, name: str) -> Vector3 | None:
    if v is not None and not all(g > 0.0 for g in v):
        raise ValueError(f"{name}={list(v)}: every gain must be positive (counts per uT)")
    return v


def _bias_unit(v: Vector3 | None, name: str) -> Vector3 | None:
    if v is not None and not all(abs(d) <= 100.0 for d in v):
        raise ValueError(f"{name}={list(v)}: each component must lie within +-100 uT (a bias beyond the Earth's "
                         "field is not a residual; is it given in nT?)")
    return v


def _small(v: Vector3 | None, name: str) -> Vector3 | None:
    if v is not None and not all(abs(a) <= 10.0 for a in v):
        raise ValueError(f"{name}={list(v)}: each component must lie within +-10 deg (a misalignment; "
                         "give a rotated sensor as mounting_q_sb)")
    return v


class MagnetometerConfig(ConfigModel):
    """Magnetometer truth and the calibration the flight software believes (reference section 4).
    The reference gives the model but no values: every figure here is an ASSUMPTION. Without a
    preset the errors are zero and it is read every frame; ``preset: gnb_magnetometer``
    (:data:`PRESETS`) brings the GNB figures."""

    preset: str | None = Field(default=None, description="A named part (:data:`PRESETS`): gnb_magnetometer.")
    enabled: bool = Field(default=True, description="Magnetometer fitted and read.")
    mounting_q_sb: Vector4 = Field(
        default=(0.0, 0.0, 0.0, 1.0),
        description="Quaternion [e1 e2 e3 eta] of C_sb (body -> nominal sensor axes). ASSUMPTION: identity, "
                    "sensor axes = body axes.")
    gain_counts_per_ut: Vector3 = Field(
        default=(20.0, 20.0, 10.0),
        description="True gains G. ASSUMPTION: 20, 20, 10 counts/uT (x, y twice as sensitive as z, as the "
                    "reference says of two axes; the least sensitive axis still resolves 0.1 uT, a 0.3 deg "
                    "direction step in a 20 uT field, well inside the 1 deg determination requirement).")
    misalignment_deg: Vector3 = Field(
        default=(0.0, 0.0, 0.0),
        description="True misalignment A as a rotation vector (deg) about the nominal sensor axes; 0 (ideal) "
                    "unless stated (gnb_magnetometer: 0.5 deg per axis, an ASSUMPTION).")
    bias_ut: Vector3 = Field(
        default=(0.0, 0.0, 0.0),
        description="True bias D (uT, nominal sensor axes); 0 (ideal) unless stated (gnb_magnetometer: ~1 uT, "
                    "an ASSUMPTION).")
    noise_std_counts: Vector3 = Field(
        default=(0.0, 0.0, 0.0),
        description="White noise std per axis before rounding; 0 (ideal) unless stated (gnb_magnetometer: one "
                    "count, an ASSUMPTION).")
    believed_gain_counts_per_ut: Vector3 | None = Field(
        default=None, description="Gains the flight software uses (a calibration's result); null: the datasheet's, "
                                  "the default gain_counts_per_ut.")
    believed_misalignment_deg: Vector3 | None = Field(
        default=None, description="Misalignment the flight software uses; null: none (the ideal mounting).")
    believed_bias_ut: Vector3 | None = Field(
        default=None, description="Bias the flight software uses; null: none.")
    availability_period_s: float = Field(
        default=10.0, gt=0.0,
        description="Period of the radio-quiet read window. ASSUMPTION: 10 s (the reference says only that the "
                    "magnetometer is read while the radios are quiet).")
    available_fraction: float = Field(
        default=1.0, gt=0.0, le=1.0,
        description="Readable fraction at the start of each period; 1 (ideal: read every frame) unless stated "
                    "(gnb_magnetometer: 0.8, the radio-quiet window, an ASSUMPTION).")

    _preset = model_validator(mode="before")(lambda data: merged(data, PRESETS, "magnetometer"))

    @field_validator("mounting_q_sb")
    @classmethod
    def _unit(cls, v: Vector4) -> Vector4:
        norm = math.sqrt(sum(c * c for c in v))
        if abs(norm - 1.0) > 1e-6:
            raise ValueError(f"mounting_q_sb must have unit norm (|q| = {norm:.9g}); expected [e1, e2, e3, eta]")
        return v

    @field_validator("gain_counts_per_ut", "believed_gain_counts_per_ut")
    @classmethod
    def _gains(cls, v, info):
        return _positive(v, info.field_name)

    @field_validator("bias_ut", "believed_bias_ut")
    @classmethod
    def _bias(cls, v, info):
        return _bias_unit(v, info.field_name)

    @field_validator("misalignment_deg", "believed_misalignment_deg")
    @classmethod
    def _misalignment(cls, v, info):
        return _small(v, info.field_name)

    @model_validator(mode="after")
    def _belief_of_a_fitted_sensor(self):
        stated = [f"believed_{name}" for name in IDEAL if getattr(self, f"believed_{name}") is not None]
        if stated and not self.enabled:
            raise FieldError((stated[0],), "is a calibration of a magnetometer that is not fitted (enabled: false)")
        return self

    def belief(self) -> dict:
        """The calibration the flight software uses, boundary units, keyed as :data:`IDEAL`: each
        ``believed_*`` stated, else the datasheet's ideal (never the truth)."""
        return {name: ideal if getattr(self, f"believed_{name}") is None else getattr(self, f"believed_{name}")
                for name, ideal in IDEAL.items()}


#: the named magnetometers (adcs.core.presets): the model's defaults are the GNB magnetometer's assumed figures
_GNB_ERRORS = {
    "misalignment_deg": ((0.5, -0.5, 0.5), "ASSUMPTION: 0.5 deg per axis, mounting tolerance of the order the "
                         "three-point calibration (+-1 deg, reference section 4) can resolve"),
    "bias_ut": ((1.0, -1.0, 0.5), "ASSUMPTION: ~1 uT, the order of a small bus's residual (hard-iron) field at the sensor"),
    "noise_std_counts": ((1.0, 1.0, 1.0), "ASSUMPTION: one count (0.05-0.1 uT) before rounding"),
    "available_fraction": (0.8, "ASSUMPTION: read for the first 8 s of every 10 s (the reference says only that the "
                           "magnetometer is read while the radios are quiet)"),
}
PRESETS = catalogue_of(Preset("gnb_magnetometer", "the GNB magneto-inductive magnetometer (reference section 4; the "
                              "reference gives the model, not the values: each an ASSUMPTION)",
                              from_defaults(MagnetometerConfig, ("gain_counts_per_ut",)) | _GNB_ERRORS
                              | from_defaults(MagnetometerConfig, ("availability_period_s",))))

#: what the flight software believes of each calibrated quantity when the scenario states nothing:
#: the datasheet gains (the schema's default), no misalignment, no bias
IDEAL = {"gain_counts_per_ut": MagnetometerConfig.model_fields["gain_counts_per_ut"].default,
         "misalignment_deg": (0.0, 0.0, 0.0), "bias_ut": (0.0, 0.0, 0.0)}


def uncalibrated(cfg: MagnetometerConfig | None) -> dict[str, str]:
    """{key: why} of the true errors the flight software does not know of: each calibrated quantity
    whose truth differs from the ideal while no belief is stated (an assumption the report lists)."""
    if cfg is None or not cfg.enabled:
        return {}
    return {name: f"flies uncalibrated: no believed_{name} is stated, so the flight software assumes {list(ideal)}"
            for name, ideal in IDEAL.items()
            if getattr(cfg, f"believed_{name}") is None and tuple(getattr(cfg, name)) != tuple(ideal)}


def misalignment_matrix(misalignment_deg) -> np.ndarray:
    """A = C(theta) (3, 3) for the rotation vector theta (deg); rows are the true sensor axes in
    the nominal sensor axes. Identity for theta = 0."""
    return rotation_vector_matrix(np.asarray(misalignment_deg, dtype=np.float64) * DEG)


class MagnetometerParams(NamedTuple):
    """Batched magnetometer parameters, SI; leading axis N (members). The scratch_* rows are
    work space (member b's call overwrites row b only), not parameters."""

    enabled: np.ndarray  # (N,) 1.0 fitted, 0.0 not
    c_sb: np.ndarray  # (N, 3, 3) body -> nominal sensor axes
    misalignment: np.ndarray  # (N, 3, 3) A
    gain_counts_per_t: np.ndarray  # (N, 3) G
    bias_t: np.ndarray  # (N, 3) D
    noise_std_counts: np.ndarray  # (N, 3)
    availability_period_s: np.ndarray  # (N,)
    available_s: np.ndarray  # (N,) fraction * period
    scratch_c_bi: np.ndarray  # (N, 3, 3)
    scratch_v: np.ndarray  # (N, 2, 3)


def magnetometer_from_config(cfg: MagnetometerConfig | None, n_members: int) -> MagnetometerParams:
    """Batched parameters from the validated section; None: no magnetometer (enabled 0, same shapes)."""
    if cfg is None:
        cfg = MagnetometerConfig(enabled=False)
    c_sb = quat_to_matrix(np.asarray(cfg.mounting_q_sb) / np.linalg.norm(cfg.mounting_q_sb))
    gain = np.asarray(cfg.gain_counts_per_ut) / TESLA_PER_UT
    return MagnetometerParams(
        enabled=batched(1.0 if cfg.enabled else 0.0, n_members),
        c_sb=batched(c_sb, n_members),
        misalignment=batched(misalignment_matrix(cfg.misalignment_deg), n_members),
        gain_counts_per_t=batched(gain, n_members),
        bias_t=batched(np.asarray(cfg.bias_ut) * TESLA_PER_UT, n_members),
        noise_std_counts=batched(cfg.noise_std_counts, n_members),
        availability_period_s=batched(cfg.availability_period_s, n_members),
        available_s=batched(cfg.available_fraction * cfg.availability_period_s, n_members),
        scratch_c_bi=batched(np.zeros((3, 3)), n_members),
        scratch_v=batched(np.zeros((2, 3)), n_members),
    )


class MagnetometerRecord(NamedTuple):
    """What the magnetometer records at each frame, (N, T, ...): its raw output and the true field."""

    mag_counts: np.ndarray
    mag_valid: np.ndarray
    b_b_true: np.ndarray


MAGNETOMETER_CHANNELS = (
    ChannelSpec("mag_counts", (3,), "count", "sensor", "raw reading M = round(G A (C_sb b_b + D) + noise); 0 when not read"),
    ChannelSpec("mag_valid", (), "1", "-", "1: read this frame (fitted, radios quiet); 0: no reading"),
    ChannelSpec("b_b_true", (3,), "T", "body", "true geomagnetic field in the body frame"),
)


@njit(cache=True, error_model="numpy")
def magnetometer_measure_into(params, b, k, row, t_s, key, q_bi, b_i_t, record):
    """Member b's raw counts at frame k (time t_s, noise key ``key``) for the true attitude q_bi (4,)
    and the inertial field b_i_t (3,, tesla) into record[b, row] (module docstring; ``row``: k less
    the first frame of the record, adcs.fly.simulation.fly_segment).

    Straight-line, then a final blanking of unread frames, and no exception paths (error_model
    numpy): in this shape numba prunes the reference counting of every array view taken here,
    which otherwise costs ~0.2 us a call (branches around array calls or early returns defeat it)."""
    c_bi = params.scratch_c_bi[b]
    v = params.scratch_v[b]
    b_b = record.b_b_true[b, row]
    quat_to_matrix_into(q_bi, c_bi)
    rotate_into(c_bi, b_i_t, b_b)
    period = params.availability_period_s[b]
    phase = t_s - period * math.floor(t_s / period)
    read = (params.enabled[b] != 0.0) & (phase < params.available_s[b])  # no short circuit (see above)
    record.mag_valid[b, row] = 1.0 if read else 0.0
    rotate_into(params.c_sb[b], b_b, v[0])
    for r in range(3):
        v[0, r] += params.bias_t[b, r]
    rotate_into(params.misalignment[b], v[0], v[1])  # A (C_sb b_b + D)
    for r in range(3):
        m = params.gain_counts_per_t[b, r] * v[1, r]
        if params.noise_std_counts[b, r] != 0.0:
            m += params.noise_std_counts[b, r] * normal(key, STREAM, 3 * k + r)
        m = math.floor(m + 0.5)
        record.mag_counts[b, row, r] = m
    if not read:
        for r in range(3):
            record.mag_counts[b, row, r] = 0.0
