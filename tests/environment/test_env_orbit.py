"""Orbit wrapper: TLE validation, sgp4 verification data, period/altitude/inclination vs the elements."""

import pkgutil
from datetime import datetime

import numpy as np
import pytest
from sgp4.api import SGP4_ERRORS

from adcs.environment import frames, orbit
from adcs.environment.tle_catalog import list_tles, load_tle

CANX2_2017 = "CANX-2 (2017"


def _sat(name):
    _, l1, l2 = load_tle(name)
    return orbit.satrec_from_tle(l1, l2), l1, l2


def _verification_cases():
    """(line1, line2, [[tsince_min, x, y, z km, vx, vy, vz km/s], ...]) from sgp4's own files."""
    tle = pkgutil.get_data("sgp4", "SGP4-VER.TLE").decode("ascii").splitlines()
    out = pkgutil.get_data("sgp4", "tcppver.out").decode("ascii").replace("\r", "").splitlines()
    blocks = []
    for line in out:
        fields = line.split()
        if len(fields) == 2 and fields[1] == "xx":
            blocks.append((int(fields[0]), []))
        else:
            blocks[-1][1].append([float(x) for x in fields[:7]])
    pairs = [(tle[i], tle[i + 1][:69]) for i, ln in enumerate(tle) if ln.startswith("1 ")]
    assert len(pairs) == len(blocks)
    return [(l1, l2, np.array(rows)) for (l1, l2), (_, rows) in zip(pairs, blocks)]


def test_sgp4_verification_reproduced_through_the_wrapper():
    """Vallado's tcppver.out (printed to 1e-8 km, 1e-9 km/s) through satrec_from_tle + propagate."""
    reproduced = 0
    for l1, l2, ref in _verification_cases():
        try:
            sat = orbit.satrec_from_tle(l1, l2)
        except ValueError as exc:  # the file's three deliberately corrupt sets (33333-33335)
            assert "checksum" in str(exc)
            continue
        t_min = ref[:, 0]
        r, v = orbit.propagate(sat, np.full(t_min.shape, sat.jdsatepoch), sat.jdsatepochF + t_min / 1440.0)
        np.testing.assert_allclose(r, ref[:, 1:4] * 1e3, rtol=0, atol=1e-3)  # 1 mm
        np.testing.assert_allclose(v, ref[:, 4:7] * 1e3, rtol=0, atol=1e-6)  # 1 um/s
        reproduced += 1
    assert reproduced >= 25


@pytest.mark.parametrize("name", list_tles())
def test_catalogue_tles_validate_and_propagate(name):
    sat, _, _ = _sat(name)
    r, v = orbit.propagate_from(sat, orbit.satrec_epoch(sat), np.arange(0.0, 6000.0, 60.0))
    assert np.all(np.linalg.norm(r, axis=1) > 6.9e6)


def _ascending_nodes(t, r):
    z = r[:, 2]
    k = np.flatnonzero((z[:-1] < 0.0) & (z[1:] >= 0.0))
    return t[k] - z[k] * (t[k + 1] - t[k]) / (z[k + 1] - z[k])


@pytest.mark.parametrize("name", [CANX2_2017, "CANX-2 (2024", "CANX-4"])
def test_nodal_period_matches_the_mean_motion(name):
    """Period between ascending nodes over five orbits vs SGP4's secular rates and the TLE's n."""
    sat, _, l2 = _sat(name)
    t = np.arange(0.0, 6 * 6000.0, 1.0)
    r, _ = orbit.propagate_from(sat, orbit.satrec_epoch(sat), t)
    nodes = _ascending_nodes(t, r)
    assert len(nodes) >= 5
    measured_s = np.diff(nodes)
    # Draconic period from SGP4's secular theory: 2 pi / (dM/dt + domega/dt), rates in rad/min.
    nodal_s = 2.0 * np.pi / (sat.mdot + sat.argpdot) * 60.0
    np.testing.assert_allclose(measured_s, nodal_s, rtol=0, atol=0.1)
    # The TLE's (Kozai, anomalistic) mean motion differs from the nodal rate by J2 terms of ~1e-3.
    tle_period_s = 86400.0 / float(l2[52:63])
    np.testing.assert_allclose(measured_s, tle_period_s, rtol=1e-3)


