"""Orbit: SGP4 propagation from a two-line element set or from SGP4 mean elements.

Model: SGP4/SDP4 (Hoots & Roehrich, Spacetrack Report #3, 1980, as revised by Vallado, Crawford,
Hujsak & Kelso, "Revisiting Spacetrack Report #3", AIAA 2006-6753), through the ``sgp4`` package's
C++ implementation (WGS-72 constants, 'i' improved operation mode, as the TLEs are generated).
Secular and periodic J2, J3, J4 (and J5 in the deep-space branch), atmospheric drag through B*,
lunar-solar terms for periods >= 225 min.

Output frame: TEME of date (True Equator, Mean Equinox), which this simulator uses as its inertial
frame (see :mod:`adcs.environment.frames`). Units: m and m/s (sgp4 returns km, km/s).
Accuracy: ~1 km at epoch and a few km per day for LEO TLEs (the TLE's own fit error dominates);
the wrapper itself reproduces sgp4's verification output (tcppver.out) to its print resolution
(1e-8 km; measured 5 um, 0.5 um/s).
Validity: SGP4 mean elements only (a TLE is not an osculating state); errors are raised with the
sentence from ``sgp4.api.SGP4_ERRORS``.

Mean elements given by a semi-major axis or an altitude are turned into a Kozai mean motion with
Kepler's third law on WGS-72 (mu = 398600.8 km^3/s^2, R = 6378.135 km), SGP4's own constants.
"""

from __future__ import annotations

import math
from datetime import datetime, timedelta

import numpy as np
from sgp4.api import SGP4_ERRORS, WGS72, Satrec

from .frames import as_utc_naive, julian_dates

__all__ = [
    "WGS72_MU_KM3_S2",
    "WGS72_RADIUS_KM",
    "tle_checksum",
    "validate_tle",
    "satrec_from_tle",
    "satrec_from_elements",
    "satrec_epoch",
    "propagate",
    "propagate_from",
]

WGS72_MU_KM3_S2 = 398600.8
WGS72_RADIUS_KM = 6378.135
_JD_1949_12_31 = 2433281.5  # sgp4init's epoch origin: days since 1949 December 31 00:00 UT

# Columns (0-based) that must hold a blank in a well-formed TLE line ('+' is tolerated where a sign
# may stand, cols 33, 44, 53 of line 1 are sign columns and are not in this list).
_BLANKS = {1: (1, 8, 17, 32, 43, 52, 61, 63), 2: (1, 7, 16, 25, 33, 42, 51)}
_NUMERIC = {
    1: {"satellite number": (2, 7), "epoch": (18, 32), "first derivative of mean motion": (33, 43)},
    2: {"inclination": (8, 16), "RAAN": (17, 25), "eccentricity": (26, 33), "argument of perigee": (34, 42),
        "mean anomaly": (43, 51), "mean motion": (52, 63)},
}


def tle_checksum(line: str) -> int:
    """Modulo-10 checksum of columns 1-68: digits count their value, '-' counts 1."""
    return sum(int(c) if c.isdigit() else (1 if c == "-" else 0) for c in line[:68]) % 10


def validate_tle(line1: str, line2: str) -> tuple[str, str]:
    """Check the format and checksums of a TLE; return the two lines stripped of trailing blanks.

    Raises ValueError naming the line (1 or 2) and what is wrong.
    """
    lines = []
    for number, line in ((1, line1), (2, line2)):
        if not isinstance(line, str):
            raise ValueError(f"TLE line {number}: expected a string, got {type(line).__name__}")
        line = line.rstrip("\r\n ")
        if len(line) != 69:
            raise ValueError(f"TLE line {number}: has {len(line)} characters, expected 69: {line!r}")
        if not line.isascii():
            raise ValueError(f"TLE line {number}: contains non-ASCII characters: {line!r}")
        if line[0] != str(number) or line[1] != " ":
            raise ValueError(f"TLE line {number}: must start with '{number} ', found {line[:2]!r}")
        for col in _BLANKS[number]:
            if line[col] != " ":
                raise ValueError(f"TLE line {number}: column {col + 1} must be blank, found {line[col]!r}")
        for field, (a, b) in _NUMERIC[number].items():
            text = line[a:b].strip()
            if field == "satellite number":
                ok = len(text) > 0 and (text.isdigit() or (text[0].isalpha() and text[1:].isdigit()))
            else:
                try:
                    float(text.replace("+", ""))
                    ok = True
                except ValueError:
                    ok = False
            if not ok:
                raise ValueError(f"TLE line {number}: {field} (columns {a + 1}-{b}) is not a number: {line[a:b]!r}")
        if not line[68].isdigit():
            raise ValueError(f"TLE line {number}: column 69 must be the checksum digit, found {line[68]!r}")
        expected = tle_checksum(line)
        if int(line[68]) != expected:
            raise ValueError(
                f"TLE line {number}: checksum {line[68]} does not match the computed checksum {expected}")
        lines.append(line)
    if lines[0][2:7] != lines[1][2:7]:
        raise ValueError(
            f"TLE line 2: satellite number {lines[1][2:7]!r} differs from line 1's {lines[0][2:7]!r}")
    return lines[0], lines[1]


