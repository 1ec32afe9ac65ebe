"""Tests of adcs.fsw.design (GNB ADCS reference section 7): the physics, not the plumbing.

Discrete plants here are written out by hand (exact ZOH of the double integrator) or built with
scipy.linalg.expm, independently of the cont2discrete calls inside the module.
"""

import json

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy import linalg

from adcs.fsw.design import (
    PDDesign,
    continuous_poles,
    design_axis_pd,
    design_pd,
    discrete_poles,
    linearised_plant,
    second_order_from_specs,
)

TS, OS, T = 50.0, 5.0, 1.0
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
        INERTIA, settling_time_s=TS, overshoot_pct=OS, period_s=T, wheel_bias_momentum_b=H_BIAS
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
    ts_j = canx45.axis_settling_time_s[axis]
    kd, kp, requested, achieved = design_axis_pd(INERTIA[axis, axis], ts_j, OS, T)
    ad, bd = axis_plant_by_hand(INERTIA[axis, axis], T)
    closed = linalg.eigvals(ad - bd @ np.array([[kd, kp]]))
    expected = spec_z_poles_by_hand(*second_order_from_specs(ts_j, OS), T)
    assert match_distance(closed, expected).max() < 1e-9
    assert match_distance(expected, closed).max() < 1e-9
    np.testing.assert_allclose(requested, expected, atol=1e-12)
    np.testing.assert_allclose(achieved, requested, atol=1e-9)
    assert kd > 0 and kp > 0  # u = -K x: both gains oppose the error (torque on the body)
    assert (kd, kp) == (canx45.kd_n_m_s[axis], canx45.kp_n_m[axis])


def test_full_plant_diagonal_inertia_zero_bias_is_union_of_axis_poles():
    inertia = np.diag(np.diag(INERTIA))
    design = design_pd(inertia, settling_time_s=TS, overshoot_pct=OS, period_s=T)
    expected = design.requested_z_poles.ravel()
    # independent full-plant ZOH (h_s = 0): Ad = [[1, 0], [T/2 1, 1]], Bd = [[T I^-1], [T^2/4 I^-1]]
    inv_i = linalg.inv(inertia)
    ad = np.block([[np.eye(3), np.zeros((3, 3))], [T / 2 * np.eye(3), np.eye(3)]])
    bd = np.vstack([T * inv_i, T**2 / 4 * inv_i])
    for eig in (linalg.eigvals(ad - bd @ design.gain_matrix), design.closed_loop_eigenvalues):
        assert match_distance(eig, expected).max() < 1e-9
        assert match_distance(expected, eig).max() < 1e-9
    np.testing.assert_allclose(design.gain_matrix[:, :3], np.diag(design.kd_n_m_s))
    np.testing.assert_allclose(design.gain_matrix[:, 3:], np.diag(design.kp_n_m))
    assert design.stable


def test_axis_specs_are_spread_5_percent_and_never_slower(canx45):
    ts = canx45.axis_settling_time_s
    np.testing.assert_allclose(ts, [50.0, 47.5, 45.0])
    np.testing.assert_allclose(np.diff(ts), -0.05 * TS)
    assert np.all(ts <= TS)
    np.testing.assert_allclose(canx45.axis_overshoot_pct, OS)
    # distinct axis poles (the point of the spread), same damping on every axis
    assert np.min(np.abs(np.diff(canx45.requested_z_poles[:, 0]))) > 1e-3
    np.testing.assert_allclose(canx45.zeta, canx45.zeta[0])
    np.testing.assert_allclose(canx45.omega_n_rad_s * canx45.zeta * ts, 4.0)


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
    zeta = canx45.zeta[0]
    lam_min = linalg.eigvalsh(INERTIA).min()
    d = np.diag(1.0 / np.sqrt(np.diag(INERTIA)))
    eps = np.linalg.norm(d @ (INERTIA - np.diag(np.diag(INERTIA))) @ d, 2)
    gyric = np.linalg.norm(H_BIAS) / (2 * lam_min * np.sqrt(1 - zeta**2))
    inertia = eps * canx45.omega_n_rad_s.max() / (2 * np.sqrt(1 - zeta**2))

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
    ts_j = canx45.axis_settling_time_s[axis]
    zeta, omega_n = canx45.zeta[axis], canx45.omega_n_rad_s[axis]
    phi0 = np.sin(np.deg2rad(45.0))
    t, phi = slew_response(INERTIA[axis, axis], canx45.kd_n_m_s[axis], canx45.kp_n_m[axis], T, phi0, 4 * ts_j)

    overshoot = -phi.min() / phi0 * 100.0
    ts_measured = settling_time(t, phi, phi0)
    ts_true = true_second_order_settling(zeta, omega_n)

    assert overshoot == pytest.approx(OS, abs=0.1)
    assert ts_true / ts_j == pytest.approx(1.0344, abs=1e-3)
    assert abs(ts_measured - ts_true) <= T
    assert ts_j < ts_measured <= 1.05 * ts_j


# --- validation, reporting ------------------------------------------------------------------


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
        (lambda: design_pd(INERTIA, settling_time_s=50.0, overshoot_pct=150.0, period_s=1.0), "overshoot_pct=150.0"),
        (lambda: design_pd(INERTIA, settling_time_s=50.0, overshoot_pct=5.0, period_s=1.0, axis_spread=0.5), "axis_spread=0.5"),
        (lambda: design_pd(INERTIA + np.triu(np.ones((3, 3)), 1) * 1e-3, settling_time_s=50.0, overshoot_pct=5.0, period_s=1.0), "inertia_b="),
        (lambda: design_pd(-INERTIA, settling_time_s=50.0, overshoot_pct=5.0, period_s=1.0), "inertia_b="),
        (lambda: design_pd(INERTIA, settling_time_s=50.0, overshoot_pct=5.0, period_s=1.0, wheel_bias_momentum_b=[1.0, 2.0]), "wheel_bias_momentum_b="),
    ],
)
def test_invalid_arguments_raise_naming_the_argument(call, name):
    with pytest.raises(ValueError, match="^" + name.replace("[", r"\[").replace(".", r"\.")):
        call()


def test_summary_and_dict(canx45):
    assert isinstance(canx45, PDDesign)
    text = canx45.summary()
    assert f"{canx45.kd_n_m_s[0]:.4e}" in text and f"{canx45.kp_n_m[2]:.4e}" in text
    assert "stable: True" in text
    d = json.loads(json.dumps(canx45.to_dict()))
    assert np.array(d["closed_loop_eigenvalues"]).shape == (6, 2)
    assert np.array(d["requested_z_poles"]).shape == (3, 2, 2)
    re, im = d["closed_loop_eigenvalues"][0]
    assert complex(re, im) == canx45.closed_loop_eigenvalues[0]
    assert d["gain_matrix"] == canx45.gain_matrix.tolist()
