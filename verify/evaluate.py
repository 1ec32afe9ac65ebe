"""Evaluate a requirement on the recorded signals: per batch member, then the batch's aggregate.

signal -> scope (a mask of samples) -> segments (the whole scope, each complete orbit, or each
trigger's response window) -> the metric on each segment (verify.metrics) -> the worst segment's
robustness is the verdict's margin (``always`` over segments). docs/requirements-language.md
defines every step. The verifier reads signals only (adcs.core.signals); it never reaches into the
simulator.
"""

from __future__ import annotations

import math

import numpy as np

from adcs.core.signals import Signals
from adcs.core.units import from_si, si_unit
from verify.metrics import METRICS, Measure, Segment
from verify.requirements import EVENT_METRICS, Budget, Requirement, statement
from verify.verdicts import ERROR, FAIL, UNTESTED, BatchVerdict, Verdict, compare
from verify.windows import (
    WindowError,
    intervals,
    longest_eclipse_s,
    next_event_time,
    observation_duration_s,
    orbit_masks,
    orbit_period_s,
    sample_at,
    scope_mask,
    span_mask,
)


def evaluate_batch(req: Requirement, signals: Signals) -> BatchVerdict:
    """Every member's verdict of ``req`` and their aggregate."""
    return batch_verdict(req, [evaluate(req, signals, member=b) for b in range(signals.n_members)])


def batch_verdict(req: Requirement, verdicts: list[Verdict]) -> BatchVerdict:
    """The members' verdicts of ``req`` and their aggregate, judged on the campaign when ``req``
    states a probability (the one aggregate of in-memory and streamed runs)."""
    return BatchVerdict(verdicts, criterion_of(req))


def criterion_of(req: Requirement) -> tuple[float, float] | None:
    """(probability, confidence) of a statistical requirement, else None."""
    return None if req.probability is None else (req.probability, req.confidence)


def evaluate(req: Requirement, signals: Signals, *, member: int = 0) -> Verdict:
    """The verdict of ``req`` on batch member ``member`` of ``signals``."""
    spec = METRICS[req.metric.type]
    diverged = next((state for state in STATES if state in signals
                     and not np.all(np.isfinite(signals[state][min(member, signals[state].shape[0] - 1)]))), None)
    refused = unevaluable(req, member, signals.channels, diverged)
    if refused is not None:
        return refused
    channel = signals.channels[req.signal]
    raw = np.asarray(channel.values[min(member, channel.values.shape[0] - 1)], dtype=float)
    if np.any(np.isinf(raw)):
        return make_verdict(req, member, ERROR, note=f"signal {req.signal!r} has infinite samples")
    x = select(req, raw, spec.magnitude)
    try:
        limit_si, limit = _limit(req, signals, member)
    except WindowError as err:  # a budget the run cannot measure: untested when its trigger never comes
        never = req.trigger is not None and all(e.kind != req.trigger.upon for e in signals.events_for(member))
        return make_verdict(req, member, UNTESTED if never else ERROR,
                            note=f"{req.trigger.upon} never occurs in the run; {err}" if never else str(err))
    try:
        mask = scope_mask(req.scope, signals, member)
        segments, cut = _segments(req, signals, member, x, mask, limit_si)
    except WindowError as err:
        return make_verdict(req, member, ERROR, note=str(err))
    problem = unit_problem(req, channel.unit)
    if problem:
        return make_verdict(req, member, ERROR, note=problem)
    measures = [spec.compute(req.metric, seg) for seg in segments]
    bound = getattr(req.metric, "bound", None) or getattr(req.metric, "band", None)
    evidence = {"scope": intervals(signals.t_s, mask), "segments": [intervals(signals.t_s, s.mask) for s in segments],
                "level": spec.level, "metric_unit": spec.unit, "limit_si": limit_si, "series_si": x,
                "signal_unit": channel.unit, "bound_unit": None if bound is None else bound.unit,
                "triggers": [] if req.trigger is None else [e.time_s for e in signals.events_for(member) if e.kind == req.trigger.upon]}
    verdict = judge(req, member, measures, [_t(s) for s in segments], cut, gap_count(x, mask), evidence, limit)
    worst_time = verdict.evidence.get("worst_time_s")
    if worst_time is not None and x.ndim == 1:
        verdict.evidence["worst_value_si"] = float(x[sample_at(signals.t_s, worst_time)])
    return verdict


