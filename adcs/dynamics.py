"""Rigid spacecraft with N reaction wheels on arbitrary axes: equations of motion and RK4.

Conventions (stated once; they are where simulators silently disagree):
- ``inertia_b`` is the inertia of the WHOLE spacecraft about its centre of mass, rotors
  included (as if the wheels were locked), in body axes.
- Wheel i spins about the unit axis a_i (body frame) with speed Omega_i RELATIVE TO THE BODY
  and rotor axial inertia J_i. Its absolute axial rate is a_i . omega_b + Omega_i.
- The total angular momentum in the body frame is

      h_b = I_b omega_b + sum_i J_i Omega_i a_i.

- A positive motor torque spins the rotor up along a_i; the body feels -a_i tau_motor.

Equations (reference section 7, "Plant", generalised to N wheels on any axes; Hughes ch. 6):

      dh_b/dt + omega_b x h_b = tau_ext_b
      J_i (a_i . domega_b/dt + dOmega_i/dt) = tau_w,i,    tau_w,i = tau_motor,i - B_i Omega_i

  Eliminating dOmega_i/dt with I_s = I_b - sum_i J_i a_i a_i^T (the body without the rotors'
  axial inertia):

      I_s domega_b/dt = tau_ext_b - sum_i a_i tau_w,i - omega_b x h_b
      dOmega_i/dt     = tau_w,i / J_i - a_i . domega_b/dt
      dq_bi/dt        = 1/2 Q(q_bi) omega_b                              (adcs.core.attitude)

  With a single wheel bias h_s and no motor torque this is the reference's
  I dw/dt + w x I w + w x h_s = G_ext + G_u.

State layout of one member: x = [omega_b (3), q_bi (4), Omega (n_wheels)].
The step is classical fixed-step RK4 with the quaternion renormalised after each step; the
renormalisation is the only deviation from the exact flow (RK4 drift of |q| is O(dt^5)).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from adcs.core.attitude import quat_derivative, quat_normalize_into
from adcs.core.batching import batched
from adcs.core.channels import ChannelSpec


def physical_inertia(inertia, name: str = "inertia_kg_m2") -> str | None:
    """Why ``inertia`` (3x3, kg m^2) is no rigid body's inertia tensor, or None: it must be
    symmetric, positive definite, and its principal moments obey I1 + I2 >= I3."""
    inertia = np.array(inertia, dtype=float)
    if not np.allclose(inertia, inertia.T, rtol=0.0, atol=1e-12):
        return f"{name} must be symmetric (I_ij = I_ji)"
    principal = np.linalg.eigvalsh(inertia)
    if principal[0] <= 0.0:
        return f"{name} must be positive definite; principal moments {principal.tolist()}"
    a, b, c = principal
    if a + b < c * (1.0 - 1e-9):
        return f"principal moments {principal.tolist()} violate the triangle inequality I1 + I2 >= I3"
    return None


class TruthRecord(NamedTuple):
    """The plant's true state at each frame sample, (N, T, ...)."""

    omega_b: np.ndarray
    q_bi: np.ndarray
    wheel_speed: np.ndarray


TRUTH_CHANNELS = (
    ChannelSpec("omega_b", (3,), "rad/s", "body", "true body rate relative to inertial"),
    ChannelSpec("q_bi", (4,), "1", "inertial->body", "true attitude quaternion [e1 e2 e3 eta]"),
    ChannelSpec("wheel_speed", ("W",), "rad/s", "wheel axes", "wheel speed relative to the body"),
)


class LoadsRecord(NamedTuple):
    """The torques that acted on the plant over each frame, (N, T, ...)."""

    wheel_torque_motor: np.ndarray
    ext_torque_b: np.ndarray


LOADS_CHANNELS = (
    ChannelSpec("wheel_torque_motor", ("W",), "N m", "wheel axes",
                "delivered motor torque (frame mean, after saturation and friction compensation)"),
    ChannelSpec("ext_torque_b", (3,), "N m", "body", "external torque at the frame start: scheduled + disturbances"),
)


class RigidBodyWheels(NamedTuple):
    """Plant parameters of one member, SI, as numba reads them (see module docstring)."""

    inertia_b: np.ndarray  # (3, 3) kg m^2, rotors included
    inertia_s_inv_b: np.ndarray  # (3, 3) inverse of I_b - sum J a a^T
    wheel_axes_b: np.ndarray  # (n_wheels, 3) unit spin axes
    rotor_inertia: np.ndarray  # (n_wheels,) kg m^2
    viscous_damping: np.ndarray  # (n_wheels,) N m s / rad


def make_rigid_body_wheels(inertia_b, wheel_axes_b, rotor_inertia, viscous_damping):
    """Build the plant parameters, normalising axes and forming (I_b - sum J a a^T)^-1."""
    inertia_b = np.ascontiguousarray(inertia_b, dtype=np.float64)
    axes = np.asarray(wheel_axes_b, dtype=np.float64).reshape(-1, 3)
    axes = np.ascontiguousarray(axes / np.linalg.norm(axes, axis=1, keepdims=True))
    rotor = np.ascontiguousarray(rotor_inertia, dtype=np.float64).reshape(-1)
    inertia_s = inertia_b - np.einsum("i,ij,ik->jk", rotor, axes, axes)
    return RigidBodyWheels(
        inertia_b=inertia_b,
        inertia_s_inv_b=np.ascontiguousarray(np.linalg.inv(inertia_s)),
        wheel_axes_b=axes,
        rotor_inertia=rotor,
        viscous_damping=np.ascontiguousarray(viscous_damping, dtype=np.float64).reshape(-1),
    )


