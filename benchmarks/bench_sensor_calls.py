"""What each sensor's measure call costs inside the frame loop, against the same call alone.

    .venv/bin/python benchmarks/bench_sensor_calls.py [--repeat 3]

Inside: bench_sensors.py's every-stage orbit flown by the bundled kernel and by kernels whose
stage table (adcs.stages) calls one sensor's measure kernel twice per frame (the second call
rewrites the same record, so the flight is unchanged); the difference is one call's cost in
the loop. Alone: the measure kernel in a numba loop over the same orbit's frames, with the
recorded truth. Compiles four kernels of its own on the first run (minutes).
"""

from __future__ import annotations

import numpy as np
from bench_sensors import PATH, SENSORS, variant  # benchmarks/ is on sys.path (the script's own directory)
from numba import njit
from timing import batch_arguments, best_of

from adcs.fly.build import build
from adcs.fly.run import load_scenario
from adcs.fly.simulation import FrameLoop, fly
from adcs.sensors.gyro import gyro_measure_into
from adcs.sensors.magnetometer import magnetometer_measure_into
from adcs.sensors.star_tracker import star_tracker_measure_into
from adcs.sensors.sun_sensors import sun_sensors_measure_into
from adcs.stages import STAGES


@njit(cache=True, inline="always")
def gyro_twice(p, b, k, j, t_k, key, omega_b, omega_dot_b, rec):
    gyro_measure_into(p, b, k, j, t_k, key, omega_b, omega_dot_b, rec)
    gyro_measure_into(p, b, k, j, t_k, key, omega_b, omega_dot_b, rec)


@njit(cache=True, inline="always")
def magnetometer_twice(p, b, k, j, t_k, key, q_bi, b_i, rec):
    magnetometer_measure_into(p, b, k, j, t_k, key, q_bi, b_i, rec)
    magnetometer_measure_into(p, b, k, j, t_k, key, q_bi, b_i, rec)


@njit(cache=True, inline="always")
def star_tracker_twice(p, b, k, j, key, q_bi, r_i, sun_i, rec):
    star_tracker_measure_into(p, b, k, j, key, q_bi, r_i, sun_i, rec)
    star_tracker_measure_into(p, b, k, j, key, q_bi, r_i, sun_i, rec)


@njit(cache=True, inline="always")
def sun_sensors_twice(p, b, k, j, key, q_bi, sun_i, distance, sunlit, u_i, e, rec):
    sun_sensors_measure_into(p, b, k, j, key, q_bi, sun_i, distance, sunlit, u_i, e, rec)
    sun_sensors_measure_into(p, b, k, j, key, q_bi, sun_i, distance, sunlit, u_i, e, rec)


@njit(cache=True)
def gyro_alone(p, key, x, rec):
    omega_dot_b = np.zeros(3)
    for k in range(x.shape[0]):
        gyro_measure_into(p, 0, k, k, float(k), key, x[k, 0:3], omega_dot_b, rec)


@njit(cache=True)
def magnetometer_alone(p, key, x, b_i, rec):
    for k in range(x.shape[0]):
        magnetometer_measure_into(p, 0, k, k, float(k), key, x[k, 3:7], b_i[k], rec)


@njit(cache=True)
def star_tracker_alone(p, key, x, r_i, sun_i, rec):
    for k in range(x.shape[0]):
        star_tracker_measure_into(p, 0, k, k, key, x[k, 3:7], r_i[k], sun_i[k], rec)


@njit(cache=True)
def sun_sensors_alone(p, key, x, sun_i, distance, sunlit, u_i, e, rec):
    for k in range(x.shape[0]):
        sun_sensors_measure_into(p, 0, k, k, key, x[k, 3:7], sun_i[k], distance[k], sunlit[k], u_i[k], e[k], rec)


def twice_table(name: str) -> dict:
    row = STAGES[name]
    return {**STAGES, name: row._replace(sensor=row.sensor._replace(measure=globals()[f"{name}_twice"]))}


def main() -> None:
    args = batch_arguments(__doc__)
    base = load_scenario(PATH)
    inputs = build(variant(base, SENSORS, True), PATH.parent).inputs
    frames = inputs.timing.n_frames + 1
    record = fly(inputs)
    x = np.concatenate([record.truth.omega_b[0], record.truth.q_bi[0]], axis=1)
    env, albedo, key = inputs.environment, inputs.albedo, inputs.member_keys[0]
    alone = {
        "gyro": lambda: gyro_alone(inputs.gyro, key, x, record.gyro),
        "magnetometer": lambda: magnetometer_alone(inputs.magnetometer, key, x, env.b_i_t, record.magnetometer),
        "star_tracker": lambda: star_tracker_alone(inputs.star_tracker, key, x, env.r_i_m, env.sun_i, record.star_tracker),
        "sun_sensors": lambda: sun_sensors_alone(inputs.sun_sensors, key, x, env.sun_i, env.sun_distance_m,
                                                 env.sunlit_fraction, albedo.u_i, albedo.e_w_m2, record.sun_sensors),
    }
    print(f"one orbit of {PATH.name} ({frames} frames), every stage, single run; us per call:")
    print(f"{'sensor':14s} {'in the loop':>12s} {'alone':>8s}   {'bundled flight':>15s}")
    for name, call in alone.items():
        twice = FrameLoop(twice_table(name)).inputs(**inputs._asdict())
        fly(twice)  # compile or load
        bundled, doubled = np.inf, np.inf
        for _ in range(args.repeat):  # alternated: the machine's drift between the two is what the difference would show
            bundled = min(bundled, best_of(1, lambda: fly(inputs)))
            doubled = min(doubled, best_of(1, lambda: fly(twice)))
        call()
        print(f"{name:14s} {1e6 * (doubled - bundled) / frames:12.2f} {1e6 * best_of(args.repeat, call) / frames:8.2f}"
              f"   {bundled * 1e3:12.2f} ms")


if __name__ == "__main__":
    main()
