"""The design-review report: one self-contained HTML file (inline CSS, PNGs as data URIs, no script).

Built from the results document (what results.json holds, verify/report/results.py) and the
runs' figures: the requirement matrix first, then per run each requirement in full
with its evidence figure, the traceability table, the standard run plots, the controller
design, the scenario's assumptions and every effective parameter value.
"""

from __future__ import annotations

import base64
import json
from html import escape

from verify.output import safe_name

#: the standard run plots, in report order, with their captions
RUN_PLOTS = {
    "attitude.png": "Attitude and pointing errors (linear, then logarithmic) and body rates; target changes dotted, "
    "thruster firings red, eclipses shaded.",
    "wheels.png": "Wheel speeds (rad/s and rpm), commanded and delivered wheel torques, and the availability of each fitted sensor.",
    "sensors.png": "Each fitted sensor's reading against its truth, wheel speeds and tachometers, magnetorquer dipoles.",
    "environment.png": "Disturbance torques over the run with eclipses shaded, |B| and altitude, ground track, pointing errors.",
    "estimation.png": "The EKF against the truth: attitude and gyro-bias errors with 3-sigma bounds, NEES against its "
    "chi-square band, the sensors the filter used.",
}

CSS = """
body { font-family: "Helvetica Neue", Helvetica, Arial, sans-serif; max-width: 1100px; margin: 0 auto; padding: 1em 1.5em;
       color: #222; line-height: 1.4; -webkit-print-color-adjust: exact; print-color-adjust: exact; }
h1 { margin-bottom: 0.2em; } h2 { border-bottom: 2px solid #444; padding-bottom: 0.1em; margin-top: 1.6em; }
h3 { margin-top: 1.4em; } h4 { margin: 1em 0 0.3em; }
table { border-collapse: collapse; margin: 0.4em 0 1em; font-size: 0.92em; }
th, td { border: 1px solid #999; padding: 0.25em 0.5em; text-align: left; vertical-align: top; }
th { background: #eee; } table.parameters, table.assumptions { width: 100%; }
table.parameters td:last-child, table.assumptions td:last-child { width: 40%; } table.fields th { width: 13em; }
td.hash { word-break: break-all; font-size: 0.85em; min-width: 16em; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
code, pre { font-family: "DejaVu Sans Mono", Menlo, Consolas, monospace; font-size: 0.9em; }
pre { white-space: pre-wrap; background: #f6f6f6; border: 1px solid #ccc; padding: 0.6em; }
figure { margin: 0.6em 0 1.2em; } figcaption { font-size: 0.9em; color: #444; }
img { max-width: 100%; height: auto; border: 1px solid #ccc; }
.verdict { font-weight: bold; text-transform: uppercase; }
td.pass { background: #c8e6c9; border-left: 6px solid #2e7d32; } td.fail { background: #ffcdd2; border-left: 6px solid #c62828; }
td.untested { background: #ffe0b2; border-left: 6px solid #ef6c00; } td.error { background: #e1bee7; border-left: 6px solid #6a1b9a; }
span.pass { color: #1b5e20; } span.fail { color: #b71c1c; } span.untested { color: #e65100; } span.error { color: #4a148c; }
td.na { color: #777; font-style: italic; }
tr.assumption td { background: #fff3cd; } .flag { font-weight: bold; color: #8a5a00; }
.muted { color: #666; font-style: italic; }
@media print {
  body { max-width: none; padding: 0; font-size: 10pt; }
  section.run { break-before: page; }
  figure, tr, table.fields { break-inside: avoid; }
  a { color: inherit; text-decoration: none; }
}
"""


def html_report(document: dict, figures: dict[str, dict[str, bytes]]) -> bytes:
    """The whole report as UTF-8 HTML; ``figures[run name][file name]`` holds PNG bytes."""
    runs = document["runs"]
    tool = document.get("tool", {})
    title = f"ADCS design review: {', '.join(run['name'] for run in runs)}"
    body = [
        f"<h1>{escape(title)}</h1>",
        _generation(tool, document.get("platform", {}), runs),
        _matrix(runs),
        *(_run(run, figures.get(run["name"], {})) for run in runs),
    ]
    page = (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
        f"<title>{escape(title)}</title>\n<style>{CSS}</style>\n</head>\n<body>\n" + "\n".join(body) + "\n</body>\n</html>\n"
    )
    return page.encode("utf-8")


