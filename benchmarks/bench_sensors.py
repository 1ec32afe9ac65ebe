"""Speed of one orbit with the sensor and actuator stages on, and where the time goes.

    .venv/bin/python benchmarks/bench_sensors.py [--batch 200] [--repeat 3]

Flies one orbit (5,800 s) of scenarios/canx45_disturbed_orbit.yaml (the full Sinclair wheel
model and all four disturbance torques are on there) with stages added one at a time: no
sensors; each sensor alone; magnetorquers with the dumping law; everything. Each stage's cost is
the difference to the no-sensor run (a stage kernel runs once per 1 s frame; the RK4 substeps
dominate the rest). The kernel's time only: the environment precomputation is done once
before timing (see bench_environment.py). Then a batch of every-stage members.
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


def variant(scenario, sensors: dict, dumping: bool):
    craft = scenario.spacecraft.model_dump()
    craft["sensors"] = sensors
    craft["magnetorquers"] = {"max_dipole_a_m2": 0.2} if dumping else None
    fsw = scenario.flight_software.model_dump()
    fsw["magnetorquer_law"] = {"type": "dumping", "gain_per_s": 0.002} if dumping else None
    fsw["estimator"] = "truth"  # the sensor stages alone (bench_flight_software.py times the EKF)
    data = scenario.model_dump() | {"spacecraft": craft, "flight_software": fsw}
    return type(scenario).model_validate(data)


def main() -> None:
    args = batch_arguments(__doc__)
    base = load_scenario(PATH)
    duration = base.simulation.duration_s
    cases = {"no sensors": ({}, False)}
    cases |= {f"+ {name}": ({name: {}}, False) for name in SENSORS}
    cases |= {"+ magnetorquers (dumping)": ({"magnetometer": {"preset": "gnb_magnetometer"}}, True), "every stage": (SENSORS, True)}
    print(f"one orbit of {PATH.name} ({duration:g} s, full wheel model, four disturbance torques), single run:")
    walls = {}
    for label, (sensors, dumping) in cases.items():
        inputs = build(variant(base, sensors, dumping), PATH.parent).inputs
        fly(inputs)  # compile or load
        walls[label] = best_of(args.repeat, lambda: fly(inputs))
        extra = "" if label == "no sensors" else f"   stage cost {1e6 * (walls[label] - walls['no sensors']) / duration:+6.2f} us per frame"
        print(f"  {label:28s} {walls[label] * 1e3:8.1f} ms  {duration / walls[label]:10,.0f} sim-s/wall-s{extra}")
    every = variant(base, SENSORS, True)
    batch = build(every, PATH.parent, batch_size=args.batch).inputs
    fly(batch)
    wall_n = best_of(args.repeat, lambda: fly(batch))
    agg = args.batch * duration / wall_n
    print(f"every stage, batch of {args.batch}: {wall_n:.2f} s, {agg:,.0f} sim-s/wall-s aggregate "
          f"({agg / (duration / walls['every stage']):.1f} x the single run)")


if __name__ == "__main__":
    main()
