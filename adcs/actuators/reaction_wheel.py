"""Reaction wheel (Sinclair, GNB; reference section 5): command -> torque delivered to the rotor.

Model, per wheel, over one RK4 substep of length dt (the simulator holds the result over it):

    torque loop   tau_l'' + 2 zeta wn tau_l' + wn^2 tau_l = wn^2 tau_cmd       (second-order lag)
    motor torque  tau_m = clip(tau_l + c (B Omega + T_c sgn Omega), -tau_max, tau_max),
                  0 when |Omega| >= Omega_max and tau_m would spin the wheel further up,
                  0 in the "off" half of a square wave of period P while |Omega| < Omega_s
    rotor         J (a . domega_b/dt + dOmega/dt) = tau_m - T_c sgn Omega - B Omega  (adcs.dynamics)

- The torque loop (93 Hz, integral and double-integral terms in the source) makes the delivered
  torque a second-order lag of the command. wn is set so that the 2 % settling time of its step
  response equals the configured one exactly (7 s re-tuned, ~40 s first tuning): wn = T1(zeta) /
  Ts, with T1 the settling time of the unit-wn step response, found once numerically. The lag is
  linear and its input is held over the frame, so it is advanced by its exact zero-order-hold
  transition (Phi, Gamma from the matrix exponential) at every substep, and the torque applied
  over the substep is the lag output's exact mean over it. ``torque_loop_settling_s: null``
  delivers the command at once (tau_l = tau_cmd).
- c = 1 models the loop delivering the commanded NET torque by supplying the friction torque on
  top (friction never reaches the attitude loop while the motor is within its limit); c = 0 is a
  bare motor (coast-down tests). Without compensation a PD loop sees B Omega (2.5 uN m at 25
  rad/s with B = 1e-7) as a constant disturbance and holds a standing error of tau / Kp.
- Stiction near zero speed (the source's model): below Omega_s = 10 rad/s the wheel drops out on
  and off; here its torque and its speed reading are zeroed in alternate half periods.
- The viscous term lives in the rigid-body derivative (continuous in Omega); the Coulomb term
  T_c sgn(Omega) is held over the substep with the sign at its start.
- Measured speed (wheel tachometer): Omega + white noise, quantised, 0 while dropped out.

A wheel without a preset is ideal: no lag, no drop-out (stiction_speed 0), friction compensated.
The Sinclair wheel's quirks come by name, ``preset: sinclair_rw`` (:data:`WHEEL_PRESETS`,
adcs.core.presets; stated keys override the preset's).

Sign convention: a positive motor torque accelerates the rotor along its spin axis a; the
spacecraft body receives the reaction -a tau_m.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from numba import njit
from scipy import linalg

from adcs.core import derived_cache
from adcs.core.batching import batched
from adcs.core.channels import ChannelSpec
from adcs.core.noise import normal
from adcs.core.presets import Preset, catalogue_of
from adcs.core.units import MILLI, RPM

STREAM = 5001  # noise stream of the wheel tachometers (adcs.core.noise)

_SINCLAIR = {
    "rotor_inertia_kg_m2": (5.16e-5, "rotor inertia Is (reference section 5)"),
    "torque_loop_settling_s": (7.0, "the re-tuned torque loop settles in about 7 s (reference section 5)"),
    "torque_loop_damping_ratio": (0.7, "ASSUMPTION: 0.7; the reference gives the loop's settling time, not its damping"),
    "stiction_speed_rad_s": (10.0, "below 10 rad/s the wheel drops out on and off (reference section 5)"),
    "stiction_period_s": (2.0, "ASSUMPTION: 2 s period of the drop-out square wave; not in the reference"),
}
WHEEL_PRESETS = catalogue_of(
    Preset("sinclair_rw", "the Sinclair wheel of the GNB bus, its torque loop re-tuned (reference section 5)", _SINCLAIR),
    Preset("sinclair_rw_first_tuning", "the Sinclair wheel with its first torque-loop tuning (reference section 5)",
           _SINCLAIR | {"torque_loop_settling_s": (40.0, "the first tuning settled in about 40 s and destabilised "
                                                         "the 50 s spacecraft controller (reference section 5)")}),
)


class WheelDrive(NamedTuple):
    """Drive parameters, (W,) per member or (N, W) batched, SI."""

    max_torque: np.ndarray  # N m, motor torque limit
    max_speed: np.ndarray  # rad/s
    viscous_damping: np.ndarray  # N m s/rad, B
    friction_compensation: np.ndarray  # 1.0: the torque loop supplies the friction torque; 0.0: bare motor
    coulomb_friction: np.ndarray  # N m, T_c
    lag_on: np.ndarray  # 1.0: second-order torque loop; 0.0: the command is delivered at once
    lag_phi: np.ndarray  # (.., W, 2, 2) substep transition of [tau_l, dtau_l/dt]
    lag_gamma: np.ndarray  # (.., W, 2) substep input vector
    lag_mean_state: np.ndarray  # (.., W, 2): mean of tau_l over the substep = m_s . s + m_u tau_cmd
    lag_mean_input: np.ndarray  # (.., W)
    stiction_speed: np.ndarray  # rad/s
    stiction_period: np.ndarray  # s
    speed_noise: np.ndarray  # rad/s, std of the tachometer noise
    speed_lsb: np.ndarray  # rad/s, 0: not quantised


class WheelRecord(NamedTuple):
    wheel_speed_meas: np.ndarray


WHEEL_CHANNELS = (
    ChannelSpec("wheel_speed_meas", ("W",), "rad/s", "wheel axes", "wheel tachometer reading (noise, quantisation, drop-outs)"),
)


def unit_step_response(zeta: float, t: np.ndarray) -> np.ndarray:
    """Step response of 1 / (s^2 + 2 zeta s + 1) in closed form (Ogata, *Modern Control
    Engineering*, sec. 5-3): with the poles s1,2 = -zeta +/- sqrt(zeta^2 - 1) (complex for
    zeta < 1), y = 1 + (s2 e^(s1 t) - s1 e^(s2 t)) / (s1 - s2); y = 1 - e^-t (1 + t) at zeta = 1.
    (scipy.signal.step integrates the same system numerically: 0.8 s on the grid below, which
    every run paid at start-up.)"""
    if zeta == 1.0:
        return 1.0 - np.exp(-t) * (1.0 + t)
    root = np.sqrt(complex(zeta * zeta - 1.0))
    s1, s2 = -zeta + root, -zeta - root
    return (1.0 + (s2 * np.exp(s1 * t) - s1 * np.exp(s2 * t)) / (s1 - s2)).real


@lru_cache(maxsize=None)
def unit_settling_time(zeta: float) -> float:
    """2 % settling time of the step response of wn^2 / (s^2 + 2 zeta s + wn^2) for wn = 1 rad/s
    (the last time the response is outside 1 +/- 0.02, on a 1e-4 s grid)."""
    t = np.linspace(0.0, 40.0 / min(zeta, 1.0 / zeta) + 40.0, 400_001)
    y = unit_step_response(zeta, t)
    outside = np.nonzero(np.abs(y - 1.0) > 0.02)[0]
    return float(t[outside[-1] + 1])


def torque_loop_discretisation(settling_s: float, zeta: float, dt_s: float):
    """(Phi (2, 2), Gamma (2,), mean_state (2,), mean_input) of the lag over a substep dt_s.

    The integral of tau_l is appended as a third state so that one matrix exponential of the
    augmented system [[A, 0, B], [e1^T, 0, 0], 0] dt gives the transition, the input vector and
    the substep mean of tau_l together (exact for an input held over the substep).
    """
    wn = unit_settling_time(zeta) / settling_s
    m = np.zeros((4, 4))
    m[0, 1] = 1.0
    m[1, 0], m[1, 1], m[1, 3] = -wn * wn, -2.0 * zeta * wn, wn * wn
    m[2, 0] = 1.0
    e = linalg.expm(m * dt_s)
    return e[:2, :2], e[:2, 3], e[2, :2] / dt_s, e[2, 3] / dt_s


def drive_from_config(wheels, n_members: int, dt_s: float) -> WheelDrive:
    """Batched drive parameters (N, W, ...) from the validated ``spacecraft.wheels`` list, for
    RK4 substeps of dt_s."""
    lags = []
    for w in wheels:
        if w.torque_loop_settling_s is None:
            lags.append((np.eye(2), np.zeros(2), np.zeros(2), 1.0))
        else:
            # from the set-up cache (adcs.core.derived_cache): a warm run skips unit_settling_time's
            # 400 001-point step response (40 ms)
            lag_inputs = (float(w.torque_loop_settling_s), float(w.torque_loop_damping_ratio), float(dt_s))
            lags.append(derived_cache.cached("torque_loop", lag_inputs, lambda: torque_loop_discretisation(*lag_inputs)))
    per_wheel = lambda f: batched([f(w) for w in wheels], n_members)  # noqa: E731
    return WheelDrive(
        max_torque=per_wheel(lambda w: w.max_torque_mn_m * MILLI),
        max_speed=per_wheel(lambda w: w.max_speed_rpm * RPM),
        viscous_damping=per_wheel(lambda w: w.viscous_damping_n_m_s),
        friction_compensation=per_wheel(lambda w: 1.0 if w.friction_compensation else 0.0),
        coulomb_friction=per_wheel(lambda w: w.coulomb_friction_mn_m * MILLI),
        lag_on=per_wheel(lambda w: 0.0 if w.torque_loop_settling_s is None else 1.0),
        lag_phi=batched([lag[0] for lag in lags], n_members),
        lag_gamma=batched([lag[1] for lag in lags], n_members),
        lag_mean_state=batched([lag[2] for lag in lags], n_members),
        lag_mean_input=batched([lag[3] for lag in lags], n_members),
        stiction_speed=per_wheel(lambda w: w.stiction_speed_rad_s),
        stiction_period=per_wheel(lambda w: w.stiction_period_s),
        speed_noise=per_wheel(lambda w: w.speed_noise_rad_s),
        speed_lsb=per_wheel(lambda w: w.speed_lsb_rad_s),
    )


@njit(cache=True, inline="always")
def member_drive(drive, b):
    """Member b's parameters of a batched drive."""
    return WheelDrive(
        drive.max_torque[b], drive.max_speed[b], drive.viscous_damping[b], drive.friction_compensation[b],
        drive.coulomb_friction[b], drive.lag_on[b], drive.lag_phi[b], drive.lag_gamma[b], drive.lag_mean_state[b],
        drive.lag_mean_input[b], drive.stiction_speed[b], drive.stiction_period[b], drive.speed_noise[b],
        drive.speed_lsb[b],
    )


