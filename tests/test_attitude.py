"""Tests of adcs.core.attitude: quaternion algebra, matrix extraction, error quaternion, kinematics.

Conventions under test (adcs/core/attitude.py docstring): q = [e1 e2 e3 eta] scalar last represents
C_ba (v_b = C_ba v_a, a PASSIVE rotation), C(q) = (eta^2 - e.e) 1 + 2 e e^T - 2 eta e^x,
C(p (x) q) = C(p) C(q), de/dt = 1/2 (e^x + eta 1) w, deta/dt = -1/2 e.w.

Reference values are built independently of the module wherever possible: scipy's Rotation
(scalar last but ACTIVE, so C(q) = Rotation.from_quat(q).as_matrix().T -- checked below on a
hand-worked case first), closed-form axis/angle matrices (Rodrigues), numpy cross products.

Tolerance policy: the algebra is a handful of products/sums of O(1) numbers, so a correct
implementation lands within a few ulp (eps = 2.2e-16); 1e-13 (~500 eps) leaves room for the
chains in a test (two products, a matrix product, ...) while any sign/index/convention error
is O(1) and fails by twelve orders of magnitude.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st
from scipy.spatial.transform import Rotation

from adcs.core.attitude import (
    attitude_angle_between,
    axis_angle_between,
    cross_matrix,
    error_quaternion,
    matrix_to_quat_grubin,
    matrix_to_quat_shepperd,
    principal_angle,
    quat_conjugate,
    quat_from_axis_angle,
    quat_multiply,
    quat_normalize,
    quat_rate,
    quat_to_axis_angle,
    quat_to_matrix,
    rotate,
)

ALGEBRA_TOL = 1e-13  # see module docstring: a few ulp per operation, chained
IDENTITY_Q = np.array([0.0, 0.0, 0.0, 1.0])

# ---------------------------------------------------------------------------------------------
# Strategies
# ---------------------------------------------------------------------------------------------

_component = st.floats(min_value=-1.0, max_value=1.0, allow_nan=False, allow_infinity=False)


@st.composite
def unit_quaternions(draw):
    q = np.array([draw(_component) for _ in range(4)])
    n = np.linalg.norm(q)
    assume(n > 0.1)  # keep the normalisation itself well conditioned
    return q / n


@st.composite
def unit_vectors(draw):
    v = np.array([draw(_component) for _ in range(3)])
    n = np.linalg.norm(v)
    assume(n > 0.1)
    return v / n


vectors = st.tuples(
    st.floats(-1e3, 1e3), st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)
).map(np.array)

prop = settings(deadline=None, max_examples=200)


def same_up_to_sign(p, q):
    """Distance between two quaternions that represent the same rotation when p = +-q."""
    return min(np.max(np.abs(p - q)), np.max(np.abs(p + q)))


def rodrigues_passive(axis, angle):
    """C_ba for frame b = frame a turned by ``angle`` about unit ``axis`` (Hughes 2.5):
    C = cos(phi) 1 + (1 - cos(phi)) a a^T - sin(phi) a^x, written out with numpy only."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    ax = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return math.cos(angle) * np.eye(3) + (1.0 - math.cos(angle)) * np.outer(a, a) - math.sin(angle) * ax


def matrix_angle(C):
    """Principal angle of a rotation matrix by hand, well conditioned at every angle:
    sin(phi) = |vee(C - C^T)| / 2, cos(phi) = (tr C - 1) / 2."""
    s = 0.5 * np.linalg.norm([C[1, 2] - C[2, 1], C[2, 0] - C[0, 2], C[0, 1] - C[1, 0]])
    c = 0.5 * (np.trace(C) - 1.0)
    return math.atan2(s, c)


# ---------------------------------------------------------------------------------------------
# Conventions pinned on hand-worked cases (these fix the meaning of everything below)
# ---------------------------------------------------------------------------------------------


