"""Attitude estimation stage of the flight software: what the controller believes.

``estimator: truth`` passes the true attitude and rate through (the explicit idealisation).
``estimator: {type: ekf, ...}`` is the GNB extended Kalman filter (reference section 8; the
arithmetic is in adcs.fsw.ekf): it sees only the sensors' outputs (adcs.sensors), the wheel
tachometers, its own commanded torque and the on-board ephemeris, never the truth. Each frame k:

    1. propagate from t_{k-1} with the tachometer momentum of frame k-1 and the torque the
       commands of frame k-1 deliver through the flight software's model of the wheels' torque
       loops (their specified settling and damping, and torque limit);
    2. update with every sensor that gave a valid reading at t_k (a sensor without one, e.g.
       the sun sensors in umbra, the magnetometer while the radios transmit or the star
       tracker blinded, is skipped), either
         monolithic: all blocks stacked into one update, or
         cascaded (GNB): one update per sensor in ``cascade_order``, each with its own H and
         K at the estimate the previous one left;
    3. the noise set in force is chosen by which sensors gave readings (``noise_conditions``);
    4. at each gyro power cycle the flight software commands (``gyro_power_cycle_s``) the bias
       covariance is reset to its initial value: the on-off bias has been redrawn.

On-board ephemeris: the filter's reference field and sun direction are the flight software's
own models (adcs.fsw.ephemeris: IGRF of a stated degree and epoch on an aged SGP4 element set,
the almanac sun, the on-board clock; each an ASSUMPTION, the source gives none), never the
simulator's truth; their errors add to the sensors' (calibration, noise, albedo).

Recorded (determination outputs): the estimate, the gyro bias estimate, the covariance diagonal,
each sensor's innovation, the sensors used, ``determination_error`` (angle between estimated and
true attitude) with its body-axis components, and the normalised estimation error squared
``nees`` = dx' P^-1 dx of the true error (6 states, or 9 with the gyro bias): a consistent filter
keeps it chi-square distributed with that many degrees of freedom.
"""

from __future__ import annotations

import math
from typing import Literal, NamedTuple

import numpy as np
from numba import njit
from pydantic import Field, field_validator, model_validator

from adcs.actuators.reaction_wheel import drive_from_config
from adcs.core.attitude import quat_from_axis_angle, quat_multiply, quat_multiply_into, quat_to_matrix_into
from adcs.core.batching import batched
from adcs.core.channels import ChannelSpec
from adcs.core.loader import ConfigModel, FieldError
from adcs.core.units import ARCSEC, DEG, MILLI
from adcs.dynamics import physical_inertia
from adcs.fsw.ekf import (
    N_ERROR,
    SENSOR_NAMES,
    cholesky_solve_into,
    kalman_update_into,
    measurement_rows_into,
    propagate_into,
)

ESTIMATOR_TRUTH = 0
ESTIMATOR_EKF = 1
UPDATE_MONOLITHIC = 0
UPDATE_CASCADED = 1

SensorName = Literal["gyro", "magnetometer", "sun_sensors", "star_tracker"]


# --- configuration ------------------------------------------------------------------------------


class ProcessNoiseSpec(ConfigModel):
    """Q of the filter, per control period (reference section 8 gives no values)."""

    torque_mn_m: float = Field(
        0.05, ge=0,
        description="std of the torque the filter's model misses, per frame (wheel torque-loop lag, "
                    "disturbances). ASSUMPTION: 0.05 mN m, a quarter of the 2 mN m wheel limit's order of "
                    "the lag error during a slew")
    attitude_deg: float = Field(0.001, ge=0, description="attitude random walk per frame. ASSUMPTION: 0.001 deg")
    gyro_bias_deg_s: float = Field(
        0.0005, ge=0, description="gyro bias random walk per frame. ASSUMPTION: 5e-4 deg/s, so the filter follows "
                                  "the power-cycle bias changes")


