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

A run is resumable at any frame: what the loop carries from frame to frame is an explicit
:class:`FlightState`, and :func:`fly_segment` flies frames k0..k1 from one into a record of
k1 - k0 samples. :func:`fly` is one segment over the whole run; a long run is many
(adcs.segments, adcs.stream), bit for bit the same.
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


def allocate_record(n_members: int, n_samples: int, n_wheels: int, active: set[str]) -> FlightRecord:
    """Zeroed record arrays of ``n_samples`` frame samples for a batch; stages not in ``active``
    get arrays with no samples."""
    return FlightRecord(**{
        stage: allocate(record_type, specs, n_members, n_samples if stage in active else 0, n_wheels)
        for stage, (record_type, specs) in STAGE_CHANNELS.items()
    })


def record_floats_per_sample(n_wheels: int, stages: set[str]) -> int:
    """Float64 values one member records per frame sample in ``stages`` (adcs.config.budget
    sizes runs from it)."""
    return sum(floats_per_sample(specs, n_wheels) for stage, (_, specs) in STAGE_CHANNELS.items() if stage in stages)


class FlightState(NamedTuple):
    """What the frame loop carries from one frame to the next, per member (leading batch axis N):
    at a frame boundary this and the frame number are the whole of a run's past, so a run
    flown in segments (:func:`fly_segment`) continues exactly where the previous one stopped.
    Everything else the loop keeps is scratch, written before it is read within a frame; the
    sensors hold no state (their noise is keyed by the frame number, adcs.noise), nor does the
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
def _fly_member(b, k0, k1, timing, member_keys, x0, plant_n, drive_n, estimator, targets, controller, external, env,
                shared_disturbances, gyro, magnetometer, star_tracker, sun_sensors, albedo, mtq, momentum_law, modes,
                state, truth, estimate, target, control, wheels, loads, environment,
                gyro_rec, magnetometer_rec, star_tracker_rec, sun_sensors_rec, mtq_rec, mode_rec):
    """Frames k0 <= k < k1 of member b from ``state`` (advanced in place): frame k is recorded
    at row j = k - k0 and reads the environment's (and albedo's) row j, so those arrays start at
    frame k0 (adcs.segments)."""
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
    x = state.x[b]
    x_next = np.empty(7 + n_wheels)
    work = np.empty((5, 7 + n_wheels))
    q_hold = x0[b, 3:7].copy()  # target before the first scheduled one: hold the initial attitude
    q_bi_est = np.empty(4)
    omega_b_est = np.empty(3)
    q_ti = np.empty(4)
    q_bt = np.empty(4)
    u_b = np.zeros(3)
    integral = state.integral[b]
    omega_t_t = np.zeros(3)  # target frame rate (target axes), fed forward
    q_prev = state.q_prev[b]
    target_work = target_workspace()
    tau_cmd = np.zeros(n_wheels)
    tau_motor = np.zeros(n_wheels)
    tau_applied = np.zeros(n_wheels)
    lag_state = state.lag_state[b]
    tau_sum = np.zeros(n_wheels)
    tau_ext = np.zeros(3)
    omega_prev = state.omega_prev[b]
    omega_dot = np.zeros(3)
    m_cmd = np.zeros(3)
    dipole = np.zeros(3)
    b_body = np.zeros(3)
    law_memory = state.law_memory[b]
    gyro_on = gyro.enabled[b] != 0.0
    mag_on = magnetometer.enabled[b] != 0.0
    st_on = star_tracker.enabled[b] != 0.0
    ekf_work = ekf_workspace()
    ekf_work[0][:] = state.ekf_x[b]
    ekf_work[1][:, :] = state.ekf_p[b]
    z_meas = np.zeros((4, 4))  # the estimator's view of the sensors (adcs.fsw.estimator.estimate_into)
    ref_i = np.zeros((4, 3))
    meas_valid = np.zeros(4, dtype=np.bool_)
    bias_true = np.zeros(3)
    tau_cmd_prev = state.tau_cmd_prev[b]
    wheel_prev = state.wheel_prev[b]
    fsw_lag = state.fsw_lag[b]
    fsw_torque_steps = np.zeros((estimator.n_steps, 3))
    i_target, i_command, i_ext, i_mode = state.indices[b, 0], state.indices[b, 1], state.indices[b, 2], state.indices[b, 3]
    dt = timing.frame_s / timing.n_sub
    for k in range(k0, k1):
        j = k - k0
        t_k = k * timing.frame_s
        # 1. truth
        truth.omega_b[b, j] = x[0:3]
        truth.q_bi[b, j] = x[3:7]
        truth.wheel_speed[b, j] = x[7:]
        wheel_speed_reading_into(drive, key, k, x[7:], t_k, wheels.wheel_speed_meas[b, j])
        # 2. sensors
        if gyro_on:
            for r in range(3):
                omega_dot[r] = 0.0 if k == 0 else (x[r] - omega_prev[r]) / dt
            gyro_measure_into(gyro, b, k, j, t_k, key, x[0:3], omega_dot, gyro_rec)
        if mag_on:
            magnetometer_measure_into(magnetometer, b, k, j, t_k, key, x[3:7], env.b_i_t[j], magnetometer_rec)
        if st_on:
            star_tracker_measure_into(star_tracker, b, k, j, key, x[3:7], env.r_i_m[j], env.sun_i[j], star_tracker_rec)
        if sun_sensors.enabled:
            sun_sensors_measure_into(sun_sensors, b, k, j, key, x[3:7], env.sun_i[j], env.sun_distance_m[j],
                                     env.sunlit_fraction[j], albedo.u_i[j], albedo.e_w_m2[j], sun_sensors_rec)
        # 3. flight software: estimate -> target -> control
        if gyro_on:
            meas_valid[0] = gyro_rec.gyro_valid[b, j] != 0.0
            z_meas[0, 0:3] = gyro_rec.omega_b_meas[b, j]
            bias_true[:] = gyro_rec.gyro_bias_b[b, j]
        if mag_on:
            meas_valid[1] = _unit_into(magnetometer_rec.b_b_meas[b, j], z_meas[1, 0:3]) and magnetometer_rec.mag_valid[b, j] != 0.0
            _unit_into(env.b_i_t[j], ref_i[1])
        if sun_sensors.enabled:
            meas_valid[2] = sun_sensors_rec.sun_meas_valid[b, j] != 0.0
            z_meas[2, 0:3] = sun_sensors_rec.sun_b_meas[b, j]
            ref_i[2] = env.sun_i[j]
        if st_on:
            meas_valid[3] = star_tracker_rec.st_valid[b, j] != 0.0
            z_meas[3] = star_tracker_rec.q_bi_meas[b, j]
        estimate_into(estimator, b, k, j, timing.frame_s, x, bias_true, z_meas, ref_i, meas_valid, tau_cmd_prev, wheel_prev,
                      ekf_work, fsw_lag, fsw_torque_steps, q_bi_est, omega_b_est, estimate)
        i_target = target_into(targets, b, t_k, i_target, q_hold, env.r_i_m[j], env.v_i_m_s[j], q_prev, q_ti,
                               omega_t_t, target_work)
        q_prev[:] = q_ti
        i_mode = schedule_index(modes.times, t_k, i_mode)
        mode = MODE_ACTIVE if i_mode < 0 else int(modes.modes[i_mode])
        mode_rec.mode[b, j] = mode
        if mode == MODE_ACTIVE:
            i_command = control_into(controller, b, t_k, i_command, q_bi_est, omega_b_est, q_ti, omega_t_t,
                                     plant.wheel_axes_b, integral, q_bt, u_b, tau_cmd)
        else:  # detumble, passive: no wheel torque (the error is still recorded)
            error_quaternion_into(q_bi_est, q_ti, q_bt)
            u_b[:] = 0.0
            tau_cmd[:] = 0.0
        tau_cmd_prev[:] = tau_cmd
        wheel_prev[:] = wheels.wheel_speed_meas[b, j]
        target.q_ti[b, j] = q_ti
        control.q_bt[b, j] = q_bt
        control.torque_demand_b[b, j] = u_b
        control.wheel_torque_cmd[b, j] = tau_cmd
        if mtq.enabled:
            if mag_on:
                momentum_law_into(momentum_law, mode == MODE_DETUMBLE, b, t_k, magnetometer_rec.b_b_meas[b, j],
                                  magnetometer_rec.mag_valid[b, j] != 0.0, wheels.wheel_speed_meas[b, j], law_memory, m_cmd)
                if mode != MODE_ACTIVE and mode != MODE_DETUMBLE:  # passive: no dipole
                    m_cmd[:] = 0.0
            saturate_dipole_into(mtq, b, m_cmd, dipole)
            mtq_rec.dipole_b[b, j] = dipole
        # 4. actuators and plant over the frame (the last sample closes the run: nothing is
        #    integrated past it, so its torques are evaluated once, at the sample itself)
        n_steps = 1 if k == timing.n_frames else timing.n_sub
        tau_sum[:] = 0.0
        for s in range(n_steps):
            i_ext = external_torque_into(external, b, t_k + s * dt, i_ext, tau_ext)
            if env.on:
                environment_torques_into(env, j, s / timing.n_sub, x[3:7], disturbances, scratch, c_bi, torques)
                for r in range(3):
                    tau_ext[r] += torques[0, r] + torques[1, r] + torques[2, r] + torques[3, r]
                if mtq.enabled:
                    rotate_into(c_bi, scratch[2], b_body)
                    t0, t1, t2 = magnetorquer_torque(dipole, b_body)
                    tau_ext[0] += t0
                    tau_ext[1] += t1
                    tau_ext[2] += t2
                    if s == 0:
                        mtq_rec.torque_mtq_b[b, j, 0], mtq_rec.torque_mtq_b[b, j, 1], mtq_rec.torque_mtq_b[b, j, 2] = t0, t1, t2
                if s == 0:
                    environment.disturbance_torque_b[b, j] = torques
                    rotate_into(c_bi, scratch[2], environment.b_b[b, j])
            if s == 0:
                loads.ext_torque_b[b, j] = tau_ext
            wheel_motor_torque_into(tau_cmd, x[7:], drive, lag_state, t_k + s * dt, tau_motor, tau_applied)
            tau_sum += tau_motor
            if k < timing.n_frames:
                omega_prev[:] = x[0:3]
                rk4_step_into(x, dt, tau_applied, tau_ext, plant, work, x_next)
                x[:] = x_next
        loads.wheel_torque_motor[b, j] = tau_sum / n_steps
    state.ekf_x[b] = ekf_work[0]
    state.ekf_p[b] = ekf_work[1]
    state.indices[b, 0], state.indices[b, 1], state.indices[b, 2], state.indices[b, 3] = i_target, i_command, i_ext, i_mode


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
def _fly_members(first, stop, k0, k1, timing, member_keys, x0, plant, drive, estimator, targets, controller, external, env,
                 disturbances, gyro, magnetometer, star_tracker, sun_sensors, albedo, mtq, momentum_law, modes, state,
                 truth, estimate, target, control, wheels, loads, environment,
                 gyro_rec, magnetometer_rec, star_tracker_rec, sun_sensors_rec, mtq_rec, mode_rec):
    for b in range(first, stop):
        _fly_member(b, k0, k1, timing, member_keys, x0, plant, drive, estimator, targets, controller, external, env,
                    disturbances, gyro, magnetometer, star_tracker, sun_sensors, albedo, mtq, momentum_law, modes, state,
                    truth, estimate, target, control, wheels, loads, environment,
                    gyro_rec, magnetometer_rec, star_tracker_rec, sun_sensors_rec, mtq_rec, mode_rec)


def fly_segment(inputs: FlightInputs, state: FlightState, k0: int, k1: int, *, threads: int | None = None) -> FlightRecord:
    """Fly frames k0 <= k < k1 (0 <= k0 < k1 <= n_frames + 1) of every member from ``state``,
    which is advanced in place to frame k1; returns their records, k1 - k0 samples (row j is
    frame k0 + j). ``inputs.environment`` and ``inputs.albedo`` must hold the frames from k0 on,
    through min(k1, n_frames) (a frame interpolates its environment up to the next one's):
    adcs.segments precomputes them per segment. Segments flown back to back give bit for bit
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
    if inputs.environment.r_i_m.shape[0] < rows or (inputs.sun_sensors.enabled and inputs.albedo.e_w_m2.shape[0] < rows):
        raise ValueError(f"frames [{k0}, {k1}) need {rows} environment rows from frame {k0}")
    record = allocate_record(inputs.n_members, k1 - k0, inputs.n_wheels, inputs.active_stages())
    args = (k0, k1, *inputs, state, *record)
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


def fly(inputs: FlightInputs, *, threads: int | None = None) -> FlightRecord:
    """Fly every member of the batch over the whole run: one segment, frames 0 to n_frames
    (:func:`fly_segment`); returns the stages' records."""
    return fly_segment(inputs, initial_state(inputs), 0, inputs.timing.n_frames + 1, threads=threads)
