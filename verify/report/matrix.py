"""The terminal pass/fail matrix: requirements x scenarios, verdict, value and margin per cell."""

from __future__ import annotations

from verify.verdicts import Verdict


def _num(x: float | None) -> str:
    return "-" if x is None else f"{x:.4g}"


def describe(v: Verdict) -> str:
    """One line: verdict, value against the limit, margin."""
    text = f"{v.verdict.upper()}: {v.signal} = {_num(v.value)} {v.unit} (limit {v.comparison} {v.limit:g} {v.unit}, margin {_num(v.margin)} {v.unit})"
    return f"{text}; {v.note}" if v.note else text


def matrix_text(runs: list[dict]) -> str:
    """Rows: requirement ids; columns: scenarios; cells 'PASS 42 s (+8)'. Notes below."""
    ids = []
    for run in runs:
        ids += [v.id for v in run["verdicts"] if v.id not in ids]
    headers = ["requirement"] + [run["name"] for run in runs]
    rows = []
    for rid in ids:
        row = [rid]
        for run in runs:
            v = next((v for v in run["verdicts"] if v.id == rid), None)
            if v is None:
                row.append("n/a")
            else:
                margin = "" if v.margin is None else f" ({v.margin:+.3g})"
                row.append(f"{v.verdict.upper()} {_num(v.value)} {v.unit}{margin}")
        rows.append(row)
    widths = [max(len(r[i]) for r in [headers] + rows) for i in range(len(headers))]
    line = lambda r: "  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip()
    out = [line(headers), line(["-" * w for w in widths])] + [line(r) for r in rows]
    notes = [f"  {run['name']} {v.id}: {v.note}" for run in runs for v in run["verdicts"] if v.note]
    if notes:
        out += ["", "notes:"] + notes
    return "\n".join(out)
