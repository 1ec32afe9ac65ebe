"""results.json: the machine-readable record of a verification (keys are kept stable).

{"tool": {"name", "version"},
 "runs": [{"scenario", "scenario_sha256", "seed", "spacecraft",
           "requirements": [{"id", "verdict", "value", "limit", "unit", "margin", ...}],
           "findings": {"determination", "target", "slews", "firings"} (verify.report.findings)}]}
"""

from __future__ import annotations

import json
import math


def _finite(x):
    return None if x is None or (isinstance(x, float) and not math.isfinite(x)) else x


def _finite_tree(x):
    """``x`` with every non-finite float replaced by None (JSON has no NaN)."""
    if isinstance(x, dict):
        return {k: _finite_tree(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_finite_tree(v) for v in x]
    return _finite(x)


def results_document(version: str, runs: list[dict]) -> dict:
    """``runs``: dicts with scenario, scenario_sha256, seed, spacecraft and verdicts (Verdict)."""
    return {
        "tool": {"name": "adcs-verify", "version": version},
        "runs": [
            {
                "scenario": r["scenario"],
                "scenario_sha256": r["scenario_sha256"],
                "seed": r["seed"],
                "spacecraft": r["spacecraft"],
                "requirements": [
                    {k: _finite(v) for k, v in verdict.to_dict().items()} for verdict in r["verdicts"]
                ],
                "findings": _finite_tree(r.get("findings", {})),
            }
            for r in runs
        ],
    }


def dumps(document: dict) -> str:
    return json.dumps(document, indent=2, sort_keys=False) + "\n"
