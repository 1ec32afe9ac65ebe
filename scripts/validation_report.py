"""docs/validation.md: the source's published results (GNB ADCS reference section 11) beside the
tool's, from the reference scenarios (scenarios/reference/) flown by the tool's own CLI.

Each published figure is a requirement of scenarios/reference/results.yaml (`comparison: within`
a tolerance band of the source's value); the reference scenarios select them, so `adcs-verify`
judges them like any requirement. This script flies every reference scenario (`adcs-verify
SCENARIO --monte-carlo N --out DIR`), reads each run's results.json and writes one table row per
figure and run: the source's value and band, the tool's value (the campaign's worst member and
the members' range), agrees (every member inside the band) or differs, and the reason, from the
runs, for a difference. One figure is a difference of two runs, not one run's measure: "without
the wheels' torque lag the thrust pointing improves by about 1 deg" is the members' mean firing
error of canx45_source less that of canx45_source_nolag (the same draws and noise), judged with
the same `verify.verdicts.compare` and band rule as the others.

The closing sections are scripts/validation_reasons.md, whose figures are placeholders filled
from the runs (scripts/doc_figures.py), so the prose's numbers are the tool's too.

Run:    .venv/bin/python scripts/regenerate_docs.py    (this doc and docs/results.md; or this script alone)
Check:  .venv/bin/python scripts/validation_report.py --check --runs brite_source canx45_source
        (flies only those runs and exits 1 if a figure in docs/validation.md differs from them, in
        the table or in the prose; tests/test_validation_doc.py, marked slow)
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))

import yaml  # noqa: E402
from doc_figures import check as check_prose, member_values, render as render_prose  # noqa: E402

from verify.verdicts import compare  # noqa: E402

DOC = ROOT / "docs" / "validation.md"
FIGURES = ROOT / "docs" / "figures" / "validation"
#: the plots docs/validation.md cites as evidence: (run, plot of its --out directory)
EVIDENCE = (("brite_source", "attitude.png"), ("brite_source_exclusions", "estimation.png"),
            ("canx45_source", "estimation.png"), ("canx45_source_nobias", "estimation.png"))
REFERENCE = ROOT / "scenarios" / "reference"
COMMAND = ".venv/bin/python scripts/regenerate_docs.py"
REASONS = ROOT / "scripts" / "validation_reasons.md"
#: the reference runs: scenario stem -> members (a campaign draws the calibration residual per member)
RUNS = {"brite_source": 1, "brite_source_tuned": 1, "brite_source_exclusions": 1,
        "canx45_source": 4, "canx45_source_nolag": 4, "canx45_source_nobias": 4,
        "canx45_source_noadjust": 4, "canx45_source_noadjust_nolag": 4}
#: the derived figure: "without the wheels' torque lag the thrust pointing improves by about 1 deg"
#: (+-25 %, the band rule of results.yaml), from each pair of runs that differ only in the lag
LAG = {"id": "SRC.CANX.LAG", "value": 1.0, "tolerance": 0.25, "figure": "SRC.CANX.FIRE.MEAN",
       "pairs": (("canx45_source", "canx45_source_nolag"), ("canx45_source_noadjust", "canx45_source_noadjust_nolag"))}


def fly(stem: str, members: int, out: Path) -> dict:
    """Fly one reference scenario with the CLI and return its run of results.json."""
    cmd = [str(ROOT / ".venv" / "bin" / "adcs-verify"), str(REFERENCE / f"{stem}.yaml"), "--out", str(out)]
    if members > 1:
        cmd += ["--monte-carlo", str(members)]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if done.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(cmd)} exited {done.returncode}:\n{done.stderr}")
    return json.loads((out / "results.json").read_text())["runs"][0]


def figures() -> dict[str, dict]:
    """The published figures of scenarios/reference/results.yaml, by id."""
    reqs = yaml.safe_load((REFERENCE / "results.yaml").read_text())["requirements"]
    return {r["id"]: r for r in reqs}


def row(stem: str, req: dict, figure: dict) -> dict:
    """One table row: a figure of the source beside one run's value."""
    values = member_values(req)
    tol = figure.get("tolerance")
    band = f"{figure['comparison']} {figure['limit']['value']:g}" if tol is None else \
        f"{figure['limit']['value']:g} +- {tol['value']:g}"
    spread = "" if len(values) < 2 else f" (members {min(values):.4g} to {max(values):.4g})"
    agrees = req["verdict"] == "pass"
    return {"id": req["id"], "run": stem, "source": f"{band} {figure['limit']['unit']}", "tool": req["value"],
            "tool_text": f"{req['value']:.4g} {req['unit']}{spread}", "agrees": agrees,
            "verdict": req["verdict"], "members": len(values)}


