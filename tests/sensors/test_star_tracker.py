"""Star tracker: exact without noise, 70 arcsec per body axis with it, sun and Earth exclusions."""

import numpy as np
import pytest
from pydantic import ValidationError
from scipy.spatial.transform import Rotation

from adcs.core.attitude import error_quaternion, quat_to_axis_angle
from adcs.core.channels import allocate
from adcs.core.noise import member_keys
from adcs.core.units import ARCSEC, DEG
from adcs.sensors.star_tracker import (
    STAR_TRACKER_CHANNELS,
    StarTrackerConfig,
    StarTrackerRecord,
    star_tracker_from_config,
    star_tracker_measure_into,
)

R_ORBIT = 7000e3
EARTH_DISC = np.arcsin(6378137.0 / R_ORBIT)  # 65.66 deg seen from 7000 km
QUIET = dict(noise_std_arcsec=(0.0, 0.0, 0.0))


def _fly(cfg, keys, q_bi, r_i_m=(0.0, 0.0, 0.0), sun_i=(0.0, 0.0, 0.0)):
    """Record of len(keys) members over T frames; q_bi, r_i_m, sun_i (T, ...) or one row."""
    q_bi = np.atleast_2d(np.asarray(q_bi, float))
    t = q_bi.shape[0]
    r_i_m = np.broadcast_to(np.asarray(r_i_m, float), (t, 3))
    sun_i = np.broadcast_to(np.asarray(sun_i, float), (t, 3))
    params = star_tracker_from_config(cfg, len(keys))
    record = allocate(StarTrackerRecord, STAR_TRACKER_CHANNELS, len(keys), t, 3)
    for b in range(len(keys)):
        for k in range(t):
            star_tracker_measure_into(params, b, k, k, keys[b], np.ascontiguousarray(q_bi[k]),
                                      np.ascontiguousarray(r_i_m[k]), np.ascontiguousarray(sun_i[k]), record)
    return record


def _positive_eta(q):
    return np.where(q[..., 3:4] < 0, -q, q)


def _rotation_vectors(q_meas, q_bi):
    """Rotation vectors (body axes) of q_meas (x) q_bi^-1, rad."""
    axis, angle = quat_to_axis_angle(error_quaternion(q_meas, q_bi))
    return axis * angle[..., None]


def test_channels_name_the_record_fields():
    assert StarTrackerRecord._fields == tuple(c.name for c in STAR_TRACKER_CHANNELS)


def test_noise_off_returns_the_true_attitude():
    q = Rotation.random(200, random_state=1).as_quat()
    rec = _fly(StarTrackerConfig(**QUIET), member_keys(0, [0]), q)
    np.testing.assert_allclose(rec.q_bi_meas[0], _positive_eta(q), rtol=0, atol=4e-16)
    assert np.any(q[:, 3] < 0)  # some inputs had eta < 0 and came back with the sign flipped
    assert np.all(rec.q_bi_meas[0, :, 3] >= 0)
    assert np.all(rec.st_error[0] < 1e-14)
    np.testing.assert_array_equal(rec.st_valid[0], 1.0)


@pytest.mark.parametrize("sigma_arcsec", [(70.0, 70.0, 70.0), (10.0, 70.0, 200.0)])
def test_noise_is_a_small_rotation_with_the_configured_std_per_body_axis(sigma_arcsec):
    sigma = np.array(sigma_arcsec) * ARCSEC
    keys = member_keys(7, range(60))
    q = Rotation.random(300, random_state=2).as_quat()
    rec = _fly(StarTrackerConfig(noise_std_arcsec=sigma_arcsec), keys, q)
    theta = _rotation_vectors(rec.q_bi_meas, q[None]).reshape(-1, 3)
    n = theta.shape[0]
    assert np.all(np.abs(theta.mean(axis=0)) < 4 * sigma / np.sqrt(n))
    np.testing.assert_allclose(theta.std(axis=0), sigma, rtol=4 / np.sqrt(2 * n))
    corr = np.corrcoef(theta.T)  # the axes draw independently, each (member, frame, axis) a draw of its own
    assert np.unique(theta).size == theta.size
    assert np.all(np.abs(corr[np.triu_indices(3, 1)]) < 4 / np.sqrt(n))
    np.testing.assert_allclose(np.linalg.norm(rec.q_bi_meas, axis=-1), 1.0, atol=1e-15)
    assert np.all(rec.q_bi_meas[..., 3] >= 0)
    np.testing.assert_allclose(rec.st_error.ravel(), np.linalg.norm(theta, axis=1), rtol=1e-7, atol=1e-12)
    if len(set(sigma_arcsec)) == 1:  # |theta| is chi with 3 degrees of freedom: mean 2 sqrt(2/pi) sigma
        err = rec.st_error.ravel()
        np.testing.assert_allclose(err.mean(), 2 * np.sqrt(2 / np.pi) * sigma[0], rtol=4 * 0.422 / np.sqrt(n))  # std/mean of chi_3: 0.422


def test_draws_are_reproducible_per_member_and_differ_between_members():
    q = Rotation.random(40, random_state=3).as_quat()
    keys = member_keys(42, range(4))
    a, b = _fly(StarTrackerConfig(), keys, q), _fly(StarTrackerConfig(), keys, q)
    np.testing.assert_array_equal(a.q_bi_meas, b.q_bi_meas)
    alone = _fly(StarTrackerConfig(), member_keys(42, [1]), q)
    np.testing.assert_array_equal(alone.q_bi_meas[0], a.q_bi_meas[1])
    for m in range(1, 4):
        assert np.all(np.any(a.q_bi_meas[m] != a.q_bi_meas[0], axis=-1))


