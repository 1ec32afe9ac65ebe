"""Tests of adcs.fsw.design (GNB ADCS reference section 7): the physics, not the plumbing.

Per-axis PD and PID pole placement, discrete LQR (the Riccati equation and the optimal cost)
and the Butterworth placement on the full plant: closed-loop poles where each design says.

Discrete plants here are written out by hand (exact ZOH of the double integrator) or built with
scipy.linalg.expm, independently of the cont2discrete calls inside the module. Last, the design
cache: a cached design is the designed one bit for bit, and a warm build needs no scipy.signal.
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy import linalg

from adcs.core import derived_cache
from adcs.core.loader import load_model
from adcs.dynamics import RigidBodyWheels, plant_from_config
from adcs.fly.build import build
from adcs.fsw import design as design_module
from adcs.fsw.control import design_from_config
from adcs.fsw.design import (
    ControllerDesign,
    butterworth_poles,
    cached_design,
    continuous_poles,
    design_axis_pd,
    design_axis_pid,
    design_butterworth,
    design_lqr,
    design_pd,
    design_pid,
    discrete_poles,
    linearised_plant,
    lqr_weights,
    pole_metrics,
    second_order_from_specs,
)
from adcs.scenario.schema import Scenario

ROOT = Path(__file__).resolve().parents[1]
TS, OS, T, SPREAD = 50.0, 5.0, 1.0, 0.05
# CanX-4&5 scenario assumption (the source gives no inertia tensor): ~7 kg, 20 cm cube, with
# products of inertia.
INERTIA = np.array([[0.047, 0.0012, -0.0008], [0.0012, 0.052, 0.0015], [-0.0008, 0.0015, 0.043]])
# three orthogonal wheels, rotor inertia 5.16e-5 kg m^2, each biased at 25 rad/s
H_BIAS = np.full(3, 5.16e-5 * 25.0)  # 1.29e-3 N m s per axis


def axis_plant_by_hand(inertia, period):
    """Exact ZOH of w' = u/I, phi' = w/2: Ad = [[1, 0], [T/2, 1]], Bd = [[T/I], [T^2/(4 I)]]."""
    ad = np.array([[1.0, 0.0], [period / 2.0, 1.0]])
    bd = np.array([[period / inertia], [period**2 / (4.0 * inertia)]])
    return ad, bd


def spec_z_poles_by_hand(zeta, omega_n, period):
    wd = omega_n * np.sqrt(1.0 - zeta**2)
    return np.exp(np.array([-zeta * omega_n + 1j * wd, -zeta * omega_n - 1j * wd]) * period)


def match_distance(a, b):
    """For each element of a, the distance to the nearest element of b."""
    return np.abs(np.asarray(a)[:, None] - np.asarray(b)[None, :]).min(axis=1)


@pytest.fixture(scope="module")
def canx45():
    return design_pd(
        INERTIA, settling_time_s=TS, overshoot_pct=OS, period_s=T, axis_spread=SPREAD, wheel_bias_momentum_b=H_BIAS
    )


# --- specs -> (zeta, omega_n) ---------------------------------------------------------------


def test_spec_conversion_hand_values():
    # ln(0.05) = -2.9957323;  ln^2 = 8.9744120;  pi^2 = 9.8696044;  sum = 18.8440164
    # sqrt(sum) = 4.3409695  ->  zeta = 2.9957323 / 4.3409695 = 0.6901067
    # omega_n = 4 / (0.6901067 * 50) = 4 / 34.505337 = 0.1159241 rad/s
    zeta, omega_n = second_order_from_specs(50.0, 5.0)
    assert zeta == pytest.approx(0.6901067, abs=1e-6)
    assert omega_n == pytest.approx(0.1159241, abs=1e-6)


@settings(max_examples=200, deadline=None)
@given(
    os_pct=st.floats(min_value=1e-3, max_value=99.0),
    ts=st.floats(min_value=1.0, max_value=1000.0),
)
def test_overshoot_zeta_round_trip(os_pct, ts):
    zeta, omega_n = second_order_from_specs(ts, os_pct)
    assert 0.0 < zeta < 1.0
    assert 100.0 * np.exp(-zeta * np.pi / np.sqrt(1.0 - zeta**2)) == pytest.approx(os_pct, rel=1e-9)
    assert 4.0 / (zeta * omega_n) == pytest.approx(ts, rel=1e-12)


def test_poles_are_roots_and_their_z_images():
    zeta, omega_n = second_order_from_specs(TS, OS)
    s = continuous_poles(zeta, omega_n)
    np.testing.assert_allclose(s**2 + 2 * zeta * omega_n * s + omega_n**2, 0.0, atol=1e-14)
    np.testing.assert_allclose(discrete_poles(zeta, omega_n, T), spec_z_poles_by_hand(zeta, omega_n, T), atol=1e-14)


# --- pole placement -------------------------------------------------------------------------


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_axis_closed_loop_poles_are_the_requested_ones(canx45, axis):
    ts_j = canx45.parameters["axis_settling_time_s"][axis]
    kd, kp, requested, achieved = design_axis_pd(INERTIA[axis, axis], ts_j, OS, T)
    ad, bd = axis_plant_by_hand(INERTIA[axis, axis], T)
    closed = linalg.eigvals(ad - bd @ np.array([[kd, kp]]))
    expected = spec_z_poles_by_hand(*second_order_from_specs(ts_j, OS), T)
    assert match_distance(closed, expected).max() < 1e-9
    assert match_distance(expected, closed).max() < 1e-9
    np.testing.assert_allclose(requested, expected, atol=1e-12)
    np.testing.assert_allclose(achieved, requested, atol=1e-9)
    assert kd > 0 and kp > 0  # u = -K x: both gains oppose the error (torque on the body)
    assert (kd, kp) == (canx45.k_w_n_m_s[axis, axis], canx45.k_e_n_m[axis, axis])


def test_full_plant_diagonal_inertia_zero_bias_is_union_of_axis_poles():
    inertia = np.diag(np.diag(INERTIA))
    design = design_pd(inertia, settling_time_s=TS, overshoot_pct=OS, period_s=T, axis_spread=SPREAD)
    expected = design.requested_z_poles.ravel()
    gain = np.hstack([design.k_w_n_m_s, design.k_e_n_m])
    # independent full-plant ZOH (h_s = 0): Ad = [[1, 0], [T/2 1, 1]], Bd = [[T I^-1], [T^2/4 I^-1]]
    inv_i = linalg.inv(inertia)
    ad = np.block([[np.eye(3), np.zeros((3, 3))], [T / 2 * np.eye(3), np.eye(3)]])
    bd = np.vstack([T * inv_i, T**2 / 4 * inv_i])
    for eig in (linalg.eigvals(ad - bd @ gain), design.closed_loop_eigenvalues):
        assert match_distance(eig, expected).max() < 1e-9
        assert match_distance(expected, eig).max() < 1e-9
    for k in (design.k_w_n_m_s, design.k_e_n_m):
        np.testing.assert_array_equal(k, np.diag(np.diag(k)))  # per-axis design: diagonal gains
    np.testing.assert_array_equal(design.k_i_n_m_per_s, 0.0)
    assert design.stable


def test_axis_specs_are_spread_5_percent_and_never_slower(canx45):
    ts = canx45.parameters["axis_settling_time_s"]
    np.testing.assert_allclose(ts, [50.0, 47.5, 45.0])
    np.testing.assert_allclose(np.diff(ts), -0.05 * TS)
    assert np.all(ts <= TS)
    assert canx45.parameters["overshoot_pct"] == OS
    # distinct axis poles (the point of the spread), same damping on every axis
    assert np.min(np.abs(np.diff(canx45.requested_z_poles[:, 0]))) > 1e-3
    zeta, omega_n = canx45.parameters["zeta"], canx45.parameters["omega_n_rad_s"]
    np.testing.assert_allclose(zeta, zeta[0])
    np.testing.assert_allclose(omega_n * zeta * ts, 4.0)


# --- full plant: sign of the gyric term, products of inertia, wheel bias ---------------------


def test_linearised_plant_matches_euler_equation():
    """A, B against central differences of I dw/dt = u - w x (I w + h_s), de/dt ~ w/2."""
    a, b = linearised_plant(INERTIA, H_BIAS)
    inv_i = linalg.inv(INERTIA)

    def wdot(w, u):
        return inv_i @ (u - np.cross(w, INERTIA @ w + H_BIAS))

    step = 1e-7
    jac_w = np.column_stack([(wdot(step * c, 0 * c) - wdot(-step * c, 0 * c)) / (2 * step) for c in np.eye(3)])
    np.testing.assert_allclose(a[:3, :3], jac_w, rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(a[:3, 3:], 0.0)
    np.testing.assert_allclose(a[3:, :3], 0.5 * np.eye(3))
    np.testing.assert_allclose(a[3:, 3:], 0.0)
    np.testing.assert_allclose(b[:3], inv_i)
    np.testing.assert_allclose(b[3:], 0.0)
    # and the sign is not hidden by a symmetric case: spin about +z, rate about +x -> I wdot along +y?
    # h x w = (h_z z) x (w_x x) = h_z w_x y: positive y acceleration for positive h_z, w_x
    a_diag, _ = linearised_plant(np.eye(3), [0.0, 0.0, 1.0])
    assert a_diag[1, 0] == pytest.approx(1.0)


def test_products_of_inertia_and_wheel_bias_stay_stable_and_bounded(canx45):
    """Closed loop with the full inertia and 25 rad/s on three wheels, zero-bias gains.

    Bound (first-order perturbation of the near-degenerate quadratic eigenproblem
    I s^2 + (Kd - h_s^x) s + Kp/2 = 0, axes' poles only ~5 % apart): coupling two axes whose
    characteristic polynomial p(s) = I s^2 + Kd s + Kp/2 has p'(s) = 2 I j wd at the design pole
    by an off-diagonal term c(s) shifts the poles by |c(s)| / |p'(s)|:
      gyric     c = h s:         |ds| <= |h_s| / (2 lambda_min(I) sqrt(1 - zeta^2))
      inertia   c = dI_jk s^2:   |ds| <= eps wn_max / (2 sqrt(1 - zeta^2)),
                eps = ||I_d^-1/2 (I - I_d) I_d^-1/2||_2 (relative products of inertia).
    The bound uses the worst direction (|h_s|, lambda_min, wn_max); it is an estimate, valid
    while the shift is small against wn. CanX-4&5 numbers: gyric 0.0363, inertia 0.0044,
    total 0.0407 rad/s; measured max shift 0.0355 rad/s with bias, 0.0019 rad/s without.
    """
    zeta = canx45.parameters["zeta"][0]
    lam_min = linalg.eigvalsh(INERTIA).min()
    d = np.diag(1.0 / np.sqrt(np.diag(INERTIA)))
    eps = np.linalg.norm(d @ (INERTIA - np.diag(np.diag(INERTIA))) @ d, 2)
    gyric = np.linalg.norm(H_BIAS) / (2 * lam_min * np.sqrt(1 - zeta**2))
    inertia = eps * canx45.parameters["omega_n_rad_s"].max() / (2 * np.sqrt(1 - zeta**2))

    s_requested = np.log(canx45.requested_z_poles.ravel()) / T
    shift_bias = match_distance(np.log(canx45.closed_loop_eigenvalues) / T, s_requested).max()
    shift_zero = match_distance(np.log(canx45.closed_loop_eigenvalues_zero_bias) / T, s_requested).max()

    assert canx45.stable
    assert np.abs(canx45.closed_loop_eigenvalues).max() < 1.0
    assert np.abs(canx45.closed_loop_eigenvalues_zero_bias).max() < 1.0
    assert shift_zero <= inertia
    assert shift_bias <= gyric + inertia
    assert shift_bias > 5 * shift_zero  # the bias is actually in the model
    # damping survives (design 0.690; measured worst 0.668 with bias, 0.686 without)
    assert canx45.worst_case()["min_zeta"] > 0.6
    assert canx45.worst_case(zero_bias=True)["min_zeta"] > 0.65
    # with zero bias the products of inertia alone cost < 2 % in the slowest settling estimate
    assert canx45.worst_case(zero_bias=True)["max_settling_time_s"] < 1.02 * TS


# --- discrete closed-loop slew response -----------------------------------------------------


def slew_response(inertia, kd, kp, period, phi0, duration, substeps=50):
    """Linear single-axis plant, torque held (ZOH) over each period, exact discretisation at
    period/substeps (expm of the augmented matrix), so the response is exact between samples."""
    h = period / substeps
    aug = np.zeros((3, 3))
    aug[1, 0] = 0.5
    aug[0, 2] = 1.0 / inertia
    phi_u = linalg.expm(aug * h)
    ad, bd = phi_u[:2, :2], phi_u[:2, 2]
    x = np.array([0.0, phi0])
    phi = [phi0]
    for _ in range(int(round(duration / period))):
        u = -(kd * x[0] + kp * x[1])
        for _ in range(substeps):
            x = ad @ x + bd * u
            phi.append(x[1])
    return np.arange(len(phi)) * h, np.array(phi)


def settling_time(t, y, y0, band=0.02):
    outside = np.nonzero(np.abs(y) > band * abs(y0))[0]
    return t[outside[-1] + 1]


def true_second_order_settling(zeta, omega_n):
    """2 % settling of e'' + 2 zeta wn e' + wn^2 e = 0 from e(0) = 1, e'(0) = 0 (dense grid)."""
    t = np.linspace(0.0, 12.0 / (zeta * omega_n), 400_001)
    wd = omega_n * np.sqrt(1 - zeta**2)
    e = np.exp(-zeta * omega_n * t) * (np.cos(wd * t) + zeta * omega_n / wd * np.sin(wd * t))
    return settling_time(t, e, 1.0)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_slew_90deg_overshoot_and_settling_match_specs(canx45, axis):
    """90 deg slew: phi0 = sin(45 deg). Measured (T = 1 s, exact between samples):
        x: OS 4.99998 %, Ts(2 %) 51.74 s   (axis spec 50.0 s)
        y: OS 5.00005 %, Ts(2 %) 49.15 s   (axis spec 47.5 s)
        z: OS 5.00011 %, Ts(2 %) 46.57 s   (axis spec 45.0 s)
    The 4/(zeta wn) rule is optimistic at zeta = 0.690: the true 2 % settling of the continuous
    prototype is 4.137/(zeta wn), 3.4 % longer (51.72 s for the 50 s axis), so the x axis misses
    a 50 s requirement by ~1.7 s in the linear model. The discrete loop has exactly the prototype's
    poles; only the ZOH-modified mode amplitudes differ, O((wn T)^2) ~ 1.7 % relative, so
    OS within 0.1 %-pt and Ts within one control period of the true prototype value.
    """
    ts_j = canx45.parameters["axis_settling_time_s"][axis]
    zeta, omega_n = canx45.parameters["zeta"][axis], canx45.parameters["omega_n_rad_s"][axis]
    phi0 = np.sin(np.deg2rad(45.0))
    kd, kp = canx45.k_w_n_m_s[axis, axis], canx45.k_e_n_m[axis, axis]
    t, phi = slew_response(INERTIA[axis, axis], kd, kp, T, phi0, 4 * ts_j)

    overshoot = -phi.min() / phi0 * 100.0
    ts_measured = settling_time(t, phi, phi0)
    ts_true = true_second_order_settling(zeta, omega_n)

    assert overshoot == pytest.approx(OS, abs=0.1)
    assert ts_true / ts_j == pytest.approx(1.0344, abs=1e-3)
    assert abs(ts_measured - ts_true) <= T
    assert ts_j < ts_measured <= 1.05 * ts_j


# --- PID (BRITE): PD poles from the specs plus an integral pole, augmented plant ---------------


def zoh_by_expm(a, b, period):
    """Exact ZOH by the matrix exponential of [[A, B], [0, 0]] T (independent of cont2discrete)."""
    n, m = b.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n], aug[:n, n:] = a, b
    phi = linalg.expm(aug * period)
    return phi[:n, :n], phi[:n, n:]


def pid_axis_plant_by_hand(inertia, period):
    """x = [w; phi; p], p_{k+1} = p_k + T phi_k: Ad = [[1, 0, 0], [T/2, 1, 0], [0, T, 1]]."""
    ad = np.array([[1.0, 0.0, 0.0], [period / 2.0, 1.0, 0.0], [0.0, period, 1.0]])
    bd = np.array([[period / inertia], [period**2 / (4.0 * inertia)], [0.0]])
    return ad, bd


@pytest.mark.parametrize("factor", [1.0, 0.5, 2.0])
@pytest.mark.parametrize("axis", [0, 1, 2])
def test_pid_axis_poles_are_the_spec_pair_and_the_integral_pole(axis, factor):
    ts_j = 120.0 * (1 - SPREAD * axis)  # BRITE: settling ~120 s, 5 % overshoot
    kd, kp, ki, requested, achieved = design_axis_pid(INERTIA[axis, axis], ts_j, OS, T, factor)
    zeta, omega_n = second_order_from_specs(ts_j, OS)
    expected = np.append(spec_z_poles_by_hand(zeta, omega_n, T), np.exp(-factor * zeta * omega_n * T))
    ad, bd = pid_axis_plant_by_hand(INERTIA[axis, axis], T)
    closed = linalg.eigvals(ad - bd @ np.array([[kd, kp, ki]]))
    assert match_distance(closed, expected).max() < 1e-9
    assert match_distance(expected, closed).max() < 1e-9
    assert match_distance(requested, expected).max() < 1e-12
    assert match_distance(achieved, expected).max() < 1e-9
    # factor 1: the integral pole has the magnitude of the PD pair ("near the real part")
    if factor == 1.0:
        assert np.abs(expected[2]) == pytest.approx(np.abs(expected[0]), rel=1e-12)
    assert kd > 0 and kp > 0 and ki > 0


def test_pid_full_plant_diagonal_inertia_zero_bias_is_union_of_axis_poles():
    """9-state [w; e; p] plant written out by hand for a diagonal inertia and no bias."""
    inertia = np.diag(np.diag(INERTIA))
    design = design_pid(inertia, settling_time_s=120.0, overshoot_pct=OS, period_s=T, axis_spread=SPREAD,
                        integral_pole_factor=1.0)
    inv_i, eye, zero = linalg.inv(inertia), np.eye(3), np.zeros((3, 3))
    ad = np.block([[eye, zero, zero], [T / 2 * eye, eye, zero], [zero, T * eye, eye]])
    bd = np.vstack([T * inv_i, T**2 / 4 * inv_i, zero])
    gain = np.hstack([design.k_w_n_m_s, design.k_e_n_m, design.k_i_n_m_per_s])
    expected = design.requested_z_poles.ravel()
    assert expected.size == 9
    for eig in (linalg.eigvals(ad - bd @ gain), design.closed_loop_eigenvalues, design.closed_loop_eigenvalues_zero_bias):
        assert match_distance(eig, expected).max() < 1e-9
        assert match_distance(expected, eig).max() < 1e-9
    for k in (design.k_w_n_m_s, design.k_e_n_m, design.k_i_n_m_per_s):
        np.testing.assert_array_equal(k, np.diag(np.diag(k)))
        assert np.all(np.diag(k) > 0)


def test_pid_on_biased_wheels_stays_stable():
    """BRITE-like: 120 s, wheels at 40 rad/s (the reference's 30-50 rad/s), products of inertia."""
    design = design_pid(INERTIA, settling_time_s=120.0, overshoot_pct=OS, period_s=T, axis_spread=SPREAD,
                        integral_pole_factor=1.0, wheel_bias_momentum_b=H_BIAS * 40.0 / 25.0)
    assert design.stable and design.closed_loop_eigenvalues.size == 9
    assert match_distance(design.closed_loop_eigenvalues, design.closed_loop_eigenvalues_zero_bias).max() > 1e-3


# --- LQR -------------------------------------------------------------------------------------

LQR_WEIGHT = 1e-6


@pytest.fixture(scope="module", params=[False, True], ids=["zero-bias design", "biased design"])
def lqr(request):
    return design_lqr(INERTIA, period_s=T, rate_weight=LQR_WEIGHT, attitude_to_rate_ratio=10.0, weight_nudge=0.01,
                      wheel_bias_momentum_b=H_BIAS, design_for_bias=request.param)


def test_lqr_weights_follow_the_reference():
    q, r = lqr_weights(2.0, 10.0, 0.01)
    np.testing.assert_allclose(np.diag(q), 2.0 * np.array([1.0, 1.01, 1.02, 10.3, 10.4, 10.5]), rtol=1e-15)
    np.testing.assert_array_equal(q - np.diag(np.diag(q)), 0.0)
    np.testing.assert_array_equal(r, np.eye(3))


def test_lqr_gain_solves_the_discrete_riccati_equation(lqr):
    h_design = lqr.parameters["design_bias_momentum_b"]
    ad, bd = zoh_by_expm(*linearised_plant(INERTIA, h_design), T)
    p = lqr.parameters["riccati_p"]
    q, r = np.diag(lqr.parameters["q_diagonal"]), np.diag(lqr.parameters["r_diagonal"])
    np.testing.assert_allclose(np.diag(q), LQR_WEIGHT * np.array([1.0, 1.01, 1.02, 10.3, 10.4, 10.5]))
    np.testing.assert_array_equal(r, np.eye(3))
    gain = np.hstack([lqr.k_w_n_m_s, lqr.k_e_n_m])
    # A'PA - P - A'PB (R + B'PB)^-1 B'PA + Q = 0
    residual = ad.T @ p @ ad - p - ad.T @ p @ bd @ linalg.solve(r + bd.T @ p @ bd, bd.T @ p @ ad) + q
    assert np.abs(residual).max() < 1e-9 * np.abs(q).max()
    np.testing.assert_allclose(gain, linalg.solve(r + bd.T @ p @ bd, bd.T @ p @ ad), rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(p, p.T, atol=1e-15)
    assert linalg.eigvalsh(p).min() > 0
    closed = linalg.eigvals(ad - bd @ gain)
    assert np.abs(closed).max() < 1.0
    assert match_distance(closed, lqr.achieved_z_poles).max() < 1e-9
    np.testing.assert_array_equal(lqr.k_i_n_m_per_s, 0.0)
    assert lqr.requested_z_poles is None
    # full-inertia LQR couples the axes: the gains are not diagonal
    assert np.abs(lqr.k_w_n_m_s - np.diag(np.diag(lqr.k_w_n_m_s))).max() > 1e-6
    if np.any(h_design):
        np.testing.assert_array_equal(h_design, H_BIAS)
        assert match_distance(lqr.closed_loop_eigenvalues, closed).max() < 1e-9


def test_lqr_gain_minimises_the_quadratic_cost(lqr):
    """J = sum x'Qx + u'Ru of the closed loop from x0 equals x0' P x0, and any other gain costs more."""
    ad, bd = zoh_by_expm(*linearised_plant(INERTIA, lqr.parameters["design_bias_momentum_b"]), T)
    q, r = np.diag(lqr.parameters["q_diagonal"]), np.diag(lqr.parameters["r_diagonal"])
    gain = np.hstack([lqr.k_w_n_m_s, lqr.k_e_n_m])
    rng = np.random.default_rng(7)

    def cost(k, x0, steps=1500):
        x, total = x0.copy(), 0.0
        for _ in range(steps):
            u = -k @ x
            total += x @ q @ x + u @ r @ u
            x = ad @ x + bd @ u
        return total

    for _ in range(3):
        x0 = np.concatenate([rng.normal(0, 0.01, 3), rng.normal(0, 0.3, 3)])
        optimal = cost(gain, x0)
        assert optimal == pytest.approx(x0 @ lqr.parameters["riccati_p"] @ x0, rel=1e-9)
        for _ in range(5):
            assert cost(gain * (1 + 0.1 * rng.standard_normal(gain.shape)), x0) > optimal


def test_lqr_weight_scale_sets_the_bandwidth():
    """The scale the docstrings state: 1e-6 -> wn ~ 0.18-0.20 rad/s, zeta ~ 0.71 on CanX-4&5;
    1 (the reference's numbers read in SI) -> |z| ~ 0.005-0.1, the reference's aggressive poles."""
    common = dict(period_s=T, attitude_to_rate_ratio=10.0, weight_nudge=0.01)
    default = design_lqr(INERTIA, rate_weight=1e-6, **common).metrics(zero_bias=True)
    assert 0.17 < default["omega_n_rad_s"].min() and default["omega_n_rad_s"].max() < 0.20
    np.testing.assert_allclose(default["zeta"], 0.709, atol=0.002)
    literal = design_lqr(INERTIA, rate_weight=1.0, **common)
    assert np.abs(literal.closed_loop_eigenvalues_zero_bias).max() < 0.11


# --- Butterworth -----------------------------------------------------------------------------

C8, S8 = 0.9238795325112867, 0.3826834323650898  # cos(pi/8), sin(pi/8)


def test_butterworth_prototype_hand_values():
    """4th order: poles at 112.5 and 157.5 deg, s^4 + 2.6131259 s^3 + 3.4142136 s^2 + 2.6131259 s + 1."""
    p = butterworth_poles(4, 1.0)
    np.testing.assert_allclose(np.poly(p).real, [1.0, 2.6131259, 3.4142136, 2.6131259, 1.0], atol=1e-7)
    expected = np.array([-S8 + 1j * C8, -S8 - 1j * C8, -C8 + 1j * S8, -C8 - 1j * S8])
    scaled = butterworth_poles(4, 0.2)
    assert match_distance(scaled, 0.2 * expected).max() < 1e-15
    assert match_distance(0.2 * expected, scaled).max() < 1e-15


@pytest.mark.parametrize("for_bias", [False, True])
def test_butterworth_closed_loop_poles_are_spec_pair_and_scaled_butterworth(for_bias):
    ts = 30.0
    design = design_butterworth(INERTIA, settling_time_s=ts, overshoot_pct=OS, period_s=T,
                                wheel_bias_momentum_b=H_BIAS, design_for_bias=for_bias)
    zeta, wn = second_order_from_specs(ts, OS)
    wd = wn * np.sqrt(1 - zeta**2)
    s = np.array([-zeta * wn + 1j * wd, -zeta * wn - 1j * wd,
                  wn * (-S8 + 1j * C8), wn * (-S8 - 1j * C8), wn * (-C8 + 1j * S8), wn * (-C8 - 1j * S8)])
    expected = np.exp(s * T)
    ad, bd = zoh_by_expm(*linearised_plant(INERTIA, H_BIAS if for_bias else None), T)
    closed = linalg.eigvals(ad - bd @ np.hstack([design.k_w_n_m_s, design.k_e_n_m]))
    assert match_distance(closed, expected).max() < 1e-8
    assert match_distance(expected, closed).max() < 1e-8
    assert match_distance(design.requested_z_poles, expected).max() < 1e-12
    designed, other = design.closed_loop_eigenvalues, design.closed_loop_eigenvalues_zero_bias
    if not for_bias:
        designed, other = other, designed
    assert match_distance(designed, expected).max() < 1e-8
    assert match_distance(other, expected).max() > 1e-3  # the bias is in the other model
    np.testing.assert_array_equal(design.k_i_n_m_per_s, 0.0)
    # every pole has the spec's natural frequency
    np.testing.assert_allclose(pole_metrics(designed, T)["omega_n_rad_s"], wn, rtol=1e-8)


# --- validation, reporting ------------------------------------------------------------------

PD_ARGS = dict(settling_time_s=50.0, overshoot_pct=5.0, period_s=1.0, axis_spread=0.05)
PID_ARGS = dict(settling_time_s=120.0, overshoot_pct=5.0, period_s=1.0, axis_spread=0.05)
LQR_ARGS = dict(period_s=1.0, rate_weight=1e-6, attitude_to_rate_ratio=10.0, weight_nudge=0.01)


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: second_order_from_specs(0.0, 5.0), "settling_time_s=0.0"),
        (lambda: second_order_from_specs(-50.0, 5.0), "settling_time_s=-50.0"),
        (lambda: second_order_from_specs(float("nan"), 5.0), "settling_time_s=nan"),
        (lambda: second_order_from_specs(50.0, 0.0), "overshoot_pct=0.0"),
        (lambda: second_order_from_specs(50.0, 100.0), "overshoot_pct=100.0"),
        (lambda: discrete_poles(0.7, 0.1, 0.0), "period_s=0.0"),
        (lambda: design_axis_pd(0.0, 50.0, 5.0, 1.0), "inertia_kg_m2=0.0"),
        (lambda: design_axis_pd(0.05, 50.0, 5.0, -1.0), "period_s=-1.0"),
        (lambda: design_pd(INERTIA, **{**PD_ARGS, "overshoot_pct": 150.0}), "overshoot_pct=150.0"),
        (lambda: design_pd(INERTIA, **{**PD_ARGS, "axis_spread": 0.5}), "axis_spread=0.5"),
        (lambda: design_pd(INERTIA + np.triu(np.ones((3, 3)), 1) * 1e-3, **PD_ARGS), "inertia_b="),
        (lambda: design_pd(-INERTIA, **PD_ARGS), "inertia_b="),
        (lambda: design_pd(INERTIA, **PD_ARGS, wheel_bias_momentum_b=[1.0, 2.0]), "wheel_bias_momentum_b="),
        (lambda: design_pid(INERTIA, **PID_ARGS, integral_pole_factor=0.0), "integral_pole_factor=0.0"),
        (lambda: design_pid(INERTIA, **{**PID_ARGS, "axis_spread": -0.1}, integral_pole_factor=1.0), "axis_spread=-0.1"),
        (lambda: design_lqr(INERTIA, **{**LQR_ARGS, "rate_weight": 0.0}), "rate_weight=0.0"),
        (lambda: design_lqr(INERTIA, **{**LQR_ARGS, "attitude_to_rate_ratio": -1.0}), "attitude_to_rate_ratio=-1.0"),
        (lambda: design_lqr(INERTIA, **{**LQR_ARGS, "weight_nudge": -0.01}), "weight_nudge=-0.01"),
        (lambda: design_lqr(INERTIA, **{**LQR_ARGS, "period_s": 0.0}), "period_s=0.0"),
        (lambda: design_butterworth(INERTIA, settling_time_s=30.0, overshoot_pct=0.0, period_s=1.0), "overshoot_pct=0.0"),
    ],
)
def test_invalid_arguments_raise_naming_the_argument(call, name):
    with pytest.raises(ValueError, match="^" + name.replace("[", r"\[").replace(".", r"\.")):
        call()