def test_passive_convention_on_a_hand_worked_case():
    # Frame b is frame a turned +30 deg about z. The vector a_x, seen from b, lies at -30 deg:
    # v_b = [cos 30, -sin 30, 0]. An ACTIVE convention would give +sin 30.
    q = quat_from_axis_angle([0.0, 0.0, 1.0], math.radians(30.0))
    np.testing.assert_allclose(q, [0.0, 0.0, math.sin(math.radians(15.0)), math.cos(math.radians(15.0))], atol=1e-15)
    v_b = rotate(quat_to_matrix(q), [1.0, 0.0, 0.0])
    np.testing.assert_allclose(v_b, [math.cos(math.radians(30.0)), -0.5, 0.0], atol=1e-15)
    # the same case in scipy (active): its matrix turns the vector by +30 deg, i.e. C^T
    r = Rotation.from_quat(q).as_matrix()
    np.testing.assert_allclose(r @ [1.0, 0.0, 0.0], [math.cos(math.radians(30.0)), 0.5, 0.0], atol=1e-15)
    np.testing.assert_allclose(quat_to_matrix(q), r.T, atol=1e-15)


@prop
@given(unit_vectors(), st.floats(-math.pi, math.pi))
def test_axis_angle_matrix_matches_rodrigues(axis, angle):
    C = quat_to_matrix(quat_from_axis_angle(axis, angle))
    np.testing.assert_allclose(C, rodrigues_passive(axis, angle), atol=ALGEBRA_TOL)


# ---------------------------------------------------------------------------------------------
# Algebra properties (hypothesis)
# ---------------------------------------------------------------------------------------------


@prop
@given(unit_quaternions(), unit_quaternions(), unit_quaternions())
def test_product_is_associative(p, q, r):
    lhs = quat_multiply(quat_multiply(p, q), r)
    rhs = quat_multiply(p, quat_multiply(q, r))
    np.testing.assert_allclose(lhs, rhs, atol=ALGEBRA_TOL)


@prop
@given(unit_quaternions())
def test_product_with_inverse_is_identity(q):
    np.testing.assert_allclose(quat_multiply(q, quat_conjugate(q)), IDENTITY_Q, atol=ALGEBRA_TOL)
    np.testing.assert_allclose(quat_multiply(quat_conjugate(q), q), IDENTITY_Q, atol=ALGEBRA_TOL)
    # and C(q^-1) = C(q)^T
    np.testing.assert_allclose(quat_to_matrix(quat_conjugate(q)), quat_to_matrix(q).T, atol=ALGEBRA_TOL)


@prop
@given(unit_quaternions(), unit_quaternions())
def test_matrix_of_product_is_product_of_matrices(p, q):
    np.testing.assert_allclose(
        quat_to_matrix(quat_multiply(p, q)), quat_to_matrix(p) @ quat_to_matrix(q), atol=ALGEBRA_TOL
    )


@prop
@given(unit_quaternions(), unit_quaternions())
def test_product_is_unit_and_not_commutative_in_general(p, q):
    pq = quat_multiply(p, q)
    assert abs(np.linalg.norm(pq) - 1.0) < ALGEBRA_TOL
    # p (x) q and q (x) p differ exactly by 2 p_e x q_e in the vector part (both definitions
    # share the symmetric terms): pins the SIGN of the cross term, which is where
    # Hamilton/JPL/Wertz conventions differ.
    qp = quat_multiply(q, p)
    np.testing.assert_allclose(pq[:3] - qp[:3], -2.0 * np.cross(p[:3], q[:3]), atol=ALGEBRA_TOL)


@prop
@given(unit_quaternions(), vectors)
def test_rotation_preserves_norm(q, v):
    out = rotate(quat_to_matrix(q), v)
    # |v| up to 1e3 * sqrt(3): relative tolerance 1e-13 of the norm
    assert abs(np.linalg.norm(out) - np.linalg.norm(v)) <= ALGEBRA_TOL * max(1.0, np.linalg.norm(v))


@prop
@given(unit_quaternions())
def test_matrix_is_proper_orthonormal(q):
    C = quat_to_matrix(q)
    np.testing.assert_allclose(C @ C.T, np.eye(3), atol=ALGEBRA_TOL)
    assert abs(np.linalg.det(C) - 1.0) < ALGEBRA_TOL


@prop
@given(unit_quaternions())
def test_matrix_agrees_with_scipy(q):
    # scipy: scalar last, ACTIVE rotation matrix -> our passive C_ba is its transpose
    np.testing.assert_allclose(quat_to_matrix(q), Rotation.from_quat(q).as_matrix().T, atol=ALGEBRA_TOL)


@prop
@given(unit_quaternions(), unit_quaternions())
def test_product_agrees_with_scipy_composition(p, q):
    # C(p)C(q) = R_p^T R_q^T = (R_q R_p)^T: our p (x) q is scipy's (q * p) (apply p, then q)
    expected = (Rotation.from_quat(q) * Rotation.from_quat(p)).as_quat()
    assert same_up_to_sign(quat_multiply(p, q), expected) < ALGEBRA_TOL


