"""Reference frames and time: Julian dates, Earth rotation, TEME <-> Earth-fixed, ground track, LVLH.

The simulator's inertial frame is TEME (True Equator, Mean Equinox) of date, the frame SGP4 outputs.
Over a run it drifts from TEME of the run's epoch by precession, 50.3 arcsec/yr (0.14 arcsec/day),
which is ignored: "inertial frame = TEME of the run's epoch".

Equations (all batched over a leading time axis T; angles in rad, lengths in m):

* GMST, IAU-82 (Vallado, *Fundamentals of Astrodynamics and Applications*, 4th ed., eq. 3-47; the
  same expression as sgp4's ``gstime``, which defines the TEME/PEF relation)::

      GMST [s] = 67310.54841 + (876600 h + 8640184.812866 s) T_UT1 + 0.093104 T_UT1^2 - 6.2e-6 T_UT1^3
      T_UT1 = (JD_UT1 - 2451545.0) / 36525

  UT1 is taken equal to UTC (|UT1 - UTC| < 0.9 s, i.e. < 0.004 deg of Earth rotation, ~0.4 km of
  ground track); callers that have DUT1 may pass JD_UT1 directly.
* TEME -> Earth-fixed (PEF): r_ef = R3(GMST) r_teme (Vallado sec. 3.7, the TEME/PEF relation of SGP4, without polar motion; polar
  motion < 0.5 arcsec, 15 m on the ground, is ignored, so "Earth-fixed" = PEF ~ ITRF).
  v_ef = R3(GMST) v_teme - omega_E x r_ef, omega_E = 7.292115146706979e-5 rad/s.
* Geocentric spherical (r, colatitude, longitude) from Earth-fixed cartesian: exact.
* Geodetic latitude / height on WGS-84 (a = 6378137 m, f = 1/298.257223563) by fixed-point
  iteration (Vallado Algorithm 12); six iterations converge to < 1e-12 rad for |h| < 10,000 km.
* LVLH (orbit) frame, rows of C_oi = orbit axes expressed in inertial:
  o3 = -r/|r| (nadir), o2 = -(r x v)/|r x v| (negative orbit normal), o1 = o2 x o3 (along-track,
  = velocity direction for a circular orbit). v_o = C_oi @ v_i.
* Precession J2000 -> mean of date, IAU-76 (Lieske et al. 1977; Vallado sec. 3.7, IAU-76/FK5):
  r_mod = R3(-z) R2(theta) R3(-zeta) r_j2000.
* Nutation mean of date -> true of date, IAU-80 truncated to its four largest terms (Meeus,
  *Astronomical Algorithms*, 2nd ed., ch. 22; 0.5 arcsec in dpsi, 0.1 arcsec in deps):
  r_tod = R1(-eps) R3(-dpsi) R1(eps_bar) r_mod; then r_teme = R3(Eq_eq) r_tod, Eq_eq = dpsi cos(eps_bar)
  (Vallado sec. 3.7). Used to put the almanac sun (mean of date) and J2000 catalogue directions
  (e.g. star trackers) into TEME. Accuracy of J2000 -> TEME: ~1 arcsec (checked against Vallado
  Example 3-15 in the tests).

R1, R2, R3 are passive (frame) rotations: R3(a) = [[c, s, 0], [-s, c, 0], [0, 0, 1]].
Time arguments are two-part Julian dates (jd, fr) as used by sgp4 (jd + fr = JD), arrays of shape (T,).
"""

from __future__ import annotations

from datetime import datetime, timezone

import numpy as np
from sgp4.api import jday

__all__ = [
    "EARTH_ROTATION_RAD_S",
    "WGS84_A_M",
    "WGS84_F",
    "julian_dates",
    "gmst_rad",
    "axis_rotation",
    "rot1",
    "rot2",
    "rot3",
    "teme_to_ecef_matrix",
    "teme_to_ecef",
    "ecef_to_teme",
    "teme_to_ecef_velocity",
    "ecef_to_geocentric",
    "ecef_to_geodetic",
    "zenith_unit",
    "nadir_unit",
    "lvlh_matrix",
    "precession_j2000_to_mod",
    "nutation_angles",
    "mod_to_teme_matrix",
    "j2000_to_teme_matrix",
]

