"""EnvironmentTimeline built from a config: shapes, frames consistency, physical ranges."""

from datetime import datetime, timedelta

import numpy as np
import pytest

from adcs.environment import frames
from adcs.environment.config import EnvironmentConfig
from adcs.environment.precompute import precompute_environment


@pytest.fixture(scope="module")
def orbit_2024():
    cfg = EnvironmentConfig(orbit={"tle_name": "CANX-2 (2024"})
    return precompute_environment(cfg, np.arange(0.0, 5800.0, 1.0))


def test_shapes_and_read_only(orbit_2024):
    tl = orbit_2024
    n = tl.t_s.size
    assert tl.r_i_m.shape == tl.v_i_m_s.shape == tl.b_i_t.shape == tl.sun_i.shape == (n, 3)
    for a in (tl.sun_distance_m, tl.sunlit_fraction, tl.rho_kg_m3, tl.lat_deg, tl.lon_deg, tl.alt_m):
        assert a.shape == (n,)
    with pytest.raises(ValueError):
        tl.r_i_m[0, 0] = 0.0
    # TLE epoch 24244.87606713: 0.87606713 d = 75692.200032 s -> 21:01:32.200032 UTC
    assert abs((tl.epoch - datetime(2024, 8, 31, 21, 1, 32, 200032)).total_seconds()) < 1e-3


def test_physical_ranges(orbit_2024):
    tl = orbit_2024
    assert np.all((tl.alt_m > 550e3) & (tl.alt_m < 620e3))
    np.testing.assert_allclose(np.linalg.norm(tl.sun_i, axis=1), 1.0, atol=1e-14)
    assert np.all((tl.sunlit_fraction >= 0.0) & (tl.sunlit_fraction <= 1.0))
    assert len(tl.eclipse_windows()) >= 1
    assert np.all((tl.rho_kg_m3 > 5e-14) & (tl.rho_kg_m3 < 5e-13))
    assert np.all(np.abs(tl.lat_deg) <= 90.0) and np.all(np.abs(tl.lon_deg) <= 180.0)
    # Ground track reaches the orbit's maximum latitude 180 - 97.77 = 82.2 deg (geodetic ~82.3).
    assert 81.5 < np.max(np.abs(tl.lat_deg)) < 83.0


def test_eclipsed_points_are_on_the_night_side(orbit_2024):
    tl = orbit_2024
    dark = tl.sunlit_fraction == 0.0
    assert np.any(dark)
    assert np.all(np.einsum("ti,ti->t", tl.r_i_m[dark], tl.sun_i[dark]) < 0.0)


def test_start_utc_shifts_the_grid():
    base = EnvironmentConfig(orbit={"tle_name": "CANX-2 (2024"})
    a = precompute_environment(base, np.array([0.0, 600.0, 1200.0]))
    later = EnvironmentConfig(orbit={"tle_name": "CANX-2 (2024", "start_utc": a.epoch + timedelta(seconds=600)})
    b = precompute_environment(later, np.array([0.0, 600.0]))
    np.testing.assert_allclose(b.r_i_m, a.r_i_m[1:], atol=1e-3)
    np.testing.assert_allclose(b.b_i_t, a.b_i_t[1:], atol=1e-13)  # field date differs by 300 s only


def test_elements_config_and_bad_grid():
    cfg = EnvironmentConfig(orbit={"elements": dict(
        epoch_utc="2026-03-20T12:00:00", altitude_km=615.0, eccentricity=0.001, inclination_deg=97.8,
        raan_deg=0.0, arg_perigee_deg=90.0, mean_anomaly_deg=0.0)}, shadow={"model": "cylindrical"})
    tl = precompute_environment(cfg, np.arange(0.0, 100.0))
    assert tl.epoch == datetime(2026, 3, 20, 12)
    assert set(np.unique(tl.sunlit_fraction)) <= {0.0, 1.0}
    with pytest.raises(ValueError, match="strictly increasing"):
        precompute_environment(cfg, np.array([0.0, 1.0, 1.0]))


def test_field_consistent_with_earth_fixed_evaluation(orbit_2024):
    """b_i rotated back to Earth-fixed by the same GMST is what IGRF gives at the Earth-fixed point."""
    from adcs.environment import magfield
    tl = orbit_2024
    idx = np.array([0, 1000, 4000])
    jd, fr = frames.julian_dates(tl.epoch, tl.t_s[idx])
    r_e = frames.teme_to_ecef(tl.r_i_m[idx], jd, fr)
    date = tl.epoch + timedelta(seconds=0.5 * (tl.t_s[0] + tl.t_s[-1]))
    np.testing.assert_allclose(frames.teme_to_ecef(tl.b_i_t[idx], jd, fr), magfield.igrf_ecef_t(r_e, date), atol=1e-15)
