"""The frame loop: a fixed pipeline of stage kernels at the control period, RK4 substeps in
between, batch first.

One call flies a whole batch (a single run is a batch of one). For every member and every
control frame k (t_k = k T) the stages run in this order, each a small numba kernel owned by
the package of its model:

    1. truth: record the plant state at t_k                                  (adcs.dynamics)
    2. flight software, from its own belief only:
         estimate  -> q_bi_est, omega_b_est  (``truth``: the plant state)   (adcs.fsw.estimator)
         target    -> q_ti from the schedule                                (adcs.fsw.guidance)
         control   -> q_bt, u_b, wheel torque commands                      (adcs.fsw.control)
    3. the commands are held (zero-order hold) over the frame; n_sub RK4 substeps integrate
       the plant (adcs.dynamics), with at each substep start the delivered motor torque (the
       wheels' torque loops advance with the substep; adcs.actuators.reaction_wheel) and the
       external torque: the scheduled one plus, with
       an environment, the disturbance torques from the actual attitude (adcs.environment.stage).

Each model contributes a parameter tuple (SI arrays with a leading batch axis N, built by its
``from_config``), and each stage a record tuple with its channel specifications
(adcs.channels): :class:`FlightInputs` and :class:`FlightRecord` gather them; the kernel takes
them one by one (numba passes a NamedTuple nested in another poorly).

Why numba: Python's per-call overhead (about 1 us per numpy call, tens per RK4 substep) caps a
per-step loop of small numpy calls at a few hundred simulated seconds per wall-second. The loop
is one ``njit`` kernel (cached on disk so a second process pays no compilation; members spread
over threads, see :func:`fly`), built from the same single-member model kernels the rest of the
package calls.
There is no second, slow implementation of any model.

Everything is recorded on the frame grid (T = n_frames + 1 samples, the last one at the end of
the run); commands and the frame-mean delivered wheel torque of the last sample are those the
flight software would issue there (they are not applied).
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor
from typing import NamedTuple

import numpy as np
from numba import njit

from adcs.actuators.magnetorquer import (
    MAGNETORQUER_CHANNELS, MagnetorquerParams, MagnetorquerRecord, magnetorquer_torque, saturate_dipole_into,
)
from adcs.actuators.reaction_wheel import (
    WHEEL_CHANNELS, WheelDrive, WheelRecord, member_drive, wheel_motor_torque_into, wheel_speed_reading_into,
)
from adcs.attitude import error_quaternion_into, rotate_into
from adcs.channels import allocate, floats_per_sample
from adcs.dynamics import (
    LOADS_CHANNELS, TRUTH_CHANNELS, LoadsRecord, RigidBodyWheels, TruthRecord, member_plant, rk4_step_into,
)
from adcs.environment.albedo import AlbedoCells
from adcs.environment.disturbances import DisturbanceParams
from adcs.environment.stage import (
    ENVIRONMENT_CHANNELS, EnvironmentArrays, EnvironmentRecord, ExternalTorque, environment_torques_into,
    external_torque_into,
)
from adcs.fsw.control import CONTROL_CHANNELS, ControllerParams, ControlRecord, control_into
from adcs.fsw.ekf import workspace as ekf_workspace
from adcs.fsw.estimator import ESTIMATE_CHANNELS, EstimateRecord, EstimatorParams, estimate_into
from adcs.fsw.guidance import TARGET_CHANNELS, TargetParams, TargetRecord, target_into, target_workspace
from adcs.fsw.modes import MODE_ACTIVE, MODE_CHANNELS, MODE_DETUMBLE, ModeRecord, ModeSchedule
from adcs.fsw.momentum import MomentumLawParams, momentum_law_into
from adcs.sensors.gyro import GYRO_CHANNELS, GyroParams, GyroRecord, gyro_measure_into
from adcs.sensors.magnetometer import (
    MAGNETOMETER_CHANNELS, MagnetometerParams, MagnetometerRecord, magnetometer_measure_into,
)
from adcs.sensors.star_tracker import (
    STAR_TRACKER_CHANNELS, StarTrackerParams, StarTrackerRecord, star_tracker_measure_into,
)
from adcs.schedule import schedule_index
from adcs.sensors.sun_sensors import SUN_SENSOR_CHANNELS, SunSensorParams, SunSensorRecord, sun_sensors_measure_into


class Timing(NamedTuple):
    frame_s: float  # control period
    n_frames: int
    n_sub: int  # RK4 substeps per frame


class FlightInputs(NamedTuple):
    """Everything the kernel reads, one parameter tuple per model. SI units."""

    timing: Timing
    member_keys: np.ndarray  # (N,) uint64 noise keys (adcs.noise.member_keys)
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

    def active_stages(self) -> set[str]:
        """Stages that record (:func:`recorded_stages`)."""
        on = {
            "environment": self.environment.on,
            "gyro": self.gyro.enabled.any(),
            "magnetometer": self.magnetometer.enabled.any(),
            "star_tracker": self.star_tracker.enabled.any(),
            "sun_sensors": self.sun_sensors.enabled,
            "magnetorquers": self.magnetorquers.enabled,
        }
        return recorded_stages({stage for stage, fitted in on.items() if fitted})

    @property
    def n_members(self) -> int:
        return self.x0.shape[0]

    @property
    def n_wheels(self) -> int:
        return self.x0.shape[1] - 7


class FlightRecord(NamedTuple):
    """The stages' records, (N, T, ...) arrays each; channel specs in :data:`STAGE_CHANNELS`."""

    truth: TruthRecord
    estimate: EstimateRecord
    target: TargetRecord
    control: ControlRecord
    wheels: WheelRecord
    loads: LoadsRecord
    environment: EnvironmentRecord
    gyro: GyroRecord
    magnetometer: MagnetometerRecord
    star_tracker: StarTrackerRecord
    sun_sensors: SunSensorRecord
    magnetorquers: MagnetorquerRecord
    modes: ModeRecord


