"""Speed and memory of a long streamed run: the BRITE-Toronto 100-day campaign, or its first days.

    .venv/bin/python benchmarks/bench_long_run.py [--days 100] [--out DIR]

Runs the whole `adcs-verify scenarios/long/brite_100day.yaml --out DIR` command in a fresh process
(warm kernel cache), shortened to ``--days`` when given (the same scenario file otherwise, its
duration replaced), and prints the wall time, simulated seconds per wall second, the command's
peak resident set size (getrusage of the child) and the disk the stream took, with the
extrapolation to 100 days from the per-day rate. Target: 100 days within 30 min on two cores,
memory bounded by one segment (it does not grow with --days).
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "long" / "brite_100day.yaml"
TARGET_WALL_S = 1800.0  # 100 days within 30 min


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--days", type=float, default=100.0)
    parser.add_argument("--out", type=Path, help="keep the output here (default: a temporary directory)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp) / "out"
        data = yaml.safe_load(SCENARIO.read_text())
        data["simulation"]["duration_s"] = args.days * 86400.0
        data["requirements"][0]["file"] = str(ROOT / "requirements" / "brite.yaml")
        path = Path(tmp) / "brite_100day.yaml"
        path.write_text(yaml.safe_dump(data, sort_keys=False))
        start = time.perf_counter()
        done = subprocess.run([sys.executable, "-m", "verify.cli", str(path), "--out", str(out)], cwd=ROOT)
        wall = time.perf_counter() - start
        peak_mib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
        disk_mib = sum(p.stat().st_size for p in out.rglob("*") if p.is_file()) / 2**20
    sim_s = args.days * 86400.0
    print(f"{args.days:g} days: {wall:.0f} s wall (exit {done.returncode}), {sim_s / wall:,.0f} sim-s per wall-s, "
          f"peak RSS {peak_mib:,.0f} MiB, {disk_mib:,.0f} MiB on disk")
    per_day = wall / args.days
    print(f"100 days at this rate: {100 * per_day:.0f} s wall (target {TARGET_WALL_S:.0f} s), "
          f"{100 * disk_mib / args.days / 1024:.1f} GiB on disk")


if __name__ == "__main__":
    main()