@pytest.fixture(scope="module")
def all_methods(canx45):
    return {
        "pd": canx45,
        "pid": design_pid(INERTIA, **PID_ARGS, integral_pole_factor=1.0, wheel_bias_momentum_b=H_BIAS),
        "lqr": design_lqr(INERTIA, **LQR_ARGS, wheel_bias_momentum_b=H_BIAS),
        "butterworth": design_butterworth(INERTIA, settling_time_s=30.0, overshoot_pct=5.0, period_s=1.0,
                                          wheel_bias_momentum_b=H_BIAS),
    }


@pytest.mark.parametrize("method", ["pd", "pid", "lqr", "butterworth"])
def test_summary_and_dict(all_methods, method):
    design = all_methods[method]
    assert isinstance(design, ControllerDesign) and design.method == method and design.stable
    text = design.summary()
    for k in (design.k_w_n_m_s, design.k_e_n_m, design.k_i_n_m_per_s):
        assert all(f"{v:11.4e}" in text for v in k.ravel())
    m = design.metrics()
    n_states = 9 if method == "pid" else 6
    assert design.closed_loop_eigenvalues.size == n_states
    for j in range(n_states):
        assert f"{m['zeta'][j]:8.4f} {m['omega_n_rad_s'][j]:11.5f}" in text
    assert "stable: True" in text
    d = json.loads(json.dumps(design.to_dict()))
    assert d["method"] == method
    assert np.array(d["closed_loop_eigenvalues"]).shape == (n_states, 2)
    re, im = d["closed_loop_eigenvalues"][0]
    assert complex(re, im) == design.closed_loop_eigenvalues[0]
    assert d["k_w_n_m_s"] == design.k_w_n_m_s.tolist()
    assert d["worst_case"] == design.worst_case()
    if method == "pd":
        assert np.array(d["requested_z_poles"]).shape == (3, 2, 2)
    if method == "lqr":
        assert d["requested_z_poles"] is None and np.array(d["parameters"]["riccati_p"]).shape == (6, 6)


