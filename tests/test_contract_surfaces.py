"""The bad-input contract on the newer surfaces (requirement selection, flight-software
sections, the requirement language's units, campaign options, baselines): exit 2 before
anything flies, one ``file:line:col: field: message`` line per problem (a usage line for an
option), and nothing written, not even the --out directory."""

import copy
import json
import math
import re
from pathlib import Path

import pytest
import yaml

import verify.distributed
import verify.execute
from verify.cli import main

ROOT = Path(__file__).resolve().parents[1]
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


def _estimator(**changes):
    def edit(s):
        s["flight_software"]["estimator"].update(changes)
    return edit


@pytest.mark.parametrize("edit, field, message", [
    (_estimator(cascade_order=[]), "cascade_order", "is empty"),
    (_estimator(cascade_order=["gyro"]), "cascade_order", "lacks 'magnetometer', 'sun_sensors', fitted"),
    (_estimator(update="monolithic", cascade_order=["gyro", "magnetometer", "sun_sensors"]), "cascade_order",
     "does not apply to update: monolithic"),
    (_estimator(noise_conditions=[{"sensors_off": ["sun_sensors", "sun_sensors"]}]), "noise_conditions[0].sensors_off[1]",
     "listed twice"),
    (_estimator(inertia_kg_m2=[[0.04, 0, 0], [0, -0.04, 0], [0, 0, 0.04]]), "inertia_kg_m2", "must be positive definite"),
    (_estimator(gyro_power_cycle_s=0.5), "gyro_power_cycle_s", "shorter than the control period"),
])
def test_an_estimator_section_that_cannot_mean_what_it_says_is_refused(scenario_variant, capsys, no_flight, edit, field, message):
    path = scenario_variant("canx45_ato.yaml", edit_scenario=edit)
    (line,) = _refused(path, capsys)
    assert f"flight_software.estimator.{field}: " in line and message in line, line


def _requirement(rid, **changes):
    def edit(reqs):
        next(r for r in reqs["requirements"] if r["id"] == rid).update(changes)
    return edit


@pytest.mark.parametrize("edit, field, message", [
    (_requirement("AC.07", metric={"type": "lock_duration", "bound": {"value": -0.5, "unit": "deg"}}, comparison=">=",
                  limit={"value": 1, "unit": "min"}), "metric.bound.value", "a bound on |signal| cannot be negative"),
    (_requirement("AC.07", metric={"type": "fraction_within", "bound": {"value": -1, "unit": "deg"}}, comparison=">=",
                  limit={"value": 90, "unit": "%"}), "metric.bound.value", "cannot be negative"),
    (_requirement("AC.16", metric={"type": "settling_time", "band": {"value": 0, "unit": "deg"}}), "metric.band.value",
     "a settling band must be positive"),
    (_requirement("AC.17", id="AC.07"), "requirements[3].id", "requirement id 'AC.07' appears twice (first as requirements[0])"),
])
def test_a_requirement_construct_that_cannot_hold_is_refused_at_its_entry(scenario_variant, capsys, no_flight, edit, field, message):
    path = scenario_variant("canx45_ato.yaml", edit_requirements=edit)
    lines = _refused(path, capsys)
    assert any("canx45.yaml:" in line and f"{field}: " in line and message in line for line in lines), lines


@pytest.mark.parametrize("edit, field, message", [
    (_estimator(noise_conditions=[{"sensors_off": ["sun_sensors"]}, {"sensors_off": ["sun_sensors", "magnetometer"]}]),
     "noise_conditions[1].sensors_off", "can never apply: noise_conditions[0]"),
    (_estimator(noise_conditions=[{"sensors_off": ["sun_sensors"], "measurement_sigma": {"star_tracker_arcsec": 5}}]),
     "noise_conditions[0].measurement_sigma.star_tracker_arcsec", "'star_tracker' is not fitted"),
    (lambda s: s["flight_software"].__setitem__("modes", [{"time_s": 100, "mode": "active"}, {"time_s": 50, "mode": "passive"}]),
     "flight_software.modes[1].time_s", "is not after the previous row's 100"),
    (lambda s: s["flight_software"]["target_law"]["generator"].update(shift_min_deg=30, shift_max_deg=10),
     "generator.shift_min_deg", "must be below shift_max_deg=10"),
    (lambda s: s["flight_software"]["target_law"]["generator"].update(adjustment_times_s=[55, 62, 64]),
     "generator.adjustment_times_s", "must come before the firing"),
])
def test_a_flight_software_entry_that_cannot_apply_is_refused_at_that_entry(scenario_variant, capsys, no_flight, edit, field, message):
    path = scenario_variant("canx45_ato.yaml", edit_scenario=edit)
    (line,) = _refused(path, capsys)
    assert f"{field}: " in line and message in line, line


