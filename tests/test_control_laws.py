"""Tests of the control stage (adcs.fsw.control) and of what its gains do (reference section 7).

The numba kernel control_into is checked against a numpy evaluation of

    q_bt = q_bi (x) q_ti^-1 (eta >= 0),  w_err = omega_b - C(q_bt) omega_t_t,
    u_b = -(K_w w_err + K_e e_bt + K_i p),  p <- clamp(p + T e_bt),  tau_cmd = W u_b,

written out here from the conventions (adcs/core/attitude.py docstring), and against physics: the
rate error is the body's rate relative to the target frame (the error quaternion's kinematics),
and integral action removes a constant disturbance torque that a PD leaves as a standing error
e = K_e^-1 d.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import linalg

from adcs.core.loader import ConfigError, load_model
from adcs.dynamics import make_rigid_body_wheels
from adcs.fsw.control import (
    CONTROLLER_FEEDBACK,
    CONTROLLER_OPEN_LOOP,
    ControllerParams,
    control_into,
    controller_from_config,
)
from adcs.fsw.design import design_pd, design_pid
from adcs.scenario.schema import (
    ButterworthControllerSpec,
    LQRControllerSpec,
    OpenLoopSpec,
    PDControllerSpec,
    PIDControllerSpec,
    Scenario,
)

# CanX-4&5 scenario inertia (scenarios/canx45_slew90.yaml), three orthogonal wheels at 25 rad/s
INERTIA = np.array([[0.0470, 0.0012, -0.0008], [0.0012, 0.0520, 0.0015], [-0.0008, 0.0015, 0.0430]])
H_BIAS = np.full(3, 5.16e-5 * 25.0)
T = 1.0


# --- conventions written out independently ---------------------------------------------------


def cross(a):
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def product(p, q):
    """p (x) q = [p_eta q_e + q_eta p_e - p_e x q_e ; p_eta q_eta - p_e . q_e]."""
    return np.concatenate([p[3] * q[:3] + q[3] * p[:3] - np.cross(p[:3], q[:3]), [p[3] * q[3] - p[:3] @ q[:3]]])


def dcm(q):
    """C(q) = (eta^2 - e.e) 1 + 2 e e^T - 2 eta e^x."""
    e, eta = q[:3], q[3]
    return (eta**2 - e @ e) * np.eye(3) + 2.0 * np.outer(e, e) - 2.0 * eta * cross(e)


def conj(q):
    return np.concatenate([-q[:3], q[3:]])


def error_quaternion(q_bi, q_ti):
    q = product(q_bi, conj(q_ti))
    return q if q[3] >= 0 else -q


def quat_dot(q, w):
    """dq/dt = 1/2 [(e^x + eta 1) w ; -e . w]."""
    e, eta = q[:3], q[3]
    return 0.5 * np.concatenate([(cross(e) + eta * np.eye(3)) @ w, [-(e @ w)]])


def random_quaternion(rng):
    q = rng.standard_normal(4)
    return q / np.linalg.norm(q)


def feedback_params(k_w, k_e, k_i, limit, wheel_axes, *, members=2, frame_s=T, shortest_error=True):
    """ControllerParams for ``members`` members; member 0 gets other gains so that a kernel that
    reads the wrong member is caught."""
    def stack(a):
        a = np.asarray(a, float)
        return np.array(np.stack([2.0 * a + 1.0] + [a] * (members - 1)), order="C")

    n_w = wheel_axes.shape[0]
    return ControllerParams(
        kind=CONTROLLER_FEEDBACK, frame_s=float(frame_s), shortest_error=shortest_error,
        k_w=stack(k_w), k_e=stack(k_e), k_i=stack(k_i), integral_limit_s=stack(limit),
        wheel_from_body=stack(-np.linalg.pinv(wheel_axes.T)),
        command_times=np.array([0.0]), command_torque=np.zeros((members, 1, n_w)),
    )


def run_kernel(params, b, q_bi, omega_b, q_ti, omega_t_t, wheel_axes, integral, t_s=0.0, index=-1):
    q_bt, u_b, tau = np.zeros(4), np.zeros(3), np.zeros(wheel_axes.shape[0])
    index = control_into(params, b, t_s, index, np.array(q_bi, float), np.array(omega_b, float), np.array(q_ti, float),
                         np.array(omega_t_t, float), wheel_axes, integral, q_bt, u_b, tau)
    return q_bt, u_b, tau, index


PYRAMID = np.array([[1.0, 1.0, 1.0], [1.0, -1.0, 1.0], [-1.0, 1.0, 1.0], [-1.0, -1.0, 1.0]]) / np.sqrt(3.0)


# --- the kernel against numpy ----------------------------------------------------------------


def test_test_conventions_compose_like_matrices():
    rng = np.random.default_rng(0)
    p, q = random_quaternion(rng), random_quaternion(rng)
    np.testing.assert_allclose(dcm(product(p, q)), dcm(p) @ dcm(q), atol=1e-14)
    np.testing.assert_allclose(dcm(error_quaternion(p, q)), dcm(p) @ dcm(q).T, atol=1e-14)


@pytest.mark.parametrize("seed", range(12))
def test_kernel_matches_numpy_with_full_gains_feed_forward_and_integral(seed):
    rng = np.random.default_rng(seed)
    k_w, k_e, k_i = (rng.normal(0, s, (3, 3)) for s in (1e-2, 3e-3, 4e-4))
    limit = np.where(rng.random(3) < 0.5, np.inf, rng.uniform(0.01, 0.5, 3))
    params = feedback_params(k_w, k_e, k_i, limit, PYRAMID, frame_s=0.5)
    q_bi, q_ti = random_quaternion(rng), random_quaternion(rng)
    omega_b, omega_t_t = rng.normal(0, 0.05, 3), rng.normal(0, 0.05, 3)
    p = rng.uniform(-0.4, 0.4, 3)
    integral = p.copy()

    q_bt, u_b, tau, index = run_kernel(params, 1, q_bi, omega_b, q_ti, omega_t_t, PYRAMID, integral)

    q_expected = error_quaternion(q_bi, q_ti)
    w_err = omega_b - dcm(q_expected) @ omega_t_t
    u_expected = -(k_w @ w_err + k_e @ q_expected[:3] + k_i @ p)
    np.testing.assert_allclose(q_bt, q_expected, atol=1e-15)
    np.testing.assert_allclose(u_b, u_expected, rtol=1e-12, atol=1e-17)
    np.testing.assert_allclose(integral, np.clip(p + 0.5 * q_expected[:3], -limit, limit), rtol=1e-14, atol=1e-17)
    np.testing.assert_allclose(tau, -np.linalg.pinv(PYRAMID.T) @ u_expected, rtol=1e-12, atol=1e-17)
    np.testing.assert_allclose(-PYRAMID.T @ tau, u_b, rtol=1e-12, atol=1e-17)  # the body feels u_b
    assert index == -1  # feedback leaves the open-loop index alone


def test_rate_error_is_the_rate_of_the_body_relative_to_the_target():
    """d q_bt/dt of the propagated attitudes equals the kinematics of q_bt driven by w_err:
    w_err = omega_b - C_bt omega_t_t is the body's rate relative to the target, in body axes."""
    rng = np.random.default_rng(3)
    q_bi, q_ti = random_quaternion(rng), random_quaternion(rng)
    omega_b, omega_t_t = rng.normal(0, 0.1, 3), rng.normal(0, 0.1, 3)
    params = feedback_params(np.eye(3), np.zeros((3, 3)), np.zeros((3, 3)), np.full(3, np.inf), np.eye(3))
    q_bt, u_b, _, _ = run_kernel(params, 1, q_bi, omega_b, q_ti, omega_t_t, np.eye(3), np.zeros(3))
    w_err = -u_b  # K_w = 1, K_e = K_i = 0

    h = 1e-5

    def step(q, w, dt):
        q = q + dt * quat_dot(q, w)
        return q / np.linalg.norm(q)

    q_plus = error_quaternion(step(q_bi, omega_b, h), step(q_ti, omega_t_t, h))
    q_minus = error_quaternion(step(q_bi, omega_b, -h), step(q_ti, omega_t_t, -h))
    np.testing.assert_allclose((q_plus - q_minus) / (2 * h), quat_dot(q_bt, w_err), atol=1e-9)
    # negative control: without the feed-forward the rate error is not the relative rate
    _, u_no_ff, _, _ = run_kernel(params, 1, q_bi, omega_b, q_ti, np.zeros(3), np.eye(3), np.zeros(3))
    assert np.abs(quat_dot(q_bt, -u_no_ff) - (q_plus - q_minus) / (2 * h)).max() > 1e-3


