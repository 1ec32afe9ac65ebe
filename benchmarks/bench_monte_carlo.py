"""Speed and memory of a Monte Carlo campaign: one CanX-4&5 ATO orbit, every model on,
dispersions drawn per member (scenarios/canx45_ato_monte_carlo.yaml).

    .venv/bin/python benchmarks/bench_monte_carlo.py [--members 1000] [--alone 10]

Prints the campaign's wall time (preflight: every member's draws validated; the chunks: build,
flight, signals, evaluation of AC.07/AC.16/AC.17, each stage's time per chunk), the aggregate
simulated seconds per wall second, the peak resident memory, the same members flown one at a
time (--alone of them, extrapolated) as a ratio, and the whole command a user runs,
``adcs-verify ... --monte-carlo N --out DIR`` in a fresh process (kernel warm), with its peak
memory. Targets (issue 22): 1,000 members with --out <= 30 s wall on 2 cores, <= 2 GiB.
"""

from __future__ import annotations

import argparse
import functools
import os
import resource
import subprocess
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import adcs.fly.run as run_module
import verify.campaign as campaign_module
from verify.campaign import fly_members
from verify.campaign_run import fly_campaign
from verify.plan import prepare

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "canx45_ato_monte_carlo.yaml"
TARGET_WALL_S, TARGET_GIB = 30.0, 2.0  # issue 22 (issue 11's were 60 s, 4 GiB)
#: stage -> (module, function name): where each chunk's time goes, timed from outside
STAGES = {"build": (campaign_module, "build"), "flight": (run_module, "fly"),
          "signals": (run_module, "record_to_signals"), "evaluation": (campaign_module, "evaluate")}


def timed_stages() -> dict:
    """Wrap each stage's function so that its wall time adds up per stage; returns the totals."""
    totals = defaultdict(float)
    for stage, (module, name) in STAGES.items():
        def wrapper(*args, _f=getattr(module, name), _stage=stage, **kwargs):
            tic = time.perf_counter()
            try:
                return _f(*args, **kwargs)
            finally:
                totals[_stage] += time.perf_counter() - tic
        setattr(module, name, functools.wraps(getattr(module, name))(wrapper))
    return totals


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--members", type=int, default=1000)
    parser.add_argument("--alone", type=int, default=10, help="members flown one at a time for the comparison")
    args = parser.parse_args()
    warm = prepare(SCENARIO, None, 1)
    fly_members(warm, warm.draws, 0, 1, warm.seed)  # load the kernel
    totals = timed_stages()
    start = time.perf_counter()
    plan = prepare(SCENARIO, None, args.members)
    preflight_s = time.perf_counter() - start
    results, _, _, _ = fly_campaign(plan, lambda msg: None)
    wall = time.perf_counter() - start
    stages = dict(totals)
    peak_gib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 / 2**30
    sim_s = args.members * plan.scenario.simulation.duration_s
    start = time.perf_counter()
    for k in range(args.alone):
        fly_members(plan, plan.draws, k, k + 1, plan.seed)
    alone_per_member = (time.perf_counter() - start) / args.alone
    print(f"{args.members} members x {plan.scenario.simulation.duration_s:g} s: {wall:.1f} s wall "
          f"(target {TARGET_WALL_S:g}; preflight {preflight_s:.1f} s), {sim_s / wall:,.0f} sim-s/s aggregate, "
          f"peak RSS {peak_gib:.2f} GiB (target {TARGET_GIB:g})")
    n_chunks = -(-args.members // campaign_module.chunk_size(plan.scenario, args.members))
    rest = wall - preflight_s - sum(stages.values())
    print(f"per chunk ({n_chunks} chunks, the representative member's own flight included): "
          + ", ".join(f"{k} {v / n_chunks:.2f} s" for k, v in stages.items()) + f", other {rest / n_chunks:.2f} s")
    print(f"one member at a time: {alone_per_member:.3f} s per member -> {alone_per_member * args.members:.0f} s for "
          f"{args.members}; batched is {alone_per_member * args.members / wall:.1f}x faster")
    with tempfile.TemporaryDirectory() as out:
        tic = time.perf_counter()
        subprocess.run([str(ROOT / ".venv" / "bin" / "adcs-verify"), str(SCENARIO), "--monte-carlo", str(args.members),
                        "--out", out], env=os.environ | {"ADCS_VERIFY_RESULT_CACHE": "off"}, capture_output=True, check=False)
        command_s = time.perf_counter() - tic
    command_gib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024 / 2**30
    print(f"the whole command, --monte-carlo {args.members} --out: {command_s:.1f} s wall (target {TARGET_WALL_S:g}), "
          f"peak RSS {command_gib:.2f} GiB (target {TARGET_GIB:g})")
    for r in results:
        print(f"  {r.members[0].id}: {r.n_passed}/{len(r.members)} pass, worst member {r.worst.member} ({r.worst.value:.4g} {r.worst.unit})")


if __name__ == "__main__":
    main()
