"""Speed of the mission scenarios: the flight alone and the whole command, every model on.

    .venv/bin/python benchmarks/bench_missions.py [--repeat 3]

For each mission scenario: the build (environment precomputation, guidance, designs), the
flight (best of --repeat, kernel warm) as simulated seconds per wall second, turning the record
into signals, and the whole `adcs-verify` command (a fresh process, warm caches, no --out).
Also one orbit of the ATO scenario, the issue's reference case (target: >= 50,000 sim-s per
wall-s for the flight).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

from timing import best_of  # benchmarks/timing.py (the script's own directory is on sys.path)

from adcs.fly.build import build
from adcs.fly.run import load_scenario, record_to_signals
from adcs.fly.simulation import fly

ROOT = Path(__file__).resolve().parents[1]
MISSIONS = ["canx45_pco", "canx45_reconfig", "canx45_ato", "canx45_ato_canx2", "canx45_mission", "brite_passive",
            "brite_observe"]
TARGET_SIM_S_PER_WALL_S = 50_000.0  # the target for one ATO orbit


def measure(scenario, path: Path, repeat: int) -> dict:
    start = time.perf_counter()
    built = build(scenario, path.parent)
    build_s = time.perf_counter() - start
    fly(built.inputs)  # load the kernel
    record = None

    def flight():
        nonlocal record
        record = fly(built.inputs)

    flight_s = best_of(repeat, flight)
    start = time.perf_counter()
    record_to_signals(built, record, {})
    return {"build_s": build_s, "flight_s": flight_s, "signals_s": time.perf_counter() - start,
            "sim_s": float(built.t_s[-1])}


def command_s(path: Path) -> float:
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "verify.cli", str(path), "--no-cache"], capture_output=True, cwd=ROOT)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    print(f"{'scenario':<18} {'simulated':>10} {'build':>7} {'flight':>8} {'sim-s/wall-s':>13} {'signals':>8} {'command':>8}")
    for name in MISSIONS:
        path = ROOT / "scenarios" / f"{name}.yaml"
        m = measure(load_scenario(path), path, args.repeat)
        print(f"{name:<18} {m['sim_s']:>9.0f}s {m['build_s']:>6.2f}s {m['flight_s']:>7.3f}s {m['sim_s'] / m['flight_s']:>13,.0f}"
              f" {m['signals_s']:>7.2f}s {command_s(path):>7.2f}s")
    path = ROOT / "scenarios" / "canx45_ato.yaml"
    one_orbit = load_scenario(path)
    one_orbit = one_orbit.model_copy(update={"simulation": one_orbit.simulation.model_copy(update={"duration_s": 5838.0})})
    m = measure(one_orbit, path, args.repeat)
    rate = m["sim_s"] / m["flight_s"]
    print(f"\none ATO orbit (5838 s): flight {m['flight_s']:.3f} s = {rate:,.0f} sim-s/wall-s, "
          f"{rate / TARGET_SIM_S_PER_WALL_S:.2f}x the {TARGET_SIM_S_PER_WALL_S:,.0f} target")


if __name__ == "__main__":
    main()