def make_verdict(req: Requirement, member: int, kind: str, value_si=None, note="", evidence=None, lower_bound=False,
                 limit=None) -> Verdict:
    """A Verdict of ``req``: kind "measured" is compared with the limit; a lower bound can only fail."""
    unit = req.limit.unit
    limit = getattr(req.limit, "value", math.nan) if limit is None else limit  # a budget not measured: unknown
    value = None if value_si is None else from_si(value_si, unit)
    margin = normalised = None
    if kind == "measured":
        kind, margin = compare(value, req.comparison, limit, req.tolerance_in_limit_unit())
        normalised = margin / abs(limit) if limit != 0 else None
        if lower_bound:
            kind = FAIL
    return Verdict(
        id=req.id, text=req.text, verdict=kind, value=value, limit=limit, unit=unit, margin=margin,
        comparison=req.comparison_words(), signal=req.signal, note=note, evidence=evidence or {}, member=member,
        margin_normalised=normalised, metric=req.metric.type, statement=statement(req),
    )


#: the plant state channels whose non-finite samples mean a diverged or crashed run
STATES = ("q_bi", "omega_b")


def unevaluable(req: Requirement, member: int, recorded, diverged: str | None) -> Verdict | None:
    """The ``error`` verdict of a requirement whose signal is not among the ``recorded``
    channels, or of a run whose state channel ``diverged`` has non-finite samples; else None."""
    if req.signal not in recorded:
        return make_verdict(req, member, ERROR, note=f"signal {req.signal!r} was not recorded (available: {', '.join(sorted(recorded))})")
    if diverged is not None:
        return make_verdict(req, member, ERROR, note=f"the run diverged or crashed: {diverged} has non-finite samples")
    return None


def unit_problem(req: Requirement, signal_unit: str) -> str:
    """Why the limit's unit cannot measure the metric of the signal ("" when it can)."""
    expected = {"signal": signal_unit, "s": "s", "1": "1"}[METRICS[req.metric.type].unit]
    if si_unit(req.limit.unit) != expected:
        return f"limit unit {req.limit.unit!r} does not measure {req.metric.type} of {req.signal} ({expected})"
    return ""


def gap_count(x: np.ndarray, mask: np.ndarray) -> int:
    """Samples of the window that are gaps (NaN, any component)."""
    return int(np.sum(np.isnan(x[mask]) if x.ndim == 1 else np.isnan(x[mask]).any(axis=1)))


def judge(req: Requirement, member: int, measures: list[Measure], starts: list[str], cut: str, gaps: int,
          evidence: dict, limit: float) -> Verdict:
    """The verdict from the metric's measures on each segment (``starts``: each segment's first
    time, for the note): always over segments, the worst robustness is the margin; a run
    that judged none is untested. ``evidence`` is completed with the worst segment's."""
    scope_note = "" if not gaps else f"{gaps} sample(s) of the window are gaps (no reading) and were left out"
    judged = [(i, m) for i, m in enumerate(measures) if m.value is not None]
    if not measures or not judged:
        reason = cut or (measures[0].reason if measures else _no_segment_reason(req))
        evidence["overlays"] = _merged([m.overlays for m in measures])
        return make_verdict(req, member, UNTESTED, note=reason, evidence=evidence, limit=limit)
    unit = req.limit.unit
    # always over segments: the worst robustness (a lower bound counts as failing)
    tol = req.tolerance_in_limit_unit()
    scored = [(compare(from_si(m.value, unit), req.comparison, limit, tol)[1] - (np.inf if m.lower_bound else 0.0), i, m)
              for i, m in judged]
    _, worst_i, worst = min(scored, key=lambda s: s[0])
    evidence |= {
        "worst_segment": worst_i, "worst_time_s": worst.worst_time_s, "overlays": _merged([m.overlays for m in measures]),
        "per_event": [p for m in measures for p in m.per_event],
    }
    notes = list(worst.notes)
    if len(measures) > 1:
        notes.insert(0, f"worst of {len(judged)} {_segment_word(req)} (at t = {starts[worst_i]} s)")
    if len(judged) < len(measures):
        notes.append(f"{len(measures) - len(judged)} of {len(measures)} {_segment_word(req)} could not be judged "
                     f"({next(m.reason for m in measures if m.value is None)})")
    if cut:
        notes.append(cut)
    if scope_note:
        notes.append(scope_note)
    return make_verdict(req, member, "measured", worst.value, note="; ".join(notes), evidence=evidence,
                        lower_bound=worst.lower_bound, limit=limit)


