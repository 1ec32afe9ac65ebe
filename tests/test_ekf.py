"""The GNB EKF's arithmetic (adcs.fsw.ekf) against numpy closed forms and its own model."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from adcs.core.attitude import quat_conjugate, quat_multiply, quat_to_matrix
from adcs.fsw.ekf import (
    N_ERROR,
    SENSOR_GYRO,
    SENSOR_MAGNETOMETER,
    SENSOR_STAR_TRACKER,
    cholesky_solve_into,
    kalman_update_into,
    measurement_rows_into,
    propagate_into,
    workspace,
)

RNG = np.random.default_rng(7)
INERTIA = np.array([[0.047, 0.0012, -0.0008], [0.0012, 0.052, 0.0015], [-0.0008, 0.0015, 0.043]])
INERTIA_INV = np.linalg.inv(INERTIA)


def random_spd(n):
    a = RNG.normal(size=(n, n))
    return a @ a.T + n * np.eye(n)


def random_quaternion():
    q = RNG.normal(size=4)
    return q / np.linalg.norm(q)


def nominal(omega, q, beta=(0.0, 0.0, 0.0)):
    return np.concatenate([omega, q, beta]).astype(float)


def test_cholesky_solve_matches_numpy():
    for m in (1, 3, 9, 12):
        s = random_spd(m)
        b = RNG.normal(size=(m, 4))
        x = b.copy()
        assert cholesky_solve_into(s.copy(), x, m, 4)
        np.testing.assert_allclose(x, np.linalg.solve(s, b), rtol=1e-10, atol=1e-12)
    assert not cholesky_solve_into(-np.eye(3), np.ones((3, 1)), 3, 1)  # not positive definite


def test_update_is_the_kalman_update_for_a_linear_measurement():
    """Gyro block, h = omega + beta (linear): dx = K r, P+ = (1 - K H) P, K = P H' (H P H' + R)^-1."""
    work = workspace()
    x, P, _, _, tmp, r, H, R_diag, S, PHt, K, _, _, q_tmp, C = work
    x[:] = nominal(RNG.normal(size=3) * 0.01, random_quaternion(), RNG.normal(size=3) * 1e-3)
    P[:, :] = random_spd(N_ERROR) * 1e-4
    P0, x0 = P.copy(), x.copy()
    z = np.zeros(4)
    z[:3] = RNG.normal(size=3) * 0.01
    measurement_rows_into(SENSOR_GYRO, x, C, z, np.zeros(3), q_tmp, r, H, 0)
    R_diag[:3] = 1e-6
    assert kalman_update_into(x, P, r, H, R_diag, 3, S, PHt, K, tmp, q_tmp)
    h = np.zeros((3, N_ERROR))
    h[:, 0:3] = h[:, 6:9] = np.eye(3)
    gain = P0 @ h.T @ np.linalg.inv(h @ P0 @ h.T + 1e-6 * np.eye(3))
    dx = gain @ (z[:3] - (x0[:3] + x0[7:]))
    np.testing.assert_allclose(x[:3], x0[:3] + dx[:3], rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(x[7:], x0[7:] + dx[6:], rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(P, (np.eye(N_ERROR) - gain @ h) @ P0, rtol=1e-7, atol=1e-16)
    assert abs(np.linalg.norm(x[3:7]) - 1.0) < 1e-15


def test_direction_jacobian_matches_finite_differences():
    """H_theta = (C b)^x: the derivative of C(dq(d_theta)) C b with respect to d_theta."""
    work = workspace()
    x, _, _, _, _, r, H, _, _, _, _, _, _, q_tmp, C = work
    x[:] = nominal(np.zeros(3), random_quaternion())
    ref = RNG.normal(size=3)
    ref /= np.linalg.norm(ref)
    C[:, :] = quat_to_matrix(x[3:7])
    measurement_rows_into(SENSOR_MAGNETOMETER, x, C, np.zeros(4), ref, q_tmp, r, H, 0)
    eps = 1e-7
    for j in range(3):
        d = np.zeros(3)
        d[j] = eps
        dq = np.concatenate([d / 2, [1.0]])
        c_plus = quat_to_matrix(dq / np.linalg.norm(dq)) @ C
        d[j] = -eps
        dq = np.concatenate([d / 2, [1.0]])
        c_minus = quat_to_matrix(dq / np.linalg.norm(dq)) @ C
        np.testing.assert_allclose(H[0:3, 3 + j], (c_plus - c_minus) @ ref / (2 * eps), atol=1e-7)


def test_star_tracker_residual_is_the_rotation_from_estimate_to_measurement():
    work = workspace()
    x, _, _, _, _, r, H, _, _, _, _, _, _, q_tmp, C = work
    q = random_quaternion()
    x[:] = nominal(np.zeros(3), q)
    angle = np.radians(0.01)
    axis = np.array([0.6, 0.0, 0.8])
    dq = np.concatenate([np.sin(angle / 2) * axis, [np.cos(angle / 2)]])
    z = -quat_multiply(dq, q)  # the sign of the measured quaternion does not matter
    measurement_rows_into(SENSOR_STAR_TRACKER, x, C, z, np.zeros(3), q_tmp, r, H, 0)
    np.testing.assert_allclose(r[:3], angle * axis, rtol=1e-7, atol=1e-15)
    np.testing.assert_array_equal(H[:3, 3:6], np.eye(3))


def _flow(x, h_w, u_b, period_s=1.0):
    """The filter's model flow over one period (propagate_into with a zero covariance)."""
    work = workspace()
    _, P, A, Phi, tmp, *_ = work
    step, rk4 = work[11], work[12]
    y = x.copy()
    propagate_into(y, P, period_s, 20, INERTIA, INERTIA_INV, h_w, np.tile(u_b, (20, 1)), np.zeros(3), 0.0, 0.0, A, Phi, step, tmp, rk4)
    return y, Phi.copy()