def lag_row(runs: dict[str, dict], pair: tuple[str, str]) -> dict | None:
    """The derived lag figure from a pair of runs (None when either was not flown): the members'
    mean firing error with the lag less that without it."""
    if not all(s in runs for s in pair):
        return None
    means = []
    for stem in pair:
        req = next(r for r in runs[stem]["requirements"] if r["id"] == LAG["figure"])
        values = member_values(req)
        means.append(sum(values) / len(values))
    improvement = means[0] - means[1]
    verdict, _ = compare(improvement, "within", LAG["value"], LAG["tolerance"])
    return {"id": LAG["id"], "run": " - ".join(pair), "source": f"{LAG['value']:g} +- {LAG['tolerance']:g} deg",
            "tool": improvement, "tool_text": f"{improvement:.4g} deg (mean at firing {means[0]:.4g} -> {means[1]:.4g} deg)",
            "agrees": verdict == "pass", "verdict": verdict, "members": 0}


def rows_of(runs: dict[str, dict]) -> list[dict]:
    """Every figure row of the flown runs, in results.yaml's order, then the derived lag row."""
    figs = figures()
    rows = [row(stem, req, figs[req["id"]]) for stem, run in runs.items() for req in run["requirements"]
            if req["id"] in figs]
    lags = [lag_row(runs, pair) for pair in LAG["pairs"]]
    return rows + [r for r in lags if r is not None]


def lag_run(rows: list[dict]) -> dict[str, dict]:
    """The derived lag figures as a run named "lag" for the prose's placeholders: one requirement
    per pair, named by its first run ({} unless every pair was flown)."""
    lags = [r for r in rows if r["id"] == LAG["id"]]
    if len(lags) != len(LAG["pairs"]):
        return {}
    reqs = [{"id": r["run"].split(" - ")[0], "value": r["tool"], "verdict": r["verdict"]} for r in lags]
    return {"lag": {"name": "lag", "requirements": reqs}}


def bundled_rows(runs: dict[str, dict]) -> list[str]:
    """The GNB requirements (not the source's figures) the reference runs also judge."""
    figs = figures()
    return [f"| {stem} | {r['id']} | {r['verdict'].upper()} | {r['value']:.4g} {r['unit']} {r['comparison']} {r['limit']:g} |"
            for stem, run in runs.items() for r in run["requirements"] if r["id"] not in figs and r.get("value") is not None]


def render(rows: list[dict], bundled: list[str], reasons: str) -> str:
    """The Markdown of docs/validation.md."""
    table = ["| figure | run | source (band) | tool | agrees? |", "|---|---|---|---|---|"]
    table += [f"| {r['id']} | {r['run']} | {r['source']} | {r['tool_text']} | {'agrees' if r['agrees'] else 'DIFFERS'} |"
              for r in rows]
    return "\n".join([
        "# Validation: the source's own campaign beside its published figures",
        "",
        f"Generated by `{COMMAND}` (with docs/results.md; do not edit by hand: edit",
        "`scripts/validation_reasons.md` or the scenarios and re-run; its figures are placeholders filled from",
        "the runs). It flies every scenario of `scenarios/reference/` with `adcs-verify` and judges the",
        "source's published results (GNB ADCS reference section 11), which are requirements of",
        "`scenarios/reference/results.yaml` with",
        "`comparison: within` a band (+-25 % of the source's value unless stated there). `agrees`: every",
        "member of the run is inside the band. A campaign's tool value is its worst member's (farthest from",
        "the source's value), with the members' range.",
        "",
        *table,
        "",
        "The GNB requirements the same runs judge (requirements/*.yaml, as bundled):",
        "",
        "| run | requirement | verdict | value |",
        "|---|---|---|---|",
        *bundled,
        "",
        reasons.strip(),
        "",
    ])


