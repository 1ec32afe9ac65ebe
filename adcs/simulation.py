"""The frame loop: flight software at the control period, RK4 substeps in between, batch first.

One call flies a whole batch (a single run is a batch of one). For every member and every
control frame k (t_k = k T):

    1. record the true state at t_k;
    2. flight software: estimate (``truth`` in this slice) -> target from the schedule ->
       error quaternion q_bt = q_bi (x) q_ti^-1 -> discrete PD u_b = -(Kd omega_b + Kp e_bt)
       -> wheel torque command tau_cmd = W u_b with W = -pinv(A) (A: wheel axes as columns),
       or an open-loop schedule of wheel torque commands instead of the controller;
    3. the command is held (zero-order hold) over the frame; n_sub RK4 substeps integrate the
       plant, with the wheel model and the external torque evaluated at each substep start:
       the scheduled torque plus, when the scenario has an environment, the disturbance
       torques (adcs.environment.disturbances) from the actual attitude and the environment
       interpolated linearly between the frame-grid samples precomputed once per run.

Why numba: Python's per-call overhead (about 1 us per numpy call, tens per RK4 substep)
caps a per-step loop of small numpy calls at a few hundred simulated seconds per wall-second.
The whole loop is therefore one ``njit`` kernel (``parallel`` over batch members, cached on
disk so a second process pays no compilation), built from the same single-member model
kernels that the rest of the package calls (adcs.attitude, adcs.dynamics,
adcs.actuators.reaction_wheel). There is no second, slow implementation of any model.

Everything is recorded on the frame grid (T = n_frames + 1 samples, the last one at the end
of the run); commands and the frame-mean delivered wheel torque of the last sample are those
the flight software would issue there (they are not applied).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange

from adcs.actuators.reaction_wheel import WheelDrive, wheel_motor_torque_into
from adcs.attitude import error_quaternion_into, quat_to_matrix_into, rotate_into
from adcs.dynamics import RigidBodyWheels, rk4_step_into
from adcs.environment.disturbances import DisturbanceParams, disturbance_torques_into, no_disturbances

CONTROLLER_PD = 0
CONTROLLER_OPEN_LOOP = 1


class BatchInputs(NamedTuple):
    """Everything the kernel reads; leading axis N (members) on per-member arrays. SI units."""

    x0: np.ndarray  # (N, 7 + W) initial [omega_b, q_bi, Omega]
    inertia_b: np.ndarray  # (N, 3, 3)
    inertia_s_inv_b: np.ndarray  # (N, 3, 3)
    wheel_axes_b: np.ndarray  # (N, W, 3)
    rotor_inertia: np.ndarray  # (N, W)
    viscous_damping: np.ndarray  # (N, W)
    max_torque: np.ndarray  # (N, W) N m
    max_speed: np.ndarray  # (N, W) rad/s
    friction_compensation: np.ndarray  # (N, W) 1.0 or 0.0 (adcs.actuators.reaction_wheel)
    kd: np.ndarray  # (N, 3) N m s
    kp: np.ndarray  # (N, 3) N m
    wheel_from_body: np.ndarray  # (N, W, 3) tau_cmd = W u_b
    target_times: np.ndarray  # (K,) s, ascending
    target_q_ti: np.ndarray  # (N, K, 4)
    command_times: np.ndarray  # (M,) s, ascending (open loop)
    command_torque: np.ndarray  # (N, M, W) N m (open loop)
    ext_torque_times: np.ndarray  # (E,) s, ascending
    ext_torque_b: np.ndarray  # (N, E, 3) N m, piecewise constant
    env_on: bool  # False: no orbit, no disturbance torques (the env arrays are then unused)
    env_r_i_m: np.ndarray  # (T, 3) on the frame grid, shared by every member
    env_v_i_m_s: np.ndarray  # (T, 3)
    env_b_i_t: np.ndarray  # (T, 3)
    env_sun_i: np.ndarray  # (T, 3) unit
    env_sun_distance_m: np.ndarray  # (T,)
    env_sunlit_fraction: np.ndarray  # (T,)
    env_rho_kg_m3: np.ndarray  # (T,)
    controller: int  # CONTROLLER_PD or CONTROLLER_OPEN_LOOP
    frame_s: float
    n_frames: int
    n_sub: int


class BatchRecord(NamedTuple):
    """Arrays the kernel fills, (N, T, ...) with T = n_frames + 1."""

    omega_b: np.ndarray  # (N, T, 3) rad/s
    q_bi: np.ndarray  # (N, T, 4)
    wheel_speed: np.ndarray  # (N, T, W) rad/s relative to the body
    q_ti: np.ndarray  # (N, T, 4) target attitude in force
    q_bt: np.ndarray  # (N, T, 4) error quaternion seen by the flight software
    torque_demand_b: np.ndarray  # (N, T, 3) N m, u_b
    wheel_torque_cmd: np.ndarray  # (N, T, W) N m
    wheel_torque_motor: np.ndarray  # (N, T, W) N m, frame mean of the delivered motor torque
    ext_torque_b: np.ndarray  # (N, T, 3) N m at the frame start: scheduled + disturbances
    disturbance_torque_b: np.ndarray  # (N, T, 4, 3) N m: gravity gradient, aero, SRP, magnetic
    b_b_t: np.ndarray  # (N, T, 3) geomagnetic field in the body frame, T


def _record_core_shapes(n_wheels: int) -> dict[str, tuple[int, ...]]:
    """Per-sample shape of each BatchRecord array (the arrays are (N, T) + this)."""
    return {
        "omega_b": (3,), "q_bi": (4,), "wheel_speed": (n_wheels,), "q_ti": (4,), "q_bt": (4,),
        "torque_demand_b": (3,), "wheel_torque_cmd": (n_wheels,), "wheel_torque_motor": (n_wheels,),
        "ext_torque_b": (3,), "disturbance_torque_b": (4, 3), "b_b_t": (3,),
    }


def allocate_record(n_members, n_frames, n_wheels):
    """Zeroed output arrays for a batch."""
    t = n_frames + 1
    return BatchRecord(**{
        name: np.zeros((n_members, t) + core) for name, core in _record_core_shapes(n_wheels).items()
    })


def record_floats_per_sample(n_wheels: int) -> int:
    """Float64 values one member records per frame sample (adcs.run.estimate_run_bytes sizes runs from it)."""
    return sum(int(np.prod(core)) for core in _record_core_shapes(n_wheels).values())


@njit(cache=True)
def _schedule_index(times, t, index):
    """Advance ``index`` to the last entry with times[index] <= t (-1 before the first)."""
    while index + 1 < times.shape[0] and times[index + 1] <= t + 1e-9:
        index += 1
    return index


@njit(cache=True, inline="always")
def _environment_torques(inp, k, frac, x, disturbances, env, c_bi, out):
    """Disturbance torques (4, 3) at frame k + frac from the actual attitude x[3:7]."""
    k1 = min(k + 1, inp.n_frames)
    g = 1.0 - frac
    for r in range(3):
        env[0, r] = g * inp.env_r_i_m[k, r] + frac * inp.env_r_i_m[k1, r]
        env[1, r] = g * inp.env_v_i_m_s[k, r] + frac * inp.env_v_i_m_s[k1, r]
        env[2, r] = g * inp.env_b_i_t[k, r] + frac * inp.env_b_i_t[k1, r]
        env[3, r] = g * inp.env_sun_i[k, r] + frac * inp.env_sun_i[k1, r]
    quat_to_matrix_into(x[3:7], c_bi)
    disturbance_torques_into(
        c_bi, env[0], env[1], env[2], env[3],
        g * inp.env_sun_distance_m[k] + frac * inp.env_sun_distance_m[k1],
        g * inp.env_sunlit_fraction[k] + frac * inp.env_sunlit_fraction[k1],
        g * inp.env_rho_kg_m3[k] + frac * inp.env_rho_kg_m3[k1],
        disturbances, out,
    )


@njit(cache=True)
def _fly_member(b, inp, shared_disturbances, rec):
    n_wheels = inp.rotor_inertia.shape[1]
    n_state = 7 + n_wheels
    plant = RigidBodyWheels(
        inp.inertia_b[b],
        inp.inertia_s_inv_b[b],
        inp.wheel_axes_b[b],
        inp.rotor_inertia[b],
        inp.viscous_damping[b],
    )
    drive = WheelDrive(inp.max_torque[b], inp.max_speed[b], inp.viscous_damping[b], inp.friction_compensation[b])
    d = shared_disturbances
    disturbances = DisturbanceParams(
        d.enable_gravity_gradient, d.enable_aero, d.enable_srp, d.enable_magnetic, inp.inertia_b[b],
        d.panels, d.drag_coefficient, d.reflect_specular, d.reflect_diffuse, d.dipole_b_a_m2,
    )
    env = np.empty((4, 3))  # r, v, B, sun at the substep
    torques = np.zeros((4, 3))
    c_bi = np.empty((3, 3))
    x = inp.x0[b].copy()
    x_next = np.empty(n_state)
    work = np.empty((5, n_state))
    q_hold = x[3:7].copy()  # target before the first scheduled one: hold the initial attitude
    q_bt = np.empty(4)
    u_b = np.zeros(3)
    tau_cmd = np.zeros(n_wheels)
    tau_motor = np.zeros(n_wheels)
    tau_sum = np.zeros(n_wheels)
    tau_ext = np.zeros(3)
    i_target = -1
    i_command = -1
    i_ext = -1
    dt = inp.frame_s / inp.n_sub
    for k in range(inp.n_frames + 1):
        t_k = k * inp.frame_s
        # 1. record the truth
        rec.omega_b[b, k] = x[0:3]
        rec.q_bi[b, k] = x[3:7]
        rec.wheel_speed[b, k] = x[7:]
        # 2. flight software
        i_target = _schedule_index(inp.target_times, t_k, i_target)
        q_ti = q_hold if i_target < 0 else inp.target_q_ti[b, i_target]
        error_quaternion_into(x[3:7], q_ti, q_bt)
        if inp.controller == CONTROLLER_PD:
            for r in range(3):
                u_b[r] = -(inp.kd[b, r] * x[r] + inp.kp[b, r] * q_bt[r])
            for i in range(n_wheels):
                tau_cmd[i] = (
                    inp.wheel_from_body[b, i, 0] * u_b[0]
                    + inp.wheel_from_body[b, i, 1] * u_b[1]
                    + inp.wheel_from_body[b, i, 2] * u_b[2]
                )
        else:
            i_command = _schedule_index(inp.command_times, t_k, i_command)
            for i in range(n_wheels):
                tau_cmd[i] = 0.0 if i_command < 0 else inp.command_torque[b, i_command, i]
            for r in range(3):
                u_b[r] = 0.0
                for i in range(n_wheels):
                    u_b[r] -= inp.wheel_axes_b[b, i, r] * tau_cmd[i]
        rec.q_ti[b, k] = q_ti
        rec.q_bt[b, k] = q_bt
        rec.torque_demand_b[b, k] = u_b
        rec.wheel_torque_cmd[b, k] = tau_cmd
        # 3. plant over the frame (the last sample closes the run: nothing is integrated past
        #    it, so its torques are evaluated once, at the sample itself)
        n_steps = 1 if k == inp.n_frames else inp.n_sub
        tau_sum[:] = 0.0
        for s in range(n_steps):
            t_s = t_k + s * dt
            i_ext = _schedule_index(inp.ext_torque_times, t_s, i_ext)
            for r in range(3):
                tau_ext[r] = 0.0 if i_ext < 0 else inp.ext_torque_b[b, i_ext, r]
            if inp.env_on:
                _environment_torques(inp, k, s / inp.n_sub, x, disturbances, env, c_bi, torques)
                for r in range(3):
                    tau_ext[r] += torques[0, r] + torques[1, r] + torques[2, r] + torques[3, r]
                if s == 0:
                    rec.disturbance_torque_b[b, k] = torques
                    rotate_into(c_bi, env[2], rec.b_b_t[b, k])
            if s == 0:
                rec.ext_torque_b[b, k] = tau_ext
            wheel_motor_torque_into(tau_cmd, x[7:], drive, tau_motor)
            tau_sum += tau_motor
            if k < inp.n_frames:
                rk4_step_into(x, dt, tau_motor, tau_ext, plant, work, x_next)
                x[:] = x_next
        rec.wheel_torque_motor[b, k] = tau_sum / n_steps


@njit(cache=True, parallel=True)
def _fly_batch(inp, disturbances, rec):
    for b in prange(inp.x0.shape[0]):
        _fly_member(b, inp, disturbances, rec)


def fly(inputs: BatchInputs, disturbances: DisturbanceParams | None = None) -> BatchRecord:
    """Fly every member of the batch; returns the recorded arrays.

    ``disturbances`` (shared by the batch; each member's own inertia is used for the gravity
    gradient) is read only when ``inputs.env_on``. It is a separate argument because numba's
    parallel loop cannot take a NamedTuple nested in another.
    """
    if disturbances is None:
        if inputs.env_on:
            raise ValueError("inputs.env_on is set: pass the scenario's DisturbanceParams")
        disturbances = no_disturbances(inputs.inertia_b[0])
    n_members, n_state = inputs.x0.shape
    record = allocate_record(n_members, inputs.n_frames, n_state - 7)
    _fly_batch(inputs, disturbances, record)
    return record