def test_body_fixed_in_a_rotating_target_frame_gets_no_rate_torque():
    """A body at a constant offset from a rotating target turns with it: omega_b = C_bt omega_t_t."""
    rng = np.random.default_rng(5)
    q_ti, q_offset = random_quaternion(rng), random_quaternion(rng)
    q_offset *= np.sign(q_offset[3])
    q_bi = product(q_offset, q_ti)  # q_bt = q_offset
    omega_t_t = rng.normal(0, 0.1, 3)
    omega_b = dcm(q_offset) @ omega_t_t
    params = feedback_params(rng.normal(0, 1e-2, (3, 3)), np.zeros((3, 3)), np.zeros((3, 3)), np.full(3, np.inf), np.eye(3))
    q_bt, u_b, _, _ = run_kernel(params, 1, q_bi, omega_b, q_ti, omega_t_t, np.eye(3), np.zeros(3))
    np.testing.assert_allclose(q_bt, q_offset, atol=1e-14)
    np.testing.assert_allclose(u_b, 0.0, atol=1e-16)


def test_integral_is_clamped_per_axis_and_unlimited_by_default():
    params = feedback_params(np.zeros((3, 3)), np.zeros((3, 3)), np.eye(3), [0.1, np.inf, 0.1], np.eye(3))
    q_bi = np.array([0.3, -0.2, 0.1, 0.0])
    q_bi[3] = np.sqrt(1 - q_bi[:3] @ q_bi[:3])
    integral = np.zeros(3)
    for k in range(20):
        _, u_b, _, _ = run_kernel(params, 1, q_bi, np.zeros(3), [0, 0, 0, 1.0], np.zeros(3), np.eye(3), integral)
    np.testing.assert_allclose(integral, [0.1, -0.2 * 20 * T, 0.1], rtol=1e-12)
    np.testing.assert_allclose(u_b, -np.array([0.1, -0.2 * 19 * T, 0.1]), rtol=1e-12)  # u uses p before the update


