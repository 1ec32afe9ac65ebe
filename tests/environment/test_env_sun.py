"""Sun direction and distance against published ephemerides."""

from datetime import datetime

import numpy as np
from sgp4.api import jday

from adcs.environment import frames, sun

TOL_DEG = 0.01  # the Almanac formula's stated accuracy (Vallado Alg. 29; Meeus ch. 25)


def _unit(ra_deg, dec_deg):
    ra, dec = np.radians(ra_deg), np.radians(dec_deg)
    return np.array([np.cos(dec) * np.cos(ra), np.cos(dec) * np.sin(ra), np.sin(dec)])


def _angle_deg(a, b):
    return np.degrees(np.arccos(np.clip(np.dot(a, b) / np.linalg.norm(a) / np.linalg.norm(b), -1, 1)))


def test_sun_against_meeus_example_25b():
    """Meeus, Astronomical Algorithms 2nd ed., Example 25.b (VSOP87, the high-accuracy method):
    1992 October 13.0 TD, apparent RA 13h13m30.749s, Dec -7d47'01.74", R = 0.99760853 AU,
    nutation in longitude +15.908". Apparent = true equator and equinox of date; TEME keeps the
    mean equinox, so RA_TEME = RA_TOD - dpsi cos(eps)."""
    jd = np.array([2448908.5])
    fr = np.array([-(32.184 + 27.0) / 86400.0])  # TT - UTC = 59.184 s in October 1992
    s, d = sun.sun_teme(jd, fr)
    eq_equinox_deg = 15.908 * np.cos(np.radians(23.44023)) / 3600.0
    ra = (13 + 13 / 60 + 30.749 / 3600) * 15 - eq_equinox_deg
    ref = _unit(ra, -(7 + 47 / 60 + 1.74 / 3600))
    assert _angle_deg(s[0], ref) < TOL_DEG  # measured 0.0011 deg
    assert abs(d[0] / sun.AU_M - 0.99760853) < 1e-4  # measured 5.3e-5 AU


def test_sun_against_vallado_example_5_1():
    """Vallado 4th ed. Example 5-1, 2006 April 2, 0h TT (= 2006-04-01 23:58:54.816 UTC).

    References: the Astronomical Almanac's apparent coordinates quoted in the example, RA 0h44m33.42s,
    Dec +4d47'18.3"; and JPL DE430 (ICRF, geometric) from Vallado's 2022 companion code (Ex5_1.m):
    r = [146233601.8528, 28595943.3080, 12397428.8371] km. (The older companion code's Almanac vector
    [0.9776872, 0.1911521, 0.0828717] AU has a typo in x, corrected there to 0.9775113, which
    matches DE430.) The almanac formula includes annual aberration (20.5" = 0.0057 deg) that the
    geometric DE430 vector does not, so that comparison gets 0.01 deg + 20.5"."""
    jd, fr = jday(2006, 4, 1, 23, 58, 54.816)
    s, d = sun.sun_teme(np.array([jd]), np.array([fr]))
    apparent = _unit((44 / 60 + 33.42 / 3600) * 15, 4 + 47 / 60 + 18.3 / 3600)
    assert _angle_deg(s[0], apparent) < TOL_DEG  # measured 0.0008 deg (Eq. of equinoxes here ~1")
    de430_icrf_km = np.array([146233601.8528, 28595943.3080, 12397428.8371])
    s_j2000 = frames.j2000_to_teme_matrix([jd], [fr])[0].T @ s[0]
    assert _angle_deg(s_j2000, de430_icrf_km) < TOL_DEG + 20.5 / 3600  # measured 0.0054 deg
    assert abs(d[0] / 1e3 - np.linalg.norm(de430_icrf_km)) / sun.AU_M * 1e3 < 1e-4
    # The mean-of-date vector printed in the example: [0.9771945, 0.1924424, 0.0834308] AU.
    s_mod, d_mod = sun.sun_mod(np.array([jd]), np.array([fr]))
    np.testing.assert_allclose(s_mod[0] * d_mod[0] / sun.AU_M, [0.9771945, 0.1924424, 0.0834308], atol=2e-5)


def test_sun_is_unit_and_teme_differs_from_mod_by_nutation_only():
    jd, fr = frames.julian_dates(datetime(2026, 6, 1), np.arange(0.0, 86400.0, 600.0))
    s, d = sun.sun_teme(jd, fr)
    s_mod, _ = sun.sun_mod(jd, fr)
    np.testing.assert_allclose(np.linalg.norm(s, axis=1), 1.0, atol=1e-15)
    sep = np.degrees(np.arccos(np.clip(np.einsum("ti,ti->t", s, s_mod), -1, 1)))
    assert np.all(sep < 0.006)  # MOD vs TEME: nutation only (< ~20")
    assert np.all((d > 0.98 * sun.AU_M) & (d < 1.02 * sun.AU_M))