def test_batched_broadcasting():
    rng = np.random.default_rng(7)
    qs = rng.normal(size=(5, 4))
    qs /= np.linalg.norm(qs, axis=1, keepdims=True)
    p = qs[0]
    # (N, 4) with (4,) and (4,) with (N, 4)
    np.testing.assert_array_equal(quat_multiply(qs, p), np.array([quat_multiply(q, p) for q in qs]))
    np.testing.assert_array_equal(quat_multiply(p, qs), np.array([quat_multiply(p, q) for q in qs]))
    assert quat_multiply(qs, p).shape == (5, 4)
    # outer broadcasting (N, 1, 4) x (M, 4) -> (N, M, 4)
    out = quat_multiply(qs[:, None, :], qs[:3])
    assert out.shape == (5, 3, 4)
    np.testing.assert_array_equal(out[4, 2], quat_multiply(qs[4], qs[2]))
    # matrices: (N, 4) -> (N, 3, 3); rotate (N, 3, 3) with (3,); normalise (N, 4)
    Cs = quat_to_matrix(qs)
    assert Cs.shape == (5, 3, 3)
    np.testing.assert_array_equal(Cs[3], quat_to_matrix(qs[3]))
    v = np.array([0.3, -1.2, 2.0])
    np.testing.assert_allclose(rotate(Cs, v), Cs @ v, atol=ALGEBRA_TOL)
    np.testing.assert_allclose(quat_normalize(3.0 * qs), qs, atol=ALGEBRA_TOL)
    # error quaternion and rates broadcast too
    assert error_quaternion(qs, p).shape == (5, 4)
    assert quat_rate(qs, [0.1, 0.2, 0.3]).shape == (5, 4)
    assert attitude_angle_between(qs, p).shape == (5,)
    # a scalar (0-d) leading shape stays 1-D
    assert quat_to_matrix(p).shape == (3, 3)


# ---------------------------------------------------------------------------------------------
# Matrix -> quaternion: Grubin vs Shepperd
# ---------------------------------------------------------------------------------------------


@prop
@given(unit_vectors(), st.floats(0.0, math.radians(170.0)))
def test_grubin_and_shepperd_agree_away_from_180(axis, angle):
    q = quat_from_axis_angle(axis, angle)
    C = quat_to_matrix(q)
    g = matrix_to_quat_grubin(C)
    s = matrix_to_quat_shepperd(C)
    # eta >= cos(85 deg) = 0.087, so Grubin's 1/(4 eta) amplifies rounding by at most ~3:
    # both methods land within ~1e-15; 1e-12 is the brief's bound with a wide margin
    assert same_up_to_sign(g, s) < 1e-12
    assert same_up_to_sign(s, q) < 1e-12
    assert s[3] >= 0.0 and g[3] >= 0.0


@prop
@given(unit_quaternions())
def test_shepperd_round_trip_everywhere(q):
    s = matrix_to_quat_shepperd(quat_to_matrix(q))
    assert same_up_to_sign(s, q) < ALGEBRA_TOL
    assert s[3] >= 0.0


@prop
@given(unit_vectors(), st.floats(0.0, 1e-9))
def test_shepperd_accurate_near_180(axis, delta):
    q = quat_from_axis_angle(axis, math.pi - delta)  # 180 deg - 1e-9 rad .. 180 deg
    s = matrix_to_quat_shepperd(quat_to_matrix(q))
    # measured: <= 1.1e-16 (one ulp); bound from the brief
    assert same_up_to_sign(s, q) < 1e-9


def _grubin_error(C, q):
    """Grubin's error against q (up to sign); inf when it raises or returns non-finite."""
    try:
        g = matrix_to_quat_grubin(C)
    except ZeroDivisionError:
        return math.inf
    if not np.all(np.isfinite(g)):
        return math.inf
    return same_up_to_sign(g, q)