def test_open_loop_is_unchanged():
    """Scheduled commands held from their time on, zero before the first; u_b = -A tau; p untouched."""
    n_w = PYRAMID.shape[0]
    torque = np.array([[1e-3, -2e-3, 0.5e-3, 0.0], [0.0, 1e-3, 1e-3, -1e-3]])
    params = ControllerParams(
        kind=CONTROLLER_OPEN_LOOP, frame_s=T, shortest_error=True, k_w=np.ones((1, 3, 3)), k_e=np.ones((1, 3, 3)), k_i=np.ones((1, 3, 3)),
        integral_limit_s=np.full((1, 3), np.inf), wheel_from_body=np.zeros((1, n_w, 3)),
        command_times=np.array([2.0, 5.0]), command_torque=np.array(torque[None], order="C"),
    )
    integral = np.array([0.1, 0.2, 0.3])
    index = -1
    for t_s, row in ((0.0, None), (1.9, None), (2.0, 0), (4.5, 0), (5.0, 1), (9.0, 1)):
        q_bt, u_b, tau, index = run_kernel(params, 0, [0, 0, 0.6, 0.8], [0.01, 0, 0], [0, 0, 0, 1.0], [0.1, 0, 0],
                                           PYRAMID, integral, t_s=t_s, index=index)
        expected = np.zeros(n_w) if row is None else torque[row]
        np.testing.assert_array_equal(tau, expected)
        np.testing.assert_allclose(u_b, -PYRAMID.T @ expected, atol=1e-18)
        np.testing.assert_allclose(q_bt, [0, 0, 0.6, 0.8], atol=1e-15)
    np.testing.assert_array_equal(integral, [0.1, 0.2, 0.3])


