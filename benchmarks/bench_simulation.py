"""Simulation speed: simulated seconds per wall-second for the AC.16 slew scenario.

    .venv/bin/python benchmarks/bench_simulation.py [--batch 1000] [--repeat 3]

Reports the first call separately (numba JIT compilation, or loading the on-disk cache in a
second process), then a single run and a batch of runs with randomised initial attitudes,
as simulated seconds per wall-second (aggregate for the batch), with peak memory. Figures
for scale on this machine class (issue 2): C++ peer simulator ~5,500; per-step numpy loop
~350 (one run) / ~150,000 (1000-run batch, aggregate); numba kernel of that loop > 1,000,000.
"""

from __future__ import annotations

import argparse
import resource
import time
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation
from timing import best_of  # benchmarks/timing.py (the script's own directory is on sys.path)

from adcs.fly.build import build
from adcs.fly.run import load_scenario
from adcs.fly.simulation import fly

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=1000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--duration", type=float, default=1000.0, help="simulated seconds per run")
    args = parser.parse_args()

    path = ROOT / "scenarios" / "canx45_slew90.yaml"
    scenario = load_scenario(path)
    scenario = scenario.model_copy(
        update={"simulation": scenario.simulation.model_copy(update={"duration_s": args.duration})}
    )
    single = build(scenario, path.parent).inputs

    start = time.perf_counter()
    fly(build(scenario.model_copy(update={"simulation": scenario.simulation.model_copy(update={"duration_s": 2.0})}), path.parent).inputs)
    first = time.perf_counter() - start

    wall_1 = best_of(args.repeat, lambda: fly(single))
    batch = build(scenario, path.parent, batch_size=args.batch).inputs
    batch.x0[:, 3:7] = Rotation.random(args.batch, random_state=np.random.default_rng(1)).as_quat()
    wall_n = best_of(args.repeat, lambda: fly(batch))
    peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    substeps = args.duration / single.timing.frame_s * single.timing.n_sub

    print(f"scenario: {path.name}, {args.duration:g} s simulated, {single.timing.n_sub} RK4 substeps per {single.timing.frame_s:g} s frame")
    print(f"first call (JIT compile or cache load): {first:8.2f} s")
    print(f"batch of 1:    {wall_1 * 1e3:9.2f} ms  {args.duration / wall_1:12,.0f} sim-s/wall-s  ({wall_1 / substeps * 1e9:.0f} ns per substep)")
    agg = args.batch * args.duration / wall_n
    print(f"batch of {args.batch}: {wall_n:9.3f} s   {agg:12,.0f} sim-s/wall-s aggregate ({wall_n / substeps / args.batch * 1e9:.0f} ns per member-substep)")
    print(f"ratios: batch-{args.batch} aggregate / single = {agg / (args.duration / wall_1):.1f}; single / C++ peer (5,500) = {args.duration / wall_1 / 5500:.1f}; "
          f"aggregate / per-step numpy batch (150,000) = {agg / 150000:.1f}")
    print(f"peak resident memory: {peak_mib:.0f} MiB")


if __name__ == "__main__":
    main()
