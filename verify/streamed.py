"""Requirements on a streamed run (adcs.fly.stream), evaluated from its files a piece at a time, so
memory holds one orbit's (or one segment's) samples of the channels a requirement reads.

The same windows, segments and metrics as the in-memory evaluation (verify.evaluate), read
differently:

- ``per_orbit`` scopes and trigger response windows (``upon`` with ``for``): each orbit or
  window is read on its own and judged exactly as the in-memory evaluation judges it (the
  metric sees the same samples in the same order): the same value and margin, bit for bit.
  Every metric but ``settling_time``, whose window runs on to the next command change, past
  the orbit.
- whole-run scopes: ``max`` and ``min`` (the extreme of the segments' extremes, exact), ``mean``,
  ``rms`` and ``fraction_within`` without a trigger, pooled from each segment's value and
  number of samples (sum n_i m_i / sum n_i, and the mean square for rms): equal to the
  in-memory value up to the order of the float sums (relative 1e-15).
- the orbit period: vis-viva 1/a summed segment by segment (verify.windows), equal to the
  in-memory mean up to the order of its sums: the orbits' bounds move by ~1e-12 s, far inside
  the 1e-9 s tolerance of sample times.

Not supported on a streamed run (bad input, found before it flies; :func:`problems`):
``settling_time``; ``percentile``, ``lock_duration``, ``stability`` and ``at_events`` over a
whole-run scope (they need the whole series at once: give them a ``per_orbit`` scope); limits
measured from the run (``from: orbit_period``); response windows that end at an event (trigger
``until``). Streamed runs write no plots and no findings
(both need the whole series).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from adcs.core.signals import Signals
from verify.evaluate import batch_verdict, gap_count, judge, make_verdict, select, unevaluable, unit_problem
from verify.metrics import METRICS, Measure, Segment
from verify.requirements import Budget, Requirement
from verify.run_record import RunRecord
from verify.verdicts import ERROR, BatchVerdict, Verdict
from verify.windows import (
    WindowError,
    inverse_semi_major_axis,
    orbit_spans,
    period_of_inverse_a,
    sample_at,
    scope_mask,
    span_mask,
)

#: metrics judged per orbit or per response window (each reads only its window's samples)
WINDOWED = {"max", "min", "mean", "rms", "percentile", "fraction_within", "at_events", "lock_duration", "stability"}
#: metrics pooled over a whole-run scope from the segments' pieces
POOLED = {"max", "min", "mean", "rms", "fraction_within"}


def problem(req: Requirement) -> str:
    """Why ``req`` cannot be evaluated on a streamed run ("" when it can; module docstring)."""
    metric = req.metric.type
    if isinstance(req.limit, Budget):
        return "a limit measured from the run (from: orbit_period) needs the whole run in memory"
    if req.trigger is not None and req.trigger.until is not None:
        return "a window that ends at an event (trigger 'until') needs the whole run in memory"
    windowed = req.scope.per_orbit or (req.trigger is not None and req.trigger.for_ is not None)
    if windowed and metric not in WINDOWED:
        return f"metric {metric} reads past its window (to the next command change); not supported on a streamed run"
    if not windowed and (metric not in POOLED or (metric == "fraction_within" and req.trigger is not None)):
        return (f"metric {metric} over a whole-run scope needs the whole series in memory; a streamed run evaluates "
                f"it per orbit (scope: {{per_orbit: true}}) or only {', '.join(sorted(POOLED))} over the whole run")
    return ""


def _names(req: Requirement) -> list[str]:
    """The channels the requirement's signal and scope read."""
    names = [req.signal]
    for condition in req.scope.conditions():
        names.append("mode" if condition.startswith("mode_") else "sunlit_fraction")
    return names


@dataclass(frozen=True)
class RunSummary:
    """What every requirement of a streamed run needs from a whole pass over it."""

    finite: dict[str, np.ndarray]  # state channel -> (N,) bool: every sample finite
    period_s: float | None  # the orbit period (None without an orbit)


