"""A requirement naming what the scenario does not produce is bad input (exit 2) before anything
flies: file:line:column: field: message, and nothing written."""

import shutil

import pytest
import yaml

from verify.cli import main

BASE = """requirements:
  - id: X.1
    text: a requirement
    applies_to: [CanX-4&5]
{body}"""

CASES = {
    "unrecorded signal": ("    signal: wheel_temperature\n    metric: max\n    limit: {value: 1, unit: s}\n",
                          "signal: wheel_temperature", "requirements[0].signal", "records no signal 'wheel_temperature'"),
    "unknown body axis": ("    signal: pointing_error_telescope\n    metric: max\n    limit: {value: 1, unit: deg}\n",
                          "signal: pointing_error_telescope", "requirements[0].signal", "no body axis 'telescope'"),
    "component out of range": ("    signal: omega_b\n    component: 3\n    metric: max\n    limit: {value: 1, unit: deg/s}\n",
                               "component: 3", "requirements[0].component", "has 3 components"),
    "unit of another quantity": ("    signal: attitude_error\n    metric: rms\n    limit: {value: 1, unit: rpm}\n",
                                 "limit: {value: 1, unit: rpm}", "requirements[0].limit.unit", "does not measure rms of attitude_error"),
    "time limit on an angle metric's bound": (
        "    signal: attitude_error\n    metric: {type: lock_duration, bound: {value: 1, unit: s}}\n    comparison: \">=\"\n    limit: {value: 1, unit: min}\n",
        "metric: {type: lock_duration", "requirements[0].metric.bound.unit", "does not measure attitude_error"),
    "event the scenario never produces": (
        "    signal: pointing_error_thruster\n    trigger: {upon: thruster_firing}\n    metric: at_events\n    limit: {value: 5, unit: deg}\n",
        "trigger: {upon: thruster_firing}", "requirements[0].trigger.upon", "produces no 'thruster_firing' event"),
    "misspelt event": (
        "    signal: attitude_error\n    scope: {after: {event: target_chnage}}\n    metric: max\n    limit: {value: 5, unit: deg}\n",
        "scope: {after: {event: target_chnage}}", "requirements[0].scope.after.event", "produces no 'target_chnage' event"),
    "sunlit without an orbit": (
        "    signal: attitude_error\n    scope: {while: [sunlit]}\n    metric: max\n    limit: {value: 5, unit: deg}\n",
        "scope: {while: [sunlit]}", "requirements[0].scope.while[0]", "needs an orbit"),
    "observing without observations": (
        "    signal: attitude_error\n    scope: {while: [observing]}\n    metric: max\n    limit: {value: 5, unit: deg}\n",
        "scope: {while: [observing]}", "requirements[0].scope.while[0]", "schedules no observations"),
    "a mode never entered": (
        "    signal: attitude_error\n    scope: {while: [mode_detumble]}\n    metric: max\n    limit: {value: 5, unit: deg}\n",
        "scope: {while: [mode_detumble]}", "requirements[0].scope.while[0]", "never enters 'detumble'"),
    "per orbit without an orbit": (
        "    signal: attitude_error\n    scope: {per_orbit: true}\n    metric: max\n    limit: {value: 5, unit: deg}\n",
        "scope: {per_orbit: true}", "requirements[0].scope.per_orbit", "needs the orbit"),
    "a budget without an orbit": (
        "    signal: attitude_error\n    trigger: {upon: target_change}\n    metric: {type: settling_time, band_fraction: 0.02}\n"
        "    limit: {from: orbit_period, unit: min}\n", "limit: {from: orbit_period", "requirements[0].limit", "needs the orbit"),
    "unknown condition": (
        "    signal: attitude_error\n    scope: {while: [daylight]}\n    metric: max\n    limit: {value: 5, unit: deg}\n",
        "scope: {while: [daylight]}", "requirements[0].scope.while", "unknown condition 'daylight'"),
    "a window until an event the scenario never produces": (
        "    signal: attitude_error\n    trigger: {upon: target_change, until: observation_end}\n    metric: max\n"
        "    limit: {value: 5, unit: deg}\n",
        "trigger: {upon: target_change, until", "requirements[0].trigger.until", "produces no 'observation_end' event"),
    "an any_of none of whose conditions can hold": (
        "    signal: attitude_error\n    scope: {while: [{any_of: [observing, sunlit]}]}\n    metric: max\n"
        "    limit: {value: 5, unit: deg}\n",
        "scope: {while: [{any_of", "requirements[0].scope.while[0].any_of", "no condition of the any_of can hold"),
    "event metric without a trigger": (
        "    signal: attitude_error\n    metric: at_events\n    limit: {value: 5, unit: deg}\n",
        "metric: at_events", "requirements[0].metric.type", "needs a trigger"),
}


@pytest.fixture
def tree(root, tmp_path):
    for sub in ("scenarios", "requirements"):
        shutil.copytree(root / sub, tmp_path / sub)
    return tmp_path


@pytest.mark.parametrize("case", CASES, ids=list(CASES))
def test_a_requirement_the_scenario_cannot_answer_is_refused_before_flying(case, tree, capsys):
    body, at, field, words = CASES[case]
    req_file = tree / "requirements" / "extra.yaml"
    req_file.write_text(BASE.format(body=body))
    scenario = tree / "scenarios" / "canx45_slew90.yaml"
    data = yaml.safe_load(scenario.read_text())
    data["requirements"] = [{"file": "../requirements/extra.yaml"}]
    scenario.write_text(yaml.safe_dump(data, sort_keys=False))
    out = tree / "out"
    assert main([str(scenario), "--out", str(out), "--report", str(tree / "report.html")]) == 2
    err = capsys.readouterr().err
    line = next(i for i, text in enumerate(req_file.read_text().splitlines(), 1) if at in text)
    assert f"{req_file.resolve()}:{line}:" in err and f": {field}: " in err and words in err, err
    assert "flying" not in err and "Traceback" not in err
    assert not out.exists() or not any(out.iterdir())
    assert not (tree / "report.html").exists()
