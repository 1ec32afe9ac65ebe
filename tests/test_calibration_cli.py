"""adcs-verify calibrate: the product contract (exit codes, file:line:column of a bad row,
nothing written on failure) and a scenario taking in the fragment it writes."""

import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from adcs.core.loader import ConfigError
from adcs.fly.run import load_scenario
from adcs.scenario.calibration_files import Fragment
from verify.cli import main
from verify.report.parameters import effective_parameters

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples" / "calibration"
TRUTH = yaml.safe_load((EXAMPLES / "truth.yaml").read_text())


def run(capsys, *argv):
    code = main(["calibrate", *map(str, argv)])
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return code, out, err


@pytest.mark.parametrize("kind, data, key, truth, tolerance", [
    ("magnetometer", "magnetometer_rig.csv", "believed_misalignment_deg", TRUTH["magnetometer"]["misalignment_deg"], 0.1),
    ("magnetometer", "magnetometer_orbit.csv", "believed_gain_counts_per_ut", TRUTH["magnetometer"]["gain_counts_per_ut"], 0.05),
    ("sun-sensor", "sun_sensor_sweep.csv", "believed_origin_offset_px", TRUTH["sun_sensor_fine"]["origin_offset_px"], 0.1),
    ("sun-sensor", "sun_sensor_sweep.csv", "believed_gap_mm", TRUTH["sun_sensor_fine"]["gap_mm"], 0.005),
    ("gyro", "gyro_static.csv", "noise_std_deg_s", TRUTH["gyro"]["noise_std_deg_s"], 2e-4),
    ("gyro-scale", "gyro_rate_table.csv", "scale_factor_error", TRUTH["gyro"]["scale_factor_error"], 3e-4),
    ("wheel", "wheel_coast_down.csv", "viscous_damping_n_m_s", TRUTH["wheel"]["viscous_damping_n_m_s"], 1e-9),
])
def test_each_bundled_example_calibrates_to_its_truth(capsys, tmp_path, kind, data, key, truth, tolerance):
    out = tmp_path / "fragment.yaml"
    code, text, _ = run(capsys, kind, EXAMPLES / data, "--out", out, "--report", tmp_path / "report")
    assert code == 0
    fragment = Fragment.model_validate(yaml.safe_load(out.read_text()))
    assert np.allclose(fragment.values[key], truth, atol=tolerance, rtol=0)
    assert key in fragment.uncertainty_1sigma and fragment.covariance is not None
    assert (tmp_path / "report" / "summary.md").is_file() and list((tmp_path / "report").glob("*.png"))


def test_the_life_test_warning_is_exit_1_and_still_reports(capsys, tmp_path):
    code, text, _ = run(capsys, "wheel-health", EXAMPLES / "wheel_life_test.csv", "--report", tmp_path)
    assert code == 1 and "test 10:" in text and "test 9:" not in text
    assert (tmp_path / "summary.md").is_file()


def test_bearing_life_prints_the_allowed_preload(capsys):
    code, text, _ = run(capsys, "bearing-life", "--target-life-h", 26280)
    assert code == 0 and "allowed_preload_n: 2.63637" in text


def write_csv(tmp_path, text: str) -> Path:
    path = tmp_path / "data.csv"
    path.write_text(text)
    return path


@pytest.mark.parametrize("text, where, message", [
    ("counts_x,counts_y,counts_z,field_ut\n" + "1,2,3,40\n" * 5 + "1,2,x3,40\n" + "1,2,3,40\n" * 8,
     ":7:5: counts_z:", "expected a finite number, got 'x3'"),
    ("counts_x,counts_y,counts_z,field_ut\n" + "1,2,3,40\n" * 4 + "1,2,3\n", ":6:5: counts_z:", "expected 4 cells"),
    ("counts_x,counts_y,counts_z,field_ut\n" + "1,2,3,40\n" * 4 + "1,2,3,40,7\n", ":6:10: <row>:", "got 5"),
    ("counts_x,counts_y,counts_z,field_ut\n" + "1,2,3,40\n" * 3, ":5:1: <rows>:", "3 rows of data; the fit needs at least 6"),
    ("counts_x,counts_y,counts_z,field_ut\n" + "1,2,3,40\n" * 8, ":10:1: <rows>:", "8 rows of data; the many-point fit needs at least 12"),
    ("counts_x,counts_y,countz,field_ut\n1,2,3,40\n", ":1:19: countz:", "unknown column 'countz'"),
    ("counts_x,counts_y,counts_z\n1,2,3\n", ":1:1: <header>:", "missing columns"),
    ("", ":1:1: <header>:", "empty"),
    ("counts_x,counts_y,counts_z,field_ut\n" + "1,2,3,40\n" * 5 + "1,2,nan,40\n" + "1,2,3,40\n" * 8,
     ":7:5: counts_z:", "got 'nan'"),
])
def test_a_malformed_or_short_csv_is_exit_2_at_file_line_column(capsys, tmp_path, text, where, message):
    path = write_csv(tmp_path, text)
    out = tmp_path / "fragment.yaml"
    code, _, err = run(capsys, "magnetometer", path, "--out", out)
    assert code == 2
    assert f"adcs-verify: error: {path}{where}" in err and message in err, err
    assert len(err.strip().splitlines()) == 1 and not out.exists()


