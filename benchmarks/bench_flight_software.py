"""Speed of one orbit with the EKF and every sensor on, and where the flight software's time goes.

    .venv/bin/python benchmarks/bench_flight_software.py [--batch 200] [--repeat 3]

Flies one orbit (5,800 s) of scenarios/canx45_disturbed_orbit.yaml with every sensor (gyros,
magnetometer, star tracker, sun sensors with albedo) and the magnetorquers dumping momentum,
under: the truth estimator (the sensors are read but not used), the cascaded EKF, the
monolithic EKF, and the cascaded EKF with the thrust-vector guidance (generator, modified
heuristic). Each flight-software stage's cost is the difference to the run before it, per 1 s
frame. Then a batch of members with the cascaded EKF. Kernel time only (the environment is
precomputed before timing).
"""

from __future__ import annotations

from pathlib import Path

from timing import batch_arguments, best_of  # benchmarks/timing.py (the script's own directory is on sys.path)

from adcs.fly.build import build
from adcs.fly.run import load_scenario
from adcs.fly.simulation import fly

ROOT = Path(__file__).resolve().parents[1]
PATH = ROOT / "scenarios" / "canx45_disturbed_orbit.yaml"
SENSORS = {"gyro": {"preset": "adis16251"}, "magnetometer": {"preset": "gnb_magnetometer"}, "star_tracker": {}, "sun_sensors": {"preset": "gnb_sun_sensors"}}
GUIDANCE = {"type": "thrust_vector", "heuristic": "modified", "generator": {"phase": "pco"}}


def variant(scenario, estimator, target_law=None):
    craft = scenario.spacecraft.model_dump() | {"sensors": SENSORS}
    fsw = scenario.flight_software.model_dump() | {"estimator": estimator, "target_law": target_law}
    data = scenario.model_dump() | {"spacecraft": craft, "flight_software": fsw}
    if target_law is not None:
        data["targets"] = []
    return type(scenario).model_validate(data)


def main() -> None:
    args = batch_arguments(__doc__)
    base = load_scenario(PATH)
    duration = base.simulation.duration_s
    ekf = base.flight_software.estimator.model_dump()
    cases = {
        "truth estimator": ("truth", None),
        "cascaded EKF": (ekf | {"update": "cascaded"}, None),
        "monolithic EKF": (ekf | {"update": "monolithic"}, None),
        "cascaded EKF + thrust guidance": (ekf | {"update": "cascaded"}, GUIDANCE),
    }
    print(f"one orbit of {PATH.name} ({duration:g} s), every sensor and the magnetorquers on, single run:")
    walls, previous = {}, None
    for label, (estimator, law) in cases.items():
        inputs = build(variant(base, estimator, law), PATH.parent).inputs
        fly(inputs)  # compile or load
        walls[label] = best_of(args.repeat, lambda: fly(inputs))
        reference = "truth estimator" if label != "cascaded EKF + thrust guidance" else "cascaded EKF"
        extra = "" if previous is None else (
            f"   vs {reference}: {1e6 * (walls[label] - walls[reference]) / duration:+6.2f} us per frame")
        print(f"  {label:32s} {walls[label] * 1e3:8.1f} ms  {duration / walls[label]:10,.0f} sim-s/wall-s{extra}")
        previous = label
    batch = build(variant(base, ekf | {"update": "cascaded"}), PATH.parent, batch_size=args.batch).inputs
    fly(batch)
    wall_n = best_of(args.repeat, lambda: fly(batch))
    agg = args.batch * duration / wall_n
    print(f"cascaded EKF, every sensor, batch of {args.batch}: {wall_n:.2f} s, {agg:,.0f} sim-s/wall-s aggregate "
          f"({agg / (duration / walls['cascaded EKF']):.1f} x the single run)")


if __name__ == "__main__":
    main()