@prop
@given(unit_vectors(), st.floats(0.0, 1e-9))
def test_grubin_fails_near_180(axis, delta):
    # Within 1e-9 rad of 180 deg, eta <= 5e-10 so 4 eta^2 = 1 + tr C <= 1e-18, far below the
    # rounding of 1 + tr C (tr C ~ -1, ulp 1.1e-16). Grubin's eta is then 0 (division by zero)
    # or >= 0.5 sqrt(1.1e-16) = 5e-9 (ten times too large), and e = (..)/(4 eta) shrinks by the
    # same factor: the quaternion is wrong by O(1). Measured over 300 random axes at
    # 180 deg - 1e-9 rad: 77 % division by zero, the rest errors 0.5 .. 0.94 (median 0.78);
    # at 180 deg - 1e-7 rad the median error is still 5e-3, at - 1e-5 rad 5e-7.
    q = quat_from_axis_angle(axis, math.pi - delta)
    assert _grubin_error(quat_to_matrix(q), q) > 1e-3


def test_grubin_non_finite_at_exactly_180():
    # exactly 180 deg about x: C = diag(1, -1, -1), 1 + tr C = 0 exactly, eta = 0
    C = np.diag([1.0, -1.0, -1.0])
    s = matrix_to_quat_shepperd(C)
    np.testing.assert_allclose(np.abs(s), [1.0, 0.0, 0.0, 0.0], atol=0.0)
    g = matrix_to_quat_grubin(C)
    assert not np.all(np.isfinite(g))  # the documented failure: 0/0 and x/0


def test_grubin_failure_magnitude_grows_towards_180():
    # Documents the degradation law: 1 + tr C = 4 eta^2 carries an absolute rounding error
    # ~eps, so eta is off by ~eps / eta and the quaternion by ~eps / eta^2 ~ 4 eps / delta^2 at
    # 180 deg - delta. Measured on this fixed axis: 5.7e-13 (delta 1e-2), 2.4e-9 (1e-4),
    # 4.8e-7 (1e-5), 1.3e-4 (1e-6), 1.3e-2 (1e-7); Shepperd stays at ~1e-16 throughout.
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    errs = {}
    for delta in (1e-2, 1e-4, 1e-6, 1e-7):
        q = quat_from_axis_angle(axis, math.pi - delta)
        errs[delta] = _grubin_error(quat_to_matrix(q), q)
        assert same_up_to_sign(matrix_to_quat_shepperd(quat_to_matrix(q)), q) < 1e-15
    assert errs[1e-2] < 1e-11  # still fine 0.6 deg from 180
    assert errs[1e-6] > 1e-6  # ten orders of magnitude worse than Shepperd
    assert errs[1e-7] > 1e-3  # 6e-6 deg from 180: useless
    assert errs[1e-6] > 1e2 * errs[1e-4] > 1e4 * errs[1e-2]  # grows ~1/delta^2 (1e4 per decade pair)


# ---------------------------------------------------------------------------------------------
# Error quaternion and angles
# ---------------------------------------------------------------------------------------------


@prop
@given(unit_quaternions())
def test_error_quaternion_of_equal_attitudes_is_identity(q):
    np.testing.assert_allclose(error_quaternion(q, q), IDENTITY_Q, atol=ALGEBRA_TOL)
    # -q is the same attitude: still the identity with eta = +1 (sign chosen eta >= 0)
    np.testing.assert_allclose(error_quaternion(q, -q), IDENTITY_Q, atol=ALGEBRA_TOL)
    assert attitude_angle_between(q, -q) < 1e-7  # atan2(|e| ~ 1e-16, 1): ~1e-16 rad


@prop
@given(unit_quaternions(), unit_quaternions())
def test_error_quaternion_is_the_relative_rotation(q_bi, q_ti):
    q_bt = error_quaternion(q_bi, q_ti)
    assert q_bt[3] >= 0.0
    assert abs(np.linalg.norm(q_bt) - 1.0) < ALGEBRA_TOL
    C_bt = quat_to_matrix(q_bi) @ quat_to_matrix(q_ti).T  # by hand: C_bt = C_bi C_it
    np.testing.assert_allclose(quat_to_matrix(q_bt), C_bt, atol=ALGEBRA_TOL)
    # equals q_bi (x) q_ti^-1 up to sign
    assert same_up_to_sign(q_bt, quat_multiply(q_bi, quat_conjugate(q_ti))) < ALGEBRA_TOL
    # angles: principal angle of q_bt == attitude_angle_between == angle of C_bt by hand.
    # The hand formula and atan2(|e|, eta) are both well conditioned: agreement to ~1e-15 rad
    # near 0/180 deg, 1e-12 allows the 1/sin amplification in between.
    angle = principal_angle(q_bt)
    assert abs(angle - attitude_angle_between(q_bi, q_ti)) < 1e-15
    assert abs(angle - matrix_angle(C_bt)) < 1e-12
    assert 0.0 <= angle <= math.pi