class MeasurementSigmaSpec(ConfigModel):
    """R of the filter: one standard deviation per measurement component."""

    gyro_deg_s: float = Field(
        0.007, gt=0, description="ASSUMPTION: the ADIS16251's 0.0064 deg/s noise with its 0.0046 deg/s LSB (reference section 4)")
    magnetometer_deg: float = Field(
        1.0, gt=0, description="field direction. ASSUMPTION: 1 deg, calibration residuals dominate the noise")
    sun_sensors_deg: float = Field(
        0.2, gt=0, description="FSS sun direction. ASSUMPTION: 0.2 deg, about half the 0.37 deg pixel near boresight")
    star_tracker_arcsec: float = Field(70.0, gt=0, description="per axis (reference section 4: 70 arcsec)")

    def radians(self) -> np.ndarray:
        """(4,) sigmas in SI, in the order of adcs.fsw.ekf.SENSOR_NAMES."""
        return np.array([self.gyro_deg_s * DEG, self.magnetometer_deg * DEG, self.sun_sensors_deg * DEG,
                         self.star_tracker_arcsec * ARCSEC])


#: measurement_sigma key -> the sensor it is the noise of
SIGMA_SENSOR = {"gyro_deg_s": "gyro", "magnetometer_deg": "magnetometer", "sun_sensors_deg": "sun_sensors",
                "star_tracker_arcsec": "star_tracker"}


class PartialSigmaSpec(ConfigModel):
    """Measurement sigmas that replace the base ones under a noise condition."""

    gyro_deg_s: float | None = Field(None, gt=0)
    magnetometer_deg: float | None = Field(None, gt=0)
    sun_sensors_deg: float | None = Field(None, gt=0)
    star_tracker_arcsec: float | None = Field(None, gt=0)


class NoiseCondition(ConfigModel):
    """A noise set used while every sensor in ``sensors_off`` gives no reading (the reference's
    tuning variant 'noise switched by which sensors are on'); the first condition that matches wins."""

    sensors_off: list[SensorName] = Field(min_length=1)
    process_noise: ProcessNoiseSpec | None = Field(None, description="replaces the base Q; absent: the base Q")
    measurement_sigma: PartialSigmaSpec = PartialSigmaSpec()


class RotationSpec(ConfigModel):
    """A rotation by angle_deg about a (non-zero) axis."""

    axis: tuple[float, float, float]
    angle_deg: float

    @field_validator("axis")
    @classmethod
    def _nonzero(cls, v):
        if not 1e-12 <= math.sqrt(sum(c * c for c in v)) <= 1e150:
            raise ValueError(f"axis must be a non-zero vector of moderate length, got {list(v)}")
        return v

    def quaternion(self) -> np.ndarray:
        axis = np.asarray(self.axis, dtype=float)
        return quat_from_axis_angle(axis / np.linalg.norm(axis), self.angle_deg * DEG)


class EkfInitialSpec(ConfigModel):
    """The filter's first estimate and its uncertainty."""

    attitude_error: RotationSpec | None = Field(
        None, description="the first estimate is the scenario's stated initial attitude (the nominal's: a dispersed "
                          "member's truth is not known) turned by this rotation (about a body axis); absent: that attitude")
    rate_deg_s: tuple[float, float, float] = Field(
        (0.0, 0.0, 0.0), description="first rate estimate (the flight software does not know the initial rate)")
    attitude_sigma_deg: float = Field(30.0, gt=0)
    rate_sigma_deg_s: float = Field(1.0, gt=0)
    gyro_bias_sigma_deg_s: float = Field(0.1, gt=0, description="ASSUMPTION: about the in-run plus on-off bias std")


