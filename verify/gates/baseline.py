"""The baseline gate (``--baseline FILE``): every requirement's value and margin against a
stored run.

A baseline is a results.json (``--out``'s) or the smaller file ``--update-baseline`` writes:

    {"format": "adcs-verify baseline 1", "tool": {"name", "version"}, "runs": [{"name",
     "scenario", "scenario_sha256", "seed", "spacecraft", "members", "git",
     "requirements": [{"id", "verdict", "value", "limit", "unit", "margin"}]}]}

Runs are matched by name (the scenario file's stem, as in results.json); every scenario flown
must have one, of the same spacecraft and number of members, or the baseline is bad input.
Per requirement (by id): ``regressed`` when the margin shrank by more than its tolerance
(verify.gates.tolerances) or was lost (a number before, none now), ``improved`` when it grew
by more than that, else ``unchanged``; ``new`` and ``removed`` requirements are listed.
Only ``regressed`` fails the gate.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Literal

import pydantic

from adcs.core.loader import ConfigError, FieldError, Marks, locate, marks_of, read_text, validate
from verify.gates.tolerances import Tolerances

FORMAT = "adcs-verify baseline 1"
REGRESSED, IMPROVED, UNCHANGED, NEW, REMOVED = "regressed", "improved", "unchanged", "new", "removed"


class BaselineError(Exception):
    """The baseline cannot be used: one line per problem, ``file: message``."""

    def __init__(self, problems: list[str]):
        super().__init__("\n".join(problems))
        self.problems = problems


class _Requirement(pydantic.BaseModel, extra="ignore", allow_inf_nan=False):
    id: str
    verdict: Literal["pass", "fail", "untested", "error"]
    value: float | None
    margin: float | None
    unit: str = ""


class _Run(pydantic.BaseModel, extra="ignore"):
    name: str
    spacecraft: str
    members: int = pydantic.Field(1, ge=1)
    requirements: list[_Requirement]

    @pydantic.field_validator("requirements")
    @classmethod
    def _once(cls, requirements):
        _unique([r.id for r in requirements], "id", "requirement")
        return requirements


class _Document(pydantic.BaseModel, extra="ignore"):
    format: str = FORMAT  # a results.json has none
    runs: list[_Run]

    @pydantic.field_validator("runs")
    @classmethod
    def _once(cls, runs):
        _unique([r.name for r in runs], "name", "run")
        return runs


def _unique(names: list[str], key: str, what: str) -> None:
    """FieldError at the second of two entries with the same ``key`` (an ambiguous baseline)."""
    for j, name in enumerate(names):
        if name in names[:j]:
            raise FieldError((j, key), f"{what} {name!r} appears twice (first as entry {names.index(name)})")


@dataclass(frozen=True)
class Baseline:
    """A loaded baseline: its runs by name and where each is written (for messages)."""

    path: Path
    runs: dict[str, _Run]
    marks: Marks


@dataclass(frozen=True)
class Change:
    run: str
    id: str
    status: str
    unit: str
    value: float | None
    baseline_value: float | None
    margin: float | None
    baseline_margin: float | None
    allowed_shrink: float | None  # the tolerance, in the requirement's unit


def load_baseline(path: Path) -> Baseline:
    """The baseline at ``path``; raises BaselineError (each problem at its line and column)."""
    if not path.exists():
        raise BaselineError([f"{path}: no such baseline; fly with --update-baseline to record one deliberately"])
    try:
        text = read_text(path, "a JSON baseline")
    except ConfigError as err:
        raise BaselineError([err.one_line()]) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise BaselineError([f"{path}:{exc.lineno}:{exc.colno}: <syntax>: {exc.msg}"]) from None
    marks = marks_of(text, path)
    try:
        document = validate(_Document, data, marks, path)
    except ConfigError as err:
        raise BaselineError([problem.one_line() for problem in err.problems]) from None
    if document.format != FORMAT:
        raise BaselineError([locate(path, marks, FieldError(("format",), f"{document.format!r} is not {FORMAT!r} (nor a results.json)")).one_line()])
    return Baseline(path, {run.name: run for run in document.runs}, marks)


def check_runs(baseline: Baseline, planned: list[tuple[str, str, int]]) -> None:
    """Every planned run ``(name, spacecraft, members)`` has a like baseline run; raises BaselineError."""
    problems, index = [], {name: i for i, name in enumerate(baseline.runs)}
    for name, spacecraft, members in planned:
        run = baseline.runs.get(name)
        if run is None:
            problems.append(FieldError(("runs",), f"has no run {name!r} (it has {', '.join(map(repr, baseline.runs)) or 'none'}): "
                                                  "a baseline of other scenarios; fly with --update-baseline to record one"))
        elif run.spacecraft != spacecraft:
            problems.append(FieldError(("runs", index[name], "spacecraft"),
                                       f"run {name!r} is of spacecraft {run.spacecraft!r}, this scenario flies {spacecraft!r}"))
        elif run.members != members:
            problems.append(FieldError(("runs", index[name], "members"),
                                       f"run {name!r} was flown with {run.members} members, this run flies {members}"))
    if problems:
        raise BaselineError([p.one_line() for p in locate(baseline.path, baseline.marks, *problems).problems])


def compare(baseline: dict[str, _Run], runs: list, tolerances: Tolerances) -> list[Change]:
    """One Change per requirement of each run (verify.execute.execute's records) and per baseline
    requirement the run no longer has."""
    changes = []
    for run in runs:
        before = {r.id: r for r in baseline[run.name].requirements}
        now = [result.aggregate() for result in run.results]
        for v in now:
            old = before.get(v.id)
            if old is None:
                changes.append(Change(run.name, v.id, NEW, v.unit, v.value, None, v.margin, None, None))
                continue
            allowed = None if old.margin is None else tolerances.requirement(v.id).allowed(old.margin)
            changes.append(Change(run.name, v.id, _status(old.margin, v.margin, allowed), v.unit,
                                  v.value, old.value, v.margin, old.margin, allowed))
        ids = {v.id for v in now}
        changes += [Change(run.name, r.id, REMOVED, r.unit, None, r.value, None, r.margin, None)
                    for r in before.values() if r.id not in ids]
    return changes


def _status(old: float | None, new: float | None, allowed: float | None) -> str:
    if old is None:
        return UNCHANGED if new is None else IMPROVED
    if new is None or old - new > allowed:
        return REGRESSED
    return IMPROVED if new - old > allowed else UNCHANGED


def baseline_document(version: str, results: dict) -> dict:
    """The --update-baseline file from a results document (verify.report.results)."""
    keep = ("id", "verdict", "value", "limit", "unit", "margin")
    return {
        "format": FORMAT,
        "tool": {"name": "adcs-verify", "version": version},
        "runs": [
            {k: run.get(k) for k in ("name", "scenario", "scenario_sha256", "seed", "spacecraft", "members", "git")}
            | {"requirements": [{k: r[k] for k in keep} for r in run["requirements"]]}
            for run in results["runs"]
        ],
    }


def changes_document(path: Path, tolerance_file: Path | None, changes: list[Change]) -> dict:
    """results.json's ``baseline``."""
    return {
        "file": str(path),
        "tolerances": None if tolerance_file is None else str(tolerance_file),
        "summary": summary(changes),
        "requirements": [asdict(c) for c in changes],
    }


def summary(changes: list[Change]) -> dict[str, int]:
    return {s: sum(c.status == s for c in changes) for s in (REGRESSED, IMPROVED, UNCHANGED, NEW, REMOVED)}


def _num(x: float | None) -> str:
    return "-" if x is None else f"{x:+.4g}"


def _line(c: Change) -> list[str]:
    shrink = "" if c.allowed_shrink is None else f"{c.allowed_shrink:.4g}"
    return [c.run, c.id, c.status, f"{_num(c.baseline_margin)} -> {_num(c.margin)} {c.unit}".strip(),
            f"{'-' if c.baseline_value is None else f'{c.baseline_value:.4g}'} -> {'-' if c.value is None else f'{c.value:.4g}'}",
            shrink]


HEADERS = ["scenario", "requirement", "status", "margin (baseline -> now)", "value (baseline -> now)", "allowed shrink"]


def changes_text(path: Path, changes: list[Change]) -> str:
    """The summary line and every change that is not ``unchanged``, aligned."""
    counts = summary(changes)
    head = f"baseline {path}: " + ", ".join(f"{n} {s}" for s, n in counts.items())
    rows = [_line(c) for c in changes if c.status != UNCHANGED]
    if not rows:
        return head
    widths = [max(len(r[i]) for r in [HEADERS, *rows]) for i in range(len(HEADERS))]
    table = ["  ".join(cell.ljust(w) for cell, w in zip(r, widths)).rstrip() for r in [HEADERS, *rows]]
    return "\n".join([head, *("  " + line for line in table)])


def changes_markdown(path: Path, changes: list[Change]) -> str:
    """Every change as a Markdown table under a summary line."""
    counts = summary(changes)
    lines = [f"Baseline `{path}`: " + ", ".join(f"{n} {s}" for s, n in counts.items()), "",
             "| " + " | ".join(HEADERS) + " |", "|" + "---|" * len(HEADERS)]
    lines += ["| " + " | ".join(_line(c)) + " |" for c in changes]
    return "\n".join(lines)