def summarise(stream) -> RunSummary:
    """One pass over the segments: the state channels' finiteness per member and the orbit period."""
    states = [s for s in ("q_bi", "omega_b") if s in stream]
    finite = {s: np.ones(stream.channels[s].shape[0], dtype=bool) for s in states}
    inverse_a, n = 0.0, 0
    orbit = "r_i" in stream and "v_i" in stream
    for piece in stream.pieces(states + (["r_i", "v_i"] if orbit else [])):
        for s in states:
            finite[s] &= np.isfinite(piece[s]).reshape(piece[s].shape[0], -1).all(axis=1)
        if orbit:
            values = inverse_semi_major_axis(piece["r_i"][0], piece["v_i"][0])
            inverse_a, n = inverse_a + float(np.sum(values)), n + values.size
    return RunSummary(finite, period_of_inverse_a(inverse_a / n) if orbit and n else None)


def evaluate_streamed(req: Requirement, stream, summary: RunSummary, *, member: int = 0) -> Verdict:
    """The verdict of ``req`` on member ``member`` of a streamed run (module docstring): the
    checks, metrics and judgement of verify.evaluate on segments read from the files."""
    why = problem(req)
    if why:
        return make_verdict(req, member, ERROR, note=why)
    diverged = next((state for state, ok in summary.finite.items() if not ok[min(member, ok.size - 1)]), None)
    refused = unevaluable(req, member, stream.channels, diverged)
    if refused is not None:
        return refused
    view = _View(req, stream, member)
    try:
        gaps, pooled = view.gaps_and_pieces()
        problem_unit = unit_problem(req, stream.channels[req.signal].unit)
        if problem_unit:
            return make_verdict(req, member, ERROR, note=problem_unit)
        if req.scope.per_orbit:
            (measures, starts), cut = view.per_orbit(summary.period_s), ""
        elif view.windowed:
            measures, starts, cut = view.response_windows()
        else:
            measures, starts, cut = [_pool(req.metric.type, pooled)], ["0"], ""
    except WindowError as err:
        return make_verdict(req, member, ERROR, note=str(err))
    bound = getattr(req.metric, "bound", None) or getattr(req.metric, "band", None)
    evidence = {"level": view.spec.level, "metric_unit": view.spec.unit, "limit_si": req.limit.si, "streamed": True,
                "signal_unit": stream.channels[req.signal].unit, "bound_unit": None if bound is None else bound.unit,
                "triggers": [e.time_s for e in view.triggers]}
    return judge(req, member, measures, starts, cut, gaps, evidence, req.limit.value)