class EkfConfig(ConfigModel):
    """The GNB extended Kalman filter (reference section 8; module docstring of adcs.fsw.estimator)."""

    type: Literal["ekf"]
    update: Literal["cascaded", "monolithic"] = Field(
        "cascaded", description="cascaded: one update per sensor (the GNB filter); monolithic: one stacked update")
    cascade_order: list[SensorName] | None = Field(
        None, description="order of the cascaded updates; absent: the reference's y order (magnetometer, sun "
                          "sensors, gyro, star tracker) of the sensors fitted")
    estimate_gyro_bias: bool = Field(True, description="three gyro-bias states (a documented extension of [omega; q]); "
                                     "the default applies only with gyros fitted (without them there is no bias to "
                                     "estimate; stating true then is refused)")
    inertia_kg_m2: tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]] | None = Field(
        None, description="the flight software's inertia belief; absent: the spacecraft's")
    gyro_power_cycle_s: float | None = Field(
        None, gt=0, description="period of the gyro power cycles the flight software commands (the gyros' "
                                "on_off_hold_s): at each, the filter resets its gyro-bias covariance to the initial "
                                "one, since the on-off bias is redrawn; absent: the filter is not told")
    propagation_substeps: int = Field(4, ge=1, le=100, description="RK4 steps of the filter's model per control period")
    process_noise: ProcessNoiseSpec = ProcessNoiseSpec()
    measurement_sigma: MeasurementSigmaSpec = MeasurementSigmaSpec()
    noise_conditions: list[NoiseCondition] = Field(default_factory=list)
    initial: EkfInitialSpec = EkfInitialSpec()

    @field_validator("inertia_kg_m2")
    @classmethod
    def _physical_inertia(cls, v):
        problem = None if v is None else physical_inertia(v)
        if problem:
            raise ValueError(problem)
        return v

    @model_validator(mode="after")
    def _order(self):
        if self.cascade_order is not None and self.update != "cascaded":
            raise FieldError(("cascade_order",), f"orders the cascaded updates: it does not apply to update: {self.update}")
        if self.cascade_order == []:
            raise FieldError(("cascade_order",), "is empty: list the sensors in their update order, or omit it for the reference's order")
        named = [(("cascade_order", j), name, self.cascade_order[:j]) for j, name in enumerate(self.cascade_order or [])]
        named += [(("noise_conditions", i, "sensors_off", j), name, c.sensors_off[:j])
                  for i, c in enumerate(self.noise_conditions) for j, name in enumerate(c.sensors_off)]
        for where, name, before in named:
            if name in before:
                raise FieldError(where, f"{name!r} is listed twice")
        for j, later in enumerate(self.noise_conditions):
            for i, earlier in enumerate(self.noise_conditions[:j]):
                if set(earlier.sensors_off) <= set(later.sensors_off):
                    raise FieldError(("noise_conditions", j, "sensors_off"),
                                     f"can never apply: noise_conditions[{i}] (sensors_off {earlier.sensors_off}) matches "
                                     "whenever this one does, and the first condition that matches wins")
        return self

    def sensors_named(self) -> list[tuple[tuple, str]]:
        """(where, sensor name) of every sensor this section names: the cascade order, the noise
        conditions, and the measurement sigmas and gyro settings it states (for the check that each is fitted)."""
        named = [(("cascade_order", j), name) for j, name in enumerate(self.cascade_order or [])]
        for i, condition in enumerate(self.noise_conditions):
            named += [(("noise_conditions", i, "sensors_off", j), name) for j, name in enumerate(condition.sensors_off)]
            named += [(("noise_conditions", i, "measurement_sigma", key), SIGMA_SENSOR[key])
                      for key in sorted(condition.measurement_sigma.model_fields_set)]
        named += [(("measurement_sigma", key), SIGMA_SENSOR[key]) for key in sorted(self.measurement_sigma.model_fields_set)]
        named += [((key,), "gyro") for key in ("gyro_power_cycle_s", "estimate_gyro_bias")
                  if key in self.model_fields_set and getattr(self, key) not in (None, False)]
        return named


def default_order(fitted: list[str]) -> list[str]:
    """The reference's measurement-vector order (y = [b_b; s_b; w_b] or [b_b; s_b; q]) of the fitted sensors."""
    return [name for name in ("magnetometer", "sun_sensors", "gyro", "star_tracker") if name in fitted]


# --- kernel parameters --------------------------------------------------------------------------


class EstimatorParams(NamedTuple):
    kind: int  # ESTIMATOR_TRUTH or ESTIMATOR_EKF
    update: int  # UPDATE_MONOLITHIC or UPDATE_CASCADED
    order: np.ndarray  # (4,) sensor codes in update order, -1 past the used ones (int64, shared)
    bias_on: bool
    n_steps: int  # RK4 steps per period
    power_cycle_s: float  # gyro power-cycle period known to the flight software (inf: none)
    inertia_b: np.ndarray  # (N, 3, 3) belief
    inertia_inv_b: np.ndarray  # (N, 3, 3)
    rotor_inertia: np.ndarray  # (N, W)
    wheel_axes_b: np.ndarray  # (N, W, 3)
    wheel_lag_on: np.ndarray  # (N, W) the wheels' torque loops as the flight software models them,
    wheel_lag_phi: np.ndarray  # (N, W, 2, 2)   discretised over one propagation step
    wheel_lag_gamma: np.ndarray  # (N, W, 2)      (adcs.actuators.reaction_wheel)
    wheel_lag_mean_state: np.ndarray  # (N, W, 2)
    wheel_lag_mean_input: np.ndarray  # (N, W)
    wheel_max_torque: np.ndarray  # (N, W) N m
    condition_of_pattern: np.ndarray  # (16,) int64: noise set for each valid-sensor bit pattern
    sigma_meas: np.ndarray  # (N, C, 4) rad or rad/s per SENSOR code
    sigma_process: np.ndarray  # (N, C, 3) [torque N m, attitude rad, bias rad/s]
    x0: np.ndarray  # (N, 10) first estimate [omega, q, beta]
    p0: np.ndarray  # (N, 9, 9)


