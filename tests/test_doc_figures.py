"""The docs' prose figures (scripts/doc_figures.py): a placeholder is filled from a run's
results.json, and a document whose figure is stale is found, at that figure."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))

from doc_figures import FigureError, check, render  # noqa: E402

RUNS = {
    "slew": {"name": "slew", "requirements": [
        {"id": "A", "verdict": "pass", "value": 31.0, "limit": 50.0, "margin": 19.0},
        {"id": "B", "verdict": "fail", "value": 2.5, "limit": 1.0, "margin": -1.5,
         "members": [{"value": 2.5}, {"value": 0.75}], "batch": {"passed": 1, "members": 2}},
    ], "findings": {"slews": [{"settling_time_s": 410.0}, {"settling_time_s": 582.0}]}},
}


def test_placeholders_give_values_ranges_counts_verdicts_and_findings():
    text = ("{{slew A}} s; {{slew A,B range .2f}}; {{slew B passed}}; {{slew B verdict}}; {{slew B margin .1f}}; "
            "{{slew findings.slews.settling_time_s range .0f}}")
    assert render(text, RUNS) == "31 s; 0.75-31.00; 1/2; FAIL; -1.5; 410-582"


@pytest.mark.parametrize("body, words", [("slew C", "no requirement 'C'"), ("other A", "no run 'other'"),
                                         ("slew A median", "unknown kind"), ("slew findings.slews.x", "'x' missing")])
def test_a_placeholder_naming_nothing_the_runs_have_is_refused(body, words):
    with pytest.raises(FigureError, match=words):
        render("{{" + body + "}}", RUNS)


def test_a_stale_figure_is_found_and_a_run_not_flown_matches_any_text():
    template = "AC held {{slew A}} s, and {{other X}} elsewhere.\n"
    assert check(template, RUNS, "head\nAC held 31 s, and 7.5 deg elsewhere.\ntail", "doc") == []
    problems = check(template, RUNS, "AC held 35 s, and 7.5 deg elsewhere.\n", "doc")
    assert problems and "{{slew A}}" in problems[0] and "'31'" in problems[0]
    assert check(template, RUNS, "AC kept 31 s, and 7.5 deg elsewhere.\n", "doc")  # the prose itself changed
