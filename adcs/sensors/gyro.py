"""Rate gyros (CanX-4&5): three Analog Devices ADIS16251, one per body axis, read once a frame.

Output code of axis r at frame k, time t (GNB ADCS reference section 4, "Rate gyros": gain,
quantisation, saturation, white noise, constant in-run bias, on-off bias drawn anew every 3000 s):

    n          = sat( floor( (G_s (omega_f + b_inrun + b_onoff) + w) / lsb + 1/2 ) )   counts
    omega_f    = omega_b - D domega_b/dt,       D = (N - 1) ts      (on-chip Bartlett filter)
    sat(n)     = clip(n, -n_max, +n_max),       n_max = floor(range / lsb)  (the largest code in range)

The flight software (adcs.fsw.measurement) turns the code into a rate with the sensitivity of the
part fitted (the nominal scenario's lsb_deg_s: design, known, like a detector's pixel count) and
the scale factor it believes (:meth:`GyroConfig.belief`): omega_meas = lsb n / G_bel,
G_bel = 1 + believed_scale_factor_error (stated, else 0: no correction).

G_s = 1 + scale_factor_error; w white, std 0.0064 deg/s (measured at the filtered output);
b_inrun ~ N(0, 0.07 deg/s) constant over the run; b_onoff ~ N(0, 0.025 deg/s) held for
on_off_hold_s: the ADIS16251's figures, ``preset: adis16251`` (:data:`PRESETS`); without it the
errors are zero. The sensor axes are the body axes (no mounting misalignment is modelled).

The Bartlett filter averages N samples twice (two cascaded N-point moving averages, 2N - 1
triangular taps at ts), so |H(f)| = [sin(pi N f ts) / (N sin(pi f ts))]^2 (reference). Its taps
are symmetric: the phase is exactly a delay D = (N - 1) ts (0.121 s for N = 32 at 256 Hz) and
the amplitude droops as 1 - |H| = 5e-4 at 0.1 Hz. The plant gives the rate and its derivative
at the frame, so the filter enters to first order, omega(t - D) ~ omega - D domega/dt: exact
for a rate linear over the filter window ((2N - 1) ts = 0.246 s, well inside a 1 s frame of
held wheel torque); the neglected term is (D^2 + sigma_w^2)/2 d2omega/dt2 = 8.6e-3 s^2
d2omega/dt2 (sigma_w = 0.051 s, the taps' spread), below one LSB for d2omega/dt2 < 0.5 deg/s^3.
That suffices because the filter's pass band (the reference quotes fc = 1.664 Hz, where this
|H| = 0.87; its half-power point is at 2.55 Hz) lies far above the ~0.1 Hz control bandwidth.
The window being shorter than the frame also makes successive frames' noise independent.

Noise (adcs.core.noise, stream STREAM): white noise counter 3 k + r; in-run bias counter
IN_RUN_COUNTER + r; on-off bias counter ON_OFF_COUNTER + 3 j + r, j = floor(t / hold).
A saturated reading carries no flag: gyro_valid is 1 whenever the gyros are fitted (enabled).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from pydantic import Field, field_validator, model_validator

from adcs.core.batching import batched
from adcs.core.channels import ChannelSpec
from adcs.core.loader import ConfigModel, FieldError
from adcs.core.noise import normal
from adcs.core.presets import Preset, catalogue_of, from_defaults, merged
from adcs.core.units import DEG, MILLI

__all__ = [
    "STREAM", "GyroConfig", "GyroParams", "GyroRecord", "GYRO_CHANNELS", "gyro_from_config", "gyro_measure_into", "IDEAL", "uncalibrated",
    "bartlett_taps", "bartlett_response", "bartlett_group_delay_s",
]

STREAM = 2001  # noise stream of the rate gyros (adcs.core.noise)
IN_RUN_COUNTER = 1 << 60  # + axis
ON_OFF_COUNTER = 1 << 61  # + 3 j + axis, j = floor(t / on_off_hold_s)

SAMPLE_STEP_MS = 1000.0 / 512.0  # 1.953125 ms, the ADIS16251's sample-time step (fastest 2 steps: 256 Hz)

Vector3 = tuple[float, float, float]


# ---------------------------------------------------------------------------------------------
# The on-chip Bartlett filter (closed form, taps, delay).
# ---------------------------------------------------------------------------------------------


def bartlett_taps(n: int) -> np.ndarray:
    """(2n - 1,) weights of two cascaded n-point moving averages: (n - |j - (n - 1)|) / n^2."""
    box = np.full(int(n), 1.0 / n)
    return np.convolve(box, box)


def bartlett_response(f_hz, n: int, ts_s: float) -> np.ndarray:
    """|H(f)| = [sin(pi n f ts) / (n sin(pi f ts))]^2 (reference section 4); 1 where
    sin(pi f ts) = 0 (f = 0 and its aliases m / ts)."""
    x = np.pi * np.asarray(f_hz, dtype=np.float64) * ts_s
    s = np.sin(x)
    tiny = np.abs(s) < 1e-12
    return np.where(tiny, 1.0, (np.sin(n * x) / (n * np.where(tiny, 1.0, s))) ** 2)


def bartlett_group_delay_s(n: int, ts_s: float) -> float:
    """D = (n - 1) ts, the centroid of the 2n - 1 taps (their phase is exactly -2 pi f D)."""
    return (n - 1) * ts_s


# ---------------------------------------------------------------------------------------------
# Schema, parameters, record.
# ---------------------------------------------------------------------------------------------


class GyroConfig(ConfigModel):
    """Three rate gyros of the ADIS16251's design (reference section 4). Without a preset their
    errors are the ideal's, none: ``preset: adis16251`` (:data:`PRESETS`) brings the part's
    measured noise and biases and the assumed scale-factor error; the sensitivity, range and
    filter default to the part's (the model has no ideal limit of them)."""

    preset: str | None = Field(default=None, description="A named part (:data:`PRESETS`): adis16251.")
    enabled: bool = Field(default=True, description="Gyros fitted and read (CanX-4&5; BRITE has none).")
    noise_std_deg_s: float = Field(
        default=0.0, ge=0.0, description="White noise std per axis at the filtered output; 0 (ideal) unless "
                                         "stated (adis16251: 0.0064).")
    in_run_bias_std_deg_s: float = Field(
        default=0.0, ge=0.0,
        description="Std of the in-run bias, one constant draw per member and axis; 0 (ideal) unless stated "
                    "(adis16251: 0.07).")
    on_off_bias_std_deg_s: float = Field(
        default=0.0, ge=0.0,
        description="Std of the power-cycle (on-off) bias, redrawn every on_off_hold_s; 0 (ideal) unless stated "
                    "(adis16251: 0.025).")
    on_off_hold_s: float = Field(
        default=3000.0, gt=0.0, description="Interval between on-off bias draws (reference: one change per orbit).")
    scale_factor_error: Vector3 = Field(
        default=(0.0, 0.0, 0.0),
        description="G_s - 1 per axis; 0 (ideal) unless stated (adis16251: 1 %, an ASSUMPTION).")
    believed_scale_factor_error: Vector3 | None = Field(
        default=None,
        description="G_s - 1 the flight software corrects for (a calibration's result); null: none (it assumes 0).")
    lsb_deg_s: float = Field(default=0.00458, gt=0.0, description="Sensitivity, one LSB (reference; the flight "
                             "software converts with the nominal scenario's, the part it flies).")
    range_deg_s: float = Field(default=20.0, gt=0.0, description="Measurement range +-range (reference).")
    bartlett_n: int = Field(
        default=32, ge=2, le=128, description="Bartlett filter length N = 2^M, M = 1..7 (reference: N = 32 chosen).")
    sample_time_ms: float = Field(
        default=1000.0 / 256.0,
        description="Internal sample time ts, 3.906-11.718 ms in 1.953 ms steps (reference: 256 Hz chosen).")

    _preset = model_validator(mode="before")(lambda data: merged(data, PRESETS, "gyro"))

    @field_validator("bartlett_n")
    @classmethod
    def _power_of_two(cls, v: int) -> int:
        if v & (v - 1):
            raise ValueError(f"bartlett_n={v} must be a power of 2 (2, 4, ..., 128)")
        return v

    @field_validator("sample_time_ms")
    @classmethod
    def _sample_grid(cls, v: float) -> float:
        steps = round(v / SAMPLE_STEP_MS)
        if not 2 <= steps <= 6 or abs(v - steps * SAMPLE_STEP_MS) > 1.1e-3:
            settings = ", ".join(f"{s * SAMPLE_STEP_MS:.3f}" for s in range(2, 7))
            raise ValueError(f"sample_time_ms={v} must be one of the ADIS16251's settings {settings} ms "
                             "(2 to 6 steps of 1.953125 ms)")
        return v

    @field_validator("scale_factor_error", "believed_scale_factor_error")
    @classmethod
    def _gain_positive(cls, v: Vector3 | None) -> Vector3 | None:
        if v is not None and not all(-0.5 <= e <= 0.5 for e in v):
            raise ValueError(f"scale_factor_error={list(v)}: each axis must lie in [-0.5, 0.5] (a gain error, "
                             "not a different sensor)")
        return v

    @model_validator(mode="after")
    def _range_above_lsb(self):
        if self.range_deg_s <= self.lsb_deg_s:
            raise ValueError(f"range_deg_s={self.range_deg_s} must exceed lsb_deg_s={self.lsb_deg_s}")
        return self

    @model_validator(mode="after")
    def _belief_of_a_fitted_sensor(self):
        if self.believed_scale_factor_error is not None and not self.enabled:
            raise FieldError(("believed_scale_factor_error",), "is a calibration of gyros that are not fitted (enabled: false)")
        return self

    def belief(self) -> dict:
        """What the flight software converts the output code with, boundary units: the stated
        believed scale factor error (else :data:`IDEAL`'s, none) and the part's LSB (design)."""
        stated = self.believed_scale_factor_error
        return {"scale_factor_error": IDEAL["scale_factor_error"] if stated is None else stated,
                "lsb_deg_s": self.lsb_deg_s}