def test_pole_metrics_omega_n_and_zeta_of_a_known_pole():
    zeta, wn = 0.6, 0.3
    z = spec_z_poles_by_hand(zeta, wn, T)
    m = pole_metrics(z, T)
    np.testing.assert_allclose(m["omega_n_rad_s"], wn, rtol=1e-12)
    np.testing.assert_allclose(m["zeta"], zeta, rtol=1e-12)
    np.testing.assert_allclose(m["settling_time_s"], 4 / (zeta * wn), rtol=1e-12)


# --- the design cache (adcs.fsw.design.cached_design on adcs.core.derived_cache) -----------------

BUNDLED = sorted((ROOT / "scenarios").glob("*.yaml")) + sorted((ROOT / "scenarios" / "studies").glob("*.yaml"))


def assert_bitwise_equal(x, y):
    if x is None or y is None:
        assert x is None and y is None
        return
    x, y = np.asarray(x), np.asarray(y)
    assert (x.dtype, x.shape) == (y.dtype, y.shape) and x.tobytes() == y.tobytes()


def assert_same_design(a: ControllerDesign, b: ControllerDesign):
    for name in ControllerDesign.__dataclass_fields__:
        if name == "parameters":
            assert a.parameters.keys() == b.parameters.keys()
            for key in a.parameters:
                assert_bitwise_equal(a.parameters[key], b.parameters[key])
        else:
            assert_bitwise_equal(getattr(a, name), getattr(b, name))


