"""ADIS16251 rate gyros: filter, gain, quantisation, saturation, noise and biases against the model."""

from collections import namedtuple

import numpy as np
import pytest
from pydantic import ValidationError

from adcs.core.channels import allocate
from adcs.core.noise import member_keys
from adcs.core.units import DEG
from adcs.fsw.measurement import GYRO_RATE_CHANNELS, GyroRateRecord, gyro_calibration_from_config, gyro_rate_into
from adcs.sensors.gyro import (
    GYRO_CHANNELS,
    GyroConfig,
    GyroRecord,
    bartlett_group_delay_s,
    bartlett_response,
    bartlett_taps,
    gyro_from_config,
    gyro_measure_into,
    uncalibrated,
)

LSB = 0.00458 * DEG
TS = 1.0 / 256.0
DELAY = 31 * TS  # (N - 1) ts for N = 32
QUIET = dict(noise_std_deg_s=0.0, in_run_bias_std_deg_s=0.0, on_off_bias_std_deg_s=0.0, scale_factor_error=(0, 0, 0))


def _fly(cfg, keys, times_s, omega_b, omega_b_dot=None):
    """Record of len(keys) members over the frames at times_s; omega_b (T, 3) or (3,): the
    sensor's channels and the flight software's rate from its codes (adcs.fsw.measurement)."""
    n, t = len(keys), len(times_s)
    omega_b = np.broadcast_to(np.asarray(omega_b, dtype=float), (t, 3))
    omega_b_dot = np.zeros((t, 3)) if omega_b_dot is None else np.broadcast_to(np.asarray(omega_b_dot, float), (t, 3))
    params, calibration = gyro_from_config(cfg, n), gyro_calibration_from_config(cfg, n)
    record = allocate(GyroRecord, GYRO_CHANNELS, n, t, 3)
    rate = allocate(GyroRateRecord, GYRO_RATE_CHANNELS, n, t, 3)
    for b in range(n):
        for k in range(t):
            gyro_measure_into(params, b, k, k, float(times_s[k]), keys[b],
                              np.ascontiguousarray(omega_b[k]), np.ascontiguousarray(omega_b_dot[k]), record)
            gyro_rate_into(calibration, b, k, record, rate)
    return namedtuple("Read", record._fields + rate._fields)(*record, *rate)


def test_the_adis16251_preset_has_the_reference_values_and_a_bare_gyro_has_no_error():
    bare = GyroConfig()
    assert (bare.noise_std_deg_s, bare.in_run_bias_std_deg_s, bare.on_off_bias_std_deg_s) == (0.0, 0.0, 0.0)
    assert bare.scale_factor_error == (0.0, 0.0, 0.0) and bare.lsb_deg_s == 0.00458  # the part's converter stays
    cfg = GyroConfig(preset="adis16251")
    assert (cfg.noise_std_deg_s, cfg.in_run_bias_std_deg_s, cfg.on_off_bias_std_deg_s) == (0.0064, 0.07, 0.025)
    assert (cfg.on_off_hold_s, cfg.lsb_deg_s, cfg.range_deg_s, cfg.bartlett_n) == (3000.0, 0.00458, 20.0, 32)
    p = gyro_from_config(cfg, 2)
    assert p.noise_std_rad_s.shape == (2, 3) and p.group_delay_s.shape == (2,)
    np.testing.assert_allclose(p.lsb_rad_s, LSB, rtol=1e-15)
    np.testing.assert_array_equal(p.max_counts, 4366)  # floor(20 / 0.00458)
    np.testing.assert_allclose(p.group_delay_s, DELAY, rtol=1e-15)
    np.testing.assert_allclose(p.scale_factor, 1.01, rtol=1e-15)


def test_channels_name_the_record_fields():
    assert GyroRecord._fields == tuple(c.name for c in GYRO_CHANNELS)
    rec = allocate(GyroRecord, GYRO_CHANNELS, 2, 5, 3)
    assert rec.gyro_counts.shape == (2, 5, 3) and rec.gyro_valid.shape == (2, 5)


