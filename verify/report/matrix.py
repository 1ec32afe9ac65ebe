"""The pass/fail matrix: requirements x scenarios, verdict, value and margin per cell; as text
for the terminal (coloured there) or as a Markdown table for pasting into a review."""

from __future__ import annotations

from verify.report.findings import headline
from verify.verdicts import BatchVerdict, Verdict

_ANSI = {"pass": "\033[32m", "fail": "\033[31m", "untested": "\033[33m", "error": "\033[35m"}
_RESET = "\033[0m"


def _num(x: float | None) -> str:
    return "-" if x is None else f"{x:.4g}"


def describe(v: Verdict) -> str:
    """One line: verdict, value against the limit, margin."""
    text = f"{v.verdict.upper()}: {v.signal} = {_num(v.value)} {v.unit} (limit {v.comparison} {v.limit:.4g} {v.unit}, margin {_num(v.margin)} {v.unit})"
    return f"{text}; {v.note}" if v.note else text


def cell(result: BatchVerdict) -> str:
    """'PASS 31 s <= 50 (+19)': verdict, value, the limit, (margin); 'k/N' passed for a batch
    (value and margin: the worst member's)."""
    v = result.aggregate()
    margin = "" if v.margin is None else f" ({v.margin:+.3g})"
    batch = f" {result.n_passed}/{len(result.members)}" if len(result.members) > 1 else ""
    return f"{v.verdict.upper()} {_num(v.value)} {v.unit} {v.comparison} {v.limit:.4g}{margin}{batch}"


def _table(runs: list) -> tuple[list[str], list[list[tuple[str, str | None]]]]:
    """Headers and rows of (text, verdict) cells."""
    ids = []
    for run in runs:
        ids += [r.members[0].id for r in run.results if r.members[0].id not in ids]
    headers = ["requirement"] + [run.name for run in runs]
    rows = []
    for rid in ids:
        row = [(rid, None)]
        for run in runs:
            r = next((r for r in run.results if r.members[0].id == rid), None)
            row.append(("n/a", None) if r is None else (cell(r), r.verdict))
        rows.append(row)
    return headers, rows


def _notes(runs: list) -> list[str]:
    return [f"{run.name} {r.members[0].id}: {r.aggregate().note}" for run in runs for r in run.results if r.aggregate().note]


def matrix_text(runs: list, *, colour: bool = False) -> str:
    """Rows: requirement ids; columns: scenarios; notes below. ``colour``: ANSI colours by verdict."""
    headers, rows = _table(runs)
    widths = [max(len(c) for c in [h] + [r[i][0] for r in rows]) for i, h in enumerate(headers)]

    def paint(text, verdict, width):
        padded = text.ljust(width)
        return f"{_ANSI[verdict]}{padded}{_RESET}" if colour and verdict else padded

    line = lambda cells: "  ".join(paint(t, v, w) for (t, v), w in zip(cells, widths)).rstrip()  # noqa: E731
    out = [line([(h, None) for h in headers]), line([("-" * w, None) for w in widths])] + [line(r) for r in rows]
    for run in runs:
        table = campaign_rows(run)
        if table:
            widths = [max(len(r[i]) for r in table) for i in range(len(table[0]))]
            out += ["", f"campaign {run.name}: {run.members} members, seed {run.seed}"]
            out += ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in table]
            out += [f"  {line}" for line in rank_lines(run)]
    notes = _notes(runs)
    if notes:
        out += ["", "notes:"] + [f"  {n}" for n in notes]
    return "\n".join(out)


def campaign_rows(run) -> list[list[str]]:
    """A campaign's table (header first): per requirement the verdict, passes, the pass fraction
    with its Clopper-Pearson 95 % interval, the worst member and its margin, and the 5th, 50th
    and 95th percentiles of the value; [] for a run of one member."""
    from verify.campaign import monte_carlo_summary

    if run.members <= 1:
        return []
    rows = [["requirement", "verdict", "passed", "pass fraction [95 % interval]", "worst member (margin)", "p5 / p50 / p95"]]
    for r in run.results:
        mc = monte_carlo_summary(r)
        lo, hi = mc["ci95"]
        pct = mc["percentiles"]
        spread = "-" if not pct else f"{pct['p5']:.4g} / {pct['p50']:.4g} / {pct['p95']:.4g} {mc['unit']}"
        rows.append([r.members[0].id, r.verdict.upper(), f"{mc['passed']}/{mc['members']}",
                     f"{100 * mc['pass_fraction']:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}]",
                     f"{mc['worst_member']} ({_num(mc['worst_margin'])} {mc['unit']})", spread])
    return rows


#: rank correlations shown per requirement of a campaign (every one: results.json)
RANKED = 3


def rank_lines(run) -> list[str]:
    """Per requirement of a campaign, the dispersed numbers most rank-correlated with its value
    (Spearman rho and p-value, verify.campaign.rank_correlations); [] for a run of one member."""
    from verify.campaign import rank_correlations

    if run.members <= 1:
        return []
    lines = []
    for r in run.results:
        rows = [c for c in rank_correlations(r, run.member_parameters) if c["rho"] is not None][:RANKED]
        if rows:
            lines.append(f"{r.members[0].id} rank correlation (Spearman): "
                         + ", ".join(f"{c['parameter']} {c['rho']:+.2f} (p {c['p_value']:.2g})" for c in rows))
    return lines


def markdown_matrix(runs: list) -> str:
    """The matrix as a Markdown table (verdicts in bold), each requirement's statement and the
    notes below it."""
    headers, rows = _table(runs)
    esc = lambda s: s.replace("|", "\\|")  # noqa: E731
    out = ["| " + " | ".join(esc(h) for h in headers) + " |", "|" + "---|" * len(headers)]
    for row in rows:
        cells = [esc(row[0][0])] + [esc(t) if v is None else "**" + esc(t).replace(" ", "** ", 1) for t, v in row[1:]]
        out.append("| " + " | ".join(cells) + " |")
    statements = {}
    for run in runs:
        for r in run.results:
            statements.setdefault(r.members[0].id, (r.members[0].text, r.members[0].statement))
    out += ["", "Requirements:", ""] + [f"- **{rid}**: {esc(text.strip())} Checked as: `{st}`." for rid, (text, st) in statements.items()]
    for run in runs:
        table = campaign_rows(run)
        if table:
            out += ["", f"Campaign {esc(run.name)}: {run.members} members, seed {run.seed}:", "",
                    "| " + " | ".join(table[0]) + " |", "|" + "---|" * len(table[0])]
            out += ["| " + " | ".join(esc(c) for c in r) + " |" for r in table[1:]]
            ranks = rank_lines(run)
            out += [""] + [f"- {esc(line)}" for line in ranks] if ranks else []
    notes = _notes(runs)
    if notes:
        out += ["", "Notes:", ""] + [f"- {esc(n)}" for n in notes]
    figures = [headline(run.findings) for run in runs]
    names = [name for rows in figures for name in rows]
    names = list(dict.fromkeys(names))
    if names:
        out += ["", "Headline figures (of the member each run's signals hold: 0, or a campaign's worst):", "",
                "| figure | " + " | ".join(esc(h) for h in headers[1:]) + " |", "|" + "---|" * len(headers),
                "| member | " + " | ".join(str(run.signals_members[0]) for run in runs) + " |"]
        out += ["| " + esc(n) + " | " + " | ".join(esc(rows.get(n, "-")) for rows in figures) + " |" for n in names]
    return "\n".join(out)
