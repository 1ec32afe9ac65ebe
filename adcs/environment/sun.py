"""Sun: geocentric unit vector and Earth-sun distance in the simulator's inertial frame (TEME of date).

Equation: the Astronomical Almanac's low-precision solar coordinates, as Vallado, *Fundamentals
of Astrodynamics and Applications*, 4th ed., Algorithm 29 (sec. 5.1.1, Example 5-1)::

    T       = (JD - 2451545.0) / 36525                 (UT1 ~ TDB ~ UTC here: see below)
    lam_M   = 280.460 deg + 36000.771 deg T            mean longitude
    M       = 357.5291092 deg + 35999.05034 deg T      mean anomaly
    lam_ecl = lam_M + 1.914666471 deg sin M + 0.019994643 deg sin 2M
    d       = 1.000140612 - 0.016708617 cos M - 0.000139589 cos 2M        AU
    eps     = 23.439291 deg - 0.0130042 deg T
    s_mod   = [cos lam_ecl, cos eps sin lam_ecl, sin eps sin lam_ecl]

Frame: s_mod is referred to the mean equator and mean equinox of date (MOD; lam_ecl includes the
annual aberration, -20.5 arcsec, but not nutation). It is rotated into TEME of date with
:func:`adcs.environment.frames.mod_to_teme_matrix` (nutation, then the equation of the equinoxes).
MOD and TEME differ by at most ~0.005 deg (nutation: 17.2 arcsec in longitude, 9.2 arcsec in
obliquity), below the formula's accuracy, but the conversion is kept so that the residual is the
formula's alone.

Accuracy: 0.01 deg in direction (the Almanac's stated figure, 1950-2050), ~1e-4 AU in distance.
Using UTC for both UT1 and TDB moves the sun by at most 69 s of its motion (0.0008 deg).
The vector is geocentric: the spacecraft-to-sun direction differs by the parallax r/d < 0.003 deg in
LEO, ignored. Units: unit vector (dimensionless), distance in m (1 AU = 149597870700 m, IAU 2012).
"""

from __future__ import annotations

import numpy as np

from .frames import apply_matrices, julian_centuries, mod_to_teme_matrix

__all__ = ["AU_M", "sun_mod", "sun_teme"]

AU_M = 149597870700.0


def sun_mod(jd, fr) -> tuple[np.ndarray, np.ndarray]:
    """Almanac sun, mean of date: unit vector (T, 3) and Earth-sun distance (T,) in m."""
    t = julian_centuries(np.atleast_1d(jd), np.atleast_1d(fr))
    lam_m = 280.460 + 36000.771 * t
    m = np.radians(357.5291092 + 35999.05034 * t)
    lam = np.radians(lam_m + 1.914666471 * np.sin(m) + 0.019994643 * np.sin(2.0 * m))
    d_au = 1.000140612 - 0.016708617 * np.cos(m) - 0.000139589 * np.cos(2.0 * m)
    eps = np.radians(23.439291 - 0.0130042 * t)
    s = np.stack([np.cos(lam), np.cos(eps) * np.sin(lam), np.sin(eps) * np.sin(lam)], axis=-1)
    return s, d_au * AU_M


def sun_teme(jd, fr) -> tuple[np.ndarray, np.ndarray]:
    """Sun in the inertial frame (TEME of date): unit vector (T, 3) and distance (T,) in m."""
    s_mod, d_m = sun_mod(jd, fr)
    s = apply_matrices(mod_to_teme_matrix(np.atleast_1d(jd), np.atleast_1d(fr)), s_mod)
    return s / np.linalg.norm(s, axis=-1, keepdims=True), d_m