def test_a_missing_data_file_and_usage_errors_are_exit_2(capsys, tmp_path):
    code, _, err = run(capsys, "gyro", tmp_path / "absent.csv")
    assert code == 2 and "absent.csv: no such file" in err
    assert run(capsys, "gyro")[0] == 2  # no data
    assert run(capsys, "bearing-life")[0] == 2  # neither --preload-n nor --target-life-h
    with pytest.raises(SystemExit) as exc:
        main(["calibrate", "thermometer", "x.csv"])
    assert exc.value.code == 2


def test_a_fit_that_does_not_converge_says_so_and_writes_nothing(capsys, tmp_path):
    """Readings all along one direction cannot observe three gains: the normal matrix is singular."""
    rows = "".join(f"{400 + k % 3},{k % 2},{-(k % 2)},20.0\n" for k in range(40))
    path = write_csv(tmp_path, "counts_x,counts_y,counts_z,field_ut\n" + rows)
    out, report = tmp_path / "fragment.yaml", tmp_path / "report"
    out.write_text("earlier: kept\n")
    code, _, err = run(capsys, "magnetometer", path, "--out", out, "--report", report)
    assert code == 1 and "did not converge" in err and "nothing written" in err
    assert out.read_text() == "earlier: kept\n" and not report.exists()


# --------------------------------------------------------------------------- a scenario takes the fragment in


def scenario_with(tmp_path, sensors: dict) -> Path:
    scenario = yaml.safe_load((ROOT / "scenarios" / "canx45_disturbed_orbit.yaml").read_text())
    scenario["spacecraft"]["sensors"] = sensors
    scenario["requirements"] = []
    path = tmp_path / "scenarios" / "calibrated.yaml"
    path.parent.mkdir(exist_ok=True)
    path.write_text(yaml.safe_dump(scenario, sort_keys=False))
    return path


def test_a_scenario_takes_in_the_fragment_and_its_report_names_the_file(capsys, tmp_path):
    fragment = tmp_path / "scenarios" / "cal" / "mag.yaml"
    fragment.parent.mkdir(parents=True)
    assert run(capsys, "magnetometer", EXAMPLES / "magnetometer_rig.csv", "--out", fragment)[0] == 0
    values = yaml.safe_load(fragment.read_text())["values"]
    path = scenario_with(tmp_path, {"gyro": {"preset": "adis16251"}, "magnetometer": {"preset": "gnb_magnetometer", "calibration_file": "cal/mag.yaml"}})
    scenario = load_scenario(path)
    assert np.allclose(scenario.spacecraft.sensors.magnetometer.believed_gain_counts_per_ut, values["believed_gain_counts_per_ut"])
    rows = {r["path"]: r for r in effective_parameters(scenario, path)}
    row = rows["spacecraft.sensors.magnetometer.believed_bias_ut"]
    assert row["source"] == "cal/mag.yaml" and "from calibration file cal/mag.yaml" in row["comment"]
    assert rows["spacecraft.sensors.magnetometer.gain_counts_per_ut"]["source"] is None