#: channel specifications of each FlightRecord field, in the same order
STAGE_CHANNELS = {
    "truth": (TruthRecord, TRUTH_CHANNELS),
    "estimate": (EstimateRecord, ESTIMATE_CHANNELS),
    "target": (TargetRecord, TARGET_CHANNELS),
    "control": (ControlRecord, CONTROL_CHANNELS),
    "wheels": (WheelRecord, WHEEL_CHANNELS),
    "loads": (LoadsRecord, LOADS_CHANNELS),
    "environment": (EnvironmentRecord, ENVIRONMENT_CHANNELS),
    "gyro": (GyroRecord, GYRO_CHANNELS),
    "magnetometer": (MagnetometerRecord, MAGNETOMETER_CHANNELS),
    "star_tracker": (StarTrackerRecord, STAR_TRACKER_CHANNELS),
    "sun_sensors": (SunSensorRecord, SUN_SENSOR_CHANNELS),
    "magnetorquers": (MagnetorquerRecord, MAGNETORQUER_CHANNELS),
    "modes": (ModeRecord, MODE_CHANNELS),
}


#: stages that record only when their model is there (an orbit, a sensor or actuator fitted)
OPTIONAL_STAGES = ("environment", "gyro", "magnetometer", "star_tracker", "sun_sensors", "magnetorquers")


def recorded_stages(optional_present: set[str]) -> set[str]:
    """Every stage but the optional ones not present; the others are allocated with no samples."""
    return {stage for stage in STAGE_CHANNELS if stage not in OPTIONAL_STAGES or stage in optional_present}


def allocate_record(n_members: int, n_frames: int, n_wheels: int, active: set[str]) -> FlightRecord:
    """Zeroed record arrays for a batch; stages not in ``active`` get arrays with no samples."""
    return FlightRecord(**{
        stage: allocate(record_type, specs, n_members, n_frames + 1 if stage in active else 0, n_wheels)
        for stage, (record_type, specs) in STAGE_CHANNELS.items()
    })