def bundled_design_inputs(path):
    """(controller spec, inertia, bias momentum, period) as adcs.fly.build derives them."""
    scenario = load_model(path, Scenario)
    one = RigidBodyWheels(*(a[0] for a in plant_from_config(scenario.spacecraft, 1)))
    bias = (one.rotor_inertia * np.array([w.bias_speed_rad_s for w in scenario.spacecraft.wheels])) @ one.wheel_axes_b
    return scenario.flight_software.controller, one.inertia_b, bias, scenario.flight_software.control_period_s


@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: p.stem)
def test_a_bundled_design_from_the_cache_is_scipys_bit_for_bit(path, setup_cache, monkeypatch):
    spec, inertia, bias, period = bundled_design_inputs(path)
    if spec.type == "open_loop":
        pytest.skip("no design")
    stored = design_from_config(spec, inertia, bias, period)  # designed and stored
    assert len(list(setup_cache.glob(f"design_{spec.type}-*.pickle"))) == 1
    calls = []
    monkeypatch.setitem(design_module._DESIGNERS, spec.type, lambda *a, **k: calls.append(1))
    loaded = design_from_config(spec, inertia, bias, period)
    assert calls == []  # loaded, not designed
    monkeypatch.undo()
    monkeypatch.setattr(derived_cache, "cache_dir", lambda: None)
    fresh = design_from_config(spec, inertia, bias, period)  # no cache at all
    assert_same_design(stored, fresh)
    assert_same_design(loaded, fresh)
    assert loaded.summary() == fresh.summary()