class _View:
    """One requirement's view of one member of a streamed run: the pieces its segments are read
    from, each masked by its scope as verify.evaluate masks the whole run."""

    def __init__(self, req: Requirement, stream, member: int):
        self.req, self.stream, self.member = req, stream, member
        self.spec = METRICS[req.metric.type]
        self.names = _names(req)
        events = [e for e in stream.events if e.member is None or e.member == member]
        self.changes = sorted(e.time_s for e in events if req.signal in e.steps)
        self.upon = "" if req.trigger is None else req.trigger.upon
        self.triggers = [e for e in events if e.kind == self.upon]
        self.windowed = req.scope.per_orbit or (req.trigger is not None and req.trigger.for_ is not None)

    def values(self, piece: Signals):
        """(x, scope mask) of a piece of the run; raises WindowError like the in-memory scope."""
        channel = piece[self.req.signal]
        raw = np.asarray(channel[min(self.member, channel.shape[0] - 1)], dtype=float)
        if np.any(np.isinf(raw)):
            raise WindowError(f"signal {self.req.signal!r} has infinite samples")
        return select(self.req, raw, self.spec.magnitude), scope_mask(self.req.scope, piece, self.member)

    def measure(self, piece, x, mask, events) -> Measure:
        segment = Segment(piece.t_s, x, mask, events, self.changes, self.req.signal, self.req.limit.si, self.upon)
        return self.spec.compute(self.req.metric, segment)

    def in_mask(self, piece, mask, e) -> bool:
        return bool(mask[min(sample_at(piece.t_s, e.time_s), piece.t_s.size - 1)]) and e.time_s <= self.stream.t_end + 1e-9

    def gaps_and_pieces(self) -> tuple[int, list[tuple[int, Measure]]]:
        """One pass over the segments: the scope's gaps, and for a whole-run scope each piece's
        (gap-free samples, measure) to pool (the pooled metrics read no events: problem())."""
        gaps, pooled = 0, []
        for piece in self.stream.pieces(self.names):
            x, mask = self.values(piece)
            gaps += gap_count(x, mask)
            if not self.windowed:
                pooled.append((gap_free_count(x, mask), self.measure(piece, x, mask, [])))
        return gaps, pooled

    def per_orbit(self, period_s: float | None) -> tuple[list[Measure], list[str]]:
        """Each complete orbit's measure and first sample time."""
        if period_s is None:
            raise WindowError("an orbit period needs the orbit (r_i, v_i), recorded only with an environment")
        measures, starts = [], []
        for a, b in orbit_spans(0.0, self.stream.t_end, period_s):
            piece = _read(self.stream, self.names, a, b)
            x, mask = self.values(piece)
            mask &= span_mask(piece.t_s, a, b)
            measures.append(self.measure(piece, x, mask, [e for e in self.triggers if self.in_mask(piece, mask, e)]))
            starts.append(_first(piece.t_s, mask))
        return measures, starts

    def response_windows(self) -> tuple[list[Measure], list[str], str]:
        """Each trigger's response window [t + after, t + after + for] inside the scope, and a
        note on the windows the run cut short."""
        trigger = self.req.trigger
        delay = 0.0 if trigger.after is None else trigger.after.si
        measures, starts, cuts = [], [], []
        for e in self.triggers:
            if e.time_s > self.stream.t_end + 1e-9:  # not in the scope (in_mask)
                continue
            start, end = e.time_s + delay, e.time_s + delay + trigger.for_.si
            piece = _read(self.stream, self.names, min(e.time_s, start), end)
            x, mask = self.values(piece)
            if not self.in_mask(piece, mask, e):
                continue
            if end > self.stream.t_end + 1e-9:
                cuts.append(e.time_s)
                continue
            mask &= (piece.t_s >= start - 1e-9) & (piece.t_s <= end + 1e-9)
            measures.append(self.measure(piece, x, mask, []))
            starts.append(_first(piece.t_s, mask))
        cut = (f"{len(cuts)} {self.upon} response window(s) ran past the run's end and were left out "
               f"(at {', '.join(f'{c:g}' for c in cuts[:5])} s)") if cuts else ""
        return measures, starts, cut


def gap_free_count(x: np.ndarray, mask: np.ndarray) -> int:
    """Samples of the window that are not gaps (what a pooled metric averages over)."""
    return int(np.sum(mask)) - gap_count(x, mask)


def _pool(metric: str, pieces: list[tuple[int, Measure]]) -> Measure:
    """The whole-run measure from the segments' (samples, measure) (module docstring)."""
    judged = [(n, m) for n, m in pieces if m.value is not None]
    if not judged:
        return pieces[0][1] if pieces else Measure(None, reason="the window is empty")
    if metric in ("max", "min"):
        pick = (lambda a, b: b.value > a.value) if metric == "max" else (lambda a, b: b.value < a.value)
        best = judged[0][1]
        for _, m in judged[1:]:
            best = m if pick(best, m) else best  # the first of equal extremes, as argmax/argmin
        return best
    total = sum(n for n, _ in judged)
    if metric == "rms":
        return Measure(math.sqrt(sum(n * m.value * m.value for n, m in judged) / total))
    value = sum(n * m.value for n, m in judged) / total
    return Measure(value, overlays=judged[0][1].overlays)


