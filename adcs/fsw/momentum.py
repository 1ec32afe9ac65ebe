"""Magnetorquer laws of the flight software: wheel-momentum dumping and B-dot detumbling.

Both read only what the flight software has: the magnetometer's body-frame field and the
wheel tachometers (adcs.sensors.magnetometer, adcs.actuators.reaction_wheel).

Dumping, the cross-product law (Camillo & Markley, "Orbit-averaged behavior of magnetic control
laws for momentum unloading", J. Guid. Control 3(6), 1980; Sidi, *Spacecraft Dynamics and
Control*, 1997, sec. 7.5): with the wheel momentum error dh_b = sum_i J_i Omega_i a_i - h_bias_b,

    m_b = k (dh_b x b_b) / |b_b|^2     =>   tau_b = m_b x b_b = -k dh_b,perp(b)

so the part of the error perpendicular to the field decays at the rate k (1/s); the field's
rotation over the orbit reaches every direction. The wheels then absorb tau_b: the attitude loop
keeps the attitude and the wheels give up the momentum.

Dumping towards an inertial bias (a DESIGN OPTION, ``bias_frame: inertial``): the target is the
bias momentum held fixed in inertial space, H_i = h_bias (the wheels' bias momentum written in the
inertial frame: the momentum they carry at the attitude q_bi = [0, 0, 0, 1]), seen in the body
through the flight software's estimated attitude,

    dh_b = sum_i J_i Omega_i a_i - C_bi(q_est) H_i,     m_b = k (dh_b x b_b) / |b_b|^2.

Why: a bias held in the body frame must turn with the body. With H_b = I omega_b + h_b,
dH_b/dt + omega_b x H_b = tau_b (Euler's equation in the body frame), so holding h_b fixed while
the body turns at omega_b takes the external torque omega_b x h_b. Under the thrust guidance
(canx45_ato.yaml) the body turns at 0.26 deg/s on average (a slew every 65 s): holding the
25 rad/s bias would take 8.1e-6 N m on average, more than 0.2 A m^2 torquers give in a 30 uT field
(6.8e-6 N m at best, and none along the field), so the wheels' momentum lags the body-held bias
and the wheels cross their drop-out band. An inertial bias is what the wheels keep by
themselves while the body turns (the total momentum is conserved): the magnetorquers then only
remove what the disturbances and the thruster jolts add, and each wheel's speed is the component
of C_bi H_i on its axis (minus I omega_b), near zero only while that axis is nearly
perpendicular to H_i: for attitudes spread over the sphere, a fraction 10 / |H_i| of the time
(|H_i| in rad/s of wheel speed; 10 rad/s the drop-out speed). Flown on canx45_ato.yaml's
guidance (verify.report.findings' drop-out dwell, wheels x / y / z): today's law 11.9 / 1.6 /
64.0 %; the inertial bias at 25 rad/s 19.9 / 20.9 / 31.3 %, at 100 rad/s
(scenarios/canx45_ato_momentum_option.yaml) 3.9 / 6.0 / 8.2 %; a feed-forward of omega_b x h_b
on the body-held bias, tried, 19.0 / 0.3 / 42.0 % (the torque is not there). With bias_frame body
(the default) the law is the cross-product law above, term for term.

B-dot (Stickler & Alfriend, "Elementary magnetic attitude control system", J. Spacecraft 13(5),
1976): m_b = -k_bdot db_b/dt, with db_b/dt from the difference of successive valid
magnetometer readings over their time apart; it removes rotational energy (the torque always
opposes the body rate across the field).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from adcs.core.attitude import quat_to_matrix_into, rotate_into
from adcs.core.batching import batched

LAW_NONE = 0
LAW_DUMPING = 1
LAW_BDOT = 2
LAWS = {"none": LAW_NONE, "dumping": LAW_DUMPING, "bdot": LAW_BDOT}


class MomentumLawParams(NamedTuple):
    law: int
    dumping_gain: float  # k, 1/s
    bdot_gain: float  # k_bdot, A m^2 s / T
    detumble_gain: float  # k_bdot of the detumble mode (adcs.fsw.modes), A m^2 s / T
    rotor_inertia: np.ndarray  # (N, W) kg m^2 (the flight software's belief)
    wheel_axes_b: np.ndarray  # (N, W, 3)
    h_bias_b: np.ndarray  # (N, 3) N m s, the wheel momentum to hold
    inertial_bias: bool  # hold h_bias as an inertial vector (the design option above), not a body one


def momentum_law_from_config(cfg, plant_one, bias_momentum_b, n_members: int, detumble_gain: float | None = None) -> MomentumLawParams:
    """From the validated ``flight_software.magnetorquer_law`` section (None: no law) and the
    detumble mode's B-dot gain (None: no detumble mode)."""
    law = LAW_NONE if cfg is None else LAWS[cfg.type]
    return MomentumLawParams(
        law=law,
        dumping_gain=0.0 if cfg is None else float(getattr(cfg, "gain_per_s", 0.0)),
        bdot_gain=0.0 if cfg is None else float(getattr(cfg, "gain_a_m2_s_per_t", 0.0)),
        detumble_gain=0.0 if detumble_gain is None else float(detumble_gain),
        rotor_inertia=batched(plant_one.rotor_inertia, n_members),
        wheel_axes_b=batched(plant_one.wheel_axes_b, n_members),
        h_bias_b=batched(bias_momentum_b, n_members),
        inertial_bias=cfg is not None and getattr(cfg, "bias_frame", "body") == "inertial",
    )


