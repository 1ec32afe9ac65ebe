"""IGRF-14 through the geocentric -> Earth-fixed -> inertial chain, and along the CanX-2 orbit."""

from datetime import datetime

import numpy as np
import ppigrf
import pytest

from adcs.environment import frames, magfield
from adcs.environment.config import EnvironmentConfig
from adcs.environment.precompute import precompute_environment


def test_reference_point_through_the_full_conversion_chain():
    """libraries.md: r = 7006.2 km, colatitude 45 deg, longitude 30 deg, 2026-01-01 ->
    north 17075.62, east 1679.46, down 32709.37, total 36936.43 nT."""
    date = datetime(2026, 1, 1)
    jd, fr = frames.julian_dates(date, np.array([0.0, 3000.0]))  # two Earth orientations
    th, ph, r = np.radians(45.0), np.radians(30.0), 7006.2e3
    r_e = np.tile([r * np.sin(th) * np.cos(ph), r * np.sin(th) * np.sin(ph), r * np.cos(th)], (2, 1))
    r_i = frames.ecef_to_teme(r_e, jd, fr)
    b_i = magfield.igrf_teme_t(r_i, jd, fr, date)
    # Local north/east/down built in the inertial frame from the inertial position.
    up = r_i / np.linalg.norm(r_i, axis=1, keepdims=True)
    east = np.cross([0.0, 0.0, 1.0], up)
    east /= np.linalg.norm(east, axis=1, keepdims=True)
    north = np.cross(up, east)
    ned_nt = np.stack([np.einsum("ti,ti->t", b_i, north), np.einsum("ti,ti->t", b_i, east),
                       -np.einsum("ti,ti->t", b_i, up)], axis=1) * 1e9
    np.testing.assert_allclose(ned_nt, np.tile([17075.62, 1679.46, 32709.37], (2, 1)), rtol=0, atol=0.01)
    np.testing.assert_allclose(np.linalg.norm(b_i, axis=1) * 1e9, 36936.43, rtol=0, atol=0.01)
    # The inertial vectors differ (Earth rotated by 12.5 deg) while the local components do not.
    assert np.linalg.norm(b_i[0] - b_i[1]) * 1e9 > 1000.0


def test_outside_igrf_validity_raises():
    with pytest.raises(ValueError, match="IGRF-14 is defined from"):
        magfield.igrf_ecef_t(np.array([[7e6, 0.0, 0.0]]), datetime(2031, 1, 1))


@pytest.fixture(scope="module")
def canx2_day():
    cfg = EnvironmentConfig(orbit={"tle_name": "CANX-2 (2017"})
    return precompute_environment(cfg, np.arange(0.0, 86400.0, 5.0))


def test_field_magnitude_along_canx2_orbit(canx2_day):
    b_ut = np.linalg.norm(canx2_day.b_i_t, axis=1) * 1e6
    # Measured over a day: 17.7-49.3 uT; the minimum is the South Atlantic Anomaly (17-18 uT at
    # 600 km), a little below the 18 uT often quoted.
    assert b_ut.min() > 16.0 and b_ut.max() < 52.0
    assert b_ut.min() < 20.0 and b_ut.max() > 45.0


def _dipole_latitude_deg(tl):
    """Centred-dipole magnetic latitude from IGRF-14's degree-1 Gauss coefficients (2015)."""
    g, h = ppigrf.ppigrf.read_shc()
    row = g.loc[np.datetime64("2015-01-01")]
    g10, g11, h11 = row[(1, 0)], row[(1, 1)], h.loc[np.datetime64("2015-01-01")][(1, 1)]
    axis = -np.array([g11, h11, g10])
    axis /= np.linalg.norm(axis)  # geomagnetic north pole (the dipole's south end), Earth-fixed
    jd, fr = frames.julian_dates(tl.epoch, tl.t_s)
    r_e = frames.teme_to_ecef(tl.r_i_m, jd, fr)
    return np.degrees(np.arcsin(r_e @ axis / np.linalg.norm(r_e, axis=1)))


def test_field_maxima_near_the_magnetic_poles_minima_near_the_magnetic_equator(canx2_day):
    mlat = _dipole_latitude_deg(canx2_day)
    b = np.linalg.norm(canx2_day.b_i_t, axis=1)
    r = np.linalg.norm(canx2_day.r_i_m, axis=1)
    period = int(round(5812.0 / 5.0))
    for start in range(0, len(b) - period, period):
        seg = slice(start, start + period)
        i_max, i_min = start + np.argmax(b[seg]), start + np.argmin(b[seg])
        assert abs(mlat[i_max]) > 50.0, (start, mlat[i_max])
        assert abs(mlat[i_min]) < 40.0, (start, mlat[i_min])
    # |B| r^3 follows the dipole law sqrt(1 + 3 sin^2 mlat) (non-dipole terms spoil it partly).
    dipole = np.sqrt(1.0 + 3.0 * np.sin(np.radians(mlat)) ** 2)
    assert np.corrcoef(b * r**3, dipole)[0, 1] > 0.7