def noise_sets(cfg: EkfConfig):
    """(condition_of_pattern (16,), sigma_meas (C, 4), sigma_process (C, 3)); set 0 is the base."""
    def process(spec):
        return np.array([spec.torque_mn_m * MILLI, spec.attitude_deg * DEG, spec.gyro_bias_deg_s * DEG])

    base = cfg.measurement_sigma.radians()
    meas, proc = [base], [process(cfg.process_noise)]
    for cond in cfg.noise_conditions:
        merged = cfg.measurement_sigma.model_copy(update={k: v for k, v in cond.measurement_sigma.model_dump().items() if v is not None})
        meas.append(merged.radians())
        proc.append(process(cond.process_noise or cfg.process_noise))
    lookup = np.zeros(16, dtype=np.int64)
    for pattern in range(16):
        for c, cond in enumerate(cfg.noise_conditions, start=1):
            if all(not pattern & (1 << SENSOR_NAMES.index(name)) for name in cond.sensors_off):
                lookup[pattern] = c
                break
    return lookup, np.array(meas), np.array(proc)


def estimator_from_config(flight_software, sensors, wheels, plant_one, q_initial, n_members: int) -> EstimatorParams:
    """From the validated ``flight_software.estimator``, ``spacecraft.sensors`` and
    ``spacecraft.wheels``; ``plant_one`` is the nominal RigidBodyWheels (its inertia, rotors and
    axes are the default belief; the wheels' torque loops, as specified, are the model of them)."""
    cfg = flight_software.estimator
    fitted = sensors.fitted()
    n = n_members
    if cfg == "truth":
        cfg_ekf, kind = EkfConfig(type="ekf"), ESTIMATOR_TRUTH
        order = []
    else:
        cfg_ekf, kind = cfg, ESTIMATOR_EKF
        order = cfg.cascade_order or default_order(fitted)  # fitted sensors only (checked by the scenario schema)
    inertia = plant_one.inertia_b if cfg_ekf.inertia_kg_m2 is None else np.array(cfg_ekf.inertia_kg_m2, dtype=float)
    lookup, sigma_meas, sigma_process = noise_sets(cfg_ekf)
    init = cfg_ekf.initial
    q0 = np.asarray(q_initial, dtype=float)
    if init.attitude_error is not None:
        q0 = quat_multiply(init.attitude_error.quaternion(), q0)
    x0 = np.concatenate([np.asarray(init.rate_deg_s) * DEG, q0, np.zeros(3)])
    bias_on = bool(cfg_ekf.estimate_gyro_bias) and "gyro" in fitted  # no gyros: no bias states
    p0 = np.diag(np.concatenate([
        np.full(3, (init.rate_sigma_deg_s * DEG) ** 2), np.full(3, (init.attitude_sigma_deg * DEG) ** 2),
        np.full(3, (init.gyro_bias_sigma_deg_s * DEG) ** 2 if bias_on else 0.0),
    ]))
    if not bias_on:
        sigma_process[:, 2] = 0.0
    codes = [SENSOR_NAMES.index(name) for name in order]
    lag = drive_from_config(wheels, n, flight_software.control_period_s / cfg_ekf.propagation_substeps)
    return EstimatorParams(
        kind=kind,
        update=UPDATE_CASCADED if cfg_ekf.update == "cascaded" else UPDATE_MONOLITHIC,
        order=np.array(codes + [-1] * (4 - len(codes)), dtype=np.int64),
        bias_on=bias_on,
        n_steps=int(cfg_ekf.propagation_substeps),
        power_cycle_s=float(cfg_ekf.gyro_power_cycle_s or np.inf),
        inertia_b=batched(inertia, n),
        inertia_inv_b=batched(np.linalg.inv(inertia), n),
        rotor_inertia=batched(plant_one.rotor_inertia, n),
        wheel_axes_b=batched(plant_one.wheel_axes_b, n),
        wheel_lag_on=lag.lag_on,
        wheel_lag_phi=lag.lag_phi,
        wheel_lag_gamma=lag.lag_gamma,
        wheel_lag_mean_state=lag.lag_mean_state,
        wheel_lag_mean_input=lag.lag_mean_input,
        wheel_max_torque=lag.max_torque,
        condition_of_pattern=lookup,
        sigma_meas=batched(sigma_meas, n),
        sigma_process=batched(sigma_process, n),
        x0=batched(x0, n),
        p0=batched(p0, n),
    )