def test_noise_off_returns_truth_delayed_up_to_half_an_lsb():
    rng = np.random.default_rng(1)
    omega = rng.uniform(-15, 15, (400, 3)) * DEG
    omega_dot = rng.uniform(-1, 1, (400, 3)) * DEG
    rec = _fly(GyroConfig(preset="adis16251", **QUIET), member_keys(0, [0]), np.arange(400.0), omega, omega_dot)
    meas = rec.omega_b_meas[0]
    assert np.max(np.abs(meas - (omega - DELAY * omega_dot))) <= 0.5 * LSB * (1 + 1e-9)
    # negative control: the delay term D domega/dt (up to 0.12 deg/s) is really applied
    assert np.mean(np.abs(meas - omega) > LSB) > 0.5
    np.testing.assert_array_equal(rec.omega_b_true[0], omega)
    np.testing.assert_array_equal(rec.gyro_valid[0], 1.0)
    np.testing.assert_array_equal(rec.gyro_bias_b[0], 0.0)


def test_quantisation_step_is_0p00458_deg_s():
    omega = np.linspace(-0.1, 0.1, 4001)[:, None] * np.ones(3) * DEG
    rec = _fly(GyroConfig(preset="adis16251", **QUIET), member_keys(0, [0]), np.zeros(len(omega)), omega)
    meas = rec.omega_b_meas[0, :, 0]
    counts = meas / LSB
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-9)
    np.testing.assert_allclose(np.diff(np.unique(meas)) / DEG, 0.00458, rtol=1e-9)
    assert np.max(np.abs(meas - omega[:, 0])) <= 0.5 * LSB * (1 + 1e-9)


def test_saturation_at_20_deg_s():
    """The output code saturates at the largest code within the range, floor(20 / 0.00458) = 4366."""
    omega = np.array([[19.99, -19.99, 20.5], [-20.5, 50.0, -300.0]]) * DEG
    rec = _fly(GyroConfig(preset="adis16251", **QUIET), member_keys(0, [0]), [0.0, 1.0], omega)
    meas = rec.omega_b_meas[0] / DEG
    np.testing.assert_allclose(meas[0, :2], [19.99, -19.99], atol=0.5 * 0.00458)
    np.testing.assert_array_equal(rec.gyro_counts[0, 0, 2], 4366)
    np.testing.assert_array_equal(rec.gyro_counts[0, 1], [-4366, 4366, -4366])
    np.testing.assert_allclose(meas[1], np.array([-1, 1, -1]) * 4366 * 0.00458, rtol=1e-12)


def test_scale_factor_error_scales_the_reading():
    cfg = GyroConfig(preset="adis16251", **{**QUIET, "scale_factor_error": (0.01, -0.02, 0.0)})
    rec = _fly(cfg, member_keys(0, [0]), [0.0], np.array([10.0, 10.0, -10.0]) * DEG)
    np.testing.assert_allclose(rec.omega_b_meas[0, 0] / DEG, [10.1, 9.8, -10.0], atol=0.5 * 0.00458)


def test_a_believed_scale_factor_equal_to_the_truth_inverts_it():
    """Noise and biases off: the flight software's conversion lsb n / G_bel with G_bel = G_s
    returns the rate to the quantisation (half an LSB, divided by G_s); unstated, the error is
    the scale factor's; the report lists it only when unstated."""
    error = (0.01, -0.02, 0.03)
    omega = np.random.default_rng(3).uniform(-15.0, 15.0, (200, 3)) * DEG
    stated = GyroConfig(preset="adis16251", **{**QUIET, "scale_factor_error": error, "believed_scale_factor_error": error})
    rec = _fly(stated, member_keys(0, [0]), np.arange(200.0), omega)
    assert np.all(np.abs(rec.omega_b_meas[0] - omega) <= 0.5 * LSB / (1.0 + np.array(error)) * (1 + 1e-9))
    unstated = _fly(stated.model_copy(update={"believed_scale_factor_error": None}), member_keys(0, [0]),
                    np.arange(200.0), omega)
    np.testing.assert_allclose(unstated.omega_b_meas[0] - omega, np.array(error) * omega, atol=0.5 * LSB * 1.0001)
    assert uncalibrated(stated) == {} and list(uncalibrated(stated.model_copy(
        update={"believed_scale_factor_error": None}))) == ["scale_factor_error"]


