"""Bearing life (GNB ADCS reference section 5, "Bearing life"):

    L = A1 A2 A3 (16700 / N) (C / P)^K   hours           (the basic rating life L10 in hours, ISO 281)

A1 the reliability factor (ISO 281:1990 table: 90 % 1, 95 % 0.62, 96 % 0.53, 97 % 0.44,
98 % 0.33, 99 % 0.21), A2 the material factor (1.0 standard steel), A3 the lubrication
factor, N the speed in rpm, C the rated load, P the actual (pre)load, K the load-life exponent
(3 for ball bearings, 10/3 for roller bearings). The inverse gives the preload allowed for a
target life: P = C (A1 A2 A3 16700 / (N L))^(1/K). Boundary units (rpm, N, hours) in and out:
the formula's constant 16700 is in those units.
"""

from __future__ import annotations

import math

__all__ = ["RELIABILITY_FACTOR", "life_hours", "allowed_preload_n", "exponent_for"]

#: ISO 281:1990 a1 by reliability (the reference's A1 = 0.21 at 99 %)
RELIABILITY_FACTOR = {0.90: 1.0, 0.95: 0.62, 0.96: 0.53, 0.97: 0.44, 0.98: 0.33, 0.99: 0.21}


def _a1(reliability: float) -> float:
    for level, factor in RELIABILITY_FACTOR.items():
        if abs(level - reliability) < 1e-9:
            return factor
    raise ValueError(f"reliability={reliability}: expected one of {sorted(RELIABILITY_FACTOR)} (ISO 281 a1 table)")


def life_hours(preload_n: float, *, speed_rpm: float, rated_load_n: float, reliability: float = 0.99,
               a2: float = 1.0, a3: float = 1.0, exponent: float = 3.0) -> float:
    """L in hours for the preload P (module docstring)."""
    if preload_n <= 0 or speed_rpm <= 0 or rated_load_n <= 0:
        raise ValueError("preload_n, speed_rpm and rated_load_n must be positive")
    return _a1(reliability) * a2 * a3 * (16700.0 / speed_rpm) * (rated_load_n / preload_n) ** exponent


def allowed_preload_n(target_hours: float, *, speed_rpm: float, rated_load_n: float, reliability: float = 0.99,
                      a2: float = 1.0, a3: float = 1.0, exponent: float = 3.0) -> float:
    """The largest preload P giving at least ``target_hours`` (the inverse of :func:`life_hours`)."""
    if target_hours <= 0:
        raise ValueError("target_hours must be positive")
    factor = _a1(reliability) * a2 * a3 * 16700.0 / (speed_rpm * target_hours)
    return rated_load_n * factor ** (1.0 / exponent)


def exponent_for(preload_n: float, target_hours: float, *, speed_rpm: float, rated_load_n: float,
                 reliability: float = 0.99, a2: float = 1.0, a3: float = 1.0) -> float:
    """The exponent K for which ``preload_n`` gives exactly ``target_hours``: what a stated
    preload implies of the exponent its author used."""
    factor = _a1(reliability) * a2 * a3 * 16700.0 / speed_rpm
    return math.log(target_hours / factor) / math.log(rated_load_n / preload_n)