def plant_from_config(spacecraft, n_members: int) -> RigidBodyWheels:
    """Batched plant parameters (N, ...) from the validated ``spacecraft`` section
    (adcs.scenario.schema.SpacecraftSpec)."""
    wheels = spacecraft.wheels
    one = make_rigid_body_wheels(
        spacecraft.inertia_kg_m2,
        [w.axis_b for w in wheels],
        [w.rotor_inertia_kg_m2 for w in wheels],
        [w.viscous_damping_n_m_s for w in wheels],
    )
    return RigidBodyWheels(*(batched(a, n_members) for a in one))


@njit(cache=True, inline="always")
def member_plant(plant, b):
    """Member b's parameters of a batched plant."""
    return RigidBodyWheels(
        plant.inertia_b[b], plant.inertia_s_inv_b[b], plant.wheel_axes_b[b], plant.rotor_inertia[b],
        plant.viscous_damping[b],
    )


@njit(cache=True, inline="always")
def angular_momentum_b(x, plant):
    """h_b = I_b omega_b + sum_i J_i Omega_i a_i, as a tuple (h1, h2, h3)."""
    ib = plant.inertia_b
    h0 = ib[0, 0] * x[0] + ib[0, 1] * x[1] + ib[0, 2] * x[2]
    h1 = ib[1, 0] * x[0] + ib[1, 1] * x[1] + ib[1, 2] * x[2]
    h2 = ib[2, 0] * x[0] + ib[2, 1] * x[1] + ib[2, 2] * x[2]
    for i in range(plant.rotor_inertia.shape[0]):
        hw = plant.rotor_inertia[i] * x[7 + i]
        h0 += hw * plant.wheel_axes_b[i, 0]
        h1 += hw * plant.wheel_axes_b[i, 1]
        h2 += hw * plant.wheel_axes_b[i, 2]
    return h0, h1, h2


@njit(cache=True, inline="always")
def state_derivative_into(x, tau_motor, tau_ext_b, plant, out):
    """out = dx/dt for motor torques (n_wheels,) and external body torque (3,).

    Written on scalars (no array views): this is the innermost call of the simulator.
    """
    axes = plant.wheel_axes_b
    w0, w1, w2 = x[0], x[1], x[2]
    h0, h1, h2 = angular_momentum_b(x, plant)
    # rhs = tau_ext - sum_i a_i tau_w,i - omega x h
    r0 = tau_ext_b[0] - (w1 * h2 - w2 * h1)
    r1 = tau_ext_b[1] - (w2 * h0 - w0 * h2)
    r2 = tau_ext_b[2] - (w0 * h1 - w1 * h0)
    for i in range(plant.rotor_inertia.shape[0]):
        tau_w = tau_motor[i] - plant.viscous_damping[i] * x[7 + i]
        r0 -= axes[i, 0] * tau_w
        r1 -= axes[i, 1] * tau_w
        r2 -= axes[i, 2] * tau_w
    si = plant.inertia_s_inv_b
    d0 = si[0, 0] * r0 + si[0, 1] * r1 + si[0, 2] * r2
    d1 = si[1, 0] * r0 + si[1, 1] * r1 + si[1, 2] * r2
    d2 = si[2, 0] * r0 + si[2, 1] * r1 + si[2, 2] * r2
    out[0], out[1], out[2] = d0, d1, d2
    out[3], out[4], out[5], out[6] = quat_derivative(x[3], x[4], x[5], x[6], w0, w1, w2)
    for i in range(plant.rotor_inertia.shape[0]):
        tau_w = tau_motor[i] - plant.viscous_damping[i] * x[7 + i]
        out[7 + i] = tau_w / plant.rotor_inertia[i] - (axes[i, 0] * d0 + axes[i, 1] * d1 + axes[i, 2] * d2)


@njit(cache=True, inline="always")
def rk4_step_into(x, dt, tau_motor, tau_ext_b, plant, work, x_next):
    """One classical RK4 step of length dt; quaternion renormalised afterwards.

    The motor torques and the external torque are held over the step: the simulator
    evaluates them from the state at the start of each substep (0.1 s by default), which is
    how "computed every integration substep from the actual attitude" is met without a
    callback in the derivative. ``work`` is (5, len(x)) scratch: k1..k4 and the stage state. ``x_next`` may not alias ``x``.
    """
    n = x.shape[0]
    k1 = work[0]
    k2 = work[1]
    k3 = work[2]
    k4 = work[3]
    xs = work[4]
    state_derivative_into(x, tau_motor, tau_ext_b, plant, k1)
    for j in range(n):
        xs[j] = x[j] + 0.5 * dt * k1[j]
    state_derivative_into(xs, tau_motor, tau_ext_b, plant, k2)
    for j in range(n):
        xs[j] = x[j] + 0.5 * dt * k2[j]
    state_derivative_into(xs, tau_motor, tau_ext_b, plant, k3)
    for j in range(n):
        xs[j] = x[j] + dt * k3[j]
    state_derivative_into(xs, tau_motor, tau_ext_b, plant, k4)
    for j in range(n):
        x_next[j] = x[j] + dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
    quat_normalize_into(x_next[3:7], x_next[3:7])
