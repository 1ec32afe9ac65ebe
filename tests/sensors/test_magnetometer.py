"""Magnetometer: counts against the reading model, the believed calibration, noise, availability."""

from collections import namedtuple

import numpy as np
import pytest
from pydantic import ValidationError
from scipy.spatial.transform import Rotation

from adcs.core.channels import allocate
from adcs.core.noise import member_keys
from adcs.core.units import DEG
from adcs.fsw.measurement import (
    MAGNETIC_FIELD_CHANNELS,
    MagneticFieldRecord,
    magnetometer_calibration_from_config,
    magnetometer_field_into,
)
from adcs.sensors.magnetometer import (
    MAGNETOMETER_CHANNELS,
    MagnetometerConfig,
    MagnetometerRecord,
    magnetometer_from_config,
    magnetometer_measure_into,
    misalignment_matrix,
    uncalibrated,
)

UT = 1e-6  # tesla per uT
QUIET = dict(noise_std_counts=(0.0, 0.0, 0.0), available_fraction=1.0)
MOUNT = Rotation.from_euler("xyz", [20.0, -35.0, 110.0], degrees=True)


def _c(rotation):
    """C (passive, adcs.core.attitude convention) of a scipy rotation: its matrix transposed."""
    return rotation.as_matrix().swapaxes(-1, -2)


def _mount_q():
    return tuple(MOUNT.as_quat())  # scalar last, as ours; C(q) = R^T


def _fly(cfg, keys, times_s, q_bi, b_i_t):
    """Record of len(keys) members over the frames at times_s; q_bi (T, 4), b_i_t (T, 3): the
    sensor's channels and the flight software's field from its counts (adcs.fsw.measurement)."""
    n, t = len(keys), len(times_s)
    q_bi = np.broadcast_to(np.asarray(q_bi, float), (t, 4))
    b_i_t = np.broadcast_to(np.asarray(b_i_t, float), (t, 3))
    params, calibration = magnetometer_from_config(cfg, n), magnetometer_calibration_from_config(cfg, n)
    record = allocate(MagnetometerRecord, MAGNETOMETER_CHANNELS, n, t, 3)
    field = allocate(MagneticFieldRecord, MAGNETIC_FIELD_CHANNELS, n, t, 3)
    for b in range(n):
        for k in range(t):
            magnetometer_measure_into(params, b, k, k, float(times_s[k]), keys[b], np.ascontiguousarray(q_bi[k]),
                                      np.ascontiguousarray(b_i_t[k]), record)
            magnetometer_field_into(calibration, b, k, record, field)
    return namedtuple("Read", record._fields + field._fields)(*record, *field)


def _orbit_like(n, seed):
    """Random attitudes and inertial fields of 20-45 uT."""
    rng = np.random.default_rng(seed)
    rot = Rotation.random(n, random_state=rng)
    field = rng.normal(size=(n, 3))
    field *= (rng.uniform(20, 45, n) / np.linalg.norm(field, axis=1))[:, None] * UT
    return rot, field


def test_channels_name_the_record_fields():
    assert MagnetometerRecord._fields == tuple(c.name for c in MAGNETOMETER_CHANNELS)


def test_misalignment_matrix_is_the_small_rotation():
    theta = np.array([0.5, -0.5, 0.5])
    np.testing.assert_allclose(misalignment_matrix(theta), _c(Rotation.from_rotvec(theta * DEG)), atol=1e-15)
    np.testing.assert_array_equal(misalignment_matrix([0, 0, 0]), np.eye(3))


def test_counts_follow_the_reading_model():
    """M = round(G A (C_sb C_bi b_i + D)), built here independently with scipy."""
    cfg = MagnetometerConfig(preset="gnb_magnetometer", **QUIET, mounting_q_sb=_mount_q())
    rot, field = _orbit_like(300, 1)
    rec = _fly(cfg, member_keys(0, [0]), np.arange(300.0), rot.as_quat(), field)
    b_b = np.einsum("nij,nj->ni", _c(rot), field)
    np.testing.assert_allclose(rec.b_b_true[0], b_b, rtol=1e-12, atol=1e-18)
    a = _c(Rotation.from_rotvec(np.array(cfg.misalignment_deg) * DEG))
    s = b_b @ _c(MOUNT).T / UT + np.array(cfg.bias_ut)
    expected = np.floor(np.array(cfg.gain_counts_per_ut) * (s @ a.T) + 0.5)
    np.testing.assert_array_equal(rec.mag_counts[0], expected)
    assert np.all(np.linalg.norm(rec.mag_counts[0], axis=1) > 190)  # a 20-45 uT field at 10-20 counts/uT


