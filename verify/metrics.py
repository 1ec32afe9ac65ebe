"""The metric registry: each metric reduces a signal over one segment of a run to one number.

A metric is one function ``(spec, segment) -> Measure`` and one schema model
(verify.requirements); :data:`METRICS` pairs them with the unit its value has and the phrase
the requirement's statement uses. Every Measure also says how to draw its evidence
(``overlays``: lines, markers, a per-event histogram), so the plot of a new metric needs no
new plotting code. Samples are SI; NaN samples (a sensor's gaps) are not samples. None of the
metrics interpolates between samples: times resolve to the recording period.
docs/requirements-language.md gives each metric's definition and its robustness semantics.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from adcs.core.signals import Event
from verify import temporal
from verify.windows import intervals, sample_at


@dataclass(frozen=True)
class Segment:
    """One stretch of a run a metric is computed over (the scope, an orbit, an event's window)."""

    t_s: np.ndarray  # (T,) the run's grid
    x: np.ndarray  # (T,) |signal|, or (T, k) the signal itself for metrics of change (stability)
    mask: np.ndarray  # (T,) bool: the samples of the segment
    events: list[Event]  # the trigger's events inside the segment
    changes: list[float]  # times of every event with a step in the signal (a command change)
    signal: str
    limit_si: float  # the requirement's limit, SI (settling: a trigger whose window closed before it is not judged)
    trigger: str = ""  # the trigger's event kind
    ends: tuple = ()  # times of the trigger's ``until`` events: each closes the settling windows open before it


@dataclass(frozen=True)
class Measure:
    """A metric's value on a segment (SI) or, with value None, why it could not be judged."""

    value: float | None
    reason: str = ""
    lower_bound: bool = False  # the value is only a lower bound (e.g. never settled): it can only fail
    worst_time_s: float | None = None
    per_event: tuple = ()  # ((time_s, value SI), ...) for metrics judged per event
    overlays: dict = field(default_factory=dict)  # what the evidence plot draws (verify.report.plots)
    notes: tuple = ()


@dataclass(frozen=True)
class MetricDef:
    compute: Callable  # (spec, Segment) -> Measure
    unit: str  # "signal": the signal's unit; "s"; "1" (a fraction)
    phrase: Callable  # spec -> the words of the statement, e.g. "the RMS of"
    level: bool  # the limit is a level of the signal (drawn as a horizontal line)
    magnitude: bool = True  # computed on |signal| (else on the signal's components)


def _valid(seg: Segment):
    """(times, values) of the segment's samples that are not NaN."""
    values = seg.x[seg.mask]
    keep = ~np.isnan(values) if values.ndim == 1 else ~np.isnan(values).any(axis=1)
    return seg.t_s[seg.mask][keep], values[keep]


def _empty(seg: Segment) -> Measure:
    return Measure(None, reason=f"the window holds no sample of {seg.signal} (it never occurred, or every sample is a gap)")


def _extreme(pick):
    def compute(spec, seg: Segment) -> Measure:
        t, v = _valid(seg)
        if v.size == 0:
            return _empty(seg)
        i = int(pick(v))
        return Measure(float(v[i]), worst_time_s=float(t[i]))
    return compute


def _reduction(reduce):
    def compute(spec, seg: Segment) -> Measure:
        t, v = _valid(seg)
        return _empty(seg) if v.size == 0 else Measure(float(reduce(spec, v)))
    return compute


def _fraction_within(spec, seg: Segment) -> Measure:
    """Fraction of the samples (with a trigger: of the events) with |x| <= bound."""
    bound = spec.bound.si
    if seg.events:
        values = np.array([v for _, v in _event_values(seg)])
        values = values[~np.isnan(values)]
    else:
        values = _valid(seg)[1]
    if values.size == 0:
        return _empty(seg)
    return Measure(float(np.mean(values <= bound)), overlays={"bound": bound})


def _event_values(seg: Segment):
    return [(e.time_s, float(seg.x[min(sample_at(seg.t_s, e.time_s), seg.t_s.size - 1)])) for e in seg.events]


def _at_events(spec, seg: Segment) -> Measure:
    """|x| at the sample of each event (the first at or after it), reduced: rms, max, mean or std
    (the population standard deviation over the events, numpy's ddof 0)."""
    if not seg.events:
        return Measure(None, reason=f"no {seg.trigger} event occurred in the window")
    pairs = _event_values(seg)
    gaps = [t for t, v in pairs if np.isnan(v)]
    pairs = [(t, v) for t, v in pairs if not np.isnan(v)]
    if not pairs:
        return Measure(None, reason=f"{seg.signal} has no sample at any trigger event (gaps at {_times(gaps)} s)")
    values = np.array([v for _, v in pairs])
    reduced = {"rms": lambda: np.sqrt(np.mean(values**2)), "max": values.max, "mean": values.mean,
               "std": values.std}[spec.reduce]()
    worst = pairs[int(np.argmax(values))][0]
    notes = (f"{len(gaps)} event(s) fell on a gap of {seg.signal} (at {_times(gaps)} s)",) if gaps else ()
    return Measure(float(reduced), worst_time_s=worst, per_event=tuple(pairs), notes=notes,
                   overlays={"markers": [(t, v) for t, v in pairs]})


@dataclass(frozen=True)
class Settling:
    settled: bool
    time_s: float  # settling time after the trigger; if not settled, the observed span
    band: float


def settling_time(t_s: np.ndarray, x: np.ndarray, t0: float, t_end: float, band: float) -> Settling:
    """Time after t0 after which |x| stays <= band up to t_end: the first sample from which
    G_[0, end] (|x| <= band) holds (verify.temporal). Not settled when the window's last sample
    is outside the band."""
    inside = (t_s >= t0 - 1e-9) & (t_s <= t_end + 1e-9)
    t, v = t_s[inside], np.abs(x[inside])
    holds = temporal.always(temporal.predicate(v, "<=", band), 0, v.size) >= 0
    if not holds[-1]:
        return Settling(False, float(t[-1] - t0), band)
    first_in = int(np.argmax(holds))
    return Settling(True, float(t[first_in] - t0), band)


def _settling(spec, seg: Segment) -> Measure:
    """Per trigger: the settling time within the band (band_fraction of the event's step in the
    signal, or absolute) in the window from the event to just before the signal's command next
    changes (any event with a step in it) or the trigger's next ``until`` event, the run's end, or
    ``window`` after the event, whichever comes first; the worst trigger's time."""
    t, limit_s = seg.t_s, seg.limit_si
    triggers = [e for e in seg.events if spec.band is not None or seg.signal in e.steps]
    if not triggers:
        return Measure(None, reason=f"no {seg.trigger} event with a commanded step in {seg.signal} occurred in the window")
    per_event, hlines, vlines, windows, unjudged, settled_all = [], [], [], [], [], True
    for event in triggers:
        t_end = next((c - 1e-6 for c in sorted(seg.changes + list(seg.ends)) if c > event.time_s + 1e-9), float(t[-1]))
        if spec.window is not None:
            t_end = min(t_end, event.time_s + spec.window.si)
        band = spec.band.si if spec.band is not None else spec.band_fraction * event.steps[seg.signal]
        result = settling_time(t, seg.x, event.time_s, t_end, band)
        windows.append((event.time_s, t_end))
        hlines.append((band, event.time_s, t_end))
        vlines.append((event.time_s, event.time_s + limit_s))
        if not result.settled and result.time_s < limit_s:
            unjudged.append(event.time_s)  # the window closed before it settled or the limit elapsed
            continue
        settled_all &= result.settled
        per_event.append((event.time_s, result.time_s))
    overlays = {"bands": hlines, "deadlines": vlines, "windows": windows}
    if not per_event:
        return Measure(None, reason=f"no trigger could be judged: each window closed (the run ended or the command "
                       f"changed) before {seg.signal} settled or the limit elapsed (at {_times(unjudged)} s)", overlays=overlays)
    worst_t, worst = max(per_event, key=lambda p: p[1])
    label = f"settled {worst:.4g} s after the worst trigger" if settled_all else f"not settled {worst:.4g} s after the worst trigger"
    overlays["marks"] = [(worst_t + worst, label)]
    notes = () if settled_all else ("not settled within the observed window: the value is a lower bound",)
    if unjudged:
        notes += (f"{len(unjudged)} of {len(triggers)} trigger events not judged: their window closed before the "
                  f"signal settled or the limit elapsed (at {_times(unjudged)} s)",)
    return Measure(worst, lower_bound=not settled_all, worst_time_s=worst_t, per_event=tuple(per_event), notes=notes,
                   overlays=overlays)


def _lock_duration(spec, seg: Segment) -> Measure:
    """The longest run of consecutive samples of the window with |x| <= bound, t_last - t_first."""
    t, v = _valid(seg)
    if v.size == 0:
        return _empty(seg)
    full = np.zeros(seg.t_s.size, dtype=bool)
    full[np.searchsorted(seg.t_s, t)] = v <= spec.bound.si
    runs = intervals(seg.t_s, full & seg.mask)
    if not runs:
        return Measure(0.0, overlays={"bound": spec.bound.si})
    start, end = max(runs, key=lambda r: r[1] - r[0])
    return Measure(end - start, overlays={"bound": spec.bound.si, "spans": [(start, end, "longest interval within the bound")]})


def _stability(spec, seg: Segment) -> Measure:
    """The largest peak-to-peak (or standard deviation) of the signal over any interval of the
    stated length whose samples all lie in the window and are not gaps; vector signals: the
    largest over components (std: sqrt of the summed variances)."""
    t = seg.t_s
    dt = float(t[1] - t[0]) if t.size > 1 else np.inf
    w = int(round(spec.interval.si / dt))
    x = seg.x if seg.x.ndim == 2 else seg.x[:, None]
    ok = seg.mask & ~np.isnan(x).any(axis=1)
    if w < 1 or t.size < w + 1:
        return Measure(None, reason=f"the run is shorter than the stability interval ({spec.interval.value:g} {spec.interval.unit})")
    starts = np.flatnonzero(temporal.always(ok.astype(float), 0, w)[: t.size - w] > 0)
    if starts.size == 0:
        return Measure(None, reason=f"no interval of {spec.interval.value:g} {spec.interval.unit} lies wholly in the window")
    xs = np.where(ok[:, None], x, np.nan)
    if spec.measure == "peak_to_peak":
        hi = np.stack([temporal.eventually(xs[:, j], 0, w) for j in range(x.shape[1])], axis=1)
        lo = np.stack([-temporal.eventually(-xs[:, j], 0, w) for j in range(x.shape[1])], axis=1)
        per_start = (hi - lo)[starts].max(axis=1)
    else:
        c1 = np.vstack([np.zeros((1, x.shape[1])), np.cumsum(np.nan_to_num(xs), axis=0)])
        c2 = np.vstack([np.zeros((1, x.shape[1])), np.cumsum(np.nan_to_num(xs) ** 2, axis=0)])
        n = w + 1
        mean = (c1[starts + n] - c1[starts]) / n
        var = np.maximum((c2[starts + n] - c2[starts]) / n - mean**2, 0.0)
        per_start = np.sqrt(var.sum(axis=1))
    k = int(np.argmax(per_start))
    t0 = float(t[starts[k]])
    return Measure(float(per_start[k]), worst_time_s=t0,
                   overlays={"spans": [(t0, t0 + spec.interval.si, f"the worst {spec.interval.value:g} {spec.interval.unit}")]})


def _times(times: list[float]) -> str:
    """The first few times of a list, for a note."""
    shown = ", ".join(f"{t:g}" for t in times[:5])
    return shown + (f", ... ({len(times)} in all)" if len(times) > 5 else "")


#: name -> definition; the schema of each is the model of the same ``type`` in verify.requirements
METRICS: dict[str, MetricDef] = {
    "max": MetricDef(_extreme(np.argmax), "signal", lambda s: "the maximum of", level=True),
    "min": MetricDef(_extreme(np.argmin), "signal", lambda s: "the minimum of", level=True),
    "mean": MetricDef(_reduction(lambda s, v: np.mean(v)), "signal", lambda s: "the mean of", level=True),
    "rms": MetricDef(_reduction(lambda s, v: np.sqrt(np.mean(v**2))), "signal", lambda s: "the RMS of", level=True),
    "percentile": MetricDef(_reduction(lambda s, v: np.percentile(v, s.q)), "signal",
                            lambda s: f"the {s.q:g}th percentile of", level=True),
    "fraction_within": MetricDef(_fraction_within, "1",
                                 lambda s: f"the fraction within {s.bound.value:g} {s.bound.unit} of", level=False),
    "at_events": MetricDef(_at_events, "signal", lambda s: f"the {dict(rms='RMS', max='maximum', mean='mean', std='standard deviation')[s.reduce]} "
                           "over the events of", level=True),
    "settling_time": MetricDef(_settling, "s", lambda s: "the settling time (band "
                               + (f"{100 * s.band_fraction:g} % of the step" if s.band is None else f"{s.band.value:g} {s.band.unit}")
                               + ("" if s.window is None else f", held for up to {s.window.value:g} {s.window.unit}")
                               + ") of", level=False),
    "lock_duration": MetricDef(_lock_duration, "s",
                               lambda s: f"the longest interval within {s.bound.value:g} {s.bound.unit} of", level=False),
    "stability": MetricDef(_stability, "signal", lambda s: f"the largest {s.measure.replace('_', '-')} over "
                           f"{s.interval.value:g} {s.interval.unit} of", level=False, magnitude=False),
}
