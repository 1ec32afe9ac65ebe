"""The bad-input contract on the newer surfaces (requirement selection, flight-software
sections, the requirement language's units, campaign options, baselines): exit 2 before
anything flies, one ``file:line:col: field: message`` line per problem (a usage line for an
option), and nothing written, not even the --out directory."""

import pytest

import verify.distributed
import verify.execute
from verify.cli import main

SLEW, MC = "canx45_slew90.yaml", "canx45_ato_monte_carlo.yaml"


@pytest.fixture
def no_flight(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("flew")

    monkeypatch.setattr(verify.execute, "run_scenario", refuse)


def _refused(path, capsys, *options, out=None):
    """Run the CLI on ``path``; assert exit 2, no traceback, no --out left; the stderr lines."""
    out = out or path.parent / "out"
    try:
        code = main([str(path), "--out", str(out), *options])
    except SystemExit as usage:  # argparse's usage errors
        code = usage.code
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err, err
    assert not out.exists(), "exit 2 wrote the --out directory"
    return [line for line in err.splitlines() if line.strip()]


def _line_of(path, text):
    return next(n for n, line in enumerate(path.read_text().splitlines(), 1) if text in line)


def test_a_requirement_selected_twice_is_refused_at_the_second_selection(scenario_variant, capsys, no_flight):
    def twice(s):
        s["requirements"].append({"file": "../requirements/canx45.yaml", "ids": ["AC.16"]})

    path = scenario_variant(SLEW, edit_scenario=twice)
    (line,) = _refused(path, capsys)
    assert f"{path}:" in line and "requirements[1].ids[0]: requirement AC.16 is already selected by requirements[0]" in line


def test_a_whole_file_that_repeats_a_selected_requirement_is_refused_at_its_file(scenario_variant, capsys, no_flight):
    def whole_file_too(s):
        s["requirements"].append({"file": "../requirements/canx45.yaml"})

    path = scenario_variant(SLEW, edit_scenario=whole_file_too)
    (line,) = _refused(path, capsys)
    assert "requirements[1].file: requirement AC.16 is already selected" in line


def test_a_noise_condition_on_a_sensor_that_is_not_fitted_is_refused(scenario_variant, capsys, no_flight):
    def condition(s):
        s["flight_software"]["estimator"]["noise_conditions"] = [{"sensors_off": ["star_tracker"]}]

    path = scenario_variant("canx45_ato.yaml", edit_scenario=condition)
    (line,) = _refused(path, capsys)
    assert "flight_software.estimator.noise_conditions[0].sensors_off[0]: 'star_tracker' is not fitted" in line
    assert f"{path}:{_line_of(path, 'star_tracker')}:" in line


def test_a_delay_after_an_event_must_be_a_time(scenario_variant, capsys, no_flight):
    def delay_in_degrees(reqs):
        ac07 = next(r for r in reqs["requirements"] if r["id"] == "AC.07")
        ac07["scope"] = {"after": {"event": "mode_active", "delay": {"value": 5, "unit": "deg"}}}

    path = scenario_variant("canx45_ato.yaml", edit_requirements=delay_in_degrees)
    lines = _refused(path, capsys)
    assert any("scope.after.delay.unit: expected a time unit (s, min), got 'deg'" in line for line in lines), lines


def test_an_unreachable_scheduler_is_bad_input_naming_the_address(root, capsys, monkeypatch, tmp_path):
    monkeypatch.setattr(verify.distributed, "CONNECT_TIMEOUT_S", 1.0)
    scenario = root / "scenarios" / MC
    out = tmp_path / "out"
    (line,) = _refused(scenario, capsys, "--monte-carlo", "2", "--scheduler", "tcp://127.0.0.1:1", out=out)
    assert line.startswith("adcs-verify: error: --scheduler tcp://127.0.0.1:1: no Dask scheduler answered within 1 s"), line


@pytest.mark.parametrize("address", ["nonsense", "  "])
def test_a_scheduler_address_that_is_no_address_is_bad_input(root, capsys, tmp_path, address):
    lines = _refused(root / "scenarios" / MC, capsys, "--monte-carlo", "2", "--scheduler", address, out=tmp_path / "out")
    assert lines[-1].startswith("adcs-verify: error: --scheduler") and "tcp://host:port" in lines[-1], lines


def test_a_refused_gate_leaves_no_out_directory(root, capsys, tmp_path, no_flight):
    out = tmp_path / "deep" / "out"
    _refused(root / "scenarios" / SLEW, capsys, "--baseline", str(tmp_path / "absent.json"), out=out)
    assert not (tmp_path / "deep").exists()