EARTH_ROTATION_RAD_S = 7.292115146706979e-5  # rad/s, IERS nominal (Vallado sec. 3.5)
WGS84_A_M = 6378137.0
WGS84_F = 1.0 / 298.257223563
_WGS84_E2 = WGS84_F * (2.0 - WGS84_F)
_ARCSEC = np.pi / (180.0 * 3600.0)
_J2000_JD = 2451545.0


# ----------------------------------------------------------------------------- time


def as_utc_naive(epoch: datetime) -> datetime:
    """A naive datetime meaning UTC (aware datetimes are converted to UTC first)."""
    if not isinstance(epoch, datetime):
        raise TypeError(f"epoch={epoch!r}: expected a datetime")
    if epoch.tzinfo is not None:
        epoch = epoch.astimezone(timezone.utc).replace(tzinfo=None)
    return epoch


def julian_dates(epoch_utc: datetime, t_s) -> tuple[np.ndarray, np.ndarray]:
    """Two-part Julian dates (jd, fr), each (T,), of the instants epoch_utc + t_s.

    jd holds the epoch's 0h-UTC Julian day number (ends in .5), fr the day fraction (may exceed 1),
    so that jd + fr keeps ~1e-11 day (1 us) resolution.
    """
    epoch = as_utc_naive(epoch_utc)
    t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
    jd0, fr0 = jday(epoch.year, epoch.month, epoch.day, epoch.hour, epoch.minute,
                    epoch.second + epoch.microsecond * 1e-6)
    return np.full(t.shape, jd0), fr0 + t / 86400.0


def julian_centuries(jd, fr) -> np.ndarray:
    return ((np.asarray(jd, dtype=np.float64) - _J2000_JD) + np.asarray(fr, dtype=np.float64)) / 36525.0


def gmst_rad(jd_ut1, fr_ut1) -> np.ndarray:
    """Greenwich mean sidereal time (IAU-82), rad in [0, 2 pi), shape (T,).

    Evaluated as 2 pi * (day fraction) + the slowly varying part, so that float64 keeps ~1e-11 rad.
    """
    jd = np.asarray(jd_ut1, dtype=np.float64)
    fr = np.asarray(fr_ut1, dtype=np.float64)
    t = julian_centuries(jd, fr)
    # 876600 h * 3600 s/h * T = 86400 s * 36525 T = 86400 s * (days since J2000): whole turns + UT fraction.
    days = (jd - _J2000_JD) + fr
    frac_day = np.mod(days, 1.0)  # days since J2000 noon, fractional part -> 2 pi per day
    gmst_s = 67310.54841 + 8640184.812866 * t + 0.093104 * t**2 - 6.2e-6 * t**3
    angle = 2.0 * np.pi * frac_day + gmst_s * (2.0 * np.pi / 86400.0)
    return np.mod(angle, 2.0 * np.pi)


# ------------------------------------------------------------------------- rotations


def axis_rotation(axis: int, a) -> np.ndarray:
    """Passive rotation by ``a`` (rad) about coordinate axis ``axis`` (0 x, 1 y, 2 z), (T, 3, 3):
    C = cos a 1 + (1 - cos a) e e^T - sin a e^x for the unit vector e of that axis."""
    a = np.atleast_1d(np.asarray(a, dtype=np.float64))
    c, s = np.cos(a), np.sin(a)
    i, j = (axis + 1) % 3, (axis + 2) % 3
    m = np.zeros(a.shape + (3, 3))
    m[..., axis, axis] = 1.0
    m[..., i, i] = c
    m[..., j, j] = c
    m[..., i, j] = s
    m[..., j, i] = -s
    return m


def rot1(a) -> np.ndarray:
    """Passive rotation about x, (T, 3, 3)."""
    return axis_rotation(0, a)


def rot2(a) -> np.ndarray:
    """Passive rotation about y, (T, 3, 3)."""
    return axis_rotation(1, a)


def rot3(a) -> np.ndarray:
    """Passive rotation about z, (T, 3, 3)."""
    return axis_rotation(2, a)