# --- record -------------------------------------------------------------------------------------


class EstimateRecord(NamedTuple):
    q_bi_est: np.ndarray
    omega_b_est: np.ndarray
    gyro_bias_est: np.ndarray
    covariance_diag: np.ndarray
    innovation: np.ndarray
    sensors_used: np.ndarray
    determination_error: np.ndarray
    determination_error_b: np.ndarray
    nees: np.ndarray


ESTIMATE_CHANNELS = (
    ChannelSpec("q_bi_est", (4,), "1", "inertial->body", "estimated attitude quaternion the controller uses"),
    ChannelSpec("omega_b_est", (3,), "rad/s", "body", "estimated body rate the controller uses"),
    ChannelSpec("gyro_bias_est", (3,), "rad/s", "body", "estimated gyro bias (0 without bias states or the EKF)"),
    ChannelSpec("covariance_diag", (9,), "mixed", "body",
                "EKF covariance diagonal: rate (rad/s)^2, attitude (rad)^2, gyro bias (rad/s)^2; 0 for truth"),
    ChannelSpec("innovation", (4, 3), "mixed", "body",
                "residual before each sensor's update, rows gyro (rad/s), magnetometer, sun (unit vector), "
                "star tracker (rad); 0 when the sensor was not used"),
    ChannelSpec("sensors_used", (), "1", "-", "bit pattern of the sensors used: 1 gyro, 2 magnetometer, 4 sun, 8 star tracker"),
    ChannelSpec("determination_error", (), "rad", "-", "angle between the estimated and the true attitude"),
    ChannelSpec("determination_error_b", (3,), "rad", "body", "rotation vector from the estimated to the true attitude"),
    ChannelSpec("nees", (), "1", "-", "normalised estimation error squared dx' P^-1 dx (6 or 9 states); 0 for truth"),
)


# --- kernels ------------------------------------------------------------------------------------


@njit(cache=True)
def true_error_into(x_est, omega_true, q_true, beta_true, q_tmp, out):
    """The true error state [omega - omega_est, d_theta, beta - beta_est] (9,), d_theta the
    rotation vector of q_true (x) q_est^-1 (its angle is returned); q_tmp (2, 4) scratch."""
    q_inv = q_tmp[0]
    dq = q_tmp[1]
    q_inv[0], q_inv[1], q_inv[2], q_inv[3] = -x_est[3], -x_est[4], -x_est[5], x_est[6]
    quat_multiply_into(q_true, q_inv, dq)
    if dq[3] < 0.0:
        for i in range(4):
            dq[i] = -dq[i]
    s = math.sqrt(dq[0] * dq[0] + dq[1] * dq[1] + dq[2] * dq[2])
    angle = 2.0 * math.atan2(s, dq[3])
    scale = angle / s if s > 0.0 else 2.0
    for i in range(3):
        out[i] = omega_true[i] - x_est[i]
        out[3 + i] = scale * dq[i]
        out[6 + i] = beta_true[i] - x_est[7 + i]
    return angle


