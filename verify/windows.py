"""Windows of a requirement: which samples of a run it is judged on, from the recorded signals
and events of one batch member (docs/requirements-language.md, "Scope" and "Trigger").

A window is a boolean mask over the run's samples; :func:`intervals` turns it into the list of
[start, end] intervals (sample times) it covers, for reports and plots.
"""

from __future__ import annotations

import numpy as np

from adcs.core.signals import Event, Signals
from adcs.environment.orbit import WGS72_MU_KM3_S2

_EPS = 1e-9  # s: sample times are multiples of the control period; events fall on them


class WindowError(Exception):
    """The window needs a signal or event the run did not record (the requirement is ``error``)."""


def intervals(t_s: np.ndarray, mask: np.ndarray) -> list[tuple[float, float]]:
    """[(t first, t last)] of each run of consecutive True samples."""
    edges = np.flatnonzero(np.diff(np.r_[0, np.asarray(mask, dtype=np.int8), 0]))
    return [(float(t_s[a]), float(t_s[b - 1])) for a, b in zip(edges[::2], edges[1::2])]


def sample_at(t_s: np.ndarray, time_s: float) -> int:
    """Index of the first sample at or after ``time_s`` (an event acts on the frame at its time)."""
    return int(np.searchsorted(t_s, time_s - _EPS))


def event_spans(events: list[Event], start: str, end: str, t_end: float) -> list[tuple[float, float]]:
    """(start time, stop time) from each ``start`` event to the next ``end`` event (or t_end)."""
    ends = sorted(e.time_s for e in events if e.kind == end)
    return [(e.time_s, next((t for t in ends if t >= e.time_s), t_end)) for e in events if e.kind == start]


def paired_mask(t_s: np.ndarray, events: list[Event], start: str, end: str) -> np.ndarray:
    """Samples from each ``start`` event up to (not including) the next ``end`` event (or the run's end)."""
    mask = np.zeros(t_s.size, dtype=bool)
    for a, b in event_spans(events, start, end, np.inf):
        mask |= (t_s >= a - _EPS) & (t_s < b - _EPS)
    return mask


def condition_mask(condition: str, signals: Signals, member: int) -> np.ndarray:
    """Samples where ``condition`` (verify.requirements.CONDITIONS) holds for ``member``."""
    t = signals.t_s
    if condition in ("sunlit", "eclipse", "umbra", "penumbra"):
        if "sunlit_fraction" not in signals:
            raise WindowError(f"condition {condition!r} needs the sunlit fraction, recorded only with an orbit (environment)")
        f = signals["sunlit_fraction"][0]
        return {"sunlit": f >= 1.0 - _EPS, "eclipse": f < 1.0 - _EPS, "umbra": f <= _EPS,
                "penumbra": (f > _EPS) & (f < 1.0 - _EPS)}[condition]
    if condition == "observing":
        return paired_mask(t, signals.events_for(member), "observation_start", "observation_end")
    if condition.startswith("mode_"):
        from adcs.fsw.modes import MODE_NAMES

        code = MODE_NAMES.index(condition[len("mode_"):])
        return signals["mode"][member] == code
    raise WindowError(f"unknown condition {condition!r}")


def next_event_time(events: list[Event], kind: str, after_s: float) -> float | None:
    """The time of the first ``kind`` event strictly after ``after_s`` (None when none follows):
    where a response window ``until`` that event ends."""
    return min((e.time_s for e in events if e.kind == kind and e.time_s > after_s + _EPS), default=None)


def while_mask(entry, signals: Signals, member: int) -> np.ndarray:
    """Samples where one ``while`` entry holds: a condition, or an ``any_of`` entry's OR of its
    conditions (STL's or: the union of their samples)."""
    names = getattr(entry, "any_of", None) or [entry]
    mask = np.zeros(signals.t_s.size, dtype=bool)
    for name in names:
        mask |= condition_mask(name, signals, member)
    return mask


