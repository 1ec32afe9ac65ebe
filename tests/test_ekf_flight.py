"""The EKF in the frame loop, on the sensors' outputs only: convergence, consistency, the
cascaded and monolithic updates, and batch reproducibility."""

import numpy as np
from scipy import stats

from adcs.fly.build import build
from adcs.fly.run import load_scenario, record_to_signals
from adcs.fly.simulation import fly

ORBIT = "canx45_disturbed_orbit.yaml"

#: sensors reduced to their deterministic geometry (no noise, bias, scale or quantisation error)
NOISE_FREE = {
    "gyro": {"preset": "adis16251", "noise_std_deg_s": 0.0, "in_run_bias_std_deg_s": 0.0, "on_off_bias_std_deg_s": 0.0,
             "scale_factor_error": [0.0, 0.0, 0.0], "lsb_deg_s": 1e-9},
    "magnetometer": {"preset": "gnb_magnetometer", "noise_std_counts": [0.0, 0.0, 0.0], "gain_counts_per_ut": [1e7, 1e7, 1e7],
                     "believed_gain_counts_per_ut": [1e7, 1e7, 1e7],  # the flight software is told
                     "misalignment_deg": [0.0, 0.0, 0.0], "bias_ut": [0.0, 0.0, 0.0], "available_fraction": 1.0},
    "sun_sensors": {"preset": "gnb_sun_sensors", "fine": {"pixels_per_axis": 1 << 24, "pixel_pitch_um": 6.5 / (1 << 16),
                             "believed_pixel_pitch_um": 6.5 / (1 << 16)}, "albedo": {"enabled": False}},
}


def variant(scenario_variant, sensors, estimator, duration_s, targets=None, quiet=False):
    def edit(s):
        if quiet:
            for torque in s["environment"]["disturbances"].values():
                torque["enabled"] = False
        s["spacecraft"]["sensors"] = sensors
        s["flight_software"]["estimator"] = estimator
        s["flight_software"].pop("ephemeris", None)  # the on-board defaults: the truth's orbit and full field
        s["simulation"]["duration_s"] = duration_s
        s["targets"] = targets or []
        s["flight_software"].pop("magnetorquer_law", None)
        s["spacecraft"].pop("magnetorquers", None)

    return scenario_variant(ORBIT, edit_scenario=edit)


def flown(path, batch_size=1):
    scenario = load_scenario(path)
    built = build(scenario, path.parent, batch_size=batch_size)
    return record_to_signals(built, fly(built.inputs), {})


def test_noise_free_sensors_converge_from_a_30_deg_error(scenario_variant):
    ekf = {"type": "ekf", "initial": {"attitude_error": {"axis": [1, 1, 0], "angle_deg": 30.0}},
           "measurement_sigma": {"magnetometer_deg": 0.05, "sun_sensors_deg": 0.05, "gyro_deg_s": 0.001},
           "process_noise": {"torque_mn_m": 0.001, "attitude_deg": 1e-4, "gyro_bias_deg_s": 1e-5}}
    s = flown(variant(scenario_variant, NOISE_FREE, ekf, 600))
    err = np.degrees(s["determination_error"][0])
    assert err[0] > 1.0  # it did start far off (the first update already pulls it in)
    # 0.006: the filter's references are its own on-board models (the scenario's stated ephemeris
    # removed: the truth's orbit and full field, but the almanac sun without nutation, <= 6 arcsec
    # from the truth's), so it no longer closes on the truth to below 0.005 deg within 600 s
    assert err[-100:].max() < 0.006, err[-100:].max()
    assert np.all(np.diff(err[-300:]) < 0)  # still closing in
    assert np.degrees(np.abs(s["gyro_bias_est"][0, -1])).max() < 1e-3  # no bias to find: finds none


