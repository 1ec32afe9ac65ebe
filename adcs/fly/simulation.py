"""The frame loop: a fixed pipeline of stage kernels at the control period, RK4 substeps in
between, batch first.

One call flies a whole batch (a single run is a batch of one). For every member and every
control frame k (t_k = k T) the stages run in this order, each a small numba kernel owned by
the package of its model:

    1. truth: record the plant state at t_k                                  (adcs.dynamics)
    2. flight software, from its own belief only:
         measure   -> rate, field, sun vector from the raw outputs          (adcs.fsw.measurement)
         estimate  -> q_bi_est, omega_b_est  (``truth``: the plant state)   (adcs.fsw.estimator)
         target    -> q_ti from the schedule                                (adcs.fsw.guidance)
       (guidance, schedules and laws on the on-board clock t_ob and position: adcs.fsw.ephemeris)
         control   -> q_bt, u_b, wheel torque commands                      (adcs.fsw.control)
    3. the commands are held (zero-order hold) over the frame; n_sub RK4 substeps integrate
       the plant (adcs.dynamics), with at each substep start the delivered motor torque (the
       wheels' torque loops advance with the substep; adcs.actuators.reaction_wheel) and the
       external torque: the scheduled one plus, with
       an environment, the disturbance torques from the actual attitude (adcs.environment.stage).

Each model contributes a parameter tuple (SI arrays with a leading batch axis N, built by its
``from_config``), and each stage a record tuple with its channel specifications
(adcs.core.channels): :class:`FlightInputs` and adcs.stages.FlightRecord (derived from the stage
table) gather them. The kernel takes each tuple as its own argument, bound by name
(:func:`kernel_arguments`), and calls the model kernels from the frame loop itself: numba
reference-counts every array a helper's arguments bind, and a helper per stage ran the loop at
0.6x its speed (measured), so helpers hold only glue that binds few arrays.

Why numba: Python's per-call overhead (about 1 us per numpy call, tens per RK4 substep) caps a
per-step loop of small numpy calls at a few hundred simulated seconds per wall-second. The loop
is one ``njit`` kernel (cached on disk so a second process pays no compilation; members spread
over threads, see :func:`fly`), built from the same single-member model kernels the rest of the
package calls.
There is no second, slow implementation of any model.

Everything is recorded on the frame grid (T = n_frames + 1 samples, the last one at the end of
the run); commands and the frame-mean delivered wheel torque of the last sample are those the
flight software would issue there (they are not applied).

A run is resumable at any frame: what the loop carries from frame to frame is an explicit
:class:`FlightState`, and :func:`fly_segment` flies frames k0..k1 from one into a record of
k1 - k0 samples. :func:`fly` is one segment over the whole run; a long run is many
(adcs.fly.segments, adcs.fly.stream), bit for bit the same.
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor
from typing import NamedTuple

import numpy as np
from numba import njit

from adcs.actuators.magnetorquer import MagnetorquerParams, magnetorquer_torque, saturate_dipole_into
from adcs.actuators.reaction_wheel import WheelDrive, member_drive, wheel_motor_torque_into, wheel_speed_reading_into
from adcs.core.attitude import error_quaternion_into, rotate_into
from adcs.dynamics import RigidBodyWheels, member_plant, rk4_step_into
from adcs.environment.albedo import AlbedoCells
from adcs.environment.disturbances import DisturbanceParams
from adcs.environment.stage import EnvironmentArrays, ExternalTorque, environment_torques_into, external_torque_into
from adcs.fsw.control import ControllerParams, control_into
from adcs.fsw.ekf import SENSOR_GYRO, SENSOR_MAGNETOMETER, SENSOR_STAR_TRACKER, SENSOR_SUN, workspace as ekf_workspace
from adcs.fsw.ephemeris import OnboardEphemeris
from adcs.fsw.estimator import EstimatorParams, estimate_into
from adcs.fsw.guidance import TargetParams, target_into, target_workspace
from adcs.fsw.measurement import (
    GyroCalibration,
    MagnetometerCalibration,
    SunCalibration,
    gyro_rate_into,
    magnetometer_field_into,
    sun_vector_into,
)
from adcs.fsw.modes import MODE_ACTIVE, MODE_DETUMBLE, ModeSchedule, mode_at
from adcs.fsw.momentum import MomentumLawParams, momentum_law_into
from adcs.sensors.gyro import GyroParams, gyro_measure_into
from adcs.sensors.magnetometer import MagnetometerParams, magnetometer_measure_into
from adcs.sensors.star_tracker import StarTrackerParams, star_tracker_measure_into
from adcs.sensors.sun_sensors import SunSensorParams, sun_sensors_measure_into
from adcs.stages import FlightRecord, allocate_record, fitted_stages, recorded_stages


class Timing(NamedTuple):
    frame_s: float  # control period
    n_frames: int
    n_sub: int  # RK4 substeps per frame


class FlightInputs(NamedTuple):
    """Everything the kernel reads, one parameter tuple per model. SI units."""

    timing: Timing
    member_keys: np.ndarray  # (N,) uint64 noise keys (adcs.core.noise.member_keys)
    x0: np.ndarray  # (N, 7 + W) initial [omega_b, q_bi, Omega]
    plant: RigidBodyWheels  # (N, ...) arrays
    drive: WheelDrive  # (N, W) arrays
    estimator: EstimatorParams
    targets: TargetParams
    controller: ControllerParams
    external: ExternalTorque
    environment: EnvironmentArrays  # (T, ...) shared by the batch
    disturbances: DisturbanceParams  # shared; each member's own inertia is used for gravity gradient
    gyro: GyroParams
    magnetometer: MagnetometerParams
    star_tracker: StarTrackerParams
    sun_sensors: SunSensorParams
    albedo: AlbedoCells  # (T, M, ...) shared by the batch
    magnetorquers: MagnetorquerParams
    momentum_law: MomentumLawParams
    modes: ModeSchedule
    gyro_calibration: GyroCalibration  # the flight software's conversions of the raw outputs (adcs.fsw.measurement)
    magnetometer_calibration: MagnetometerCalibration
    sun_calibration: SunCalibration
    ephemeris: OnboardEphemeris  # (T, ...) the flight software's own orbit, field and sun, shared by the batch

    def active_stages(self) -> set[str]:
        """Stages that record (:func:`recorded_stages`)."""
        return recorded_stages(fitted_stages(self))

    @property
    def n_members(self) -> int:
        return self.x0.shape[0]

    @property
    def n_wheels(self) -> int:
        return self.x0.shape[1] - 7


class FlightState(NamedTuple):
    """What the frame loop carries from one frame to the next, per member (leading batch axis N):
    at a frame boundary this and the frame number are the whole of a run's past, so a run
    flown in segments (:func:`fly_segment`) continues exactly where the previous one stopped.
    Everything else the loop keeps is scratch, written before it is read within a frame; the
    sensors hold no state (their noise is keyed by the frame number, adcs.core.noise), nor does the
    environment (precomputed from time alone)."""

    x: np.ndarray  # (N, 7 + W) plant state [omega_b, q_bi, Omega] at the next frame
    omega_prev: np.ndarray  # (N, 3) body rate at the start of the last substep (the gyros' filter delay)
    integral: np.ndarray  # (N, 3) the controller's integral state p (PID)
    q_prev: np.ndarray  # (N, 4) the previous frame's target (sign continuity)
    lag_state: np.ndarray  # (N, W, 2) the wheels' torque loops [tau_l, dtau_l/dt]
    fsw_lag: np.ndarray  # (N, W, 2) the estimator's model of those loops
    tau_cmd_prev: np.ndarray  # (N, W) the previous frame's wheel torque commands (the estimator's propagation)
    wheel_prev: np.ndarray  # (N, W) the previous frame's tachometer readings (idem)
    law_memory: np.ndarray  # (N, 4) B-dot's last valid field reading [t, b_b] (adcs.fsw.momentum)
    ekf_x: np.ndarray  # (N, 10) the filter's nominal state (adcs.fsw.ekf)
    ekf_p: np.ndarray  # (N, 9, 9) its covariance
    indices: np.ndarray  # (N, 4) int64 schedule rows in force: target, command, external torque, mode


def initial_state(inputs: FlightInputs) -> FlightState:
    """The state before frame 0: the initial plant state, everything else at rest (the filter
    is initialised at frame 0 from its own parameters, adcs.fsw.estimator)."""
    x0 = inputs.x0
    n, w = inputs.n_members, inputs.n_wheels
    x_ekf, p_ekf = ekf_workspace()[:2]
    return FlightState(
        x=x0.copy(), omega_prev=x0[:, 0:3].copy(), integral=np.zeros((n, 3)), q_prev=x0[:, 3:7].copy(),
        lag_state=np.zeros((n, w, 2)), fsw_lag=np.zeros((n, w, 2)), tau_cmd_prev=np.zeros((n, w)),
        wheel_prev=np.zeros((n, w)), law_memory=np.tile([-np.inf, 0.0, 0.0, 0.0], (n, 1)),
        ekf_x=np.zeros((n, x_ekf.size)), ekf_p=np.zeros((n, *p_ekf.shape)), indices=np.full((n, 4), -1, dtype=np.int64),
    )


@njit(cache=True, error_model="numpy")
def fly_member_kernel(b, k0, k1, timing, member_keys, x0, plant, drive, estimator, targets, controller, external, environment,
                disturbances, gyro, magnetometer, star_tracker, sun_sensors, albedo, magnetorquers, momentum_law, modes,
                gyro_calibration, magnetometer_calibration, sun_calibration, ephemeris, state, truth_rec, estimate_rec, target_rec,
                control_rec, wheels_rec, loads_rec, environment_rec, gyro_rec, magnetometer_rec, star_tracker_rec, sun_sensors_rec,
                gyro_rate_rec, magnetic_field_rec, sun_vector_rec, magnetorquers_rec, modes_rec):
    """Frames k0 <= k < k1 of member b from ``state`` (advanced in place), frame k at row j = k - k0 (adcs.fly.segments)."""
    plant_b, drive_b, disturbances_b = _member_models(plant, drive, disturbances, b)
    x, omega_prev, integral, q_prev, lag_state, fsw_lag, tau_cmd_prev, wheel_prev, law_memory, ekf_work = _member_state(state, b)
    q_hold, q_bi_est, omega_b_est, q_ti, q_bt, u_b, omega_t_t, m_cmd, dipole, tau_cmd, target_work = _fsw_workspace(x0, b)
    z_meas, ref_i, meas_valid, bias_true, fsw_torque_steps = _measurement_workspace(estimator.n_steps)
    x_next, rk4, tau_motor, tau_applied, tau_sum, tau_ext, omega_dot, b_body, scratch, torques, c_bi = _actuator_workspace(x0.shape[1] - 7)
    gyro_on, mag_on, st_on = gyro.enabled[b] != 0.0, magnetometer.enabled[b] != 0.0, star_tracker.enabled[b] != 0.0
    i_target, i_command, i_ext, i_mode = state.indices[b, 0], state.indices[b, 1], state.indices[b, 2], state.indices[b, 3]
    key, dt, env, mtq_torque = member_keys[b], timing.frame_s / timing.n_sub, environment, magnetorquers_rec.torque_mtq_b
    for k in range(k0, k1):
        j, t_k, t_ob = k - k0, k * timing.frame_s, ephemeris.t_s[k - k0]  # true time; the flight software's clock
        truth_rec.omega_b[b, j], truth_rec.q_bi[b, j], truth_rec.wheel_speed[b, j] = x[0:3], x[3:7], x[7:]
        wheel_speed_reading_into(drive_b, key, k, x[7:], t_k, wheels_rec.wheel_speed_meas[b, j])
        if gyro_on:
            _rate_change(x, omega_prev, k, dt, omega_dot)
            gyro_measure_into(gyro, b, k, j, t_k, key, x[0:3], omega_dot, gyro_rec)
        if mag_on:
            magnetometer_measure_into(magnetometer, b, k, j, t_k, key, x[3:7], env.b_i_t[j], magnetometer_rec)
        if st_on:
            star_tracker_measure_into(star_tracker, b, k, j, key, x[3:7], env.r_i_m[j], env.sun_i[j], star_tracker_rec)
        if sun_sensors.enabled:
            sun_sensors_measure_into(sun_sensors, b, k, j, key, x[3:7], env.sun_i[j], env.sun_distance_m[j],
                                     env.sunlit_fraction[j], albedo.u_i[j], albedo.e_w_m2[j], sun_sensors_rec)
        if gyro_on or mag_on or st_on or sun_sensors.enabled:
            _measurement_rows(gyro_on, mag_on, st_on, sun_sensors.enabled, b, j, ephemeris.b_i_t[j], ephemeris.sun_i[j], gyro_rec,
                              magnetometer_rec, star_tracker_rec, sun_sensors_rec, gyro_calibration, magnetometer_calibration,
                              sun_calibration, gyro_rate_rec, magnetic_field_rec, sun_vector_rec, z_meas, ref_i, meas_valid, bias_true)
        estimate_into(estimator, b, k, j, timing.frame_s, x, bias_true, z_meas, ref_i, meas_valid, tau_cmd_prev, wheel_prev,
                      ekf_work, fsw_lag, fsw_torque_steps, q_bi_est, omega_b_est, estimate_rec)
        i_target = target_into(targets, b, t_ob, i_target, q_hold, ephemeris.r_i_m[j], ephemeris.v_i_m_s[j], q_prev, q_ti,
                               omega_t_t, target_work)
        i_mode, mode = mode_at(modes, t_ob, i_mode)
        modes_rec.mode[b, j] = mode
        if mode == MODE_ACTIVE:
            i_command = control_into(controller, b, t_ob, i_command, q_bi_est, omega_b_est, q_ti, omega_t_t,
                                     plant_b.wheel_axes_b, integral, q_bt, u_b, tau_cmd)
        else:  # detumble, passive: no wheel torque (the error is still recorded)
            _no_wheel_torque(q_bi_est, q_ti, q_bt, u_b, tau_cmd)
        tau_cmd_prev[:] = tau_cmd
        wheel_prev[:] = wheels_rec.wheel_speed_meas[b, j]
        target_rec.q_ti[b, j] = q_ti
        control_rec.q_bt[b, j] = q_bt
        control_rec.torque_demand_b[b, j] = u_b
        control_rec.wheel_torque_cmd[b, j] = tau_cmd
        if magnetorquers.enabled:
            _magnetorquer_law(magnetorquers, momentum_law, mag_on, mode, b, j, t_ob, magnetometer_rec, magnetic_field_rec,
                              wheels_rec, q_bi_est, law_memory, m_cmd, dipole, magnetorquers_rec)
        n_steps = 1 if k == timing.n_frames else timing.n_sub  # the last sample closes the run: one evaluation
        tau_sum[:] = 0.0
        for s in range(n_steps):
            i_ext = external_torque_into(external, b, t_k + s * dt, i_ext, tau_ext)
            if env.on:
                environment_torques_into(env, j, s / timing.n_sub, x[3:7], disturbances_b, scratch, c_bi, torques)
                for r in range(3):
                    tau_ext[r] += torques[0, r] + torques[1, r] + torques[2, r] + torques[3, r]
                if magnetorquers.enabled:
                    rotate_into(c_bi, scratch[2], b_body)
                    t0, t1, t2 = magnetorquer_torque(dipole, b_body)
                    tau_ext[0], tau_ext[1], tau_ext[2] = tau_ext[0] + t0, tau_ext[1] + t1, tau_ext[2] + t2
                    if s == 0:
                        mtq_torque[b, j, 0], mtq_torque[b, j, 1], mtq_torque[b, j, 2] = t0, t1, t2
                if s == 0:
                    environment_rec.disturbance_torque_b[b, j] = torques
                    rotate_into(c_bi, scratch[2], environment_rec.b_b[b, j])
            if s == 0:
                loads_rec.ext_torque_b[b, j] = tau_ext
            wheel_motor_torque_into(tau_cmd, x[7:], drive_b, lag_state, t_k + s * dt, tau_motor, tau_applied)
            tau_sum += tau_motor
            if k < timing.n_frames:
                omega_prev[:] = x[0:3]
                rk4_step_into(x, dt, tau_applied, tau_ext, plant_b, rk4, x_next)
                x[:] = x_next
        loads_rec.wheel_torque_motor[b, j] = tau_sum / n_steps
    _save_member_state(state, b, ekf_work, i_target, i_command, i_ext, i_mode)


@njit(cache=True, inline="always")
def _member_models(plant, drive, d, b):
    """Member b's plant and wheel drive, and the shared disturbance parameters with its own
    inertia (gravity gradient)."""
    plant_b = member_plant(plant, b)
    return plant_b, member_drive(drive, b), DisturbanceParams(
        d.enable_gravity_gradient, d.enable_aero, d.enable_srp, d.enable_magnetic, plant_b.inertia_b, d.panels,
        d.drag_coefficient, d.reflect_specular, d.reflect_diffuse, d.dipole_b_a_m2)


@njit(cache=True, inline="always")
def _member_state(state, b):
    """Member b's FlightState as views (advanced in place), and the filter's workspace loaded from it."""
    ekf_work = ekf_workspace()
    ekf_work[0][:] = state.ekf_x[b]
    ekf_work[1][:, :] = state.ekf_p[b]
    return (state.x[b], state.omega_prev[b], state.integral[b], state.q_prev[b], state.lag_state[b], state.fsw_lag[b],
            state.tau_cmd_prev[b], state.wheel_prev[b], state.law_memory[b], ekf_work)


@njit(cache=True, inline="always")
def _save_member_state(state, b, ekf_work, i_target, i_command, i_ext, i_mode):
    """What the views of _member_state do not carry back: the filter and the schedule rows."""
    state.ekf_x[b] = ekf_work[0]
    state.ekf_p[b] = ekf_work[1]
    state.indices[b, 0], state.indices[b, 1], state.indices[b, 2], state.indices[b, 3] = i_target, i_command, i_ext, i_mode


@njit(cache=True, inline="always")
def _fsw_workspace(x0, b):
    """The flight software's scratch: q_hold (the target before the first scheduled one: the
    initial attitude), the estimate, the target, the error, the torque demand, the target rate
    fed forward, the magnetorquer command and dipole, the wheel torque commands, the guidance's
    workspace."""
    return (x0[b, 3:7].copy(), np.empty(4), np.empty(3), np.empty(4), np.empty(4), np.zeros(3), np.zeros(3),
            np.zeros(3), np.zeros(3), np.zeros(x0.shape[1] - 7), target_workspace())


@njit(cache=True, inline="always")
def _measurement_workspace(n_steps):
    """The estimator's view of the sensors: z (4, 4) a row per adcs.fsw.ekf sensor code, the
    on-board inertial references (4, 3), valid (4,), the true gyro bias (recorded comparison
    only), and the modelled body torque per propagation step."""
    return np.zeros((4, 4)), np.zeros((4, 3)), np.zeros(4, dtype=np.bool_), np.zeros(3), np.zeros((n_steps, 3))


@njit(cache=True, inline="always")
def _actuator_workspace(n_wheels):
    """Scratch of the plant stage: x_next, the RK4 stages, the wheel torques (motor, applied,
    frame sum), the external torque, omega_dot, the field in body axes, the environment's r, v,
    B, sun and four disturbance torques at a substep, C_bi."""
    return (np.empty(7 + n_wheels), np.empty((5, 7 + n_wheels)), np.zeros(n_wheels), np.zeros(n_wheels),
            np.zeros(n_wheels), np.zeros(3), np.zeros(3), np.zeros(3), np.empty((4, 3)), np.zeros((4, 3)), np.empty((3, 3)))


@njit(cache=True, inline="always")
def _rate_change(x, omega_prev, k, dt, omega_dot):
    """d omega / dt over the last substep (the gyros' filter delay); zero at frame 0."""
    for r in range(3):
        omega_dot[r] = 0.0 if k == 0 else (x[r] - omega_prev[r]) / dt


@njit(cache=True, inline="always")
def _measurement_rows(gyro_on, mag_on, st_on, sun_on, b, j, b_i_t, sun_i, gyro_rec, magnetometer_rec, star_tracker_rec,
                      sun_sensors_rec, gyro_calibration, magnetometer_calibration, sun_calibration, gyro_rate_rec,
                      magnetic_field_rec, sun_vector_rec, z_meas, ref_i, meas_valid, bias_true):
    """The estimator's view of the sensors at t_k: each fitted sensor's raw output converted by
    the flight software (adcs.fsw.measurement) into its row of z_meas (adcs.fsw.ekf sensor
    codes; directions unit), its on-board inertial reference in ref_i (the on-board field and
    sun b_i_t, sun_i, adcs.fsw.ephemeris) and whether it is valid.
    A sensor not fitted keeps its row invalid."""
    if gyro_on:
        gyro_rate_into(gyro_calibration, b, j, gyro_rec, gyro_rate_rec)
        meas_valid[SENSOR_GYRO] = gyro_rec.gyro_valid[b, j] != 0.0
        z_meas[SENSOR_GYRO, 0:3] = gyro_rate_rec.omega_b_meas[b, j]
        bias_true[:] = gyro_rec.gyro_bias_b[b, j]
    if mag_on:
        magnetometer_field_into(magnetometer_calibration, b, j, magnetometer_rec, magnetic_field_rec)
        meas_valid[SENSOR_MAGNETOMETER] = (_unit_into(magnetic_field_rec.b_b_meas[b, j], z_meas[SENSOR_MAGNETOMETER, 0:3])
                                           and magnetometer_rec.mag_valid[b, j] != 0.0)
        _unit_into(b_i_t, ref_i[SENSOR_MAGNETOMETER])
    if sun_on:
        sun_vector_into(sun_calibration, b, j, sun_sensors_rec, sun_vector_rec)
        meas_valid[SENSOR_SUN] = sun_sensors_rec.sun_meas_valid[b, j] != 0.0
        z_meas[SENSOR_SUN, 0:3] = sun_vector_rec.sun_b_meas[b, j]
        ref_i[SENSOR_SUN] = sun_i
    if st_on:
        meas_valid[SENSOR_STAR_TRACKER] = star_tracker_rec.st_valid[b, j] != 0.0
        z_meas[SENSOR_STAR_TRACKER] = star_tracker_rec.q_bi_meas[b, j]


@njit(cache=True, inline="always")
def _magnetorquer_law(magnetorquers, momentum_law, mag_on, mode, b, j, t_ob, magnetometer_rec, magnetic_field_rec, wheels_rec,
                      q_bi_est, law_memory, m_cmd, dipole, magnetorquers_rec):
    """The magnetorquer law from the magnetometer, the tachometers and the estimated attitude (B-dot when detumbling,
    momentum dumping when active, no dipole when passive), within the dipole limits; t_ob: on-board time."""
    if mag_on:
        momentum_law_into(momentum_law, mode == MODE_DETUMBLE, b, t_ob, magnetic_field_rec.b_b_meas[b, j],
                          magnetometer_rec.mag_valid[b, j] != 0.0, wheels_rec.wheel_speed_meas[b, j], q_bi_est, law_memory,
                          m_cmd)
        if mode != MODE_ACTIVE and mode != MODE_DETUMBLE:  # passive: no dipole
            m_cmd[:] = 0.0
    saturate_dipole_into(magnetorquers, b, m_cmd, dipole)
    magnetorquers_rec.dipole_b[b, j] = dipole


@njit(cache=True, inline="always")
def _no_wheel_torque(q_bi_est, q_ti, q_bt, u_b, tau_cmd):
    """Detumble and passive modes command no wheel torque; the error is still recorded."""
    error_quaternion_into(q_bi_est, q_ti, q_bt)
    u_b[:] = 0.0
    tau_cmd[:] = 0.0


@njit(cache=True, inline="always")
def _unit_into(v, out):
    """out = v / |v|; False (out zero) for a zero vector."""
    n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if n == 0.0:
        out[:] = 0.0
        return False
    for r in range(3):
        out[r] = v[r] / n
    return True


@njit(cache=True, nogil=True, error_model="numpy")
def fly_members_kernel(first, stop, k0, k1, timing, member_keys, x0, plant, drive, estimator, targets, controller, external,
                 environment, disturbances, gyro, magnetometer, star_tracker, sun_sensors, albedo, magnetorquers,
                 momentum_law, modes, gyro_calibration, magnetometer_calibration, sun_calibration, ephemeris, state, truth_rec,
                 estimate_rec, target_rec, control_rec, wheels_rec, loads_rec, environment_rec, gyro_rec, magnetometer_rec,
                 star_tracker_rec, sun_sensors_rec, gyro_rate_rec, magnetic_field_rec, sun_vector_rec, magnetorquers_rec,
                 modes_rec):
    """Members first <= b < stop. Bound by name (:func:`kernel_arguments`): a parameter per
    FlightInputs field, the state, and a record per stage (adcs.stages) as ``<stage>_rec``."""
    for b in range(first, stop):
        fly_member_kernel(b, k0, k1, timing, member_keys, x0, plant, drive, estimator, targets, controller, external,
                    environment, disturbances, gyro, magnetometer, star_tracker, sun_sensors, albedo, magnetorquers,
                    momentum_law, modes, gyro_calibration, magnetometer_calibration, sun_calibration, ephemeris, state, truth_rec,
                    estimate_rec, target_rec, control_rec, wheels_rec, loads_rec, environment_rec, gyro_rec,
                    magnetometer_rec, star_tracker_rec, sun_sensors_rec, gyro_rate_rec, magnetic_field_rec, sun_vector_rec,
                    magnetorquers_rec, modes_rec)


def kernel_arguments(inputs: FlightInputs, state: FlightState, record: FlightRecord) -> dict:
    """The kernel's arguments by name: each FlightInputs field, ``state``, and each stage's
    record as ``<stage>_rec``. numba folds them onto the kernel's parameters, so an input or a
    stage added to its tuple but not to the kernel is a TypeError, never a shifted argument."""
    return {**inputs._asdict(), "state": state, **{f"{name}_rec": rec for name, rec in record._asdict().items()}}


def fly_segment(inputs: FlightInputs, state: FlightState, k0: int, k1: int, *, threads: int | None = None) -> FlightRecord:
    """Fly frames k0 <= k < k1 (0 <= k0 < k1 <= n_frames + 1) of every member from ``state``,
    which is advanced in place to frame k1; returns their records, k1 - k0 samples (row j is
    frame k0 + j). ``inputs.environment`` and ``inputs.albedo`` must hold the frames from k0 on,
    through min(k1, n_frames) (a frame interpolates its environment up to the next one's):
    adcs.fly.segments precomputes them per segment. Segments flown back to back give bit for bit
    the records of one segment over the run: nothing but ``state`` crosses a boundary.

    Members are independent, so a batch is split into contiguous chunks flown by ``threads``
    (default: one per CPU) Python threads, each running the compiled loop with the GIL
    released (``nogil``). numba's own ``parallel=True``/``prange`` did the same but, with the
    kernel's thirty tuple arguments, tripled the first compilation (65 s instead of 22 s).
    A member's result does not depend on the chunking. The loop is compiled with
    ``error_model="numpy"`` (IEEE results for x/0, as ``parallel=True`` implied): numba's
    default Python error model checks every division and ran the loop at half the speed; a
    diverged run ends in non-finite values, which the verifier reports as ``error``.
    """
    n_frames = inputs.timing.n_frames
    if not 0 <= k0 < k1 <= n_frames + 1:
        raise ValueError(f"frames [{k0}, {k1}) are not a segment of a run of {n_frames + 1} samples")
    rows = min(k1, n_frames) - k0 + 1
    if (inputs.environment.r_i_m.shape[0] < rows or inputs.ephemeris.b_i_t.shape[0] < rows
            or (inputs.sun_sensors.enabled and inputs.albedo.e_w_m2.shape[0] < rows)):
        raise ValueError(f"frames [{k0}, {k1}) need {rows} environment rows from frame {k0}")
    record = allocate_record(inputs.n_members, k1 - k0, inputs.n_wheels, inputs.active_stages())
    named = kernel_arguments(inputs, state, record)
    n = inputs.n_members
    workers = max(1, min(n, threads or os.cpu_count() or 1))
    if workers == 1:
        fly_members_kernel(0, n, k0, k1, **named)
        return record
    bounds = np.linspace(0, n, workers + 1).round().astype(np.int64)
    with ThreadPoolExecutor(workers) as pool:
        for done in [pool.submit(fly_members_kernel, int(lo), int(hi), k0, k1, **named) for lo, hi in zip(bounds[:-1], bounds[1:])]:
            done.result()
    return record


def fly(inputs: FlightInputs, *, threads: int | None = None) -> FlightRecord:
    """Fly every member of the batch over the whole run: one segment, frames 0 to n_frames
    (:func:`fly_segment`); returns the stages' records."""
    return fly_segment(inputs, initial_state(inputs), 0, inputs.timing.n_frames + 1, threads=threads)
