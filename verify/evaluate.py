"""Evaluate one requirement on the recorded signals of one run: windows -> metric -> verdict.

The verifier reads signals only (adcs.signals); it never reaches into the simulator.
"""

from __future__ import annotations

import numpy as np

from adcs.config.units import from_si, si_unit, to_si
from adcs.signals import Signals
from verify import metrics
from verify.requirements import SettlingTime, WindowMetric
from verify.verdicts import ERROR, FAIL, UNTESTED, Verdict, compare


def evaluate(req: SettlingTime | WindowMetric, signals: Signals, *, member: int = 0) -> Verdict:
    """The verdict of ``req`` on batch member ``member`` of ``signals``."""
    unit = req.limit.unit

    def verdict(kind, value_si=None, note="", evidence=None, lower_bound=False):
        """kind "measured" is compared with the limit; a lower bound can only fail."""
        value = None if value_si is None else from_si(value_si, unit)
        margin = None
        if kind == "measured":
            kind, margin = compare(value, req.comparison, req.limit.value)
            if lower_bound:
                kind = FAIL
        return Verdict(
            id=req.id, text=req.text, verdict=kind, value=value, limit=req.limit.value, unit=unit,
            margin=margin, comparison=req.comparison, signal=req.signal, note=note, evidence=evidence or {},
        )

    if req.signal not in signals:
        return verdict(ERROR, note=f"signal {req.signal!r} was not recorded (available: {', '.join(sorted(signals.channels))})")
    channel = signals.channels[req.signal]
    values = channel.values[member]
    if not np.all(np.isfinite(values)):
        return verdict(ERROR, note=f"signal {req.signal!r} has non-finite samples (the run diverged or crashed)")
    t_s = signals.t_s
    if isinstance(req, SettlingTime):
        if si_unit(unit) != "s":
            return verdict(ERROR, note=f"limit unit {unit!r} is not a time")
        return _settling(req, signals, t_s, values, verdict)
    if si_unit(unit) != channel.unit:
        return verdict(ERROR, note=f"limit unit {unit!r} does not measure signal {req.signal!r} in {channel.unit}")
    end = t_s[-1] if req.window.end_s is None else req.window.end_s
    samples = metrics.window_values(t_s, values, req.window.start_s, end)
    evidence = {"windows": [(req.window.start_s, float(min(end, t_s[-1])))]}
    if samples.size == 0 or req.window.start_s > t_s[-1]:
        return verdict(UNTESTED, note=f"window [{req.window.start_s}, {end}] s is outside the run [0, {t_s[-1]}] s", evidence=evidence)
    value = metrics.maximum(samples) if req.metric == "max" else metrics.rms(samples)
    return verdict("measured", value, evidence=evidence)


def _settling(req: SettlingTime, signals: Signals, t_s, values, verdict) -> Verdict:
    events = [e for e in signals.events_of(req.trigger) if req.signal in e.steps]
    if not events:
        return verdict(UNTESTED, note=f"no {req.trigger} event with a step in {req.signal!r} occurred in the run")
    worst, windows, bands, settled_all, unjudged = None, [], [], True, []
    limit_s = to_si(req.limit.value, req.limit.unit)
    # a window ends where the signal's command next changes (the next event of any kind with a
    # step in it, e.g. a target adjustment before the next target change), or at the run's end
    changes = sorted(e.time_s for e in signals.events if req.signal in e.steps)
    for event in events:
        # (a window that ends at a change ends just before it: that sample already has the new command)
        t_end = next((t - 1e-6 for t in changes if t > event.time_s + 1e-9), float(t_s[-1]))
        band = req.band_fraction * event.steps[req.signal]
        result = metrics.settling_time(t_s, values, event.time_s, t_end, band)
        windows.append((event.time_s, t_end))
        bands.append(band)
        if not result.settled and result.time_s < limit_s:
            # neither settled nor past the limit when the window closed (the run ended, or the
            # command changed): this event cannot be judged either way
            unjudged.append(event.time_s)
            continue
        if not result.settled:
            settled_all = False
        if worst is None or result.time_s > worst:
            worst, worst_window = result.time_s, len(windows) - 1
    evidence = {"windows": windows, "bands": bands, "settled": settled_all}
    if worst is not None:
        evidence["worst_window"] = worst_window
    if worst is None:
        return verdict(
            UNTESTED,
            note=f"no {req.trigger} could be judged: each window closed (the run ended or the command changed) "
                 f"before the signal settled or {req.limit.value:g} {req.limit.unit} elapsed (at {_times(unjudged)} s)",
            evidence=evidence,
        )
    notes = [] if settled_all else ["not settled within the observed window: the value is a lower bound"]
    if unjudged:
        notes.append(f"{len(unjudged)} of {len(events)} {req.trigger} events not judged: their window closed before "
                     f"the signal settled or the limit elapsed (at {_times(unjudged)} s)")
    note = "; ".join(notes)
    return verdict("measured", worst, note=note, evidence=evidence, lower_bound=not settled_all)


def _times(times: list[float]) -> str:
    """The first few times of a list, for a note."""
    shown = ", ".join(f"{t:g}" for t in times[:5])
    return shown + (f", ... ({len(times)} in all)" if len(times) > 5 else "")