def test_noise_off_calibration_round_trips_within_half_a_count_per_gain():
    for misalignment in [(0.0, 0.0, 0.0), (0.5, -0.5, 0.5)]:
        cfg = MagnetometerConfig(preset="gnb_magnetometer", **QUIET, mounting_q_sb=_mount_q(), misalignment_deg=misalignment,
                                 believed_misalignment_deg=misalignment, believed_bias_ut=(1.0, -1.0, 0.5))  # calibrated
        rot, field = _orbit_like(2000, 2)
        rec = _fly(cfg, member_keys(0, [0]), np.arange(2000.0), rot.as_quat(), field)
        half = 0.5 / np.array(cfg.gain_counts_per_ut) * UT  # half a count per axis, tesla
        err_s = (rec.b_b_meas[0] - rec.b_b_true[0]) @ _c(MOUNT).T  # in the nominal sensor axes
        bound = np.abs(np.linalg.inv(misalignment_matrix(misalignment))) @ half  # A^-1 mixes the axes
        assert np.all(np.abs(err_s) <= bound * (1 + 1e-9))
        assert np.all(np.linalg.norm(err_s, axis=1) <= np.linalg.norm(half) * (1 + 1e-9))
        assert np.all(np.max(np.abs(err_s), axis=0) > 0.8 * half)  # negative control: quantisation is there


def test_believed_bias_offset_appears_in_the_field():
    """A believed bias 1 uT above the truth on sensor x reads 1 uT low along that axis."""
    true_bias = (1.0, -1.0, 0.5)
    cfg = MagnetometerConfig(preset="gnb_magnetometer", **QUIET, mounting_q_sb=_mount_q(), bias_ut=true_bias, believed_bias_ut=(2.0, -1.0, 0.5),
                             believed_misalignment_deg=(0.5, -0.5, 0.5))  # the true (default) misalignment, calibrated
    rot, field = _orbit_like(500, 3)
    rec = _fly(cfg, member_keys(0, [0]), np.arange(500.0), rot.as_quat(), field)
    err_b = rec.b_b_meas[0] - rec.b_b_true[0]
    expected_b = _c(MOUNT).T @ np.array([-1.0, 0.0, 0.0]) * UT
    quant = np.linalg.norm(0.5 / np.array(cfg.gain_counts_per_ut)) * UT
    assert np.all(np.linalg.norm(err_b - expected_b, axis=1) <= quant * (1 + 1e-9))
    np.testing.assert_allclose(np.linalg.norm(err_b, axis=1), 1.0 * UT, atol=quant)


def test_believed_gain_error_scales_the_field():
    cfg = MagnetometerConfig(preset="gnb_magnetometer", **QUIET, misalignment_deg=(0, 0, 0), believed_gain_counts_per_ut=(20.4, 20.0, 10.0),
                             believed_bias_ut=(1.0, -1.0, 0.5))  # the true (default) bias, calibrated
    rot, field = _orbit_like(300, 4)
    rec = _fly(cfg, member_keys(0, [0]), np.arange(300.0), rot.as_quat(), field)
    d = np.array(cfg.bias_ut) * UT
    meas, true = rec.b_b_meas[0], rec.b_b_true[0]  # mounting identity: body = sensor axes
    np.testing.assert_allclose(meas[:, 0], (true[:, 0] + d[0]) / 1.02 - d[0], rtol=0, atol=0.5 / 20.4 * UT * (1 + 1e-9))
    np.testing.assert_allclose(meas[:, 1:], true[:, 1:], rtol=0, atol=0.5 / 10.0 * UT * (1 + 1e-9))


