"""Frames: GMST, TEME <-> Earth-fixed, J2000 -> TEME, geodetic conversion, LVLH."""

from datetime import datetime

import numpy as np
from sgp4.api import jday
from sgp4.propagation import gstime

from adcs.environment import frames

# Vallado, Fundamentals of Astrodynamics and Applications, 4th ed., Example 3-15 (and Vallado et al.,
# "Revisiting Spacetrack Report #3", AIAA 2006-6753, Table): 2004-04-06 07:51:28.386009 UTC,
# DUT1 = -0.439961 s, DAT = 32 s. Published to 0.1 mm.
R_TEME_KM = np.array([5094.18016210, 6127.64465950, 6380.34453270])
R_PEF_KM = np.array([-1033.47503120, 7901.30558560, 6380.34453270])
R_J2000_KM = np.array([5102.5096, 6123.01152, 6378.1363])  # J2000 without EOP nutation corrections


def test_gmst_against_meeus_example_12a_and_sgp4():
    # Meeus, Astronomical Algorithms, Example 12.a: 1987 April 10, 0h UT -> GMST 13h10m46.3668s.
    gmst = frames.gmst_rad(np.array([2446895.5]), np.array([0.0]))
    expected = np.radians((13 + 10 / 60 + 46.3668 / 3600) * 15)
    assert abs(gmst[0] - expected) < np.radians(0.0001 / 240)  # 0.1 ms of time
    jd, fr = jday(2004, 4, 6, 7, 51, 28.386009 - 0.439961)
    # sgp4's gstime takes one float JD (resolution 4.7e-10 d = 3e-9 rad of rotation).
    assert abs(frames.gmst_rad([jd], [fr])[0] - gstime(jd + fr)) < 1e-8


def test_teme_to_pef_vallado_example_3_15():
    jd, fr = jday(2004, 4, 6, 7, 51, 28.386009 - 0.439961)  # UT1
    r_pef = frames.teme_to_ecef(R_TEME_KM[None], [jd], [fr])[0]
    np.testing.assert_allclose(r_pef, R_PEF_KM, rtol=0, atol=1e-4)  # 0.1 m
    back = frames.ecef_to_teme(r_pef[None], [jd], [fr])[0]
    np.testing.assert_allclose(back, R_TEME_KM, rtol=0, atol=1e-9)


def test_j2000_to_teme_vallado_example_3_15():
    jd, fr = jday(2004, 4, 6, 7, 51, 28.386009 + 32.0 + 32.184)  # TT
    r_teme = frames.j2000_to_teme_matrix([jd], [fr])[0] @ R_J2000_KM
    # Truncated (4-term) nutation: ~1 arcsec -> < 30 m at 9,000 km; measured 0.7 m.
    np.testing.assert_allclose(r_teme, R_TEME_KM, rtol=0, atol=0.03)


def test_teme_and_j2000_differ_by_precession_in_2026():
    jd, fr = frames.julian_dates(datetime(2026, 1, 1), [0.0])
    m = frames.j2000_to_teme_matrix(jd, fr)[0]
    np.testing.assert_allclose(m @ m.T, np.eye(3), atol=1e-14)
    # Libraries note: TEME and GCRS differ by 0.36 deg in 2026 (26 yr x 50.3 arcsec/yr = 0.363 deg).
    angle_deg = np.degrees(np.arccos((np.trace(m) - 1.0) / 2.0))
    assert abs(angle_deg - 0.36) < 0.01


def test_geodetic_round_trip_and_known_point():
    lat = np.radians(np.array([0.0, 45.0, -60.0, 89.9, 30.0]))
    lon = np.radians(np.array([0.0, 30.0, -120.0, 10.0, 179.0]))
    h = np.array([0.0, 600e3, 7000e3, 500e3, -100.0])
    a, e2 = frames.WGS84_A_M, frames.WGS84_F * (2 - frames.WGS84_F)
    n = a / np.sqrt(1 - e2 * np.sin(lat) ** 2)
    r = np.stack([(n + h) * np.cos(lat) * np.cos(lon), (n + h) * np.cos(lat) * np.sin(lon),
                  (n * (1 - e2) + h) * np.sin(lat)], axis=-1)
    lat2, lon2, h2 = frames.ecef_to_geodetic(r)
    np.testing.assert_allclose(lat2, lat, atol=1e-11)
    np.testing.assert_allclose(lon2, lon, atol=1e-12)
    np.testing.assert_allclose(h2, h, atol=1e-4)


def test_lvlh_axes():
    rng = np.random.default_rng(3)
    r = rng.normal(size=(50, 3)) * 7e6
    v = rng.normal(size=(50, 3)) * 7e3
    c_oi = frames.lvlh_matrix(r, v)
    np.testing.assert_allclose(c_oi @ np.swapaxes(c_oi, 1, 2), np.broadcast_to(np.eye(3), (50, 3, 3)), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(c_oi), 1.0, atol=1e-12)
    np.testing.assert_allclose(c_oi[:, 2], frames.nadir_unit(r), atol=1e-15)
    # r in LVLH is (0, 0, -|r|); v has no o2 (orbit normal) component and a positive o1 component.
    r_o = np.einsum("tij,tj->ti", c_oi, r)
    np.testing.assert_allclose(r_o[:, :2], 0.0, atol=1e-6)
    v_o = np.einsum("tij,tj->ti", c_oi, v)
    np.testing.assert_allclose(v_o[:, 1], 0.0, atol=1e-9)
    assert np.all(v_o[:, 0] > 0.0)


def test_earth_fixed_velocity_of_a_geostationary_point_is_zero():
    jd, fr = frames.julian_dates(datetime(2026, 3, 1), np.arange(0.0, 100.0, 10.0))
    r_e = np.tile([42164e3, 0.0, 0.0], (10, 1))
    r_i = frames.ecef_to_teme(r_e, jd, fr)
    v_i = np.cross(np.array([0.0, 0.0, frames.EARTH_ROTATION_RAD_S]), r_i)
    np.testing.assert_allclose(frames.teme_to_ecef_velocity(r_i, v_i, jd, fr), 0.0, atol=1e-9)