def _num(x, fmt: str = ".4g") -> str:
    return "-" if x is None else format(x, fmt)


def _with_unit(x, unit: str, fmt: str = ".4g") -> str:
    return "-" if x is None else f"{format(x, fmt)} {unit}"


def _percent(x) -> str:
    return "-" if x is None else f"{x * 100:+.3g} %"


def _verdict(verdict: str) -> str:
    return f'<span class="verdict {escape(verdict)}">{escape(verdict)}</span>'


def _anchor(run: dict, req: dict | None = None) -> str:
    return f"run-{safe_name(run['name'])}" + (f"-{safe_name(req['id'])}" if req else "")


def _table(headers: list[str], rows: list[str], *, attrs: str = "") -> str:
    """A table of escaped ``headers`` and ready-made ``<tr>`` rows."""
    head = "".join(f"<th>{escape(h)}</th>" for h in headers)
    return f"<table{attrs}>\n<thead><tr>{head}</tr></thead>\n<tbody>\n" + "\n".join(rows) + "\n</tbody>\n</table>"


def _generation(tool: dict, platform: dict, runs: list[dict]) -> str:
    """Tool, platform and what each run flew."""
    where = ", ".join(f"{k} {platform[k]}" for k in ("python", "system", "machine") if platform.get(k))
    rows = [
        f'<tr><td><a href="#{_anchor(run)}">{escape(run["name"])}</a></td><td><code>{escape(run.get("scenario", ""))}</code></td>'
        f'<td class="num">{escape(str(run.get("seed")))}</td><td class="num">{escape(str(run.get("members", 1)))}</td>'
        f'<td>{escape(run.get("spacecraft") or "")}</td><td class="hash"><code>{escape(run.get("scenario_sha256", ""))}</code></td>'
        f'<td class="hash">{_commit(run.get("git"))}</td></tr>'
        for run in runs
    ]
    return (
        f'<p>Generated by {escape(tool.get("name", "adcs-verify"))} {escape(str(tool.get("version", "")))}'
        f'{" on " + escape(where) if where else ""}.</p>\n'
        + _table(["run", "scenario", "seed", "members", "spacecraft", "scenario sha256", "git commit"], rows, attrs=' id="runs"')
    )


def _commit(git: dict | None) -> str:
    """The scenario repository's commit (and whether its work tree differed), or - outside one."""
    if not git:
        return "-"
    return f'<code>{escape(git["commit"])}</code>' + (" (dirty)" if git["dirty"] else "")


def _cell(run: dict, req: dict | None) -> str:
    """A matrix cell: verdict, value, limit, margin; for a batch, how many members passed and the worst."""
    if req is None:
        return '<td class="na">not selected</td>'
    unit = req.get("unit") or ""
    text = f'<a href="#{_anchor(run, req)}">{_verdict(req["verdict"])}</a> {escape(_with_unit(req.get("value"), unit))}'
    text += f" {escape(req.get('comparison', ''))} {escape(_with_unit(req.get('limit'), unit))}"
    if req.get("margin") is not None:
        text += f"<br>margin {escape(_with_unit(req['margin'], unit, '+.3g'))}"
    batch = req.get("batch") or {}
    if batch.get("members", 1) > 1:
        text += f"<br>{batch['passed']}/{batch['members']} passed, worst member {batch['worst_member']}"
    return f'<td class="{escape(req["verdict"])}">{text}</td>'