# --- integral action against a constant disturbance ------------------------------------------

D_N_M = 2e-5  # constant disturbance torque (of the order of the orbit's environment torques)


def axis_response(inertia, gains, disturbance, steps=600):
    """Linear discrete axis plant x = [w; phi] (exact ZOH: Ad = [[1, 0], [T/2, 1]],
    Bd = [T/I, T^2/(4I)]), torque u + d held over each period, u = -(Kd w + Kp phi + Ki p),
    p_{k+1} = p_k + T phi_k. Returns the phi and p histories."""
    ad = np.array([[1.0, 0.0], [T / 2, 1.0]])
    bd = np.array([T / inertia, T**2 / (4 * inertia)])
    kd, kp, ki = gains
    x, p = np.array([0.0, 0.05]), 0.0
    phi, integral = [], []
    for _ in range(steps):
        u = -(kd * x[0] + kp * x[1] + ki * p)
        p += T * x[1]
        x = ad @ x + bd * (u + disturbance)
        phi.append(x[1])
        integral.append(p)
    return np.array(phi), np.array(integral)


def test_pid_removes_a_constant_disturbance_that_pd_leaves_as_d_over_kp():
    pd = design_pd(INERTIA, settling_time_s=30.0, overshoot_pct=5.0, period_s=T, axis_spread=0.05)
    pid = design_pid(INERTIA, settling_time_s=30.0, overshoot_pct=5.0, period_s=T, axis_spread=0.05, integral_pole_factor=1.0)
    for j in range(3):
        kd, kp = pd.k_w_n_m_s[j, j], pd.k_e_n_m[j, j]
        phi_pd, _ = axis_response(INERTIA[j, j], (kd, kp, 0.0), D_N_M)
        assert phi_pd[-1] == pytest.approx(D_N_M / kp, rel=1e-9)  # standing error d / Kp
        gains = (pid.k_w_n_m_s[j, j], pid.k_e_n_m[j, j], pid.k_i_n_m_per_s[j, j])
        phi_pid, p = axis_response(INERTIA[j, j], gains, D_N_M)
        assert abs(phi_pid[-1]) < 1e-9 * D_N_M / kp
        assert p[-1] == pytest.approx(D_N_M / gains[2], rel=1e-9)  # the integral carries the disturbance
        # negative control: the same PID gains without the integral state keep an error
        phi_no_i, _ = axis_response(INERTIA[j, j], (*gains[:2], 0.0), D_N_M)
        assert abs(phi_no_i[-1]) > 0.1 * D_N_M / kp


def fly_rigid_body(params, disturbance_b, duration_s, q0, substeps=10):
    """Rigid body without wheels, I dw/dt = u_b + d - w x I w, dq/dt = quat_dot, RK4 with u_b
    from control_into held over each control period; target fixed at identity."""
    inv_i = linalg.inv(INERTIA)
    x = np.concatenate([np.zeros(3), q0])
    integral = np.zeros(3)
    q_ti, zero = np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(3)

    def f(x, torque):
        w, q = x[:3], x[3:]
        return np.concatenate([inv_i @ (torque - np.cross(w, INERTIA @ w)), quat_dot(q, w)])

    h = T / substeps
    for _ in range(int(duration_s / T)):
        q_bt, u_b, _, _ = run_kernel(params, 1, x[3:], x[:3], q_ti, zero, np.eye(3), integral)
        torque = u_b + disturbance_b
        for _ in range(substeps):
            k1 = f(x, torque)
            k2 = f(x + h / 2 * k1, torque)
            k3 = f(x + h / 2 * k2, torque)
            k4 = f(x + h * k3, torque)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            x[3:] /= np.linalg.norm(x[3:])
    return q_bt, x


