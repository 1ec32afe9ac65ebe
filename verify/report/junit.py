"""junit.xml: one testcase per requirement per scenario, for CI dashboards.

fail -> <failure>, error -> <error>, untested -> <skipped> (and still counted as not passing
by the CLI's exit code); the message carries value, limit and margin. A requirement that
regressed against the baseline (--baseline) is a <failure type="regressed"> even if it passes.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

from verify.report.matrix import describe


def junit_document(runs: list, regressed: dict[tuple[str, str], str] | None = None) -> bytes:
    """``regressed``: {(run name, requirement id): why} (verify.gates)."""
    regressed = regressed or {}
    suites = ET.Element("testsuites", name="adcs-verify")
    for run in runs:
        verdicts = [r.aggregate() for r in run.results]
        suite = ET.SubElement(
            suites,
            "testsuite",
            name=run.scenario,
            tests=str(len(verdicts)),
            failures=str(sum(v.verdict == "fail" or (v.passed and (run.name, v.id) in regressed) for v in verdicts)),
            errors=str(sum(v.verdict == "error" for v in verdicts)),
            skipped=str(sum(v.verdict == "untested" for v in verdicts)),
        )
        for v in verdicts:
            case = ET.SubElement(suite, "testcase", classname=run.scenario, name=f"{v.id}: {v.text}")
            tag = {"fail": "failure", "error": "error", "untested": "skipped"}.get(v.verdict)
            why = regressed.get((run.name, v.id))
            if why and v.passed:
                ET.SubElement(case, "failure", message=why, type="regressed").text = f"{why}; {describe(v)}"
            elif tag:
                ET.SubElement(case, tag, message=describe(v), type=v.verdict).text = v.note or describe(v)
            else:
                ET.SubElement(case, "system-out").text = describe(v)
    ET.indent(suites)
    return ET.tostring(suites, encoding="utf-8", xml_declaration=True)