@njit(cache=True)
def estimate_into(params, b, k, row, period_s, x_truth, beta_true, z, ref_i, valid, tau_cmd_prev, wheel_speed_prev, work,
                  lag_belief, u_steps, q_bi_est, omega_b_est, record):
    """Frame k of member b's estimator: writes q_bi_est, omega_b_est and the record's channels at
    row ``row`` (k less the first frame of the record, adcs.fly.simulation.fly_segment).

    z (4, 4): each sensor's measurement at t_k in SENSOR order (directions unit), ref_i (4, 3)
    the on-board inertial references (field direction, sun), valid (4,) booleans; tau_cmd_prev
    and wheel_speed_prev: the wheel torque commands and the tachometer readings of frame k - 1.
    ``work`` is adcs.fsw.ekf.workspace(); lag_belief (W, 2) the modelled torque-loop states and
    u_steps (n_steps, 3) scratch for the modelled body torque per step (:func:`wheel_torques_into`);
    at k = 0 the filter is initialised from params.
    """
    if params.kind == 0:  # ESTIMATOR_TRUTH
        for i in range(3):
            omega_b_est[i] = x_truth[i]
        for i in range(4):
            q_bi_est[i] = x_truth[3 + i]
        record.q_bi_est[b, row] = q_bi_est
        record.omega_b_est[b, row] = omega_b_est
        return
    x, P, F, Phi, tmp, r, H, R_diag, S, PHt, K, step, rk4, q_tmp, C = work
    pattern = _pattern(params, valid)
    if k == 0:
        x[:] = params.x0[b]
        P[:, :] = params.p0[b]
    else:
        _propagate_frame(params, b, k, period_s, pattern, tau_cmd_prev, wheel_speed_prev, x, P, F, Phi, step, tmp, rk4,
                         q_tmp, lag_belief, u_steps)
    sm = params.sigma_meas[b, params.condition_of_pattern[pattern]]
    _update_frame(params.update, params.order, sm, z, ref_i, valid, x, P, tmp, r, H, R_diag, S, PHt, K, q_tmp, C,
                  record.innovation[b, row])
    for i in range(3):
        omega_b_est[i] = x[i]
        record.gyro_bias_est[b, row, i] = x[7 + i]
    for i in range(4):
        q_bi_est[i] = x[3 + i]
    for i in range(N_ERROR):
        record.covariance_diag[b, row, i] = P[i, i]
    record.q_bi_est[b, row] = q_bi_est
    record.omega_b_est[b, row] = omega_b_est
    record.sensors_used[b, row] = pattern
    _record_true_error(params.bias_on, b, row, x_truth, beta_true, x, P, r, S, PHt, q_tmp, record.determination_error,
                       record.determination_error_b, record.nees)


@njit(cache=True, inline="always")
def _propagate_frame(params, b, k, period_s, pattern, tau_cmd_prev, wheel_speed_prev, x, P, F, Phi, step, tmp, rk4, q_tmp,
                     lag_belief, u_steps):
    """Step 1 (and 4): propagate from t_{k-1} with the tachometer momentum and the modelled
    delivered torque of frame k - 1; reset the bias covariance at a gyro power cycle."""
    h_w = q_tmp[0, 0:3]
    h_w[:] = 0.0
    for i in range(params.rotor_inertia.shape[1]):
        hw = params.rotor_inertia[b, i] * wheel_speed_prev[i]
        for j in range(3):
            h_w[j] += hw * params.wheel_axes_b[b, i, j]
    sp = params.sigma_process[b, params.condition_of_pattern[pattern]]
    tau = q_tmp[1, 0:3]
    tau[:] = sp[0]
    wheel_torques_into(params, b, tau_cmd_prev, lag_belief, u_steps)
    propagate_into(x, P, period_s, params.n_steps, params.inertia_b[b], params.inertia_inv_b[b], h_w, u_steps,
                   tau, sp[1], sp[2], F, Phi, step, tmp, rk4)
    if params.bias_on and math.floor(k * period_s / params.power_cycle_s) > math.floor((k - 1) * period_s / params.power_cycle_s):
        for i in range(6, N_ERROR):  # the gyros were power-cycled: their bias is new
            for j in range(N_ERROR):
                P[i, j] = params.p0[b, i, j]
                P[j, i] = params.p0[b, j, i]


