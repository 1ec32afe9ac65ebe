"""The frame loop's kernel, as a template the stage table completes (adcs.fly.kernel_source).

Not imported: adcs.fly.kernel_source writes this file with its ``#@`` lines and the word
ARGUMENTS replaced, from the table (adcs.stages), into the kernel cache and imports that.
What it fills in is what differs per sensor: ARGUMENTS, the kernels' parameters (each
FlightInputs field, ``state``, and each stage's record as ``<stage>_rec``); ``#@ sensor
imports``, each sensor's measure kernel; ``#@ sensor flags``, ``<sensor>_on`` per member;
``#@ sensor measurements``, each fitted sensor's measure call with the truth it senses
(adcs.fly.kernel_source.SENSES). Everything else is the frame loop as it runs: see
adcs.fly.simulation for the order of the stages.
"""

import math

import numpy as np
from numba import njit

from adcs.actuators.magnetorquer import magnetorquer_torque, saturate_dipole_into
from adcs.actuators.reaction_wheel import member_drive, wheel_motor_torque_into, wheel_speed_reading_into
from adcs.core.attitude import error_quaternion_into, rotate_into
from adcs.dynamics import member_plant, rk4_step_into
from adcs.environment.disturbances import DisturbanceParams
from adcs.environment.stage import environment_torques_into, external_torque_into
from adcs.fsw.control import control_into
from adcs.fsw.ekf import SENSOR_GYRO, SENSOR_MAGNETOMETER, SENSOR_STAR_TRACKER, SENSOR_SUN, workspace as ekf_workspace
from adcs.fsw.estimator import estimate_into
from adcs.fsw.guidance import target_into, target_workspace
from adcs.fsw.measurement import gyro_rate_into, magnetometer_field_into, sun_vector_into
from adcs.fsw.modes import MODE_ACTIVE, MODE_DETUMBLE, mode_at
from adcs.fsw.momentum import momentum_law_into

#@ sensor imports


@njit(cache=True, error_model="numpy")
def fly_member_kernel(b, k0, k1, ARGUMENTS):
    """Frames k0 <= k < k1 of member b from ``state`` (advanced in place), frame k at row j = k - k0 (adcs.fly.segments)."""
    plant_b, drive_b, disturbances_b = _member_models(plant, drive, disturbances, b)
    x, omega_prev, integral, q_prev, lag_state, fsw_lag, tau_cmd_prev, wheel_prev, law_memory, ekf_work = _member_state(state, b)
    q_hold, q_bi_est, omega_b_est, q_ti, q_bt, u_b, omega_t_t, m_cmd, dipole, tau_cmd, target_work = _fsw_workspace(x0, b)
    z_meas, ref_i, meas_valid, bias_true, fsw_torque_steps = _measurement_workspace(estimator.n_steps)
    x_next, rk4, tau_motor, tau_applied, tau_sum, tau_ext, omega_dot, b_body, scratch, torques, c_bi = _actuator_workspace(x0.shape[1] - 7)
    #@ sensor flags
    i_target, i_command, i_ext, i_mode = state.indices[b, 0], state.indices[b, 1], state.indices[b, 2], state.indices[b, 3]
    key, dt, env, mtq_torque = member_keys[b], timing.frame_s / timing.n_sub, environment, magnetorquers_rec.torque_mtq_b
    for k in range(k0, k1):
        j, t_k, t_ob = k - k0, k * timing.frame_s, ephemeris.t_s[k - k0]  # true time; the flight software's clock
        truth_rec.omega_b[b, j], truth_rec.q_bi[b, j], truth_rec.wheel_speed[b, j] = x[0:3], x[3:7], x[7:]
        wheel_speed_reading_into(drive_b, key, k, x[7:], t_k, wheels_rec.wheel_speed_meas[b, j])
        #@ sensor measurements
        if gyro_on or magnetometer_on or star_tracker_on or sun_sensors_on:
            _measurement_rows(gyro_on, magnetometer_on, star_tracker_on, sun_sensors_on, b, j, ephemeris.b_i_t[j],
                              ephemeris.sun_i[j], gyro_rec, magnetometer_rec, star_tracker_rec, sun_sensors_rec, gyro_calibration,
                              magnetometer_calibration, sun_calibration, gyro_rate_rec, magnetic_field_rec, sun_vector_rec, z_meas,
                              ref_i, meas_valid, bias_true)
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
            _magnetorquer_law(magnetorquers, momentum_law, magnetometer_on, mode, b, j, t_ob, magnetometer_rec, magnetic_field_rec,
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
def fly_members_kernel(first, stop, k0, k1, ARGUMENTS):
    """Members first <= b < stop. Bound by name (adcs.fly.simulation.kernel_arguments): a
    parameter per FlightInputs field, the state, and a record per stage (adcs.stages) as
    ``<stage>_rec``."""
    for b in range(first, stop):
        fly_member_kernel(b, k0, k1, ARGUMENTS)
