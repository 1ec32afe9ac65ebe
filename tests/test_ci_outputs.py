"""TAP output and provenance: every result names its tool, platform, parameters and the git
state of the scenario's repository (or null, never a crash)."""

import json
import subprocess

import yaml

from tests.conftest import ac16_limit
from verify.cli import main
from verify.provenance import git_state

SLEW = "canx45_slew90.yaml"


def test_tap_has_one_point_per_requirement_and_only_pass_is_ok(scenario_variant, tmp_path):
    failing = scenario_variant(SLEW, edit_requirements=ac16_limit(20))
    tap = tmp_path / "results.tap"
    assert main([str(failing), "--tap", str(tap)]) == 1
    lines = tap.read_text().splitlines()
    assert lines[:3] == ["TAP version 13", "1..1", "not ok 1 - canx45_slew90 AC.16: FAIL 31 s <= 20 (-11)"]
    block = yaml.safe_load("\n".join(lines[4:lines.index("  ...")]))
    assert block == {"verdict": "fail", "value": 31.0, "limit": 20.0, "unit": "s", "margin": -11.0, "note": ""}


def test_tap_of_a_scenario_selecting_nothing_is_not_ok(scenario_variant, tmp_path):
    path = scenario_variant(SLEW, edit_scenario=lambda s: s.update(requirements=[]))
    tap = tmp_path / "results.tap"
    assert main([str(path), "--tap", str(tap)]) == 1
    assert tap.read_text().splitlines()[1:] == ["1..1", "not ok 1 - canx45_slew90: selects no requirement"]


def test_results_name_the_scenario_commit_and_the_effective_parameters(scenario_variant, tmp_path):
    path = scenario_variant(SLEW)
    out = tmp_path / "out"
    assert main([str(path), "--out", str(out)]) == 0
    run = json.loads((out / "results.json").read_text())["runs"][0]
    assert run["git"] is None  # not in a repository
    assert any(p["path"] == "flight_software.controller.settling_time_s" and p["value"] == 30.0 for p in run["parameters"])

    git = ["git", "-C", str(tmp_path), "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run([*git, "init", "-q"], check=True)
    subprocess.run([*git, "add", "-A"], check=True)
    subprocess.run([*git, "commit", "-qm", "scenarios"], check=True)
    head = subprocess.run([*git, "rev-parse", "HEAD"], check=True, capture_output=True, text=True).stdout.strip()
    git_state.cache_clear()
    assert git_state(path.parent) == {"commit": head, "dirty": False}
    path.write_text(path.read_text() + "\n")
    git_state.cache_clear()
    assert main([str(path), "--out", str(out)]) == 0
    assert json.loads((out / "results.json").read_text())["runs"][0]["git"] == {"commit": head, "dirty": True}


def test_no_git_is_no_provenance_not_a_crash(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))  # no git to be found
    git_state.cache_clear()
    assert git_state(tmp_path) is None
    git_state.cache_clear()


def test_the_example_workflow_runs_the_gate_nightly_and_on_pushes_and_publishes_its_outputs(root):
    workflow = yaml.safe_load((root / "docs" / "ci" / "adcs-verify-nightly.yml").read_text())
    triggers = workflow[True]  # YAML 1.1 reads the key `on` as true
    assert "schedule" in triggers and "push" in triggers
    steps = workflow["jobs"]["gate"]["steps"]
    gate = next(s["run"] for s in steps if "adcs-verify" in s.get("run", "") and "--baseline" in s["run"])
    assert all(option in gate for option in ("--out out", "--report out/report.html", "--tap", "exit 1"))
    upload = next(s for s in steps if s.get("uses", "").startswith("actions/upload-artifact"))
    assert upload["if"] == "always()" and upload["with"]["path"] == "out/" and upload["with"]["if-no-files-found"] == "error"