@pytest.mark.parametrize("n", [2, 8, 32, 128])
@pytest.mark.parametrize("ts", [TS, 11.71875e-3])
def test_bartlett_closed_form_equals_the_dft_of_its_taps(n, ts):
    taps = bartlett_taps(n)
    assert taps.shape == (2 * n - 1,)
    np.testing.assert_allclose(taps.sum(), 1.0, rtol=1e-14)
    np.testing.assert_allclose(taps, taps[::-1], rtol=0, atol=1e-17)
    j = np.arange(2 * n - 1)
    np.testing.assert_allclose(np.sum(taps * j) * ts, bartlett_group_delay_s(n, ts), rtol=1e-13)
    f = np.array([0.0, 0.1, 0.5, 1.664, 2.55, 5.0, 1.0 / (n * ts), 20.0, 37.3, 100.0, 1.0 / ts])
    dft = np.abs(np.exp(-2j * np.pi * np.outer(f, j) * ts) @ taps)
    np.testing.assert_allclose(bartlett_response(f, n, ts), dft, rtol=1e-9, atol=1e-12)


def test_bartlett_response_of_the_chosen_setting():
    """N = 32 at 256 Hz: a null at 1 / (N ts) = 8 Hz, |H| = 0.87 at the reference's quoted fc = 1.664 Hz,
    half power (1/sqrt 2) at 2.55 Hz, and 5e-4 droop at the 0.1 Hz control bandwidth."""
    h = bartlett_response(np.array([8.0, 1.664, 2.5525, 0.1]), 32, TS)
    assert h[0] < 1e-20
    np.testing.assert_allclose(h[1:], [0.8656, 2 ** -0.5, 0.99949], atol=2e-4)


def test_first_order_delay_is_the_filter_on_slow_motion():
    """The kernel's omega - D domega/dt against the 63-tap filter run on densely sampled truth."""
    taps, j = bartlett_taps(32), np.arange(63)
    t = 10.0  # rates 7, -5, 10.5 deg/s: inside the range
    # a ramp: exact
    a, c = np.array([3.0, -2.0, 0.5]) * DEG, np.array([0.4, -0.3, 1.0]) * DEG
    fir = np.sum(taps[:, None] * (a + c * (t - j[:, None] * TS)), axis=0)
    np.testing.assert_allclose(fir, a + c * t - DELAY * c, rtol=1e-13)
    rec = _fly(GyroConfig(preset="adis16251", **QUIET), member_keys(0, [0]), [t], a + c * t, c)
    assert np.max(np.abs(rec.omega_b_meas[0, 0] - fir)) <= 0.5 * LSB * (1 + 1e-9)
    # a 5 deg/s sinusoid at 0.1 Hz: off by the docstring's (D^2 + sigma^2)/2 |d2omega/dt2|, to 1 %
    amp, w = 5.0 * DEG, 2 * np.pi * 0.1
    ts = t + np.linspace(0.0, 10.0, 101)
    fir = np.array([np.sum(taps * amp * np.sin(w * (tk - j * TS))) for tk in ts])
    first = amp * np.sin(w * ts) - DELAY * amp * w * np.cos(w * ts)
    sigma2 = np.sum(taps * (j - 31.0) ** 2) * TS**2
    bound = (DELAY**2 + sigma2) / 2 * w**2 * amp
    assert 0.9 * bound <= np.max(np.abs(fir - first)) <= 1.01 * bound  # the neglected term is that size
    assert np.max(np.abs(fir - amp * np.sin(w * ts))) > 10 * bound  # without the delay it is much worse


