"""The flight software's own ephemeris: on-board orbit, field and sun, from its own models.

The source says only that "on-board ephemerides give position, sun vector and field model" (GNB
ADCS reference section 2); degree, epoch, element-set age and clock are not given, so each is an
ASSUMPTION stated in ``flight_software.ephemeris`` (:class:`EphemerisConfig`). The filter's
inertial references are these, never the simulator's truth (adcs.fsw.estimator). Everything
depends on time alone, so it is precomputed per run on the frame grid, vectorised, as the truth
environment is (adcs.environment.precompute), and shared by the batch (a dispersion moves the
truth only: the on-board models are built from the nominal scenario).

Clock: the flight software's time is t_ob = t + offset + drift t (drift in ppm of the run
time); every on-board model is evaluated at t_ob, and the flight software's schedules (targets,
modes, open-loop commands), control law and momentum law run on it: a command scheduled at t
executes when the on-board clock reads t.

Position: SGP4 (the sgp4 package, WGS-72) of the uploaded element set, aged ``tle_age_days`` =
A days. One element set per satellite is available (adcs/data/tle), so the older upload is formed
from it: the same mean elements referred to the epoch A days earlier, with the mean anomaly, node
and argument of perigee moved back along SGP4's own secular rates (M_0 - Mdot A, Omega_0 - Omega-dot A,
omega_0 - omega-dot A; mean motion, eccentricity, inclination, B* and ndot unchanged). SGP4 then
propagates it over A more days than the truth's set, and its error is what SGP4's drag and
secular theory make of that longer span: it grows with A (tests/test_onboard_ephemeris.py). A = 0
flies the truth's own element set (the on-board orbit is then the truth's, to the clock).

Field: IGRF-14 (ppigrf) truncated to degree ``field_max_degree`` with its coefficients at
``field_epoch_utc`` (absent: the date the truth's coefficients are taken at, the run's midpoint),
at the on-board position, Earth-fixed through the GMST of the on-board time, in tesla.

Sun: the Astronomical Almanac's low-precision formula (adcs.environment.sun.sun_mod, 0.01 deg,
1950-2050) in mean-of-date axes, used as TEME with no nutation (an on-board simplification of up
to ~17 arcsec; the truth rotates it into TEME), at the on-board time.

Channels (recorded with the environment's, shared by every member): b_i_onboard (T),
sun_i_onboard (unit), r_i_onboard (m), inertial (TEME).
"""

from __future__ import annotations

import math
from datetime import datetime, timedelta
from typing import NamedTuple

import numpy as np
from pydantic import Field
from sgp4.api import WGS72, Satrec

from adcs.core.loader import ConfigModel
from adcs.environment import frames, magfield, orbit, sun

JD_1949_12_31 = 2433281.5  # sgp4init's epoch origin, 1949 December 31 0h UTC
MINUTES_PER_DAY = 1440.0


class EphemerisConfig(ConfigModel):
    """The flight software's on-board orbit, field, sun and clock (module docstring). The
    source gives none of these figures: each is an ASSUMPTION; the defaults fly the truth's
    element set and field degree with a perfect clock, so that each error can be switched on."""

    field_max_degree: int = Field(
        13, ge=1, le=13, description="Highest degree of the on-board IGRF-14 field. ASSUMPTION: 13, the full model "
                                     "(a flight model often truncates to 8-10 for memory and cycles)")
    field_epoch_utc: datetime | None = Field(
        None, description="Date of the on-board field coefficients (an uploaded set ages with the secular variation, "
                          "< 200 nT/yr); absent: the truth's (the run's midpoint)")
    tle_age_days: float = Field(
        0.0, ge=0.0, le=60.0, description="Age of the uploaded element set at its use: the on-board SGP4 runs from an "
                                          "epoch this much older than the truth's (module docstring). ASSUMPTION: 0")
    clock_offset_s: float = Field(
        0.0, ge=-3600.0, le=3600.0, description="On-board time minus true time at the run's start. ASSUMPTION: 0")
    clock_drift_ppm: float = Field(
        0.0, ge=-1000.0, le=1000.0, description="On-board clock rate error, ppm of elapsed time. ASSUMPTION: 0")