def _sky(c_bi, boresight_b, angle_deg, rng):
    """An inertial unit vector at angle_deg from the boresight, for the attitude C_bi."""
    u = boresight_b / np.linalg.norm(boresight_b)
    p = np.cross(u, rng.normal(size=3))
    p /= np.linalg.norm(p)
    a = np.radians(angle_deg)
    return c_bi.T @ (np.cos(a) * u + np.sin(a) * p)


@pytest.mark.parametrize("boresight", [(0.0, 0.0, 1.0), (1.0, -2.0, 0.5)])
def test_sun_exclusion(boresight):
    rng = np.random.default_rng(4)
    cfg = StarTrackerConfig(boresight_b=boresight)  # sun exclusion 30 deg
    angles = [0.0, 10.0, 29.9, 30.1, 45.0, 90.0, 179.0]
    rot = Rotation.random(len(angles), random_state=rng)
    sun = np.array([_sky(c, np.array(boresight), a, rng) for c, a in zip(_c_all(rot), angles)])
    rec = _fly(cfg, member_keys(0, [0]), rot.as_quat(), sun_i=sun)
    np.testing.assert_array_equal(rec.st_valid[0], [0, 0, 0, 1, 1, 1, 1])
    assert np.all(rec.q_bi_meas[0, :3] == 0) and np.all(rec.st_error[0, :3] == 0)
    assert np.all(rec.st_error[0, 3:] > 0)


def _c_all(rot):
    return rot.as_matrix().swapaxes(-1, -2)  # C (adcs.core.attitude) = R^T of scipy


@pytest.mark.parametrize("boresight", [(0.0, 0.0, 1.0), (0.0, 1.0, 0.0)])
def test_earth_exclusion_from_the_limb(boresight):
    """Excluded within 20 deg of the limb: angle to nadir < asin(R/|r|) + 20 deg (85.66 deg at 7000 km)."""
    rng = np.random.default_rng(5)
    limb = np.degrees(EARTH_DISC) + 20.0
    angles = [0.0, 40.0, limb - 0.1, limb + 0.1, 120.0, 180.0]
    rot = Rotation.random(len(angles), random_state=rng)
    nadir = np.array([_sky(c, np.array(boresight), a, rng) for c, a in zip(_c_all(rot), angles)])
    rec = _fly(StarTrackerConfig(boresight_b=boresight), member_keys(0, [0]), rot.as_quat(), r_i_m=-R_ORBIT * nadir)
    np.testing.assert_array_equal(rec.st_valid[0], [0, 0, 0, 1, 1, 1])
    # a wider margin excludes more; a far orbit shrinks the disc
    rec = _fly(StarTrackerConfig(boresight_b=boresight, earth_exclusion_deg=40.0), member_keys(0, [0]),
               rot.as_quat(), r_i_m=-R_ORBIT * nadir)
    np.testing.assert_array_equal(rec.st_valid[0], [0, 0, 0, 0, 1, 1])
    rec = _fly(StarTrackerConfig(boresight_b=boresight), member_keys(0, [0]), rot.as_quat(), r_i_m=-42164e3 * nadir)
    np.testing.assert_array_equal(rec.st_valid[0], [0, 1, 1, 1, 1, 1])  # GEO: disc 8.7 deg + 20


def test_sun_and_earth_both_clear_is_valid_and_zero_vectors_exclude_nothing():
    q = np.array([0.0, 0.0, 0.0, 1.0])  # boresight +Z along inertial +Z
    rec = _fly(StarTrackerConfig(), member_keys(0, [0]), q, r_i_m=(0.0, 0.0, R_ORBIT), sun_i=(1.0, 0.0, 0.0))
    assert rec.st_valid[0, 0] == 1.0  # zenith pointing, sun 90 deg away
    rec = _fly(StarTrackerConfig(), member_keys(0, [0]), q)  # free space: zero position and sun
    assert rec.st_valid[0, 0] == 1.0
    rec = _fly(StarTrackerConfig(), member_keys(0, [0]), q, r_i_m=(0.0, 0.0, -R_ORBIT))  # nadir pointing
    assert rec.st_valid[0, 0] == 0.0


def test_no_star_tracker_gives_no_output():
    none, full = star_tracker_from_config(None, 3), star_tracker_from_config(StarTrackerConfig(), 3)
    assert [a.shape for a in none] == [a.shape for a in full]
    rec = _fly(None, member_keys(0, range(3)), [0.0, 0.0, 0.0, 1.0])
    np.testing.assert_array_equal(rec.st_valid, 0.0)
    np.testing.assert_array_equal(rec.q_bi_meas, 0.0)


def test_defaults():
    p = star_tracker_from_config(StarTrackerConfig(boresight_b=(0.0, 0.0, 2.0)), 2)
    np.testing.assert_allclose(p.noise_std_rad, 70.0 * ARCSEC, rtol=1e-15)
    np.testing.assert_array_equal(p.boresight_b, [[0.0, 0.0, 1.0]] * 2)
    np.testing.assert_allclose(p.sun_exclusion_rad, 30 * DEG)
    np.testing.assert_allclose(p.earth_exclusion_rad, 20 * DEG)


@pytest.mark.parametrize("bad", [
    {"noise_std_arcsec": (70.0, -1.0, 70.0)}, {"boresight_b": (0.0, 0.0, 0.0)}, {"sun_exclusion_deg": -1.0},
    {"sun_exclusion_deg": 180.0}, {"earth_exclusion_deg": 200.0}, {"accuracy_arcsec": 70.0},
])
def test_config_refuses_bad_values(bad):
    with pytest.raises(ValidationError):
        StarTrackerConfig(**bad)
