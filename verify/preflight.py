"""Requirements checked against the scenario before anything flies (adcs.fly.run.preview_signals):
every signal, component, body axis, event, condition and unit a requirement names must be one the
scenario produces, or the run is refused (exit 2) at the requirement's field."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from adcs.core.loader import ConfigError, FieldError, Marks, locate
from adcs.core.signals import Signals
from adcs.core.units import si_unit
from verify.metrics import METRICS
from verify.requirements import Budget, Requirement

#: event kinds a scenario can produce, by what it has (a short run may still see none of them)
_EVENTS_OF = {
    "environment": ("eclipse_entry", "eclipse_exit"),
    "guidance": ("target_change", "target_adjustment", "thruster_firing"),
    "targets": ("target_change",),
    "observations": ("observation_start", "observation_end"),
}


@dataclass(frozen=True)
class Selected:
    """A requirement a scenario verifies, with where it is written (for error messages)."""

    requirement: Requirement
    file: Path
    marks: Marks
    index: int  # in the file's requirements list


def producible_events(preview: Signals, has: set[str]) -> set[str]:
    """Event kinds the scenario produces: those its schedules give in this run, and those its
    models can give (``has``: environment, guidance, targets, observations)."""
    kinds = {e.kind for e in preview.events}
    for what in has:
        kinds |= set(_EVENTS_OF[what])
    return kinds


def check(selected: list[Selected], preview: Signals, has: set[str], scenario_name: str) -> None:
    """Raise ConfigError naming every problem (file, line, field) of the selected requirements."""
    problems = []
    events = producible_events(preview, has)
    for sel in selected:
        errors = [FieldError(("requirements", sel.index) + loc, msg) for loc, msg in _problems(sel.requirement, preview, events, scenario_name)]
        if errors:
            problems += locate(sel.file, sel.marks, *errors).problems
    if problems:
        raise ConfigError(problems[0].path, problems[0].message, line=problems[0].line, column=problems[0].column,
                          field=problems[0].field, problems=problems)


def _problems(req: Requirement, preview: Signals, events: set[str], scenario: str):
    """(loc within the requirement, message) of each problem."""
    if req.signal not in preview:
        if req.signal.startswith("pointing_error_"):
            axes = sorted(c[len("pointing_error_"):] for c in preview.channels if c.startswith("pointing_error_"))
            yield ("signal",), (f"scenario {scenario!r} has no body axis {req.signal[len('pointing_error_'):]!r} "
                                f"(its body_axes: {', '.join(axes) or 'none'})")
        else:
            yield ("signal",), f"scenario {scenario!r} records no signal {req.signal!r} (docs/signals.md; it records: {', '.join(sorted(preview.channels))})"
        return
    channel = preview.channels[req.signal]
    width = int(np.prod(channel.values.shape[2:], dtype=int))
    if req.component is not None and (channel.values.ndim < 3 or req.component >= width):
        yield ("component",), f"{req.signal} has {width if channel.values.ndim >= 3 else 'no'} components; component {req.component} does not exist"
    metric = METRICS[req.metric.type]
    quantity = {"signal": channel.unit, "s": "s", "1": "1"}[metric.unit]
    if not isinstance(req.limit, Budget) and si_unit(req.limit.unit) != quantity:
        yield ("limit", "unit"), (f"{req.limit.unit!r} does not measure {req.metric.type} of {req.signal} "
                                  f"(a quantity in {quantity!r}; units of it: {', '.join(_units_of(quantity))})")
    for name in ("bound", "band"):
        bound = getattr(req.metric, name, None)
        if bound is not None and si_unit(bound.unit) != channel.unit:
            yield ("metric", name, "unit"), f"{bound.unit!r} does not measure {req.signal} (in {channel.unit!r}; units of it: {', '.join(_units_of(channel.unit))})"
    yield from _while_problems(req.scope.while_, preview, events)
    named = [(("scope", "after", "event"), req.scope.after.event)] if req.scope.after else []
    named += [(("trigger", "upon"), req.trigger.upon)] if req.trigger else []
    named += [(("trigger", "until"), req.trigger.until)] if req.trigger and req.trigger.until else []
    for loc, kind in named:
        if kind not in events:
            yield loc, f"scenario {scenario!r} produces no {kind!r} event (it produces: {', '.join(sorted(events)) or 'none'})"
    needs_orbit = req.scope.per_orbit or isinstance(req.limit, Budget)
    if needs_orbit and "r_i" not in preview:
        loc = ("limit",) if isinstance(req.limit, Budget) else ("scope", "per_orbit")
        yield loc, f"needs the orbit, and scenario {scenario!r} has no environment (orbit)"
    if isinstance(req.limit, Budget) and "observation_duration" in req.limit.minus and "observation_start" not in events:
        yield ("limit", "minus"), f"observation_duration needs the scenario's observations; {scenario!r} schedules none"


def _while_problems(entries, preview: Signals, events: set[str]):
    """(loc, message) of each ``while`` entry the scenario cannot give: a condition, or an any_of
    none of whose conditions it can give (one it can give is enough for the OR to hold somewhere)."""
    for j, entry in enumerate(entries):
        names = getattr(entry, "any_of", None)
        if names is None:
            reason = _condition_problem(entry, preview, events)
            if reason:
                yield ("scope", "while", j), f"condition {entry!r}: {reason}"
            continue
        reasons = [_condition_problem(name, preview, events) for name in names]
        if all(reasons):
            yield ("scope", "while", j, "any_of"), "no condition of the any_of can hold: " + "; ".join(
                f"{name!r}: {why}" for name, why in zip(names, reasons))


def _condition_problem(condition: str, preview: Signals, events: set[str]) -> str:
    if condition in ("sunlit", "eclipse", "umbra", "penumbra") and "sunlit_fraction" not in preview:
        return "needs an orbit (environment); the scenario has none"
    if condition == "observing" and "observation_start" not in events:
        return "the scenario schedules no observations"
    if condition.startswith("mode_") and condition not in events and not (
        condition == "mode_active" and not any(e.time_s <= 0.0 and e.kind.startswith("mode_") for e in preview.events)
    ):
        return f"the scenario's mode schedule never enters {condition[len('mode_'):]!r}"
    return ""


def _units_of(quantity: str) -> list[str]:
    from adcs.core.units import UNITS

    return [u for u, (_, si) in UNITS.items() if si == quantity]
