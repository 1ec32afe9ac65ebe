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
(adcs.channels): :class:`FlightInputs` and :class:`FlightRecord` gather them. numba's parallel
loop cannot take a NamedTuple nested in another, so the kernel takes them one by one.

Why numba: Python's per-call overhead (about 1 us per numpy call, tens per RK4 substep) caps a
per-step loop of small numpy calls at a few hundred simulated seconds per wall-second. The loop
is one ``njit`` kernel (``parallel`` over members, cached on disk so a second process pays no
compilation), built from the same single-member model kernels the rest of the package calls.
There is no second, slow implementation of any model.

Everything is recorded on the frame grid (T = n_frames + 1 samples, the last one at the end of
the run); commands and the frame-mean delivered wheel torque of the last sample are those the
flight software would issue there (they are not applied).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange

from adcs.actuators.reaction_wheel import (
    WHEEL_CHANNELS, WheelDrive, WheelRecord, member_drive, wheel_motor_torque_into, wheel_speed_reading_into,
)
from adcs.attitude import rotate_into
from adcs.channels import allocate, floats_per_sample
from adcs.dynamics import (
    LOADS_CHANNELS, TRUTH_CHANNELS, LoadsRecord, RigidBodyWheels, TruthRecord, member_plant, rk4_step_into,
)
from adcs.environment.disturbances import DisturbanceParams
from adcs.environment.stage import (
    ENVIRONMENT_CHANNELS, EnvironmentArrays, EnvironmentRecord, ExternalTorque, environment_torques_into,
    external_torque_into,
)
from adcs.fsw.control import CONTROL_CHANNELS, ControllerParams, ControlRecord, control_into
from adcs.fsw.estimator import ESTIMATE_CHANNELS, EstimateRecord, EstimatorParams, estimate_into
from adcs.fsw.guidance import TARGET_CHANNELS, TargetRecord, TargetSchedule, target_into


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
    targets: TargetSchedule
    controller: ControllerParams
    external: ExternalTorque
    environment: EnvironmentArrays  # (T, ...) shared by the batch
    disturbances: DisturbanceParams  # shared; each member's own inertia is used for gravity gradient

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


#: channel specifications of each FlightRecord field, in the same order
STAGE_CHANNELS = {
    "truth": (TruthRecord, TRUTH_CHANNELS),
    "estimate": (EstimateRecord, ESTIMATE_CHANNELS),
    "target": (TargetRecord, TARGET_CHANNELS),
    "control": (ControlRecord, CONTROL_CHANNELS),
    "wheels": (WheelRecord, WHEEL_CHANNELS),
    "loads": (LoadsRecord, LOADS_CHANNELS),
    "environment": (EnvironmentRecord, ENVIRONMENT_CHANNELS),
}


def allocate_record(n_members: int, n_frames: int, n_wheels: int) -> FlightRecord:
    """Zeroed record arrays for a batch."""
    return FlightRecord(**{
        stage: allocate(record_type, specs, n_members, n_frames + 1, n_wheels)
        for stage, (record_type, specs) in STAGE_CHANNELS.items()
    })


def record_floats_per_sample(n_wheels: int) -> int:
    """Float64 values one member records per frame sample (adcs.config.budget sizes runs from it)."""
    return sum(floats_per_sample(specs, n_wheels) for _, specs in STAGE_CHANNELS.values())


@njit(cache=True)
def _fly_member(b, timing, member_keys, x0, plant_n, drive_n, estimator, targets, controller, external, env, shared_disturbances,
                truth, estimate, target, control, wheels, loads, environment):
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
    tau_cmd = np.zeros(n_wheels)
    tau_motor = np.zeros(n_wheels)
    tau_applied = np.zeros(n_wheels)
    lag_state = np.zeros((n_wheels, 2))  # wheel torque loops, [tau_l, dtau_l/dt], start at rest
    tau_sum = np.zeros(n_wheels)
    tau_ext = np.zeros(3)
    i_target = -1
    i_command = -1
    i_ext = -1
    dt = timing.frame_s / timing.n_sub
    for k in range(timing.n_frames + 1):
        t_k = k * timing.frame_s
        # 1. truth
        truth.omega_b[b, k] = x[0:3]
        truth.q_bi[b, k] = x[3:7]
        truth.wheel_speed[b, k] = x[7:]
        wheel_speed_reading_into(drive, key, k, x[7:], t_k, wheels.wheel_speed_meas[b, k])
        # 2. flight software: estimate -> target -> control
        estimate_into(estimator, x, q_bi_est, omega_b_est)
        i_target = target_into(targets, b, t_k, i_target, q_hold, q_ti)
        i_command = control_into(controller, b, t_k, i_command, q_bi_est, omega_b_est, q_ti, plant.wheel_axes_b,
                                 q_bt, u_b, tau_cmd)
        estimate.q_bi_est[b, k] = q_bi_est
        estimate.omega_b_est[b, k] = omega_b_est
        target.q_ti[b, k] = q_ti
        control.q_bt[b, k] = q_bt
        control.torque_demand_b[b, k] = u_b
        control.wheel_torque_cmd[b, k] = tau_cmd
        # 3. actuators and plant over the frame (the last sample closes the run: nothing is
        #    integrated past it, so its torques are evaluated once, at the sample itself)
        n_steps = 1 if k == timing.n_frames else timing.n_sub
        tau_sum[:] = 0.0
        for s in range(n_steps):
            i_ext = external_torque_into(external, b, t_k + s * dt, i_ext, tau_ext)
            if env.on:
                environment_torques_into(env, k, s / timing.n_sub, x[3:7], disturbances, scratch, c_bi, torques)
                for r in range(3):
                    tau_ext[r] += torques[0, r] + torques[1, r] + torques[2, r] + torques[3, r]
                if s == 0:
                    environment.disturbance_torque_b[b, k] = torques
                    rotate_into(c_bi, scratch[2], environment.b_b[b, k])
            if s == 0:
                loads.ext_torque_b[b, k] = tau_ext
            wheel_motor_torque_into(tau_cmd, x[7:], drive, lag_state, t_k + s * dt, tau_motor, tau_applied)
            tau_sum += tau_motor
            if k < timing.n_frames:
                rk4_step_into(x, dt, tau_applied, tau_ext, plant, work, x_next)
                x[:] = x_next
        loads.wheel_torque_motor[b, k] = tau_sum / n_steps


@njit(cache=True, parallel=True)
def _fly_batch(timing, member_keys, x0, plant, drive, estimator, targets, controller, external, env, disturbances,
               truth, estimate, target, control, wheels, loads, environment):
    for b in prange(x0.shape[0]):
        _fly_member(b, timing, member_keys, x0, plant, drive, estimator, targets, controller, external, env, disturbances,
                    truth, estimate, target, control, wheels, loads, environment)


def fly(inputs: FlightInputs) -> FlightRecord:
    """Fly every member of the batch; returns the stages' records."""
    record = allocate_record(inputs.n_members, inputs.timing.n_frames, inputs.n_wheels)
    _fly_batch(*inputs, *record)
    return record
