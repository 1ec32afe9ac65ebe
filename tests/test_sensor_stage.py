"""The sensor and magnetorquer stages inside the real frame loop: reproducible noise per
member, momentum dumping and B-dot detumbling over orbits, and the recorded channels."""

import numpy as np
import pytest

from adcs.fly.build import build
from adcs.fly.run import load_scenario, record_to_signals, run_scenario
from adcs.fly.simulation import fly

ORBIT = "canx45_disturbed_orbit.yaml"
#: every sensor at its defaults, the magnetometer calibrated (its default mounting errors stated as the belief)
CALIBRATED_MAGNETOMETER = {"preset": "gnb_magnetometer", "believed_misalignment_deg": [0.5, -0.5, 0.5], "believed_bias_ut": [1.0, -1.0, 0.5]}
ALL_SENSORS = {"gyro": {"preset": "adis16251"}, "magnetometer": CALIBRATED_MAGNETOMETER, "star_tracker": {}, "sun_sensors": {"preset": "gnb_sun_sensors"}}


def with_sensors(dumping_gain=None, bdot_gain=None, duration_s=None, targets=None, speeds=None):
    def edit(s):
        s["spacecraft"]["sensors"] = dict(ALL_SENSORS)
        s["spacecraft"]["magnetorquers"] = {"max_dipole_a_m2": 0.2}
        s["flight_software"].pop("magnetorquer_law", None)  # only the law asked for
        if dumping_gain is not None:
            s["flight_software"]["magnetorquer_law"] = {"type": "dumping", "gain_per_s": dumping_gain}
        if bdot_gain is not None:
            s["flight_software"]["magnetorquer_law"] = {"type": "bdot", "gain_a_m2_s_per_t": bdot_gain}
        if duration_s is not None:
            s["simulation"]["duration_s"] = duration_s
        if targets is not None:
            s["targets"] = targets
        if speeds is not None:
            s["initial"]["wheel_speed_rad_s"] = speeds

    return edit


def test_member_k_of_a_batch_equals_its_single_run_with_every_sensor_on(scenario_variant):
    path = scenario_variant(ORBIT, edit_scenario=with_sensors(dumping_gain=0.002, duration_s=700))
    scenario = load_scenario(path)
    batch = build(scenario, path.parent, batch_size=3)
    rec = fly(batch.inputs)
    signals = record_to_signals(batch, rec, {})
    noisy = ("omega_b_meas", "b_b_meas", "q_bi_meas", "css_counts", "sun_b_meas", "wheel_speed_meas", "q_bi")
    assert not np.array_equal(signals["omega_b_meas"][0], signals["omega_b_meas"][1])  # members draw apart
    for k in range(3):
        alone = build(scenario, path.parent, batch_size=1, first_member=k)
        single = record_to_signals(alone, fly(alone.inputs), {})
        for name in noisy:
            assert np.array_equal(signals[name][k], single[name][0]), (k, name)
    for threads in (1, 2, 3):  # the chunking over threads changes nothing
        again = record_to_signals(batch, fly(batch.inputs, threads=threads), {})
        for name in signals.channels:
            assert np.array_equal(signals[name], again[name]), (threads, name)


def test_the_seed_changes_the_noise_and_nothing_else(scenario_variant):
    def truth_estimator(s):
        with_sensors(duration_s=300)(s)
        s["flight_software"]["estimator"] = "truth"

    path = scenario_variant(ORBIT, edit_scenario=truth_estimator)
    a = run_scenario(load_scenario(path), path, seed=1)[1]
    b = run_scenario(load_scenario(path), path, seed=2)[1]
    assert a.provenance["seed"] == 1 and b.provenance["seed"] == 2
    assert not np.array_equal(a["omega_b_meas"], b["omega_b_meas"])
    np.testing.assert_array_equal(a["q_bi"], b["q_bi"])  # truth estimator: the flight does not see the noise
    path = scenario_variant(ORBIT, edit_scenario=with_sensors(duration_s=300))  # the bundled EKF
    c = run_scenario(load_scenario(path), path, seed=1)[1]
    d = run_scenario(load_scenario(path), path, seed=2)[1]
    assert not np.array_equal(c["q_bi"], d["q_bi"])  # the EKF flies on the noisy sensors


def _wheel_momentum_error(signals, built):
    inp = built.inputs
    h_w = np.einsum("w,tw,wi->ti", inp.plant.rotor_inertia[0], signals["wheel_speed"][0], inp.plant.wheel_axes_b[0])
    return np.linalg.norm(h_w - built.wheel_bias_momentum_b, axis=1)