@prop
@given(unit_vectors(), st.floats(1e-8, 1e-3), unit_quaternions())
def test_error_quaternion_small_angle(axis, theta, q_ti):
    # body = target turned by theta about axis: C_bi = C(axis, theta) C_ti
    q_bi = quat_multiply(quat_from_axis_angle(axis, theta), q_ti)
    q_bt = error_quaternion(q_bi, q_ti)
    # exact: e = sin(theta/2) axis = theta/2 axis - theta^3/48 axis; 1e-13 covers rounding
    np.testing.assert_allclose(q_bt[:3], 0.5 * theta * axis, atol=theta**3 / 40.0 + 1e-13)
    assert abs(q_bt[3] - 1.0) < theta**2 / 7.0 + 1e-15  # 1 - cos(theta/2) = theta^2/8
    assert abs(attitude_angle_between(q_bi, q_ti) - theta) < 1e-12 * max(1.0, theta * 1e3)


def test_error_quaternion_sign_pins_the_controller_direction():
    # target = identity, body turned +10 deg about +z: the error vector must point along +z
    # (u = -Kp e then turns the body back by -z). A reversed product would give -z.
    q_bi = quat_from_axis_angle([0.0, 0.0, 1.0], math.radians(10.0))
    q_bt = error_quaternion(q_bi, IDENTITY_Q)
    assert q_bt[2] == pytest.approx(math.sin(math.radians(5.0)), abs=1e-15)
    # and the target being the rotated one flips it
    q_bt2 = error_quaternion(IDENTITY_Q, q_bi)
    assert q_bt2[2] == pytest.approx(-math.sin(math.radians(5.0)), abs=1e-15)


# ---------------------------------------------------------------------------------------------
# Axis / angle
# ---------------------------------------------------------------------------------------------


@prop
@given(unit_vectors(), st.floats(1e-6, math.pi - 1e-6))
def test_axis_angle_round_trip(axis, angle):
    q = quat_from_axis_angle(axis, angle)
    assert abs(np.linalg.norm(q) - 1.0) < ALGEBRA_TOL
    a, phi = quat_to_axis_angle(q)
    # atan2 is well conditioned: angle to ~1e-15; the axis is e/|e| with |e| >= sin(5e-7):
    # relative error eps/|e| <= 5e-10 at the smallest angle -> 1e-9
    assert abs(phi - angle) < 1e-14
    np.testing.assert_allclose(a, axis, atol=1e-9)
    # -q is the same rotation: same axis and angle
    a2, phi2 = quat_to_axis_angle(-q)
    assert abs(phi2 - angle) < 1e-14
    np.testing.assert_allclose(a2, axis, atol=1e-9)
    # a negative angle about the axis is the positive angle about -axis
    a3, phi3 = quat_to_axis_angle(quat_from_axis_angle(axis, -angle))
    assert abs(phi3 - angle) < 1e-14
    np.testing.assert_allclose(a3, -axis, atol=1e-9)


def test_axis_angle_edge_cases():
    a, phi = quat_to_axis_angle(IDENTITY_Q)
    assert phi == 0.0
    np.testing.assert_array_equal(a, [1.0, 0.0, 0.0])  # documented fallback axis
    # exactly 180 deg about y
    a, phi = quat_to_axis_angle([0.0, 1.0, 0.0, 0.0])
    assert phi == pytest.approx(math.pi, abs=1e-15)
    np.testing.assert_allclose(a, [0.0, 1.0, 0.0], atol=1e-15)
    # unnormalised axis is normalised by quat_from_axis_angle
    q = quat_from_axis_angle([0.0, 0.0, 5.0], math.pi / 2)
    np.testing.assert_allclose(q, [0.0, 0.0, math.sqrt(0.5), math.sqrt(0.5)], atol=1e-15)
    # batched
    axes, angles = quat_to_axis_angle(quat_from_axis_angle(np.eye(3), [0.1, 0.2, 0.3]))
    np.testing.assert_allclose(angles, [0.1, 0.2, 0.3], atol=1e-15)
    np.testing.assert_allclose(axes, np.eye(3), atol=1e-15)