def test_transition_matrix_matches_the_flow_linearisation():
    """Phi (second-order series) against central differences of the RK4 flow, in error-state terms."""
    omega = np.radians([2.0, -1.5, 3.0])
    q = random_quaternion()
    h_w = np.array([1.3e-3, 1.3e-3, 1.3e-3])
    u_b = np.array([1e-4, -2e-4, 5e-5])
    x = nominal(omega, q)
    y0, Phi = _flow(x, h_w, u_b)
    numeric = np.zeros((6, 6))
    eps = 1e-7
    for j in range(6):
        out = []
        for sign in (1.0, -1.0):
            xp = x.copy()
            if j < 3:
                xp[j] += sign * eps
            else:
                d = np.zeros(3)
                d[j - 3] = sign * eps
                dq = Rotation.from_rotvec(d).as_quat()  # scipy: [x y z w], scalar last like ours
                xp[3:7] = quat_multiply(dq, x[3:7])
            y, _ = _flow(xp, h_w, u_b)
            dtheta = 2 * quat_multiply(y[3:7], quat_conjugate(y0[3:7]))[:3]
            out.append(np.concatenate([y[:3] - y0[:3], dtheta]))
        numeric[:, j] = (out[0] - out[1]) / (2 * eps)
    # 20 steps of a second-order series: third-order terms ~ 20 (0.05 / 20)^3 / 6
    np.testing.assert_allclose(Phi[:6, :6], numeric, atol=2e-5)
    assert np.abs(Phi[:6, :6] - np.eye(6)).max() > 0.05  # the test is not trivially the identity


def test_the_propagated_covariance_is_the_full_product_of_the_block_structured_transition():
    """P <- Phi P Phi^T + Q for a full P: the propagation's products run over Phi's non-zero
    blocks only (adcs.fsw.ekf docstring); its result is the full 9 x 9 product's, and Phi has the
    structure that skipping relies on (bias block the identity, F_{omega theta} = 0)."""
    x = nominal(np.radians([2.0, -1.5, 3.0]), random_quaternion(), beta=(1e-4, -2e-4, 3e-4))
    h_w, u_b = np.array([1.3e-3, -0.7e-3, 0.9e-3]), np.array([1e-4, -2e-4, 5e-5])
    work = workspace()
    _, P, A, Phi, tmp, *_ = work
    step, rk4 = work[11], work[12]
    P[:, :] = random_spd(N_ERROR) * 1e-4
    P0 = P.copy()
    sigma_tau, sigma_theta, sigma_beta = np.array([1e-5, 2e-5, 3e-5]), 1e-4, 1e-6
    propagate_into(x, P, 1.0, 10, INERTIA, INERTIA_INV, h_w, np.tile(u_b, (10, 1)), sigma_tau, sigma_theta, sigma_beta,
                   A, Phi, step, tmp, rk4)
    assert np.array_equal(Phi[6:, 6:], np.eye(3)) and not Phi[:6, 6:].any() and not Phi[6:, :6].any()
    assert not Phi[0:3, 3:6].any() and np.abs(Phi[0:3, 0:3] - np.eye(3)).max() > 1e-3
    q = np.zeros((N_ERROR, N_ERROR))
    q[:3, :3] = INERTIA_INV @ np.diag(sigma_tau**2) @ INERTIA_INV.T
    q[3:6, 3:6], q[6:, 6:] = sigma_theta**2 * np.eye(3), sigma_beta**2 * np.eye(3)
    np.testing.assert_allclose(P, Phi @ P0 @ Phi.T + q, rtol=1e-13, atol=1e-20)
    assert np.array_equal(P, P.T)