def test_dumping_pulls_the_wheel_momentum_to_its_bias_over_an_orbit(scenario_variant):
    """Wheels start 10 rad/s above their 25 rad/s bias: with the cross-product law the momentum
    error decays (the perpendicular part at the gain's rate, the field's rotation reaching every
    direction); without it, it stays."""
    common = dict(targets=[], speeds=[35.0, 35.0, 35.0])
    on = scenario_variant(ORBIT, edit_scenario=with_sensors(dumping_gain=0.002, **common))
    built, signals = run_scenario(load_scenario(on), on)
    err = _wheel_momentum_error(signals, built)
    off = scenario_variant(ORBIT, edit_scenario=with_sensors(**common))
    built_off, signals_off = run_scenario(load_scenario(off), off)
    err_off = _wheel_momentum_error(signals_off, built_off)
    assert err[0] == pytest.approx(err_off[0]) and err[0] == pytest.approx(np.sqrt(3) * 10 * 5.16e-5, rel=1e-6)
    assert err[-1] < 0.2 * err[0]
    assert err_off[-1] > 0.9 * err_off[0]
    assert np.abs(signals["dipole_b"][0]).max() <= 0.2 + 1e-15
    # the attitude loop holds the attitude meanwhile: the error it sees (from its estimate) stays
    # small; the true error adds the determination error (about 1 deg at most in eclipse)
    from adcs.core.attitude import principal_angle

    assert np.degrees(principal_angle(signals["q_bt"][0])).max() < 1.0
    assert np.degrees(signals["attitude_error"][0]).max() < 1.5


def test_bdot_detumbles_a_5_deg_s_tumble_within_a_few_orbits(scenario_variant):
    def edit(s):
        with_sensors(bdot_gain=5e4, duration_s=3 * 5800, targets=[], speeds=[0.0, 0.0, 0.0])(s)
        s["initial"]["rate_deg_s"] = [3.0, -2.5, 3.0]  # |w| = 4.9 deg/s
        s["flight_software"]["controller"] = {"type": "open_loop", "wheel_torque_commands": [{"time_s": 0, "wheel_torque_mn_m": [0, 0, 0]}]}
        s["requirements"] = []
        for w in s["spacecraft"]["wheels"]:
            w["bias_speed_rad_s"] = 0.0

    path = scenario_variant(ORBIT, edit_scenario=edit)
    _, signals = run_scenario(load_scenario(path), path)
    rate_deg_s = np.degrees(np.linalg.norm(signals["omega_b"][0], axis=1))
    assert rate_deg_s[0] == pytest.approx(4.9, abs=0.05)
    assert rate_deg_s[-600:].max() < 0.5
    # the dipole opposes db/dt: rotational energy only ever falls (up to disturbance torques)
    energy = np.einsum("ti,ij,tj->t", signals["omega_b"][0], np.array(load_scenario(path).spacecraft.inertia_kg_m2), signals["omega_b"][0])
    assert energy[-1] < 0.02 * energy[0]


def test_a_sensor_needs_an_orbit_and_a_law_needs_its_hardware(scenario_variant, capsys):
    from verify.cli import main

    def gyro_only(s):
        s["spacecraft"]["sensors"] = {"magnetometer": {"preset": "gnb_magnetometer"}}

    assert main([str(scenario_variant("canx45_slew90.yaml", edit_scenario=gyro_only))]) == 2
    assert "spacecraft.sensors.magnetometer: magnetometer reads the orbit" in capsys.readouterr().err

    def law_without_mtq(s):
        s["spacecraft"].pop("magnetorquers", None)
        s["flight_software"]["magnetorquer_law"] = {"type": "dumping", "gain_per_s": 0.001}

    assert main([str(scenario_variant(ORBIT, edit_scenario=law_without_mtq))]) == 2
    assert "flight_software.magnetorquer_law: needs spacecraft.magnetorquers" in capsys.readouterr().err


def test_the_bundled_orbit_run_writes_its_sensor_estimation_plots_and_findings(root, tmp_path):
    import json

    from verify.cli import main

    out = tmp_path / "out"
    assert main([str(root / "scenarios" / ORBIT), "--out", str(out)]) == 0
    run = out / "canx45_disturbed_orbit"
    assert (run / "sensors.png").stat().st_size > 50_000
    assert (run / "estimation.png").stat().st_size > 50_000  # the EKF flies: its plot is there
    assert "determination error: RMS" in (run / "findings.txt").read_text()
    found = json.loads((out / "results.json").read_text())["runs"][0]["findings"]
    assert 0 < found["determination"]["rms_rad"] < np.radians(1.0)  # AC.07's 1 deg, on this orbit