def test_white_noise_statistics():
    sigma = 0.0064 * DEG
    keys = member_keys(11, range(48))
    omega = np.array([0.3, -1.0, 2.0]) * DEG
    fine = GyroConfig(preset="adis16251", **{**QUIET, "noise_std_deg_s": 0.0064, "lsb_deg_s": 1e-14})
    codes = _fly(fine, keys, np.arange(500.0), omega).gyro_counts  # read at the sensor's own (fine) LSB
    err = (codes * fine.lsb_deg_s * DEG - omega).reshape(-1, 3)
    n = err.shape[0]
    assert np.all(np.abs(err.mean(axis=0)) < 4 * sigma / np.sqrt(n))
    np.testing.assert_allclose(err.std(axis=0), sigma, rtol=4 / np.sqrt(2 * n))
    assert np.unique(err).size == err.size  # every (member, frame, axis) uses a draw of its own
    # with the reference LSB the variance adds the quantisation's LSB^2 / 12 (Sheppard)
    err = (_fly(GyroConfig(preset="adis16251", **{**QUIET, "noise_std_deg_s": 0.0064}), keys, np.arange(500.0), omega).omega_b_meas
           - omega).reshape(-1, 3)
    expected = np.sqrt(sigma**2 + LSB**2 / 12)
    assert np.all(np.abs(err.mean(axis=0)) < 4 * expected / np.sqrt(n))
    np.testing.assert_allclose(err.std(axis=0), expected, rtol=4 / np.sqrt(2 * n))
    # the axes draw independently, and successive frames too (the filter window is 0.25 s of the 1 s frame)
    corr = np.corrcoef(err.T)
    assert np.all(np.abs(corr[np.triu_indices(3, 1)]) < 4 / np.sqrt(n))
    e = err.reshape(48, 500, 3)
    lag1 = np.mean(e[:, 1:] * e[:, :-1]) / np.mean(e * e)
    assert abs(lag1) < 4 / np.sqrt(e[:, 1:].size)


def test_in_run_bias_is_constant_per_member_with_the_reference_std():
    sigma = 0.07 * DEG
    keys = member_keys(3, range(3000))
    cfg = GyroConfig(preset="adis16251", **{**QUIET, "in_run_bias_std_deg_s": 0.07})
    rec = _fly(cfg, keys, [0.0, 7000.0], np.zeros(3))
    bias = rec.gyro_bias_b
    np.testing.assert_array_equal(bias[:, 0], bias[:, 1])  # the same over the run, across hold intervals
    b = bias[:, 0].ravel()
    assert abs(b.mean()) < 4 * sigma / np.sqrt(b.size)
    np.testing.assert_allclose(b.std(), sigma, rtol=4 / np.sqrt(2 * b.size))
    assert np.max(np.abs(rec.omega_b_meas - bias)) <= 0.5 * LSB * (1 + 1e-9)  # the reading carries it


def test_on_off_bias_is_held_for_3000_s_then_redrawn():
    sigma = 0.025 * DEG
    cfg = GyroConfig(preset="adis16251", **{**QUIET, "on_off_bias_std_deg_s": 0.025})
    times = [0.0, 1.0, 1500.0, 2999.0, 3000.0, 3001.0, 5999.0, 6000.0]
    bias = _fly(cfg, member_keys(5, range(4)), times, np.zeros(3)).gyro_bias_b
    for seg in ([0, 1, 2, 3], [4, 5, 6]):
        assert np.all(bias[:, seg] == bias[:, seg[:1]])
    assert np.all(bias[:, 3] != bias[:, 4]) and np.all(bias[:, 6] != bias[:, 7])
    # statistics over members and hold intervals (one frame per interval)
    bias = _fly(cfg, member_keys(6, range(200)), 3000.0 * np.arange(30) + 17.0, np.zeros(3)).gyro_bias_b
    b = bias.ravel()
    assert abs(b.mean()) < 4 * sigma / np.sqrt(b.size)
    np.testing.assert_allclose(b.std(), sigma, rtol=4 / np.sqrt(2 * b.size))
    lag1 = np.mean(bias[:, 1:] * bias[:, :-1]) / np.mean(bias * bias)
    assert abs(lag1) < 4 / np.sqrt(bias[:, 1:].size)  # intervals are independent draws


