"""Back-to-back equivalence of two recordings, signal by signal.

A sample x(t) of one side is matched when the other side y, linearly interpolated, comes within
``abs + rel * |x(t)|`` of it somewhere in [t - time_shift_s, t + time_shift_s] (its range over
that window, by continuity: exactly the time-shift tolerance). Both directions are checked (A's
samples against B, B's against A), where the window meets the other side's time span. A NaN
sample is matched by a NaN in the window; a finite one by a finite value. Members pair up
(a side with one member is paired with each of the other's); components are compared one by one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from verify.gates.tolerances import Tolerance

EQUIVALENT, VIOLATED, MISMATCH = "equivalent", "violated", "mismatch"


@dataclass(frozen=True)
class Violation:
    side: str  # "A" (A's sample against B) or "B"
    time_s: float  # the sample's time on its own side
    component: str  # e.g. "omega_b[2]", "omega_b[2] member 1"
    index: int  # column of the folded (T, members x components) array
    value: float  # the sample
    deviation: float  # its distance from the other side's range in the window
    allowed: float

    @property
    def excess(self) -> float:
        return self.deviation - self.allowed


@dataclass(frozen=True)
class SignalResult:
    name: str
    status: str
    tolerance: Tolerance
    compared: int  # samples compared, both directions
    max_deviation: float | None
    first: Violation | None = None
    worst: Violation | None = None
    violations: int = 0
    note: str = ""


def fold(values: np.ndarray, members: int) -> np.ndarray:
    """(N, T, ...) -> (T, members x components); a single member is repeated ``members`` times."""
    v = np.asarray(values, dtype=float)
    v = v.reshape(v.shape[0], v.shape[1], -1)
    if v.shape[0] == 1 and members > 1:
        v = np.repeat(v, members, axis=0)
    return v.transpose(1, 0, 2).reshape(v.shape[1], -1)


def component_names(name: str, values: np.ndarray, members: int) -> list[str]:
    k = int(np.prod(values.shape[2:], dtype=int))
    comps = [name] if values.ndim == 2 else [f"{name}[{c}]" for c in range(k)]
    return [c + (f" member {m}" if members > 1 else "") for m in range(members) for c in comps]


def compare_signal(name: str, t_a, a: np.ndarray, t_b, b: np.ndarray, tol: Tolerance) -> SignalResult:
    """Compare one signal, ``a`` and ``b`` as recorded (N, T, ...) on grids ``t_a``, ``t_b``."""
    if a.shape[0] != b.shape[0] and 1 not in (a.shape[0], b.shape[0]):
        return SignalResult(name, MISMATCH, tol, 0, None, note=f"{a.shape[0]} members against {b.shape[0]}")
    if a.shape[2:] != b.shape[2:] and int(np.prod(a.shape[2:])) != int(np.prod(b.shape[2:])):
        return SignalResult(name, MISMATCH, tol, 0, None, note=f"components {a.shape[2:]} against {b.shape[2:]}")
    members = max(a.shape[0], b.shape[0])
    fa, fb = fold(a, members), fold(b, members)
    labels = component_names(name, a if a.ndim >= b.ndim else b, members)
    firsts, worsts, compared, count, max_dev = [], [], 0, 0, 0.0
    for side, t_x, x, t_y, y in (("A", t_a, fa, t_b, fb), ("B", t_b, fb, t_a, fa)):
        t_x = np.asarray(t_x, dtype=float)
        inside, dev = deviation(t_x, x, np.asarray(t_y, dtype=float), y, tol.time_shift_s)
        times, v = t_x[inside], x[inside]
        allowed = tol.abs + tol.rel * np.abs(np.nan_to_num(v, nan=0.0))
        compared += v.size
        max_dev = max(max_dev, float(dev.max(initial=0.0)))
        bad = dev > allowed
        if not bad.any():
            continue
        count += int(bad.sum())
        make = lambda r, c: Violation(side, float(times[r]), labels[c], int(c), float(v[r, c]), float(dev[r, c]), float(allowed[r, c]))
        r = int(np.argmax(bad.any(axis=1)))
        firsts.append(make(r, int(np.argmax(bad[r]))))
        excess = np.where(bad, dev - allowed, -np.inf)
        worsts.append(make(*np.unravel_index(int(np.argmax(excess)), excess.shape)))
    if compared == 0:
        return SignalResult(name, MISMATCH, tol, 0, None, note="the two recordings share no time")
    if not count:
        return SignalResult(name, EQUIVALENT, tol, compared, max_dev)
    first = min(firsts, key=lambda v: (v.time_s, v.side))
    return SignalResult(name, VIOLATED, tol, compared, max_dev, first, max(worsts, key=lambda v: v.excess), count)


def deviation(t_x: np.ndarray, x: np.ndarray, t_y: np.ndarray, y: np.ndarray, shift: float) -> tuple[np.ndarray, np.ndarray]:
    """(inside (T_x,), deviation (T_inside, C)): the samples of ``x`` whose window
    [t - shift, t + shift] meets ``y``'s span, and each one's distance from ``y``'s range in it."""
    inside = (t_x + shift >= t_y[0]) & (t_x - shift <= t_y[-1])
    t = t_x[inside]
    lo_t, hi_t = np.clip(t - shift, t_y[0], t_y[-1]), np.clip(t + shift, t_y[0], t_y[-1])
    ends = [np.column_stack([np.interp(when, t_y, y[:, c]) for c in range(y.shape[1])]) for when in (lo_t, hi_t)]
    lo, hi = np.fmin(*ends), np.fmax(*ends)
    has_nan = np.isnan(ends[0]) | np.isnan(ends[1])
    start, stop = np.searchsorted(t_y, lo_t, side="right"), np.searchsorted(t_y, hi_t, side="left")
    inner = start < stop  # samples of y strictly inside the window
    if inner.any():
        bounds = np.column_stack([start[inner], stop[inner]]).ravel()
        lo[inner] = np.fmin(lo[inner], np.fmin.reduceat(y, bounds, axis=0)[::2])
        hi[inner] = np.fmax(hi[inner], np.fmax.reduceat(y, bounds, axis=0)[::2])
        has_nan[inner] |= np.maximum.reduceat(np.isnan(y), bounds, axis=0)[::2]
    v = x[inside]
    with np.errstate(invalid="ignore"):
        dev = np.maximum(0.0, np.maximum(lo - v, v - hi))
    dev = np.where(np.isnan(v), np.where(has_nan, 0.0, np.inf), np.where(np.isnan(lo), np.inf, dev))
    return inside, dev