def _read(stream, names, start: float, end: float) -> Signals:
    """The samples of [start, end] (whole frames around it)."""
    i0 = int(math.floor(start / stream.frame_s)) - 1
    i1 = int(math.ceil(end / stream.frame_s)) + 2
    return stream.rows(names, i0, i1)


def _first(t_s: np.ndarray, mask: np.ndarray) -> str:
    hits = np.flatnonzero(mask)
    return f"{t_s[hits[0]]:g}" if hits.size else "-"


def evaluate_batch_streamed(req: Requirement, stream, summary: RunSummary) -> BatchVerdict:
    """Every member's verdict of ``req`` on a streamed run, and their aggregate."""
    return batch_verdict(req, [evaluate_streamed(req, stream, summary, member=b) for b in range(stream.n_members)])


def check(plan, run_name: str, out: Path | None) -> list[str]:
    """Problems of a streamed plan found before it flies (one line each): it needs --out, every
    selected requirement must be evaluable from the files (:func:`problem`), and the stream
    directory must not hold another run's segments."""
    from adcs.core.loader import FieldError, load_yaml, locate
    from adcs.fly.run import file_sha256
    from adcs.fly.segments import frames_per_segment
    from adcs.fly.stream import StreamError, check_stream_dir, manifest_for

    if plan.scenario.simulation.stream is None:
        return []
    marks = load_yaml(plan.path)[1]

    def at_stream(message: str) -> str:
        return locate(plan.path, marks, FieldError(("simulation", "stream"), message)).one_line()

    out_problems = []
    if plan.members > 1:
        out_problems.append(at_stream("a streamed run flies one member; a campaign (--monte-carlo) of a long run is not supported"))
    for sel in plan.selected:
        why = problem(sel.requirement)
        if why:
            err = locate(sel.file, sel.marks, FieldError(("requirements", sel.index, "metric"), f"{sel.requirement.id}: {why}"))
            out_problems += [p.one_line() for p in err.problems]
    if out is None:
        out_problems.append(at_stream("a streamed run writes its segments under --out DIR; give --out"))
        return out_problems
    timing = plan.built.inputs.timing
    manifest = manifest_for(plan.built, frames_per_segment(timing, plan.scenario.simulation.stream),
                            {"scenario_sha256": file_sha256(plan.path)})
    try:
        check_stream_dir(stream_dir(out, run_name), manifest)
    except StreamError as err:
        out_problems.append(at_stream(str(err)))
    return out_problems


def stream_dir(out: Path, run_name: str) -> Path:
    """Where a streamed run keeps its segments: OUT/<run>/stream/."""
    return Path(out) / run_name / "stream"


def execute_streamed(plan, run_name: str, out: Path, log) -> RunRecord:
    """Fly a streamed plan into OUT/<run>/stream/ (resuming a killed run), evaluate its
    requirements from the files; returns its record (no plots or findings)."""
    import adcs
    from adcs.fly.run import file_sha256
    from adcs.fly.stream import fly_streamed

    provenance = {"scenario": str(plan.path), "scenario_sha256": file_sha256(plan.path), "seed": plan.built.seed,
                  "version": adcs.__version__}
    stream = fly_streamed(plan.built, plan.scenario, stream_dir(out, run_name), provenance, log=log)
    summary = summarise(stream)
    run = RunRecord.of(plan, run_name, provenance["scenario_sha256"])
    run.results = [evaluate_batch_streamed(sel.requirement, stream, summary) for sel in plan.selected]
    if plan.member is not None:  # member K alone: its verdicts and its dispersed values carry its number
        run.results = [replace(r, members=[replace(v, member=plan.member) for v in r.members]) for r in run.results]
        if plan.draws is not None:
            run.member_parameters = [{"member": plan.member, "values": plan.draws.values(plan.member)}]
    return run
