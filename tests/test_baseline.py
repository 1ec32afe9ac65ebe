"""The baseline gate (--baseline): bad baselines are bad input before anything flies; a margin
that shrinks beyond its tolerance fails the gate although the requirement passes."""

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

import verify.execute
from verify.cli import main

SLEW = "canx45_slew90.yaml"
ROOT = Path(__file__).resolve().parents[1]


def slower_design(s):
    """A PD designed for 31.7 s instead of 30 s: AC.16's margin shrinks from 19 s to 14 s (26 %)."""
    s["flight_software"]["controller"]["settling_time_s"] = 31.7


def thruster_settling_time_s(tmp_path: Path, design_settling_s: float) -> float:
    """AC.16's value computed here from the flown signals, not read from the tool's verdict: the
    2 % settling time of pointing_error_thruster after the 90 deg slew commanded at 10 s (the
    first sample from which |error| <= 0.02 x 90 deg holds to the end of the 150 s window),
    minus 10 s."""
    import numpy as np
    import yaml

    from adcs.fly.run import load_scenario, run_scenario

    data = yaml.safe_load((ROOT / "scenarios" / SLEW).read_text())
    data["flight_software"]["controller"]["settling_time_s"] = design_settling_s
    data["requirements"] = []
    path = tmp_path / f"slew_{design_settling_s}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    _, signals = run_scenario(load_scenario(path), path)
    t, error_deg = signals.t_s, np.rad2deg(signals["pointing_error_thruster"][0])
    window = (t >= 10.0) & (t <= 160.0)
    outside = np.nonzero(window & (error_deg > 0.02 * 90.0))[0]
    return float(t[outside[-1] + 1] - 10.0)


@pytest.fixture(scope="module")
def settling(tmp_path_factory):
    """AC.16's value for the bundled 30 s design and for slower_design's 31.7 s (the gate's
    inputs: baseline 31 s, regressed 36 s when last measured)."""
    tmp = tmp_path_factory.mktemp("settling")
    return {"nominal": thruster_settling_time_s(tmp, 30.0), "slower": thruster_settling_time_s(tmp, 31.7)}


@pytest.fixture(scope="module")
def baseline(tmp_path_factory):
    path = tmp_path_factory.mktemp("baseline") / "baseline.json"
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ADCS_VERIFY_RESULT_CACHE", "off")
        assert main([str(ROOT / "scenarios" / SLEW), "--baseline", str(path), "--update-baseline"]) == 0
    return path