@pytest.mark.parametrize("setting", [{"gyro_power_cycle_s": 3000}, {"estimate_gyro_bias": True}])
def test_a_gyro_setting_on_a_spacecraft_without_a_gyro_is_refused(root, tmp_path, capsys, no_flight, setting):
    data = yaml.safe_load((root / "scenarios" / "brite_observe.yaml").read_text())
    data["flight_software"]["estimator"].update(setting)
    data["requirements"] = [{"file": str(root / "requirements" / "brite.yaml")}]
    path = tmp_path / "brite.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    (line,) = _refused(path, capsys)
    assert f"flight_software.estimator.{next(iter(setting))}: 'gyro' is not fitted" in line, line


def test_a_disturbance_parameter_is_refused_as_shared_by_the_batch(root, tmp_path, capsys, no_flight):
    data = yaml.safe_load((root / "scenarios" / MC).read_text())
    data["dispersions"] = [{"parameter": "environment.disturbances.aero.drag_coefficient", "distribution": "normal", "sigma": 0.1}]
    data["requirements"] = [{"file": str(root / "requirements" / "canx45.yaml"), "ids": ["AC.07"]}]
    path = tmp_path / "cd.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    (line,) = _refused(path, capsys, "--monte-carlo", "2")
    assert "dispersions[0].parameter: environment.disturbances.aero.drag_coefficient changes disturbances" in line, line


def test_a_streamed_run_refused_for_a_campaign_is_reported_at_its_stream_entry(root, capsys, tmp_path):
    path = root / "scenarios" / "long" / "brite_100day.yaml"
    lines = _refused(path, capsys, "--monte-carlo", "2", out=tmp_path / "out")
    line = _line_of(path, "stream:")
    assert any(f"{path}:{line}:" in x and "simulation.stream: a streamed run flies one member" in x for x in lines), lines


@pytest.fixture(scope="module")
def slew_baseline(tmp_path_factory):
    path = tmp_path_factory.mktemp("bl") / "baseline.json"
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ADCS_VERIFY_RESULT_CACHE", "off")
        assert main([str(ROOT / "scenarios" / SLEW), "--baseline", str(path), "--update-baseline"]) == 0
    return json.loads(path.read_text())


@pytest.mark.parametrize("edit, field, message", [
    (lambda d: d["runs"][0]["requirements"][0].__setitem__("margin", math.nan), "runs[0].requirements[0].margin", "expected a finite number"),
    (lambda d: d["runs"][0]["requirements"][0].__setitem__("verdict", "awesome"), "runs[0].requirements[0].verdict", "expected one of"),
    (lambda d: d["runs"].append(copy.deepcopy(d["runs"][0])), "runs[1].name", "appears twice"),
    (lambda d: d["runs"][0].__setitem__("name", "other"), "runs", "has no run 'canx45_slew90' (it has 'other')"),
    (lambda d: d["runs"][0].__setitem__("members", 3), "runs[0].members", "was flown with 3 members"),
])
def test_a_baseline_that_cannot_be_compared_with_is_refused_at_its_line(root, tmp_path, capsys, no_flight, slew_baseline, edit,
                                                                         field, message):
    document = copy.deepcopy(slew_baseline)
    edit(document)
    bad = tmp_path / "baseline.json"
    bad.write_text(json.dumps(document, indent=1))  # NaN is written as the JSON extension token NaN
    (line,) = _refused(root / "scenarios" / SLEW, capsys, "--baseline", str(bad), out=tmp_path / "out")
    assert re.match(rf"adcs-verify: error: {re.escape(str(bad))}:\d+:\d+: {re.escape(field)}: .*{re.escape(message)}", line), line


def test_compare_with_an_empty_signal_list_says_so(root, tmp_path, capsys):
    from verify.gates.compare import main as compare_main

    signals = tmp_path / "a.csv"
    signals.write_text("t_s,omega_b_x\n0,0\n1,0\n")
    assert compare_main([str(signals), str(signals), "--signals", " , "]) == 2
    assert "--signals ' , ': names no signal; expected signal names separated by commas" in capsys.readouterr().err