def record_floats_per_sample(n_wheels: int, stages: set[str]) -> int:
    """Float64 values one member records per frame sample in ``stages`` (adcs.config.budget
    sizes runs from it)."""
    return sum(floats_per_sample(specs, n_wheels) for stage, (_, specs) in STAGE_CHANNELS.items() if stage in stages)


@njit(cache=True, error_model="numpy")
def _fly_member(b, timing, member_keys, x0, plant_n, drive_n, estimator, targets, controller, external, env, shared_disturbances,
                gyro, magnetometer, star_tracker, sun_sensors, albedo, mtq, momentum_law, modes,
                truth, estimate, target, control, wheels, loads, environment,
                gyro_rec, magnetometer_rec, star_tracker_rec, sun_sensors_rec, mtq_rec, mode_rec):
    n_wheels = x0.shape[1] - 7
    key = member_keys[b]
    plant = member_plant(plant_n, b)
    drive = member_drive(drive_n, b)
    d = shared_disturbances
    disturbances = DisturbanceParams(
        d.enable_gravity_gradient, d.enable_aero, d.enable_srp, d.enable_magnetic, plant.inertia_b,
        d.panels, d.drag_coefficient, d.reflect_specular, d.reflect_diffuse, d.dipole_b_a_m2,
    )
    scratch = np.empty((4, 3))  # r, v, B, sun at the substep
    torques = np.zeros((4, 3))
    c_bi = np.empty((3, 3))
    x = x0[b].copy()
    x_next = np.empty(7 + n_wheels)
    work = np.empty((5, 7 + n_wheels))
    q_hold = x[3:7].copy()  # target before the first scheduled one: hold the initial attitude
    q_bi_est = np.empty(4)
    omega_b_est = np.empty(3)
    q_ti = np.empty(4)
    q_bt = np.empty(4)
    u_b = np.zeros(3)
    integral = np.zeros(3)  # the controller's integral state p (PID)
    omega_t_t = np.zeros(3)  # target frame rate (target axes), fed forward
    q_prev = q_hold.copy()  # the previous frame's target (sign continuity)
    target_work = target_workspace()
    tau_cmd = np.zeros(n_wheels)
    tau_motor = np.zeros(n_wheels)
    tau_applied = np.zeros(n_wheels)
    lag_state = np.zeros((n_wheels, 2))  # wheel torque loops, [tau_l, dtau_l/dt], start at rest
    tau_sum = np.zeros(n_wheels)
    tau_ext = np.zeros(3)
    omega_prev = x[0:3].copy()  # body rate at the start of the last substep (gyro filter delay)
    omega_dot = np.zeros(3)
    m_cmd = np.zeros(3)
    dipole = np.zeros(3)
    b_body = np.zeros(3)
    law_memory = np.array([-np.inf, 0.0, 0.0, 0.0])
    gyro_on = gyro.enabled[b] != 0.0
    mag_on = magnetometer.enabled[b] != 0.0
    st_on = star_tracker.enabled[b] != 0.0
    ekf_work = ekf_workspace()
    z_meas = np.zeros((4, 4))  # the estimator's view of the sensors (adcs.fsw.estimator.estimate_into)
    ref_i = np.zeros((4, 3))
    meas_valid = np.zeros(4, dtype=np.bool_)
    bias_true = np.zeros(3)
    tau_cmd_prev = np.zeros(n_wheels)
    wheel_prev = np.zeros(n_wheels)
    fsw_lag = np.zeros((n_wheels, 2))  # the estimator's model of the wheels' torque loops
    fsw_torque_steps = np.zeros((estimator.n_steps, 3))
    i_target = -1
    i_command = -1
    i_ext = -1
    i_mode = -1
    dt = timing.frame_s / timing.n_sub
    for k in range(timing.n_frames + 1):
        t_k = k * timing.frame_s
        # 1. truth
        truth.omega_b[b, k] = x[0:3]
        truth.q_bi[b, k] = x[3:7]
        truth.wheel_speed[b, k] = x[7:]
        wheel_speed_reading_into(drive, key, k, x[7:], t_k, wheels.wheel_speed_meas[b, k])
        # 2. sensors
        if gyro_on:
            for r in range(3):
                omega_dot[r] = 0.0 if k == 0 else (x[r] - omega_prev[r]) / dt
            gyro_measure_into(gyro, b, k, t_k, key, x[0:3], omega_dot, gyro_rec)
        if mag_on:
            magnetometer_measure_into(magnetometer, b, k, t_k, key, x[3:7], env.b_i_t[k], magnetometer_rec)
        if st_on:
            star_tracker_measure_into(star_tracker, b, k, key, x[3:7], env.r_i_m[k], env.sun_i[k], star_tracker_rec)
        if sun_sensors.enabled:
            sun_sensors_measure_into(sun_sensors, b, k, key, x[3:7], env.sun_i[k], env.sun_distance_m[k],
                                     env.sunlit_fraction[k], albedo.u_i[k], albedo.e_w_m2[k], sun_sensors_rec)
        # 3. flight software: estimate -> target -> control
        if gyro_on:
            meas_valid[0] = gyro_rec.gyro_valid[b, k] != 0.0
            z_meas[0, 0:3] = gyro_rec.omega_b_meas[b, k]
            bias_true[:] = gyro_rec.gyro_bias_b[b, k]
        if mag_on:
            meas_valid[1] = _unit_into(magnetometer_rec.b_b_meas[b, k], z_meas[1, 0:3]) and magnetometer_rec.mag_valid[b, k] != 0.0
            _unit_into(env.b_i_t[k], ref_i[1])
        if sun_sensors.enabled:
            meas_valid[2] = sun_sensors_rec.sun_meas_valid[b, k] != 0.0
            z_meas[2, 0:3] = sun_sensors_rec.sun_b_meas[b, k]
            ref_i[2] = env.sun_i[k]
        if st_on:
            meas_valid[3] = star_tracker_rec.st_valid[b, k] != 0.0
            z_meas[3] = star_tracker_rec.q_bi_meas[b, k]
        estimate_into(estimator, b, k, timing.frame_s, x, bias_true, z_meas, ref_i, meas_valid, tau_cmd_prev, wheel_prev,
                      ekf_work, fsw_lag, fsw_torque_steps, q_bi_est, omega_b_est, estimate)
        i_target = target_into(targets, b, t_k, i_target, q_hold, env.r_i_m[k], env.v_i_m_s[k], q_prev, q_ti,
                               omega_t_t, target_work)
        q_prev[:] = q_ti
        i_mode = schedule_index(modes.times, t_k, i_mode)
        mode = MODE_ACTIVE if i_mode < 0 else int(modes.modes[i_mode])
        mode_rec.mode[b, k] = mode
        if mode == MODE_ACTIVE:
            i_command = control_into(controller, b, t_k, i_command, q_bi_est, omega_b_est, q_ti, omega_t_t,
                                     plant.wheel_axes_b, integral, q_bt, u_b, tau_cmd)
        else:  # detumble, passive: no wheel torque (the error is still recorded)
            error_quaternion_into(q_bi_est, q_ti, q_bt)
            u_b[:] = 0.0
            tau_cmd[:] = 0.0
        tau_cmd_prev[:] = tau_cmd
        wheel_prev[:] = wheels.wheel_speed_meas[b, k]
        target.q_ti[b, k] = q_ti
        control.q_bt[b, k] = q_bt
        control.torque_demand_b[b, k] = u_b
        control.wheel_torque_cmd[b, k] = tau_cmd
        if mtq.enabled:
            if mag_on:
                momentum_law_into(momentum_law, mode == MODE_DETUMBLE, b, t_k, magnetometer_rec.b_b_meas[b, k],
                                  magnetometer_rec.mag_valid[b, k] != 0.0, wheels.wheel_speed_meas[b, k], law_memory, m_cmd)
                if mode != MODE_ACTIVE and mode != MODE_DETUMBLE:  # passive: no dipole
                    m_cmd[:] = 0.0
            saturate_dipole_into(mtq, b, m_cmd, dipole)
            mtq_rec.dipole_b[b, k] = dipole
        # 4. actuators and plant over the frame (the last sample closes the run: nothing is
        #    integrated past it, so its torques are evaluated once, at the sample itself)
        n_steps = 1 if k == timing.n_frames else timing.n_sub
        tau_sum[:] = 0.0
        for s in range(n_steps):
            i_ext = external_torque_into(external, b, t_k + s * dt, i_ext, tau_ext)
            if env.on:
                environment_torques_into(env, k, s / timing.n_sub, x[3:7], disturbances, scratch, c_bi, torques)
                for r in range(3):
                    tau_ext[r] += torques[0, r] + torques[1, r] + torques[2, r] + torques[3, r]
                if mtq.enabled:
                    rotate_into(c_bi, scratch[2], b_body)
                    t0, t1, t2 = magnetorquer_torque(dipole, b_body)
                    tau_ext[0] += t0
                    tau_ext[1] += t1
                    tau_ext[2] += t2
                    if s == 0:
                        mtq_rec.torque_mtq_b[b, k, 0], mtq_rec.torque_mtq_b[b, k, 1], mtq_rec.torque_mtq_b[b, k, 2] = t0, t1, t2
                if s == 0:
                    environment.disturbance_torque_b[b, k] = torques
                    rotate_into(c_bi, scratch[2], environment.b_b[b, k])
            if s == 0:
                loads.ext_torque_b[b, k] = tau_ext
            wheel_motor_torque_into(tau_cmd, x[7:], drive, lag_state, t_k + s * dt, tau_motor, tau_applied)
            tau_sum += tau_motor
            if k < timing.n_frames:
                omega_prev[:] = x[0:3]
                rk4_step_into(x, dt, tau_applied, tau_ext, plant, work, x_next)
                x[:] = x_next
        loads.wheel_torque_motor[b, k] = tau_sum / n_steps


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
def _fly_members(first, stop, timing, member_keys, x0, plant, drive, estimator, targets, controller, external, env,
                 disturbances, gyro, magnetometer, star_tracker, sun_sensors, albedo, mtq, momentum_law, modes,
                 truth, estimate, target, control, wheels, loads, environment,
                 gyro_rec, magnetometer_rec, star_tracker_rec, sun_sensors_rec, mtq_rec, mode_rec):
    for b in range(first, stop):
        _fly_member(b, timing, member_keys, x0, plant, drive, estimator, targets, controller, external, env, disturbances,
                    gyro, magnetometer, star_tracker, sun_sensors, albedo, mtq, momentum_law, modes,
                    truth, estimate, target, control, wheels, loads, environment,
                    gyro_rec, magnetometer_rec, star_tracker_rec, sun_sensors_rec, mtq_rec, mode_rec)