def test_kernel_in_the_loop_pid_nulls_a_constant_disturbance_pd_holds_ke_inverse_d():
    """Full inertia, nonlinear rigid body: at rest PD balances d with K_e e = d; PID reaches e = 0."""
    d = np.array([2e-5, -1e-5, 1.5e-5])
    q0 = np.array([0.05, -0.03, 0.02, 0.0])
    q0[3] = np.sqrt(1 - q0[:3] @ q0[:3])
    common = dict(settling_time_s=30.0, overshoot_pct=5.0, period_s=T, axis_spread=0.05, wheel_bias_momentum_b=H_BIAS)
    pd, pid = design_pd(INERTIA, **common), design_pid(INERTIA, integral_pole_factor=1.0, **common)
    inf = np.full(3, np.inf)
    q_pd, _ = fly_rigid_body(feedback_params(pd.k_w_n_m_s, pd.k_e_n_m, pd.k_i_n_m_per_s, inf, np.eye(3)), d, 400.0, q0)
    np.testing.assert_allclose(q_pd[:3], linalg.solve(pd.k_e_n_m, d), rtol=1e-6)
    q_pid, x = fly_rigid_body(feedback_params(pid.k_w_n_m_s, pid.k_e_n_m, pid.k_i_n_m_per_s, inf, np.eye(3)), d, 400.0, q0)
    assert np.abs(q_pid[:3]).max() < 1e-4 * np.abs(q_pd[:3]).max()
    assert np.abs(x[:3]).max() < 1e-9


# --- from the scenario's controller spec -----------------------------------------------------


@pytest.fixture(scope="module")
def plant():
    return make_rigid_body_wheels(INERTIA, np.eye(3), np.full(3, 5.16e-5), np.full(3, 1e-7))


@pytest.mark.parametrize(
    "spec",
    [
        PDControllerSpec(type="pd", settling_time_s=30.0, overshoot_pct=5.0),
        PIDControllerSpec(type="pid", settling_time_s=120.0, overshoot_pct=5.0, integral_limit_s=20.0),
        LQRControllerSpec(type="lqr"),
        ButterworthControllerSpec(type="butterworth", settling_time_s=30.0, overshoot_pct=5.0),
    ],
    ids=lambda s: s.type,
)
def test_controller_from_config_carries_the_design_gains(plant, spec, tmp_path):
    params, design = controller_from_config(spec, plant, H_BIAS, 0.5, tmp_path, 3)
    assert params.kind == CONTROLLER_FEEDBACK and params.frame_s == 0.5
    assert design.method == spec.type and design.period_s == 0.5 and design.stable
    for name, k in (("k_w", design.k_w_n_m_s), ("k_e", design.k_e_n_m), ("k_i", design.k_i_n_m_per_s)):
        assert getattr(params, name).shape == (3, 3, 3)
        np.testing.assert_array_equal(getattr(params, name), np.broadcast_to(k, (3, 3, 3)))
    diagonal = spec.type in ("pd", "pid")
    off = design.k_e_n_m - np.diag(np.diag(design.k_e_n_m))
    assert (np.abs(off).max() == 0.0) == diagonal
    assert np.any(design.k_i_n_m_per_s) == (spec.type == "pid")
    np.testing.assert_array_equal(params.integral_limit_s, 20.0 if spec.type == "pid" else np.inf)
    np.testing.assert_allclose(params.wheel_from_body[0], -np.eye(3), atol=1e-15)
    np.testing.assert_allclose(design.wheel_bias_momentum_b, H_BIAS)


def test_controller_from_config_open_loop(plant, tmp_path):
    spec = OpenLoopSpec(type="open_loop", wheel_torque_commands=[{"time_s": 1.0, "wheel_torque_mn_m": [1.0, -2.0, 0.5]}])
    params, design = controller_from_config(spec, plant, H_BIAS, 1.0, tmp_path, 2)
    assert design is None and params.kind == CONTROLLER_OPEN_LOOP
    np.testing.assert_array_equal(params.command_times, [1.0])
    np.testing.assert_allclose(params.command_torque, [[[1e-3, -2e-3, 0.5e-3]]] * 2)
    np.testing.assert_array_equal(params.k_i, 0.0)


