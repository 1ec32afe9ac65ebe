"""Reaction wheel: command -> motor torque delivered to the rotor, for one RK4 substep.

Model of this slice (GNB ADCS reference section 5, "mechanics"):

    J dOmega/dt = tau_motor - B Omega - J a . domega_b/dt          (rotor, speed relative to body)
    tau_motor  = clip(tau_cmd + c B Omega, -tau_max, +tau_max), and 0 when |Omega| >= Omega_max
                 and the command would spin the wheel further up (the driver stops accelerating).

c = 1 models the wheel's own closed torque loop (reference section 5: 93 Hz, integral terms),
which delivers the commanded NET torque by supplying the friction torque on top, so friction
never reaches the attitude loop while the motor is within its limit; c = 0 is a bare motor
(coast-down tests). Without compensation a PD attitude loop sees B Omega (2.5 uN m at
25 rad/s with B = 1e-7) as a constant disturbance and holds a standing error of tau / Kp.

The viscous term B Omega lives in the rigid-body derivative (adcs.dynamics) because it is
continuous in Omega; this module decides only the motor torque, which is held over a substep.
The seam for the full wheel model (second-order torque-loop lag of ~7 s, stiction square wave
below 10 rad/s, noise) is ``wheel_motor_torque_into``: it gets the wheel state and the
substep length and may later carry internal states of its own.

Sign convention: a positive motor torque accelerates the rotor along its spin axis a; the
spacecraft body receives the reaction -a tau_motor.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from adcs.batching import batched
from adcs.config.units import MILLI, RPM


class WheelDrive(NamedTuple):
    """Drive parameters of the wheels of one member, (n_wheels,) each, SI."""

    max_torque: np.ndarray  # N m, motor torque limit
    max_speed: np.ndarray  # rad/s
    viscous_damping: np.ndarray  # N m s/rad, B
    friction_compensation: np.ndarray  # 1.0: the torque loop supplies B Omega; 0.0: bare motor


def drive_from_config(wheels, n_members: int) -> WheelDrive:
    """Batched drive parameters (N, W) from the validated ``spacecraft.wheels`` list."""
    return WheelDrive(
        max_torque=batched([w.max_torque_mn_m * MILLI for w in wheels], n_members),
        max_speed=batched([w.max_speed_rpm * RPM for w in wheels], n_members),
        viscous_damping=batched([w.viscous_damping_n_m_s for w in wheels], n_members),
        friction_compensation=batched([1.0 if w.friction_compensation else 0.0 for w in wheels], n_members),
    )


@njit(cache=True, inline="always")
def member_drive(drive, b):
    """Member b's parameters of a batched drive."""
    return WheelDrive(drive.max_torque[b], drive.max_speed[b], drive.viscous_damping[b], drive.friction_compensation[b])


@njit(cache=True, inline="always")
def wheel_motor_torque_into(tau_cmd_n_m, speed_rad_s, wheels, out):
    """Delivered motor torque per wheel (N m) for commanded torques and current speeds."""
    for i in range(tau_cmd_n_m.shape[0]):
        tau = tau_cmd_n_m[i] + wheels.friction_compensation[i] * wheels.viscous_damping[i] * speed_rad_s[i]
        tau = min(max(tau, -wheels.max_torque[i]), wheels.max_torque[i])
        if abs(speed_rad_s[i]) >= wheels.max_speed[i] and tau * speed_rad_s[i] > 0.0:
            tau = 0.0
        out[i] = tau