def fly(inputs: FlightInputs, *, threads: int | None = None) -> FlightRecord:
    """Fly every member of the batch; returns the stages' records.

    Members are independent, so a batch is split into contiguous chunks flown by ``threads``
    (default: one per CPU) Python threads, each running the compiled loop with the GIL
    released (``nogil``). numba's own ``parallel=True``/``prange`` did the same but, with the
    kernel's thirty tuple arguments, tripled the first compilation (65 s instead of 22 s).
    A member's result does not depend on the chunking. The loop is compiled with
    ``error_model="numpy"`` (IEEE results for x/0, as ``parallel=True`` implied): numba's
    default Python error model checks every division and ran the loop at half the speed; a
    diverged run ends in non-finite values, which the verifier reports as ``error``.
    """
    record = allocate_record(inputs.n_members, inputs.timing.n_frames, inputs.n_wheels, inputs.active_stages())
    args = (*inputs, *record)
    n = inputs.n_members
    workers = max(1, min(n, threads or os.cpu_count() or 1))
    if workers == 1:
        _fly_members(0, n, *args)
        return record
    bounds = np.linspace(0, n, workers + 1).round().astype(np.int64)
    with ThreadPoolExecutor(workers) as pool:
        for done in [pool.submit(_fly_members, int(lo), int(hi), *args) for lo, hi in zip(bounds[:-1], bounds[1:])]:
            done.result()
    return record