def _matrix(runs: list[dict]) -> str:
    """Requirements x runs."""
    ids = []
    for run in runs:
        ids += [r["id"] for r in run["requirements"] if r["id"] not in ids]
    rows = []
    for rid in ids:
        cells = "".join(_cell(run, next((r for r in run["requirements"] if r["id"] == rid), None)) for run in runs)
        rows.append(f"<tr><th>{escape(rid)}</th>{cells}</tr>")
    if not rows:
        rows.append(f'<tr><td class="na" colspan="{len(runs) + 1}">no requirement selected</td></tr>')
    return "<h2>Requirement matrix</h2>\n" + _table(["requirement", *(run["name"] for run in runs)], rows, attrs=' id="requirement-matrix"')


def _figure(png: bytes | None, alt: str, caption: str) -> str:
    if png is None:
        return f'<p class="muted">{escape(alt)}: no figure.</p>'
    data = base64.b64encode(png).decode("ascii")
    return f'<figure><img src="data:image/png;base64,{data}" alt="{escape(alt)}"><figcaption>{escape(caption)}</figcaption></figure>'


#: members listed per requirement of a campaign (its worst)
MEMBER_ROWS = 10
#: rank correlations listed per requirement of a campaign (the largest |rho|)
RANKED = 3


def _requirement(run: dict, req: dict, figures: dict[str, bytes]) -> str:
    """One requirement in full: its wording, verdict, numbers, members and evidence figure."""
    unit = req.get("unit") or ""
    limit = "-" if req.get("limit") is None else f"{req.get('comparison', '')} {req['limit']:g} {unit}"
    fields = [
        ("text (as written)", escape(req.get("text") or "")),
        ("statement", escape(req.get("statement") or "")),
        ("rationale / interpretation", escape(req.get("rationale") or "")),
        ("source", escape(req.get("source") or "")),
        ("verdict", _verdict(req["verdict"])),
        ("value", escape(_with_unit(req.get("value"), unit))),
        ("limit", escape(limit)),
        ("margin", escape(_with_unit(req.get("margin"), unit, "+.3g"))),
        ("normalised margin", escape(_percent(req.get("margin_normalised")))
         + (' <span class="muted">(of |limit|)</span>' if req.get("margin_normalised") is not None else "")),
        ("note", escape(req.get("note") or "")),
    ]
    rows = "\n".join(f"<tr><th>{name}</th><td>{value}</td></tr>" for name, value in fields)
    parts = [f'<h4 id="{_anchor(run, req)}">{escape(req["id"])} {_verdict(req["verdict"])}</h4>', f'<table class="fields">\n{rows}\n</table>']
    members = req.get("members") or []
    mc = req.get("monte_carlo")
    if mc:
        lo, hi = mc["ci95"]
        pct = mc.get("percentiles") or {}
        campaign_rows = [
            ("members passed", f'{mc["passed"]} of {mc["members"]}' + (f', {mc["untested"]} untested' if mc.get("untested") else "")
             + (f', {len(mc["errors"])} error' if mc.get("errors") else "")),
            ("pass fraction", f'{100 * mc["pass_fraction"]:.1f} % (Clopper-Pearson 95 % interval {100 * lo:.1f} to {100 * hi:.1f} %)'),
            ("worst member", f'{mc["worst_member"]} (margin {_with_unit(mc["worst_margin"], mc["unit"], "+.3g")})'),
            ("percentiles of the value", ", ".join(f"{k} {_with_unit(v, mc['unit'])}" for k, v in pct.items()) or "-"),
        ]
        ranked = [c for c in mc.get("spearman") or [] if c["rho"] is not None][:RANKED]
        if ranked:
            campaign_rows.append(("rank correlation with the value (Spearman rho, p-value)",
                                  "; ".join(f"{c['parameter']} {c['rho']:+.2f} (p {c['p_value']:.2g})" for c in ranked)
                                  + " (every dispersed number: results.json)"))
        if mc.get("criterion"):
            c = mc["criterion"]
            campaign_rows.append(("statistical criterion", f'P(pass) >= {c["probability"]:g} at {100 * c["confidence"]:g} % '
                                                            f'confidence: lower bound {c["lower_bound"]:.4g}'))
        parts.append(_table(["campaign", ""], [f"<tr><th>{escape(a)}</th><td>{escape(b)}</td></tr>" for a, b in campaign_rows],
                            attrs=' class="fields"'))
        name = f"mc_{safe_name(req['id'])}.png"
        parts.append(_figure(figures.get(name), f"{req['id']} campaign histogram", f"{req['id']}: the members' values against the limit ({name})."))
        if len(members) > MEMBER_ROWS:  # the worst members (and any error); every member is in results.json
            ranked = sorted(members, key=lambda m: (m["verdict"] != "error", m["margin"] if m["margin"] is not None else float("inf")))
            members = ranked[:MEMBER_ROWS]
            parts.append(f'<p class="muted">The {MEMBER_ROWS} worst of {mc["members"]} members (every member: results.json).</p>')
    if len(members) > 1:
        worst = (req.get("batch") or {}).get("worst_member")
        member_rows = [
            f'<tr><td class="num">{m["member"]}{" (worst)" if m["member"] == worst else ""}</td><td class="{escape(m["verdict"])}">'
            f'{_verdict(m["verdict"])}</td><td class="num">{escape(_with_unit(m.get("value"), unit))}</td>'
            f'<td class="num">{escape(_with_unit(m.get("margin"), unit, "+.3g"))}</td>'
            f'<td class="num">{escape(_percent(m.get("margin_normalised")))}</td><td>{escape(m.get("note") or "")}</td></tr>'
            for m in members
        ]
        parts.append(_table(["member", "verdict", "value", "margin", "normalised margin", "note"], member_rows, attrs=' class="members"'))
    name = f"{safe_name(req['id'])}.png"
    parts.append(_figure(figures.get(name), f"{req['id']} evidence", f"{req['id']}: the signal, the limit and the evaluation window ({name})."))
    return "\n".join(parts)