def scope_mask(scope, signals: Signals, member: int) -> np.ndarray:
    """Samples of the run inside ``scope`` (verify.requirements.Scope): the time bounds, after the
    first ``after`` event (plus its delay), and while every ``while`` entry holds (a condition, or
    any one of an ``any_of``'s)."""
    t = signals.t_s
    mask = t >= scope.from_s - _EPS
    if scope.to_s is not None:
        mask &= t <= scope.to_s + _EPS
    if scope.after is not None:
        first = next((e.time_s for e in signals.events_for(member) if e.kind == scope.after.event), None)
        start = np.inf if first is None else first + (0.0 if scope.after.delay is None else scope.after.delay.si)
        mask &= t >= start - _EPS
    for entry in scope.while_:
        mask &= while_mask(entry, signals, member)
    return mask


_MU_M3_S2 = WGS72_MU_KM3_S2 * 1e9


def inverse_semi_major_axis(r_i: np.ndarray, v_i: np.ndarray) -> np.ndarray:
    """Vis-viva 1/a = 2/r - v^2/mu (1/m) at each sample of positions and velocities (T, 3);
    mu of WGS-72, SGP4's own constant."""
    r = np.linalg.norm(r_i, axis=-1)
    v = np.linalg.norm(v_i, axis=-1)
    return 2.0 / r - v * v / _MU_M3_S2


def period_of_inverse_a(mean_inverse_a: float) -> float:
    """Keplerian period 2 pi sqrt(a^3 / mu) of the semi-major axis a = 1 / mean_inverse_a."""
    a = 1.0 / mean_inverse_a
    return float(2.0 * np.pi * np.sqrt(a**3 / _MU_M3_S2))


def orbit_period_s(signals: Signals) -> float:
    """Keplerian period of the run's mean osculating semi-major axis, from vis-viva at every
    sample (the mean removes J2's short-period terms)."""
    if "r_i" not in signals:
        raise WindowError("an orbit period needs the orbit (r_i, v_i), recorded only with an environment")
    return period_of_inverse_a(np.mean(inverse_semi_major_axis(signals["r_i"][0], signals["v_i"][0])))


def orbit_spans(t_first: float, t_last: float, period: float) -> list[tuple[float, float]]:
    """[(t0 + k P, t0 + (k + 1) P)] of each complete orbit of a run from t_first to t_last, k = 0, 1, ..."""
    n = int(np.floor((t_last - t_first) / period + _EPS))
    return [(t_first + k * period, t_first + (k + 1) * period) for k in range(n)]


def span_mask(t_s: np.ndarray, start: float, end: float) -> np.ndarray:
    """Samples of the half-open span [start, end) (sample times within _EPS)."""
    return (t_s >= start - _EPS) & (t_s < end - _EPS)


def orbit_masks(signals: Signals) -> list[np.ndarray]:
    """One mask per complete orbit of the run, [t0 + k P, t0 + (k + 1) P), k = 0, 1, ..."""
    t = signals.t_s
    return [span_mask(t, a, b) for a, b in orbit_spans(float(t[0]), float(t[-1]), orbit_period_s(signals))]


def _longest_pair(events: list[Event], start: str, end: str, t_end: float) -> float | None:
    """The longest span from a ``start`` event to the next ``end`` event (or t_end); None if no start."""
    return max((b - a for a, b in event_spans(events, start, end, t_end)), default=None)


def longest_eclipse_s(signals: Signals) -> float:
    """Duration of the longest eclipse (sunlit fraction < 1) of the run, complete or not: from the
    eclipse events, else from the samples (each counts one recording period)."""
    if "sunlit_fraction" not in signals:
        raise WindowError("the longest eclipse needs the sunlit fraction, recorded only with an orbit")
    t = signals.t_s
    from_events = _longest_pair(signals.events, "eclipse_entry", "eclipse_exit", float(t[-1]))
    if from_events is not None:
        return from_events
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    return max((b - a + dt for a, b in intervals(t, condition_mask("eclipse", signals, 0))), default=0.0)


def observation_duration_s(signals: Signals, member: int) -> float:
    """Duration of the longest scheduled observation (observation_start to observation_end)."""
    longest = _longest_pair(signals.events_for(member), "observation_start", "observation_end", float(signals.t_s[-1]))
    if longest is None:
        raise WindowError("the observation duration needs observation_start/observation_end events (scenario 'observations')")
    return longest