@pytest.mark.parametrize(
    "controller",
    [
        {"type": "pid", "settling_time_s": 120.0, "overshoot_pct": 5.0},
        {"type": "pid", "settling_time_s": 120.0, "overshoot_pct": 5.0, "axis_spread": 0.1, "integral_pole_factor": 0.8,
         "integral_limit_s": 30.0},
        {"type": "lqr"},
        {"type": "lqr", "rate_weight": 1.0, "attitude_to_rate_ratio": 5.0, "weight_nudge": 0.02, "design_for_bias": True},
        {"type": "butterworth", "settling_time_s": 30.0, "overshoot_pct": 5.0},
    ],
)
def test_scenario_accepts_every_controller_type(scenario_variant, controller):
    path = scenario_variant("canx45_slew90.yaml", lambda s: s["flight_software"].update(controller=controller))
    spec = load_model(path, Scenario).flight_software.controller
    assert spec.type == controller["type"]
    assert all(getattr(spec, k) == v for k, v in controller.items())


def test_bundled_scenarios_still_validate(root):
    for name in ("canx45_slew90.yaml", "canx45_disturbed_orbit.yaml"):
        assert load_model(root / "scenarios" / name, Scenario).flight_software.controller.type == "pd"


@pytest.mark.parametrize(
    ("controller", "edit", "field", "message"),
    [
        ({"type": "pid", "settling_time_s": 1.5, "overshoot_pct": 5.0}, None,
         "flight_software.controller.settling_time_s", "two control periods"),
        ({"type": "butterworth", "settling_time_s": 1.0, "overshoot_pct": 5.0}, None,
         "flight_software.controller.settling_time_s", "two control periods"),
        ({"type": "lqr"}, lambda s: s["spacecraft"]["wheels"][2].update(axis_b=[1, 1, 0]), "spacecraft.wheels", "span only 2"),
        ({"type": "pid", "settling_time_s": 120.0, "overshoot_pct": 5.0, "integral_limit_s": 0.0}, None,
         "flight_software.controller.integral_limit_s", "greater than 0"),
        ({"type": "lqr", "rate_weigth": 1.0}, None, "flight_software.controller.rate_weigth", "rate_weight"),
    ],
)
def test_controller_checks(scenario_variant, controller, edit, field, message):
    def change(s):
        s["flight_software"]["controller"] = controller
        if edit:
            edit(s)

    with pytest.raises(ConfigError) as info:
        load_model(scenario_variant("canx45_slew90.yaml", change), Scenario)
    problem = info.value
    assert problem.field == field and message in problem.message, str(problem)


def test_as_computed_error_flips_with_the_target_sign_and_shortest_does_not():
    """The source's error quaternion (no eta >= 0 choice): -q_ti, the same attitude, flips e_bt and
    with it the proportional torque; the shortest error is blind to the target's sign."""
    k_e = np.diag([3e-3, 3.7e-3, 3.4e-3])
    q_bi, q_ti = [0.0, 0.0, np.sin(0.2), np.cos(0.2)], [0.0, 0.0, 0.0, 1.0]
    minus = [-c for c in q_ti]
    for shortest, flips in ((True, False), (False, True)):
        params = feedback_params(np.zeros((3, 3)), k_e, np.zeros((3, 3)), np.full(3, np.inf), PYRAMID, shortest_error=shortest)
        _, u_plus, _, _ = run_kernel(params, 1, q_bi, [0, 0, 0], q_ti, [0, 0, 0], PYRAMID, np.zeros(3))
        _, u_minus, _, _ = run_kernel(params, 1, q_bi, [0, 0, 0], minus, [0, 0, 0], PYRAMID, np.zeros(3))
        np.testing.assert_allclose(u_minus, -u_plus if flips else u_plus, rtol=1e-12)
        assert abs(u_plus[2]) > 1e-4
