"""Flight-level physics: what the torques the kernel records do to the spacecraft it flies.

Each test flies a short scenario through the whole frame loop (adcs.fly.run.run_scenario) and
checks the recorded truth against a closed form (Hughes, *Spacecraft Attitude Dynamics*, ch. 3
and 6; adcs/dynamics.py):

- inertial angular momentum of body + wheels, h_i = C_ib (I_b omega_b + sum_i J_i Omega_i a_i):
      dh_i/dt = C_ib tau_ext_b          (internal wheel torques cancel)
- each wheel's absolute axial momentum:
      d/dt [J_i (a_i . omega_b + Omega_i)] = tau_motor,i - T_c sgn Omega_i - B_i Omega_i
- a PD hold at rest under a constant body torque d: 0 = u + d, u = -K_e e  =>  e = K_e^-1 d;
  with integral action the error goes to zero.

The torque integrals are evaluated here from the recorded attitude and rate with the corrected
trapezoid rule: for f(t) = C_ib(t) tau_b, f' = C_ib (omega_b x tau_b), so over a step h
      int f dt = h/2 (f0 + f1) + h^2/12 (f0' - f1') + O(h^5 f'''').
External torques are held over each RK4 substep from its start (docs/design.md); the disturbance
flights use one substep per frame, so the recorded torque is exactly the one applied.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from adcs.core.attitude import quat_to_matrix
from adcs.fly.run import load_scenario, run_scenario

ROOT = Path(__file__).resolve().parents[1]
J_ROTOR = 5.16e-5  # kg m^2, the bundled wheels (reference section 5)
B_WHEEL = 1.0e-7  # N m s/rad, their viscous damping (scenarios/canx45_slew90.yaml)


def fly(tmp_path: Path, name: str, edit) -> tuple:
    """Fly canx45_slew90.yaml edited by ``edit(data)``, with no requirement; (built, signals)."""
    data = yaml.safe_load((ROOT / "scenarios" / "canx45_slew90.yaml").read_text())
    data["requirements"] = []
    data["targets"] = []
    edit(data)
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return run_scenario(load_scenario(path), path)


def open_loop(rows):
    """An open-loop controller with wheel torque command rows [(time_s, [mN m x3]), ...]."""
    return {"type": "open_loop", "wheel_torque_commands": [{"time_s": t, "wheel_torque_mn_m": list(m)} for t, m in rows]}


def torque_integral_i(signals, tau_b: np.ndarray) -> np.ndarray:
    """int_0^t C_ib tau_b dt at each sample (T, 3), tau_b (T, 3) held from each sample to the next
    (corrected trapezoid, module docstring)."""
    t = signals.t_s
    h = np.diff(t)[:, None]
    c_ib = np.transpose(quat_to_matrix(signals["q_bi"][0]), (0, 2, 1))
    omega_b = signals["omega_b"][0]
    tau = tau_b[:-1]
    f0, f1 = np.einsum("tij,tj->ti", c_ib[:-1], tau), np.einsum("tij,tj->ti", c_ib[1:], tau)
    d0 = np.einsum("tij,tj->ti", c_ib[:-1], np.cross(omega_b[:-1], tau))
    d1 = np.einsum("tij,tj->ti", c_ib[1:], np.cross(omega_b[1:], tau))
    steps = h / 2 * (f0 + f1) + h * h / 12 * (d0 - d1)
    return np.concatenate([np.zeros((1, 3)), np.cumsum(steps, axis=0)])


def momentum_change_i(signals) -> np.ndarray:
    """h_i(t) - h_i(0), (T, 3), from the recorded truth (h_i is derived from it, adcs.fly.run)."""
    h_i = signals["h_i"][0]
    return h_i - h_i[0]


# --- inertial momentum under a known external torque schedule ---------------------------------

SCHEDULE = [(0.0, [0.02, -0.01, 0.015]), (40.0, [-0.03, 0.0, 0.01]), (90.0, [0.0, 0.025, -0.02])]  # mN m


def scheduled_torque_b(t_s: np.ndarray) -> np.ndarray:
    """The SCHEDULE as N m at each time (piecewise constant from each row's time on)."""
    times = np.array([row[0] for row in SCHEDULE])
    torque = np.array([row[1] for row in SCHEDULE]) * 1e-3
    return torque[np.searchsorted(times, t_s, side="right") - 1]


@pytest.fixture(scope="module")
def scheduled_flight(tmp_path_factory):
    """Open-loop wheels spun up and down (internal torques) under the SCHEDULE, tumbling from
    0.3 deg/s to 1.4 deg/s; 150 s of 0.5 s frames, 0.1 s substeps."""
    def edit(d):
        d["flight_software"]["controller"] = open_loop([(0.0, [0.02, -0.01, 0.016]), (60.0, [-0.016, 0.02, 0.0])])
        d["initial"]["rate_deg_s"] = [0.3, -0.2, 0.25]
        d["external_torque"] = [{"time_s": t, "torque_mn_m": m} for t, m in SCHEDULE]
        d["flight_software"]["control_period_s"] = 0.5  # the quadrature's h^4 error below RK4's
    return fly(tmp_path_factory.mktemp("scheduled"), "scheduled", edit)[1]


def test_recorded_external_torque_is_the_schedule(scheduled_flight):
    """ext_torque_b(t) = the scenario's piecewise-constant rows (no environment)."""
    np.testing.assert_array_equal(scheduled_flight["ext_torque_b"][0], scheduled_torque_b(scheduled_flight.t_s))


def test_inertial_momentum_changes_by_the_integral_of_the_scheduled_torque(scheduled_flight):
    """h_i(t) - h_i(0) = int_0^t C_ib tau_sched dt, while the wheels exchange momentum with the
    body (their torques are internal). Agreement to 1e-8 of the change (1e-11 N m s): RK4 at
    0.1 s alone drifts 4e-12 N m s torque-free here (16x less at 0.05 s); the quadrature over
    1 s frames erred 3e-11, over 0.5 s frames 16x less (measured)."""
    expected = torque_integral_i(scheduled_flight, scheduled_torque_b(scheduled_flight.t_s))
    change = momentum_change_i(scheduled_flight)
    assert np.abs(expected[-1]).max() > 1e-3 * 1e-3 * 50  # a few mN m s: the test measures something
    np.testing.assert_allclose(change, expected, rtol=0, atol=1e-8 * np.abs(expected).max())


# --- inertial momentum under each disturbance -------------------------------------------------

DISTURBANCES = ("gravity_gradient", "aero", "srp", "magnetic")


def disturbance_edit(only: str):
    """The disturbed orbit's environment with ``only`` on; one RK4 substep per 1 s frame (the
    recorded torque is the applied one); open-loop wheels at bias, tumbling at 0.5 deg/s."""
    env = yaml.safe_load((ROOT / "scenarios" / "canx45_disturbed_orbit.yaml").read_text())["environment"]

    def edit(d):
        env["disturbances"] = {name: {"enabled": name == only} for name in DISTURBANCES}
        d["environment"] = env
        d["flight_software"]["controller"] = open_loop([(0.0, [0.0, 0.0, 0.0])])
        d["initial"]["rate_deg_s"] = [0.5, -0.3, 0.4]
        d["initial"]["attitude"] = {"axis": [1, 2, 3], "angle_deg": 40}
        d["simulation"].update(duration_s=300.0, step_s=1.0)
    return edit


@pytest.fixture(scope="module")
def rk4_drift(tmp_path_factory) -> float:
    """max |h_i(t) - h_i(0)| of the disturbance flight with every torque off: RK4's own error at
    1 s steps on this tumble (measured 3.9e-12 N m s; 1.9e-13 at 0.5 s, the dt^4 of RK4)."""
    signals = fly(tmp_path_factory.mktemp("free"), "free", disturbance_edit("none"))[1]
    assert not signals["ext_torque_b"][0].any()
    return float(np.abs(momentum_change_i(signals)).max())


@pytest.fixture(scope="module", params=DISTURBANCES)
def disturbed_flight(request, tmp_path_factory):
    name = request.param
    return name, fly(tmp_path_factory.mktemp(name), name, disturbance_edit(name))[1]


def test_inertial_momentum_changes_by_the_integral_of_each_disturbance(disturbed_flight, rk4_drift):
    """h_i(t) - h_i(0) = int_0^t C_ib tau_d dt for each disturbance d alone, tau_d its recorded
    torque (checked against its closed form in tests/environment and tests/test_environment_run),
    held over each 1 s step. Agreement to RK4's accuracy: twice the torque-free flight's drift,
    plus 1e-9 of the change (measured: the error equals that drift, 3.9e-12 N m s, against
    changes of 5e-7 to 4e-6 N m s)."""
    name, signals = disturbed_flight
    tau_b = signals[f"torque_{name}_b"][0]
    np.testing.assert_array_equal(signals["ext_torque_b"][0], tau_b)  # the only external torque
    expected = torque_integral_i(signals, tau_b)
    assert np.abs(expected).max() > 1e4 * rk4_drift  # each acts measurably over 300 s
    tolerance = 2.0 * rk4_drift + 1e-9 * np.abs(expected).max()
    np.testing.assert_allclose(momentum_change_i(signals), expected, rtol=0, atol=tolerance)


# --- the magnetorquers: tau = m x b, and what it does ----------------------------------------

@pytest.fixture(scope="module")
def dumping_flight(tmp_path_factory):
    """Magnetorquers dumping wheel momentum, every disturbance off; 1 s frames of one substep."""
    def edit(d):
        disturbance_edit("none")(d)
        d["spacecraft"]["sensors"] = {"magnetometer": {"preset": "gnb_magnetometer"}}
        d["spacecraft"]["magnetorquers"] = {"max_dipole_a_m2": 0.2}
        d["flight_software"]["magnetorquer_law"] = {"type": "dumping", "gain_per_s": 0.002}
        d["initial"]["wheel_speed_rad_s"] = [60.0, -10.0, 40.0]  # far from the 25 rad/s bias
    return fly(tmp_path_factory.mktemp("dumping"), "dumping", edit)[1]


def test_magnetorquer_torque_is_the_dipole_cross_the_true_field(dumping_flight):
    """torque_mtq_b = m_b x b_b with b_b = C_bi b_i, from the recorded dipole, attitude and field."""
    s = dumping_flight
    b_b = np.einsum("tij,tj->ti", quat_to_matrix(s["q_bi"][0]), s["b_i"][0])
    expected = np.cross(s["dipole_b"][0], b_b)
    assert np.abs(s["dipole_b"][0]).max() > 1e-3
    np.testing.assert_allclose(s["torque_mtq_b"][0], expected, rtol=1e-9, atol=1e-15)
    np.testing.assert_array_equal(s["ext_torque_b"][0], s["torque_mtq_b"][0])


def test_inertial_momentum_changes_by_the_integral_of_the_magnetorquer_torque(dumping_flight, rk4_drift):
    """h_i(t) - h_i(0) = int C_ib (m_b x b_b) dt: the dipole's torque reaches the plant with its
    sign (to RK4's accuracy, as for the disturbances)."""
    expected = torque_integral_i(dumping_flight, dumping_flight["torque_mtq_b"][0])
    assert np.abs(expected).max() > 1e4 * rk4_drift
    tolerance = 2.0 * rk4_drift + 1e-9 * np.abs(expected).max()
    np.testing.assert_allclose(momentum_change_i(dumping_flight), expected, rtol=0, atol=tolerance)


def test_dumping_torque_opposes_the_wheel_momentum_error(dumping_flight):
    """m = k (dh x b) / |b|^2 gives tau = m x b = -k dh_perp (dh = h_wheels - h_bias, dh_perp its
    part perpendicular to b): the torque the wheels would absorb under a held attitude removes
    the momentum error. The law reads the magnetometer, the torque is from the true field, so
    the two agree to the magnetometer's error (a few %)."""
    s = dumping_flight
    dh_b = J_ROTOR * (s["wheel_speed"][0] - 25.0)
    b_hat = s["b_b"][0] / np.linalg.norm(s["b_b"][0], axis=1, keepdims=True)
    dh_perp = dh_b - np.einsum("ti,ti->t", dh_b, b_hat)[:, None] * b_hat
    read = s["mag_valid"][0] > 0
    tau = s["torque_mtq_b"][0][read]
    expected = -0.002 * dh_perp[read]
    assert read.mean() > 0.5 and np.linalg.norm(expected, axis=1).min() > 1e-7
    np.testing.assert_allclose(tau, expected, rtol=0, atol=0.1 * np.abs(expected).max())
    assert np.all(np.einsum("ti,ti->t", tau, dh_perp[read]) < 0)


# --- the wheels follow their motor torques ----------------------------------------------------

WHEEL_ROWS = [(0.0, [0.05, 0.03, 0.04]), (20.0, [-0.03, 0.05, 0.0]), (45.0, [0.0, -0.02, -0.04])]  # mN m: 13-61 rad/s, clear of the drop-outs below 10


@pytest.fixture(scope="module")
def wheel_flight(tmp_path_factory):
    """Open-loop commands to wheels without a torque-loop lag (delivered at once), friction
    compensated, no external torque; 80 s of 1 s frames, 0.1 s substeps."""
    def edit(d):
        d["flight_software"]["controller"] = open_loop(WHEEL_ROWS)
        for wheel in d["spacecraft"]["wheels"]:
            wheel["torque_loop_settling_s"] = None
        d["initial"]["rate_deg_s"] = [0.2, 0.1, -0.3]
        d["simulation"]["duration_s"] = 80.0
    return fly(tmp_path_factory.mktemp("wheels"), "wheels", edit)[1]


def axial_momentum(signals) -> np.ndarray:
    """J_i (a_i . omega_b + Omega_i), (T, W), axes = body axes."""
    return J_ROTOR * (signals["omega_b"][0] + signals["wheel_speed"][0])


def test_wheel_axial_momentum_integrates_the_delivered_motor_torque(wheel_flight):
    """J (a . omega + Omega)(t) - (0) = int (tau_motor - B Omega) dt: tau_motor the recorded frame
    mean over 1 s frames, B Omega by the trapezoid rule."""
    s = wheel_flight
    t, speed = s.t_s, s["wheel_speed"][0]
    motor = s["wheel_torque_motor"][0]
    friction = B_WHEEL * np.diff(t)[:, None] * (speed[1:] + speed[:-1]) / 2
    expected = np.concatenate([np.zeros((1, 3)), np.cumsum(motor[:-1] * np.diff(t)[:, None] - friction, axis=0)])
    change = axial_momentum(s) - axial_momentum(s)[0]
    assert np.abs(change[-1]).min() > 1e-3 * 1e-3  # each wheel moved by a few mN m s
    np.testing.assert_allclose(change, expected, rtol=0, atol=1e-9 * 1e-3 * t[-1])


def test_wheel_axial_momentum_integrates_the_commanded_torque(wheel_flight):
    """With the command delivered at once and friction compensated, the net rotor torque is the
    command: J (a . omega + Omega)(t) - (0) = int tau_cmd dt, tau_cmd the scenario's rows. The
    compensation B Omega is held over each 0.1 s substep against a continuous B Omega: it lags
    by B |dOmega/dt| dt / 2 at most, |dOmega/dt| <= |tau_cmd| / J + |domega/dt|."""
    s = wheel_flight
    times = np.array([row[0] for row in WHEEL_ROWS])
    commands = np.array([row[1] for row in WHEEL_ROWS]) * 1e-3
    tau_cmd = commands[np.searchsorted(times, s.t_s, side="right") - 1]
    np.testing.assert_array_equal(s["wheel_torque_cmd"][0], tau_cmd)
    expected = np.concatenate([np.zeros((1, 3)), np.cumsum(tau_cmd[:-1] * np.diff(s.t_s)[:, None], axis=0)])
    rate_bound = np.abs(commands).max() / J_ROTOR * 1.1  # rad/s^2; the body's rate changes 1000x slower
    lag_bound = B_WHEEL * rate_bound * 0.1 / 2 * s.t_s[:, None]
    change = axial_momentum(s) - axial_momentum(s)[0]
    assert np.all(np.abs(change - expected) <= lag_bound + 1e-15), np.abs(change - expected).max()


# --- a closed-loop hold under a constant disturbance -----------------------------------------

D_N_M = np.array([1.0e-5, 0.6e-5, 0.8e-5])  # constant body torque (positive: the wheels spin up, away from drop-outs)


def hold_edit(controller: str, duration_s: float):
    """Hold the initial attitude with the bundled design (truth estimator, ideal wheels) under
    the constant body torque D_N_M, from a 2 deg offset."""
    def edit(d):
        d["flight_software"]["controller"]["type"] = controller
        d["initial"]["attitude"] = {"axis": [1, -1, 2], "angle_deg": 2.0}
        d["targets"] = [{"time_s": 0.0, "attitude": {"quaternion": [0, 0, 0, 1]}}]
        d["external_torque"] = [{"time_s": 0.0, "torque_mn_m": (D_N_M * 1e3).tolist()}]
        for wheel in d["spacecraft"]["wheels"]:  # ideal: delivered at once, no friction
            wheel.update(torque_loop_settling_s=None, viscous_damping_n_m_s=0.0)
        d["simulation"]["duration_s"] = duration_s
    return edit


@pytest.fixture(scope="module")
def pd_hold(tmp_path_factory):
    return fly(tmp_path_factory.mktemp("pd"), "pd_hold", hold_edit("pd", 400.0))


@pytest.fixture(scope="module")
def pid_hold(tmp_path_factory):
    return fly(tmp_path_factory.mktemp("pid"), "pid_hold", hold_edit("pid", 600.0))


def test_pd_hold_settles_at_ke_inverse_d(pd_hold):
    """At rest u_b + d = 0 with u_b = -K_e e (omega = 0): the error's vector part e = K_e^-1 d,
    K_e the design's own gain; the body is at rest (omega_b ~ 0) and the wheels absorb d. After
    400 s (the slowest closed-loop mode's time constant is about 16 s) to 1e-9 (measured 5e-15)."""
    built, s = pd_hold
    expected = np.linalg.solve(built.design.k_e_n_m, D_N_M)
    e_bt = s["q_bt"][0, -1, :3]
    np.testing.assert_allclose(e_bt, expected, rtol=1e-9)
    assert np.abs(s["omega_b"][0, -1]).max() < 1e-12
    np.testing.assert_allclose(s["torque_demand_b"][0, -1], -D_N_M, rtol=1e-9)


def test_pid_hold_nulls_the_error_and_carries_d_in_the_integral(pid_hold, pd_hold):
    """With integral action the steady error is zero: |e| under 1e-9 of the PD's K_e^-1 d after
    600 s (measured 3e-16), and the demand still balances d, now through K_i p."""
    built, s = pid_hold
    pd_error = np.linalg.norm(np.linalg.solve(pd_hold[0].design.k_e_n_m, D_N_M))
    assert np.linalg.norm(s["q_bt"][0, -1, :3]) < 1e-9 * pd_error
    np.testing.assert_allclose(s["torque_demand_b"][0, -1], -D_N_M, rtol=1e-9)