def test_every_method_round_trips_through_the_cache(setup_cache, all_methods):
    inputs = {
        "pd": dict(settling_time_s=TS, overshoot_pct=OS, period_s=T, axis_spread=SPREAD, wheel_bias_momentum_b=H_BIAS),
        "pid": dict(**PID_ARGS, integral_pole_factor=1.0, wheel_bias_momentum_b=H_BIAS),
        "lqr": dict(**LQR_ARGS, wheel_bias_momentum_b=H_BIAS),
        "butterworth": dict(settling_time_s=30.0, overshoot_pct=5.0, period_s=1.0, wheel_bias_momentum_b=H_BIAS),
    }
    for method, kwargs in inputs.items():
        for _ in range(2):  # designed and stored, then loaded
            assert_same_design(cached_design(method, INERTIA, **kwargs), all_methods[method])
    assert len(list(setup_cache.iterdir())) == 4


def test_the_cache_keys_every_bit_of_every_input_and_survives_a_corrupt_entry(setup_cache):
    args = dict(settling_time_s=TS, overshoot_pct=OS, period_s=T, axis_spread=SPREAD, wheel_bias_momentum_b=H_BIAS)
    base = cached_design("pd", INERTIA, **args)
    nudged = cached_design("pd", INERTIA, **{**args, "settling_time_s": np.nextafter(TS, np.inf)})
    assert nudged.parameters["settling_time_s"] == np.nextafter(TS, np.inf)  # its own design, not base's
    inertia = INERTIA.copy()
    inertia[0, 1] = inertia[1, 0] = np.nextafter(inertia[0, 1], 1.0)
    cached_design("pd", inertia, **args)
    assert len(list(setup_cache.iterdir())) == 3
    for entry in setup_cache.iterdir():  # truncated entries: designed afresh and rewritten
        entry.write_bytes(entry.read_bytes()[:40])
    assert_same_design(cached_design("pd", INERTIA, **args), base)
    assert_same_design(cached_design("pd", INERTIA, **args), base)


