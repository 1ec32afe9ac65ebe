"""Every calibration fit recovers a known truth from data made by the project's own models
(adcs.calibration.bench), within the accuracy it claims, and its stated 1-sigma covers the
truth at the stated confidence over repeated trials; negative controls show what a method
cannot see."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from adcs.calibration import bearing, bench, gyro, magnetometer as mm, sun_sensor, wheel
from adcs.core.units import DEG
from adcs.scenario.schema import WheelSpec
from adcs.sensors.gyro import GyroConfig
from adcs.sensors.magnetometer import MagnetometerConfig
from adcs.sensors.sun_sensors import FineSunSensorConfig

UT = 1e-6
KEYS = ("believed_gain_counts_per_ut", "believed_misalignment_deg", "believed_bias_ut")


def truth_values(cfg: MagnetometerConfig) -> dict:
    return {"believed_gain_counts_per_ut": cfg.gain_counts_per_ut, "believed_misalignment_deg": cfg.misalignment_deg,
            "believed_bias_ut": cfg.bias_ut}


def z_scores(fit, truth: dict, keys) -> np.ndarray:
    return np.concatenate([(np.asarray(fit.values[k]) - np.asarray(truth[k])) / np.asarray(fit.sigma[k]) for k in keys])


def random_truth(rng) -> MagnetometerConfig:
    return MagnetometerConfig(preset="gnb_magnetometer", gain_counts_per_ut=tuple(rng.uniform([18, 18, 9], [22, 22, 11])),
                              misalignment_deg=tuple(rng.uniform(-1.0, 1.0, 3)), bias_ut=tuple(rng.uniform(-2.0, 2.0, 3)))


def directions(n, rng):
    d = rng.standard_normal((n, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def assert_covers(z: np.ndarray) -> None:
    """About 95 % of |z| within 1.96 when the 1-sigma is honest; a fit claiming ten times too
    little (or too much) uncertainty fails one side."""
    inside = float(np.mean(np.abs(z) < 1.96))
    assert 0.88 <= inside <= 0.995, (inside, np.std(z))
    assert 0.7 < float(np.std(z)) < 1.35, np.std(z)


# --------------------------------------------------------------------------- magnetometer


def test_vector_fit_recovers_the_truth_and_its_sigma_covers_it():
    rng = np.random.default_rng(1)
    z = []
    for trial in range(25):
        cfg = random_truth(rng)
        b_s = directions(150, rng) * 40.0 * UT
        fit = mm.vector_fit(bench.magnetometer_counts(cfg, b_s, seed=trial), b_s)
        z.append(z_scores(fit, truth_values(cfg), KEYS))
        assert np.max(np.abs(np.array(fit.values["believed_misalignment_deg"]) - cfg.misalignment_deg)) < 0.1
    assert_covers(np.concatenate(z))


def test_three_point_recovers_the_truth_and_its_sigma_covers_it():
    rng = np.random.default_rng(2)
    ref = np.repeat(np.vstack([np.eye(3), -np.eye(3)]), 4, axis=0) * 40.0 * UT
    z = []
    for trial in range(40):
        cfg = random_truth(rng)
        fit = mm.three_point(bench.magnetometer_counts(cfg, ref, seed=100 + trial), ref, np.arange(len(ref)) + 2)
        z.append(z_scores(fit, truth_values(cfg), KEYS))
    assert_covers(np.concatenate(z))


def test_three_point_names_the_line_of_a_reading_off_the_axes():
    ref = np.vstack([np.eye(3), -np.eye(3), [[0.6, 0.8, 0.0]]]) * 40.0 * UT
    counts = bench.magnetometer_counts(MagnetometerConfig(preset="gnb_magnetometer"), ref, seed=0)
    with pytest.raises(ValueError, match="line 8"):
        mm.three_point(counts, ref, np.arange(len(ref)) + 2)


def test_many_point_recovers_gains_and_bias_from_the_datasheet_seed_and_covers_them():
    rng = np.random.default_rng(3)
    seed = mm.MagnetometerEstimate(np.array([20.0, 20.0, 10.0]) / UT, np.zeros(3), np.zeros(3))
    z = []
    for trial in range(25):
        cfg = random_truth(rng).model_copy(update={"misalignment_deg": (0.0, 0.0, 0.0)})
        field = rng.uniform(20.0, 45.0, 400) * UT
        counts = bench.magnetometer_counts(cfg, directions(400, rng) * field[:, None], seed=200 + trial)
        fit = mm.many_point(counts, field, seed, seed_name="datasheet")
        assert "believed_misalignment_deg" not in fit.values  # not observable: not written
        z.append(z_scores(fit, truth_values(cfg), KEYS[::2]))
    assert_covers(np.concatenate(z))


def test_many_point_cannot_see_a_rotation_negative_control():
    """Two sensors differing only by a 3 deg rotation give the same magnitudes, so the same
    magnitude-only fit; the vector fit tells them apart."""
    rng = np.random.default_rng(4)
    field = rng.uniform(20.0, 45.0, 400) * UT
    b_s = directions(400, rng) * field[:, None]
    seed = mm.MagnetometerEstimate(np.array([20.0, 20.0, 10.0]) / UT, np.zeros(3), np.zeros(3))
    base = MagnetometerConfig(preset="gnb_magnetometer", noise_std_counts=(0.0, 0.0, 0.0), bias_ut=(0.0, 0.0, 0.0))
    fits = [mm.many_point(bench.magnetometer_counts(base.model_copy(update={"misalignment_deg": r}), b_s, seed=0),
                          field, seed, seed_name="datasheet") for r in ((0.0, 0.0, 0.0), (3.0, -3.0, 3.0))]
    assert np.allclose(fits[0].values["believed_gain_counts_per_ut"], fits[1].values["believed_gain_counts_per_ut"], atol=0.02)
    vec = [mm.vector_fit(bench.magnetometer_counts(base.model_copy(update={"misalignment_deg": r}), b_s, seed=0), b_s)
           for r in ((0.0, 0.0, 0.0), (3.0, -3.0, 3.0))]
    assert np.allclose(np.subtract(vec[1].values["believed_misalignment_deg"], vec[0].values["believed_misalignment_deg"]),
                       (3.0, -3.0, 3.0), atol=0.05)


def test_many_point_keeps_the_seeds_rotation_and_its_sigma():
    rng = np.random.default_rng(5)
    cfg = MagnetometerConfig(preset="gnb_magnetometer")
    field = rng.uniform(20.0, 45.0, 200) * UT
    counts = bench.magnetometer_counts(cfg, directions(200, rng) * field[:, None], seed=1)
    seed = mm.MagnetometerEstimate(np.array([20.0, 20.0, 10.0]) / UT, np.array([0.3, -0.2, 0.1]) * DEG, np.zeros(3))
    fit = mm.many_point(counts, field, seed, seed_name="three-point", seed_sigma_deg=[0.1, 0.1, 0.1])
    assert np.allclose(fit.values["believed_misalignment_deg"], [0.3, -0.2, 0.1])
    assert fit.sigma["believed_misalignment_deg"] == [0.1, 0.1, 0.1]


# --------------------------------------------------------------------------- fine sun sensor


@settings(max_examples=40, deadline=None)
@given(x0=st.floats(-50, 50), y0=st.floats(-50, 50), a=st.floats(5, 100), ratio=st.floats(0.3, 1.0),
       phi=st.floats(0, np.pi))
def test_the_ellipse_fit_finds_the_centre_of_an_exact_ellipse(x0, y0, a, ratio, phi):
    t = np.linspace(0, 2 * np.pi, 37)[:-1]
    u, v = a * np.cos(t), a * ratio * np.sin(t)
    x, y = x0 + u * np.cos(phi) - v * np.sin(phi), y0 + u * np.sin(phi) + v * np.cos(phi)
    assert np.allclose(sun_sensor.ellipse_centre(sun_sensor.fit_ellipse(x, y)), (x0, y0), atol=1e-6 * a)


def fss_fit(cfg, tilt_deg, seed=0):
    d = bench.sun_sensor_sweep(cfg, tilt_rad=tuple(np.radians(tilt_deg)), seed=seed)
    return d, sun_sensor.calibrate_fss(np.radians(d["rotation_deg"]), np.radians(d["sweep_deg"]),
                                       np.column_stack([d["pixel_x"], d["pixel_y"]]), pixels_per_axis=256,
                                       pixel_pitch_um=cfg.pixel_pitch_um)


def test_the_sun_sensor_origin_and_gap_are_recovered_through_a_rig_tilt():
    z = []
    for k, (gap, origin, tilt) in enumerate([(0.93, (3.3, -2.1), (0.4, -0.3)), (1.05, (-6.2, 4.4), (-0.8, 0.2)),
                                             (0.97, (0.7, 9.1), (0.0, 0.6)), (0.91, (-3.0, -3.0), (0.5, 0.5))]):
        cfg = FineSunSensorConfig(gap_mm=gap, origin_offset_px=origin, pixel_pitch_um=6.5)
        _, fit = fss_fit(cfg, tilt)
        assert abs(fit.values["believed_gap_mm"] - gap) < 0.005  # 0.5 %: below the datasheet's +-10 % by far
        assert np.max(np.abs(np.subtract(fit.values["believed_origin_offset_px"], origin))) < 0.1  # a tenth of a pixel
        z += [(fit.values["believed_gap_mm"] - gap) / fit.sigma["believed_gap_mm"],
              *((np.subtract(fit.values["believed_origin_offset_px"], origin)) / fit.sigma["believed_origin_offset_px"])]
    assert np.max(np.abs(z)) < 3.5, z


def test_one_side_of_the_field_alone_carries_the_rig_tilt_negative_control():
    """Without the plane through both sides' edge estimates, a 0.5 deg sweep tilt biases the gap by
    about 2 %; the plane's height at the origin removes it."""
    cfg = FineSunSensorConfig(gap_mm=0.95, origin_offset_px=(1.0, 2.0))
    d, fit = fss_fit(cfg, (0.0, 0.5))
    sweep = np.radians(d["sweep_deg"])
    edge = sun_sensor.edge_of_field(np.radians(d["rotation_deg"]), sweep)
    one_side = edge[sweep[edge] > 0]
    spot = np.column_stack([d["pixel_x"], d["pixel_y"]])[one_side] + 0.5 - 128 - np.array([1.0, 2.0])
    h_one_side_mm = np.mean(np.linalg.norm(spot, axis=1) / np.tan(sweep[one_side])) * 6.5e-3
    assert abs(h_one_side_mm - 0.95) > 0.01
    assert abs(fit.values["believed_gap_mm"] - 0.95) < 0.002