def fly_all(stems: list[str]) -> tuple[dict[str, dict], Path]:
    """Fly the named reference runs into a temporary directory (kept for the evidence plots)."""
    base = Path(tempfile.mkdtemp(prefix="adcs-validation-"))
    print(f"flying into {base} (the evidence plots of each run are there)", file=sys.stderr)
    return {s: fly(s, RUNS[s], base / s) for s in stems}, base


def copy_evidence(base: Path) -> None:
    """Copy the cited plots (EVIDENCE) from the runs' --out directories to docs/figures/validation/."""
    FIGURES.mkdir(parents=True, exist_ok=True)
    for stem, plot in EVIDENCE:
        shutil.copyfile(base / stem / stem / plot, FIGURES / f"{stem}_{plot}")


def check(doc: str, rows: list[dict]) -> list[str]:
    """The rows whose tool value in ``doc`` is not the value just flown (4 significant figures)."""
    problems = []
    for r in rows:
        line = next((ln for ln in doc.splitlines() if ln.startswith(f"| {r['id']} | {r['run']} |")), None)
        if line is None:
            problems.append(f"{r['id']} of {r['run']}: no row in {DOC.name}")
        elif f"| {r['tool_text']} | {'agrees' if r['agrees'] else 'DIFFERS'} |" not in line:
            problems.append(f"{r['id']} of {r['run']}: the doc says {line!r}, the tool gives {r['tool_text']!r}")
    return problems


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare docs/validation.md with the runs; write nothing")
    parser.add_argument("--runs", nargs="+", choices=sorted(RUNS), default=list(RUNS))
    parser.add_argument("--reuse", type=Path, metavar="DIR", help="write the doc from the runs an earlier call flew "
                        "into DIR (after an edit of validation_reasons.md), without flying")
    args = parser.parse_args(argv)
    if not args.check and set(args.runs) != set(RUNS):
        parser.error("--runs selects runs for --check only: the doc is written from every reference run")
    if args.check:
        return check_doc(args.runs)
    rows = write_doc(args.reuse)
    print(f"wrote {DOC.relative_to(ROOT)} ({len(rows)} figure rows)")
    return 0


def write_doc(reuse: Path | None = None) -> list[dict]:
    """Fly every reference run (or, with ``reuse``, read the runs an earlier call flew into that
    directory) and write docs/validation.md and its cited plots; its rows."""
    if reuse is None:
        runs, base = fly_all(list(RUNS))
    else:
        runs, base = {s: json.loads((reuse / s / "results.json").read_text())["runs"][0] for s in RUNS}, reuse
    rows = rows_of(runs)
    reasons = render_prose(REASONS.read_text(), runs | lag_run(rows))
    copy_evidence(base)
    DOC.write_text(render(rows, bundled_rows(runs), _without_comments(reasons)))
    return rows


def check_doc(stems: list[str]) -> int:
    """Fly the named runs; exit status 1 if a table row or a prose figure of the doc differs."""
    runs, _ = fly_all(stems)
    rows = rows_of(runs)
    doc = DOC.read_text()
    problems = check(doc, rows) + check_prose(_without_comments(REASONS.read_text()), runs | lag_run(rows), doc, DOC.name)
    print("\n".join(problems) or f"docs/validation.md matches the tool on {len(rows)} figure(s) and the prose of "
          f"{', '.join(stems)}")
    return 1 if problems else 0


def _without_comments(text: str) -> str:
    """The template without its leading HTML comment (what the placeholders are)."""
    return text.split("-->", 1)[1].lstrip("\n") if text.startswith("<!--") else text


if __name__ == "__main__":
    raise SystemExit(main())
