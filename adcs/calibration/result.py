"""What a calibration returns: values under the scenario schema's keys and units, with uncertainty.

A :class:`Fit` holds, for one model section (``section``, e.g. ``spacecraft.sensors.magnetometer``),
the fitted values keyed and unit-ed as the schema writes them (``believed_gain_counts_per_ut``:
three numbers in counts per uT), their 1-sigma uncertainties under the same keys, and the
covariance of the fit's parameter vector in the same units (``parameters`` names each row as
``key[i]``). ``not_observable`` states what the method cannot see; ``residuals`` are named
arrays for the report's plots; ``summary`` the lines of its text summary.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Fit", "NotConverged", "flat_names"]


class NotConverged(Exception):
    """The fit did not converge: nothing is written (the command's exit 1)."""


@dataclass
class Fit:
    kind: str
    method: str
    section: str  # dotted schema path of the section the values belong to
    values: dict[str, float | list[float]]
    sigma: dict[str, float | list[float]]
    parameters: list[str]  # rows of the covariance: key or key[i], in the units of values
    covariance: np.ndarray
    not_observable: list[str] = field(default_factory=list)
    residuals: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)  # plot title -> {name: array}
    summary: list[str] = field(default_factory=list)


def flat_names(values: dict) -> list[str]:
    """``key`` for a scalar, ``key[i]`` for each item of a list: the covariance's row names."""
    names = []
    for key, value in values.items():
        names += [f"{key}[{i}]" for i in range(len(value))] if isinstance(value, (list, tuple)) else [key]
    return names