# --------------------------------------------------------------------------- gyro


def test_gyro_static_statistics_recover_the_white_noise_and_the_angle_random_walk():
    z = []
    for trial in range(6):
        noise = 0.004 + 0.001 * trial
        cfg = GyroConfig(preset="adis16251", noise_std_deg_s=noise)
        n = 6000
        fit = gyro.static_statistics(np.arange(n) * 1.0, bench.gyro_rates(cfg, np.zeros((n, 3)), seed=trial))
        z.append((fit.values["noise_std_deg_s"] - noise) / fit.sigma["noise_std_deg_s"])
        arw = [float(v) for v in fit.summary[3].split("[")[1].split("]")[0].split(",")]
        # white noise at 1 Hz: sigma(1 s) = the noise with the quantisation's lsb / sqrt(12) added in quadrature
        assert np.allclose(arw, np.hypot(noise, 0.00458 / np.sqrt(12)), rtol=0.05)
    assert np.max(np.abs(z)) < 3.0, z


def test_gyro_scale_factor_fit_recovers_the_truth_and_covers_it():
    rng = np.random.default_rng(7)
    z = []
    levels = np.repeat(np.arange(-18.0, 18.5, 4.5), 5) * DEG
    axis = np.repeat([0, 1, 2], len(levels))
    omega = np.zeros((len(axis), 3))
    omega[np.arange(len(axis)), axis] = np.tile(levels, 3)
    for trial in range(30):
        k = rng.uniform(-0.02, 0.02, 3)
        fit = gyro.scale_factor_fit(omega[np.arange(len(axis)), axis], axis,
                                    bench.gyro_rates(GyroConfig(preset="adis16251", scale_factor_error=tuple(k)), omega, seed=300 + trial))
        z.append((np.array(fit.values["scale_factor_error"]) - k) / np.array(fit.sigma["scale_factor_error"]))
    assert_covers(np.concatenate(z))


