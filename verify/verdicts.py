"""Verdicts: pass, fail, untested (the window or trigger never occurred), error (could not
be evaluated). Only ``pass`` passes. Every verdict carries value, limit and signed margin in
the requirement's unit (margin > 0: inside the limit), or None where none could be measured."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

PASS, FAIL, UNTESTED, ERROR = "pass", "fail", "untested", "error"


@dataclass(frozen=True)
class Verdict:
    id: str
    text: str
    verdict: str
    value: float | None
    limit: float
    unit: str
    margin: float | None
    comparison: str
    signal: str
    note: str = ""
    #: what the plot needs: evaluation windows [(start_s, end_s)], band (SI), etc.
    evidence: dict = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return self.verdict == PASS

    def to_dict(self) -> dict:
        d = asdict(self)
        d.pop("evidence")
        return d


def compare(value: float, comparison: str, limit: float) -> tuple[str, float]:
    """(pass|fail, signed margin): margin = limit - value for <, <=; value - limit for >, >=."""
    margin = limit - value if comparison in ("<", "<=") else value - limit
    ok = {"<=": value <= limit, "<": value < limit, ">=": value >= limit, ">": value > limit}[comparison]
    return (PASS if ok else FAIL), margin
