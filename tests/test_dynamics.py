"""Tests of the plant (adcs.dynamics) and the wheel drive, flown through adcs.fly.simulation.fly.

Every test flies the real numba frame loop with the open-loop controller (zero commands for
torque-free cases) and checks the recorded truth against physics derived independently:
conservation laws, closed-form solutions of Euler's equations, and RK4's convergence order.

Equations under test (adcs/dynamics.py docstring), I_b including the rotors, Omega relative to
the body, I_s = I_b - sum J a a^T:

    h_b = I_b w + sum J Omega a,        dh_b/dt + w x h_b = tau_ext
    J (a . dw/dt + dOmega/dt) = tau_motor - B Omega

Kinetic energy (rotor absolute axial rate a.w + Omega; the rotors' transverse inertia sits in
I_s): T = 1/2 w^T I_s w + 1/2 sum J (a.w + Omega)^2. Without motor torque and friction both h_i
and T are invariants of the exact flow.

All FlightInputs arrays are made writable C-contiguous copies (``_writable``): numba
specialises ``fly`` on array flags too (a read-only array is a different type), so a mix would
compile the ~30 s kernel more than once.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from adcs.actuators.reaction_wheel import WheelDrive
from adcs.core.attitude import quat_from_axis_angle, quat_multiply, quat_to_matrix
from adcs.dynamics import RigidBodyWheels, make_rigid_body_wheels
from adcs.environment.stage import ExternalTorque, environment_arrays
from adcs.fly.simulation import Timing, fly
from adcs.fsw.control import CONTROLLER_OPEN_LOOP, ControllerParams
from adcs.fsw.ephemeris import no_ephemeris
from adcs.fsw.guidance import quaternion_schedule

ROOT = Path(__file__).resolve().parents[1]

# CanX-4&5 scenario inertia (scenarios/canx45_slew90.yaml): products of inertia, no principal body axis
INERTIA = np.array([[0.0470, 0.0012, -0.0008], [0.0012, 0.0520, 0.0015], [-0.0008, 0.0015, 0.0430]])
J_ROTOR = 5.16e-5  # kg m^2 (reference section 5)
SKEW = np.array([1.0, 1.0, 1.0]) / math.sqrt(3.0)


def _arr(a):
    return np.array(a, dtype=np.float64, order="C", copy=True)


def _writable(value):
    """Writable C-contiguous copies of every array, also inside nested NamedTuples."""
    if isinstance(value, np.ndarray):
        return np.array(value, order="C", copy=True)
    if isinstance(value, tuple) and hasattr(value, "_fields"):
        return type(value)(*(_writable(v) for v in value))
    return value


def _unit(q):
    q = np.asarray(q, float)
    return q / np.linalg.norm(q)


def _scenario_inputs(batch_size):
    """FlightInputs of the bundled CanX-4&5 slew through adcs.fly.build, as writable copies."""
    from adcs.core.loader import load_model
    from adcs.fly.build import build
    from adcs.scenario.schema import Scenario

    path = ROOT / "scenarios" / "canx45_slew90.yaml"
    built = build(load_model(path, Scenario), path.parent, batch_size=batch_size)
    return _writable(built.inputs)


_BASE = None


def _base_inputs():
    """Defaults for the fields these tests do not set (e.g. the environment, which is off)."""
    global _BASE
    if _BASE is None:
        _BASE = _scenario_inputs(1)
    return _BASE


def make_inputs(
    inertia,
    axes,
    omega0,
    q0,
    speeds0,
    *,
    rotor_inertia=J_ROTOR,
    damping=0.0,
    max_torque=1.0,
    max_speed=1e6,
    compensation=0.0,
    frame_s=1.0,
    n_frames=100,
    n_sub=10,
    command_times=(0.0,),
    command_torque=None,
):
    """FlightInputs of ONE member flying open loop (commands from the table, zero by default),
    no external torque, environment off."""
    axes = np.asarray(axes, float).reshape(-1, 3)
    n_w = axes.shape[0]
    plant = make_rigid_body_wheels(
        inertia, axes, np.broadcast_to(rotor_inertia, (n_w,)), np.broadcast_to(damping, (n_w,))
    )
    shape = (len(command_times), n_w)
    cmd = np.zeros(shape) if command_torque is None else np.reshape(command_torque, shape)
    one = lambda a: _arr(np.asarray(a, float)[None])  # noqa: E731
    base = _base_inputs()
    return base._replace(
        timing=Timing(frame_s=float(frame_s), n_frames=int(n_frames), n_sub=int(n_sub)),
        x0=one(np.concatenate([omega0, _unit(q0), speeds0])),
        plant=RigidBodyWheels(*(one(a) for a in plant)),
        drive=ideal_drive(n_w, max_torque, max_speed, plant.viscous_damping, compensation),
        targets=quaternion_schedule(_arr([np.inf]), one(_unit(q0)[None])),
        controller=ControllerParams(
            kind=CONTROLLER_OPEN_LOOP, frame_s=float(frame_s), shortest_error=True, k_w=one(np.zeros((3, 3))), k_e=one(np.zeros((3, 3))),
            k_i=one(np.zeros((3, 3))), integral_limit_s=one(np.full(3, np.inf)), wheel_from_body=one(np.zeros((n_w, 3))),
            command_times=_arr(command_times), command_torque=one(cmd),
        ),
        external=ExternalTorque(_arr([0.0]), one(np.zeros((1, 3)))),
        environment=environment_arrays(None, int(n_frames) + 1),  # torque-free: no orbit, no disturbances
        ephemeris=no_ephemeris(np.arange(int(n_frames) + 1) * float(frame_s)),  # the on-board clock is true time
    )


def ideal_drive(n_w, max_torque, max_speed, damping, compensation):
    """A batch-of-one WheelDrive that delivers the command at once (no torque-loop lag, no
    Coulomb friction, no low-speed drop-out, exact tachometer)."""
    w = lambda v: _arr(np.broadcast_to(v, (1, n_w)))  # noqa: E731
    return WheelDrive(
        max_torque=w(max_torque), max_speed=w(max_speed), viscous_damping=w(damping), friction_compensation=w(compensation),
        coulomb_friction=w(0.0), lag_on=w(0.0), lag_phi=_arr(np.broadcast_to(np.eye(2), (1, n_w, 2, 2))),
        lag_gamma=_arr(np.zeros((1, n_w, 2))), lag_mean_state=_arr(np.zeros((1, n_w, 2))), lag_mean_input=w(1.0),
        stiction_speed=w(0.0), stiction_period=w(1.0), speed_noise=w(0.0), speed_lsb=w(0.0),
    )


def member(inputs, b):
    """Member b of a batch as a batch of one (every per-member array sliced; shared ones kept)."""
    own = lambda a: _arr(a[b : b + 1])  # noqa: E731
    return inputs._replace(
        member_keys=inputs.member_keys[b : b + 1].copy(),
        x0=own(inputs.x0),
        plant=RigidBodyWheels(*(own(a) for a in inputs.plant)),
        drive=WheelDrive(*(own(a) for a in inputs.drive)),
        targets=inputs.targets._replace(q_ti=own(inputs.targets.q_ti)),
        controller=inputs.controller._replace(
            k_w=own(inputs.controller.k_w), k_e=own(inputs.controller.k_e), k_i=own(inputs.controller.k_i),
            integral_limit_s=own(inputs.controller.integral_limit_s), wheel_from_body=own(inputs.controller.wheel_from_body), command_torque=own(inputs.controller.command_torque),
        ),
        external=inputs.external._replace(torque_b=own(inputs.external.torque_b)),
    )


def record_arrays(rec):
    """{"stage.channel": (N, T, ...) array} of a FlightRecord."""
    return {f"{stage}.{name}": arr for stage, part in zip(rec._fields, rec) for name, arr in zip(part._fields, part)}


def invariants(inputs, rec, b=0):
    """(h_i (T, 3), kinetic energy (T,)) of member b from the recorded truth."""
    ib = inputs.plant.inertia_b[b]
    axes = inputs.plant.wheel_axes_b[b]
    j = inputs.plant.rotor_inertia[b]
    w = rec.truth.omega_b[b]
    speed = rec.truth.wheel_speed[b]
    h_b = w @ ib.T + (speed * j) @ axes
    C_bi = quat_to_matrix(rec.truth.q_bi[b])
    h_i = np.einsum("tji,tj->ti", C_bi, h_b)  # h_i = C_bi^T h_b
    i_s = ib - np.einsum("i,ij,ik->jk", j, axes, axes)
    energy = 0.5 * np.einsum("ti,ij,tj->t", w, i_s, w) + 0.5 * np.sum(j * (w @ axes.T + speed) ** 2, axis=1)
    return h_i, energy


def times(inputs):
    return np.arange(inputs.timing.n_frames + 1) * inputs.timing.frame_s


# ---------------------------------------------------------------------------------------------
# Torque-free motion with spinning wheels: conservation laws
# ---------------------------------------------------------------------------------------------

Q0 = _unit([0.1, 0.2, -0.3, 0.9])
W0 = np.array([0.05, -0.03, 0.04])  # rad/s


@pytest.mark.parametrize(
    "axes, speeds",
    [
        (np.eye(3), [25.0, -32.0, 40.0]),
        (np.vstack([np.eye(3), SKEW]), [25.0, -32.0, 40.0, 30.0]),
    ],
    ids=["three-orthogonal", "four-with-skewed"],
)
def test_torque_free_conserves_inertial_momentum_and_energy(axes, speeds):
    inp = make_inputs(INERTIA, axes, W0, Q0, np.array(speeds), n_frames=1000, n_sub=10)  # 1000 s, dt 0.1 s
    rec = fly(inp)
    h_i, energy = invariants(inp, rec)
    h_err = np.max(np.linalg.norm(h_i - h_i[0], axis=1)) / np.linalg.norm(h_i[0])
    t_err = np.max(np.abs(energy - energy[0])) / energy[0]
    q_err = np.max(np.abs(np.linalg.norm(rec.truth.q_bi[0], axis=1) - 1.0))
    # RK4 at dt = 0.1 s on motion whose fastest rate is ~0.1 rad/s: local error
    # ~(0.01)^5/120 ~ 1e-13 per step, 1e4 steps -> ~1e-9 worst case; measured 6e-12 / 1.9e-11
    # (h_i, three / four wheels) and 1.2e-14 / 7.5e-15 (T). 1e-9 relative is the brief's
    # bound. |q| is renormalised every step: measured |q| - 1 <= 2.2e-16 (one ulp).
    assert h_err < 1e-9, h_err
    assert t_err < 1e-9, t_err
    assert q_err < 1e-12, q_err
    # the case is not trivial: the body really tumbles (the attitude moves a lot) and the
    # wheels exchange momentum with the body (their relative speeds change)
    assert np.max(np.abs(rec.truth.omega_b[0] - W0)) > 1e-2
    assert np.max(np.abs(rec.truth.wheel_speed[0] - speeds)) > 1e-2
    # and without friction/torque the rotors' ABSOLUTE axial rates are constants
    abs_rate = rec.truth.omega_b[0] @ inp.plant.wheel_axes_b[0].T + rec.truth.wheel_speed[0]
    np.testing.assert_allclose(abs_rate, np.broadcast_to(abs_rate[0], abs_rate.shape), rtol=0, atol=1e-9)


def test_invariants_detect_a_wrong_plant():
    # Sanity of the check itself: the same case flown with the wrong rotor inertia in h
    # (as if the wheel momentum were left out) is NOT conserved -> the metric can fail.
    inp = make_inputs(INERTIA, np.eye(3), W0, Q0, np.array([25.0, -32.0, 40.0]), n_frames=300)
    rec = fly(inp)
    wrong = inp._replace(plant=inp.plant._replace(rotor_inertia=_arr(0.5 * inp.plant.rotor_inertia)))
    h_i, _ = invariants(wrong, rec)
    assert np.max(np.linalg.norm(h_i - h_i[0], axis=1)) / np.linalg.norm(h_i[0]) > 1e-3


# ---------------------------------------------------------------------------------------------
# Torque-free axisymmetric rigid body: closed-form nutation
# ---------------------------------------------------------------------------------------------

I_T, I_A = 0.040, 0.060  # transverse and axial (symmetry axis = body z)
W0_AXI = np.array([0.03, -0.04, 0.2])  # rad/s: |w_t| = 0.05, w3 = 0.2


def nutation_closed_form(t, w0, i_t, i_a):
    """Hughes ch. 4 / Wertz 15.2: w1 + i w2 = (w10 + i w20) exp(i lam t), lam = (I3 - I1)/I1 w3."""
    lam = (i_a - i_t) / i_t * w0[2]
    z = (w0[0] + 1j * w0[1]) * np.exp(1j * lam * t)
    return np.stack([z.real, z.imag, np.full_like(t, w0[2])], axis=-1), lam


def check_nutation(inp, rec, i_t, i_a, w0):
    t = times(inp)
    expected, lam = nutation_closed_form(t, w0, i_t, i_a)
    rate_err = np.max(np.abs(rec.truth.omega_b[0] - expected))
    # attitude: h_i is fixed; the symmetry axis b3 cones about it at the constant nutation
    # angle theta (tan theta = I_t |w_t| / (I_a w3)) with inertial precession rate |h| / I_t
    h_b0 = np.array([i_t * w0[0], i_t * w0[1], i_a * w0[2]])
    h_mag = np.linalg.norm(h_b0)
    C_bi = quat_to_matrix(rec.truth.q_bi[0])
    b3_i = C_bi[:, 2, :]  # row 3 of C_bi = body z in inertial components
    h_i = C_bi[0].T @ h_b0
    h_hat = h_i / h_mag
    theta = math.atan2(i_t * math.hypot(w0[0], w0[1]), i_a * w0[2])
    nut_angle = np.arctan2(np.linalg.norm(np.cross(b3_i, h_hat), axis=1), b3_i @ h_hat)
    nut_err = np.max(np.abs(nut_angle - theta))
    # precession: azimuth of b3 about h_hat in a fixed inertial basis (u, v)
    u = np.cross(h_hat, b3_i[0])
    u /= np.linalg.norm(u)
    v = np.cross(h_hat, u)
    phi = np.unwrap(np.arctan2(b3_i @ v, b3_i @ u))
    prec_err = np.max(np.abs((phi - phi[0]) - h_mag / i_t * t))
    return rate_err, nut_err, prec_err, lam, theta


def test_axisymmetric_rigid_body_without_wheels_matches_closed_form():
    # zero wheels: the plant is exactly Euler's rigid body. dt = 0.05 s (n_sub 20).
    inp = make_inputs(np.diag([I_T, I_T, I_A]), np.zeros((0, 3)), W0_AXI, [0, 0, 0, 1], np.zeros(0), n_frames=400, n_sub=20)
    rec = fly(inp)
    rate_err, nut_err, prec_err, lam, theta = check_nutation(inp, rec, I_T, I_A, W0_AXI)
    assert 400.0 * abs(lam) / (2 * math.pi) > 6.0  # lam = 0.1 rad/s: 6.4 nutation periods flown
    assert theta == pytest.approx(math.atan(1.0 / 6.0))  # nutation angle 9.46 deg
    # Tolerances: the errors are RK4 truncation, measured to scale as dt^4 (dt 0.2 / 0.1 /
    # 0.05 s): rates 2.6e-9 / 1.6e-10 / 1.0e-11 rad/s, nutation angle 2.3e-9 / 1.5e-10 / 9e-12
    # rad, precession phase (|h|/I_t = 0.335 rad/s, the fastest motion, accumulated over 400 s)
    # 1.8e-7 / 1.1e-8 / 7.0e-10 rad. At dt = 0.05 s all sit >= 14x under the brief's 1e-8.
    assert rate_err < 1e-8, rate_err
    assert nut_err < 1e-8, nut_err
    assert prec_err < 1e-8, prec_err


def test_axisymmetric_body_with_inertially_idle_rotors_matches_closed_form():
    # With wheels, "zero wheel speed" is relative to the body and does NOT stay zero: a
    # frictionless rotor keeps its ABSOLUTE axial rate a.w + Omega. Setting Omega0 = -a.w0
    # (rotors idle inertially) makes the wheels' momentum sum J (a.w + Omega) a vanish for
    # all time, so the body is a rigid body of inertia I_s = I_b - J 1 (three orthogonal
    # identical wheels); choose I_b so that I_s is the axisymmetric diag(I_T, I_T, I_A).
    inertia_b = np.diag([I_T, I_T, I_A]) + J_ROTOR * np.eye(3)
    speeds0 = -W0_AXI.copy()  # a_i = e_i
    inp = make_inputs(inertia_b, np.eye(3), W0_AXI, [0, 0, 0, 1], speeds0, n_frames=400, n_sub=20)
    rec = fly(inp)
    rate_err, nut_err, prec_err, _, _ = check_nutation(inp, rec, I_T, I_A, W0_AXI)
    assert rate_err < 1e-8, rate_err  # same budget as the wheel-less body
    assert nut_err < 1e-8, nut_err
    assert prec_err < 1e-8, prec_err
    # Contrast (shows the test discriminates): wheels starting at zero RELATIVE speed carry a
    # body-fixed momentum J w0 and the body is a gyrostat: its nutation rate shifts by
    # J w3 / I_t = 2.6e-4 rad/s, which after 400 s puts the rates 5.2e-3 rad/s off (measured)
    rec0 = fly(inp._replace(x0=_arr(np.concatenate([W0_AXI, [0, 0, 0, 1], np.zeros(3)])[None])))
    expected, _ = nutation_closed_form(times(inp), W0_AXI, I_T, I_A)
    assert np.max(np.abs(rec0.truth.omega_b[0] - expected)) > 1e-6


# ---------------------------------------------------------------------------------------------
# Internal torque exchange
# ---------------------------------------------------------------------------------------------


def test_constant_motor_torque_exchanges_momentum_in_closed_form():
    # Diagonal body, one wheel on x, everything at rest, friction off, constant motor torque.
    # h_b = 0 at t = 0 and no external torque -> h_b = 0 for all t, so w x h_b = 0 and the
    # docstring's equations reduce to
    #   I_s dw/dt = -a tau  ->  w_x(t) = -tau t / (I_1 - J)      (I_s = diag(I_1 - J, I_2, I_3))
    #   dOmega/dt = tau / J - dw_x/dt  ->  Omega(t) = tau t (1/J + 1/(I_1 - J))
    # Both are linear in t, which RK4 integrates exactly: agreement to rounding.
    tau, i1 = 1e-4, 0.047
    inertia = np.diag([i1, 0.052, 0.043])
    inp = make_inputs(inertia, [[1.0, 0.0, 0.0]], np.zeros(3), [0, 0, 0, 1], np.zeros(1), command_torque=[tau], n_frames=30)
    rec = fly(inp)
    t = times(inp)
    np.testing.assert_allclose(rec.truth.omega_b[0, :, 0], -tau * t / (i1 - J_ROTOR), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(rec.truth.omega_b[0, :, 1:], 0.0, atol=1e-15)
    np.testing.assert_allclose(rec.truth.wheel_speed[0, :, 0], tau * t * (1 / J_ROTOR + 1 / (i1 - J_ROTOR)), rtol=1e-12, atol=1e-12)
    # momentum bookkeeping: rotor (absolute) J (a.w + Omega) = +tau t, body I_s w = -tau t
    rotor = J_ROTOR * (rec.truth.omega_b[0, :, 0] + rec.truth.wheel_speed[0, :, 0])
    body = (i1 - J_ROTOR) * rec.truth.omega_b[0, :, 0]
    np.testing.assert_allclose(rotor, tau * t, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(body, -tau * t, rtol=1e-12, atol=1e-18)
    h_i, _ = invariants(inp, rec)
    assert np.max(np.abs(h_i)) < 1e-15 * tau * t[-1] * 1e3  # total stays 0 (rounding of +-3e-3)
    np.testing.assert_allclose(rec.loads.wheel_torque_motor[0, :, 0], tau, rtol=1e-14)


def test_motor_torque_in_tumbling_nondiagonal_body_keeps_inertial_momentum():
    # Internal torque in the general case (four wheels, products of inertia, body tumbling,
    # wheels spinning): energy changes, but h_i is conserved to the integration error.
    # Torques kept small (wheel 2 gains 39 rad/s in 200 s) so the body stays slow (< 0.08
    # rad/s): measured h_i drift 7.8e-12 relative, scaling as dt^4 (1.2e-10 at dt 0.2 s). With
    # 20x the torque the body reaches 0.5 rad/s and the drift grows to 4e-7 -- still pure
    # RK4 truncation (16x per halving), not a conservation defect.
    axes = np.vstack([np.eye(3), SKEW])
    inp = make_inputs(
        INERTIA, axes, W0, Q0, np.array([25.0, -32.0, 40.0, 30.0]), command_torque=[[0.0, 1e-5, 0.0, -5e-6]], n_frames=200
    )
    rec = fly(inp)
    h_i, energy = invariants(inp, rec)
    assert np.max(np.linalg.norm(h_i - h_i[0], axis=1)) / np.linalg.norm(h_i[0]) < 1e-9  # as in the torque-free case
    assert abs(energy[-1] - energy[0]) / energy[0] > 0.1  # the motors really did work (+42 %)
    # the absolute axial rate of wheel 2 grows as tau / J (its own torque), independent of the body
    abs_rate = rec.truth.omega_b[0] @ axes.T + rec.truth.wheel_speed[0]
    t = times(inp)
    np.testing.assert_allclose(abs_rate[:, 1] - abs_rate[0, 1], 1e-5 * t / J_ROTOR, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(abs_rate[:, 3] - abs_rate[0, 3], -5e-6 * t / J_ROTOR, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(abs_rate[:, [0, 2]] - abs_rate[0, [0, 2]], 0.0, atol=1e-10)


# ---------------------------------------------------------------------------------------------
# Viscous damping coast-down
# ---------------------------------------------------------------------------------------------


def _one_x_wheel_at_rest(i1, omega0, **options):
    """One wheel on the principal x axis (I = diag(i1, 0.052, 0.043)), body at rest, 100 frames."""
    return make_inputs(
        np.diag([i1, 0.052, 0.043]), [[1.0, 0.0, 0.0]], np.zeros(3), [0, 0, 0, 1], [omega0],
        n_frames=100, **options,
    )


def test_viscous_coast_down_and_reference_damping_estimate():
    # One wheel on the principal x axis, body at rest, bare motor (no compensation, zero
    # command). w stays along x (w x h = 0), so with h = I1 w + J Omega = J Omega0 constant:
    #   body:  (I1 - J) dw/dt = +B Omega        wheel: J (dw/dt + dOmega/dt) = -B Omega
    #   -> dOmega/dt = -B Omega (1/J + 1/(I1 - J)) = -B Omega I1 / (J (I1 - J))
    #   -> Omega(t) = Omega0 exp(-B t / J_eff),  J_eff = J (I1 - J) / I1   (EXACT, body reacting)
    # and the body ends co-rotating with everything: w -> J Omega0 / I1.
    # The reference formula B = -J ln(W2/W1)/(t2 - t1) ignores the body reaction and so
    # over-estimates B by I1 / (I1 - J) = 1 + 1.1e-3 here: within its 1 %.
    b_true, i1, omega0 = 1e-7, 0.047, 300.0
    inp = _one_x_wheel_at_rest(i1, omega0, damping=b_true, frame_s=10.0)
    rec = fly(inp)
    t = times(inp)
    j_eff = J_ROTOR * (i1 - J_ROTOR) / i1
    speed = rec.truth.wheel_speed[0, :, 0]
    # slow (time constant 516 s) and smooth: RK4 at dt = 1 s is exact to ~(dt/tau)^5 ~ 1e-14
    np.testing.assert_allclose(speed, omega0 * np.exp(-b_true * t / j_eff), rtol=1e-10)
    np.testing.assert_allclose(rec.truth.omega_b[0, :, 0], J_ROTOR * (omega0 - speed) / i1, rtol=1e-10, atol=1e-15)
    # the naive J/B exponential is measurably different (by the factor above, ~1e-3 at t = 1000 s)
    naive = omega0 * np.exp(-b_true * t / J_ROTOR)
    assert np.max(np.abs(speed - naive) / naive) > 5e-4
    # reference coast-down estimate from two samples (t1 = 100 s, t2 = 600 s)
    k1, k2 = 10, 60
    b_est = -J_ROTOR * math.log(speed[k2] / speed[k1]) / (t[k2] - t[k1])
    assert b_est == pytest.approx(b_true, rel=1e-2)
    assert b_est / b_true == pytest.approx(i1 / (i1 - J_ROTOR), rel=1e-9)  # the bias, exactly
    # no motor torque was delivered (bare motor, zero command)
    np.testing.assert_array_equal(rec.loads.wheel_torque_motor[0], 0.0)


def test_friction_compensation_delivers_the_net_command():
    # Sanity of the other branch: with compensation the torque loop supplies B Omega, so the
    # rotor's absolute rate stays constant at zero command (friction never reaches the body).
    b, i1, omega0 = 1e-7, 0.047, 300.0
    inp = _one_x_wheel_at_rest(i1, omega0, damping=b, compensation=1.0)
    rec = fly(inp)
    # The motor torque is held per substep at B Omega(substep start), and Omega does not move,
    # so the net rotor torque B Omega_start - B Omega(t) is identically 0: measured exactly 0
    # change in speed and body rate (1e-12 allows rounding in other builds).
    np.testing.assert_allclose(rec.truth.wheel_speed[0, :, 0], omega0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rec.truth.omega_b[0], 0.0, atol=1e-15)
    np.testing.assert_allclose(rec.loads.wheel_torque_motor[0, :-1, 0], b * omega0, rtol=1e-14)
    # and without compensation the same wheel visibly slows (B Omega0 t / J = 0.058 rad/s in 100 s)
    bare = fly(inp._replace(drive=inp.drive._replace(friction_compensation=_arr(np.zeros((1, 1))))))
    assert omega0 - bare.truth.wheel_speed[0, -1, 0] > 0.05


# ---------------------------------------------------------------------------------------------
# Wheel saturation
# ---------------------------------------------------------------------------------------------


def test_torque_command_above_limit_is_clipped():
    tau_max, i1 = 2e-3, 0.047
    inp = make_inputs(
        np.diag([i1, 0.052, 0.043]),
        np.eye(3),
        np.zeros(3),
        [0, 0, 0, 1],
        np.zeros(3),
        max_torque=tau_max,
        command_torque=[5e-3, -7e-3, 1e-3],
        n_frames=10,
    )
    rec = fly(inp)
    np.testing.assert_allclose(rec.control.wheel_torque_cmd[0, 0], [5e-3, -7e-3, 1e-3], rtol=0)  # command as issued
    # delivered: +-max (frame mean of 10 identical substep values: exact up to the 1e-16 of the sum)
    np.testing.assert_allclose(rec.loads.wheel_torque_motor[0, :, 0], tau_max, rtol=1e-14)
    np.testing.assert_allclose(rec.loads.wheel_torque_motor[0, :, 1], -tau_max, rtol=1e-14)
    np.testing.assert_allclose(rec.loads.wheel_torque_motor[0, :, 2], 1e-3, rtol=1e-14)  # under the limit: as commanded
    # and the body responds to the clipped torque (h_b = 0, decoupled axes, closed form as above)
    t = times(inp)
    np.testing.assert_allclose(rec.truth.omega_b[0, :, 0], -tau_max * t / (i1 - J_ROTOR), rtol=1e-12, atol=1e-16)


def test_wheel_at_max_speed_stops_accelerating():
    # Start just under max speed with a spin-up command: the drive cuts the motor once
    # |Omega| >= max at a substep start, so the overshoot is at most one substep of
    # acceleration (dOmega/dt = tau (1/J + 1/(I1 - J)) ~ 19 rad/s^2 x 0.1 s).
    tau, i1, w_max = 1e-3, 0.047, 100.0
    inp = make_inputs(
        np.diag([i1, 0.052, 0.043]),
        [[1.0, 0.0, 0.0]],
        np.zeros(3),
        [0, 0, 0, 1],
        [w_max - 5.0],
        max_speed=w_max,
        max_torque=2e-3,
        command_times=(0.0, 20.0),
        command_torque=[[tau], [-tau]],
        n_frames=30,
    )
    rec = fly(inp)
    speed = rec.truth.wheel_speed[0, :, 0]
    accel = tau * (1.0 / J_ROTOR + 1.0 / (i1 - J_ROTOR))
    dt = inp.timing.frame_s / inp.timing.n_sub
    assert speed.max() <= w_max + accel * dt * (1 + 1e-12)
    assert speed[1] > w_max  # it did reach the limit within the first frame
    # from frame 2 to 20 it holds: speed constant (no torque, no friction) and motor torque 0
    np.testing.assert_allclose(speed[2:21], speed[2], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(rec.loads.wheel_torque_motor[0, 1:20, 0], 0.0)
    # and the body stopped accelerating too
    np.testing.assert_allclose(rec.truth.omega_b[0, 2:21, 0], rec.truth.omega_b[0, 2, 0], atol=1e-15)
    # a spin-DOWN command at the limit is delivered (the gate only blocks further spin-up)
    np.testing.assert_allclose(rec.loads.wheel_torque_motor[0, 20:-1, 0], -tau, rtol=1e-14)
    assert speed[-1] < w_max


# ---------------------------------------------------------------------------------------------
# Determinism and batch independence
# ---------------------------------------------------------------------------------------------


def test_same_inputs_give_bit_identical_results():
    inp = _scenario_inputs(1)  # closed-loop PD slew: exercises the whole frame loop
    inp = inp._replace(timing=inp.timing._replace(n_frames=60))
    a, b = fly(inp), fly(inp)
    for (name, x), y in zip(record_arrays(a).items(), record_arrays(b).values()):
        assert np.array_equal(x, y), name
    assert np.max(np.abs(a.truth.omega_b)) > 1e-3  # it really slewed


def test_batch_members_are_independent():
    inp = _scenario_inputs(3)
    inp = inp._replace(timing=inp.timing._replace(n_frames=60))
    # three different members: initial attitude, rates, wheel speeds and inertia all differ
    x0 = inp.x0.copy()
    x0[1, 3:7] = quat_multiply(quat_from_axis_angle([1.0, 0.0, 0.0], 0.3), x0[1, 3:7])
    x0[2, 0:3] = [0.01, -0.02, 0.005]
    x0[2, 7:] = [10.0, -20.0, 30.0]
    inertia = inp.plant.inertia_b.copy()
    inertia[2] *= 1.2
    plant = make_rigid_body_wheels(inertia[2], inp.plant.wheel_axes_b[2], inp.plant.rotor_inertia[2], inp.plant.viscous_damping[2])
    inv = inp.plant.inertia_s_inv_b.copy()
    inv[2] = plant.inertia_s_inv_b
    inp = inp._replace(x0=x0, plant=inp.plant._replace(inertia_b=inertia, inertia_s_inv_b=inv))
    batch = fly(inp)
    assert not np.array_equal(batch.truth.omega_b[0], batch.truth.omega_b[1])
    assert not np.array_equal(batch.truth.omega_b[0], batch.truth.omega_b[2])
    for b in range(3):
        alone = fly(member(inp, b))
        for (name, x), y in zip(record_arrays(batch).items(), record_arrays(alone).values()):
            assert np.array_equal(x[b], y[0]), (b, name)


# ---------------------------------------------------------------------------------------------
# RK4 order
# ---------------------------------------------------------------------------------------------


def test_rk4_is_fourth_order():
    # Torque-free tumbling body with skewed spinning wheels over 200 s with large steps
    # (frame 10 s; dt = 10/n_sub), against a dt = 10/640 s reference (its own error is
    # (1/16)^4 ~ 1.5e-5 of the finest compared step's: negligible). Halving dt must divide the
    # global error by 2^4 = 16; the asymptotic regime is reached when w dt << 1 (w ~ 0.1).
    axes = np.vstack([np.eye(3), SKEW])

    def final_state(n_sub):
        speeds = np.array([25.0, -32.0, 40.0, 30.0])
        inp = make_inputs(INERTIA, axes, 2 * W0, Q0, speeds, frame_s=10.0, n_frames=20, n_sub=n_sub)
        rec = fly(inp)
        return np.concatenate([rec.truth.omega_b[0, -1], rec.truth.q_bi[0, -1], 1e-3 * rec.truth.wheel_speed[0, -1]])

    ref = final_state(640)
    errs = [np.max(np.abs(final_state(n) - ref)) for n in (5, 10, 20, 40)]
    ratios = [errs[k] / errs[k + 1] for k in range(3)]
    # measured: errors 4.5e-5, 2.8e-6, 1.7e-7, 1.1e-8 -> ratios 16.05, 16.05, 16.03; a
    # 3rd-order method would give 8, a 5th-order one 32
    for r in ratios:
        assert 13.0 < r < 19.0, (errs, ratios)
    assert errs[-1] > 1e-12  # still well above the rounding floor, so the ratios mean something
