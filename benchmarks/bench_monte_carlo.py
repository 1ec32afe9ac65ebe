"""Speed and memory of a Monte Carlo campaign: one CanX-4&5 ATO orbit, every model on,
dispersions drawn per member (scenarios/canx45_ato_monte_carlo.yaml).

    .venv/bin/python benchmarks/bench_monte_carlo.py [--members 1000] [--alone 10]

Prints the campaign's wall time (preflight: every member's draws validated; the chunks: build,
flight, signals, evaluation of AC.07/AC.16/AC.17), the aggregate simulated seconds per wall
second, the peak resident memory, and the same members flown one at a time (--alone of them,
extrapolated), as a ratio. Targets (issue 11): 1,000 members <= 60 s wall, <= 4 GiB.
"""

from __future__ import annotations

import argparse
import resource
import time
from pathlib import Path

from verify.campaign import fly_members
from verify.campaign_run import fly_campaign
from verify.plan import prepare

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "canx45_ato_monte_carlo.yaml"
TARGET_WALL_S, TARGET_GIB = 60.0, 4.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--members", type=int, default=1000)
    parser.add_argument("--alone", type=int, default=10, help="members flown one at a time for the comparison")
    args = parser.parse_args()
    warm = prepare(SCENARIO, None, 1)
    fly_members(warm, warm.draws, 0, 1, warm.seed)  # load the kernel
    start = time.perf_counter()
    plan = prepare(SCENARIO, None, args.members)
    preflight_s = time.perf_counter() - start
    results, _, _, _ = fly_campaign(plan, lambda msg: None)
    wall = time.perf_counter() - start
    peak_gib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 / 2**30
    sim_s = args.members * plan.scenario.simulation.duration_s
    start = time.perf_counter()
    for k in range(args.alone):
        fly_members(plan, plan.draws, k, k + 1, plan.seed)
    alone_per_member = (time.perf_counter() - start) / args.alone
    print(f"{args.members} members x {plan.scenario.simulation.duration_s:g} s: {wall:.1f} s wall "
          f"(target {TARGET_WALL_S:g}; preflight {preflight_s:.1f} s), {sim_s / wall:,.0f} sim-s/s aggregate, "
          f"peak RSS {peak_gib:.2f} GiB (target {TARGET_GIB:g})")
    print(f"one member at a time: {alone_per_member:.3f} s per member -> {alone_per_member * args.members:.0f} s for "
          f"{args.members}; batched is {alone_per_member * args.members / wall:.1f}x faster")
    for r in results:
        print(f"  {r.members[0].id}: {r.n_passed}/{len(r.members)} pass, worst member {r.worst.member} ({r.worst.value:.4g} {r.worst.unit})")


if __name__ == "__main__":
    main()
