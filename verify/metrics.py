"""Metrics: reduce a sampled signal to one number over a window or after a trigger.

All on SI samples (t_s (T,), x (T,)); none of them interpolates between samples, so a
settling time is resolved to the recording period (the control period).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Settling:
    settled: bool
    time_s: float  # settling time after the trigger; if not settled, the observed span
    band: float


def settling_time(t_s: np.ndarray, x: np.ndarray, t0: float, t_end: float, band: float) -> Settling:
    """Time after t0 after which |x| stays <= band up to t_end (2 % settling when band is 2 %
    of the step). Not settled when the last sample of the window is outside the band."""
    inside = (t_s >= t0 - 1e-9) & (t_s <= t_end + 1e-9)
    t, v = t_s[inside], np.abs(x[inside])
    outside = np.nonzero(v > band)[0]
    if outside.size and outside[-1] == v.size - 1:
        return Settling(False, float(t[-1] - t0), band)
    first_in = 0 if not outside.size else outside[-1] + 1
    return Settling(True, float(t[first_in] - t0), band)


def window_values(t_s: np.ndarray, x: np.ndarray, start_s: float, end_s: float) -> np.ndarray:
    """|x| (the norm over trailing axes for vectors) of the samples in [start_s, end_s]."""
    inside = (t_s >= start_s - 1e-9) & (t_s <= end_s + 1e-9)
    v = x[inside]
    return np.linalg.norm(v.reshape(v.shape[0], -1), axis=1) if v.ndim > 1 else np.abs(v)


def maximum(values: np.ndarray) -> float:
    return float(np.max(values))


def rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(values))))