@njit(cache=True)
def momentum_law_into(params, detumbling, b, t_s, b_b, b_valid, wheel_speed_meas, q_bi_est, memory, m_cmd_b):
    """The commanded dipole (3,) into m_cmd_b: the scenario's law, or B-dot with the detumble
    gain when ``detumbling``; q_bi_est (4,): the estimated attitude (read only by the dumping
    law towards an inertial bias). ``memory`` (4,) keeps [t, b_b] of the last valid field reading for
    B-dot (t = -inf before the first); no command without a valid field."""
    for r in range(3):
        m_cmd_b[r] = 0.0
    law = LAW_BDOT if detumbling else params.law
    bdot_gain = params.detumble_gain if detumbling else params.bdot_gain
    if law == LAW_NONE or not b_valid:
        return
    b2 = b_b[0] * b_b[0] + b_b[1] * b_b[1] + b_b[2] * b_b[2]
    if law == LAW_DUMPING:
        if b2 <= 0.0:
            return
        _dumping_into(params, b, b_b, b2, wheel_speed_meas, q_bi_est, m_cmd_b)
    else:
        dt = t_s - memory[0]
        if np.isfinite(memory[0]) and dt > 0.0:
            for r in range(3):
                m_cmd_b[r] = -bdot_gain * (b_b[r] - memory[1 + r]) / dt
        memory[0] = t_s
        for r in range(3):
            memory[1 + r] = b_b[r]


@njit(cache=True)
def _dumping_into(params, b, b_b, b2, wheel_speed_meas, q_bi_est, m_cmd_b):
    """m_b = k (dh_b x b_b) / |b_b|^2 with dh_b = h_b - h_bias_b, or h_b - C_bi(q_est) H_i towards
    an inertial bias (module docstring); b2 = |b_b|^2 > 0."""
    if params.inertial_bias:
        c_bi = np.empty((3, 3))
        quat_to_matrix_into(q_bi_est, c_bi)
        target = np.empty(3)
        rotate_into(c_bi, params.h_bias_b[b], target)
        d0, d1, d2 = -target[0], -target[1], -target[2]
    else:
        d0, d1, d2 = -params.h_bias_b[b, 0], -params.h_bias_b[b, 1], -params.h_bias_b[b, 2]
    for i in range(wheel_speed_meas.shape[0]):
        hw = params.rotor_inertia[b, i] * wheel_speed_meas[i]
        d0 += hw * params.wheel_axes_b[b, i, 0]
        d1 += hw * params.wheel_axes_b[b, i, 1]
        d2 += hw * params.wheel_axes_b[b, i, 2]
    k = params.dumping_gain / b2
    m_cmd_b[0] = k * (d1 * b_b[2] - d2 * b_b[1])
    m_cmd_b[1] = k * (d2 * b_b[0] - d0 * b_b[2])
    m_cmd_b[2] = k * (d0 * b_b[1] - d1 * b_b[0])
