"""The one place where boundary units (YAML, reports) meet SI.

Inside the simulator every quantity is SI with angles in radians. Config fields carry their
unit in their name (``angle_deg``, ``max_speed_rpm``, ``max_torque_mn_m``); this module holds
the factors that turn those units into SI and back, keyed by the unit names requirement
files and reports use.
"""

from __future__ import annotations

import math

DEG = math.pi / 180.0  # rad per degree
ARCSEC = DEG / 3600.0  # rad per arcsecond
ARCMIN = DEG / 60.0  # rad per arcminute
RPM = 2.0 * math.pi / 60.0  # rad/s per revolution per minute
MILLI = 1e-3  # mN m -> N m, mN m s -> N m s

#: Each unit a requirement or report may name -> (SI factor, SI unit): value_si = value * factor.
UNITS: dict[str, tuple[float, str]] = {
    "s": (1.0, "s"),
    "min": (60.0, "s"),
    "rad": (1.0, "rad"),
    "deg": (DEG, "rad"),
    "arcmin": (ARCMIN, "rad"),
    "arcsec": (ARCSEC, "rad"),
    "rad/s": (1.0, "rad/s"),
    "deg/s": (DEG, "rad/s"),
    "rpm": (RPM, "rad/s"),
    "N m": (1.0, "N m"),
    "mN m": (MILLI, "N m"),
    "N m s": (1.0, "N m s"),
    "mN m s": (MILLI, "N m s"),
    "T": (1.0, "T"),
    "uT": (1e-6, "T"),
    "nT": (1e-9, "T"),
    "m": (1.0, "m"),
    "km": (1000.0, "m"),
    "mm": (1e-3, "m"),
    "um": (1e-6, "m"),
    "N": (1.0, "N"),
    "h": (3600.0, "s"),
    "N m s/rad": (1.0, "N m s/rad"),
    "count": (1.0, "count"),
    "px": (1.0, "px"),
    "1": (1.0, "1"),
    "%": (0.01, "1"),
}


def si_unit(unit: str) -> str:
    """The SI unit that ``unit`` measures the same quantity in (``deg`` -> ``rad``)."""
    return UNITS[unit][1]


def to_si(value: float, unit: str) -> float:
    """Convert ``value`` given in ``unit`` (a key of UNITS) to SI."""
    return value * UNITS[unit][0]


def from_si(value: float, unit: str) -> float:
    """Convert an SI ``value`` to ``unit`` (a key of UNITS)."""
    return value / UNITS[unit][0]