#: the named gyros (adcs.core.presets): the model's defaults are the ADIS16251's figures
_ADIS16251_ERRORS = {
    "noise_std_deg_s": (0.0064, "white noise std at the filtered output (reference section 4, measured)"),
    "in_run_bias_std_deg_s": (0.07, "in-run bias std (reference section 4, measured; datasheet 0.016)"),
    "on_off_bias_std_deg_s": (0.025, "power-cycle bias std (reference section 4, measured; datasheet 0.018)"),
    "scale_factor_error": ((0.01, 0.01, 0.01), "ASSUMPTION: 1 %, a round figure for the gain error the reference "
                           "says exists ('linear but not 1:1', to be calibrated before flight) without giving a value"),
}
PRESETS = catalogue_of(Preset("adis16251", "Analog Devices ADIS16251 rate gyros, N = 32 at 256 Hz (reference section 4)",
                              _ADIS16251_ERRORS | from_defaults(GyroConfig, ("on_off_hold_s", "lsb_deg_s", "range_deg_s",
                                                                             "bartlett_n", "sample_time_ms"))))

#: the flight software's scale-factor belief when the scenario states no calibration: no correction
IDEAL = {"scale_factor_error": (0.0, 0.0, 0.0)}


class GyroParams(NamedTuple):
    """Batched gyro parameters, SI; leading axis N (members), then 3 axes where per axis."""

    enabled: np.ndarray  # (N,) 1.0 fitted, 0.0 not
    scale_factor: np.ndarray  # (N, 3) G_s = 1 + error
    group_delay_s: np.ndarray  # (N,) D = (N_bartlett - 1) ts
    noise_std_rad_s: np.ndarray  # (N, 3)
    in_run_bias_std_rad_s: np.ndarray  # (N, 3)
    on_off_bias_std_rad_s: np.ndarray  # (N, 3)
    on_off_hold_s: np.ndarray  # (N,)
    lsb_rad_s: np.ndarray  # (N, 3)
    max_counts: np.ndarray  # (N, 3) n_max = floor(range / lsb)


