"""The loop closed: fly a scenario, export the magnetometer's raw counts and the true field
(mag_counts, b_b_true), calibrate them with adcs-verify calibrate, recover the scenario's truth,
and fly the fragment back in as the flight software's belief."""

import csv
from pathlib import Path

import numpy as np
import yaml

from adcs.core.signals import Signals
from adcs.fly.run import load_scenario, run_scenario
from adcs.sensors.magnetometer import MAGNETOMETER_CHANNELS
from verify.cli import main

ROOT = Path(__file__).resolve().parents[1]
TRUTH = {"gain_counts_per_ut": [20.6, 19.3, 10.4], "misalignment_deg": [0.8, -0.3, 0.6], "bias_ut": [1.5, -0.7, 0.9]}


def scenario(tmp_path, magnetometer: dict) -> Path:
    s = yaml.safe_load((ROOT / "scenarios" / "canx45_disturbed_orbit.yaml").read_text())
    s["spacecraft"]["sensors"] = {"gyro": {"preset": "adis16251"}, "magnetometer": {"preset": "gnb_magnetometer", **magnetometer}}
    s["flight_software"]["estimator"] = "truth"
    s["requirements"] = []
    path = tmp_path / "flight.yaml"
    path.write_text(yaml.safe_dump(s, sort_keys=False))
    return path


def test_fly_export_calibrate_recovers_the_scenarios_truth(tmp_path, capsys):
    assert {"mag_counts", "b_b_true", "mag_valid"} <= {c.name for c in MAGNETOMETER_CHANNELS}
    path = scenario(tmp_path, {**TRUTH, "available_fraction": 1.0})
    _, flown = run_scenario(load_scenario(path), path)
    flown.save(tmp_path / "signals.npz")  # what adcs-verify run --out writes
    signals = Signals.load(tmp_path / "signals.npz")
    counts, field_b_t, valid = signals["mag_counts"][0], signals["b_b_true"][0], signals["mag_valid"][0] > 0
    data = tmp_path / "bench.csv"
    with open(data, "w", newline="") as handle:  # mounting identity: sensor axes = body axes
        out = csv.writer(handle)
        out.writerow(["counts_x", "counts_y", "counts_z", "ref_x_ut", "ref_y_ut", "ref_z_ut"])
        for m, b in zip(counts[valid], field_b_t[valid]):
            out.writerow([*(int(v) for v in m), *(f"{v * 1e6:.9f}" for v in b)])
    fragment = tmp_path / "mag.yaml"
    assert main(["calibrate", "magnetometer", str(data), "--out", str(fragment)]) == 0
    frag = yaml.safe_load(fragment.read_text())
    for key, truth in TRUTH.items():
        fitted, sigma = np.array(frag["values"][f"believed_{key}"]), np.array(frag["uncertainty_1sigma"][f"believed_{key}"])
        assert np.all(np.abs(fitted - truth) < 4.0 * sigma + 1e-9), (key, fitted, sigma)
    assert np.max(np.abs(np.subtract(frag["values"]["believed_misalignment_deg"], TRUTH["misalignment_deg"]))) < 0.05

    # the fragment flown back in as the belief: the field the flight software derives is the truth's
    calibrated = scenario(tmp_path, {**TRUTH, "calibration_file": "mag.yaml"})
    _, flown = run_scenario(load_scenario(calibrated), calibrated)
    read = flown["mag_valid"][0] > 0
    error = np.linalg.norm(flown["b_b_meas"][0][read] - flown["b_b_true"][0][read], axis=1)
    uncalibrated = scenario(tmp_path, dict(TRUTH))
    _, raw = run_scenario(load_scenario(uncalibrated), uncalibrated)
    raw_error = np.linalg.norm(raw["b_b_meas"][0][read] - raw["b_b_true"][0][read], axis=1)
    assert np.sqrt(np.mean(error ** 2)) < 0.15e-6 < np.sqrt(np.mean(raw_error ** 2))  # tesla; noise is ~0.06 uT
