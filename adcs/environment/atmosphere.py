"""Atmospheric density: piecewise exponential model (no solar or geomagnetic activity dependence).

Equation (Vallado, *Fundamentals of Astrodynamics and Applications*, 4th ed., sec. 8.6.2, the
exponential model with Table 8-4, whose values come from the U.S. Standard Atmosphere 1976 below
25 km and CIRA-72 above)::

    rho(h) = rho_0 exp(-(h - h_0) / H)     for h_0 <= h < h_next

with h the height above the ellipsoid (km), h_0 the base height of the band, rho_0 its nominal
density (kg/m^3) and H its scale height (km). Validity: 0-1000 km; below 0 km the sea-level band is
used, above 1000 km the last band is extrapolated (density < 3e-15 kg/m^3, negligible torque).

Accuracy: a static mean atmosphere. The real thermosphere at 600 km varies by about a factor of 10
over the solar cycle and by ~2 day/night, so aero torques from this model are order-of-magnitude
figures. For activity-dependent density, NRLMSISE-00 (``nrlmsise00`` on PyPI) would need F10.7 and
Ap inputs per run; it is not used by default.
"""

from __future__ import annotations

import numpy as np

__all__ = ["EXPONENTIAL_TABLE", "exponential_density"]

# Vallado Table 8-4: base height (km), nominal density (kg/m^3), scale height (km).
EXPONENTIAL_TABLE = np.array([
    (0.0, 1.225, 7.249), (25.0, 3.899e-2, 6.349), (30.0, 1.774e-2, 6.682), (40.0, 3.972e-3, 7.554),
    (50.0, 1.057e-3, 8.382), (60.0, 3.206e-4, 7.714), (70.0, 8.770e-5, 6.549), (80.0, 1.905e-5, 5.799),
    (90.0, 3.396e-6, 5.382), (100.0, 5.297e-7, 5.877), (110.0, 9.661e-8, 7.263), (120.0, 2.438e-8, 9.473),
    (130.0, 8.484e-9, 12.636), (140.0, 3.845e-9, 16.149), (150.0, 2.070e-9, 22.523),
    (180.0, 5.464e-10, 29.740), (200.0, 2.789e-10, 37.105), (250.0, 7.248e-11, 45.546),
    (300.0, 2.418e-11, 53.628), (350.0, 9.518e-12, 53.298), (400.0, 3.725e-12, 58.515),
    (450.0, 1.585e-12, 60.828), (500.0, 6.967e-13, 63.822), (600.0, 1.454e-13, 71.835),
    (700.0, 3.614e-14, 88.667), (800.0, 1.170e-14, 124.64), (900.0, 5.245e-15, 181.05),
    (1000.0, 3.019e-15, 268.00),
])


def exponential_density(height_m) -> np.ndarray:
    """Density (kg/m^3), same shape as height_m (m above the WGS-84 ellipsoid)."""
    h_km = np.maximum(np.asarray(height_m, dtype=np.float64) / 1e3, 0.0)
    base = EXPONENTIAL_TABLE[:, 0]
    i = np.clip(np.searchsorted(base, h_km, side="right") - 1, 0, base.size - 1)
    return EXPONENTIAL_TABLE[i, 1] * np.exp(-(h_km - base[i]) / EXPONENTIAL_TABLE[i, 2])
