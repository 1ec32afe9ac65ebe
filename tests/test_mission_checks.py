"""The ATO mission scenario under controlled changes, 2000 s of it (about 30 thrust cycles):
- with sensor noise and disturbances off and the truth estimator, AC.17 holds by a large margin
  (the controller alone is not the problem), and removing the wheels' torque lag improves the
  pointing at the firings;
- a deliberately broken spacecraft flips the verdicts it should flip, and only those."""

import copy
import json
from pathlib import Path

import pytest
import yaml

from tests.conftest import without_figures
from verify.cli import main

ROOT = Path(__file__).resolve().parents[1]
BASE = yaml.safe_load((ROOT / "scenarios" / "canx45_ato.yaml").read_text())


def _quiet_truth(d):
    d["flight_software"]["estimator"] = "truth"
    for torque in d["environment"]["disturbances"].values():
        torque["enabled"] = False
    d["spacecraft"]["sensors"] = {}
    d["spacecraft"].pop("magnetorquers")
    d["flight_software"].pop("magnetorquer_law")


def _no_lag(d):
    for wheel in d["spacecraft"]["wheels"]:
        wheel["torque_loop_settling_s"] = None


def _gyro_bias_10x(d):  # the reference's in-run and on-off bias stds (0.07, 0.025 deg/s) x 10
    d["spacecraft"]["sensors"]["gyro"] = {"preset": "adis16251", "in_run_bias_std_deg_s": 0.7, "on_off_bias_std_deg_s": 0.25}


def _no_bias_states(d):
    d["flight_software"]["estimator"]["estimate_gyro_bias"] = False


def _failed_wheel(d):  # wheel 1 (+X) delivers no torque (its limit ~0)
    d["spacecraft"]["wheels"][0] = dict(d["spacecraft"]["wheels"][0], max_torque_mn_m=1e-9)


VARIANTS = {
    "nominal": [], "quiet_truth": [_quiet_truth], "quiet_truth_no_lag": [_quiet_truth, _no_lag],
    "gyro_bias_10x": [_gyro_bias_10x], "gyro_bias_10x_unestimated": [_gyro_bias_10x, _no_bias_states],
    "failed_wheel": [_failed_wheel],
}


@pytest.fixture(scope="module")
def verdicts(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("ato")
    paths = []
    for name, edits in VARIANTS.items():
        d = copy.deepcopy(BASE)
        d["name"] = name
        for edit in edits:
            edit(d)
        d["simulation"]["duration_s"] = 2000.0
        d["requirements"][0]["file"] = str(ROOT / "requirements" / "canx45.yaml")
        paths.append(tmp / f"{name}.yaml")
        paths[-1].write_text(yaml.safe_dump(d, sort_keys=False))
    with without_figures():  # (test_mission_scenarios draws the ATO scenario's)
        main([str(p) for p in paths] + ["--out", str(tmp / "out")])
    runs = json.loads((tmp / "out" / "results.json").read_text())["runs"]
    return {run["name"]: {r["id"]: r for r in run["requirements"]} for run in runs}


def test_the_controller_alone_meets_ac17_by_a_large_margin(verdicts):
    ac17 = verdicts["quiet_truth"]["AC.17"]
    assert ac17["verdict"] == "pass" and ac17["margin_normalised"] > 0.5, ac17


def test_removing_the_wheels_torque_lag_improves_the_pointing_at_firing(verdicts):
    with_lag, without = verdicts["quiet_truth"]["AC.17"]["value"], verdicts["quiet_truth_no_lag"]["AC.17"]["value"]
    assert without < with_lag, (with_lag, without)


def _flips(verdicts, name):
    return {rid for rid, r in verdicts[name].items() if r["verdict"] != verdicts["nominal"][rid]["verdict"]}


def test_a_broken_spacecraft_flips_what_it_should_and_only_that(verdicts):
    assert all(verdicts["nominal"][rid]["verdict"] == "pass" for rid in ("AC.07", "AC.16.G", "AC.17"))
    # a failed wheel: the thruster can be neither slewed nor pointed; determination does not depend on the wheel
    assert _flips(verdicts, "failed_wheel") == {"AC.16.G", "AC.17"}
    # 10x the gyro bias, estimated by the filter's bias states: absorbed, nothing flips
    assert _flips(verdicts, "gyro_bias_10x") == set()
    assert abs(verdicts["gyro_bias_10x"]["AC.07"]["value"] - verdicts["nominal"]["AC.07"]["value"]) < 0.1
    # the same bias unestimated: determination fails, and the thruster's slews and pointing with it
    assert _flips(verdicts, "gyro_bias_10x_unestimated") == {"AC.07", "AC.16.G", "AC.17"}
