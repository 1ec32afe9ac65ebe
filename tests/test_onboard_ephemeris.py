"""The flight software's own ephemeris (adcs.fsw.ephemeris) against the truth environment along
one orbit of CanX-4: each on-board model's error is its stated assumption's, and no more."""

from datetime import timedelta

import numpy as np
import pytest

from adcs.environment import frames, magfield, orbit, sun
from adcs.environment.orbit import satrec_epoch, satrec_from_tle
from adcs.environment.tle_catalog import load_tle
from adcs.fsw.ephemeris import EphemerisConfig, aged_satrec, onboard_ephemeris

SAT = satrec_from_tle(*load_tle("CANX-4")[1:])
START = satrec_epoch(SAT) + timedelta(hours=1)
T_S = np.arange(0.0, 5840.0, 20.0)  # one orbit (97.3 min)
FIELD_DATE = START + timedelta(seconds=0.5 * T_S[-1])


def truth():
    jd, fr = frames.julian_dates(START, T_S)
    r_i, v_i = orbit.propagate(SAT, jd, fr)
    return r_i, v_i, magfield.igrf_teme_t(r_i, jd, fr, FIELD_DATE), sun.sun_teme(jd, fr)[0]


R_I, V_I, B_I, SUN_I = truth()


def angle_arcsec(a, b):
    return 3600.0 * np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1)))


def onboard(**cfg):
    return onboard_ephemeris(EphemerisConfig(**cfg), SAT, START, T_S, FIELD_DATE)


def test_the_defaults_fly_the_truths_orbit_and_field_and_the_almanac_sun():
    """Age 0, a perfect clock, degree 13 at the truth's date: position and field are the truth's
    bit for bit; the sun differs by the nutation the on-board almanac leaves out (< 20 arcsec),
    inside the almanac's stated 0.01 deg (36 arcsec)."""
    ob = onboard()
    np.testing.assert_array_equal(ob.r_i_m, R_I)
    np.testing.assert_array_equal(ob.b_i_t, B_I)
    err = angle_arcsec(ob.sun_i, SUN_I)
    assert 1.0 < err.max() < 20.0
    np.testing.assert_allclose(np.linalg.norm(ob.sun_i, axis=-1), 1.0, rtol=1e-15)


def test_an_aged_element_set_drifts_more_the_older_it_is():
    """The on-board SGP4 from an epoch A days older (module docstring): the position error grows
    with A; at A = 0 it is none."""
    rms = [np.sqrt(np.mean(np.sum((onboard(tle_age_days=a).r_i_m - R_I) ** 2, axis=-1))) for a in (0.5, 2.0, 7.0, 20.0)]
    assert all(b > 1.5 * a for a, b in zip(rms, rms[1:])), rms
    assert 1.0 < rms[0] < 5e3 and rms[-1] < 500e3  # metres: from metres to hundreds of km, not a broken orbit
    assert aged_satrec(SAT, 0.0) is SAT


def test_the_field_model_error_follows_its_degree():
    """Truncating IGRF-14 at 600 km: degree 10 leaves a few nT, 8 tens, a dipole thousands."""
    err = {n: np.max(np.linalg.norm(onboard(field_max_degree=n).b_i_t - B_I, axis=-1)) * 1e9 for n in (1, 8, 10, 13)}
    assert err[13] == 0.0 and err[10] < err[8] < err[1]
    assert err[10] < 30.0 and err[8] < 150.0 and err[1] > 1000.0, err


def test_an_old_field_epoch_adds_the_secular_variation():
    """Coefficients five years old: the secular variation, < 200 nT a year at any point."""
    err = np.linalg.norm(onboard(field_epoch_utc=FIELD_DATE - timedelta(days=5 * 365)).b_i_t - B_I, axis=-1) * 1e9
    assert 50.0 < err.max() < 5 * 200.0


@pytest.mark.parametrize("offset_s", [-2.0, 1.0])
def test_a_clock_offset_moves_the_orbit_by_the_speed_times_it(offset_s):
    """A constant clock error dt: the on-board position is the truth's dt later, |v| |dt| to
    first order (7.5 km/s in LEO), and the sun moves by 0.04 arcsec per second."""
    ob = onboard(clock_offset_s=offset_s)
    np.testing.assert_allclose(np.linalg.norm(ob.r_i_m - R_I, axis=-1), np.linalg.norm(V_I, axis=-1) * abs(offset_s),
                               rtol=1e-3)
    drift = onboard(clock_drift_ppm=100.0)  # 100 ppm: 0.58 s at the orbit's end
    dr = np.linalg.norm(drift.r_i_m - R_I, axis=-1)
    assert dr[0] == 0.0 and abs(dr[-1] - np.linalg.norm(V_I[-1]) * 1e-4 * T_S[-1]) < 1.0


# --- the flight software flies on its own clock and position ----------------------------------

def fly_variant(scenario_variant, name, ephemeris, duration_s):
    from adcs.fly.run import load_scenario, run_scenario

    def edit(data):
        data["flight_software"]["ephemeris"] = ephemeris
        data["simulation"]["duration_s"] = duration_s

    path = scenario_variant(name, edit)
    return run_scenario(load_scenario(path), path)[1]


def first_target_change(signals) -> int:
    q_ti = signals["q_ti"][0]
    return int(np.flatnonzero(np.any(q_ti != q_ti[0], axis=-1))[0])


@pytest.mark.parametrize("offset_s", [0.0, 3.0, -2.0])
def test_a_scheduled_slew_executes_when_the_on_board_clock_reads_its_time(scenario_variant, offset_s):
    """canx45_slew90's target at t = 10 s: with the on-board clock ahead by 3 s the flight
    software commands it at true t = 7 s, with it 2 s behind at 12 s (1 s frames)."""
    signals = fly_variant(scenario_variant, "canx45_slew90.yaml", {"clock_offset_s": offset_s}, 30)
    assert first_target_change(signals) == 10 - offset_s


def test_guidance_steers_by_the_on_board_orbit_not_the_truths(scenario_variant):
    """The ATO thrust-vector law from a 3-day-old element set: the truth's orbit is the same
    bit for bit, the on-board position is kilometres off, and so is the target it steers to."""
    fresh = fly_variant(scenario_variant, "canx45_ato.yaml", {"tle_age_days": 0.0}, 200)
    aged = fly_variant(scenario_variant, "canx45_ato.yaml", {"tle_age_days": 3.0}, 200)
    assert np.array_equal(fresh["r_i"], aged["r_i"]) and np.array_equal(fresh["r_i_onboard"], fresh["r_i"])
    assert np.linalg.norm(aged["r_i_onboard"][0] - aged["r_i"][0], axis=-1).min() > 1e3
    assert not np.array_equal(fresh["q_ti"], aged["q_ti"])
