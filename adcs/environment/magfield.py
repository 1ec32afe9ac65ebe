"""Geomagnetic field: IGRF-14 along a trajectory, in the inertial frame (TEME of date), tesla.

Model: International Geomagnetic Reference Field, 14th generation (Alken et al., IAGA V-MOD, 2024;
doi:10.5281/zenodo.14012302), degree 13, evaluated by ``ppigrf.igrf_gc`` (K. Laundal, MIT), which
returns the geocentric spherical components (B_r, B_theta, B_phi) in nT at (r km, colatitude deg,
east longitude deg). Validity: 1900-2030 (2025-2030 is the secular-variation forecast); the
internal (core) field only: crustal anomalies (~10-100 nT at 600 km) and external currents
(tens of nT quiet, up to ~1000 nT in storms at high latitude) are not modelled.

Conversion (exact, geocentric): with theta = colatitude, phi = longitude,

    e_r     = [sin th cos ph, sin th sin ph,  cos th]
    e_theta = [cos th cos ph, cos th sin ph, -sin th]   (points south)
    e_phi   = [-sin ph,       cos ph,         0     ]   (points east)
    B_ef = B_r e_r + B_theta e_theta + B_phi e_phi,     B_i = C_ei^T B_ef,  1 nT = 1e-9 T

with C_ei the TEME -> Earth-fixed rotation (GMST about z, :mod:`adcs.environment.frames`).
Local north/east/down at the point: N = -e_theta, E = e_phi, D = -e_r.

Cost: a run's field is kept in the set-up cache (adcs.core.derived_cache), keyed by the points'
bytes, the date, the degree and ppigrf's version: a warm run of the same orbit neither imports
ppigrf (and pandas) nor evaluates it (about 1 s of canx45_ato's two-orbit set-up, field and
on-board field together). ppigrf rereads its coefficient file on every call (~15 ms), so the field is evaluated in few
calls, with the coefficients at one date (the run's mid-point): the field's secular variation is
< 200 nT/yr, i.e. < 0.3 nT per day of run, far below the model's own error. ppigrf holds its
Legendre functions for every point at once (~10 kB a point, measured: a 2-day run would need
2 GB), so the points go CHUNK_POINTS at a time; the result is point by point the same.
"""

from __future__ import annotations

import hashlib
import warnings
from datetime import datetime
from importlib import metadata

import numpy as np

from adcs.core import derived_cache

from .frames import as_utc_naive, ecef_to_geocentric, ecef_to_teme, teme_to_ecef

__all__ = ["IGRF_VALID_FROM", "IGRF_VALID_TO", "igrf_ecef_t", "igrf_teme_t", "spherical_to_ecef"]

IGRF_VALID_FROM = datetime(1900, 1, 1)
IGRF_VALID_TO = datetime(2030, 1, 1)
CHUNK_POINTS = 20_000  # points per ppigrf call: ~200 MB of its working arrays, ~15 ms overhead
#: each ppigrf call is padded (repeating its last point) to a multiple of this many points: its
#: sum over the coefficients is a BLAS product whose last rows, past the kernel's unrolled
#: blocks, round differently (1e-20 T); padded, every point is summed alike wherever it falls,
#: so a segment's field is bit for bit the whole run's (adcs.fly.segments)
PAD_POINTS = 64
_POLE_GUARD_DEG = 1e-7  # B_phi divides by sin(colatitude): keep points off the exact pole


def spherical_to_ecef(b_r, b_theta, b_phi, colat_rad, lon_rad) -> np.ndarray:
    """Cartesian Earth-fixed vector (T, 3) from geocentric spherical components (T,) each."""
    st, ct = np.sin(colat_rad), np.cos(colat_rad)
    sp, cp = np.sin(lon_rad), np.cos(lon_rad)
    return np.stack([
        b_r * st * cp + b_theta * ct * cp - b_phi * sp,
        b_r * st * sp + b_theta * ct * sp + b_phi * cp,
        b_r * ct - b_theta * st,
    ], axis=-1)


def igrf_ecef_t(r_e_m, date: datetime, max_degree: int = 13) -> np.ndarray:
    """IGRF-14 field (T, 3) in tesla, Earth-fixed axes, at Earth-fixed points r_e_m (T, 3) m.

    ppigrf calls of CHUNK_POINTS points, coefficients interpolated at ``date`` (UTC), the sum
    truncated at degree ``max_degree`` (13: the full model; the flight software's own field may
    be cut, adcs.fsw.ephemeris).
    """
    date = as_utc_naive(date)
    if not IGRF_VALID_FROM <= date <= IGRF_VALID_TO:
        raise ValueError(f"date={date.isoformat()}: IGRF-14 is defined from {IGRF_VALID_FROM.date()} "
                         f"to {IGRF_VALID_TO.date()}")
    r_e_m = np.ascontiguousarray(r_e_m, dtype=np.float64)
    inputs = (hashlib.sha256(r_e_m.tobytes()).hexdigest(), r_e_m.shape, date.isoformat(), max_degree,
              metadata.version("ppigrf"))
    return derived_cache.cached("igrf", inputs, lambda: _igrf_ecef_t(r_e_m, date, max_degree))


def _igrf_ecef_t(r_e_m: np.ndarray, date: datetime, max_degree: int) -> np.ndarray:
    """:func:`igrf_ecef_t` computed: ppigrf in chunks (module docstring)."""
    import ppigrf  # here, not at module import: it brings pandas (0.2 s), and runs without an orbit need neither

    radius_m, colat, lon = ecef_to_geocentric(r_e_m)
    colat_deg = np.clip(np.degrees(colat), _POLE_GUARD_DEG, 180.0 - _POLE_GUARD_DEG)
    lon_deg = np.degrees(lon)
    b_r, b_theta, b_phi = (np.empty(radius_m.shape) for _ in range(3))
    for i in range(0, radius_m.size, CHUNK_POINTS):
        part = slice(i, i + CHUNK_POINTS)
        n = radius_m[part].size
        pad = lambda a: np.pad(a[part], (0, -n % PAD_POINTS), mode="edge")  # noqa: E731
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FutureWarning)  # pandas deprecation chatter inside ppigrf
            chunk = ppigrf.igrf_gc(pad(radius_m) / 1e3, pad(colat_deg), pad(lon_deg), date, max_degree=max_degree)
        # ppigrf prepends a time axis of length 1 (one date): shapes (1, n) -> (n,)
        for out, b in zip((b_r, b_theta, b_phi), chunk):
            out[part] = np.asarray(b, dtype=np.float64).reshape(-1)[:n]
    return spherical_to_ecef(b_r, b_theta, b_phi, np.radians(colat_deg), lon) * 1e-9


def igrf_teme_t(r_i_m, jd, fr, date: datetime) -> np.ndarray:
    """IGRF-14 field (T, 3) in tesla, inertial (TEME) axes, along TEME positions r_i_m (T, 3) m."""
    r_e = teme_to_ecef(r_i_m, jd, fr)
    return ecef_to_teme(igrf_ecef_t(r_e, date), jd, fr)