def test_uncalibrated_misalignment_rotates_the_field():
    """Believed A = 1 while the truth is rotated by theta: a field normal to theta turns by |theta|."""
    theta = np.array([0.5, -0.5, 0.5])
    cfg = MagnetometerConfig(preset="gnb_magnetometer", **QUIET, misalignment_deg=tuple(theta), believed_misalignment_deg=(0, 0, 0),
                             bias_ut=(0, 0, 0), gain_counts_per_ut=(2000.0, 2000.0, 1000.0),
                             believed_gain_counts_per_ut=(2000.0, 2000.0, 1000.0))
    rng = np.random.default_rng(5)
    v = np.cross(theta, rng.normal(size=(200, 3)))
    field = v / np.linalg.norm(v, axis=1)[:, None] * 40 * UT
    rec = _fly(cfg, member_keys(0, [0]), np.arange(200.0), [0, 0, 0, 1], field)
    meas = rec.b_b_meas[0]
    angle = np.arctan2(np.linalg.norm(np.cross(meas, field), axis=1), np.sum(meas * field, axis=1))
    np.testing.assert_allclose(angle, np.linalg.norm(theta) * DEG, atol=2e-5)  # 1/4000 uT in 40 uT: 1e-5 rad
    calibrated = _fly(cfg.model_copy(update={"believed_misalignment_deg": tuple(theta)}), member_keys(0, [0]),
                      np.arange(200.0), [0, 0, 0, 1], field).b_b_meas[0]
    assert np.max(np.linalg.norm(calibrated - field, axis=1)) < 1e-3 * UT


def test_noise_statistics_in_counts_and_tesla():
    sigma = np.array([1.0, 1.0, 3.0])
    cfg = MagnetometerConfig(preset="gnb_magnetometer", noise_std_counts=tuple(sigma), available_fraction=1.0, misalignment_deg=(0, 0, 0))
    keys = member_keys(9, range(40))
    field = np.array([12.3, -25.1, 30.7]) * UT
    rec = _fly(cfg, keys, np.arange(500.0), [0, 0, 0, 1], field)
    g = np.array(cfg.gain_counts_per_ut)
    continuous = g * (field / UT + np.array(cfg.bias_ut))
    err = (rec.mag_counts - continuous).reshape(-1, 3)
    n = err.shape[0]
    expected = np.sqrt(sigma**2 + 1.0 / 12.0)  # noise plus rounding to whole counts (Sheppard)
    assert np.all(np.abs(err.mean(axis=0)) < 4 * expected / np.sqrt(n))
    np.testing.assert_allclose(err.std(axis=0), expected, rtol=4 / np.sqrt(2 * n))
    corr = np.corrcoef(err.T)  # the axes draw independently
    assert np.all(np.abs(corr[np.triu_indices(3, 1)]) < 4 / np.sqrt(n))
    err_t = (rec.b_b_meas - field).reshape(-1, 3)
    np.testing.assert_allclose(err_t.std(axis=0), expected / g * UT, rtol=4 / np.sqrt(2 * n))


def test_availability_schedule_blanks_the_right_frames():
    cfg = MagnetometerConfig(preset="gnb_magnetometer")  # read for the first 8 s of every 10 s
    times = np.arange(40.0)
    rec = _fly(cfg, member_keys(1, range(2)), times, [0, 0, 0, 1], np.array([20.0, 5.0, -30.0]) * UT)
    read = (times % 10) < 8
    np.testing.assert_array_equal(rec.mag_valid, np.broadcast_to(read, (2, 40)).astype(float))
    assert np.all(rec.mag_counts[:, ~read] == 0) and np.all(rec.b_b_meas[:, ~read] == 0)
    assert np.all(np.abs(rec.b_b_meas[:, read]) > 1 * UT)
    assert np.all(rec.b_b_true[:, ~read, 0] == 20.0 * UT)  # truth recorded every frame
    odd = MagnetometerConfig(preset="gnb_magnetometer", availability_period_s=7.0, available_fraction=0.5)
    times = np.arange(0.0, 30.0, 0.5)
    rec = _fly(odd, member_keys(1, [0]), times, [0, 0, 0, 1], np.array([20.0, 5.0, -30.0]) * UT)
    np.testing.assert_array_equal(rec.mag_valid[0], ((times % 7.0) < 3.5).astype(float))