def select(req: Requirement, raw: np.ndarray, magnitude: bool) -> np.ndarray:
    """The values a metric sees: one component, or for vectors the norm (reduce: norm) or the
    largest |component| (max_abs); |x| for a scalar. Metrics of change keep the components."""
    if raw.ndim > 2:
        raw = raw.reshape(raw.shape[0], -1)
    if req.component is not None:
        raw = raw[:, req.component]
    if not magnitude:
        return raw
    if raw.ndim == 1:
        return np.abs(raw)
    return np.linalg.norm(raw, axis=1) if req.reduce == "norm" else np.max(np.abs(raw), axis=1)


def _limit(req: Requirement, signals: Signals, member: int) -> tuple[float, float]:
    """(limit SI, limit in its unit); a budget is measured from the run (verify.windows)."""
    if not isinstance(req.limit, Budget):
        return req.limit.si, req.limit.value
    budget = orbit_period_s(signals)
    for term in req.limit.minus:
        budget -= longest_eclipse_s(signals) if term == "longest_eclipse" else observation_duration_s(signals, member)
    return budget, from_si(budget, req.limit.unit)


def _segments(req: Requirement, signals: Signals, member: int, x, mask, limit_si) -> tuple[list[Segment], str]:
    """The segments the metric is computed on, and a note on response windows the run cut short."""
    t = signals.t_s
    events = signals.events_for(member)
    changes = sorted(e.time_s for e in events if req.signal in e.steps)
    trigger = req.trigger
    triggers = [] if trigger is None else [e for e in events if e.kind == trigger.upon]
    ends = () if trigger is None or trigger.until is None else tuple(sorted(e.time_s for e in events if e.kind == trigger.until))

    def segment(m, evs):
        return Segment(t, x, m, evs, changes, req.signal, limit_si, "" if trigger is None else trigger.upon, ends)

    if trigger is not None and trigger.windowed and req.metric.type not in EVENT_METRICS:
        return _response_windows(req, t, events, [e for e in triggers if _in_mask(t, e, mask)], mask, segment)
    parts = [mask & orbit for orbit in orbit_masks(signals)] if req.scope.per_orbit else [mask]
    return [segment(m, [e for e in triggers if _in_mask(t, e, m)]) for m in parts], ""


def _in_mask(t, event, mask) -> bool:
    """The event falls on a sample of ``mask`` (the first at or after it) inside the run."""
    return bool(mask[min(sample_at(t, event.time_s), t.size - 1)]) and event.time_s <= t[-1] + 1e-9


def _response_windows(req: Requirement, t, events, triggers, mask, segment) -> tuple[list[Segment], str]:
    """Each trigger's response window inside the scope: [t + after, t + after + for] (a window past
    the run's end is left out, with a note), or [t + after, the next ``until`` event) (to the run's
    end when none follows, with a note)."""
    trigger = req.trigger
    delay = 0.0 if trigger.after is None else trigger.after.si
    segments, cut = [], []
    for e in triggers:
        start = e.time_s + delay
        if trigger.until is not None:
            end = next_event_time(events, trigger.until, e.time_s)
            cut += [e.time_s] if end is None else []
            window = t >= start - 1e-9 if end is None else span_mask(t, start, end)
        else:
            end = start + trigger.for_.si
            if end > t[-1] + 1e-9:
                cut.append(e.time_s)
                continue
            window = (t >= start - 1e-9) & (t <= end + 1e-9)
        segments.append(segment(mask & window, []))
    if not cut:
        return segments, ""
    times = ", ".join(f"{c:g}" for c in cut[:5])
    if trigger.until is not None:
        return segments, f"{len(cut)} {trigger.upon} response window(s) met no later {trigger.until} and ran to the run's end (at {times} s)"
    return segments, f"{len(cut)} {trigger.upon} response window(s) ran past the run's end and were left out (at {times} s)"


def _no_segment_reason(req: Requirement) -> str:
    if req.scope.per_orbit:
        return "the run holds no complete orbit"
    return f"no {req.trigger.upon} event occurred in the window" if req.trigger is not None else "the window is empty"


def _segment_word(req: Requirement) -> str:
    if req.trigger is not None and req.trigger.windowed and req.metric.type not in EVENT_METRICS:
        return f"{req.trigger.upon} response windows"
    return "orbits" if req.scope.per_orbit else "windows"


def _t(seg: Segment) -> str:
    spans = intervals(seg.t_s, seg.mask)
    return f"{spans[0][0]:g}" if spans else "-"


def _merged(overlays: list[dict]) -> dict:
    """The segments' overlays in one: lists concatenated, the first of anything else."""
    out: dict = {}
    for o in overlays:
        for k, v in o.items():
            if isinstance(v, list):
                out.setdefault(k, []).extend(v)
            else:
                out.setdefault(k, v)
    return out
