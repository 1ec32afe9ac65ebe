"""Earth shadow: sunlit fraction of the solar disc seen from the spacecraft (1 = full sun, 0 = umbra).

Conical model with penumbra (default; Montenbruck & Gill, *Satellite Orbits*, 2000, sec. 3.4.2,
eqs. 3.85-3.87): with s = r_sun - r the spacecraft-to-sun vector,

    a = asin(R_sun / |s|)          apparent radius of the sun
    b = asin(R_E / |r|)            apparent radius of the Earth
    c = acos(-r . s / (|r| |s|))   apparent separation of the two centres

    c >= a + b          -> nu = 1                      (full sun)
    c <= b - a          -> nu = 0                      (umbra)
    c <= a - b          -> nu = 1 - b^2 / a^2          (annular; impossible in LEO)
    otherwise           -> nu = 1 - A / (pi a^2),  A = a^2 acos(x/a) + b^2 acos((c - x)/b) - c y,
                           x = (c^2 + a^2 - b^2) / (2c),  y = sqrt(a^2 - x^2)

(the area of overlap of two discs). R_sun = 696,000 km, R_E = 6378.137 km (a sphere: the Earth's
flattening shifts shadow entry by up to ~10 s at high latitude, and refraction/the atmosphere's
optical depth, ~50 km of grazing height, are ignored).

Cylindrical model (Vallado, 4th ed., sec. 5.3, the cylindrical case of the SHADOW algorithm): in shadow when
r . u_sun < 0 and |r - (r . u_sun) u_sun| < R_E; nu is then 0 or 1 (no penumbra).

Inputs: r_i_m (T, 3) spacecraft position, sun_i (T, 3) geocentric unit vector, sun_distance_m (T,),
all in one inertial frame. Output: nu (T,) in [0, 1].
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "SUN_RADIUS_M",
    "EARTH_RADIUS_M",
    "SHADOW_MODELS",
    "sunlit_fraction",
    "conical_sunlit_fraction",
    "cylindrical_sunlit_fraction",
    "illumination_flags",
    "eclipse_windows",
]

SUN_RADIUS_M = 6.96e8
EARTH_RADIUS_M = 6378137.0
SHADOW_MODELS = ("conical", "cylindrical")
_FULL = 1.0 - 1e-12


def conical_sunlit_fraction(r_i_m, sun_i, sun_distance_m) -> np.ndarray:
    """Sunlit fraction with umbra and penumbra (Montenbruck & Gill 3.4.2), (T,)."""
    r = np.asarray(r_i_m, dtype=np.float64)
    s = np.asarray(sun_i, dtype=np.float64) * np.asarray(sun_distance_m, dtype=np.float64)[:, None] - r
    rn = np.linalg.norm(r, axis=-1)
    sn = np.linalg.norm(s, axis=-1)
    a = np.arcsin(np.clip(SUN_RADIUS_M / sn, -1.0, 1.0))
    b = np.arcsin(np.clip(EARTH_RADIUS_M / rn, -1.0, 1.0))
    c = np.arccos(np.clip(-np.einsum("ti,ti->t", r, s) / (rn * sn), -1.0, 1.0))

    nu = np.ones_like(c)
    umbra = c <= b - a
    annular = c <= a - b
    partial = (c < a + b) & ~umbra & ~annular
    nu[umbra] = 0.0
    nu[annular] = 1.0 - (b[annular] / a[annular]) ** 2
    if np.any(partial):
        ap, bp, cp = a[partial], b[partial], c[partial]
        x = (cp**2 + ap**2 - bp**2) / (2.0 * cp)
        y = np.sqrt(np.maximum(ap**2 - x**2, 0.0))
        area = (ap**2 * np.arccos(np.clip(x / ap, -1.0, 1.0))
                + bp**2 * np.arccos(np.clip((cp - x) / bp, -1.0, 1.0)) - cp * y)
        nu[partial] = 1.0 - area / (np.pi * ap**2)
    return np.clip(nu, 0.0, 1.0)


def cylindrical_sunlit_fraction(r_i_m, sun_i) -> np.ndarray:
    """Sunlit fraction, cylindrical shadow (0 or 1), (T,)."""
    r = np.asarray(r_i_m, dtype=np.float64)
    u = np.asarray(sun_i, dtype=np.float64)
    along = np.einsum("ti,ti->t", r, u)
    perp = np.linalg.norm(r - along[:, None] * u, axis=-1)
    return np.where((along < 0.0) & (perp < EARTH_RADIUS_M), 0.0, 1.0)


def sunlit_fraction(r_i_m, sun_i, sun_distance_m, *, model: str = "conical") -> np.ndarray:
    """Sunlit fraction (T,) with the named model ('conical' default, or 'cylindrical')."""
    if model == "conical":
        return conical_sunlit_fraction(r_i_m, sun_i, sun_distance_m)
    if model == "cylindrical":
        return cylindrical_sunlit_fraction(r_i_m, sun_i)
    raise ValueError(f"model={model!r}: expected one of {SHADOW_MODELS}")


def illumination_flags(nu) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Boolean (sunlit, penumbra, umbra) flags, each (T,): nu == 1, 0 < nu < 1, nu == 0."""
    nu = np.asarray(nu, dtype=np.float64)
    sunlit = nu >= _FULL
    umbra = nu <= 0.0
    return sunlit, ~sunlit & ~umbra, umbra


def eclipse_windows(t_s, nu) -> list[tuple[float, float]]:
    """Eclipse windows [(start_s, end_s), ...]: maximal runs of samples with nu < 1 (any shadow).

    start_s is the first shadowed sample, end_s the first fully sunlit sample after it (so the
    window length is a multiple of the grid step); a window still open at the end of the run ends at
    t_s[-1], one open at the start begins at t_s[0].
    """
    t = np.asarray(t_s, dtype=np.float64)
    shadow = np.asarray(nu, dtype=np.float64) < _FULL
    if t.shape != shadow.shape:
        raise ValueError(f"t_s has shape {t.shape} but nu has shape {shadow.shape}")
    edges = np.diff(shadow.astype(np.int8))
    starts = list(np.flatnonzero(edges == 1) + 1)
    ends = list(np.flatnonzero(edges == -1) + 1)
    if shadow.size and shadow[0]:
        starts.insert(0, 0)
    windows = []
    for k, i in enumerate(starts):
        j = ends[k] if k < len(ends) else None
        windows.append((float(t[i]), float(t[j]) if j is not None else float(t[-1])))
    return windows