def test_axis_angle_between_known_vectors():
    x, y, z = np.eye(3)
    cases = [
        (x, y, math.pi / 2),
        (x, x, 0.0),
        (x, -x, math.pi),
        (x, [1.0, 1.0, 0.0], math.pi / 4),
        ([2.0, 0.0, 0.0], [0.0, 0.0, -7.0], math.pi / 2),  # magnitude independent
        ([1.0, 1.0, 1.0], z, math.acos(1.0 / math.sqrt(3.0))),
        (y, [0.0, -1.0, math.sqrt(3.0)], math.radians(120.0)),
    ]
    for u, v, expected in cases:
        assert axis_angle_between(u, v) == pytest.approx(expected, abs=1e-15)
        assert axis_angle_between(v, u) == pytest.approx(expected, abs=1e-15)
    # tiny angles stay accurate (arccos of the dot product would give 0 below ~1e-8)
    assert axis_angle_between(x, [1.0, 1e-10, 0.0]) == pytest.approx(1e-10, rel=1e-12)
    # batched
    np.testing.assert_allclose(axis_angle_between(np.eye(3), x), [0.0, math.pi / 2, math.pi / 2], atol=1e-15)


# ---------------------------------------------------------------------------------------------
# Kinematics
# ---------------------------------------------------------------------------------------------


def exact_constant_rate(q0, omega_b, t):
    """q_bi(t) for a constant body rate: the body turns by |w| t about w (fixed in both frames),
    so C_bi(t) = C(w_hat, |w| t) C_bi(0), i.e. q(t) = q(w_hat, |w| t) (x) q0."""
    w = np.linalg.norm(omega_b)
    return quat_multiply(quat_from_axis_angle(omega_b, w * t), q0)


@prop
@given(unit_quaternions(), unit_vectors(), st.floats(0.01, 1.0), st.floats(0.0, 20.0))
def test_quat_rate_matches_finite_difference_of_exact_motion(q0, w_hat, w_mag, t):
    omega = w_hat * w_mag
    h = 1e-3
    f = lambda s: exact_constant_rate(q0, omega, t + s)  # noqa: E731
    # 5-point central difference: truncation h^4 |w|^5 / 30 <= 3e-14, rounding ~ eps / h
    # = 2e-13 (times the stencil sum 1.5) -> 1e-11
    fd = (-f(2 * h) + 8 * f(h) - 8 * f(-h) + f(-2 * h)) / (12 * h)
    q = f(0.0)
    np.testing.assert_allclose(quat_rate(q, omega), fd, atol=1e-11)
    # a unit quaternion stays unit: q . dq/dt = 0 exactly in the kinematics
    assert abs(q @ quat_rate(q, omega)) < 1e-16 * 4


@prop
@given(unit_quaternions(), unit_vectors(), st.floats(0.01, 1.0), st.floats(0.0, 20.0))
def test_matrix_kinematics(q0, w_hat, w_mag, t):
    omega = w_hat * w_mag
    wx = cross_matrix(omega)
    # 1) exact motion: dC/dt = -w^x C by finite difference (same error budget as above)
    h = 1e-3
    f = lambda s: quat_to_matrix(exact_constant_rate(q0, omega, t + s))  # noqa: E731
    fd = (-f(2 * h) + 8 * f(h) - 8 * f(-h) + f(-2 * h)) / (12 * h)
    C = f(0.0)
    np.testing.assert_allclose(fd, -wx @ C, atol=1e-11)
    # 2) quat_rate itself, pushed through C(q): C is quadratic in q, so the central difference
    # (C(q + s dq) - C(q - s dq)) / (2 s) is EXACTLY the derivative for any s (s = 1: no
    # truncation, rounding only) -> it must equal -w^x C(q) to rounding.
    q = exact_constant_rate(q0, omega, t)
    dq = quat_rate(q, omega)
    dC = (quat_to_matrix(q + dq) - quat_to_matrix(q - dq)) / 2.0
    np.testing.assert_allclose(dC, -wx @ quat_to_matrix(q), atol=ALGEBRA_TOL)


def test_cross_matrix():
    a, b = np.array([1.0, -2.0, 0.5]), np.array([0.3, 0.7, -1.1])
    np.testing.assert_allclose(cross_matrix(a) @ b, np.cross(a, b), atol=1e-15)
    np.testing.assert_array_equal(cross_matrix(a), -cross_matrix(a).T)
    assert cross_matrix(np.ones((4, 3))).shape == (4, 3, 3)
