"""The GNB extended Kalman filter's arithmetic (reference section 8), one member, no allocation.

Nominal state (what the flight software keeps, as on board, plus the gyro bias extension):

    x = [omega_b (3), q_bi (4), beta_b (3)]      beta_b: gyro bias, rad/s

Error state (multiplicative EKF; Lefferts, Markley & Shuster, "Kalman filtering for spacecraft
attitude estimation", J. Guid. Control 5(5), 1982; Markley & Crassidis, *Fundamentals of
Spacecraft Attitude Determination and Control*, 2014, sec. 6.2):

    dx = [d_omega (3), d_theta (3), d_beta (3)],   q_true = dq(d_theta) (x) q_est,
    dq(d_theta) ~ [d_theta / 2, 1],  so  C_bi,true ~ (1 - d_theta^x) C_bi,est.

Why multiplicative: an additive filter on the four quaternion elements has a singular 4x4
covariance (the unit norm removes one degree of freedom) and drifts off the unit sphere between
normalisations; the three-element attitude error keeps the covariance full rank and the
estimate a unit quaternion by construction (the reset below). The on-board 7-element state
[omega; q] is kept as the nominal state.

Propagation over a control period T with the flight software's own model (its inertia belief I,
the wheel momentum h_w from the tachometers, and the body torque u_b its wheels deliver: the
commanded torques through its model of their torque loops, adcs.fsw.estimator):

    I d(omega)/dt = u_b - omega x (I omega + h_w),   dq/dt = 1/2 Q(q) omega,   d(beta)/dt = 0

integrated by RK4; the error dynamics d(dx)/dt = F dx + w along the estimate,

    F = [[I^-1 ((I omega + h_w)^x - omega^x I), 0, 0],
         [1,                                  -omega^x, 0],
         [0,                                   0,       0]],

Phi = product over the RK4 steps h of (1 + F h + (F h)^2 / 2) with F at each step's midpoint (the
series' error per step is (F h)^3 / 6), P <- Phi P Phi^T + Q,
Q = diag(T^2 I^-1 diag(sigma_tau^2) I^-T, sigma_theta^2 1, sigma_beta^2 1).
F's bias rows and columns are zero, so every step's transition and Phi are diag(block, 1) with a
6 x 6 block on [d_omega, d_theta], itself lower block triangular in 3 x 3 blocks (F_{omega theta}
= 0): the products run over the non-zero blocks only. Each sum then has the full 9 x 9 product's
non-zero terms in the same order (a product with an exact zero adds +0.0, which changes no sum),
so the result is the full product's bit for bit, at a fraction of the work.

Measurement blocks (3 rows each, residual r = z - h(x_est), H = dh/d(dx)):
    gyro          z = omega_meas,            h = omega + beta,        H = [1, 0, 1]
    magnetometer  z = b_meas / |b_meas|,     h = C_bi b_i / |b_i|,    H = [0, (h)^x, 0]
    sun sensors   z = s_meas (unit),         h = C_bi s_i,            H = [0, (h)^x, 0]
    star tracker  r = 2 vec(q_meas (x) q_est^-1)  (eta >= 0),         H = [0, 1, 0]
((h)^x: C(dq) C v ~ v - d_theta x v = v + v^x d_theta.)

Update, K = P H^T (H P H^T + R)^-1, dx = K r, P <- P - K (P H^T)^T (= (1 - K H) P for this optimal K: the
Joseph form's value, symmetric by construction, in 45 m multiplications against its ~1,650 for m = 3);
reset: omega += d_omega, q <- dq (x) q with dq = [d_theta/2, 1] / sqrt(1 + |d_theta|^2/4), beta += d_beta.
The S^-1 solve is a hand-written Cholesky on preallocated scratch: numba's np.linalg allocates
its results on every call, and this runs every frame of every member.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from adcs.core.attitude import quat_derivative, quat_multiply_into

N_ERROR = 9  # [d_omega, d_theta, d_beta]
N_DYNAMIC = 6  # [d_omega, d_theta]: the error states F moves (the bias is a random walk)
N_NOMINAL = 10  # [omega, q, beta]

#: the measurement blocks, in the order of their codes (the rows of the estimator's view of the
#: sensors, adcs.fly.simulation); the sun sensors take the magnetometer's unit-vector rows
SENSOR_NAMES = ("gyro", "magnetometer", "sun_sensors", "star_tracker")
SENSOR_GYRO, SENSOR_MAGNETOMETER, SENSOR_SUN, SENSOR_STAR_TRACKER = range(len(SENSOR_NAMES))
MAX_ROWS = 3 * len(SENSOR_NAMES)


@njit(cache=True)
def workspace():
    """Scratch arrays of one member's filter: (x, P, A, Phi, tmp (12, 9), r, H, R_diag, S, PHt, K,
    step (the propagation's step transition), rk4 (5, 7), q_tmp (2, 4), C (3, 3))."""
    return (
        np.zeros(N_NOMINAL), np.zeros((N_ERROR, N_ERROR)), np.zeros((N_ERROR, N_ERROR)), np.zeros((N_ERROR, N_ERROR)),
        np.zeros((MAX_ROWS, N_ERROR)), np.zeros(MAX_ROWS), np.zeros((MAX_ROWS, N_ERROR)), np.zeros(MAX_ROWS),
        np.zeros((MAX_ROWS, MAX_ROWS)), np.zeros((N_ERROR, MAX_ROWS)), np.zeros((N_ERROR, MAX_ROWS)),
        np.zeros((N_ERROR, N_ERROR)), np.zeros((5, 7)), np.zeros((2, 4)), np.zeros((3, 3)),
    )


@njit(cache=True, inline="always")
def _model_derivative_into(s, inertia, inertia_inv, h_w, u_b, out):
    """d/dt [omega, q] of the flight software's model at s = [omega, q] (7,)."""
    w0, w1, w2 = s[0], s[1], s[2]
    h0 = inertia[0, 0] * w0 + inertia[0, 1] * w1 + inertia[0, 2] * w2 + h_w[0]
    h1 = inertia[1, 0] * w0 + inertia[1, 1] * w1 + inertia[1, 2] * w2 + h_w[1]
    h2 = inertia[2, 0] * w0 + inertia[2, 1] * w1 + inertia[2, 2] * w2 + h_w[2]
    r0 = u_b[0] - (w1 * h2 - w2 * h1)
    r1 = u_b[1] - (w2 * h0 - w0 * h2)
    r2 = u_b[2] - (w0 * h1 - w1 * h0)
    for i in range(3):
        out[i] = inertia_inv[i, 0] * r0 + inertia_inv[i, 1] * r1 + inertia_inv[i, 2] * r2
    out[3], out[4], out[5], out[6] = quat_derivative(s[3], s[4], s[5], s[6], w0, w1, w2)


@njit(cache=True)
def _step_transition_into(x, dt, inertia, inertia_inv, h_w, A, step):
    """step = 1 + A + A^2 / 2 with A = F dt, F the error dynamics at x (module docstring): its
    [d_omega, d_theta] block (N_DYNAMIC, N_DYNAMIC) only, the rest of step is not written."""
    w0, w1, w2 = x[0], x[1], x[2]
    hb0 = inertia[0, 0] * w0 + inertia[0, 1] * w1 + inertia[0, 2] * w2 + h_w[0]
    hb1 = inertia[1, 0] * w0 + inertia[1, 1] * w1 + inertia[1, 2] * w2 + h_w[1]
    hb2 = inertia[2, 0] * w0 + inertia[2, 1] * w1 + inertia[2, 2] * w2 + h_w[2]
    # M = (I omega + h_w)^x - omega^x I (held in step[0:3, 0:3]), then F_ww = I^-1 M
    for j in range(3):
        i0, i1, i2 = inertia[0, j], inertia[1, j], inertia[2, j]
        step[0, j] = -(w1 * i2 - w2 * i1)
        step[1, j] = -(w2 * i0 - w0 * i2)
        step[2, j] = -(w0 * i1 - w1 * i0)
    step[0, 1] += -hb2
    step[0, 2] += hb1
    step[1, 0] += hb2
    step[1, 2] += -hb0
    step[2, 0] += -hb1
    step[2, 1] += hb0
    A[:, :] = 0.0
    for i in range(3):
        for j in range(3):
            A[i, j] = dt * (inertia_inv[i, 0] * step[0, j] + inertia_inv[i, 1] * step[1, j] + inertia_inv[i, 2] * step[2, j])
        A[3 + i, i] = dt
    A[3, 4], A[3, 5] = dt * w2, -dt * w1
    A[4, 3], A[4, 5] = -dt * w2, dt * w0
    A[5, 3], A[5, 4] = dt * w1, -dt * w0
    for i in range(N_DYNAMIC):  # the bias block of step is the identity (block structure, module docstring)
        for j in range(N_DYNAMIC):
            acc = 0.0
            for m in range(3 * (j // 3), 3 * (i // 3 + 1)):  # A is lower block triangular
                acc += A[i, m] * A[m, j]
            step[i, j] = A[i, j] + 0.5 * acc
        step[i, i] += 1.0


@njit(cache=True, inline="always")
def _dynamic_product_into(step, Phi, tmp):
    """Phi <- step Phi on the [d_omega, d_theta] block: both are diag(block, 1) with a lower block
    triangular block (module docstring), so the bias block stays the identity and the rest is zeros."""
    for i in range(N_DYNAMIC):
        for j in range(N_DYNAMIC):
            acc = 0.0
            for m in range(3 * (j // 3), 3 * (i // 3 + 1)):  # both lower block triangular
                acc += step[i, m] * Phi[m, j]
            tmp[i, j] = acc
    for i in range(N_DYNAMIC):
        for j in range(N_DYNAMIC):
            Phi[i, j] = tmp[i, j]


@njit(cache=True, inline="always")
def _propagation_congruence_into(Phi, P, tmp):
    """P <- Phi P Phi^T, written symmetric, for Phi = diag(block, 1) (module docstring); the
    products over Phi's zeros are left out, which leaves every sum term for term as the full
    product's (0.0 + x where only the 1 contributes). tmp: (>= 9, 9) scratch."""
    for i in range(N_ERROR):
        for j in range(N_ERROR):
            if i < N_DYNAMIC:
                acc = 0.0
                for m in range(3 * (i // 3 + 1)):  # Phi's block is lower block triangular
                    acc += Phi[i, m] * P[m, j]
                tmp[i, j] = acc
            else:
                tmp[i, j] = 0.0 + P[i, j]
    for i in range(N_ERROR):
        for j in range(i, N_ERROR):
            if j < N_DYNAMIC:
                acc = 0.0
                for m in range(3 * (j // 3 + 1)):
                    acc += tmp[i, m] * Phi[j, m]
            else:
                acc = 0.0 + tmp[i, j]
            P[i, j] = acc
            P[j, i] = acc


@njit(cache=True)
def propagate_into(x, P, period_s, n_steps, inertia, inertia_inv, h_w, u_steps, sigma_tau, sigma_theta, sigma_beta,
                   A, Phi, step, tmp, rk4):
    """Advance the nominal state x and the covariance P over one control period: n_steps RK4
    steps of the model, Phi the product of the steps' transitions (each a second-order series
    with F at the step's midpoint, so the product is second-order accurate in the step), P <- Phi P Phi^T + Q (module docstring). A, Phi, step: (9, 9) scratch,
    tmp (>= 9, 9), rk4 (5, 7). u_steps (n_steps, 3): the body torque the model applies in each step."""
    dt = period_s / n_steps
    k1, k2, k3, k4, s = rk4[0], rk4[1], rk4[2], rk4[3], rk4[4]
    Phi[:, :] = 0.0
    for i in range(N_ERROR):
        Phi[i, i] = 1.0
    for step_index in range(n_steps):
        u_b = u_steps[step_index]
        for j in range(7):
            s[j] = x[j]
        _model_derivative_into(s, inertia, inertia_inv, h_w, u_b, k1)
        for j in range(7):
            s[j] = x[j] + 0.5 * dt * k1[j]
        _step_transition_into(s, dt, inertia, inertia_inv, h_w, A, step)  # F at the step's midpoint
        _dynamic_product_into(step, Phi, tmp)  # Phi <- step Phi
        _model_derivative_into(s, inertia, inertia_inv, h_w, u_b, k2)
        for j in range(7):
            s[j] = x[j] + 0.5 * dt * k2[j]
        _model_derivative_into(s, inertia, inertia_inv, h_w, u_b, k3)
        for j in range(7):
            s[j] = x[j] + dt * k3[j]
        _model_derivative_into(s, inertia, inertia_inv, h_w, u_b, k4)
        for j in range(7):
            x[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
        n = math.sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5] + x[6] * x[6])
        for j in range(3, 7):
            x[j] /= n
    _propagation_congruence_into(Phi, P, tmp)  # P <- Phi P Phi^T + Q
    t2 = period_s * period_s
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for m in range(3):
                acc += inertia_inv[i, m] * sigma_tau[m] * sigma_tau[m] * inertia_inv[j, m]
            P[i, j] += t2 * acc
        P[3 + i, 3 + i] += sigma_theta * sigma_theta
        P[6 + i, 6 + i] += sigma_beta * sigma_beta


@njit(cache=True)
def measurement_rows_into(sensor, x, C_bi, z, ref_i, q_tmp, r, H, row):
    """Write the residual and H rows row..row+2 of one sensor's block at the estimate x
    (module docstring); C_bi = C(q_est). z: that sensor's measurement (4,), ref_i its
    inertial reference unit vector (3,)."""
    for i in range(3):
        for j in range(N_ERROR):
            H[row + i, j] = 0.0
    if sensor == SENSOR_GYRO:
        for i in range(3):
            r[row + i] = z[i] - (x[i] + x[7 + i])
            H[row + i, i] = 1.0
            H[row + i, 6 + i] = 1.0
    elif sensor == SENSOR_STAR_TRACKER:
        q_inv = q_tmp[0]
        dq = q_tmp[1]
        q_inv[0], q_inv[1], q_inv[2], q_inv[3] = -x[3], -x[4], -x[5], x[6]
        quat_multiply_into(z, q_inv, dq)
        sign = 1.0 if dq[3] >= 0.0 else -1.0
        for i in range(3):
            r[row + i] = 2.0 * sign * dq[i]
            H[row + i, 3 + i] = 1.0
    else:  # a direction: magnetometer or sun
        h0 = C_bi[0, 0] * ref_i[0] + C_bi[0, 1] * ref_i[1] + C_bi[0, 2] * ref_i[2]
        h1 = C_bi[1, 0] * ref_i[0] + C_bi[1, 1] * ref_i[1] + C_bi[1, 2] * ref_i[2]
        h2 = C_bi[2, 0] * ref_i[0] + C_bi[2, 1] * ref_i[1] + C_bi[2, 2] * ref_i[2]
        r[row], r[row + 1], r[row + 2] = z[0] - h0, z[1] - h1, z[2] - h2
        # H_theta = h^x
        H[row, 4], H[row, 5] = -h2, h1
        H[row + 1, 3], H[row + 1, 5] = h2, -h0
        H[row + 2, 3], H[row + 2, 4] = -h1, h0


@njit(cache=True)
def cholesky_solve_into(S, B, m, n):
    """Solve S X = B in place (S: m x m symmetric positive definite, overwritten by its
    Cholesky factor; B: m x n, overwritten by X). Returns False if S is not positive definite."""
    for j in range(m):
        d = S[j, j]
        for k in range(j):
            d -= S[j, k] * S[j, k]
        if not d > 0.0:
            return False
        d = math.sqrt(d)
        S[j, j] = d
        for i in range(j + 1, m):
            acc = S[i, j]
            for k in range(j):
                acc -= S[i, k] * S[j, k]
            S[i, j] = acc / d
    for c in range(n):
        for i in range(m):  # L y = b
            acc = B[i, c]
            for k in range(i):
                acc -= S[i, k] * B[k, c]
            B[i, c] = acc / S[i, i]
        for i in range(m - 1, -1, -1):  # L^T x = y
            acc = B[i, c]
            for k in range(i + 1, m):
                acc -= S[k, i] * B[k, c]
            B[i, c] = acc / S[i, i]
    return True


@njit(cache=True)
def kalman_update_into(x, P, r, H, R_diag, m, S, PHt, K, tmp, q_tmp):
    """One EKF update with the first m rows of (r, H, R_diag), then the reset of x (module
    docstring). Returns False (and changes nothing) if the innovation covariance is singular."""
    for i in range(N_ERROR):
        for c in range(m):
            acc = 0.0
            for j in range(N_ERROR):
                acc += P[i, j] * H[c, j]
            PHt[i, c] = acc
    for a in range(m):
        for c in range(m):
            acc = 0.0
            for j in range(N_ERROR):
                acc += H[a, j] * PHt[j, c]
            S[a, c] = acc
        S[a, a] += R_diag[a]
    # K^T = S^-1 (P H^T)^T: solve into K's transpose stored in tmp rows (m x 9)
    for a in range(m):
        for i in range(N_ERROR):
            tmp[a, i] = PHt[i, a]
    if not cholesky_solve_into(S, tmp, m, N_ERROR):
        return False
    for i in range(N_ERROR):
        for a in range(m):
            K[i, a] = tmp[a, i]
    # P <- P - K (P H^T)^T = P - K S K^T: the upper triangle, mirrored
    for i in range(N_ERROR):
        for j in range(i, N_ERROR):
            acc = 0.0
            for a in range(m):
                acc += K[i, a] * PHt[j, a]
            P[i, j] -= acc
            if j != i:
                P[j, i] = P[i, j]
    # dx = K r and the reset
    dq = q_tmp[0]
    q_new = q_tmp[1]
    for i in range(N_ERROR):
        acc = 0.0
        for a in range(m):
            acc += K[i, a] * r[a]
        tmp[0, i] = acc
    for i in range(3):
        x[i] += tmp[0, i]
        x[7 + i] += tmp[0, 6 + i]
    scale = 1.0 / math.sqrt(1.0 + 0.25 * (tmp[0, 3] ** 2 + tmp[0, 4] ** 2 + tmp[0, 5] ** 2))
    dq[0], dq[1], dq[2], dq[3] = 0.5 * tmp[0, 3] * scale, 0.5 * tmp[0, 4] * scale, 0.5 * tmp[0, 5] * scale, scale
    quat_multiply_into(dq, x[3:7], q_new)
    n = math.sqrt(q_new[0] ** 2 + q_new[1] ** 2 + q_new[2] ** 2 + q_new[3] ** 2)
    for i in range(4):
        x[3 + i] = q_new[i] / n
    return True
