"""The figures the docs' prose quotes, generated from the runs' results.json, so that no number
of docs/results.md or docs/validation.md is typed by hand (issue 21 item 6: no drift).

A template (scripts/results_template.md, scripts/validation_reasons.md) writes each figure a run
gives as a placeholder

    {{RUN WHAT [KIND] [FORMAT]}}

- RUN: a run's name in results.json (the scenario's ``name``);
- WHAT: a requirement id, several ids joined by commas (KIND range), or ``findings.PATH``, a
  value of the run's findings (a list on the path gives one value per element);
- KIND: ``value`` (default: the requirement's value, a campaign's worst member), ``range``
  ("lo-hi" over every member's value of every id named, or over the findings' values),
  ``passed`` ("k/N" members passed), ``verdict`` (PASS, FAIL, ...), ``limit``, ``margin``;
- FORMAT: a Python format spec for the numbers, starting with a dot (default ``.4g``).

:func:`render` fills a template from the runs; :func:`check` says where a document's text
differs from the template filled with the runs flown (placeholders of runs not flown match any
text), so a slow test can re-fly a few runs and find a stale figure anywhere in the prose.
"""

from __future__ import annotations

import re

PLACEHOLDER = re.compile(r"\{\{([^{}]+)\}\}")
KINDS = ("value", "range", "passed", "verdict", "limit", "margin")


class FigureError(Exception):
    """A placeholder names a run, requirement or finding the runs do not have, or is malformed."""


def _parse(body: str) -> tuple[str, str, str, str]:
    """(run, what, kind, format) of a placeholder's text."""
    words = body.split()
    if len(words) < 2:
        raise FigureError(f"{{{{{body}}}}}: expected {{{{RUN WHAT [KIND] [FORMAT]}}}}")
    run, what, rest = words[0], words[1], words[2:]
    fmt = next((w for w in rest if w.startswith(".")), ".4g")
    kinds = [w for w in rest if not w.startswith(".")]
    kind = kinds[0] if kinds else "value"
    if kind not in KINDS or len(kinds) > 1:
        raise FigureError(f"{{{{{body}}}}}: unknown kind {' '.join(kinds)!r}; expected one of {', '.join(KINDS)}")
    return run, what, kind, fmt


def _findings(run: dict, path: str) -> list[float]:
    """The values at ``path`` (dot-separated) of the run's findings; a list maps over its elements."""
    values = [run.get("findings", {})]
    for key in path.split("."):
        step = []
        for v in values:
            for item in v if isinstance(v, list) else [v]:
                if not isinstance(item, dict) or key not in item:
                    raise FigureError(f"findings of {run['name']!r} have no {path!r} ({key!r} missing)")
                step.append(item[key])
        values = step
    flat = [x for v in values for x in (v if isinstance(v, list) else [v])]
    return [float(x) for x in flat if x is not None]


def _requirement(run: dict, rid: str) -> dict:
    found = next((r for r in run["requirements"] if r["id"] == rid), None)
    if found is None:
        raise FigureError(f"run {run['name']!r} judges no requirement {rid!r}")
    return found


def member_values(req: dict) -> list[float]:
    """Each member's value of one requirement of a run (a single run: its one value)."""
    return [m["value"] for m in req.get("members") or [req] if m.get("value") is not None]


def _range(values: list[float], fmt: str) -> str:
    if not values:
        raise FigureError("no value to give a range of")
    lo, hi = format(min(values), fmt), format(max(values), fmt)
    return lo if lo == hi else f"{lo}-{hi}"


def figure(body: str, runs: dict[str, dict]) -> str:
    """The text of one placeholder ``{{body}}`` from the runs (by name)."""
    run_name, what, kind, fmt = _parse(body)
    if run_name not in runs:
        raise FigureError(f"{{{{{body}}}}}: no run {run_name!r} (flown: {', '.join(sorted(runs))})")
    run = runs[run_name]
    if what.startswith("findings."):
        values = _findings(run, what[len("findings."):])
        if kind == "range":
            return _range(values, fmt)
        if kind != "value" or len(values) != 1:
            raise FigureError(f"{{{{{body}}}}}: a finding gives its value (one) or a range ({len(values)} values)")
        return format(values[0], fmt)
    reqs = [_requirement(run, rid) for rid in what.split(",")]
    if kind == "range":
        return _range([v for r in reqs for v in member_values(r)], fmt)
    if len(reqs) != 1:
        raise FigureError(f"{{{{{body}}}}}: several ids need the kind range")
    req = reqs[0]
    if kind == "verdict":
        return req["verdict"].upper()
    if kind == "passed":
        batch = req.get("batch") or {"passed": int(req["verdict"] == "pass"), "members": 1}
        return f"{batch['passed']}/{batch['members']}"
    number = req[kind]
    if number is None:
        raise FigureError(f"{{{{{body}}}}}: {req['id']} of {run_name!r} has no {kind} (verdict {req['verdict']})")
    return format(number, fmt)


def render(template: str, runs: dict[str, dict]) -> str:
    """The template with every placeholder replaced by its figure from the runs."""
    return PLACEHOLDER.sub(lambda m: figure(m.group(1), runs), template)


def check(template: str, runs: dict[str, dict], doc: str, name: str) -> list[str]:
    """Where ``doc`` differs from ``template`` filled from ``runs``: the first placeholder (or text)
    from which it no longer matches, a placeholder of a run not flown matching any text; [] when
    the document holds the template's text with the figures just flown."""
    pieces, pattern = [], ""
    last = 0
    for m in PLACEHOLDER.finditer(template):
        pattern += re.escape(template[last:m.start()])
        flown = _parse(m.group(1))[0] in runs
        pattern += re.escape(figure(m.group(1), runs)) if flown else r"[^\n]*?"
        pieces.append((pattern, m.group(1), flown))
        last = m.end()
    pattern += re.escape(template[last:])
    if re.search(pattern, doc, flags=re.DOTALL):
        return []
    for prefix, body, flown in pieces:
        if not re.search(prefix, doc, flags=re.DOTALL):
            what = f"the figure {{{{{body}}}}} (the tool gives {figure(body, runs)!r})" if flown else f"the text before {{{{{body}}}}}"
            return [f"{name}: {what} is not what the document says"]
    return [f"{name}: the text after the last figure differs from the template"]