def _traceability(run: dict) -> str:
    rows = [
        f'<tr><td><a href="#{_anchor(run, r)}">{escape(r["id"])}</a></td><td><code>{escape(r.get("requirement_file") or "")}</code></td>'
        f'<td><code>{escape(run.get("scenario", ""))}</code></td><td><code>{escape(r.get("signal") or "")}</code></td>'
        f'<td>{escape(r.get("metric") or "")}</td><td class="{escape(r["verdict"])}">{_verdict(r["verdict"])}</td></tr>'
        for r in run["requirements"]
    ]
    return _table(["requirement", "requirement file", "scenario", "signal", "metric", "verdict"], rows, attrs=' class="traceability"')


def _value(value) -> str:
    return value if isinstance(value, str) else json.dumps(value, ensure_ascii=False)


def _parameter_rows(parameters: list[dict], *, flag: bool) -> list[str]:
    rows = []
    for p in parameters:
        line = (f'<code>{escape(p["source"])}</code>' if p.get("source") else
                f'preset <code>{escape(p["preset"])}</code>' if p.get("preset") else
                "default" if p.get("line") is None else str(p["line"]))
        mark = '<span class="flag">ASSUMPTION</span>' if p.get("assumption") else ""
        cells = f'<td><code>{escape(p["path"])}</code></td><td><code>{escape(_value(p["value"]))}</code></td><td class="num">{line}</td>'
        cells += (f"<td>{mark}</td>" if flag else "") + f'<td>{escape(p.get("comment") or "")}</td>'
        rows.append(f'<tr class="assumption">{cells}</tr>' if p.get("assumption") else f"<tr>{cells}</tr>")
    return rows


def _dispersed(run: dict) -> list[str]:
    """A campaign's dispersed parameters: each requirement's worst member's values."""
    by_member = {p["member"]: p["values"] for p in run.get("member_parameters") or [] if p.get("values")}
    worst = {}
    for req in run["requirements"]:
        m = (req.get("batch") or {}).get("worst_member")
        if m in by_member:
            worst.setdefault(m, []).append(req["id"])
    if not worst:
        return []
    rows = [f'<tr><td class="num">{m}</td><td>{escape(", ".join(ids))}</td><td><code>{escape(path)}</code></td>'
            f'<td><code>{escape(_value(value))}</code></td></tr>'
            for m, ids in worst.items() for path, value in by_member[m].items()]
    return ["<h3>Dispersed parameters of the worst members</h3>",
            _table(["member", "worst in", "parameter", "value"], rows, attrs=' class="parameters"')]


