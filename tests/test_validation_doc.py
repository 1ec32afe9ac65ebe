"""docs/validation.md's and docs/results.md's figures are the tool's. validation.md: re-fly the BRITE
and CanX-4&5 reference runs (scenarios/reference/brite_source.yaml, canx45_source.yaml as its
4-member campaign) with the CLI and compare each of their rows and prose figures with the doc
(scripts/validation_report.py --check). About 100 s on 2 cores with a warm kernel cache.
results.md: three cheap bundled scenarios (scripts/regenerate_docs.py --check). Slow (fresh
processes of the CLI)."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_validation_doc_matches_the_tools_output_for_the_reference_runs():
    done = subprocess.run([sys.executable, str(ROOT / "scripts" / "validation_report.py"), "--check",
                           "--runs", "brite_source", "canx45_source"], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "matches the tool on" in done.stdout


@pytest.mark.slow
def test_results_doc_matches_the_tools_output_for_a_few_bundled_scenarios():
    """docs/results.md (scripts/regenerate_docs.py): re-fly three bundled scenarios and compare
    their cells of every table, their notes and their figures in the prose with the doc."""
    done = subprocess.run([sys.executable, str(ROOT / "scripts" / "regenerate_docs.py"), "--check",
                           "canx45_slew30", "canx45_slew90", "brite_passive"], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "docs/results.md matches the tool on canx45_slew30, canx45_slew90, brite_passive" in done.stdout
