"""Speed where the user waits, side by side with Basilisk on the same machine in the same run.

    .venv/bin/python benchmarks/bench_vs_basilisk.py [--basilisk-python /tmp/bskenv/bin/python] [--repeat 5]

Basilisk runs in its own environment (see benchmarks/basilisk_cases.py for the one-line set-up);
without it (no --basilisk-python and no $BSK_PYTHON) only this tool's side is measured.
Each row is a ratio taken from this one run, on whatever machine runs it:
1. time to verdict: the whole warm command ``adcs-verify scenarios/canx45_slew90.yaml`` (150 s
   flown, fresh process, kernel and set-up caches warm, result cache off) against Basilisk's whole
   process for its 600 s feedback slew; medians of --repeat;
2. the full-model ATO flight (11,700 s, every model on; the kernel warm, best of --repeat) in
   sim-s per wall-s, against Basilisk's perfect-navigation orbit of the same length;
3. a 1,000-member one-orbit ATO campaign is bench_monte_carlo.py's (it reports its own memory);
   Basilisk's side is estimated here as 1,000 one-orbit flights spread over the machine's cores.
Issue 22's targets: (1) at most 0.5x Basilisk's process; (2) at least 20x its rate.
Row 1 also gives numba's own floor: the whole process of a script that imports numba and calls
one cached three-line njit function (its first call in a process sets up numba's CPU target),
which no command that flies a cached numba kernel can go below.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench_missions import measure  # benchmarks/ (the script's own directory is on sys.path)

from adcs.fly.run import load_scenario

ROOT = Path(__file__).resolve().parents[1]
CASES = ROOT / "benchmarks" / "basilisk_cases.py"
ONE_ORBIT_S = 5838.0  # the ATO scenario's orbit period (bench_missions.py)


def process_s(args: list[str], env: dict | None = None) -> float:
    """Wall seconds of one whole process."""
    start = time.perf_counter()
    subprocess.run(args, check=True, capture_output=True, cwd=ROOT, env=env)
    return time.perf_counter() - start


def median_process_s(args: list[str], repeat: int, env: dict | None = None) -> float:
    process_s(args, env)  # warm-up: caches, and the OS's file cache
    return statistics.median(process_s(args, env) for _ in range(repeat))


FLOOR_SCRIPT = """
import numpy as np
from numba import njit

@njit(cache=True)
def total(x):
    return x.sum()

total(np.ones(3))
"""


def numba_floor_s(repeat: int) -> float:
    """Median whole-process seconds of FLOOR_SCRIPT with its cache warm (its own cache folder)."""
    with tempfile.TemporaryDirectory() as folder:
        script = Path(folder) / "numba_floor.py"
        script.write_text(FLOOR_SCRIPT)
        return median_process_s([sys.executable, str(script)], repeat, dict(os.environ, NUMBA_CACHE_DIR=folder))


def basilisk(python: str, case: str, *extra: str) -> dict:
    done = subprocess.run([python, str(CASES), case, *extra], check=True, capture_output=True, text=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def ato_flight_rate(repeat: int) -> float:
    """Sim-s per wall-s of the full-model ATO flight, kernel warm (bench_missions.measure)."""
    path = ROOT / "scenarios" / "canx45_ato.yaml"
    m = measure(load_scenario(path), path, repeat)
    return m["sim_s"] / m["flight_s"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--basilisk-python", default=os.environ.get("BSK_PYTHON"))
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    os.environ["ADCS_VERIFY_RESULT_CACHE"] = "off"  # fly every time, as the user without a cache hit waits
    command = [sys.executable, "-m", "verify.cli", str(ROOT / "scenarios" / "canx45_slew90.yaml")]
    ours_s = median_process_s(command, args.repeat)
    floor_s = numba_floor_s(args.repeat)
    rate = ato_flight_rate(args.repeat)
    print(f"1. time to verdict, warm:   adcs-verify canx45_slew90 {ours_s:.2f} s (median of {args.repeat}); "
          f"numba's floor {floor_s:.2f} s")
    print(f"2. full-model ATO flight:   {rate:,.0f} sim-s per wall-s")
    if not args.basilisk_python:
        print("Basilisk: not measured (give --basilisk-python or $BSK_PYTHON; see benchmarks/basilisk_cases.py)")
        return
    theirs_s = median_process_s([args.basilisk_python, str(CASES), "slew"], args.repeat)
    orbit = min((basilisk(args.basilisk_python, "orbit") for _ in range(max(1, args.repeat // 2))),
                key=lambda r: r["flight_wall_s"])
    theirs_rate = orbit["sim_s"] / orbit["flight_wall_s"]
    one_orbit = basilisk(args.basilisk_python, "orbit", "--duration-s", str(ONE_ORBIT_S))
    campaign_s = 1000 * one_orbit["flight_wall_s"] / (os.cpu_count() or 1)
    print(f"\n{'what':<36} {'adcs-verify':>12} {'Basilisk':>12} {'ratio':>8}  target")
    print(f"{'1. warm command vs whole process':<36} {ours_s:>11.2f}s {theirs_s:>11.2f}s {ours_s / theirs_s:>7.2f}x  <= 0.5x")
    print(f"{'   numba floor vs whole process':<36} {floor_s:>11.2f}s {theirs_s:>11.2f}s {floor_s / theirs_s:>7.2f}x")
    print(f"{'2. ATO flight, sim-s per wall-s':<36} {rate:>12,.0f} {theirs_rate:>12,.0f} {rate / theirs_rate:>7.1f}x  >= 20x")
    print(f"{'3. 1,000 one-orbit flights (est.)':<36} {'see bench_monte_carlo':>12} {campaign_s:>11.0f}s")
    print(f"(Basilisk's orbit ended at |sigma_BR| {orbit['final_sigma_br']:.1e}: the set-up converged)")


if __name__ == "__main__":
    main()
