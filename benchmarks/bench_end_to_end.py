"""Time to verdict: the whole `adcs-verify` command as a user waits for it, warm caches.

    .venv/bin/python benchmarks/bench_end_to_end.py [--repeat 5]

Runs `adcs-verify scenarios/canx45_slew90.yaml` in fresh processes, without and with `--out`
(plots, signals, results), after one warm-up run that fills the kernel and set-up caches
(adcs.core.jit_cache, adcs.core.derived_cache); prints the median and the best wall time of each, their
ratio to the targets (TARGETS_S: below 1.5 s without --out, below 3 s with it, on the reference
2-core machine), and the import time of the command's module alone.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COMMAND = [sys.executable, "-m", "verify.cli", str(ROOT / "scenarios" / "canx45_slew90.yaml"), "--no-cache"]  # fly, not the result cache
TARGETS_S = {"without --out": 1.5, "with --out": 3.0}  # the targets, warm, 2 cores


def wall(args) -> float:
    start = time.perf_counter()
    subprocess.run(args, check=True, capture_output=True, cwd=ROOT)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    wall(COMMAND)  # warm the kernel and set-up caches
    imports = [wall([sys.executable, "-c", "import verify.cli"]) for _ in range(args.repeat)]
    print(f"import verify.cli: median {statistics.median(imports):.2f} s")
    with tempfile.TemporaryDirectory() as out:
        for label, extra in (("without --out", []), ("with --out", ["--out", out])):
            times = [wall(COMMAND + extra) for _ in range(args.repeat)]
            median, target = statistics.median(times), TARGETS_S[label]
            print(
                f"adcs-verify canx45_slew90.yaml {label:14s} median {median:.2f} s, best {min(times):.2f} s"
                f"  ({median / target:.0%} of the {target:g} s target: {'met' if median < target else 'NOT MET'})"
            )
    if os.environ.get("PYTHONDONTWRITEBYTECODE"):
        print("note: PYTHONDONTWRITEBYTECODE is set: without __pycache__ every process compiles the package's sources (~0.1 s)")


if __name__ == "__main__":
    main()