def apply_matrices(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Batched matrix-vector product m (T,3,3) @ v (T,3) -> (T,3)."""
    return np.einsum("tij,tj->ti", m, v)


# ------------------------------------------------------------------ TEME <-> Earth-fixed


def teme_to_ecef_matrix(jd_ut1, fr_ut1) -> np.ndarray:
    """C_ei (T, 3, 3): Earth-fixed (PEF) components = C_ei @ TEME components."""
    return rot3(gmst_rad(jd_ut1, fr_ut1))


def teme_to_ecef(r_i, jd_ut1, fr_ut1) -> np.ndarray:
    """Rotate TEME vectors (T, 3) into Earth-fixed axes (any unit; no transport term)."""
    theta = gmst_rad(jd_ut1, fr_ut1)
    r = np.asarray(r_i, dtype=np.float64)
    c, s = np.cos(theta), np.sin(theta)
    out = np.empty_like(r)
    out[:, 0] = c * r[:, 0] + s * r[:, 1]
    out[:, 1] = -s * r[:, 0] + c * r[:, 1]
    out[:, 2] = r[:, 2]
    return out


def ecef_to_teme(r_e, jd_ut1, fr_ut1) -> np.ndarray:
    """Rotate Earth-fixed vectors (T, 3) into TEME axes (inverse of :func:`teme_to_ecef`)."""
    theta = gmst_rad(jd_ut1, fr_ut1)
    r = np.asarray(r_e, dtype=np.float64)
    c, s = np.cos(theta), np.sin(theta)
    out = np.empty_like(r)
    out[:, 0] = c * r[:, 0] - s * r[:, 1]
    out[:, 1] = s * r[:, 0] + c * r[:, 1]
    out[:, 2] = r[:, 2]
    return out


def teme_to_ecef_velocity(r_i_m, v_i_m_s, jd_ut1, fr_ut1) -> np.ndarray:
    """Earth-fixed velocity (T, 3), m/s: v_ef = C_ei v_i - omega_E x r_ef."""
    r_e = teme_to_ecef(r_i_m, jd_ut1, fr_ut1)
    v_e = teme_to_ecef(v_i_m_s, jd_ut1, fr_ut1)
    v_e[:, 0] += EARTH_ROTATION_RAD_S * r_e[:, 1]
    v_e[:, 1] -= EARTH_ROTATION_RAD_S * r_e[:, 0]
    return v_e


# ----------------------------------------------------------------------- ground track


def ecef_to_geocentric(r_e_m) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Geocentric spherical coordinates of Earth-fixed points (T, 3), m.

    Returns (radius_m, colatitude_rad in [0, pi], longitude_rad in (-pi, pi]), each (T,).
    """
    r = np.asarray(r_e_m, dtype=np.float64)
    rho = np.hypot(r[:, 0], r[:, 1])
    radius = np.hypot(rho, r[:, 2])
    colat = np.arctan2(rho, r[:, 2])
    lon = np.arctan2(r[:, 1], r[:, 0])
    return radius, colat, lon


def ecef_to_geodetic(r_e_m) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """WGS-84 geodetic latitude (rad), longitude (rad) and ellipsoidal height (m), each (T,)."""
    r = np.asarray(r_e_m, dtype=np.float64)
    p = np.hypot(r[:, 0], r[:, 1])
    z = r[:, 2]
    lon = np.arctan2(r[:, 1], r[:, 0])
    lat = np.arctan2(z, p * (1.0 - _WGS84_E2))
    for _ in range(6):
        sin_lat = np.sin(lat)
        n = WGS84_A_M / np.sqrt(1.0 - _WGS84_E2 * sin_lat**2)
        lat = np.arctan2(z + n * _WGS84_E2 * sin_lat, p)
    sin_lat, cos_lat = np.sin(lat), np.cos(lat)
    n = WGS84_A_M / np.sqrt(1.0 - _WGS84_E2 * sin_lat**2)
    # Height formula that stays well conditioned at every latitude.
    h = p * cos_lat + z * sin_lat - WGS84_A_M**2 / n
    return lat, lon, h


def zenith_unit(r_i) -> np.ndarray:
    """Geocentric zenith r/|r| (T, 3), in the frame of r."""
    r = np.asarray(r_i, dtype=np.float64)
    return r / np.linalg.norm(r, axis=-1, keepdims=True)


def nadir_unit(r_i) -> np.ndarray:
    """Geocentric nadir -r/|r| (T, 3), in the frame of r."""
    return -zenith_unit(r_i)


def lvlh_matrix(r_i_m, v_i_m_s) -> np.ndarray:
    """C_oi (T, 3, 3), rows = LVLH axes (o1 along-track, o2 -orbit normal, o3 nadir) in inertial."""
    r = np.asarray(r_i_m, dtype=np.float64)
    v = np.asarray(v_i_m_s, dtype=np.float64)
    o3 = -r / np.linalg.norm(r, axis=-1, keepdims=True)
    h = np.cross(r, v)
    o2 = -h / np.linalg.norm(h, axis=-1, keepdims=True)
    o1 = np.cross(o2, o3)
    return np.stack([o1, o2, o3], axis=-2)


# ------------------------------------------------------------ precession and nutation


def precession_j2000_to_mod(jd_tt, fr_tt) -> np.ndarray:
    """IAU-76 precession matrix P (T, 3, 3): r_mod = P @ r_j2000."""
    t = julian_centuries(jd_tt, fr_tt)
    zeta = (2306.2181 * t + 0.30188 * t**2 + 0.017998 * t**3) * _ARCSEC
    theta = (2004.3109 * t - 0.42665 * t**2 - 0.041833 * t**3) * _ARCSEC
    z = (2306.2181 * t + 1.09468 * t**2 + 0.018203 * t**3) * _ARCSEC
    return rot3(-z) @ rot2(theta) @ rot3(-zeta)


def nutation_angles(jd_tt, fr_tt) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(dpsi, deps, eps_bar) in rad, each (T,): truncated IAU-80 nutation and mean obliquity.

    Meeus ch. 22: dpsi = -17.20" sin(Om) - 1.32" sin(2L) - 0.23" sin(2L') + 0.21" sin(2 Om),
    deps = 9.20" cos(Om) + 0.57" cos(2L) + 0.10" cos(2L') - 0.09" cos(2 Om); mean obliquity eq. 22.2.
    """
    t = julian_centuries(jd_tt, fr_tt)
    om = np.radians(125.04452 - 1934.136261 * t)
    lsun = np.radians(280.4665 + 36000.7698 * t)
    lmoon = np.radians(218.3165 + 481267.8813 * t)
    dpsi = (-17.20 * np.sin(om) - 1.32 * np.sin(2 * lsun) - 0.23 * np.sin(2 * lmoon)
            + 0.21 * np.sin(2 * om)) * _ARCSEC
    deps = (9.20 * np.cos(om) + 0.57 * np.cos(2 * lsun) + 0.10 * np.cos(2 * lmoon)
            - 0.09 * np.cos(2 * om)) * _ARCSEC
    eps_bar = (84381.448 - 46.8150 * t - 0.00059 * t**2 + 0.001813 * t**3) * _ARCSEC
    return dpsi, deps, eps_bar


def mod_to_teme_matrix(jd_tt, fr_tt) -> np.ndarray:
    """M (T, 3, 3): r_teme = M @ r_mod (nutation, then the equation of the equinoxes)."""
    dpsi, deps, eps_bar = nutation_angles(jd_tt, fr_tt)
    eps = eps_bar + deps
    nut = rot1(-eps) @ rot3(-dpsi) @ rot1(eps_bar)
    return rot3(dpsi * np.cos(eps_bar)) @ nut


def j2000_to_teme_matrix(jd_tt, fr_tt) -> np.ndarray:
    """(T, 3, 3): r_teme = M @ r_j2000 (IAU-76 precession, truncated IAU-80 nutation).

    Use it to bring J2000/ICRF directions (star catalogues, inertial targets) into the simulator's
    inertial frame: the two differ by 0.36 deg in 2026.
    """
    return mod_to_teme_matrix(jd_tt, fr_tt) @ precession_j2000_to_mod(jd_tt, fr_tt)