def test_draws_are_reproducible_per_member_and_differ_between_members():
    cfg = MagnetometerConfig(preset="gnb_magnetometer", noise_std_counts=(2.0, 2.0, 2.0), available_fraction=1.0)
    keys = member_keys(42, range(4))
    args = (np.arange(60.0), [0.1, 0.2, 0.3, 0.927362], np.array([20.0, 5.0, -30.0]) * UT)
    a, b = _fly(cfg, keys, *args), _fly(cfg, keys, *args)
    np.testing.assert_array_equal(a.mag_counts, b.mag_counts)
    alone = _fly(cfg, member_keys(42, [3]), *args)
    np.testing.assert_array_equal(alone.mag_counts[0], a.mag_counts[3])
    for m in range(1, 4):
        assert np.mean(a.mag_counts[m] != a.mag_counts[0]) > 0.5


def test_an_unstated_calibration_is_the_ideal_never_the_truth():
    """With no believed_* the flight software inverts the datasheet model (G_0, A = I, D = 0),
    whatever the truth: its tables do not move with the true errors, and the report lists them."""
    true = MagnetometerConfig(preset="gnb_magnetometer", misalignment_deg=(2.0, -1.0, 0.5), bias_ut=(3.0, 0.0, -1.0), gain_counts_per_ut=(21.0, 19.0, 10.5))
    p = magnetometer_calibration_from_config(true, 2)
    np.testing.assert_allclose(p.gain_counts_per_t, [[20e6, 20e6, 10e6]] * 2, rtol=1e-15)
    np.testing.assert_array_equal(p.bias_t, np.zeros((2, 3)))
    np.testing.assert_array_equal(p.misalignment_inv, np.broadcast_to(np.eye(3), (2, 3, 3)))
    assert sorted(uncalibrated(true)) == ["bias_ut", "gain_counts_per_ut", "misalignment_deg"]
    stated = true.model_copy(update={"believed_bias_ut": (3.0, 0.0, -1.0)})
    assert sorted(uncalibrated(stated)) == ["gain_counts_per_ut", "misalignment_deg"]


def test_an_uncalibrated_bias_reads_as_that_bias():
    """Noise off, no misalignment, a true bias D and no stated belief: b_meas - b_true = D (to a count)."""
    bias = (3.0, -2.0, 1.0)
    cfg = MagnetometerConfig(preset="gnb_magnetometer", **QUIET, misalignment_deg=(0, 0, 0), bias_ut=bias)
    rot, field = _orbit_like(500, 3)
    rec = _fly(cfg, member_keys(0, [0]), np.arange(500.0), rot.as_quat(), field)
    err = rec.b_b_meas[0] - rec.b_b_true[0]
    half = 0.5 / np.array(cfg.gain_counts_per_ut) * UT
    assert np.all(np.abs(err - np.array(bias) * UT) <= half * (1 + 1e-9))


def test_no_magnetometer_gives_no_reading():
    none, full = magnetometer_from_config(None, 3), magnetometer_from_config(MagnetometerConfig(preset="gnb_magnetometer"), 3)
    assert [a.shape for a in none] == [a.shape for a in full]
    rec = _fly(None, member_keys(0, range(3)), [0.0, 1.0], [0, 0, 0, 1], np.array([20.0, 5.0, -30.0]) * UT)
    np.testing.assert_array_equal(rec.mag_valid, 0.0)
    np.testing.assert_array_equal(rec.mag_counts, 0.0)
    np.testing.assert_allclose(rec.b_b_true[:, :, 2], -30.0 * UT)


@pytest.mark.parametrize("bad", [
    {"gain_counts_per_ut": (20.0, 0.0, 10.0)}, {"believed_gain_counts_per_ut": (20.0, -1.0, 10.0)},
    {"available_fraction": 0.0}, {"available_fraction": 1.2}, {"availability_period_s": 0.0},
    {"mounting_q_sb": (0.0, 0.0, 0.0, 2.0)}, {"misalignment_deg": (15.0, 0.0, 0.0)},
    {"believed_misalignment_deg": (0.0, -11.0, 0.0)}, {"gain": (1.0, 1.0, 1.0)}, {"bias_ut": (1.0, float("nan"), 0.0)},
])
def test_config_refuses_bad_values(bad):
    with pytest.raises(ValidationError):
        MagnetometerConfig(preset="gnb_magnetometer", **bad)
