"""TAP version 13 (``--tap FILE``): one test point per requirement per scenario, and one per
scenario that selects no requirement.

Only ``pass`` is ``ok``: fail, error and untested (counted as not passing, like the exit code)
are ``not ok``, and so is a requirement that regressed against the baseline. A YAML block
under each ``not ok`` gives verdict, value, limit, unit, margin and note.
"""

from __future__ import annotations

import json
import math

from verify.report.matrix import cell


def tap_document(runs: list, regressed: dict[tuple[str, str], str]) -> bytes:
    """``regressed``: {(run name, requirement id): why} (verify.gates)."""
    points = []
    for run in runs:
        if not run.results:
            points.append((False, f"{run.name}: selects no requirement", {}))
        for result in run.results:
            v = result.aggregate()
            why = regressed.get((run.name, v.id))
            details = {"verdict": v.verdict, "value": v.value, "limit": v.limit, "unit": v.unit, "margin": v.margin,
                       "note": v.note} | ({"baseline": why} if why else {})
            points.append((v.passed and not why, f"{run.name} {v.id}: {cell(result)}", details))
    lines = ["TAP version 13", f"1..{len(points)}"]
    for number, (ok, description, details) in enumerate(points, start=1):
        lines.append(f"{'ok' if ok else 'not ok'} {number} - {_escape(description)}")
        if not ok and details:
            lines += ["  ---", *(f"  {k}: {_scalar(x)}" for k, x in details.items()), "  ..."]
    return ("\n".join(lines) + "\n").encode("utf-8")


def _escape(text: str) -> str:
    """A description that cannot start a directive (``# SKIP``) or a new line."""
    return " ".join(text.split()).replace("\\", "\\\\").replace("#", "\\#")


def _scalar(x) -> str:
    """A YAML scalar: a number, null, or JSON-quoted text (valid YAML)."""
    if x is None:
        return "null"
    if isinstance(x, (int, float)) and not isinstance(x, bool):
        x = float(x)
        return repr(x) if math.isfinite(x) else ".nan" if math.isnan(x) else (".inf" if x > 0 else "-.inf")
    return json.dumps(str(x))