def test_the_filter_table_lists_every_setting_and_the_sources_choice():
    rows = gyro.filter_table()
    assert len(rows) == 7 * 5
    chosen = next(r for r in rows if r["bartlett_n"] == 32 and abs(r["sample_time_ms"] - 3.90625) < 1e-6)
    assert chosen["cutoff_hz"] == pytest.approx(2.55, abs=0.01)  # half power (adcs/sensors/gyro.py docstring)
    assert gyro.bartlett_response(1.664, 32, 1 / 256) == pytest.approx(0.87, abs=0.01)  # the source's fc is |H| = 0.87
    assert chosen["resolution_lsb"] == pytest.approx(0.056 * np.sqrt(chosen["cutoff_hz"]) / 0.00458, rel=1e-3)
    assert all(r["passes_loop"] == (r["cutoff_hz"] >= 1.0) for r in rows)


# --------------------------------------------------------------------------- wheel


def wheel_spec(**change) -> WheelSpec:
    base = dict(preset="sinclair_rw", axis_b=(1, 0, 0), max_torque_mn_m=1.0, max_speed_rpm=6000.0,  # its drop-outs
                viscous_damping_n_m_s=1.2e-7, friction_compensation=False, coulomb_friction_mn_m=1e-4,
                speed_noise_rad_s=0.05, speed_lsb_rad_s=0.01, torque_loop_settling_s=None)
    return WheelSpec(**(base | change))