def test_a_design_that_fails_is_not_cached(setup_cache):
    with pytest.raises(ValueError, match="overshoot_pct"):
        cached_design("pd", INERTIA, settling_time_s=TS, overshoot_pct=150.0, period_s=T, axis_spread=SPREAD)
    assert not setup_cache.exists() or not any(setup_cache.iterdir())


def test_a_warm_build_of_the_bundled_pd_scenario_imports_no_scipy_signal():
    """The point of the cache (module docstring, "Import cost"): scipy.signal costs 0.6 s."""
    path = ROOT / "scenarios" / "canx45_slew90.yaml"
    build(load_model(path, Scenario), path.parent)  # warms the shared set-up cache
    code = (
        "import sys; from pathlib import Path; from adcs.fly.build import build; "
        "from adcs.core.loader import load_model; from adcs.scenario.schema import Scenario; "
        "p = Path(sys.argv[1]); built = build(load_model(p, Scenario), p.parent); "
        "print(built.design.method, sorted(m for m in ('scipy.signal', 'scipy.stats', 'matplotlib') if m in sys.modules))"
    )
    done = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.split("\n")[-2] == "pd []"


def test_the_wheels_torque_loop_from_the_cache_is_the_computed_one(setup_cache):
    from adcs.actuators.reaction_wheel import drive_from_config, torque_loop_discretisation

    spec = load_model(ROOT / "scenarios" / "canx45_slew90.yaml", Scenario).spacecraft.wheels
    dt = 0.1 / 4
    direct = [torque_loop_discretisation(w.torque_loop_settling_s, w.torque_loop_damping_ratio, dt) for w in spec]
    for _ in range(2):  # computed and stored, then loaded
        drive = drive_from_config(spec, 1, dt)
        for j, (phi, gamma, mean_state, mean_input) in enumerate(direct):
            for got, want in ((drive.lag_phi[0, j], phi), (drive.lag_gamma[0, j], gamma),
                              (drive.lag_mean_state[0, j], mean_state), (drive.lag_mean_input[0, j], mean_input)):
                assert_bitwise_equal(got, want)
    assert len(list(setup_cache.glob("torque_loop-*.pickle"))) == 1
