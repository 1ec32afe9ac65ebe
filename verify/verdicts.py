"""Verdicts: pass, fail, untested (the window or trigger never occurred), error (could not
be evaluated). Only ``pass`` passes. Every verdict carries value, limit and signed margin in
the requirement's unit (margin > 0: inside the limit; it is the STL robustness of the
requirement, docs/requirements-language.md), or None where none could be measured.

A batch's verdict (:class:`BatchVerdict`) passes only if every member passes; otherwise it is
``fail`` if any member fails, else ``error`` if any member could not be evaluated, else
``untested``. Its value and margin are the worst member's (the smallest margin).

A requirement with a statistical criterion (``probability: p, confidence: c``) is judged on
the batch instead: ``error`` if any member could not be evaluated or crashed (a campaign with
missing members is never judged), else ``pass`` when the Clopper-Pearson lower bound of the
pass probability (verify.statistics) reaches p, ``untested`` when no member saw its window,
else ``fail``; its value is that lower bound, its limit p.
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
    criterion: tuple[float, float] | None = None  # (probability, confidence) of a statistical requirement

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
        if self.criterion is not None:
            if ERROR in kinds or kinds == {UNTESTED}:
                return ERROR if ERROR in kinds else UNTESTED
            return PASS if self.pass_lower_bound >= self.criterion[0] else FAIL
        if kinds == {PASS}:
            return PASS
        return next(k for k in (FAIL, ERROR, UNTESTED) if k in kinds)

    @property
    def passed(self) -> bool:
        return self.verdict == PASS

    @property
    def n_passed(self) -> int:
        return sum(v.passed for v in self.members)

    @property
    def pass_lower_bound(self) -> float:
        """The criterion's one-sided lower bound of the pass probability (untested members count as not passing)."""
        from verify.statistics import lower_bound

        return lower_bound(self.n_passed, len(self.members), self.criterion[1])

    def aggregate(self) -> Verdict:
        """The worst member's verdict with the batch's verdict (what a one-line summary shows)."""
        w = self.worst
        note = w.note
        if len(self.members) > 1:
            note = f"member {w.member} is the worst of {len(self.members)} ({self.n_passed} pass)" + (f"; {note}" if note else "")
        fields = {**{k: getattr(w, k) for k in w.__dataclass_fields__}, "verdict": self.verdict, "note": note}
        if self.criterion is not None and self.verdict in (PASS, FAIL):
            p, c = self.criterion
            lb = self.pass_lower_bound
            note = (f"P(pass) >= {lb:.4g} at {100 * c:g} % confidence from {self.n_passed}/{len(self.members)} members "
                    f"(required {p:g}); worst member {w.member}: {_num(w.value)} {w.unit}")
            fields |= {"value": lb, "limit": p, "unit": "1", "comparison": ">=", "margin": lb - p,
                       "margin_normalised": (lb - p) / p, "note": note}
        return Verdict(**fields)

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


def _num(x) -> str:
    return "-" if x is None else f"{x:.4g}"


def compare(value: float, comparison: str, limit: float, tolerance: float | None = None) -> tuple[str, float]:
    """(pass|fail, signed margin): margin = limit - value for <, <=; value - limit for >, >=;
    tolerance - |value - limit| for within (the robustness of limit - tol <= value <= limit + tol)."""
    if comparison == "within":
        margin = tolerance - abs(value - limit)
        return (PASS if margin >= 0 else FAIL), margin
    margin = limit - value if comparison in ("<", "<=") else value - limit
    ok = {"<=": value <= limit, "<": value < limit, ">=": value >= limit, ">": value > limit}[comparison]
    return (PASS if ok else FAIL), margin