@njit(cache=True, inline="always")
def _dropped_out(drive, i, speed, t_s):
    """In the off half-period of the low-speed drop-out square wave."""
    if abs(speed) >= drive.stiction_speed[i]:
        return False
    return int(math.floor(2.0 * t_s / drive.stiction_period[i])) % 2 == 1


@njit(cache=True, inline="always")
def wheel_motor_torque_into(tau_cmd_n_m, speed_rad_s, drive, lag_state, t_s, motor_out, applied_out):
    """Motor torque per wheel (N m) over the substep starting at t_s into ``motor_out``, and the
    torque it applies net of Coulomb friction into ``applied_out`` (what adcs.dynamics takes);
    advances the torque-loop states ``lag_state`` (W, 2) by the substep."""
    for i in range(tau_cmd_n_m.shape[0]):
        if drive.lag_on[i] != 0.0:
            s0, s1 = lag_state[i, 0], lag_state[i, 1]
            tau = drive.lag_mean_state[i, 0] * s0 + drive.lag_mean_state[i, 1] * s1 + drive.lag_mean_input[i] * tau_cmd_n_m[i]
            phi, gamma = drive.lag_phi[i], drive.lag_gamma[i]
            lag_state[i, 0] = phi[0, 0] * s0 + phi[0, 1] * s1 + gamma[0] * tau_cmd_n_m[i]
            lag_state[i, 1] = phi[1, 0] * s0 + phi[1, 1] * s1 + gamma[1] * tau_cmd_n_m[i]
        else:
            tau = tau_cmd_n_m[i]
        speed = speed_rad_s[i]
        coulomb = drive.coulomb_friction[i] * (1.0 if speed > 0.0 else (-1.0 if speed < 0.0 else 0.0))
        tau = tau + drive.friction_compensation[i] * (drive.viscous_damping[i] * speed + coulomb)
        tau = min(max(tau, -drive.max_torque[i]), drive.max_torque[i])
        if abs(speed) >= drive.max_speed[i] and tau * speed > 0.0:
            tau = 0.0
        if _dropped_out(drive, i, speed, t_s):
            tau = 0.0
        motor_out[i] = tau
        applied_out[i] = tau - coulomb


@njit(cache=True, inline="always")
def wheel_speed_reading_into(drive, key, k, speed_rad_s, t_s, out):
    """Tachometer reading per wheel at frame k: Omega + noise, quantised, 0 while dropped out."""
    n = speed_rad_s.shape[0]
    for i in range(n):
        value = speed_rad_s[i] + drive.speed_noise[i] * normal(key, STREAM, k * n + i)
        if drive.speed_lsb[i] > 0.0:
            value = drive.speed_lsb[i] * math.floor(value / drive.speed_lsb[i] + 0.5)
        out[i] = 0.0 if _dropped_out(drive, i, speed_rad_s[i], t_s) else value