def test_fragment_conflicts_wrong_sections_and_refused_values_are_located(tmp_path):
    frag = tmp_path / "scenarios" / "mag.yaml"
    frag.parent.mkdir(parents=True)
    doc = {"kind": "magnetometer", "method": "vector", "data": "x.csv", "section": "spacecraft.sensors.magnetometer",
           "values": {"believed_bias_ut": [1.0, 2.0, 3.0]}}
    frag.write_text(yaml.safe_dump(doc, sort_keys=False))
    path = scenario_with(tmp_path, {"magnetometer": {"preset": "gnb_magnetometer", "calibration_file": "mag.yaml", "believed_bias_ut": [0, 0, 0]}})
    with pytest.raises(ConfigError, match=r"calibrated\.yaml:\d+:\d+: spacecraft\.sensors\.magnetometer\.calibration_file: "
                                          r"believed_bias_ut is set both by mag\.yaml"):
        load_scenario(path)
    path = scenario_with(tmp_path, {"gyro": {"preset": "adis16251", "calibration_file": "mag.yaml"}})
    with pytest.raises(ConfigError, match="holds values of spacecraft.sensors.magnetometer, not of spacecraft.sensors.gyro"):
        load_scenario(path)
    doc["values"] = {"believed_gain_counts_per_ut": [20.0, -1.0, 10.0]}
    frag.write_text(yaml.safe_dump(doc, sort_keys=False))
    path = scenario_with(tmp_path, {"magnetometer": {"preset": "gnb_magnetometer", "calibration_file": "mag.yaml"}})
    with pytest.raises(ConfigError) as err:
        load_scenario(path)
    line = next(n for n, text in enumerate(frag.read_text().splitlines(), 1) if "believed_gain_counts_per_ut" in text)
    assert re.search(rf"mag\.yaml:{line}:\d+: values\.believed_gain_counts_per_ut: .*positive", str(err.value)), str(err.value)
    path = scenario_with(tmp_path, {"magnetometer": {"preset": "gnb_magnetometer", "calibration_file": "absent.yaml"}})
    with pytest.raises(ConfigError, match="calibration fragment 'absent.yaml' not found"):
        load_scenario(path)


def test_the_cli_run_refuses_a_bad_fragment_with_exit_2(capsys, tmp_path):
    shutil.copytree(ROOT / "requirements", tmp_path / "requirements")
    path = scenario_with(tmp_path, {"magnetometer": {"preset": "gnb_magnetometer", "calibration_file": "absent.yaml"}})
    assert main([str(path)]) == 2
    assert "calibration fragment 'absent.yaml' not found" in capsys.readouterr().err


def test_an_output_that_cannot_be_written_is_exit_2_before_fitting(capsys, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code, _, err = run(capsys, "wheel", EXAMPLES / "wheel_coast_down.csv", "--report", blocker)
    assert code == 2 and f"--report {blocker}: exists and is not a directory" in err
    code, _, err = run(capsys, "wheel", EXAMPLES / "wheel_coast_down.csv", "--out", tmp_path)
    assert code == 2 and "is a directory" in err


def test_many_point_seeded_by_a_three_point_fragment_carries_its_misalignment(capsys, tmp_path):
    seed = tmp_path / "three_point.yaml"
    assert run(capsys, "magnetometer", EXAMPLES / "magnetometer_three_point.csv", "--method", "three-point", "--out", seed)[0] == 0
    out = tmp_path / "many_point.yaml"
    assert run(capsys, "magnetometer", EXAMPLES / "magnetometer_orbit.csv", "--seed", seed, "--out", out)[0] == 0
    three, many = (yaml.safe_load(p.read_text()) for p in (seed, out))
    assert many["values"]["believed_misalignment_deg"] == three["values"]["believed_misalignment_deg"]
    assert many["uncertainty_1sigma"]["believed_misalignment_deg"] == three["uncertainty_1sigma"]["believed_misalignment_deg"]
    truth = TRUTH["magnetometer"]["gain_counts_per_ut"]
    assert np.max(np.abs(np.subtract(many["values"]["believed_gain_counts_per_ut"], truth))) < \
        np.max(np.abs(np.subtract(three["values"]["believed_gain_counts_per_ut"], truth)))
    del three["uncertainty_1sigma"]["believed_misalignment_deg"]
    seed.write_text(yaml.safe_dump(three))
    code, _, err = run(capsys, "magnetometer", EXAMPLES / "magnetometer_orbit.csv", "--seed", seed, "--out", out)
    assert code == 2 and "must give the 1-sigma of believed_misalignment_deg" in err


def test_a_counterexample_file_still_finds_the_fragments(tmp_path):
    from verify.counterexample import values_data

    (tmp_path / "scenarios" / "cal").mkdir(parents=True)
    path = scenario_with(tmp_path, {"magnetometer": {"preset": "gnb_magnetometer", "calibration_file": "cal/mag.yaml"},
                                    "sun_sensors": {"preset": "gnb_sun_sensors", "fine": {"calibration_file": ["cal/a.yaml", "cal/b.yaml"]}}})
    target = tmp_path / "elsewhere" / "counterexample.yaml"
    data = values_data(path, {}, target, seed=1)
    assert data["spacecraft"]["sensors"]["magnetometer"]["calibration_file"] == "../scenarios/cal/mag.yaml"
    assert data["spacecraft"]["sensors"]["sun_sensors"]["fine"]["calibration_file"] == ["../scenarios/cal/a.yaml",
                                                                                       "../scenarios/cal/b.yaml"]
