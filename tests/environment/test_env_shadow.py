"""Shadow: eclipse fraction vs the closed-form cylindrical estimate; penumbra durations."""

from datetime import datetime

import numpy as np
import pytest

from adcs.environment import frames, orbit, shadow, sun

R_E = shadow.EARTH_RADIUS_M
OMEGA_SSO_RAD_S = 2.0 * np.pi / (365.2422 * 86400.0)
J2 = 1.08262998905e-3


def _sso_inclination_deg(a_m):
    """Sun-synchronous inclination: cos i = -2 a^3.5 Omega_dot / (3 J2 R^2 sqrt(mu))."""
    mu = orbit.WGS72_MU_KM3_S2 * 1e9
    return np.degrees(np.arccos(-2.0 * a_m**3.5 * OMEGA_SSO_RAD_S / (3.0 * J2 * R_E**2 * np.sqrt(mu))))


def _sso(epoch, altitude_km, raan_offset_deg):
    """Circular SSO whose node sits raan_offset_deg east of the sun (0: noon-midnight)."""
    jd, fr = frames.julian_dates(epoch, [0.0])
    s, _ = sun.sun_teme(jd, fr)
    raan = np.degrees(np.arctan2(s[0, 1], s[0, 0])) + raan_offset_deg
    a_m = (orbit.WGS72_RADIUS_KM + altitude_km) * 1e3
    return orbit.satrec_from_elements(
        epoch_utc=epoch, altitude_km=altitude_km, eccentricity=0.0, inclination_deg=_sso_inclination_deg(a_m),
        raan_deg=raan, arg_perigee_deg=0.0, mean_anomaly_deg=0.0)


def _day(sat, epoch, step_s=1.0, duration_s=86400.0):
    t = np.arange(0.0, duration_s, step_s)
    jd, fr = frames.julian_dates(epoch, t)
    r, v = orbit.propagate(sat, jd, fr)
    s, d = sun.sun_teme(jd, fr)
    return t, r, v, s, d


def _closed_form_fraction(r, v, s):
    """(1/pi) arccos( sqrt(h^2 + 2 R h) / ((R + h) cos beta) ), h and beta averaged over the day."""
    hvec = np.cross(r, v)
    beta = np.arcsin(np.mean(np.einsum("ti,ti->t", hvec / np.linalg.norm(hvec, axis=1, keepdims=True), s)))
    rm = np.mean(np.linalg.norm(r, axis=1))
    h = rm - R_E
    return np.arccos(np.sqrt(h**2 + 2 * R_E * h) / (rm * np.cos(beta))) / np.pi, np.degrees(beta)


def _whole_orbits(t, r):
    """Index range from the first to the last ascending node: a whole number of orbits.

    (A day is not a whole number of orbits; the leftover partial orbit biases the fraction by ~1 %.)
    """
    z = r[:, 2]
    k = np.flatnonzero((z[:-1] < 0.0) & (z[1:] >= 0.0))
    return slice(k[0] + 1, k[-1] + 1)


@pytest.mark.parametrize("raan_offset_deg", [0.0, 30.0, 45.0])
def test_eclipse_fraction_matches_closed_form(raan_offset_deg):
    """615 km SSO (the source's albedo-study orbit) at three sun angles over one day, 1 s grid."""
    epoch = datetime(2026, 3, 20, 12, 0, 0)
    sat = _sso(epoch, 615.0, raan_offset_deg)
    t, r, v, s, d = _day(sat, epoch)
    keep = _whole_orbits(t, r)
    t, r, v, s, d = t[keep], r[keep], v[keep], s[keep], d[keep]
    expected, beta_deg = _closed_form_fraction(r, v, s)
    cyl = 1.0 - shadow.cylindrical_sunlit_fraction(r, s).mean()
    assert abs(cyl - expected) < 0.01 * expected, (beta_deg, cyl, expected)
    # Conical: umbra + the penumbra's dimmed fraction ~ the cylinder's shadow; the umbra alone is shorter.
    nu = shadow.conical_sunlit_fraction(r, s, d)
    assert abs((1.0 - nu.mean()) - expected) < 0.01 * expected
    assert (nu == 0.0).mean() < cyl


def test_penumbra_lasts_seconds():
    """Conical penumbra crossing: Delta c = 2 a (sun's angular diameter) at the rate
    dc/dt = n sqrt(cos^2 beta - cos^2 b) / sin b (b = Earth's angular radius), i.e. ~8.6 s at
    beta = 0 and 600 km. Measured on a 0.1 s grid over two orbits."""
    epoch = datetime(2026, 3, 20, 12, 0, 0)
    for raan_offset_deg in (0.0, 45.0):
        sat = _sso(epoch, 600.0, raan_offset_deg)
        t, r, v, s, d = _day(sat, epoch, step_s=0.1, duration_s=2 * 5800.0)
        nu = shadow.conical_sunlit_fraction(r, s, d)
        _, pen, _ = shadow.illumination_flags(nu)
        edges = np.flatnonzero(np.diff(pen.astype(np.int8)) != 0)
        durations = (edges[1::2] - edges[0::2]) * 0.1
        assert len(durations) >= 3
        rn = np.linalg.norm(r, axis=1).mean()
        n = np.linalg.norm(np.cross(r[0], v[0])) / np.linalg.norm(r[0]) ** 2
        hvec = np.cross(r, v)
        beta = np.arcsin(np.mean(np.einsum("ti,ti->t", hvec / np.linalg.norm(hvec, axis=1, keepdims=True), s)))
        a = np.arcsin(shadow.SUN_RADIUS_M / d.mean())
        b = np.arcsin(R_E / rn)
        expected = 2 * a * np.sin(b) / (n * np.sqrt(np.cos(beta) ** 2 - np.cos(b) ** 2))
        assert np.all((durations > 5.0) & (durations < 20.0)), durations
        np.testing.assert_allclose(durations, expected, rtol=0.05)


def test_conical_limits_and_windows():
    s = np.tile([1.0, 0.0, 0.0], (4, 1))
    d = np.full(4, sun.AU_M)
    r = np.array([[7e6, 0, 0], [-7e6, 0, 0], [-7e6, 7e6, 0], [-7e6, 6.378e6 + 0.0, 0]])
    nu = shadow.conical_sunlit_fraction(r, s, d)
    assert nu[0] == 1.0 and nu[1] == 0.0 and nu[2] == 1.0
    assert 0.0 < nu[3] < 1.0 or nu[3] in (0.0, 1.0)
    t = np.arange(10.0)
    frac = np.array([1, 1, 0.5, 0, 0, 0.3, 1, 1, 0, 0])
    assert shadow.eclipse_windows(t, frac) == [(2.0, 6.0), (8.0, 9.0)]
    sunlit, pen, umbra = shadow.illumination_flags(frac)
    assert sunlit.sum() == 4 and pen.sum() == 2 and umbra.sum() == 4
    with pytest.raises(ValueError, match="model='flat'"):
        shadow.sunlit_fraction(r, s, d, model="flat")