class OnboardEphemeris(NamedTuple):
    """The on-board models on the frame grid, (T, ...), shared by every member; zeros without an
    orbit. ``t_s`` is the on-board clock at each frame: the flight software's schedules, control
    law and guidance run on it (adcs.fly.simulation); the position and velocity feed guidance."""

    on: bool
    r_i_m: np.ndarray  # (T, 3) position, TEME
    b_i_t: np.ndarray  # (T, 3) field, tesla, TEME
    sun_i: np.ndarray  # (T, 3) unit vector Earth -> sun, TEME
    v_i_m_s: np.ndarray  # (T, 3) velocity, TEME
    t_s: np.ndarray  # (T,) on-board time t_ob, s from the run's start (module docstring)


def no_ephemeris(t_onboard_s: np.ndarray) -> OnboardEphemeris:
    """Free space (no orbit): zeros of the right shapes, and the on-board clock t_onboard_s (T,)."""
    zeros = np.zeros((t_onboard_s.size, 3))
    return OnboardEphemeris(False, zeros, zeros.copy(), zeros.copy(), zeros.copy(), np.asarray(t_onboard_s, dtype=np.float64))


def aged_satrec(sat: Satrec, age_days: float) -> Satrec:
    """The element set ``age_days`` older than ``sat`` (module docstring): its mean elements at
    an epoch age_days earlier, M, node and perigee moved back along SGP4's secular rates
    (Satrec.mdot, nodedot, argpdot, rad/min). ``sat`` itself for age 0."""
    if age_days == 0.0:
        return sat
    minutes = age_days * MINUTES_PER_DAY
    older = Satrec()
    older.sgp4init(WGS72, "i", sat.satnum, (sat.jdsatepoch - JD_1949_12_31) + sat.jdsatepochF - age_days,
                   sat.bstar, sat.ndot, sat.nddot, sat.ecco, math.remainder(sat.argpo - sat.argpdot * minutes, 2 * math.pi),
                   sat.inclo, math.remainder(sat.mo - sat.mdot * minutes, 2 * math.pi), sat.no_kozai,
                   math.remainder(sat.nodeo - sat.nodedot * minutes, 2 * math.pi))
    if older.error != 0:
        raise ValueError(f"tle_age_days={age_days:g}: SGP4 cannot initialise the aged element set (error {older.error})")
    return older


def onboard_time(cfg: EphemerisConfig, t_s: np.ndarray) -> np.ndarray:
    """t_ob = t + offset + drift t (s from the run's start)."""
    t = np.asarray(t_s, dtype=np.float64)
    return t + cfg.clock_offset_s + cfg.clock_drift_ppm * 1e-6 * t


def onboard_ephemeris(cfg: EphemerisConfig, sat: Satrec, start_utc: datetime, t_s, field_date: datetime) -> OnboardEphemeris:
    """The on-board position, field and sun on the grid t_s (s from start_utc, the true run
    start) from the truth's element set ``sat`` (the upload the ground made of it) and the
    truth's field date ``field_date`` (used when cfg states none). One vectorised call per model."""
    t_ob = onboard_time(cfg, t_s)
    jd, fr = frames.julian_dates(start_utc, t_ob)
    r_i, v_i = orbit.propagate(aged_satrec(sat, cfg.tle_age_days), jd, fr)
    date = cfg.field_epoch_utc if cfg.field_epoch_utc is not None else field_date
    r_e = frames.teme_to_ecef(r_i, jd, fr)
    b_i = frames.ecef_to_teme(magfield.igrf_ecef_t(r_e, date, max_degree=cfg.field_max_degree), jd, fr)
    sun_i, _ = sun.sun_mod(jd, fr)
    return OnboardEphemeris(True, r_i, b_i, sun_i / np.linalg.norm(sun_i, axis=-1, keepdims=True), v_i, t_ob)


def field_date_of_run(start_utc: datetime, duration_s: float) -> datetime:
    """The truth's field coefficient date: the run's midpoint (adcs.environment.precompute)."""
    return start_utc + timedelta(seconds=0.5 * duration_s)