def uncalibrated(cfg: GyroConfig | None) -> dict[str, str]:
    """{key: why} of the gyro's true errors the flight software is not told of: a scale factor
    error with no believed_scale_factor_error stated (the bias the filter estimates)."""
    if cfg is None or not cfg.enabled or cfg.believed_scale_factor_error is not None or not any(cfg.scale_factor_error):
        return {}
    return {"scale_factor_error": ("flies uncalibrated: no believed_scale_factor_error is stated, so the flight "
                                   "software applies no scale factor (it assumes 0)")}


def gyro_from_config(cfg: GyroConfig | None, n_members: int) -> GyroParams:
    """Batched parameters from the validated section; None: no gyros (enabled 0, same shapes)."""
    if cfg is None:
        cfg = GyroConfig(enabled=False)
    per_axis = lambda v: batched(np.full(3, v), n_members)  # noqa: E731
    return GyroParams(
        enabled=batched(1.0 if cfg.enabled else 0.0, n_members),
        scale_factor=batched(1.0 + np.asarray(cfg.scale_factor_error), n_members),
        group_delay_s=batched(bartlett_group_delay_s(cfg.bartlett_n, cfg.sample_time_ms * MILLI), n_members),
        noise_std_rad_s=per_axis(cfg.noise_std_deg_s * DEG),
        in_run_bias_std_rad_s=per_axis(cfg.in_run_bias_std_deg_s * DEG),
        on_off_bias_std_rad_s=per_axis(cfg.on_off_bias_std_deg_s * DEG),
        on_off_hold_s=batched(cfg.on_off_hold_s, n_members),
        lsb_rad_s=per_axis(cfg.lsb_deg_s * DEG),
        max_counts=per_axis(math.floor(cfg.range_deg_s / cfg.lsb_deg_s)),
    )


