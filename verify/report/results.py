"""results.json: the machine-readable record of a verification (keys are kept stable; new keys
are added, never renamed).

{"tool": {"name", "version"}, "platform": {"python", "system", "machine"},
 "runs": [{"name", "scenario", "scenario_sha256", "seed", "spacecraft", "members", "description",
           "requirements": [{"id", "verdict", "value", "limit", "unit", "margin", "comparison",
                             "signal", "note", "text", "margin_normalised", "metric", "statement",
                             "rationale", "source", "requirement_file",
                             "batch": {"members", "passed", "all_pass", "worst_member", "worst_margin"},
                             "members": [{"member", "verdict", "value", "margin", "margin_normalised", "note"}]}],
           "findings": {...} (verify.report.findings),
           "controller_design": text or null,
           "parameters": [{"path", "value", "assumption", "comment", "line", "source" (calibration fragment or null),
                           "preset" (the hardware preset that supplied the value, or null)}],
           "presets": {part's dotted path: the hardware preset it names} (adcs.scenario.catalogue),
           "member": K or null (--member K), "signals_members": [member numbers signals.npz holds],
           "member_parameters": [{"member", "values": {dispersed parameter path: value}}],
           "git": {"commit", "dirty"} of the scenario's repository, or null (verify.provenance),
           "cache": {"hit", "stored_utc" (of a hit)} (verify.result_cache)}],
 "baseline": {"file", "tolerances", "summary", "requirements": [...]} (with --baseline: verify.gates.baseline)}
A campaign's requirement (members > 1) adds "monte_carlo": {"members", "passed", "pass_fraction",
"ci95": [lo, hi], "worst_member", "worst_margin", "percentiles", "unit", "errors", "untested",
"spearman": [{"parameter", "rho", "p_value"}] [, "criterion"]} (verify.campaign.monte_carlo_summary:
"spearman" is each dispersed number's rank correlation with the value, largest |rho| first).
The top-level fields of a requirement are the batch's: its verdict, and the worst member's
value and margin (verify.verdicts.BatchVerdict).
"""

from __future__ import annotations

import json
import math
import platform


def _finite(x):
    return None if x is None or (isinstance(x, float) and not math.isfinite(x)) else x


def finite_tree(x):
    """``x`` with every non-finite float replaced by None (JSON has no NaN)."""
    if isinstance(x, dict):
        return {k: finite_tree(v) for k, v in x.items()}
    if isinstance(x, list):
        return [finite_tree(v) for v in x]
    return _finite(x)


def _requirement(result, selected, member_parameters: list) -> dict:
    from verify.campaign import monte_carlo_summary

    req = selected.requirement
    d = result.to_dict() | {"rationale": req.rationale.strip(), "source": req.source, "requirement_file": str(selected.file)}
    if len(result.members) > 1:
        d["monte_carlo"] = monte_carlo_summary(result, member_parameters)
    return d


def results_document(version: str, runs: list) -> dict:
    """``runs``: the verify.run_record.RunRecord of each run (verify.execute.execute)."""
    return finite_tree({
        "tool": {"name": "adcs-verify", "version": version},
        "platform": {"python": platform.python_version(), "system": platform.platform(), "machine": platform.machine()},
        "runs": [
            {
                "name": r.name,
                "scenario": r.scenario,
                "scenario_sha256": r.scenario_sha256,
                "seed": r.seed,
                "spacecraft": r.spacecraft,
                "members": r.members,
                "description": r.description,
                "requirements": [_requirement(res, sel, r.member_parameters) for res, sel in zip(r.results, r.selected)],
                "findings": r.findings,
                "controller_design": r.controller_design,
                "parameters": r.parameters,
                "presets": r.presets,
                "member": r.member,
                "signals_members": r.signals_members,
                "member_parameters": r.member_parameters,
                "git": r.git,
                "cache": r.cache,
            }
            for r in runs
        ],
    })


def dumps(document: dict) -> str:
    return json.dumps(document, indent=2, sort_keys=False) + "\n"