@njit(cache=True, inline="always")
def _update_frame(update, order, sm, z, ref_i, valid, x, P, tmp, r, H, R_diag, S, PHt, K, q_tmp, C, innovation):
    """Step 2: update with every valid sensor, monolithic (all blocks stacked at the prior) or
    cascaded (one update per sensor in cascade order, each at the estimate the previous left);
    records each block's innovation. Takes the arrays it reads one by one: numba
    reference-counts every array an inlined helper binds (whole tuples cost the flight 4 %)."""
    if update == 0:  # UPDATE_MONOLITHIC
        quat_to_matrix_into(x[3:7], C)
        m = 0
        for j in range(4):
            s = order[j]
            if s >= 0 and valid[s]:
                measurement_rows_into(s, x, C, z[s], ref_i[s], q_tmp, r, H, m)
                for i in range(3):
                    R_diag[m + i] = sm[s] * sm[s]
                    innovation[s, i] = r[m + i]
                m += 3
        if m > 0:
            kalman_update_into(x, P, r, H, R_diag, m, S, PHt, K, tmp, q_tmp)
    else:  # UPDATE_CASCADED
        for j in range(4):
            s = order[j]
            if s >= 0 and valid[s]:
                quat_to_matrix_into(x[3:7], C)
                measurement_rows_into(s, x, C, z[s], ref_i[s], q_tmp, r, H, 0)
                for i in range(3):
                    R_diag[i] = sm[s] * sm[s]
                    innovation[s, i] = r[i]
                kalman_update_into(x, P, r, H, R_diag, 3, S, PHt, K, tmp, q_tmp)


@njit(cache=True, inline="always")
def _record_true_error(bias_on, b, row, x_truth, beta_true, x, P, r, S, PHt, q_tmp, determination_error,
                       determination_error_b, nees):
    """The truth comparison, recorded only (the filter never reads it): the determination error
    and its body components, and the NEES dx' P^-1 dx of the true error (6 or 9 states)."""
    e = r[0:N_ERROR]
    angle = true_error_into(x, x_truth[0:3], x_truth[3:7], beta_true, q_tmp, e)
    determination_error[b, row] = angle
    for i in range(3):
        determination_error_b[b, row, i] = e[3 + i]
    n_states = N_ERROR if bias_on else 6
    for i in range(n_states):
        PHt[i, 0] = e[i]
        for j in range(n_states):
            S[i, j] = P[i, j]
    if cholesky_solve_into(S, PHt, n_states, 1):  # PHt[:, 0] <- P^-1 e
        acc = 0.0
        for i in range(n_states):
            acc += e[i] * PHt[i, 0]
        nees[b, row] = acc
    else:
        nees[b, row] = np.nan


@njit(cache=True)
def wheel_torques_into(params, b, tau_cmd, lag_belief, u_steps):
    """The body torque the flight software expects in each propagation step of a frame: the held
    commands through its model of the wheels' torque loops (the substep mean of the lag output,
    exact for a held input; adcs.actuators.reaction_wheel), clipped to the wheels' limit; the
    body feels u = -sum_i a_i tau_i. Advances the modelled loop states lag_belief (W, 2)."""
    for j in range(u_steps.shape[0]):
        u_steps[j, 0] = u_steps[j, 1] = u_steps[j, 2] = 0.0
        for i in range(tau_cmd.shape[0]):
            if params.wheel_lag_on[b, i] != 0.0:
                s0, s1 = lag_belief[i, 0], lag_belief[i, 1]
                m = params.wheel_lag_mean_state[b, i]
                t = m[0] * s0 + m[1] * s1 + params.wheel_lag_mean_input[b, i] * tau_cmd[i]
                phi, gamma = params.wheel_lag_phi[b, i], params.wheel_lag_gamma[b, i]
                lag_belief[i, 0] = phi[0, 0] * s0 + phi[0, 1] * s1 + gamma[0] * tau_cmd[i]
                lag_belief[i, 1] = phi[1, 0] * s0 + phi[1, 1] * s1 + gamma[1] * tau_cmd[i]
            else:
                t = tau_cmd[i]
            limit = params.wheel_max_torque[b, i]
            t = min(max(t, -limit), limit)
            for r in range(3):
                u_steps[j, r] -= params.wheel_axes_b[b, i, r] * t


@njit(cache=True, inline="always")
def _pattern(params, valid):
    """Bit pattern of the sensors used this frame (bit = SENSOR code)."""
    pattern = 0
    for j in range(4):
        s = params.order[j]
        if s >= 0 and valid[s]:
            pattern |= 1 << s
    return pattern
