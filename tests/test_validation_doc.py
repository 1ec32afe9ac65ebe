"""docs/validation.md's figures are the tool's: re-fly the BRITE and CanX-4&5 reference runs
(scenarios/reference/brite_source.yaml, canx45_source.yaml as its 4-member campaign) with the CLI
and compare each of their rows with the doc (scripts/validation_report.py --check). About 100 s
on 2 cores with a warm kernel cache; slow (fresh processes of the CLI)."""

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
