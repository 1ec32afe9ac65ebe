"""The Sinclair wheel model (adcs.actuators.reaction_wheel): torque-loop lag, Coulomb friction,
low-speed drop-outs, tachometer; and momentum conservation with all of it on in a real flight.
The Sinclair wheel is a preset (``preset: sinclair_rw``); a wheel without one is ideal.

The kernels are called directly, substep by substep, as the frame loop calls them."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from adcs.actuators.reaction_wheel import (
    WHEEL_PRESETS,
    drive_from_config,
    member_drive,
    torque_loop_discretisation,
    unit_settling_time,
    wheel_motor_torque_into,
    wheel_speed_reading_into,
)
from adcs.core.noise import member_keys
from adcs.scenario.schema import WheelSpec

DT = 0.1


BARE = dict(axis_b=(1, 0, 0), rotor_inertia_kg_m2=5.16e-5, max_torque_mn_m=2.0, max_speed_rpm=6000,
            viscous_damping_n_m_s=0.0)
# what a wheel stating only axis, inertia, limits and damping got before the Sinclair wheel became a
# preset (the schema's defaults up to commit 0aae88b)
BEFORE_THE_PRESET = dict(torque_loop_settling_s=7.0, torque_loop_damping_ratio=0.7, stiction_speed_rad_s=10.0,
                         stiction_period_s=2.0)


def wheel(**overrides):
    """The Sinclair wheel, bare motor (no friction compensation), and ``overrides``."""
    spec = dict(BARE, preset="sinclair_rw", friction_compensation=False)
    spec.pop("rotor_inertia_kg_m2")  # the preset's
    return WheelSpec(**(spec | overrides))


def drive_of(spec, dt=DT):
    return member_drive(drive_from_config([spec], 1, dt), 0)


def delivered(drive, tau_cmd, speed, seconds, dt=DT):
    """Motor torque per substep for a held command at a held speed, from a loop at rest."""
    lag = np.zeros((1, 2))
    motor, applied = np.zeros(1), np.zeros(1)
    out = []
    for n in range(int(round(seconds / dt))):
        wheel_motor_torque_into(np.array([tau_cmd]), np.array([speed]), drive, lag, n * dt, motor, applied)
        out.append((motor[0], applied[0]))
    return np.array(out)


def settling_time(t, y, final):
    outside = np.nonzero(np.abs(y - final) > 0.02 * abs(final))[0]
    return t[outside[-1] + 1]


@pytest.mark.parametrize("settling_s", [7.0, 40.0])
def test_torque_step_settles_in_the_configured_time(settling_s):
    """Reference section 5: the re-tuned loop settles a step in about 7 s, the first tuning ~40 s."""
    drive = drive_of(wheel(torque_loop_settling_s=settling_s), dt=0.01)
    tau = delivered(drive, 1e-3, 50.0, 3 * settling_s, dt=0.01)[:, 0]
    t = 0.01 * (np.arange(tau.size) + 0.5)  # each value is the mean over its substep
    assert settling_time(t, tau, 1e-3) == pytest.approx(settling_s, abs=0.02)
    # three settling times later the envelope exp(-zeta wn t) has decayed to ~exp(-12): 6e-6
    assert tau[-1] == pytest.approx(1e-3, rel=2e-5) and tau.max() > 1e-3  # zeta 0.7: a small overshoot


def test_unit_settling_time_matches_the_textbook_rule_at_moderate_damping():
    # 4 / zeta is the envelope rule; the exact 2 % settling at zeta = 0.7 is within 10 % of it
    assert unit_settling_time(0.7) == pytest.approx(4 / 0.7, rel=0.1)
    assert unit_settling_time(0.7) != pytest.approx(4 / 0.7, rel=1e-3)


def test_substep_mean_and_transition_are_exact_against_an_ode_solver():
    phi, gamma, mean_state, mean_input = torque_loop_discretisation(7.0, 0.7, DT)
    wn = unit_settling_time(0.7) / 7.0
    s0, u = np.array([0.3e-3, -0.2e-3]), 1e-3

    def rhs(t, z):  # [tau, dtau, integral of tau]
        return [z[1], wn * wn * (u - z[0]) - 1.4 * wn * z[1], z[0]]

    sol = solve_ivp(rhs, (0.0, DT), [*s0, 0.0], rtol=1e-12, atol=1e-18)
    z = sol.y[:, -1]
    np.testing.assert_allclose(phi @ s0 + gamma * u, z[:2], rtol=1e-9, atol=1e-16)
    assert mean_state @ s0 + mean_input * u == pytest.approx(z[2] / DT, rel=1e-9)


def test_no_lag_delivers_the_command_at_once():
    tau = delivered(drive_of(wheel(torque_loop_settling_s=None)), 1e-3, 50.0, 1.0)
    np.testing.assert_array_equal(tau[:, 0], 1e-3)


def test_low_speed_drop_outs_follow_the_square_wave_below_10_rad_s():
    drive = drive_of(wheel(torque_loop_settling_s=None, stiction_period_s=2.0))
    slow = delivered(drive, 1e-3, 5.0, 4.0)[:, 0]
    on = np.r_[np.ones(10), np.zeros(10), np.ones(10), np.zeros(10)]  # off in the second half of each 2 s
    np.testing.assert_array_equal(slow, 1e-3 * on)
    np.testing.assert_array_equal(delivered(drive, 1e-3, 10.5, 4.0)[:, 0], 1e-3)
    np.testing.assert_array_equal(delivered(drive, 1e-3, -9.5, 4.0)[:, 0], 1e-3 * on)


def test_a_bare_wheel_is_ideal_no_lag_and_no_drop_out():
    """A wheel without a preset delivers the commanded torque at once, at any speed (issue 21 item 8:
    the Sinclair quirks come by name only)."""
    spec = WheelSpec(**BARE)
    assert spec.preset is None and spec.torque_loop_settling_s is None and spec.stiction_speed_rad_s == 0.0
    drive = drive_of(spec)
    for speed in (5.0, 0.0, -9.5, 30.0):  # the Sinclair wheel drops out below 10 rad/s
        np.testing.assert_array_equal(delivered(drive, 1e-3, speed, 4.0)[:, 0], 1e-3)
    reading = np.zeros(1)
    wheel_speed_reading_into(drive, member_keys(0, [0])[0], 3, np.array([5.0]), 1.5, reading)  # an "off" half period
    assert reading[0] == 5.0


def test_the_sinclair_preset_flies_the_previous_default_wheel_bit_for_bit():
    """``preset: sinclair_rw`` gives every drive array, and the torque delivered through a step and a
    drop-out, exactly as the former defaults did."""
    preset = WheelSpec(**BARE, preset="sinclair_rw")
    before = WheelSpec(**BARE, **BEFORE_THE_PRESET)
    assert preset.model_dump(exclude={"preset"}) == before.model_dump(exclude={"preset"})
    a, b = drive_of(preset), drive_of(before)
    for name, x, y in zip(a._fields, a, b):
        assert np.asarray(x).tobytes() == np.asarray(y).tobytes(), name
    for speed in (50.0, 5.0):
        np.testing.assert_array_equal(delivered(a, 1e-3, speed, 20.0), delivered(b, 1e-3, speed, 20.0))
    assert delivered(a, 1e-3, 50.0, 1.0)[0, 0] < 1e-4  # the 7 s lag: a step is far from delivered after 0.1 s
    np.testing.assert_array_equal(delivered(a, 1e-3, 5.0, 2.0)[10:, 0], 0.0)  # off in the second second


def test_a_stated_key_overrides_the_preset_and_the_rest_stay_the_presets():
    spec = wheel(stiction_speed_rad_s=4.0, torque_loop_settling_s=None)
    assert (spec.stiction_speed_rad_s, spec.torque_loop_settling_s) == (4.0, None)
    sinclair = WHEEL_PRESETS["sinclair_rw"]
    assert spec.rotor_inertia_kg_m2 == sinclair.value_of("rotor_inertia_kg_m2") == 5.16e-5
    assert spec.stiction_period_s == sinclair.value_of("stiction_period_s")
    drive = drive_of(spec)
    np.testing.assert_array_equal(delivered(drive, 1e-3, 5.0, 4.0)[:, 0], 1e-3)  # 5 rad/s: above the stated 4
    assert WheelSpec(**BARE, preset="sinclair_rw_first_tuning").torque_loop_settling_s == 40.0


def test_an_unknown_preset_names_the_known_ones_and_the_closest():
    with pytest.raises(ValueError, match=r"unknown wheel preset 'sinclair'.*did you mean 'sinclair_rw'"):
        WheelSpec(**BARE, preset="sinclair")


def test_coulomb_friction_opposes_the_spin_and_the_loop_compensates_it():
    tc = 0.05e-3
    bare = delivered(drive_of(wheel(torque_loop_settling_s=None, coulomb_friction_mn_m=0.05)), 0.0, 30.0, 0.3)
    np.testing.assert_allclose(bare[:, 0], 0.0)
    np.testing.assert_allclose(bare[:, 1], -tc)  # the rotor feels -T_c sgn(Omega)
    comp = delivered(drive_of(wheel(torque_loop_settling_s=None, coulomb_friction_mn_m=0.05, friction_compensation=True)), 0.0, -30.0, 0.3)
    np.testing.assert_allclose(comp[:, 0], -tc)  # the motor supplies the friction torque
    np.testing.assert_allclose(comp[:, 1], 0.0, atol=1e-18)  # net: the commanded zero


def test_tachometer_noise_and_quantisation():
    drive = drive_of(wheel(speed_noise_rad_s=0.05, speed_lsb_rad_s=0.01))
    key = member_keys(3, [0])[0]
    out = np.zeros(1)
    readings = []
    for k in range(20000):
        wheel_speed_reading_into(drive, key, k, np.array([25.0]), float(k), out)
        readings.append(out[0])
    readings = np.array(readings)
    n = readings.size
    assert readings.mean() == pytest.approx(25.0, abs=4 * 0.05 / math.sqrt(n))
    # quantisation adds lsb^2 / 12 to the variance
    assert readings.std() == pytest.approx(math.sqrt(0.05**2 + 0.01**2 / 12), rel=4 / math.sqrt(2 * n))
    np.testing.assert_allclose(readings / 0.01, np.round(readings / 0.01), atol=1e-9)
    again = np.zeros(1)
    wheel_speed_reading_into(drive, key, 17, np.array([25.0]), 17.0, again)
    assert again[0] == readings[17]


def test_momentum_is_conserved_with_the_full_wheel_model_on(root, scenario_variant):
    """Lag, Coulomb friction, drop-outs and viscous damping are internal torques: with no
    external torque the total angular momentum stays put in inertial space (RK4 error only)."""
    from adcs.fly.run import load_scenario, run_scenario

    def full_wheels(s):
        for w in s["spacecraft"]["wheels"]:
            w.update(coulomb_friction_mn_m=0.02, friction_compensation=False)

    path = scenario_variant("canx45_slew90.yaml", edit_scenario=full_wheels)
    _, signals = run_scenario(load_scenario(path), path)
    h_i = signals["h_i"][0]
    speeds = signals["wheel_speed"][0]
    assert np.any(np.abs(speeds) < 10.0)  # the drop-out band was crossed
    assert np.abs(h_i - h_i[0]).max() < 1e-9 * np.linalg.norm(h_i[0])


@pytest.mark.parametrize("zeta", [0.3, 0.7, 0.999, 1.0, 1.5])
def test_closed_form_step_response_matches_scipy(zeta):
    """The torque loop's closed-form step response against scipy.signal.step of the same system."""
    from scipy import signal

    from adcs.actuators.reaction_wheel import unit_step_response

    t = np.linspace(0.0, 30.0, 3001)
    _, y = signal.step(([1.0], [1.0, 2.0 * zeta, 1.0]), T=t)
    np.testing.assert_allclose(unit_step_response(zeta, t), y, atol=1e-9)