def _run(run: dict, figures: dict[str, bytes]) -> str:
    """A run's section: requirements, traceability, run plots, controller design, assumptions, parameters."""
    parts = [f'<section class="run" id="{_anchor(run)}">', f"<h2>Run {escape(run['name'])}</h2>",
             f"<p>{escape(run.get('description') or '')}</p>", "<h3>Requirements</h3>"]
    parts += [_requirement(run, req, figures) for req in run["requirements"]] or ['<p class="muted">No requirement selected.</p>']
    parts += _dispersed(run)
    parts += ["<h3>Traceability</h3>", _traceability(run), "<h3>Run plots</h3>"]
    plots = [_figure(figures[name], name, f"{name}: {caption}") for name, caption in RUN_PLOTS.items() if name in figures]
    parts += plots or ['<p class="muted">No run plot.</p>']
    design = run.get("controller_design")
    parts += ["<h3>Controller design</h3>", f"<pre>{escape(design)}</pre>" if design else '<p class="muted">No controller design.</p>']
    parameters = run.get("parameters") or []
    assumptions = [p for p in parameters if p.get("assumption")]
    headers = ["parameter", "value", "line", "comment"]
    parts.append("<h3>Assumptions</h3>")
    parts.append(_table(headers, _parameter_rows(assumptions, flag=False), attrs=' class="assumptions"') if assumptions
                 else '<p class="muted">No parameter is marked ASSUMPTION.</p>')
    parts.append("<h3>Effective parameters</h3>")
    parts.append('<p class="muted">Every value the run used; "default": not written in the scenario file; "preset": '
                 'from the named hardware preset (adcs.scenario.catalogue), not written in the file.</p>')
    parts.append(_table(["parameter", "value", "line", "assumption", "comment"], _parameter_rows(parameters, flag=True), attrs=' class="parameters"'))
    parts.append("</section>")
    return "\n".join(parts)


def sensitivity_block(doc: dict, png: bytes | None) -> str:
    """A sensitivity analysis (verify.sensitivity): the ranked indices, the share of the variance
    the dispersions explain, the plot."""
    sobol = doc["method"] == "sobol"
    keys = ["S1", "S1_conf", "ST", "ST_conf"] if sobol else ["mu_star", "sigma"]
    rows = [f"<tr><td><code>{escape(p['parameter'])}</code></td>" + "".join(f'<td class="num">{_num(p[k], ".3f")}</td>' for k in keys)
            + "</tr>" for p in doc["parameters"]]
    e = doc["explained_by_dispersions"]
    share = "the value does not vary" if e is None else f"{100 * e:.1f} % of the value's variance; noise {100 * (1 - e):.1f} %"
    name = f"sensitivity_{safe_name(doc['requirement'])}.png"
    return "\n".join([
        f'<h3 id="sensitivity-{escape(safe_name(doc["requirement"]))}">Sensitivity of {escape(doc["requirement"])} ({escape(doc["method"])})</h3>',
        f"<p>{doc['samples']} flights (base sample {doc['base_samples']}, seed {doc['seed']}), ranked by "
        f"{'ST' if sobol else 'mu_star'}. Explained by the dispersions: {escape(share)}.</p>",
        _table(["parameter"] + keys, rows, attrs=' class="parameters"'),
        _figure(png, f"{doc['requirement']} sensitivity", f"{doc['requirement']}: the indices and their intervals ({name})."),
    ])


def sensitivity_report(doc: dict, png: bytes | None, *, scenario: str) -> bytes:
    """A report of one sensitivity analysis: the block of :func:`sensitivity_block` on its own page."""
    title = f"ADCS sensitivity analysis: {doc['requirement']} on {scenario}"
    page = ('<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
            f"<title>{escape(title)}</title>\n<style>{CSS}</style>\n</head>\n<body>\n<h1>{escape(title)}</h1>\n"
            + sensitivity_block(doc, png) + "\n</body>\n</html>\n")
    return page.encode("utf-8")
