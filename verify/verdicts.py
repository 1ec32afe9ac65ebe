"""Verdicts: pass, fail, untested (the window or trigger never occurred), error (could not
be evaluated). Only ``pass`` passes. Every verdict carries value, limit and signed margin in
the requirement's unit (margin > 0: inside the limit; it is the STL robustness of the
requirement, docs/requirements-language.md), or None where none could be measured.

A batch's verdict (:class:`BatchVerdict`) passes only if every member passes; otherwise it is
``fail`` if any member fails, else ``error`` if any member could not be evaluated, else
``untested``. Its value and margin are the worst member's (the smallest margin).
"""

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
    #: what the plot needs: the scope's intervals, the segments, the metric's overlays (verify.evaluate)
    evidence: dict = field(default_factory=dict)
    member: int = 0
    margin_normalised: float | None = None  # margin / |limit|, for trend tracking
    metric: str = ""
    statement: str = ""

    @property
    def passed(self) -> bool:
        return self.verdict == PASS

    def to_dict(self) -> dict:
        d = asdict(self)
        d.pop("evidence")
        return d


@dataclass(frozen=True)
class BatchVerdict:
    """The verdicts of one requirement on every member of a batch."""

    members: list[Verdict]

    @property
    def worst(self) -> Verdict:
        """The member with the smallest margin (a member without one, if none has a margin; the
        first failing member before any other)."""
        with_margin = [v for v in self.members if v.margin is not None]
        if with_margin:
            failing = [v for v in with_margin if v.verdict == FAIL]
            return min(failing or with_margin, key=lambda v: v.margin)
        return next((v for v in self.members if v.verdict == ERROR), self.members[0])

    @property
    def verdict(self) -> str:
        kinds = {v.verdict for v in self.members}
        if kinds == {PASS}:
            return PASS
        return next(k for k in (FAIL, ERROR, UNTESTED) if k in kinds)

    @property
    def passed(self) -> bool:
        return self.verdict == PASS

    @property
    def n_passed(self) -> int:
        return sum(v.passed for v in self.members)

    def aggregate(self) -> Verdict:
        """The worst member's verdict with the batch's verdict (what a one-line summary shows)."""
        w = self.worst
        note = w.note
        if len(self.members) > 1:
            note = f"member {w.member} is the worst of {len(self.members)} ({self.n_passed} pass)" + (f"; {note}" if note else "")
        return Verdict(**{**{k: getattr(w, k) for k in w.__dataclass_fields__}, "verdict": self.verdict, "note": note})

    def to_dict(self) -> dict:
        """The aggregate's keys, plus ``batch`` and ``members`` (results.json)."""
        w = self.worst
        d = self.aggregate().to_dict()
        d.pop("member")
        d["batch"] = {"members": len(self.members), "passed": self.n_passed, "all_pass": self.passed,
                      "worst_member": w.member, "worst_margin": w.margin}
        d["members"] = [{k: v.to_dict()[k] for k in ("member", "verdict", "value", "margin", "margin_normalised", "note")}
                        for v in self.members]
        return d


def compare(value: float, comparison: str, limit: float) -> tuple[str, float]:
    """(pass|fail, signed margin): margin = limit - value for <, <=; value - limit for >, >=."""
    margin = limit - value if comparison in ("<", "<=") else value - limit
    ok = {"<=": value <= limit, "<": value < limit, ">=": value >= limit, ">": value > limit}[comparison]
    return (PASS if ok else FAIL), margin
