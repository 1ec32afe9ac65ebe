"""The figures of a run with --out: what each costs, against the whole run.

    .venv/bin/python benchmarks/bench_figures.py [--repeat 3] [scenarios/canx45_ato.yaml]

Runs the CLI once on the scenario with ``--out`` (in this process; the result cache off), keeping
each figure's drawing (verify.report.figures), then draws each again ``--repeat`` times and
prints the best wall time per figure, their sum, and the sum's share of the run's wall time.
Measured on the reference 2-core machine for canx45_ato (best of 3, alternated): 5.66 s of
figures in 10.1 s before their layout ran once and their markers became collections, 4.35 s
in 8.1 s after (the PNGs pixel-identical).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from timing import best_of  # benchmarks/timing.py (the script's own directory is on sys.path)

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default=str(ROOT / "scenarios" / "canx45_ato.yaml"))
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    os.environ["ADCS_VERIFY_RESULT_CACHE"] = "off"  # fly and draw, not the result cache
    import verify.report.figures as figures
    from verify.cli import main as cli

    drawings, names, png, run_figures = [], [], figures._png, figures.run_figures

    def kept(draw) -> bytes:
        drawings.append(draw)
        return png(draw)

    def named(*args, **kwargs) -> dict:  # the figures' names, in the order they were drawn
        drawn = run_figures(*args, **kwargs)
        names.extend(drawn)
        return drawn

    figures._png, figures.run_figures = kept, named
    with tempfile.TemporaryDirectory() as out:
        started = time.perf_counter()
        cli([args.scenario, "--out", out])
        run_s = time.perf_counter() - started
    figures._png, figures.run_figures = png, run_figures
    costs = [best_of(args.repeat, lambda d=d: png(d)) for d in drawings]
    print(f"\n{Path(args.scenario).name}: {len(costs)} figures")
    for name, cost in zip(names, costs):
        print(f"  {name:28s} {cost:6.2f} s")
    print(f"  {'all figures':28s} {sum(costs):6.2f} s, {sum(costs) / run_s:.0%} of the run with --out ({run_s:.2f} s wall)")


if __name__ == "__main__":
    main()