def test_noisy_filter_is_consistent_with_its_covariance(scenario_variant):
    """White sensor noise the filter's R describes, a constant gyro bias, no disturbance torques:
    the average NEES over members stays in its chi-square band (9 states, 10 members) for nearly
    every frame. The filter's Q is set near what the truth has (no attitude or bias random walk;
    the filter models the wheels' torque loops, so its torque error is small): NEES 8.3 with
    1e-7 mN m, 7.2 (conservative) with 1e-6 mN m. Before the filter modelled the loops' lag,
    1e-7 mN m gave 21 (overconfident in the direction the gyro pins, omega + beta)."""
    sensors = {
        "gyro": {"preset": "adis16251", "noise_std_deg_s": 0.0064, "in_run_bias_std_deg_s": 0.07, "on_off_bias_std_deg_s": 0.0,
                 "scale_factor_error": [0.0, 0.0, 0.0], "lsb_deg_s": 1e-9},
        "star_tracker": {"noise_std_arcsec": [70.0, 70.0, 70.0]},
    }
    ekf = {"type": "ekf", "measurement_sigma": {"gyro_deg_s": 0.0064, "star_tracker_arcsec": 70.0},
           "process_noise": {"torque_mn_m": 1e-7, "attitude_deg": 0.0, "gyro_bias_deg_s": 0.0},
           "initial": {"attitude_sigma_deg": 0.1, "rate_sigma_deg_s": 0.01}}
    members = 10
    s = flown(variant(scenario_variant, sensors, ekf, 1500, quiet=True), batch_size=members)
    nees = s["nees"][:, 200:]  # after the initial transient
    used = s["sensors_used"][:, 200:]
    mean = nees.mean(axis=0)
    lo, hi = stats.chi2.ppf([0.005, 0.995], 9 * members) / members
    inside = (mean > lo) & (mean < hi)
    assert inside.mean() > 0.9, (inside.mean(), mean.mean(), lo, hi)
    assert 7.5 < nees.mean() < 10.5  # 9 on average
    assert np.all(used % 2 == 1)  # the gyro every frame


def test_cascaded_equals_monolithic_for_one_sensor_and_is_close_for_several(scenario_variant):
    one = {"star_tracker": {}}
    base = {"type": "ekf", "estimate_gyro_bias": False}
    a = flown(variant(scenario_variant, one, {**base, "update": "cascaded"}, 300))
    b = flown(variant(scenario_variant, one, {**base, "update": "monolithic"}, 300))
    for name in ("q_bi_est", "omega_b_est", "covariance_diag", "innovation", "q_bi"):
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)

    several = {"gyro": {"preset": "adis16251"}, "magnetometer": {"preset": "gnb_magnetometer"}, "sun_sensors": {"preset": "gnb_sun_sensors"}}
    c = flown(variant(scenario_variant, several, {"type": "ekf", "update": "cascaded"}, 1200))
    m = flown(variant(scenario_variant, several, {"type": "ekf", "update": "monolithic"}, 1200))
    ec, em = np.degrees(c["determination_error"][0, 300:]), np.degrees(m["determination_error"][0, 300:])
    assert not np.array_equal(ec, em)  # relinearised between updates: not identical
    # close = apart by well under the filter's own uncertainty (here median 0.22 sigma, 95th
    # percentile 0.55 sigma; RMS 0.148 vs 0.107 deg: over whole orbits neither is consistently
    # better, the differences come from relinearising between the updates)
    rms_c, rms_m = np.sqrt(np.mean(ec**2)), np.sqrt(np.mean(em**2))
    sigma = np.degrees(np.sqrt(c["covariance_diag"][0, 300:, 3:6].sum(axis=-1)))
    apart = np.abs(ec - em) / sigma
    assert np.median(apart) < 0.3 and np.percentile(apart, 95) < 0.75, np.percentile(apart, [50, 95])
    assert abs(rms_c - rms_m) < 0.5 * max(rms_c, rms_m), (rms_c, rms_m)


def test_member_k_of_an_ekf_batch_equals_its_single_run(scenario_variant):
    path = variant(scenario_variant, {"gyro": {"preset": "adis16251"}, "magnetometer": {"preset": "gnb_magnetometer"}, "sun_sensors": {"preset": "gnb_sun_sensors"}}, {"type": "ekf"}, 200,
                   targets=[{"time_s": 20.0, "attitude": {"axis": [0, 0.6, 0.8], "angle_deg": 30}}])
    scenario = load_scenario(path)
    batch = build(scenario, path.parent, batch_size=3)
    signals = record_to_signals(batch, fly(batch.inputs), {})
    assert not np.array_equal(signals["q_bi"][0], signals["q_bi"][1])  # the flight sees each member's noise
    for k in range(3):
        alone = build(scenario, path.parent, batch_size=1, first_member=k)
        single = record_to_signals(alone, fly(alone.inputs), {})
        for name in signals.channels:
            if signals[name].shape[0] == 3:  # (the environment's channels are shared: N = 1)
                assert np.array_equal(signals[name][k], single[name][0]), (k, name)