def test_altitude_and_inclination_match_the_elements():
    sat, _, l2 = _sat(CANX2_2017)
    epoch = orbit.satrec_epoch(sat)
    t = np.arange(0.0, 3 * 5812.0, 10.0)
    r, v = orbit.propagate_from(sat, epoch, t)
    a_km = (orbit.WGS72_MU_KM3_S2 / (sat.no_kozai / 60.0) ** 2) ** (1.0 / 3.0)
    # Mean radius vs the mean motion's semi-major axis: J2 short-period terms shift it by ~1 km.
    assert abs(np.linalg.norm(r, axis=1).mean() / 1e3 - a_km) < 5.0
    h = np.cross(r, v)
    inc_deg = np.degrees(np.arccos(h[:, 2] / np.linalg.norm(h, axis=1)))
    assert abs(inc_deg.mean() - float(l2[8:16])) < 0.01
    # Height at epoch (an ascending node) vs the README's 600 km.
    jd, fr = frames.julian_dates(epoch, t[:1])
    _, _, h_m = frames.ecef_to_geodetic(frames.teme_to_ecef(r[:1], jd, fr))
    assert abs(h_m[0] / 1e3 - 600.0) < 10.0


def test_epoch_of_the_tle():
    sat, _, _ = _sat(CANX2_2017)
    # 17009.81203317: day 9.81203317 of 2017; 0.81203317 d = 70159.665888 s = 19:29:19.665888 UTC
    assert abs((orbit.satrec_epoch(sat) - datetime(2017, 1, 9, 19, 29, 19, 665888)).total_seconds()) < 1e-3


@pytest.mark.parametrize("line, column, message", [
    (1, 68, "TLE line 1: checksum"),
    (2, 68, "TLE line 2: checksum"),
])
def test_bad_checksum_names_the_line(line, column, message):
    _, l1, l2 = load_tle(CANX2_2017)
    lines = [l1, l2]
    bad = lines[line - 1]
    lines[line - 1] = bad[:column] + str((int(bad[column]) + 1) % 10)
    with pytest.raises(ValueError, match=message):
        orbit.validate_tle(*lines)


def test_bad_format_names_the_line_and_the_fault():
    _, l1, l2 = load_tle(CANX2_2017)
    with pytest.raises(ValueError, match="TLE line 2: has 68 characters"):
        orbit.validate_tle(l1, l2[:-1])
    with pytest.raises(ValueError, match="TLE line 1: must start with '1 '"):
        orbit.validate_tle(l2, l2)
    corrupted = l2[:20] + "x" + l2[21:]  # inside the RAAN field
    with pytest.raises(ValueError, match="TLE line 2: RAAN"):
        orbit.validate_tle(l1, corrupted)
    other = l2[:2] + "32791" + l2[7:68]
    other += str(orbit.tle_checksum(other))
    with pytest.raises(ValueError, match="TLE line 2: satellite number"):
        orbit.validate_tle(l1, other)


def test_mean_elements_round_trip_through_sgp4init():
    """Elements read back from a TLE's Satrec rebuild the same orbit via sgp4init (to < 1 m)."""
    sat, _, _ = _sat(CANX2_2017)
    a_km = (orbit.WGS72_MU_KM3_S2 / (sat.no_kozai / 60.0) ** 2) ** (1.0 / 3.0)
    rebuilt = orbit.satrec_from_elements(
        epoch_utc=orbit.satrec_epoch(sat), semi_major_axis_km=a_km, eccentricity=sat.ecco,
        inclination_deg=np.degrees(sat.inclo), raan_deg=np.degrees(sat.nodeo),
        arg_perigee_deg=np.degrees(sat.argpo), mean_anomaly_deg=np.degrees(sat.mo), bstar=sat.bstar)
    t = np.arange(0.0, 6000.0, 100.0)
    r1, _ = orbit.propagate_from(sat, orbit.satrec_epoch(sat), t)
    r2, _ = orbit.propagate_from(rebuilt, orbit.satrec_epoch(sat), t)
    # ndot/nddot are not passed (they do not enter SGP4); epoch rounding to 1 us ~ 7.5 mm.
    assert np.max(np.linalg.norm(r1 - r2, axis=1)) < 1.0


def test_sgp4_error_is_raised_with_sgp4s_message():
    sat = orbit.satrec_from_elements(
        epoch_utc=datetime(2026, 1, 1), altitude_km=250.0, eccentricity=0.0, inclination_deg=97.0,
        raan_deg=0.0, arg_perigee_deg=0.0, mean_anomaly_deg=0.0, bstar=0.5)
    with pytest.raises(ValueError, match="SGP4 error 6 .*" + SGP4_ERRORS[6][:20]):
        orbit.propagate_from(sat, datetime(2026, 1, 1), np.arange(0.0, 30 * 86400.0, 3600.0))


def test_elements_need_exactly_one_size():
    with pytest.raises(ValueError, match="exactly one of semi_major_axis_km or altitude_km"):
        orbit.satrec_from_elements(epoch_utc=datetime(2026, 1, 1), eccentricity=0.0, inclination_deg=97.0,
                                   raan_deg=0.0, arg_perigee_deg=0.0, mean_anomaly_deg=0.0)