def _check_init(sat: Satrec, what: str) -> Satrec:
    if sat.error != 0:
        raise ValueError(f"{what}: SGP4 initialisation failed (error {sat.error}): "
                         f"{SGP4_ERRORS.get(sat.error, 'unknown error')}")
    return sat


def satrec_from_tle(line1: str, line2: str) -> Satrec:
    """Validated ``Satrec`` from a TLE (WGS-72, as TLEs are fitted)."""
    l1, l2 = validate_tle(line1, line2)
    return _check_init(Satrec.twoline2rv(l1, l2, WGS72), "TLE")


def satrec_from_elements(
    *,
    epoch_utc: datetime,
    eccentricity: float,
    inclination_deg: float,
    raan_deg: float,
    arg_perigee_deg: float,
    mean_anomaly_deg: float,
    semi_major_axis_km: float | None = None,
    altitude_km: float | None = None,
    bstar: float = 0.0,
    satnum: int = 99999,
) -> Satrec:
    """``Satrec`` from SGP4 mean elements (TEME, Kozai mean motion) via sgp4's own ``sgp4init``.

    Give exactly one of semi_major_axis_km or altitude_km (= a - 6378.135 km).
    """
    if (semi_major_axis_km is None) == (altitude_km is None):
        raise ValueError("give exactly one of semi_major_axis_km or altitude_km")
    a_km = semi_major_axis_km if semi_major_axis_km is not None else WGS72_RADIUS_KM + altitude_km
    if not a_km > WGS72_RADIUS_KM:
        raise ValueError(f"semi-major axis {a_km} km is inside the Earth (R = {WGS72_RADIUS_KM} km)")
    if not 0.0 <= eccentricity < 1.0:
        raise ValueError(f"eccentricity={eccentricity}: expected 0 <= e < 1")
    n_rad_min = math.sqrt(WGS72_MU_KM3_S2 / a_km**3) * 60.0
    epoch = as_utc_naive(epoch_utc)
    jd, fr = julian_dates(epoch, 0.0)
    sat = Satrec()
    sat.sgp4init(
        WGS72, "i", satnum, float((jd[0] - _JD_1949_12_31) + fr[0]),
        bstar, 0.0, 0.0, eccentricity,
        math.radians(arg_perigee_deg), math.radians(inclination_deg), math.radians(mean_anomaly_deg),
        n_rad_min, math.radians(raan_deg),
    )
    return _check_init(sat, "mean elements")


def satrec_epoch(sat: Satrec) -> datetime:
    """Element-set epoch as a naive UTC datetime (microsecond resolution)."""
    days = (sat.jdsatepoch - 2440587.5) + sat.jdsatepochF  # Unix epoch JD
    return datetime(1970, 1, 1) + timedelta(microseconds=round(days * 86400e6))


def propagate(sat: Satrec, jd, fr) -> tuple[np.ndarray, np.ndarray]:
    """TEME position (T, 3) m and velocity (T, 3) m/s at the two-part Julian dates (UTC) jd, fr.

    One vectorised ``sgp4_array`` call. Raises ValueError at the first time sgp4 flags an error.
    """
    jd = np.ascontiguousarray(np.atleast_1d(jd), dtype=np.float64)
    fr = np.ascontiguousarray(np.atleast_1d(fr), dtype=np.float64)
    err, r_km, v_km_s = sat.sgp4_array(jd, fr)
    if np.any(err):
        k = int(np.flatnonzero(err)[0])
        minutes = ((jd[k] - sat.jdsatepoch) + (fr[k] - sat.jdsatepochF)) * 1440.0
        raise ValueError(
            f"SGP4 error {int(err[k])} at sample {k} ({minutes:.3f} min from the element epoch): "
            f"{SGP4_ERRORS.get(int(err[k]), 'unknown error')}")
    return r_km * 1e3, v_km_s * 1e3


def propagate_from(sat: Satrec, start_utc: datetime, t_s) -> tuple[np.ndarray, np.ndarray]:
    """:func:`propagate` at start_utc + t_s (s)."""
    jd, fr = julian_dates(start_utc, t_s)
    return propagate(sat, jd, fr)
