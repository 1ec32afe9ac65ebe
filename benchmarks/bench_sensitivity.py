"""Speed of a global sensitivity analysis: Sobol indices of AC.07 and AC.17 over the bundled ATO
campaign's dispersions (scenarios/canx45_ato_monte_carlo.yaml: one orbit, every model on).

    .venv/bin/python benchmarks/bench_sensitivity.py [--budget 1000]

One design (verify.sensitivity: the largest power-of-2 base sample within the budget, each
point flown with member 0's noise and with its own) serves both requirements: every flight
evaluates all of the scenario's requirements. Prints the wall time of the flights and of the
analysis, the flights per second, and each requirement's ranked indices and the share of its
variance the dispersions explain. Target (issue 23): about 1,000 flights <= 90 s wall on 2 cores.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from verify.campaign import fly_members
from verify.plan import prepare
from verify.search_space import coordinates
from verify.sensitivity import analyse, base_sample, design, design_scenarios, explained_by_dispersions, fly_design, problem_of

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "canx45_ato_monte_carlo.yaml"
REQUIREMENTS = ("AC.07", "AC.17")
TARGET_WALL_S = 90.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=1000)
    args = parser.parse_args()
    warm = prepare(SCENARIO)
    fly_members(warm, warm.draws, 0, 1, warm.seed)  # load the kernel
    start = time.perf_counter()
    plan = prepare(SCENARIO)
    coords = coordinates(plan.draws.params)
    base = base_sample("sobol", len(coords), args.budget)
    problem = problem_of(coords)
    x = design("sobol", problem, base, plan.seed)
    fixed, own = fly_design(plan, design_scenarios(plan, coords, x))
    flown = time.perf_counter() - start
    ids = [s.requirement.id for s in plan.selected]
    results = {}
    for rid in REQUIREMENTS:
        i = ids.index(rid)
        y_fixed, y_own = (np.array([v.value for v in r.verdicts[i]], dtype=float) for r in (fixed, own))
        results[rid] = (analyse("sobol", problem, x, y_fixed, plan.seed), explained_by_dispersions(y_fixed, y_own), y_own)
    wall = time.perf_counter() - start
    n = 2 * len(x)
    print(f"sobol over {len(coords)} dispersed parameters, base sample {base}: {n} flights x "
          f"{plan.scenario.simulation.duration_s:g} s in {flown:.1f} s ({n / flown:.1f} flights/s); with the analysis of "
          f"{' and '.join(REQUIREMENTS)} {wall:.1f} s wall (target {TARGET_WALL_S:g})")
    for rid, (rows, explained, y_own) in results.items():
        print(f"  {rid}: explained by the dispersions {100 * explained:.1f} % (noise {100 * (1 - explained):.1f} %); "
              f"value over the design {np.mean(y_own):.4g} +- {np.std(y_own):.3g}")
        for r in rows[:5]:
            print(f"    {r['parameter']:<58} S1 {r['S1']:+.3f} +- {r['S1_conf']:.3f}   ST {r['ST']:.3f} +- {r['ST_conf']:.3f}")


if __name__ == "__main__":
    main()