@pytest.fixture
def no_flight(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("flew")

    monkeypatch.setattr(verify.execute, "run_scenario", refuse)


def test_update_baseline_writes_the_margins_deliberately(baseline, settling):
    """The baseline holds the run's value, limit and margin = limit - value (50 s - settling)."""
    document = json.loads(baseline.read_text())
    assert document["format"] == "adcs-verify baseline 1"
    (run,) = document["runs"]
    assert run["name"] == "canx45_slew90" and run["spacecraft"] == "CanX-4&5" and run["members"] == 1
    value = settling["nominal"]
    assert run["requirements"] == [{"id": "AC.16", "verdict": "pass", "value": value, "limit": 50.0, "unit": "s",
                                    "margin": 50.0 - value}]
    # regression baseline (the figure docs/design.md and the scenario file quote); regenerate:
    # adcs-verify scenarios/canx45_slew90.yaml  (AC.16's value)
    assert value == 31.0


def test_missing_baseline_is_bad_input_before_anything_flies(root, tmp_path, capsys, no_flight):
    out = tmp_path / "out"
    assert main([str(root / "scenarios" / SLEW), "--baseline", str(tmp_path / "none.json"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"{tmp_path / 'none.json'}: no such baseline; fly with --update-baseline" in err and "Traceback" not in err
    assert not out.exists()  # exit 2 writes nothing, not even the --out directory


@pytest.mark.parametrize("text, message", [
    ('{"runs": [\n  {"name": "canx45_slew90",}]}', ":2:28: <syntax>: Expecting property name"),
    ('{"runs": [{"name": "canx45_slew90", "spacecraft": "CanX-4&5"}]}', ":1:11: runs[0].requirements: missing required field"),
    ('{"runs": [\n  {"name": "canx45_slew90", "spacecraft": "CanX-4&5",\n   "requirements": [{"id": 7, "verdict": "pass", "value": 1, "margin": 1}]}]}',
     ":3:28: runs[0].requirements[0].id: expected a string"),
    ('{"format": "something else", "runs": []}', ":1:12: format: 'something else' is not 'adcs-verify baseline 1'"),
    ('[]', ":1:1: <document>: expected a mapping"),
])
def test_malformed_baseline_is_bad_input(root, tmp_path, capsys, no_flight, text, message):
    bad = tmp_path / "baseline.json"
    bad.write_text(text)
    assert main([str(root / "scenarios" / SLEW), "--baseline", str(bad)]) == 2
    err = capsys.readouterr().err
    assert f"adcs-verify: error: {bad}{message}" in err and len(err.strip().splitlines()) == 1


def test_baseline_of_other_scenarios_is_bad_input(root, baseline, tmp_path, capsys, no_flight):
    document = json.loads(baseline.read_text())
    document["runs"][0]["name"] = "brite_observe"
    other = tmp_path / "other.json"
    other.write_text(json.dumps(document))
    assert main([str(root / "scenarios" / SLEW), "--baseline", str(other)]) == 2
    assert "has no run 'canx45_slew90' (it has 'brite_observe'): a baseline of other scenarios" in capsys.readouterr().err

    document["runs"][0] |= {"name": "canx45_slew90", "spacecraft": "BRITE-Toronto"}
    other.write_text(json.dumps(document))
    assert main([str(root / "scenarios" / SLEW), "--baseline", str(other)]) == 2
    assert "is of spacecraft 'BRITE-Toronto', this scenario flies 'CanX-4&5'" in capsys.readouterr().err

    document["runs"][0] |= {"spacecraft": "CanX-4&5"}
    other.write_text(json.dumps(document))
    assert main([str(root / "scenarios" / SLEW), "--baseline", str(other), "--members", "2"]) == 2
    assert "was flown with 1 members, this run flies 2" in capsys.readouterr().err


def test_update_baseline_needs_the_file_and_tolerances_need_a_comparison(root, tmp_path, capsys, no_flight):
    assert main([str(root / "scenarios" / SLEW), "--update-baseline"]) == 2
    assert "--update-baseline: needs --baseline FILE.json" in capsys.readouterr().err
    tolerances = tmp_path / "tol.yaml"
    tolerances.write_text("requirements: {default: {rel: 0.1}}\n")
    assert main([str(root / "scenarios" / SLEW), "--tolerances", str(tolerances)]) == 2
    assert "only used when comparing with --baseline" in capsys.readouterr().err


def test_malformed_tolerances_are_bad_input_with_file_line_and_field(root, baseline, tmp_path, capsys, no_flight):
    tolerances = tmp_path / "tol.yaml"
    tolerances.write_text("requirements:\n  AC.16: {abs: -1}\n")
    assert main([str(root / "scenarios" / SLEW), "--baseline", str(baseline), "--tolerances", str(tolerances)]) == 2
    assert f"{tolerances}:2:" in capsys.readouterr().err


def test_a_planted_regression_fails_the_gate_though_the_requirement_passes(scenario_variant, baseline, settling, tmp_path,
                                                                          capsys):
    """The slower design's margin 50 - v1 shrinks from 50 - v0 by v1 - v0, beyond the default
    allowance of 5 % of the baseline margin: regressed, exit 1, while AC.16 itself passes."""
    v0, v1 = settling["nominal"], settling["slower"]
    m0, m1 = 50.0 - v0, 50.0 - v1
    assert 0.05 * m0 < m0 - m1 < m0  # the planted change is a regression the gate must see
    path = scenario_variant(SLEW, edit_scenario=slower_design)
    out = tmp_path / "out"
    assert main([str(path), "--baseline", str(baseline), "--out", str(out), "--tap", str(tmp_path / "r.tap")]) == 1
    captured = capsys.readouterr()
    assert f"PASS {v1:g} s <= 50 (+{m1:g})" in captured.out
    assert "baseline" in captured.out and f"regressed  +{m0:g} -> +{m1:g} s" in captured.out
    assert (f"canx45_slew90 AC.16 regressed: margin +{m0:g} -> +{m1:g} s (shrank {m0 - m1:g}, allowed {0.05 * m0:g})"
            in captured.err)
    results = json.loads((out / "results.json").read_text())
    assert results["runs"][0]["requirements"][0]["verdict"] == "pass"
    gate = results["baseline"]
    assert gate["summary"]["regressed"] == 1 and gate["file"] == str(baseline)
    assert gate["requirements"][0] | {"allowed_shrink": None} == {
        "run": "canx45_slew90", "id": "AC.16", "status": "regressed", "unit": "s", "value": v1, "baseline_value": v0,
        "margin": m1, "baseline_margin": m0, "allowed_shrink": None}
    assert gate["requirements"][0]["allowed_shrink"] == pytest.approx(0.05 * m0)
    failure = ET.parse(out / "junit.xml").getroot().find("testsuite/testcase/failure")
    assert failure is not None and failure.get("type") == "regressed"
    assert "| canx45_slew90 | AC.16 | regressed |" in (out / "results.md").read_text()
    assert "not ok 1 - canx45_slew90 AC.16: PASS" in (tmp_path / "r.tap").read_text()


def test_the_same_change_within_its_tolerance_passes(scenario_variant, baseline, tmp_path, capsys):
    path = scenario_variant(SLEW, edit_scenario=slower_design)
    tolerances = tmp_path / "tol.yaml"
    tolerances.write_text("requirements:\n  default: {rel: 0.01}\n  AC.16: {abs: 1.0, rel: 0.25}   # s; 1 + 0.25 * 19 = 5.75 s\n")
    out = tmp_path / "out"
    assert main([str(path), "--baseline", str(baseline), "--tolerances", str(tolerances), "--out", str(out)]) == 0
    change = json.loads((out / "results.json").read_text())["baseline"]["requirements"][0]
    assert change["status"] == "unchanged" and change["allowed_shrink"] == pytest.approx(5.75)
    assert "regressed" not in capsys.readouterr().err


def test_improvements_and_new_and_removed_requirements_are_listed(root, baseline, tmp_path, capsys):
    document = json.loads(baseline.read_text())
    ac16 = document["runs"][0]["requirements"][0]
    document["runs"][0]["requirements"] = [ac16 | {"margin": 10.0, "value": 40.0}, ac16 | {"id": "AC.99"}]
    older = tmp_path / "older.json"
    older.write_text(json.dumps(document))
    assert main([str(root / "scenarios" / SLEW), "--baseline", str(older)]) == 0
    out = capsys.readouterr().out
    assert "0 regressed, 1 improved, 0 unchanged, 0 new, 1 removed" in out
    assert "AC.16        improved  +10 -> +19 s" in out and "AC.99        removed   +19 -> - s" in out


def test_a_previous_results_json_is_a_baseline(root, tmp_path, capsys):
    out = tmp_path / "out"
    assert main([str(root / "scenarios" / SLEW), "--out", str(out)]) == 0
    assert main([str(root / "scenarios" / SLEW), "--baseline", str(out / "results.json")]) == 0
    assert "0 regressed, 0 improved, 1 unchanged, 0 new, 0 removed" in capsys.readouterr().out
