"""Generate the bundled bench data of examples/calibration/ from the project's own models.

Each file is made by a virtual rig of adcs.calibration.bench driving a model's own measurement
code with a stated truth (written to examples/calibration/truth.yaml beside the data), so that
`adcs-verify calibrate` can be tried, and checked, without hardware. Deterministic: run
``.venv/bin/python scripts/make_calibration_examples.py`` to regenerate the same files.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import yaml

from adcs.calibration import bench
from adcs.core.units import DEG, from_si, to_si
from adcs.scenario.schema import WheelSpec
from adcs.sensors.gyro import GyroConfig
from adcs.sensors.magnetometer import MagnetometerConfig
from adcs.sensors.sun_sensors import FineSunSensorConfig

OUT = Path(__file__).resolve().parent.parent / "examples" / "calibration"
UT = to_si(1.0, "uT")
MAG = MagnetometerConfig(preset="gnb_magnetometer", gain_counts_per_ut=(20.3, 19.6, 10.2), misalignment_deg=(0.5, -0.5, 0.5), bias_ut=(1.0, -1.0, 0.5))
FSS = FineSunSensorConfig(gap_mm=0.93, origin_offset_px=(3.3, -2.1))
FSS_TILT_DEG = (0.4, -0.3)
GYRO = GyroConfig(preset="adis16251", scale_factor_error=(0.012, -0.008, 0.005))
# the Sinclair wheel (its rotor and its drop-out below 10 rad/s), its torque-loop lag off for the bench
WHEEL = dict(preset="sinclair_rw", axis_b=(1.0, 0.0, 0.0), max_torque_mn_m=1.0, max_speed_rpm=6000.0,
             viscous_damping_n_m_s=1.2e-7, coulomb_friction_mn_m=1e-4, speed_noise_rad_s=0.05, speed_lsb_rad_s=0.01,
             torque_loop_settling_s=None)


def write(name: str, columns: dict[str, np.ndarray], fmt: str = "%.6f") -> None:
    with open(OUT / name, "w", newline="") as handle:
        out = csv.writer(handle)
        out.writerow(columns)
        for row in zip(*columns.values()):
            out.writerow([fmt % v if isinstance(v, (float, np.floating)) else int(v) for v in row])


def directions(n: int, rng) -> np.ndarray:
    d = rng.standard_normal((n, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def magnetometer(rng) -> None:
    counts_names = ["counts_x", "counts_y", "counts_z"]
    ref = directions(60, rng) * 40.0 * UT  # a coil rig: 40 uT in 60 known directions
    m = bench.magnetometer_counts(MAG, ref, seed=11).astype(int)
    write("magnetometer_rig.csv", dict(zip(counts_names, m.T)) | {f"ref_{a}_ut": from_si(1.0, "uT") * ref[:, i]
                                                                  for i, a in enumerate("xyz")})
    ref3 = np.repeat(np.vstack([np.eye(3), -np.eye(3)]), 5, axis=0) * 40.0 * UT  # 5 readings along each axis direction
    m = bench.magnetometer_counts(MAG, ref3, seed=12).astype(int)
    write("magnetometer_three_point.csv", dict(zip(counts_names, m.T)) | {f"ref_{a}_ut": from_si(1.0, "uT") * ref3[:, i]
                                                                          for i, a in enumerate("xyz")})
    field = rng.uniform(20.0, 45.0, 400) * UT  # on orbit: |B| from IGRF, 20-45 uT
    m = bench.magnetometer_counts(MAG, directions(400, rng) * field[:, None], seed=13).astype(int)
    write("magnetometer_orbit.csv", dict(zip(counts_names, m.T)) | {"field_ut": from_si(1.0, "uT") * field})


def sun_sensor() -> None:
    d = bench.sun_sensor_sweep(FSS, tilt_rad=tuple(t * DEG for t in FSS_TILT_DEG))
    write("sun_sensor_sweep.csv", {k: v if k.endswith("deg") else v.astype(int) for k, v in d.items()}, fmt="%.1f")


def gyro() -> None:
    n = 14400  # 4 h at 1 Hz, static
    r = bench.gyro_rates(GYRO, np.zeros((n, 3)), seed=21)
    write("gyro_static.csv", {"t_s": np.arange(n) * 1.0} | {f"rate_{a}_deg_s": r[:, i] / DEG for i, a in enumerate("xyz")})
    levels = np.repeat(np.arange(-18.0, 18.5, 3.0), 10) * DEG  # the table at -18..18 deg/s, 10 readings each
    axis = np.repeat([0, 1, 2], len(levels))
    omega = np.zeros((len(axis), 3))
    omega[np.arange(len(axis)), axis] = np.tile(levels, 3)
    r = bench.gyro_rates(GYRO, omega, seed=22)
    write("gyro_rate_table.csv", {"axis": axis, "table_rate_deg_s": omega[np.arange(len(axis)), axis] / DEG}
          | {f"rate_{a}_deg_s": r[:, i] / DEG for i, a in enumerate("xyz")})


def wheel() -> dict:
    coast = WheelSpec(**WHEEL, friction_compensation=False)
    t, w = bench.wheel_speeds(coast, 500.0, np.zeros(1500), frame_s=1.0, seed=31)
    write("wheel_coast_down.csv", {"t_s": t, "speed_rad_s": w})
    driven = WheelSpec(**WHEEL, friction_compensation=True)  # -0.1 mN m from +300 rad/s through zero to -300
    t, w = bench.wheel_speeds(driven, 300.0, np.full(320, -0.1e-3), frame_s=1.0, seed=32)
    write("wheel_linearity.csv", {"t_s": t, "speed_rad_s": w})
    tests, b_true = np.arange(1, 13), 1.2e-7 * (1.0 + 0.01 * np.arange(12))
    b_true[9:] *= 1.5  # a bearing degrading from test 10 on
    max_speed, damping = [], []
    for k, b in enumerate(b_true):  # each functional test: a run-up at full torque, then a coast-down
        spec = WheelSpec(**(WHEEL | {"viscous_damping_n_m_s": float(b)}), friction_compensation=False)
        _, up = bench.wheel_speeds(spec, 0.0, np.full(600, 0.06e-3), frame_s=5.0, seed=40 + k)
        max_speed.append(float(np.max(up)))
        from adcs.calibration.wheel import coast_down

        t, w = bench.wheel_speeds(spec, max_speed[-1], np.zeros(600), frame_s=2.0, seed=60 + k)
        damping.append(coast_down(t, w, rotor_inertia_kg_m2=5.16e-5, stiction_speed_rad_s=10.0).values["viscous_damping_n_m_s"])
    write("wheel_life_test.csv", {"test": tests, "max_speed_rad_s": np.array(max_speed), "damping_n_m_s": np.array(damping)},
          fmt="%.6g")
    return {"damping_n_m_s_per_test": b_true.tolist(), "run_up_torque_mn_m": 0.06, "degraded_from_test": 10}


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(2024)
    magnetometer(rng)
    sun_sensor()
    gyro()
    life = wheel()
    truth = {"magnetometer": MAG.model_dump(mode="json"), "sun_sensor_fine": FSS.model_dump(mode="json"),
             "sun_sensor_rig_tilt_deg": list(FSS_TILT_DEG), "gyro": GYRO.model_dump(mode="json"),
             "wheel": WHEEL, "wheel_life_test": life}
    (OUT / "truth.yaml").write_text("# The truths examples/calibration/*.csv were generated with "
                                    "(scripts/make_calibration_examples.py)\n" + yaml.safe_dump(truth, sort_keys=False))


if __name__ == "__main__":
    main()