def test_coast_down_recovers_damping_and_coulomb_torque_and_covers_them():
    rng = np.random.default_rng(8)
    z = []
    for trial in range(15):
        b, tc = rng.uniform(0.6e-7, 2.0e-7), rng.uniform(0.0, 2e-4)
        t, w = bench.wheel_speeds(wheel_spec(viscous_damping_n_m_s=b, coulomb_friction_mn_m=tc), 400.0, np.zeros(600),
                                  frame_s=1.0, seed=trial)
        fit = wheel.coast_down(t, w, rotor_inertia_kg_m2=5.16e-5, stiction_speed_rad_s=10.0)
        z += [(fit.values["viscous_damping_n_m_s"] - b) / fit.sigma["viscous_damping_n_m_s"],
              (fit.values["coulomb_friction_mn_m"] - tc) / fit.sigma["coulomb_friction_mn_m"]]
        assert abs(fit.values["viscous_damping_n_m_s"] / b - 1) < 0.01
    assert_covers(np.array(z))


def test_the_two_point_formula_is_exact_without_coulomb_friction():
    t, w = bench.wheel_speeds(wheel_spec(coulomb_friction_mn_m=0.0, speed_noise_rad_s=0.0, speed_lsb_rad_s=0.0), 400.0,
                              np.zeros(300), frame_s=1.0, seed=0)
    fit = wheel.coast_down(t, w, rotor_inertia_kg_m2=5.16e-5, stiction_speed_rad_s=10.0)
    two_point = float(fit.summary[1].split("B = ")[1].split(" ")[0])
    assert two_point == pytest.approx(1.2e-7, rel=1e-6)


def test_torque_linearity_through_the_stiction_crossing_and_without_it():
    spec = wheel_spec(friction_compensation=True)
    t, w = bench.wheel_speeds(spec, 300.0, np.full(320, -0.1e-3), frame_s=1.0, seed=1)
    crossing = wheel.torque_linearity(t, w, rotor_inertia_kg_m2=5.16e-5)
    t, w = bench.wheel_speeds(spec, 300.0, np.full(100, -0.1e-3), frame_s=1.0, seed=1)
    clean = wheel.torque_linearity(t, w, rotor_inertia_kg_m2=5.16e-5)
    r = lambda f: float(f.summary[0].split("|r| = ")[1].split(" ")[0])  # noqa: E731
    assert r(clean) > 0.99999 > r(crossing) > 0.999
    assert float(clean.summary[0].split("slope = ")[1].split(" ")[0]) == pytest.approx(-0.1, rel=0.01)


def test_the_health_trend_flags_a_speed_drop_only_together_with_a_damping_rise():
    test = np.arange(1, 9)
    speed = np.array([500, 499, 498, 497, 496, 400, 399, 398.0])
    damping = np.array([1.2, 1.21, 1.2, 1.22, 1.21, 1.6, 1.6, 1.61]) * 1e-7
    assert wheel.health_trend(test, speed, damping)[1] == [6, 7, 8]
    assert wheel.health_trend(test, speed, np.full(8, 1.2e-7))[1] == []  # the speed alone
    assert wheel.health_trend(test, np.full(8, 500.0), damping)[1] == []  # the damping alone


# --------------------------------------------------------------------------- bearing life


@given(preload=st.floats(0.5, 60.0), k=st.sampled_from([3.0, 10.0 / 3.0]), reliability=st.sampled_from([0.9, 0.95, 0.99]))
def test_the_allowed_preload_inverts_the_life(preload, k, reliability):
    options = dict(speed_rpm=2000.0, rated_load_n=65.0, reliability=reliability, exponent=k)
    life = bearing.life_hours(preload, **options)
    assert bearing.allowed_preload_n(life, **options) == pytest.approx(preload, rel=1e-9)


def test_the_sources_bearing_figures_give_2_6_n_not_its_stated_6_8_n():
    """3 years at 99 % (A1 = 0.21), 2000 rpm, C = 65 N: K = 3 (ball bearings) allows 2.64 N;
    the source's 6.8 N would need K = 4.26, and at K = 3 lasts 1,532 h."""
    options = dict(speed_rpm=2000.0, rated_load_n=65.0, reliability=0.99)
    assert bearing.allowed_preload_n(26280.0, **options) == pytest.approx(2.636, abs=1e-3)
    assert bearing.exponent_for(6.8, 26280.0, **options) == pytest.approx(4.26, abs=0.01)
    assert bearing.life_hours(6.8, **options) == pytest.approx(1531.5, abs=0.5)
    with pytest.raises(ValueError, match="reliability"):
        bearing.life_hours(5.0, reliability=0.999, speed_rpm=2000.0, rated_load_n=65.0)