def test_reading_is_gain_times_rate_plus_bias():
    cfg = GyroConfig(preset="adis16251", noise_std_deg_s=0.0, scale_factor_error=(0.01, 0.02, -0.03))
    omega = np.array([1.0, -2.0, 3.0]) * DEG
    rec = _fly(cfg, member_keys(2, range(5)), [0.0, 4000.0], omega)
    g = np.array([1.01, 1.02, 0.97])
    assert np.max(np.abs(rec.omega_b_meas - g * (omega + rec.gyro_bias_b))) <= 0.5 * LSB * (1 + 1e-9)
    assert np.all(np.abs(rec.gyro_bias_b) > 0)


def test_draws_are_reproducible_per_member_and_differ_between_members():
    cfg, times, omega = GyroConfig(preset="adis16251"), np.arange(50.0), np.array([0.1, 0.2, 0.3]) * DEG
    keys = member_keys(42, range(4))
    a = _fly(cfg, keys, times, omega)
    b = _fly(cfg, keys, times, omega)
    np.testing.assert_array_equal(a.omega_b_meas, b.omega_b_meas)
    # member 2 flown alone draws what it draws in the batch
    alone = _fly(cfg, member_keys(42, [2]), times, omega)
    np.testing.assert_array_equal(alone.omega_b_meas[0], a.omega_b_meas[2])
    for m in range(1, 4):
        assert np.all(a.gyro_bias_b[m, 0] != a.gyro_bias_b[0, 0])
        assert np.mean(a.omega_b_meas[m] != a.omega_b_meas[0]) > 0.9
    other_seed = _fly(cfg, member_keys(43, range(4)), times, omega)
    assert np.all(other_seed.gyro_bias_b[:, 0] != a.gyro_bias_b[:, 0])


def test_no_gyros_give_no_reading():
    none, full = gyro_from_config(None, 3), gyro_from_config(GyroConfig(preset="adis16251"), 3)
    assert [a.shape for a in none] == [a.shape for a in full]
    np.testing.assert_array_equal(none.enabled, 0.0)
    rec = _fly(None, member_keys(0, range(3)), [0.0, 1.0], np.array([0.1, 0.2, 0.3]))
    np.testing.assert_array_equal(rec.gyro_valid, 0.0)
    np.testing.assert_array_equal(rec.omega_b_meas, 0.0)
    np.testing.assert_array_equal(rec.omega_b_true, np.broadcast_to([0.1, 0.2, 0.3], (3, 2, 3)))


@pytest.mark.parametrize("bad", [
    {"bartlett_n": 24}, {"bartlett_n": 1}, {"bartlett_n": 256}, {"sample_time_ms": 4.5}, {"sample_time_ms": 3.0},
    {"sample_time_ms": 13.672}, {"noise_std_deg_s": -1e-3}, {"on_off_hold_s": 0.0}, {"range_deg_s": 0.001},
    {"scale_factor_error": (0.6, 0, 0)}, {"lsb_deg_s": 0.0}, {"bias_deg_s": 0.1},
])
def test_config_refuses_bad_values(bad):
    with pytest.raises(ValidationError):
        GyroConfig(preset="adis16251", **bad)


@pytest.mark.parametrize("ts_ms", [3.906, 3.90625, 5.859, 7.812, 9.765, 11.718, 11.71875])
def test_config_accepts_the_adis16251_sample_times(ts_ms):
    cfg = GyroConfig(preset="adis16251", sample_time_ms=ts_ms, bartlett_n=4)
    np.testing.assert_allclose(gyro_from_config(cfg, 1).group_delay_s, 3 * ts_ms * 1e-3, rtol=1e-15)