class GyroRecord(NamedTuple):
    """What the gyros record at each frame, (N, T, ...): the output codes and the truth."""

    gyro_counts: np.ndarray
    gyro_valid: np.ndarray
    gyro_bias_b: np.ndarray
    omega_b_true: np.ndarray


GYRO_CHANNELS = (
    ChannelSpec("gyro_counts", (3,), "count", "body",
                "gyro output code (filtered, gain, bias, noise, quantised to the LSB, saturated); 0 when not fitted"),
    ChannelSpec("gyro_valid", (), "1", "-", "1: gyros fitted and read this frame; 0: no gyro reading"),
    ChannelSpec("gyro_bias_b", (3,), "rad/s", "body", "true total bias b_inrun + b_onoff (before the gain G_s)"),
    ChannelSpec("omega_b_true", (3,), "rad/s", "body", "true body rate at the frame (what the gyros sense)"),
)


# ---------------------------------------------------------------------------------------------
# Kernel.
# ---------------------------------------------------------------------------------------------


@njit(cache=True, error_model="numpy")
def gyro_measure_into(params, b, k, row, t_s, key, omega_b, omega_b_dot, record):
    """Member b's gyro output codes at frame k (time t_s, noise key ``key``) from the true rate
    omega_b (3,) and its time derivative omega_b_dot (3,) into record[b, row] (module docstring;
    ``row``: k less the first frame of the record, adcs.fly.simulation.fly_segment).
    Not fitted: reading and bias 0, gyro_valid 0.

    One exit and no exception paths (error_model numpy): in this shape numba prunes the
    reference counting of the parameter and record arrays (see adcs.sensors.magnetometer)."""
    on = params.enabled[b] != 0.0
    j = int(math.floor(t_s / params.on_off_hold_s[b]))
    delay = params.group_delay_s[b]
    for r in range(3):
        record.omega_b_true[b, row, r] = omega_b[r]
        bias = 0.0  # a zero std skips its draw (a Box-Muller normal costs ~25 ns)
        counts = 0.0
        if on:
            if params.in_run_bias_std_rad_s[b, r] != 0.0:
                bias += params.in_run_bias_std_rad_s[b, r] * normal(key, STREAM, IN_RUN_COUNTER + r)
            if params.on_off_bias_std_rad_s[b, r] != 0.0:
                bias += params.on_off_bias_std_rad_s[b, r] * normal(key, STREAM, ON_OFF_COUNTER + 3 * j + r)
            x = params.scale_factor[b, r] * (omega_b[r] - delay * omega_b_dot[r] + bias)
            if params.noise_std_rad_s[b, r] != 0.0:
                x += params.noise_std_rad_s[b, r] * normal(key, STREAM, 3 * k + r)
            limit = params.max_counts[b, r]
            counts = min(max(math.floor(x / params.lsb_rad_s[b, r] + 0.5), -limit), limit)
        record.gyro_counts[b, row, r] = counts
        record.gyro_bias_b[b, row, r] = bias
    record.gyro_valid[b, row] = 1.0 if on else 0.0