def test_torque_free_model_conserves_inertial_angular_momentum():
    """Without torque, C_bi^T (I omega + h_w) is constant along the filter's model flow."""
    x = nominal(np.radians([5.0, -3.0, 4.0]), random_quaternion())
    h_w = np.array([1.3e-3, -0.5e-3, 0.8e-3])
    h_i0 = quat_to_matrix(x[3:7]).T @ (INERTIA @ x[:3] + h_w)
    for _ in range(100):
        x, _ = _flow(x, h_w, np.zeros(3))
    h_i = quat_to_matrix(x[3:7]).T @ (INERTIA @ x[:3] + h_w)
    np.testing.assert_allclose(h_i, h_i0, rtol=0, atol=1e-12 * np.linalg.norm(h_i0) * 100)
    assert abs(np.linalg.norm(x[3:7]) - 1) < 1e-15


@pytest.mark.parametrize("sigma", [0.01, np.radians(70 / 3600)])  # a magnetometer's direction; BRITE's star tracker
def test_covariance_stays_symmetric_positive_definite_over_many_cycles(sigma):
    """From a 0.3 rad^2 attitude prior, down to measurements 10^6 times more certain than it."""
    work = workspace()
    x, P, F, Phi, tmp, r, H, R_diag, S, PHt, K, step, rk4, q_tmp, C = work
    x[:] = nominal(np.radians([1.0, 0.5, -0.5]), random_quaternion())
    P[:, :] = np.diag([1e-4] * 3 + [0.3] * 3 + [1e-6] * 3)
    ref = np.array([0.0, 0.6, 0.8])
    for k in range(500):
        propagate_into(x, P, 1.0, 4, INERTIA, INERTIA_INV, np.zeros(3), np.zeros((4, 3)), np.full(3, 1e-7), 1e-5, 1e-6,
                       F, Phi, step, tmp, rk4)
        C[:, :] = quat_to_matrix(x[3:7])
        z = np.zeros(4)
        z[:3] = C @ ref + RNG.normal(size=3) * sigma
        measurement_rows_into(SENSOR_MAGNETOMETER, x, C, z, ref, q_tmp, r, H, 0)
        R_diag[:3] = sigma**2
        assert kalman_update_into(x, P, r, H, R_diag, 3, S, PHt, K, tmp, q_tmp)
        np.testing.assert_array_equal(P, P.T)
        assert np.linalg.eigvalsh(P).min() > 0


@pytest.mark.parametrize("bad", [0.0, -1.0])
def test_singular_innovation_covariance_changes_nothing(bad):
    work = workspace()
    x, P, _, _, tmp, r, H, R_diag, S, PHt, K, _, _, q_tmp, C = work
    x[:] = nominal(np.zeros(3), np.array([0, 0, 0, 1.0]))
    P[:, :] = 0.0
    H[:3, :] = 0.0
    r[:3] = 1.0
    R_diag[:3] = bad
    before = x.copy()
    assert not kalman_update_into(x, P, r, H, R_diag, 3, S, PHt, K, tmp, q_tmp)
    np.testing.assert_array_equal(x, before)


def test_noise_conditions_are_chosen_by_the_sensors_without_a_reading():
    """The first condition whose sensors are all silent applies; its sigmas replace the base ones
    they name, the others are kept."""
    from adcs.core.units import DEG
    from adcs.fsw.estimator import EkfConfig, noise_sets

    cfg = EkfConfig.model_validate({
        "type": "ekf", "measurement_sigma": {"magnetometer_deg": 1.0},
        "noise_conditions": [
            {"sensors_off": ["sun_sensors", "star_tracker"], "measurement_sigma": {"magnetometer_deg": 0.5}},
            {"sensors_off": ["sun_sensors"], "process_noise": {"torque_mn_m": 0.2}},
        ],
    })
    lookup, meas, proc = noise_sets(cfg)
    GYRO, MAG, SUN, ST = 1, 2, 4, 8
    assert lookup[GYRO | MAG | SUN | ST] == 0  # everything on: the base set
    assert lookup[GYRO | MAG] == 1  # sun and star tracker silent: the first condition
    assert lookup[GYRO | MAG | ST] == 2  # only the sun silent: the second
    assert lookup[GYRO | MAG | SUN] == 0
    np.testing.assert_allclose(meas[1], [0.007 * DEG, 0.5 * DEG, 0.2 * DEG, meas[0][3]])
    np.testing.assert_array_equal(meas[2], meas[0])
    assert proc[2][0] == pytest.approx(0.2e-3) and proc[1][0] == proc[0][0]
